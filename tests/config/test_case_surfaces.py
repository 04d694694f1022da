"""``[[control_surfaces]]`` in the case file: validation, the TOML round trip, and ``[aileron]``
as the one surface named ``aileron`` (the same lattice bit for bit)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from aeroservo.aero import Planform, build_bound_geometry, surface_kinematics
from aeroservo.config import case_to_toml, load_case
from aeroservo.config.loader import case_from_dict
from aeroservo.errors import CaseError


def _with_surfaces(surfaces, **extra):
    data = tomllib.loads(case_to_toml(load_case("luton1991")))
    data.pop("aileron")
    data.update(extra)
    data["control_surfaces"] = surfaces
    return case_from_dict(data)


def test_the_two_surface_preset_round_trips_and_lists_its_surfaces():
    case = load_case("luton1991-two-surface")
    assert case.surface_names == ("flap", "aileron")
    assert not case.aileron.enabled
    assert case_from_dict(tomllib.loads(case_to_toml(case))) == case
    assert load_case("luton1991").surface_names == ("aileron",)
    assert load_case("luton1991", ["aileron.enabled=false"]).surfaces == ()


@pytest.mark.parametrize(
    ("surfaces", "message"),
    [
        (
            [
                {"name": "a", "span_start_frac": 0.3, "span_end_frac": 0.8},
                {"name": "b", "span_start_frac": 0.75, "span_end_frac": 1.0},
            ],
            r"^case: control_surfaces = .*'b' \(span_start_frac = 0.75\) overlaps 'a'",
        ),
        (
            [
                {"name": "a", "span_start_frac": 0.3, "span_end_frac": 0.75, "chord_frac": 0.3},
                {"name": "b", "span_start_frac": 0.75, "span_end_frac": 1.0},
            ],
            "share the span edge 0.75 with chord_frac 0.3 and 0.25",
        ),
        (
            [
                {"name": "a", "span_start_frac": 0.1, "span_end_frac": 0.2},
                {"name": "a", "span_start_frac": 0.5, "span_end_frac": 0.6},
            ],
            "name 'a' is used twice",
        ),
        (
            [{"name": "a", "span_start_frac": 0.8, "span_end_frac": 0.75}],
            r"^case: control_surfaces.0.span_end_frac = 0.75: must be greater than",
        ),
        (
            [{"name": "a", "span_start_frac": 0.1, "span_end_frac": 0.75, "bogus": 1}],
            r"^case: control_surfaces.0.bogus: unknown key .*allowed keys here: name,",
        ),
    ],
)
def test_bad_surface_lists_are_one_line_errors_naming_the_field(surfaces, message):
    with pytest.raises(CaseError, match=message) as info:
        _with_surfaces(surfaces)
    assert "\n" not in str(info.value)


def test_an_enabled_aileron_and_a_surface_list_are_refused():
    surfaces = [{"name": "flap", "span_start_frac": 0.2, "span_end_frac": 0.5}]
    with pytest.raises(CaseError, match="aileron.enabled = true with"):
        _with_surfaces(surfaces, aileron={"enabled": True})


def test_the_aileron_section_and_a_one_entry_list_give_the_same_lattice_bit_for_bit():
    thesis = load_case("luton1991")
    listed = _with_surfaces([{"name": "aileron", "span_start_frac": 0.75, "span_end_frac": 1.0}])
    for spacing in ("uniform", "cosine"):
        a = Planform.from_case(thesis, span_spacing=spacing)
        b = Planform.from_case(listed, span_spacing=spacing)
        kin = {"v_m": 0.01, "phi_rad": 0.02, "beta_rad": 0.05, "betadot_rad_s": 0.3}
        ga = build_bound_geometry(a, surface_kinematics(a, **kin))
        gb = build_bound_geometry(b, surface_kinematics(b, **kin))
        for name in ("ring_vertices_m", "normals", "control_points_m", "surface_velocity_m_s"):
            assert np.array_equal(getattr(ga, name), getattr(gb, name)), (spacing, name)
