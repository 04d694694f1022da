"""``aeroservo design``: design a flutter-suppression controller, certified on full order."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from aeroservo.cli.common import CaseArg, JsonOpt, SetOpt, emit_json, load_case

__all__ = ["design"]


def design(
    case: CaseArg,
    spec: Annotated[
        str,
        typer.Option(
            "--spec",
            help="Design spec: preset (velocity-multipoint, lqg-accelerometers, static-two-sensor) "
            "or TOML path.",
        ),
    ] = "velocity-multipoint",
    out: Annotated[
        Path | None, typer.Option("--out", help="Controller file to write (JSON, SI gains).")
    ] = None,
    work_dir: Annotated[
        Path | None,
        typer.Option(
            "--work-dir",
            help="Keep each stage's results here (open-loop point, linear models, law, the "
            "failed stage); a rerun resumes. Default with --out: OUT's name + '.design'.",
        ),
    ] = None,
    overrides: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Optimise the spec's controller over its design speeds [m/s] and certify it on the
    full-order linear models: damping ratios, spectral radius, gain margin [dB], phase
    margin [deg] and disk margins at the actuator input, pass/fail per requirement."""
    from aeroservo.errors import CaseError
    from aeroservo.workflows.design import design_controller

    if out is not None and not out.parent.is_dir():
        raise CaseError(f"--out = {str(out)!r}: folder {str(out.parent)!r} does not exist")
    from aeroservo.config import case_to_toml
    from aeroservo.controllers import save_controller
    from aeroservo.design.spec import load_spec
    from aeroservo.progress import progress_display

    wing = load_case(case, overrides)
    spec_model = load_spec(spec)
    with progress_display(json_output=as_json) as progress:
        if work_dir is None and out is not None:
            work_dir = out.with_name(out.stem + ".design")
        result = design_controller(wing, spec_model, progress=progress, work_dir=work_dir)
    payload = result.to_json()
    if out is not None:
        save_controller(out, result.law, case=case_to_toml(wing), design=result.file_record())
        payload["controller_file"] = str(out)
    if as_json:
        emit_json(payload)
        return
    for note in result.notes:
        typer.echo(note)
    typer.echo(f"structure {payload['structure']}, gains {payload['gains']}")
    typer.echo(f"design speeds [m/s]: {[round(v, 1) for v in payload['design_speeds_m_s']]}")
    for row in payload["requirements"]:
        mark = "met" if row["passed"] else f"NOT met (short by {row['shortfall']:.4g})"
        typer.echo(
            f"  {row['name']}: required {row['required']}, measured {row['measured']} -> {mark}"
        )
