"""``aeroservo identify``: a linear model identified from the nonlinear march (ERA)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import check_angle_deg, check_speed, emit_or_show
from aeroservo.errors import ArgumentError
from aeroservo.progress import progress_display

__all__ = ["identify", "identify_summary"]

#: Hankel singular values reported in the JSON (the order is read off the first ones).
N_REPORTED_SV = 20

IdentifiedOrderOpt = opt.option(
    int | None,
    "--order",
    "Model order [states]; default: Hankel singular values above 1e-3 of the largest.",
)
ExcitationsOpt = opt.option(
    str,
    "--excitations",
    "Comma list of tip_twist (0.2 deg release), tip_bending (5 cm release), aileron_pulse "
    "(0.2 deg, one step).",
)
IdentifiedOutOpt = opt.option(Path | None, "--out", "Save the identified model (.npz).")


def _parse_excitations(text: str) -> tuple[str, ...]:
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.linear.simid import EXCITATIONS

    names = tuple(p.strip() for p in text.split(",") if p.strip())
    for name in names:
        if name not in EXCITATIONS:
            raise ArgumentError(
                f"--excitations: {name!r} is not known; choose from {sorted(EXCITATIONS)}"
            )
    if not names:
        raise ArgumentError(f"--excitations = {text!r}: give one or more of {sorted(EXCITATIONS)}")
    return names


def identify_summary(
    case,
    speed_m_s: float,
    alpha_deg: float,
    *,
    order: int | None = None,
    duration_s: float = 2.0,
    excitations: tuple[str, ...] | None = None,
    nonlinear: bool = False,
    out: Path | None = None,
    progress=None,
) -> dict:
    """Identify the model; a plain dict with the keys of ``--json``.

    ``progress`` (:data:`aeroservo.progress.ProgressCallback`, optional) is called as
    ``progress("identification run i/n", step, n_steps)`` during each run's march.
    """
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.linear.simid import SimIdSettings, identify_from_simulator

    check_speed(speed_m_s)
    check_angle_deg(alpha_deg)
    if order is not None and order < 1:
        raise ArgumentError(f"--order = {order!r}: must be an integer >= 1")
    kwargs = {"duration_s": duration_s, "order": order}
    if excitations is not None:
        kwargs["excitations"] = excitations
    settings = SimIdSettings(**kwargs)
    curvature = "nonlinear" if nonlinear else "linear"

    def per_run(i, n_runs, k, total):
        progress(f"identification run {i + 1}/{n_runs}", k, total)

    result = identify_from_simulator(
        case,
        speed_m_s=speed_m_s,
        alpha_rad=math.radians(alpha_deg),
        settings=settings,
        curvature=curvature,
        progress=None if progress is None else per_run,
    )
    if out is not None:
        # imported here, not at the top: the CLI's start (every command registered) stays fast
        from aeroservo.config import case_to_toml
        from aeroservo.lti.statespace_io import save_statespace

        save_statespace(
            out,
            result.system,
            metadata={
                "source": "aeroservo identify (ERA on nonlinear march responses)",
                "case": case.name,
                "speed_m_s": speed_m_s,
                "alpha_deg": alpha_deg,
                "curvature": curvature,
                "excitations": list(result.excitations),
                "case_toml": case_to_toml(case),
            },
        )
    sv = np.asarray(result.singular_values)
    return {
        "case": case.name,
        "speed_m_s": speed_m_s,
        "alpha_deg": alpha_deg,
        "n_states": result.order,
        "dt_s": result.dt_s,
        "eigenvalues": [m.as_dict() for m in result.dominant_modes],
        "all_eigenvalues": [m.as_dict() for m in result.modes],
        "hankel_singular_values": (sv[:N_REPORTED_SV] / sv[0]).tolist(),
        "hankel_singular_values_note": "relative to the largest, RMS-scaled outputs and columns",
        "inputs": list(result.system.input_labels),
        "outputs": list(result.system.output_labels),
        "n_runs": result.n_runs,
        "wall_s": result.wall_s,
        "out": None if out is None else str(out),
    }


@opt.case_command
def identify(
    case: opt.CaseRef,
    speed: opt.SpeedOpt,
    alpha_deg: opt.AlphaDegOpt = 0.0,
    order: IdentifiedOrderOpt = None,
    duration_s: opt.MarchDurationOpt = 2.0,
    excitations: ExcitationsOpt = "tip_twist,tip_bending,aileron_pulse",
    nonlinear: opt.NonlinearOpt = False,
    out: IdentifiedOutOpt = None,
    *,
    as_json: bool = False,
) -> None:
    """Identify a discrete linear model from released and aileron-pulsed marches (ERA)."""
    wing = case.load()
    with progress_display(json_output=as_json) as progress:
        summary = identify_summary(
            wing,
            speed,
            alpha_deg,
            order=order,
            duration_s=duration_s,
            excitations=_parse_excitations(excitations),
            nonlinear=nonlinear,
            out=out,
            progress=progress,
        )
    emit_or_show(summary, as_json, _show)


def _show(summary: dict) -> None:
    typer.echo(
        f"{summary['case']} at {summary['speed_m_s']:g} m/s, alpha {summary['alpha_deg']:g} deg: "
        f"{summary['n_states']} states, dt {1e3 * summary['dt_s']:.3f} ms, "
        f"{summary['n_runs']} marches in {summary['wall_s']:.1f} s"
    )
    for mode in summary["eigenvalues"]:
        typer.echo(
            f"  {mode['frequency_rad_s']:9.3f} rad/s  zeta {mode['damping_ratio']:+.4f}  "
            f"participation {mode['participation']:.3f}"
        )
