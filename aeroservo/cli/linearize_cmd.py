"""``aeroservo linearize``: discrete linear model about the static equilibrium."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import check_out_folder, emit_or_show
from aeroservo.errors import ArgumentError
from aeroservo.progress import ProgressCallback, StageProfiler, notify, progress_display

__all__ = ["linearize", "linearize_summary"]

#: The stages :func:`aeroservo.linear.linearize.linearize` enters through its ``profiler``
#: (static_equilibrium, developed_wake, wake_influence, circulation_columns,
#: geometric_columns, output_equation, assembly); the summary adds the modes.
LINEARIZE_STAGES = 7

ReducedOrderOpt = opt.option(
    int | None, "--order", "Reduce by discrete balanced truncation to this order [-]."
)
ModelOutOpt = opt.option(Path | None, "--out", "Write the model (.npz) with its metadata.")


def linearize_summary(
    case,
    speed_m_s: float,
    alpha_deg: float,
    *,
    trim_lift_N: float | None = None,
    order: int | None = None,
    out: Path | None = None,
    progress: ProgressCallback | None = None,
) -> dict:
    """Build (and optionally reduce and save) the model; a dict with the keys of ``--json``.

    ``progress(stage, done, total)`` counts the stages: the linearisation's, the modes, the
    reduction (with ``order``) and the file (with ``out``) under ``"linearize"``.
    """
    from aeroservo.linear.linearize import linearize as build

    if order is not None and order < 1:
        raise ArgumentError(f"--order = {order!r}: must be an integer >= 1")
    check_out_folder(out)
    n_stages = LINEARIZE_STAGES + 1 + (order is not None) + (out is not None)
    stages = StageProfiler(progress, "linearize", n_stages)
    stages.start()
    model = build(
        case,
        speed_m_s=speed_m_s,
        alpha_rad=math.radians(alpha_deg),
        trim_lift_N=trim_lift_N,
        profiler=stages,
    )
    with stages.stage("modes"):
        modes = model.aeroelastic_modes()
    op = model.operating_point
    summary = {
        "case": case.name,
        "speed_m_s": speed_m_s,
        "alpha_deg": math.degrees(op["alpha_rad"]),
        "n_states": model.n_states,
        "dt_s": model.dt_s,
        "time_step": _time_step_json(case, speed_m_s, model.dt_s),
        "inputs": list(model.system.input_labels),
        "outputs": list(model.system.output_labels),
        "CL": op["CL"],
        "wake_kernel": op["wake_kernel"],
        "wake_far_field_opening_angle": op["wake_far_field_opening_angle"],
        "eigenvalues": [
            {
                "frequency_rad_s": m["frequency_rad_s"],
                "damping_ratio": m["damping_ratio"],
                "growth_rate_1_s": m["growth_rate_1_s"],
            }
            for m in modes
        ],
    }
    if len(case.surfaces) > 1:  # what the surfaces can do together, before any design
        summary["surface_authority"] = _surface_authority(case, model, speed_m_s)
    system = model.system
    if order is not None:
        from aeroservo.lti.reduction import balanced_truncation
        from aeroservo.lti.tracking import damping_ratio, discrete_to_continuous

        with stages.stage("reduction"):
            red = balanced_truncation(system, order=order)
        system = red.system
        s = discrete_to_continuous(np.linalg.eigvals(np.asarray(system.A)), model.dt_s)
        keep = [v for v in s if v.imag >= 0 and abs(v) < math.pi / model.dt_s]
        keep.sort(key=abs)
        summary["reduced"] = {
            "order": red.order,
            "error_bound": red.error_bound,
            "n_unstable": red.n_unstable,
            "eigenvalues": [
                {"frequency_rad_s": float(abs(v)), "damping_ratio": float(damping_ratio(v))}
                for v in keep
            ],
        }
    if out is not None:
        with stages.stage("file"):
            if order is not None:
                from aeroservo.lti.statespace_io import save_statespace

                save_statespace(out, system, {"linear_model": op, "reduced_order": order})
            else:
                model.save(out)
        summary["out"] = str(out)
    notify(progress, "linearize", n_stages, n_stages)
    return summary


def _surface_authority(case, model, speed_m_s: float) -> dict:
    """The several-surface quasi-static authority (design.authority) for --json and the text."""
    from aeroservo.aero.gusts import design_gust_velocity_m_s
    from aeroservo.design.authority import QUASI_STATIC_GRADIENT_M, case_authority

    gust = design_gust_velocity_m_s(QUASI_STATIC_GRADIENT_M, case.flight.air_density_kg_m3)
    (auth,) = case_authority(case, [model], [speed_m_s], design_gust_m_s=gust)
    return {**auth.to_json(), "describe": auth.describe()}


def _time_step_json(case, speed_m_s: float, dt_s: float) -> dict:
    """The system's time-step choice (the model samples at it) for --json and the text."""
    from aeroservo.coupled.system import time_step_for_case

    step = time_step_for_case(case, speed_m_s).to_json()
    step["dt_s"] = dt_s
    return step


@opt.case_command
def linearize(
    case: opt.CaseRef,
    speed: opt.SpeedOpt,
    alpha_deg: opt.TrimStartAlphaDegOpt = 0.0,
    trim_lift_N: opt.TrimLiftOpt = None,
    order: ReducedOrderOpt = None,
    out: ModelOutOpt = None,
    *,
    as_json: bool = False,
) -> None:
    """Frozen-wake linear model (one UVLM step per sample): states, sample time [s], modes."""
    wing = case.load()
    with progress_display(json_output=as_json) as progress:
        summary = linearize_summary(
            wing, speed, alpha_deg, trim_lift_N=trim_lift_N, order=order, out=out, progress=progress
        )
    emit_or_show(summary, as_json, _show)


def _show(summary: dict) -> None:
    typer.echo(
        f"{summary['case']} at {summary['speed_m_s']:g} m/s, alpha {summary['alpha_deg']:.4g} deg: "
        f"{summary['n_states']} states, dt {summary['dt_s'] * 1e3:.4g} ms"
    )
    typer.echo(f"time step: {summary['time_step']['reason']}")
    for m in summary["eigenvalues"]:
        typer.echo(f"  {m['frequency_rad_s']:9.3f} rad/s  damping ratio {m['damping_ratio']:+.5f}")
    if "surface_authority" in summary:
        typer.echo(summary["surface_authority"]["describe"])
    if "reduced" in summary:
        r = summary["reduced"]
        typer.echo(f"reduced to {r['order']} states, H-inf error bound {r['error_bound']:.3e}")
    if "out" in summary:
        typer.echo(f"wrote {summary['out']}")
