"""``aeroservo aero``: rigid-wing vortex-lattice loads (steady, optionally an impulsive start)."""

from __future__ import annotations

import math

import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import emit_or_show
from aeroservo.errors import ArgumentError
from aeroservo.progress import progress_display, stage_callback

__all__ = ["aero", "aero_summary"]

#: Half-width of the incidence pair for the lift slope [rad]; CL is linear in alpha to
#: O(alpha^2) relative on a flat plate, so the central difference is exact to ~1e-8.
_ALPHA_STEP_RAD = 1.0e-4

RigidAlphaDegOpt = opt.option(float, "--alpha-deg", "Angle of attack of the rigid wing [deg].")
ImpulsiveStepsOpt = opt.option(
    int, "--steps", "Unsteady steps after an impulsive start [-] (0: steady)."
)


def aero_summary(case, speed_m_s: float, alpha_deg: float, n_steps: int = 0, progress=None) -> dict:
    """Steady loads of the rigid wing and, with ``n_steps > 0``, an impulsive-start history.

    Parameters
    ----------
    case : WingCase
    speed_m_s, alpha_deg : float
        Freestream speed [m/s] and angle of attack of the undeformed wing [deg].
    n_steps : int
        Unsteady steps after an impulsive start (0: steady only).
    progress : ProgressCallback, optional
        ``progress("march", k, n_steps)`` after each unsteady step
        (:mod:`aeroservo.progress`).

    Returns
    -------
    dict
        The keys of ``--json``: ``CL``, ``CL_alpha_per_rad``, ``CM_ea``,
        ``spanwise_lift_N_per_m``, ``y_m`` (and ``history`` with ``time_s`` and ``CL``).
    """
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.aero import UVLM

    if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 0:
        raise ArgumentError(f"--steps={n_steps!r} must be an integer >= 0")
    if not (math.isfinite(alpha_deg) and abs(alpha_deg) < 90.0):
        raise ArgumentError(f"--alpha-deg={alpha_deg!r} must be finite with |alpha| < 90 [deg]")
    if not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise ArgumentError(f"--speed={speed_m_s!r} must be a finite number > 0 [m/s]")
    alpha_rad = math.radians(alpha_deg)
    model = UVLM.from_case(case, speed_m_s, alpha_rad)
    steady = model.solve_steady()
    up = UVLM.from_case(case, speed_m_s, alpha_rad + _ALPHA_STEP_RAD).solve_steady().CL
    down = UVLM.from_case(case, speed_m_s, alpha_rad - _ALPHA_STEP_RAD).solve_steady().CL
    out = {
        "case": case.name,
        "speed_m_s": speed_m_s,
        "alpha_deg": alpha_deg,
        "root": model.planform.root,
        "area_m2": model.planform.area_m2,
        "CL": steady.CL,
        "CL_alpha_per_rad": (up - down) / (2.0 * _ALPHA_STEP_RAD),
        "CM_ea": steady.CM_ea,
        "lift_N": steady.loads.lift_N,
        "spanwise_lift_N_per_m": steady.loads.lift_N_per_m,
        "y_m": steady.loads.y_m,
    }
    if n_steps > 0:
        kin = model.rigid_kinematics()
        per_step = stage_callback(progress, "march")
        _, sols = model.run(
            kin, n_steps, progress=None if per_step is None else lambda k: per_step(k + 1, n_steps)
        )
        out["dt_s"] = model.dt_s
        out["history"] = {"time_s": [s.t_s for s in sols], "CL": [s.CL for s in sols]}
    return out


@opt.case_command
def aero(
    case: opt.CaseRef,
    speed: opt.SpeedOpt,
    alpha_deg: RigidAlphaDegOpt = 0.0,
    steps: ImpulsiveStepsOpt = 0,
    *,
    as_json: bool = False,
) -> None:
    """Rigid-wing vortex-lattice loads: CL [-], lift slope [1/rad], CM about the elastic axis."""
    with progress_display(json_output=as_json) as progress:
        summary = aero_summary(case.load(), speed, alpha_deg, steps, progress=progress)
    emit_or_show(summary, as_json, _show)


def _show(summary: dict) -> None:
    typer.echo(
        f"{summary['case']} rigid wing ({summary['root']} root) at {summary['speed_m_s']:g} m/s, "
        f"alpha {summary['alpha_deg']:g} deg: CL {summary['CL']:.4f}, CL_alpha "
        f"{summary['CL_alpha_per_rad']:.4f} /rad, CM_ea {summary['CM_ea']:.4f}, "
        f"lift {summary['lift_N']:.1f} N"
    )
    if "history" in summary:
        h = summary["history"]
        typer.echo(
            f"impulsive start: {len(h['CL'])} steps of {summary['dt_s'] * 1e3:.3f} ms, "
            f"CL {h['CL'][0]:.4f} -> {h['CL'][-1]:.4f} at t = {h['time_s'][-1]:.3f} s"
        )
