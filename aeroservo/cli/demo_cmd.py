"""``aeroservo demo``: the main job on the built-in thesis wing, end to end.

1. structure: natural frequencies of the modal model (closed forms) and the beam FE check;
2. statics: the aeroelastic equilibrium at 50 m/s, linear and nonlinear curvature;
3. flutter boundary: the linear UVLM models swept in speed at constant lift, and the
   strip-theory p-k estimate;
4. time domain: the nonlinear march released from equilibrium at a speed below and one above
   flutter, the dominant mode of the tip twist fitted;
5. control: the same unstable case with the velocity-feedback law closed, verified in the
   nonlinear march;
6. design: the ``velocity-multipoint`` and ``lqg-accelerometers`` laws, saved as controller
   files;
7. per law the closed-loop flutter boundary beside the open-loop one;
8. per law the nonlinear verification beside the linear closed loop (kick runs at 100 and
   125 m/s for the velocity law, at the gust speed for the LQG; a seeded von Kármán gust at
   0.8 x the open-loop flutter speed) and its clearance report
   (``clearance/<preset>/report.html``).

Results go to ``--out`` (default ``demo_out/``): netCDF runs, a Rerun recording of the
closed-loop run, PNG histories and ``summary.json``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from aeroservo.cli.common import JsonOpt, emit_json

__all__ = ["demo", "run_demo", "DEMO_SPEEDS_M_S", "DEMO_GAINS_THESIS"]

#: Release speeds of the demo's marches [m/s] and their angles of attack [deg] (thesis 5.3:
#: the angle falls with speed so that the lift is about constant).
DEMO_SPEEDS_M_S = ((75.0, 2.4), (100.0, 1.2))

#: Speeds of the demo's linear flutter sweep [m/s] (the boundary is bisected to 0.1 m/s).
FLUTTER_SPEEDS_M_S = tuple(float(v) for v in np.arange(50.0, 141.0, 10.0))

#: Velocity-feedback gains of the closed-loop run: the thesis's (G1, G2) = (-5, 50) of
#: Figs. 5.10-5.12 in its non-dimensional convention (docs/control.md: the convention in which
#: these gains reproduce the thesis's suppression at 100 and 125 m/s).
DEMO_GAINS_THESIS = (-5.0, 50.0)

#: Design presets the demo designs when the design package is installed (the first is
#: cleared: closed-loop boundary, verification, report).
DEMO_DESIGN_PRESETS = ("velocity-multipoint", "lqg-accelerometers")
#: Speeds of the closed-loop flutter sweep [m/s] (constant lift, bisected to 0.5 m/s).
CLEARANCE_SPEEDS_M_S = tuple(float(v) for v in np.arange(60.0, 150.1, 15.0))
#: Verification speeds of the nonlinear march [m/s] (constant lift).
DEMO_VERIFY_SPEEDS_M_S = (100.0, 125.0)

OutOpt = Annotated[Path, typer.Option("--out", help="Directory for the demo's results (created).")]
DurationOpt = Annotated[
    float, typer.Option("--duration-s", help="Simulated time of each march [s].", min=0.2)
]


def _console(quiet: bool):
    from rich.console import Console

    return Console(stderr=True, quiet=quiet)


def _march(case, speed, alpha_deg, duration_s, *, controller=None, recorder=None, bar=None):
    from aeroservo.controllers import Actuator
    from aeroservo.coupled import AeroelasticSystem, Disturbance, MarchSettings, simulate

    system = AeroelasticSystem(case, speed_m_s=speed, alpha_rad=math.radians(alpha_deg))
    n_steps = max(16, int(round(duration_s / system.dt_s)))
    settings = MarchSettings(
        n_steps=n_steps,
        disturbance=Disturbance(tip_twist_rad=math.radians(0.5)),
        controller=controller,
        actuator=Actuator(),
        record_every=4,
    )
    task = bar.add_task(f"march {speed:g} m/s", total=n_steps) if bar else None
    progress = (lambda k, n: bar.update(task, completed=k)) if bar else None
    result = simulate(system, settings, progress=progress, recorder=recorder)
    return system, result


def _fit(result) -> dict:
    from aeroservo.results.modal_fit import dominant_mode

    ds = result.dataset
    twist = ds["tip_twist_rad"].values
    fit = dominant_mode(ds["time"].values, twist, fit_window=0.6)
    return {
        "growth_rate_1_s": float(fit.growth_rate_1_s),
        "frequency_rad_s": float(fit.frequency_rad_s),
        "damping_ratio": float(fit.damping_ratio),
        "max_tip_twist_deg": float(np.degrees(np.max(np.abs(twist)))),
        "max_aileron_deg": float(np.degrees(np.max(np.abs(ds["aileron_deflection_rad"].values)))),
        "completed": bool(result.completed),
        "steps": int(result.steps),
    }


def _plot(runs: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for label, ds in runs.items():
        t = ds["time"].values
        axes[0].plot(t, ds["tip_bending_pct"].values, label=label)
        axes[1].plot(t, np.degrees(ds["tip_twist_rad"].values), label=label)
        axes[2].plot(t, np.degrees(ds["aileron_deflection_rad"].values), label=label)
    axes[0].set_ylabel("tip bending [% span]")
    axes[1].set_ylabel("tip twist [deg]")
    axes[2].set_ylabel("aileron [deg]")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle("luton1991: released from static equilibrium (+0.5 deg tip twist)")
    fig.tight_layout()
    from aeroservo.results.dataset import atomic_write

    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def run_demo(out_dir: Path, duration_s: float = 1.5, quiet: bool = False) -> dict:
    """Run the demo pipeline; returns the summary (also written to ``summary.json``)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from aeroservo.aeroelastic.flutter import flutter_sweep
    from aeroservo.aeroelastic.pk import wing_pk
    from aeroservo.cli.modes_cmd import modal_summary, print_modes_table
    from aeroservo.config import load_case
    from aeroservo.controllers import VelocityFeedback
    from aeroservo.coupled import AeroelasticSystem, solve_static
    from aeroservo.figures.flutter import plot_flutter
    from aeroservo.recording import RunRecorder
    from aeroservo.results import write_dataset_atomic
    from aeroservo.structure import build_modal_model

    console = _console(quiet)
    out_dir.mkdir(parents=True, exist_ok=True)
    case = load_case("luton1991")
    summary: dict = {"case": case.name, "out": str(out_dir)}

    console.rule("1. structure")
    modes = modal_summary(case)
    if not quiet:
        print_modes_table(modes)
    summary["modes_rad_s"] = modes["coupled_rad_s"]

    console.rule("2. static aeroelastic equilibrium, 50 m/s")
    statics = []
    for alpha_deg in (3.5, 5.9):
        row = {"alpha_deg": alpha_deg}
        for curvature in ("linear", "nonlinear"):
            system = AeroelasticSystem(
                case, speed_m_s=50.0, alpha_rad=math.radians(alpha_deg), curvature=curvature
            )
            sol = solve_static(system)
            row[curvature] = {
                "tip_bending_pct": sol.tip_bending_pct(case.geometry.semispan_m),
                "tip_twist_deg": math.degrees(sol.tip_twist_rad),
                "CL": sol.CL,
            }
            row[f"{curvature}_lift_N"] = sol.lift_N
        statics.append(row)
        console.print(
            f"alpha {alpha_deg:4.1f} deg: tip bending {row['linear']['tip_bending_pct']:6.2f} % "
            f"(nonlinear {row['nonlinear']['tip_bending_pct']:6.2f} %), tip twist "
            f"{row['linear']['tip_twist_deg']:.3f} deg, CL {row['linear']['CL']:.3f}"
        )
    summary["static_50_m_s"] = statics

    console.rule("3. flutter boundary: linear UVLM models (constant lift) and strip-theory p-k")
    pk = wing_pk(build_modal_model(case), case, np.arange(20.0, 201.0, 5.0))
    summary["pk"] = {
        "flutter_speed_m_s": pk.flutter_speed_m_s,
        "flutter_frequency_rad_s": pk.flutter_frequency_rad_s,
        "divergence_speed_m_s": pk.divergence_speed_m_s,
    }
    # Thesis 5.3: the angle falls with speed to keep the lift of 50 m/s at 5.9 deg.
    trim_lift_N = statics[-1]["linear_lift_N"]
    with Progress(
        TextColumn("linear sweep"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} speeds"),
        console=console,
        transient=True,
    ) as bar:
        task = bar.add_task("sweep", total=len(FLUTTER_SPEEDS_M_S))
        sweep = flutter_sweep(
            case,
            FLUTTER_SPEEDS_M_S,
            trim_lift_N=trim_lift_N,
            alpha_rad=math.radians(5.9),
            progress=lambda k, n: bar.update(task, completed=k),
        )
    summary["uvlm_linear"] = {
        "trim_lift_N": trim_lift_N,
        "flutter_speed_m_s": sweep.flutter_speed_m_s,
        "flutter_frequency_rad_s": sweep.flutter_frequency_rad_s,
        "divergence_speed_m_s": sweep.divergence_speed_m_s,
    }
    summary["flutter_figures"] = [str(p) for p in plot_flutter([sweep], out_dir, stem="flutter")]

    def _fmt(v, unit):
        return "none in range" if v is None else f"{v:.1f} {unit}"

    console.print(
        f"UVLM linear models: flutter {_fmt(sweep.flutter_speed_m_s, 'm/s')} at "
        f"{_fmt(sweep.flutter_frequency_rad_s, 'rad/s')}, divergence "
        f"{_fmt(sweep.divergence_speed_m_s, 'm/s')} (lift {trim_lift_N:.0f} N)"
    )
    console.print(
        f"strip-theory p-k:   flutter {pk.flutter_speed_m_s:.1f} m/s at "
        f"{pk.flutter_frequency_rad_s:.2f} rad/s, divergence {pk.divergence_speed_m_s:.1f} m/s"
    )

    console.rule("4. nonlinear time march (UVLM + modal structure, Hamming)")
    runs = {}
    summary["open_loop"] = []
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} steps"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
    ) as bar:
        for speed, alpha_deg in DEMO_SPEEDS_M_S:
            _, result = _march(case, speed, alpha_deg, duration_s, bar=bar)
            write_dataset_atomic(result.dataset, out_dir / f"open_loop_{speed:g}_m_s.nc")
            runs[f"{speed:g} m/s open loop"] = result.dataset
            fit = _fit(result) | {"speed_m_s": speed, "alpha_deg": alpha_deg}
            summary["open_loop"].append(fit)
            console.print(
                f"{speed:5.1f} m/s: damping ratio {fit['damping_ratio']:+.4f} at "
                f"{fit['frequency_rad_s']:.2f} rad/s -> "
                + ("decays" if fit["growth_rate_1_s"] < 0 else "GROWS (flutter)")
            )

        console.rule("5. velocity feedback (thesis eq. 5.1) verified in the nonlinear march")
        speed, alpha_deg = DEMO_SPEEDS_M_S[-1]
        controller = VelocityFeedback.from_convention(
            *DEMO_GAINS_THESIS,
            "thesis",
            speed_m_s=speed,
            panel_chord_m=case.geometry.root_chord_m / case.discretisation.n_chord,
        )
        g1, g2 = controller.g1_rad_per_m_s, controller.g2_s
        rrd = out_dir / f"closed_loop_{speed:g}_m_s.rrd"
        with RunRecorder(str(rrd), spawn=False) as recorder:
            _, result = _march(
                case,
                speed,
                alpha_deg,
                duration_s,
                controller=controller,
                recorder=recorder,
                bar=bar,
            )
    write_dataset_atomic(result.dataset, out_dir / f"closed_loop_{speed:g}_m_s.nc")
    runs[f"{speed:g} m/s, thesis gains (-5, 50): G1={g1:.3g} rad/(m/s), G2={g2:.3g} s"] = (
        result.dataset
    )
    fit = _fit(result) | {
        "speed_m_s": speed,
        "alpha_deg": alpha_deg,
        "gains_thesis": list(DEMO_GAINS_THESIS),
        "gains_si": [g1, g2],
    }
    summary["closed_loop"] = fit
    summary["rerun"] = str(rrd)
    console.print(
        f"{speed:5.1f} m/s closed loop: damping ratio {fit['damping_ratio']:+.4f}, max aileron "
        f"{fit['max_aileron_deg']:.3f} deg -> "
        + ("flutter suppressed" if fit["growth_rate_1_s"] < 0 else "NOT suppressed")
    )
    figure = out_dir / "histories.png"
    _plot(runs, figure)
    summary["figure"] = str(figure)

    _clearance(case, out_dir, duration_s, trim_lift_N, sweep, summary, console)

    import json

    from aeroservo.results.dataset import atomic_write

    text = json.dumps(summary, indent=2)
    atomic_write(out_dir / "summary.json", lambda tmp: tmp.write_text(text))
    console.print(
        f"results in {out_dir}/ (netCDF runs, {rrd.name}, {figure.name}, "
        "clearance/<preset>/report.html, summary.json)"
    )
    return summary


