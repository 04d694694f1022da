"""``aeroservo case show``: print a resolved case as TOML; ``aeroservo case list``: the presets."""

from __future__ import annotations

import json

import typer

from aeroservo.cli import options as opt

__all__ = ["list_cases", "show"]


@opt.case_command
def show(case: opt.CaseRef) -> None:
    """Print the resolved case (preset or file, with --set overrides applied) as TOML.

    All values are SI (lengths m, masses kg, stiffnesses N m^2, density kg/m^3); the only
    degrees are the aileron limits (*_deg, *_deg_s). The output loads back to the same case.
    """
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.config import case_to_toml

    typer.echo(case_to_toml(case.load()), nl=False)


def list_cases(as_json: opt.JsonOpt = False) -> None:
    """List the built-in presets: name, semi-span [m], root chord [m], air density [kg/m^3],
    gravity, aileron, and the first line of the preset's description (its source)."""
    from aeroservo.config import list_presets, preset_path
    from aeroservo.config import load_case as load

    rows = []
    for name in list_presets():
        case = load(name)
        first = next(
            (
                line.lstrip("# ").strip()
                for line in preset_path(name).read_text().splitlines()
                if line.startswith("#")
            ),
            "",
        )
        rows.append(
            {
                "name": name,
                "semispan_m": case.geometry.semispan_m,
                "root_chord_m": case.geometry.root_chord_m,
                "air_density_kg_m3": case.flight.air_density_kg_m3,
                "gravity": case.flight.gravity,
                "aileron": "aileron" in case.surface_names,
                "surfaces": list(case.surface_names),
                "description": first,
            }
        )
    if as_json:
        typer.echo(json.dumps({"presets": rows}))
        return
    for row in rows:
        gravity = "on" if row["gravity"] else "off"
        aileron = "yes" if row["aileron"] else "no"
        typer.echo(
            f"{row['name']:<12} semi-span {row['semispan_m']:g} m, "
            f"chord {row['root_chord_m']:g} m, rho {row['air_density_kg_m3']:g} kg/m^3, "
            f"gravity {gravity}, aileron {aileron}: {row['description']}"
        )
