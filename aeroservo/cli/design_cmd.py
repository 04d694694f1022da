"""``aeroservo design``: design a flutter-suppression controller, certified on full order."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Annotated

import typer

from aeroservo.cli.common import CaseArg, JsonOpt, SetOpt, emit_json, load_case

__all__ = ["design"]


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def design(
    case: CaseArg,
    spec: Annotated[
        str,
        typer.Option(
            "--spec",
            help="Design spec: preset (velocity-multipoint, static-two-sensor) or TOML path.",
        ),
    ] = "velocity-multipoint",
    out: Annotated[
        Path | None, typer.Option("--out", help="Controller file to write (JSON, SI gains).")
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
    result = design_controller(load_case(case, overrides), spec)
    payload = result.to_json()
    controller = dict(result.controller)
    controller["design"] = {
        **controller["design"],
        "results": {
            k: payload[k]
            for k in (
                "min_damping_ratio",
                "flutter_branch_min_damping_ratio",
                "spectral_radius_max",
                "gain_margin_db",
                "phase_margin_deg",
                "requirements",
                "design_speeds_m_s",
            )
        },
    }
    if out is not None:
        _write_atomic(out, json.dumps(controller, indent=1, default=str) + "\n")
    if as_json:
        emit_json(payload)
        return
    typer.echo(f"structure {payload['structure']}, gains {payload['gains']}")
    typer.echo(f"design speeds [m/s]: {[round(v, 1) for v in payload['design_speeds_m_s']]}")
    for row in payload["requirements"]:
        mark = "met" if row["passed"] else f"NOT met (short by {row['shortfall']:.4g})"
        typer.echo(
            f"  {row['name']}: required {row['required']}, measured {row['measured']} -> {mark}"
        )
