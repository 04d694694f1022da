"""Gust loads in the nonlinear march (aeroservo.verify.gust_loads, issue 22 item 6).

References, each independent of the code under test:

- the closed loop of a law on two surfaces against the closed form of static output feedback
  with an ideal actuator, ``A + B_b (I - K D_sb)^-1 K C_s`` (no interconnection code shared);
- superposition: at a small gust the nonlinear march responds as the linear model does (the
  loads' linear prediction), to 5 % (the linear model takes the gust uniform over the wing at
  the root leading edge; the penetration effect of a 9 m gradient on a 10 m wing is a few %,
  as the amplitude ladder's test states); the turbulence RMS likewise;
- a law built to saturate one surface of two: the flap's 0.5 deg stop is far below what the
  law demands at 30 % of the design gust (superposition from the small gust: about 3 deg), the
  aileron's 15 deg far above its demand: the flap and only the flap is flagged, by name;
- CS 25.341(b)'s own numbers for the turbulence intensity, and the band rule's arithmetic.

The wing is ``luton1991-two-surface`` on the several-surfaces tests' coarse lattice (8 x 2,
a 4-chord wake, 2 + 1 modes), a ``[[control_surfaces]]`` case with a law on both surfaces.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.config import load_case
from aeroservo.controllers import SpeedBands, StateSpaceController, StaticOutputFeedback
from aeroservo.errors import CaseError
from aeroservo.verify.gust_loads import (
    design_turbulence_intensity_m_s,
    gust_loads,
    gust_loads_png,
    turbulence_speeds,
)
from aeroservo.verify.surfaces import case_actuator, surface_closed_loop, surface_limits

SPEED = 65.0
SENSORS = ("bending_velocity_m_s", "twist_rate_rad_s")
#: SI gains of the thesis law (-1, 10) at 65 m/s on the aileron; the flap gets half of them
GAINS = [[-0.0077, 0.0385], [-0.0154, 0.0769]]
FLAP_STOP = (
    "control_surfaces=[{name='flap', span_start_frac=0.25, span_end_frac=0.625, "
    "max_deflection_deg=0.5}, {name='aileron', span_start_frac=0.75, span_end_frac=1.0}]"
)


def _law(gains=GAINS):
    return StateSpaceController(
        np.zeros((0, 0)),
        np.zeros((0, 2)),
        np.zeros((2, 0)),
        gains,
        SENSORS,
        outputs=("flap_command_rad", "aileron_command_rad"),
    )


def test_cs25_turbulence_intensity_and_the_band_rule():
    """U_sigma_ref: 27.43 m/s TAS at sea level, 24.08 m/s from 7315 m (CS 25.341(b)(3)); the
    ISA density at 3657.6 m (12 000 ft, 0.84914 kg/m^3) is half way: 25.755 m/s (the ISA
    table's 5 digits hold the altitude to 1 m, 5e-4 m/s)."""
    assert design_turbulence_intensity_m_s(1.225) == pytest.approx(27.43, abs=1e-9)
    assert design_turbulence_intensity_m_s(0.84914) == pytest.approx(25.755, abs=2e-3)
    assert design_turbulence_intensity_m_s(0.3) == pytest.approx(24.08, abs=1e-9)
    assert design_turbulence_intensity_m_s(1.225, 0.5) == pytest.approx(13.715, abs=1e-9)
    gain = StaticOutputFeedback(["twist_rate_rad_s"], [[0.05]])
    banded = SpeedBands((gain, gain, gain), (80.0, 100.0))
    got = turbulence_speeds(banded, 62.0, 130.0)
    # the gust band 62-80 at 1/6, 1/2, 5/6, then the middles of 80-100 and 100-130
    assert [x["speed_m_s"] for x in got] == pytest.approx([65.0, 71.0, 77.0, 90.0, 115.0])
    assert [x["band"] for x in got] == [0, 0, 0, 1, 2]
    with pytest.raises(CaseError, match="gust speed"):
        turbulence_speeds(gain, 90.0, 80.0)


def test_surface_limits_come_from_each_surface(surface_overrides):
    """A ``[[control_surfaces]]`` case is judged against each surface's own limits; an
    ``[aileron]`` case keeps its one ideal actuator with the aileron's limits."""
    two = load_case("luton1991-two-surface", [*surface_overrides, FLAP_STOP])
    limits = surface_limits(two)
    assert math.degrees(limits["flap"][0]) == pytest.approx(0.5, rel=1e-12)
    assert math.degrees(limits["aileron"][0]) == pytest.approx(15.0, rel=1e-12)
    one = load_case("luton1991", list(surface_overrides))
    act = case_actuator(one)
    assert act.max_deflection_rad == one.aileron.max_deflection_rad
    assert act.max_rate_rad_s == one.aileron.max_rate_rad_s and act.order == 0


@pytest.fixture(scope="module")
def two_surface(surface_overrides):
    return load_case("luton1991-two-surface", list(surface_overrides))


@pytest.mark.slow
def test_two_surface_loop_and_superposition(two_surface):
    """The closed loop of the two-surface law against the closed form; at 1 % of the 9 m
    design gust and in 0.1 m/s turbulence the march's loads equal the linear prediction."""
    from aeroservo.verify.point import equilibrium_model

    _, _, model = equilibrium_model(two_surface, SPEED, math.radians(2.0), None)
    plant = model.system
    loop = surface_closed_loop(plant, _law(), speed_m_s=SPEED, actuator=case_actuator(two_surface))
    inputs, outputs = list(plant.input_labels), list(plant.output_labels)
    b = [inputs.index("flap_deflection_rad"), inputs.index("aileron_deflection_rad")]
    rows = [outputs.index(s) for s in SENSORS]
    A, B, C, D = (np.asarray(M) for M in (plant.A, plant.B, plant.C, plant.D))
    K = np.asarray(GAINS)
    Cs, Dsb = C[rows], D[np.ix_(rows, b)]
    expected = A + B[:, b] @ np.linalg.solve(np.eye(2) - K @ Dsb, K @ Cs)
    n = A.shape[0]
    np.testing.assert_allclose(np.asarray(loop.A)[:n, :n], expected, rtol=0, atol=1e-12)

    loads = gust_loads(
        two_surface,
        _law(),
        SPEED,
        alpha_rad=math.radians(2.0),
        gradients_m=[9.0],
        fraction=0.01,
        turbulence_speeds_m_s=[SPEED],
        turbulence_sigma_m_s=0.1,
        turbulence_duration_s=1.0,
    )
    (g,) = loads.gust_rows
    (t,) = loads.turbulence_rows
    for loop_name in ("open", "closed"):
        assert g[f"{loop_name}_peak_rbm_N_m"] == pytest.approx(
            g[f"{loop_name}_peak_rbm_linear_N_m"], rel=0.05
        )
        assert t[f"{loop_name}_rms_rbm_N_m"] == pytest.approx(
            t[f"{loop_name}_rms_rbm_linear_N_m"], rel=0.05
        )
    assert set(g["max_deflection_deg"]) == {"flap", "aileron"}
    # the surfaces follow the sensors' local velocities at the sensor station, where the
    # uniform-gust model's penetration error is larger than in the root moment (which
    # integrates over the span): 10 % (measured 6 % on the flap)
    for name in ("flap", "aileron"):
        assert g["gust_deflection_deg"][name] == pytest.approx(
            g["max_deflection_linear_deg"][name], rel=0.10
        )
    assert not any(g["saturated"].values()) and loads.passed
    assert gust_loads_png(loads)[:4] == b"\x89PNG"
    js = loads.to_json()
    assert js["gust"][0]["gradient_m"] == 9.0 and "peak_rbm_reduction" in js["gust"][0]


@pytest.mark.slow
def test_a_law_built_to_saturate_one_surface_is_flagged(surface_overrides):
    """At 30 % of the 9 m design gust the law demands about 1.2 deg of flap (superposition
    from the 1 % run's 0.04 deg), over twice the flap's 0.5 deg stop, and twice that of the
    aileron (its gains are twice the flap's), far inside its 15 deg: the flap's deflection
    limit is named, the aileron is not."""
    case = load_case("luton1991-two-surface", [*surface_overrides, FLAP_STOP])
    loads = gust_loads(
        case, _law(), SPEED, alpha_rad=math.radians(2.0), gradients_m=[9.0], fraction=0.3
    )
    (g,) = loads.gust_rows
    assert g["saturated"] == {"flap": "deflection", "aileron": ""}
    assert g["max_deflection_deg"]["flap"] == pytest.approx(0.5, rel=1e-3)
    assert g["max_deflection_linear_deg"]["flap"] > 2 * 0.5  # the linear loop knows no stop
    assert g["max_deflection_deg"]["aileron"] < 0.5 * 15.0
    assert loads.failures == [
        f"gust loads: flap within its deflection limit (H = 9 m, {SPEED:g} m/s)"
    ]


@pytest.mark.slow
def test_verify_runs_judge_every_surface_against_its_own_limits(surface_overrides):
    """A kick run of the two-surface law on a wing whose flap stops at 0.01 deg (the 0.2 deg
    twist kick moves it about ten times that, by the law's gains on the kick's rates): the
    flap's deflection check fails by name; the aileron (15 deg) passes its own."""
    from aeroservo.verify import verify_controller

    stop = FLAP_STOP.replace("max_deflection_deg=0.5", "max_deflection_deg=0.01")
    case = load_case("luton1991-two-surface", [*surface_overrides, stop])
    result = verify_controller(
        case,
        _law(),
        speeds_m_s=[SPEED],
        alpha_rad=math.radians(2.0),
        duration_s=0.3,
        open_loop=False,
    )
    (run,) = result.closed_loop_runs
    checks = {c.name: c for c in run.checks}
    assert checks["flap deflection"].passed is False
    assert checks["flap deflection"].required == pytest.approx(math.radians(0.01), rel=1e-12)
    assert checks["aileron deflection"].passed is True
    assert checks["flap rate"].required == pytest.approx(math.radians(200.0), rel=1e-12)
    assert run.passed is False
