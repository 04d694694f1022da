"""The number checks of aeroservo.config.checks and the tapered-planform formulas' one home."""

import math

import numpy as np
import pytest

from aeroservo.aero.lattice import Planform
from aeroservo.config import load_case
from aeroservo.config.checks import finite_number, integer_in_range
from aeroservo.errors import CaseError


@pytest.mark.parametrize(
    ("value", "options", "allowed"),
    [
        ("x", {}, "must be a number"),
        (math.inf, {}, "must be finite"),
        (0.0, {"positive": True}, "must be > 0"),
        (-1e-300, {"nonnegative": True}, "must be >= 0"),
    ],
)
def test_finite_number_names_field_value_and_what_is_allowed(value, options, allowed):
    with pytest.raises(CaseError) as err:
        finite_number(value, "gust.speed_m_s", **options)
    assert str(err.value) == f"gust.speed_m_s={value!r} is not allowed; {allowed}"


def test_finite_number_accepts_what_float_accepts():
    assert finite_number("1.5e2", "f") == 150.0
    assert finite_number(np.float32(0.5), "f", positive=True) == 0.5
    assert finite_number(0, "f", nonnegative=True) == 0.0


@pytest.mark.parametrize("value", [True, 2.0, "3", 0, 5, np.int64(-1)])
def test_integer_in_range_rejects_bools_floats_and_out_of_range(value):
    with pytest.raises(CaseError, match=r"^n = .*: expected an integer from 1 to 4$"):
        integer_in_range(value, "n", 1, 4)


def test_integer_in_range_returns_a_python_int_at_both_ends():
    assert integer_in_range(np.int64(1), "n", 1, 4) == 1
    assert type(integer_in_range(np.int64(4), "n", 1, 4)) is int


def test_tapered_planform_formulas_are_the_trapezoids():
    # root chord 2 m, tip 1 m, semi-span 10 m, elastic axis at 40 % chord: the trapezoid's
    # area (2 + 1) / 2 * 10 = 15 m^2; mid-span chord 1.5 m; leading edge moved aft by
    # 0.4 (2 - 1.5) = 0.2 m so that the axis stays at x = 0.8 m
    overrides = ["geometry.root_chord_m=2.0", "geometry.tip_chord_m=1.0"]
    case = load_case("luton1991", [*overrides, "geometry.elastic_axis_chord_frac=0.4"])
    for shape in (case.geometry, Planform.from_case(case)):
        assert shape.area_m2 == pytest.approx(15.0, rel=1e-15)
        assert shape.chord_m(5.0) == pytest.approx(1.5, rel=1e-15)
        assert shape.leading_edge_x_m(5.0) == pytest.approx(0.2, rel=1e-15)
        assert shape.leading_edge_x_m(5.0) + 0.4 * shape.chord_m(5.0) == pytest.approx(
            shape.elastic_axis_x_m, rel=1e-15
        )
        assert shape.taper_ratio == 0.5
