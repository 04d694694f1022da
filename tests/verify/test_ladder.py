"""The discrete-gust amplitude ladder (aeroservo.verify.ladder).

The design gust velocities are checked against CS 25.341(a)'s own numbers and the ISA
table; the ladder itself against superposition (a wing at small gusts responds in proportion
to the gust) and against a law built to saturate (issue 20 item 7 (c): a law that is linear at
a small gust and reaches the aileron's limit at the design gust must say so).
"""

from __future__ import annotations

import math

import pytest

from aeroservo.config import load_case
from aeroservo.controllers import Actuator
from aeroservo.errors import CaseError
from aeroservo.verify import thesis_velocity_law
from aeroservo.verify.ladder import (
    CS25_GRADIENTS_M,
    design_gust_velocity_m_s,
    gust_ladder,
    gust_ladder_png,
    isa_altitude_m,
)


def test_reference_gust_velocities_of_cs25():
    """U_ds(107 m) is U_ref: 17.07 m/s EAS at sea level, 13.41 m/s EAS at 4572 m (ISA table
    density at 15 000 ft, 0.0014962 slug/ft^3 = 0.77110 kg/m^3, geometric altitude: its 3 m of
    geopotential difference move U_ref by 0.003 m/s, hence the 0.01 tolerance)."""
    assert design_gust_velocity_m_s(107.0, 1.225) == pytest.approx(17.07, abs=1e-9)
    rho = 0.77110
    eas = design_gust_velocity_m_s(107.0, rho) * math.sqrt(rho / 1.225)
    assert eas == pytest.approx(13.41, abs=0.01)
    # the gradient law (H / 107)^(1/6) holds at any altitude and profile factor
    for rho, fg in ((1.225, 1.0), (0.5, 0.6)):
        ratio = design_gust_velocity_m_s(9.0, rho, fg) / design_gust_velocity_m_s(107.0, rho, fg)
        assert ratio == pytest.approx((9.0 / 107.0) ** (1.0 / 6.0), rel=1e-12)
    assert CS25_GRADIENTS_M[0] == 9.0 and CS25_GRADIENTS_M[-1] == 107.0


def test_isa_altitude_against_the_table():
    """ISA table densities at 2000 m and 11 000 m geometric (1.0066, 0.36480 kg/m^3) are at
    1999.4 m and 10 981 m geopotential (h_gp = R h / (R + h), R = 6356.766 km); the table's
    4 digits hold the altitude to about 3 m."""
    for rho, h_geometric in ((1.0066, 2000.0), (0.36480, 11000.0)):
        h_gp = 6356766.0 * h_geometric / (6356766.0 + h_geometric)
        assert isa_altitude_m(rho) == pytest.approx(h_gp, abs=4.0)


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: design_gust_velocity_m_s(120.0), "gradient_m"),
        (lambda: design_gust_velocity_m_s(50.0, 1.225, 0.0), "flight_profile_factor"),
        (lambda: isa_altitude_m(-1.0), "air_density_kg_m3"),
    ],
)
def test_bad_input_names_the_field(call, field):
    with pytest.raises(CaseError, match=field):
        call()


@pytest.fixture(scope="module")
def coarse_case():
    return load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])


@pytest.mark.slow
def test_ladder_superposition_and_saturation(coarse_case):
    """At 1 % and 3 % of U_ds the wing responds in proportion to the gust (superposition, to
    1 %: the march's scatter at small amplitude is 0.2 %), the linear prediction is close (5 %:
    the linear model takes the gust uniform over the wing at the root), and nothing saturates;
    a gain that is harmless at 1 % drives the aileron to its deflection limit at the full
    design gust, and the ladder names that limit as where linearity ends."""
    speed = 65.0
    # built to saturate: this law moves the aileron 0.08 deg at 1 % of the 9 m design gust
    # (so about 8 deg at 100 %, by superposition); an actuator limited to 3 deg is far from
    # both the small gusts' 0.08-0.25 deg and the full gust's demand
    law = thesis_velocity_law(coarse_case, -1.0, 10.0, [speed])
    actuator = Actuator(
        max_deflection_rad=math.radians(3.0), max_rate_rad_s=coarse_case.aileron.max_rate_rad_s
    )
    ladder = gust_ladder(
        coarse_case,
        law,
        speed,
        trim_lift_N=7819.0,
        gradients_m=(9.0,),
        fractions=(0.01, 0.03, 1.0),
        actuator=actuator,
    )
    small, middle, full = ladder.rows
    assert middle["amplitude_deviation"] < 0.01
    assert small["linear_deviation"] < 0.05 and middle["linear_deviation"] < 0.05
    for r in (small, middle):
        assert not r["deflection_saturated"] and not r["rate_saturated"]
    assert full["deflection_saturated"]
    assert full["max_deflection_deg"] == pytest.approx(3.0, rel=1e-3)
    (limit,) = ladder.limits
    assert limit["linear_up_to_fraction"] == 0.03
    assert limit["first_departure_fraction"] == 1.0
    assert limit["departure"] == "deflection limit"
    assert not ladder.passed
    assert ladder.failures == [
        "gust ladder linear to the design gust (H = 9 m): deflection limit at 1 U_ds "
        "(linear up to 0.03 U_ds)"
    ]
    assert gust_ladder_png(ladder)[:4] == b"\x89PNG"
    js = ladder.to_json()
    assert js["rows"][0]["gradient_m"] == 9.0 and len(js["limits"]) == 1
