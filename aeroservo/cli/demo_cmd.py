"""``aeroservo demo``: the whole chain on the built-in thesis wing, end to end.

The workflow is :func:`aeroservo.demo.run_demo` (structure, statics, open-loop flutter, two
laws designed, certified, verified and reported); this command parses, calls it under a
progress display, and prints its result. Results go to ``--out`` (default ``demo_out/``):
``velocity/`` and ``lqg/`` (controller.json, netCDF runs, report.html, report.json, a Rerun
recording of the runs ``runs.rrd``), the open-loop V-g/V-omega PNGs and ``summary.json``.
"""

from __future__ import annotations

import math
from pathlib import Path

import typer

from aeroservo import signals
from aeroservo.cli import options as opt
from aeroservo.cli.common import emit_json

__all__ = ["demo", "print_demo"]

OutOpt = opt.option(Path, "--out", "Directory for the demo's results (created).")
DurationOpt = opt.option(float, "--duration-s", "Simulated time of each march [s].", min=0.2)
ChainWorkersOpt = opt.option(
    int | None,
    "--workers",
    "Worker processes for the two laws' chains (default: one per core, at most 2; 0: one "
    "after the other in this process).",
    min=0,
)


def _fmt(v, unit):
    return "none in range" if v is None else f"{v:.1f} {unit}"


def _print_statics(statics, console) -> None:
    for row in statics:
        lin, nonlin = row["linear"], row["nonlinear"]
        console.print(
            f"alpha {row['alpha_deg']:4.1f} deg: tip bending {lin['tip_bending_pct']:6.2f} % "
            f"(nonlinear {nonlin['tip_bending_pct']:6.2f} %), tip twist "
            f"{lin['tip_twist_deg']:.3f} deg, CL {lin['CL']:.3f}"
        )


def _print_flutter(summary, console) -> None:
    uv, pk = summary["uvlm_linear"], summary["pk"]
    console.print(
        f"UVLM linear models: flutter {_fmt(uv['flutter_speed_m_s'], 'm/s')} at "
        f"{_fmt(uv['flutter_frequency_rad_s'], 'rad/s')}, divergence "
        f"{_fmt(uv['divergence_speed_m_s'], 'm/s')} (lift {uv['trim_lift_N']:.0f} N)"
    )
    console.print(
        f"strip-theory p-k:   flutter {pk['flutter_speed_m_s']:.1f} m/s at "
        f"{pk['flutter_frequency_rad_s']:.2f} rad/s, divergence "
        f"{pk['divergence_speed_m_s']:.1f} m/s"
    )


def _print_chain(part: dict, console) -> None:
    name, d, v = part["name"], part["design"], part["verification"]
    cl = d["closed_loop_flutter_speed_m_s"]
    console.print(
        f"{name}: closed-loop flutter "
        + (
            f"{cl:.1f} m/s"
            if cl is not None
            else f"none up to {d['closed_loop_searched_to_m_s']:.1f} m/s"
        )
        + f" (open loop {d['open_loop_flutter_speed_m_s']:.1f}); flutter-branch zeta >= "
        f"{d['flutter_branch_min_damping_ratio']:.3f}, every mode >= {d['min_damping_ratio']:.4f}, "
        f"GM {d['gain_margin_db']:.1f} dB, PM {d['phase_margin_deg']:.0f} deg"
    )
    for row in d["requirements"]:
        if not row["passed"]:
            console.print(
                f"  not met: {row['name']} = {row['measured']:.4g} (required {row['required']})"
            )
    for run in v["runs"]:
        zl, zn = run["linear_damping_ratio"], run["nonlinear_damping_ratio"]
        fit = (
            ""
            if zn is None
            else f", zeta march {zn:+.4f} / linear "
            + ("(none paired)" if zl is None else f"{zl:+.4f}")
        )
        console.print(
            f"  {run['name']}{fit}, aileron {run['max_aileron_deg']:.2f} deg: "
            + ("pass" if run["passed"] else "FAIL")
        )
    for row in part["gusts"]:
        march = row["nonlinear"]
        rbm = signals.ROOT_BENDING_MOMENT
        o, c = march["rms_open"].get(rbm, math.nan), march["rms_closed"].get(rbm, math.nan)
        tw = march["ratio"].get(signals.TIP_TWIST)
        console.print(
            f"  gust {row['speed_m_s']:g} m/s ({row['gust']}): RMS root bending moment "
            f"{o:.1f} -> {c:.1f} N m ({100 * (c / o - 1.0):+.0f} %), "
            f"RMS tip twist {100 * ((tw if tw is not None else math.nan) - 1.0):+.0f} %"
        )
    console.print(f"  report: {part['report_html']}")


def print_demo(result, console, *, modes_table: bool = True) -> None:
    """Print a :class:`aeroservo.demo.DemoResult` step by step (the command's output).

    Parameters
    ----------
    result : DemoResult
    console : rich.console.Console
    modes_table : bool
        Print the structure's modes table (closed forms beside the beam FE) to stdout.
    """
    from aeroservo.cli.modes_cmd import modal_summary, print_modes_table

    summary = result.summary
    console.rule("1. structure")
    if modes_table:
        print_modes_table(modal_summary(result.case))
    console.rule("2. static aeroelastic equilibrium, 50 m/s")
    _print_statics(result.statics, console)
    console.rule("3. open-loop flutter boundary: linear UVLM models (constant lift), p-k")
    _print_flutter(summary, console)
    if not result.laws:
        return
    console.rule("4-6. two laws: design, certify, closed-loop flutter, verify, report")
    console.print(
        "two-gain law: verified at "
        + ", ".join(f"{v:g}" for v in result.verify_speeds_m_s)
        + f" m/s; LQG: verified at {result.gust_speed_m_s:g} m/s and in a von Karman gust there"
    )
    for part in result.laws.values():
        _print_chain(part, console)
    console.print(
        f"results in {result.out_dir}/: velocity/ and lqg/ (report.html, controller.json, runs, "
        f"runs.rrd), flutter PNGs, summary.json ({summary['seconds']:.0f} s)"
    )


def demo(
    out: OutOpt = Path("demo_out"),
    duration_s: DurationOpt = 1.0,
    workers: ChainWorkersOpt = None,
    json_output: opt.JsonOpt = False,
) -> None:
    """The whole chain on the built-in thesis wing (luton1991), in a few minutes.

    Structure modes [rad/s], static equilibrium at 50 m/s, the open-loop flutter boundary
    [m/s], a two-gain law optimised over the speed envelope and an LQG, each certified on
    full-order models (margins [dB, deg]) with its closed-loop flutter speed [m/s], flown in
    the nonlinear march beside the linear prediction, and one HTML clearance report per law.
    Writes under --out.
    """
    from rich.console import Console

    from aeroservo.demo import run_demo
    from aeroservo.progress import progress_display

    console = Console(stderr=True, quiet=json_output)
    with progress_display(json_output=json_output) as progress:
        result = run_demo(out, duration_s=duration_s, workers=workers, progress=progress)
    print_demo(result, console, modes_table=not json_output)
    if not result.laws:
        raise typer.Exit(1)
    if json_output:
        emit_json(result.summary)