def _design_laws(case, out_dir: Path, console) -> dict:
    """The designed laws, ``{preset: (law, DesignResult)}``, each saved as a controller file."""
    from aeroservo.config import case_to_toml
    from aeroservo.controllers import save_controller
    from aeroservo.design.spec import load_spec
    from aeroservo.workflows.design import design_controller

    laws = {}
    for preset in DEMO_DESIGN_PRESETS:
        result = design_controller(case, load_spec(preset))
        laws[preset] = (result.law, result)
        save_controller(out_dir / f"controller_{preset}.json", result.law, case=case_to_toml(case))
        console.print(f"designed {preset}: {result.law.describe()}")
    return laws


def _clearance(case, out_dir, duration_s, trim_lift_N, open_sweep, summary, console) -> None:
    """Steps 6-8: design, closed-loop flutter boundary, nonlinear verification, report (one
    report per designed law in ``clearance/<preset>/``)."""
    import time

    from aeroservo.aeroelastic.flutter import flutter_sweep
    from aeroservo.figures import plot_flutter_open_closed
    from aeroservo.report import BrowserError, find_chromium, write_report
    from aeroservo.verify import GustCase, design_sections, verification_report, verify_controller

    console.rule("6. design")
    t0 = time.perf_counter()
    laws = _design_laws(case, out_dir, console)
    design_s = time.perf_counter() - t0
    try:
        find_chromium()
        shot = True
    except BrowserError:  # a fresh machine without Chromium: the report, no screenshot
        shot = False
    v_f = open_sweep.flutter_speed_m_s
    gust = GustCase(
        speed_m_s=round(0.8 * v_f, 1),
        intensity_m_s=1.0,
        length_m=100.0,
        seed=1,
        duration_s=duration_s,
    )
    summary["clearance"] = {}
    for name, (law, design) in laws.items():
        console.rule(f"7. closed-loop flutter boundary ({name})")
        stages = {"design (both laws)": design_s}
        t0 = time.perf_counter()
        closed = flutter_sweep(
            case,
            CLEARANCE_SPEEDS_M_S,
            trim_lift_N=trim_lift_N,
            alpha_rad=math.radians(5.9),
            speed_tol_m_s=0.5,
            controller=law,
        )
        stages["closed-loop flutter sweep"] = time.perf_counter() - t0
        folder = out_dir / "clearance" / name
        folder.mkdir(parents=True, exist_ok=True)
        fig = plot_flutter_open_closed(open_sweep, closed, folder / "flutter_open_closed.png")
        v_cl = closed.flutter_speed_m_s
        console.print(
            "closed-loop flutter "
            + (
                f"none up to {CLEARANCE_SPEEDS_M_S[-1]:g} m/s"
                if v_cl is None
                else f"{v_cl:.1f} m/s"
            )
            + f" (open loop {v_f:.1f} m/s)"
        )
        console.rule(f"8. nonlinear verification and report ({name})")
        speeds = DEMO_VERIFY_SPEEDS_M_S if name == DEMO_DESIGN_PRESETS[0] else (gust.speed_m_s,)
        result = verify_controller(
            case,
            law,
            speeds_m_s=speeds,
            trim_lift_N=trim_lift_N,
            alpha_rad=math.radians(1.2),
            duration_s=duration_s,
            gusts=[gust],
            open_loop=False,
            out_dir=folder,
        )
        for r in result.closed_loop_runs:
            console.print(
                f"{r.name}: zeta linear {_g(r.linear_damping_ratio)}, march "
                f"{_g(r.nonlinear_damping_ratio)}, aileron {math.degrees(r.max_aileron_rad):.2f} "
                f"deg -> {'PASS' if r.passed else 'FAIL: ' + '; '.join(r.reasons)}"
            )
        report = verification_report(
            result,
            controller=law,
            open_loop_flutter=open_sweep,
            closed_loop_flutter=closed,
            title=f"Clearance report, {case.name}: {name}",
            stage_seconds=stages,
            **design_sections(design),
        )
        files = write_report(report, folder, screenshot=shot)
        summary["clearance"][name] = {
            "controller": law.describe(),
            "closed_loop_flutter_speed_m_s": v_cl,
            "closed_loop_flutter_frequency_rad_s": closed.flutter_frequency_rad_s,
            "verification": result.to_json(),
            "report_html": str(files.html),
            "verdict": report.verdict,
            "figure": str(fig),
            "stage_seconds": dict(stages, verification=result.seconds),
        }
        console.print(f"report: {files.html} ({report.verdict})")


def _g(x):
    return "-" if x is None else f"{x:+.4f}"


def demo(
    out: OutOpt = Path("demo_out"),
    duration_s: DurationOpt = 1.5,
    json_output: JsonOpt = False,
) -> None:
    """The main job on the built-in thesis wing (luton1991), end to end, in about a minute.

    Structure modes [rad/s], static equilibrium at 50 m/s, the strip-theory flutter estimate
    [m/s], nonlinear marches below and above flutter, and flutter suppression by the
    thesis's velocity feedback verified in the nonlinear march. Writes netCDF, PNG, a Rerun
    recording and summary.json under --out.
    """
    summary = run_demo(out, duration_s=duration_s, quiet=json_output)
    if json_output:
        emit_json(summary)
