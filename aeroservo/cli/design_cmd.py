"""``aeroservo design``: design a flutter-suppression controller, certified on full order."""

from __future__ import annotations

from pathlib import Path

import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import check_out_folder, emit_or_show, executor_options

__all__ = ["design"]

SpecOpt = opt.option(
    str,
    "--spec",
    "Design spec: preset (velocity-multipoint, lqg-accelerometers, static-two-sensor) or TOML "
    "path.",
)
ControllerOutOpt = opt.option(Path | None, "--out", "Controller file to write (JSON, SI gains).")
WorkDirOpt = opt.option(
    Path | None,
    "--work-dir",
    "Keep each stage's results here (open-loop point, linear models, law, the failed stage); "
    "a rerun resumes. Default with --out: OUT's name + '.design' beside it.",
)

DesignWorkersOpt = opt.workers_option(
    "the design's speeds, IPOPT starts and certificates",
    "0 or absent: serially, in this process",
)
DesignSchedulerOpt = opt.scheduler_option("the design's speeds, IPOPT starts and certificates")


@opt.case_command
def design(
    case: opt.CaseRef,
    spec: SpecOpt = "velocity-multipoint",
    out: ControllerOutOpt = None,
    work_dir: WorkDirOpt = None,
    workers: DesignWorkersOpt = None,
    scheduler: DesignSchedulerOpt = None,
    *,
    as_json: bool = False,
) -> None:
    """Optimise the spec's controller over its design speeds [m/s] and certify it on the
    full-order linear models: damping ratios, spectral radius, gain margin [dB], phase
    margin [deg] and disk margins at the actuator input, pass/fail per requirement. Exit
    status 0 when the verdict is PASS, 1 when it is FAIL (the controller file is still
    written), 2 on bad input."""
    from aeroservo.workflows.design import design_controller

    check_out_folder(out)
    from aeroservo.config import case_to_toml
    from aeroservo.controllers import save_controller
    from aeroservo.design.spec import load_spec
    from aeroservo.progress import progress_display

    executor = executor_options(workers, scheduler)
    wing = case.load()
    spec_model = load_spec(spec)
    with progress_display(json_output=as_json) as progress:
        if work_dir is None and out is not None:
            work_dir = out.with_name(out.stem + ".design")
        result = design_controller(
            wing, spec_model, progress=progress, work_dir=work_dir, executor=executor
        )
    payload = result.to_json()
    if out is not None:
        save_controller(out, result.law, case=case_to_toml(wing), design=result.file_record())
        payload["controller_file"] = str(out)
    emit_or_show(payload, as_json, lambda payload: _show(payload, result.notes))
    if str(payload.get("verdict") or "").startswith("FAIL"):
        raise SystemExit(1)  # the files are written; exit status 1: a requirement not met


def _show(payload: dict, notes) -> None:
    for note in notes:
        typer.echo(note)
    typer.echo(f"structure {payload['structure']}, gains {payload['gains']}")
    typer.echo(f"design speeds [m/s]: {[round(v, 1) for v in payload['design_speeds_m_s']]}")
    for row in payload["requirements"]:
        mark = "met" if row["passed"] else f"NOT met (short by {row['shortfall']:.4g})"
        typer.echo(
            f"  {row['name']}: required {row['required']}, measured {row['measured']} -> {mark}"
        )
    if payload.get("verdict"):
        typer.echo(f"verdict: {payload['verdict']}")
