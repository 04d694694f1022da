"""Reproduce the figures of chapter 5 of Luton (1991) with the coupled nonlinear model.

Usage::

    .venv/bin/python studies/thesis_chapter5/run.py [--quick] [--out DIR] [--docs-img]

Writes PNG figures, ``summary.json`` and ``summary.md`` (and one netCDF per run) under
``studies/thesis_chapter5/out/`` (atomically: each file appears complete or not at all).
``--docs-img`` also copies the figures to ``docs/img/ch5_*.png``. ``--quick`` runs every
section on the coarse lattice with short histories (a smoke test, about 2 minutes); the full
study takes about 10-15 minutes on 2 cores.

Sections (thesis figure numbers):

* 5.1-5.2   static deflection and twist along the span, linear vs nonlinear, 50 m/s;
* 5.3-5.7   tip bending and twist after a 0.5 deg tip-twist kick from the static equilibrium
            at 50, 75, 100, 125, 150 m/s (5.9, 2.4, 1.2, 0.65, 0.35 deg: constant lift);
* 5.8-5.9   generalised coordinates and rates at 125 m/s;
* gains     the thesis gains (-5, 50), (-1, 1000) in the three gain conventions of
            ``aeroservo.controllers.laws`` at 100, 125, 150 m/s (coarse lattice, loop closed
            from the start): which convention suppresses flutter with small aileron motion;
* 5.10-5.14 suppression with the convention that works, loop closed after the oscillation
            has grown, aileron histories;
* 5.20-5.22 random gust (2.5 m/s maximum, varied every step, seeded) at 50 m/s, without and
            with control (gains (-1, 1000) and (-10, 0)).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))

from aeroservo.aero.gusts import make_gust  # noqa: E402
from aeroservo.config import load_case  # noqa: E402
from aeroservo.controllers import VelocityFeedback  # noqa: E402
from aeroservo.coupled.march import Disturbance, MarchSettings, simulate  # noqa: E402
from aeroservo.coupled.static import solve_static  # noqa: E402
from aeroservo.coupled.system import AeroelasticSystem  # noqa: E402
from aeroservo.results import atomic_write, dominant_mode, write_dataset_atomic  # noqa: E402

#: Thesis 5.3: speeds [m/s] and the angles of attack [deg] that give about the same lift.
SPEEDS_ALPHAS = ((50.0, 5.9), (75.0, 2.4), (100.0, 1.2), (125.0, 0.65), (150.0, 0.35))
ALPHA_OF = dict(SPEEDS_ALPHAS)
#: Thesis 5.4 gains (G1, G2) and where the thesis reports suppression (Figs. 5.10-5.14).
THESIS_GAINS = {(-5.0, 50.0): (100.0, 125.0, 150.0), (-1.0, 1000.0): (125.0, 150.0)}
THESIS_SUPPRESSED = {
    ((-5.0, 50.0), 100.0): True,
    ((-5.0, 50.0), 125.0): True,
    ((-5.0, 50.0), 150.0): False,
    ((-1.0, 1000.0), 125.0): True,
    ((-1.0, 1000.0), 150.0): True,
}
CONVENTIONS = ("si", "thesis", "thesis-deg")
COARSE = ["discretisation.n_span=8", "structure.n_bending_modes=2", "structure.n_torsion_modes=1"]
KICK = Disturbance(tip_twist_rad=math.radians(0.5))
GUST_MAX_M_S = 2.5
GUST_SEED = 1991


# ---------------------------------------------------------------------------------- files
def _atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)

    def readable(tmp: Path) -> None:
        write(tmp)
        os.chmod(tmp, 0o644)

    atomic_write(path, readable, suffix=path.suffix)


def _save_fig(fig, path: Path) -> None:
    _atomic(path, lambda tmp: fig.savefig(tmp, dpi=80, format="png"))
    import matplotlib.pyplot as plt

    plt.close(fig)


# ---------------------------------------------------------------------------------- runs
def _fit(ds, fraction=0.5):
    t = ds["time"].values
    try:
        f = dominant_mode(t, ds["tip_twist_rad"].values, fit_window=fraction)
    except Exception:  # noqa: BLE001 - a failed fit is recorded as such
        return None
    return f


def _march(case, speed, alpha_deg, duration_s, *, controller=None, gust=None, kick=KICK):
    system = AeroelasticSystem(case, speed_m_s=speed, alpha_rad=math.radians(alpha_deg), gust=gust)
    n_steps = int(round(duration_s / system.dt_s))
    law = None
    if controller is not None:
        g1, g2, convention, on_s = controller
        law = VelocityFeedback.from_convention(
            g1, g2, convention, speed_m_s=speed, panel_chord_m=system.panel_chord_m, on_time_s=on_s
        )
    t0 = time.perf_counter()
    result = simulate(system, MarchSettings(n_steps=n_steps, disturbance=kick, controller=law))
    return system, result, time.perf_counter() - t0


def _row(label, speed, alpha_deg, result, wall_s, *, controller=None, fit_fraction=0.5):
    ds = result.dataset
    fit = _fit(ds, fit_fraction)
    twist = ds["tip_twist_rad"].values
    window = max(len(twist) // 5, 2)
    return {
        "run": label,
        "speed_m_s": speed,
        "alpha_deg": alpha_deg,
        "control": None
        if controller is None
        else {
            "g1": controller[0],
            "g2": controller[1],
            "convention": controller[2],
            "on_s": controller[3],
        },
        "steps": result.steps,
        "completed": result.completed,
        "stop_reason": result.stop_reason,
        "growth_rate_1_s": None if fit is None else fit.growth_rate_1_s,
        "frequency_rad_s": None if fit is None else fit.frequency_rad_s,
        "damping_ratio": None if fit is None else fit.damping_ratio,
        "twist_amplitude_ratio_last_first": float(np.ptp(twist[-window:]) / np.ptp(twist[:window]))
        if np.ptp(twist[:window]) > 0
        else None,
        "max_tip_bending_pct": float(np.max(np.abs(ds["tip_bending_pct"].values))),
        "max_tip_twist_deg": float(np.degrees(np.max(np.abs(twist)))),
        "max_aileron_deg": float(np.degrees(np.max(np.abs(ds["aileron_deflection_rad"].values)))),
        "wall_s": round(wall_s, 1),
    }


# ---------------------------------------------------------------------------------- plots
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _tip_plot(path, title, runs):
    """runs: list of (label, dataset, style)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for label, ds, style in runs:
        t = ds["time"].values
        axes[0].plot(t, ds["tip_bending_pct"].values, style, lw=1, label=label)
        axes[1].plot(t, np.degrees(ds["tip_twist_rad"].values), style, lw=1, label=label)
    axes[0].set_ylabel("tip bending [% span]")
    axes[1].set_ylabel("tip twist [deg]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(title, fontsize=10)
    if len(runs) > 1:
        axes[0].legend(fontsize=8)
    fig.tight_layout()
    _save_fig(fig, path)


def _control_plot(path, title, free, closed, on_s):
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    for label, ds, style in (("no control", free, "k--"), ("control", closed, "b-")):
        t = ds["time"].values
        axes[0].plot(t, ds["tip_bending_pct"].values, style, lw=1, label=label)
        axes[1].plot(t, np.degrees(ds["tip_twist_rad"].values), style, lw=1, label=label)
    t = closed["time"].values
    axes[2].plot(t, np.degrees(closed["aileron_deflection_rad"].values), "b-", lw=1)
    for ax in axes:
        ax.axvline(on_s, color="0.6", lw=0.8)
    axes[0].set_ylabel("tip bending [% span]")
    axes[1].set_ylabel("tip twist [deg]")
    axes[2].set_ylabel("aileron [deg, TE down]")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(title, fontsize=10)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    _save_fig(fig, path)


def _coordinates_plot(path, title, ds, variable, unit_b, unit_t):
    plt = _plt()
    labels = [str(x) for x in ds["mode"].values] if "mode" in ds.coords else None
    values = ds[variable].values
    n_q = values.shape[1]
    labels = labels or [f"q{i}" for i in range(n_q)]
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t = ds["time"].values
    for i, name in enumerate(labels):
        ax = axes[0] if name.upper().startswith("B") else axes[1]  # B bending, C torsion
        ax.plot(t, values[:, i], lw=1, label=name)
    axes[0].set_ylabel(f"bending [{unit_b}]")
    axes[1].set_ylabel(f"torsion [{unit_t}]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(title, fontsize=10)
    for ax in axes:
        ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    _save_fig(fig, path)


# ---------------------------------------------------------------------------------- sections
def static_section(case, out, figs):
    rows = []
    y = np.linspace(0.0, case.geometry.semispan_m, 101)
    plt = _plt()
    for number, alpha_deg in (("5_1", 3.5), ("5_2", 5.9)):
        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        for curvature, style in (("linear", "k-"), ("nonlinear", "r--")):
            system = AeroelasticSystem(
                case, speed_m_s=50.0, alpha_rad=math.radians(alpha_deg), curvature=curvature
            )
            sol = solve_static(system)
            qb, qt = system.split(sol.q)
            v = system.model.bending_shapes(y) @ qb
            phi = system.model.torsion_shapes(y) @ qt
            axes[0].plot(y, 100 * v / case.geometry.semispan_m, style, label=curvature)
            axes[1].plot(y, np.degrees(phi), style, label=curvature)
            rows.append(
                {
                    "figure": number.replace("_", "."),
                    "alpha_deg": alpha_deg,
                    "curvature": curvature,
                    "tip_bending_pct": sol.tip_bending_pct(case.geometry.semispan_m),
                    "tip_twist_deg": math.degrees(sol.tip_twist_rad),
                    "CL": sol.CL,
                    "lift_N": sol.lift_N,
                    "iterations": sol.iterations,
                }
            )
        axes[0].set_ylabel("deflection [% span]")
        axes[1].set_ylabel("twist [deg]")
        axes[1].set_xlabel("span station y [m]")
        axes[0].set_title(f"Fig. {number.replace('_', '.')}: static, 50 m/s, {alpha_deg} deg")
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        name = f"ch5_fig{number}_static_{alpha_deg}deg.png"
        _save_fig(fig, out / name)
        figs.append(name)
    return rows


def speeds_section(case, out, figs, duration_s, datasets):
    rows = []
    numbers = ("5_3", "5_4", "5_5", "5_6", "5_7")
    for number, (speed, alpha_deg) in zip(numbers, SPEEDS_ALPHAS, strict=True):
        _, result, wall = _march(case, speed, alpha_deg, duration_s)
        ds = result.dataset
        datasets[("free", speed)] = ds
        _write_nc(ds, out / f"free_{int(speed)}.nc")
        row = _row(f"fig {number.replace('_', '.')}", speed, alpha_deg, result, wall)
        row["bending_twist_phase_deg"] = _phase(ds, row["frequency_rad_s"])
        rows.append(row)
        name = f"ch5_fig{number}_{int(speed)}ms.png"
        _tip_plot(
            out / name,
            f"Fig. {number.replace('_', '.')}: {speed:g} m/s, {alpha_deg} deg, 0.5 deg twist kick",
            [("", ds, "k-")],
        )
        figs.append(name)
        print(f"  {speed:g} m/s: growth {row['growth_rate_1_s']}, {wall:.0f} s", flush=True)
    ds = datasets[("free", 125.0)]
    _coordinates_plot(out / "ch5_fig5_8_q_125ms.png", "Fig. 5.8: q at 125 m/s", ds, "q", "m", "rad")
    _coordinates_plot(
        out / "ch5_fig5_9_qdot_125ms.png", "Fig. 5.9: qdot at 125 m/s", ds, "qdot", "m/s", "rad/s"
    )
    figs += ["ch5_fig5_8_q_125ms.png", "ch5_fig5_9_qdot_125ms.png"]
    return rows


def _phase(ds, omega):
    if omega is None or omega <= 0:
        return None
    t = ds["time"].values
    late = t >= 0.4 * t[-1]

    def angle(x):
        x = x[late] - x[late].mean()
        return np.angle(np.sum(x * np.exp(-1j * omega * t[late])))

    return float(
        np.degrees(angle(ds["tip_bending_pct"].values) - angle(ds["tip_twist_rad"].values)) % 360.0
    )


def gains_section(coarse, duration_s, quick):
    rows = []
    speeds = (125.0,) if quick else (100.0, 125.0, 150.0)
    conventions = ("thesis",) if quick else CONVENTIONS
    for speed in speeds:
        _, free, wall = _march(coarse, speed, ALPHA_OF[speed], duration_s)
        rows.append(_row("open loop", speed, ALPHA_OF[speed], free, wall, fit_fraction=0.6))
        for gains in THESIS_GAINS:
            for convention in conventions:
                controller = (gains[0], gains[1], convention, 0.0)
                _, result, wall = _march(
                    coarse, speed, ALPHA_OF[speed], duration_s, controller=controller
                )
                row = _row(
                    "gains",
                    speed,
                    ALPHA_OF[speed],
                    result,
                    wall,
                    controller=controller,
                    fit_fraction=0.6,
                )
                row["thesis_says_suppressed"] = THESIS_SUPPRESSED.get((gains, speed))
                rows.append(row)
                print(
                    f"  {speed:g} m/s {gains} {convention}: ratio "
                    f"{row['twist_amplitude_ratio_last_first']}, beta {row['max_aileron_deg']:.2f}"
                    f" deg, {wall:.0f} s",
                    flush=True,
                )
    return rows


def suppression_section(case, out, figs, duration_s, on_s, datasets):
    rows = []
    cases = (
        ("5_10", (-5.0, 50.0), 100.0),
        ("5_11", (-5.0, 50.0), 125.0),
        ("5_12", (-5.0, 50.0), 150.0),
        ("5_13", (-1.0, 1000.0), 125.0),
        ("5_14", (-1.0, 1000.0), 150.0),
    )
    for number, gains, speed in cases:
        controller = (gains[0], gains[1], "thesis", on_s)
        _, result, wall = _march(case, speed, ALPHA_OF[speed], duration_s, controller=controller)
        ds = result.dataset
        _write_nc(ds, out / f"control_{int(speed)}_{int(gains[0])}_{int(gains[1])}.nc")
        row = _row(
            f"fig {number.replace('_', '.')}",
            speed,
            ALPHA_OF[speed],
            result,
            wall,
            controller=controller,
            fit_fraction=(on_s + 0.25, ds["time"].values[-1]),
        )
        row["thesis_says_suppressed"] = THESIS_SUPPRESSED[(gains, speed)]
        rows.append(row)
        name = f"ch5_fig{number}_{int(speed)}ms_gains_{int(gains[0])}_{int(gains[1])}.png"
        _control_plot(
            out / name,
            f"Fig. {number.replace('_', '.')}: {speed:g} m/s, gains {gains} (thesis convention), "
            f"on at {on_s:g} s",
            datasets[("free", speed)],
            ds,
            on_s,
        )
        figs.append(name)
        print(
            f"  {number} {speed:g} m/s: growth {row['growth_rate_1_s']}, {wall:.0f} s", flush=True
        )
    return rows


def gust_section(case, out, figs, duration_s):
    rows = []
    speed, alpha_deg = 50.0, 5.9
    probe = AeroelasticSystem(case, speed_m_s=speed, alpha_rad=math.radians(alpha_deg))
    gust = make_gust(
        "random",
        max_velocity_m_s=GUST_MAX_M_S,
        speed_m_s=speed,
        dt_s=probe.dt_s,
        seed=GUST_SEED,
        start_s=0.0,
    )
    still = Disturbance()
    runs = {}
    for label, g, controller in (
        ("no gust", None, None),
        ("gust", gust, None),
        ("gust, gains (-1, 1000)", gust, (-1.0, 1000.0, "thesis", 0.0)),
        ("gust, gains (-10, 0)", gust, (-10.0, 0.0, "thesis", 0.0)),
    ):
        _, result, wall = _march(
            case, speed, alpha_deg, duration_s, controller=controller, gust=g, kick=still
        )
        ds = result.dataset
        runs[label] = ds
        row = _row(label, speed, alpha_deg, result, wall, controller=controller)
        late = ds["time"].values >= 0.2 * ds["time"].values[-1]
        row["rms_bending_pct"] = float(np.std(ds["tip_bending_pct"].values[late]))
        row["rms_twist_deg"] = float(np.degrees(np.std(ds["tip_twist_rad"].values[late])))
        row["max_gust_m_s"] = float(np.max(np.abs(ds["gust_velocity_m_s"].values)))
        rows.append(row)
        print(
            f"  gust {label}: rms bending {row['rms_bending_pct']:.4f} %, twist "
            f"{row['rms_twist_deg']:.4f} deg, {wall:.0f} s",
            flush=True,
        )
    specs = (
        (
            "5_20",
            "Fig. 5.20: 50 m/s, with and without random gust (2.5 m/s max)",
            [("no gust", runs["no gust"], "k--"), ("gust", runs["gust"], "b-")],
        ),
        (
            "5_21",
            "Fig. 5.21: gust, with and without control, gains (-1, 1000)",
            [
                ("no control", runs["gust"], "k--"),
                ("control", runs["gust, gains (-1, 1000)"], "b-"),
            ],
        ),
        (
            "5_22",
            "Fig. 5.22: gust, with and without control, gains (-10, 0)",
            [("no control", runs["gust"], "k--"), ("control", runs["gust, gains (-10, 0)"], "b-")],
        ),
    )
    for number, title, series in specs:
        name = f"ch5_fig{number}_gust.png"
        _tip_plot(out / name, title, series)
        figs.append(name)
    return rows


def _write_nc(ds, path):
    path.parent.mkdir(parents=True, exist_ok=True)
    write_dataset_atomic(ds, path)


# ---------------------------------------------------------------------------------- summary
def _fmt(value, spec=".4g"):
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def _markdown(summary) -> str:
    lines = [
        f"# Thesis chapter 5 study ({summary['mode']})",
        "",
        f"Case: {summary['case']}; total wall time {summary['wall_s']:.0f} s.",
        "",
    ]
    lines += [
        "## Figs. 5.1-5.2: static, 50 m/s",
        "",
        "| fig | alpha [deg] | structure | tip bending [% span] | tip twist [deg] | CL |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in summary["static"]:
        lines.append(
            f"| {r['figure']} | {r['alpha_deg']} | {r['curvature']} | "
            f"{r['tip_bending_pct']:.3f} | {r['tip_twist_deg']:.4f} | {r['CL']:.4f} |"
        )
    header = (
        "| run | V [m/s] | alpha [deg] | control | growth [1/s] | freq [rad/s] | zeta | "
        "amp last/first | max aileron [deg] | completed |"
    )
    sep = "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"

    def table(rows, extra=None):
        out = [header, sep]
        for r in rows:
            c = r["control"]
            ctl = (
                "-"
                if c is None
                else f"({c['g1']:g}, {c['g2']:g}) {c['convention']} @{c['on_s']:g}s"
            )
            if extra and r.get(extra) is not None:
                ctl += f"; thesis: {'suppressed' if r[extra] else 'not suppressed'}"
            out.append(
                f"| {r['run']} | {r['speed_m_s']:g} | {r['alpha_deg']:g} | {ctl} | "
                f"{_fmt(r['growth_rate_1_s'], '+.3f')} | {_fmt(r['frequency_rad_s'], '.2f')} | "
                f"{_fmt(r['damping_ratio'], '+.4f')} | "
                f"{_fmt(r['twist_amplitude_ratio_last_first'], '.3f')} | "
                f"{r['max_aileron_deg']:.3f} | {_fmt(r['completed'])} |"
            )
        return out

    lines += ["", "## Figs. 5.3-5.7: free response after a 0.5 deg tip-twist kick", ""]
    lines += table(summary["speeds"])
    lines += [
        "",
        "Bending-twist phase at the fitted frequency [deg]: "
        + ", ".join(
            f"{r['speed_m_s']:g} m/s: {_fmt(r.get('bending_twist_phase_deg'), '.0f')}"
            for r in summary["speeds"]
        ),
        "",
    ]
    lines += ["## Gain conventions (coarse lattice, loop closed at t = 0)", ""]
    lines += table(summary["gains"], "thesis_says_suppressed")
    lines += ["", "## Figs. 5.10-5.14: suppression (thesis convention)", ""]
    lines += table(summary["suppression"], "thesis_says_suppressed")
    lines += [
        "",
        "## Figs. 5.20-5.22: random gust at 50 m/s",
        "",
        "| run | rms bending [% span] | rms twist [deg] | max aileron [deg] | max gust [m/s] |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in summary["gusts"]:
        lines.append(
            f"| {r['run']} | {r['rms_bending_pct']:.4f} | {r['rms_twist_deg']:.4f} | "
            f"{r['max_aileron_deg']:.3f} | {r['max_gust_m_s']:.3f} |"
        )
    lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse lattice, short runs")
    parser.add_argument("--out", type=Path, default=HERE / "out", help="output folder")
    parser.add_argument("--docs-img", action="store_true", help="copy PNGs to docs/img/")
    parser.add_argument(
        "--sections",
        default="static,speeds,gains,suppression,gusts",
        help="comma-separated subset of the sections",
    )
    args = parser.parse_args(argv)
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    sections = set(args.sections.split(","))
    coarse = load_case("luton1991", COARSE)
    case = coarse if args.quick else load_case("luton1991")
    duration = 0.8 if args.quick else 2.0
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    figs: list[str] = []
    datasets: dict = {}
    summary = {
        "mode": "quick" if args.quick else "full",
        "case": case.name,
        "overrides": COARSE if args.quick else [],
        "gain_sweep_overrides": COARSE,
        "duration_s": duration,
        "static": [],
        "speeds": [],
        "gains": [],
        "suppression": [],
        "gusts": [],
    }
    t0 = time.perf_counter()
    if "static" in sections:
        print("static (figs 5.1-5.2)", flush=True)
        summary["static"] = static_section(case, out, figs)
    if "speeds" in sections or "suppression" in sections:
        print("free responses (figs 5.3-5.9)", flush=True)
        summary["speeds"] = speeds_section(case, out, figs, duration, datasets)
    if "gains" in sections:
        print("gain conventions", flush=True)
        summary["gains"] = gains_section(coarse, 0.6 if args.quick else 1.2, args.quick)
    if "suppression" in sections:
        print("suppression (figs 5.10-5.14)", flush=True)
        on_s = 0.3 if args.quick else 0.8
        summary["control_on_s"] = on_s
        summary["suppression"] = suppression_section(case, out, figs, duration, on_s, datasets)
    if "gusts" in sections:
        print("gusts (figs 5.20-5.22)", flush=True)
        summary["gusts"] = gust_section(case, out, figs, duration)
    summary["wall_s"] = time.perf_counter() - t0
    summary["figures"] = figs
    _atomic(
        out / "summary.json",
        lambda tmp: Path(tmp).write_text(json.dumps(summary, indent=2, default=float)),
    )
    _atomic(out / "summary.md", lambda tmp: Path(tmp).write_text(_markdown(summary)))
    if args.docs_img:
        img = ROOT / "docs" / "img"
        img.mkdir(parents=True, exist_ok=True)
        for name in figs:
            shutil.copyfile(out / name, img / name)
    print(f"wrote {len(figs)} figures and the summary to {out} in {summary['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
