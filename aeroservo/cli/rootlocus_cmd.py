"""``aeroservo rootlocus``: closed-loop eigenvalues under the thesis's velocity feedback.

The law of thesis eq. 5.1, ``beta = k (G1 vdot + G2 phidot)`` at 0.95 L, closes the loop on
the finite-difference linear model. With ``--scale`` the gain scale ``k`` runs over a grid at
one speed (:func:`aeroservo.aeroelastic.wing_gain_locus`: balanced truncation, full-model
check); with ``--speeds`` the speed runs over a grid with the gains fixed (``k = 1``,
:func:`aeroservo.aeroelastic.wing_speed_locus`). Figures: :mod:`aeroservo.figures`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import (
    check_angle_deg,
    check_out_folder,
    check_speed,
    emit_or_show,
    parse_gains,
)
from aeroservo.errors import ArgumentError
from aeroservo.progress import progress_display, stage_callback

__all__ = ["parse_grid", "rootlocus", "rootlocus_summary", "speed_locus_summary"]

LoopGainsOpt = opt.option(
    str,
    "--gains",
    "G1,G2 of beta = k (G1 vdot + G2 phidot) at 0.95 L; SI: G1 [rad/(m/s)], G2 [s] "
    "(see --gain-convention).",
)
GainLocusSpeedOpt = opt.option(float | None, "--speed", "Freestream speed [m/s] (gain locus).")
ScaleOpt = opt.option(str, "--scale", "Gain scales k [-]: start:stop:step or a comma list.")
SpeedLocusOpt = opt.option(
    str | None,
    "--speeds",
    "Speed locus instead [m/s]: start:stop:step or a comma list (gains fixed, k = 1).",
)
FullOpt = opt.option(bool, "--full", "Gain locus on the full model (no balanced truncation).")
FigureOutOpt = opt.option(Path | None, "--out", "Write the root-locus figure (PNG) here.")


def parse_grid(text: str, name: str, *, positive: bool = False) -> np.ndarray:
    """``a:b:c`` or a comma list (:func:`aeroservo.config.parse_range`): values > 0 with
    ``positive``, else >= 0."""
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.config import parse_range

    return parse_range(text, name, minimum=0.0, inclusive=not positive)


def _payload(result, alpha_deg: float, out: Path | None, plot) -> dict:
    """The result's values with the command's own keys (``alpha_deg`` after the speed);
    ``plot(result, out)`` first when ``out`` is given."""
    if out is not None:
        plot(result, out)
    values = result.to_dict()
    head = {k: values.pop(k) for k in ("case", "speed_m_s", "speeds_m_s") if k in values}
    return {**head, "alpha_deg": alpha_deg, **values, "out": None if out is None else str(out)}


def _loop_options(alpha_deg, gain_convention, curvature, actuator_time_constant_s) -> dict:
    """The keywords both loci take: the operating angle (checked), the law's convention,
    the beam's curvature and the actuator's lag."""
    return {
        "alpha_rad": math.radians(check_angle_deg(alpha_deg)),
        "gain_convention": gain_convention,
        "curvature": curvature,
        "actuator_time_constant_s": actuator_time_constant_s,
    }


def rootlocus_summary(
    case,
    speed_m_s: float,
    alpha_deg: float,
    gains: tuple[float, float],
    scales: np.ndarray,
    *,
    gain_convention: str = "si",
    curvature: str = "linear",
    reduce: bool = True,
    out: Path | None = None,
    actuator_time_constant_s: float = 0.0,
) -> dict:
    """Gain-scale root locus at one speed; a plain dict with the keys of ``--json``."""
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.aeroelastic import wing_gain_locus
    from aeroservo.figures import plot_wing_gain_locus

    check_speed(speed_m_s)
    loop = _loop_options(alpha_deg, gain_convention, curvature, actuator_time_constant_s)
    result = wing_gain_locus(case, speed_m_s, gains, scales, reduce=reduce, **loop)
    return _payload(result, alpha_deg, out, plot_wing_gain_locus)


def speed_locus_summary(
    case,
    speeds: np.ndarray,
    alpha_deg: float,
    gains: tuple[float, float],
    *,
    gain_convention: str = "si",
    curvature: str = "linear",
    out: Path | None = None,
    progress=None,
    actuator_time_constant_s: float = 0.0,
) -> dict:
    """Closed-loop eigenvalues against speed with fixed gains (``k = 1``); ``--json`` keys."""
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.aeroelastic import wing_speed_locus
    from aeroservo.figures import plot_wing_speed_locus

    loop = _loop_options(alpha_deg, gain_convention, curvature, actuator_time_constant_s)
    check_out_folder(out)
    result = wing_speed_locus(case, speeds, gains, progress=progress, **loop)
    return _payload(result, alpha_deg, out, plot_wing_speed_locus)


@opt.case_command
def rootlocus(
    case: opt.CaseRef,
    gains: LoopGainsOpt,
    speed: GainLocusSpeedOpt = None,
    alpha_deg: opt.AlphaDegOpt = 0.0,
    gain_convention: opt.GainConventionOpt = "si",
    scale: ScaleOpt = "0:10:0.1",
    speeds: SpeedLocusOpt = None,
    full: FullOpt = False,
    actuator_tau_s: opt.ActuatorTauOpt = 0.0,
    nonlinear: opt.NonlinearOpt = False,
    out: FigureOutOpt = None,
    *,
    as_json: bool = False,
) -> None:
    """Root locus of the thesis's velocity feedback on the linear model (gain scale or speed)."""
    wing = case.load()
    g = parse_gains(gains)
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.controllers.laws import GAIN_CONVENTIONS

    if gain_convention not in GAIN_CONVENTIONS:
        raise ArgumentError(
            f"--gain-convention = {gain_convention!r}: choose from {list(GAIN_CONVENTIONS)}"
        )
    curvature = "nonlinear" if nonlinear else "linear"
    if speeds is not None:
        grid = parse_grid(speeds, "--speeds", positive=True)
        with progress_display(json_output=as_json) as progress:
            summary = speed_locus_summary(
                wing,
                grid,
                alpha_deg,
                g,
                gain_convention=gain_convention,
                curvature=curvature,
                out=out,
                progress=stage_callback(progress, "linearise"),
                actuator_time_constant_s=actuator_tau_s,
            )
        emit_or_show(summary, as_json, lambda s: _show_speed_locus(s, gains, gain_convention))
        return
    if speed is None:
        raise ArgumentError("give --speed V (gain locus) or --speeds a:b:c (speed locus)")
    grid = parse_grid(scale, "--scale")
    summary = rootlocus_summary(
        wing,
        speed,
        alpha_deg,
        g,
        grid,
        gain_convention=gain_convention,
        curvature=curvature,
        reduce=not full,
        out=out,
        actuator_time_constant_s=actuator_tau_s,
    )
    emit_or_show(summary, as_json, lambda s: _show_gain_locus(s, gains, gain_convention))


def _show_speed_locus(summary: dict, gains: str, gain_convention: str) -> None:
    typer.echo(
        f"{summary['case']}, G = {gains} ({gain_convention}): min damping ratio per speed "
        + ", ".join(
            f"{v:g}: {z:+.4f}"
            for v, z in zip(summary["speeds_m_s"], summary["min_damping_ratio"], strict=True)
        )
    )


def _show_gain_locus(summary: dict, gains: str, gain_convention: str) -> None:
    ranges = summary["stabilising_scale_range"]
    typer.echo(
        f"{summary['case']} at {summary['speed_m_s']:g} m/s, G = {gains} ({gain_convention}): "
        "open-loop min "
        f"damping {summary['min_damping_ratio'][0]:+.4f}; stable for k in "
        + (", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in ranges) if ranges else "none of the grid")
    )
