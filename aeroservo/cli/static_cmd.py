"""``aeroservo static``: static aeroelastic equilibrium (thesis section 4.3)."""

from __future__ import annotations

import math

import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import emit_or_show

__all__ = ["static", "static_summary"]

StaticMethodOpt = opt.option(str, "--method", "Iteration: newton or fixed-point (the thesis's).")


def static_summary(
    case,
    speed_m_s: float,
    alpha_deg: float,
    *,
    nonlinear: bool,
    method: str,
    trim_lift_N: float | None = None,
) -> dict:
    """Solve the static equilibrium; a plain dict with the keys of ``--json``."""
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.coupled.trim import trim_alpha

    curvature = "nonlinear" if nonlinear else "linear"

    def make(alpha_rad: float):
        return AeroelasticSystem(
            case, speed_m_s=speed_m_s, alpha_rad=alpha_rad, curvature=curvature
        )

    if trim_lift_N is None:
        alpha_rad = math.radians(alpha_deg)
        sol = solve_static(make(alpha_rad), method=method)
    else:
        alpha_rad, sol = trim_alpha(
            make, trim_lift_N, alpha0_rad=math.radians(alpha_deg), method=method
        )
    span = case.geometry.semispan_m
    return {
        "case": case.name,
        "speed_m_s": speed_m_s,
        "alpha_deg": math.degrees(alpha_rad),
        "curvature": curvature,
        "tip_bending_pct": 100.0 * sol.tip_bending_m / span,
        "tip_bending_m": sol.tip_bending_m,
        "tip_twist_deg": math.degrees(sol.tip_twist_rad),
        "CL": sol.CL,
        "lift_N": sol.lift_N,
        "iterations": sol.iterations,
        "converged": sol.converged,
        "residual_N": sol.residual_N,
        "method": sol.method,
        "q": dict(zip(make(alpha_rad).model.labels, sol.q.tolist(), strict=True)),
    }


@opt.case_command
def static(
    case: opt.CaseRef,
    speed: opt.SpeedOpt,
    alpha_deg: opt.TrimStartAlphaDegOpt = 0.0,
    nonlinear: opt.NonlinearOpt = False,
    method: StaticMethodOpt = "newton",
    trim_lift_N: opt.TrimLiftOpt = None,
    *,
    as_json: bool = False,
) -> None:
    """Static aeroelastic equilibrium: tip bending [% span], tip twist [deg], CL."""
    summary = static_summary(
        case.load(), speed, alpha_deg, nonlinear=nonlinear, method=method, trim_lift_N=trim_lift_N
    )
    emit_or_show(summary, as_json, _show)


def _show(summary: dict) -> None:
    state = "converged" if summary["converged"] else "NOT converged"
    typer.echo(
        f"{summary['case']} at {summary['speed_m_s']:g} m/s, alpha {summary['alpha_deg']:.4g} deg "
        f"({summary['curvature']}): tip bending {summary['tip_bending_pct']:.3f} % span, "
        f"tip twist {summary['tip_twist_deg']:.4f} deg, CL {summary['CL']:.4f}, "
        f"lift {summary['lift_N']:.1f} N ({state} in {summary['iterations']} iterations)"
    )
