"""``design_controller`` end to end on the coarse thesis wing (8 x 2 lattice).

References, independent of the design code: the closed-loop flutter speed is checked by
direct eigenvalues of freshly linearised full-order closed loops just below and just above
it (not the sweep's tracking); the LQG compensator flown at its design step is checked
against the discrete LQG compensator by frequency response (Tustin of the inverse Tustin is
the identity); the closed-loop boundary requirement row is checked against the ratio.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.controllers import Actuator, close_loop
from aeroservo.design.spec import load_spec
from aeroservo.linear import linearize
from aeroservo.workflows.design import design_controller

pytestmark = pytest.mark.slow  # two design_controller runs (synthesis, certificate)

VELOCITY_SPEC = """
name = "velocity-test"
structure = "velocity"
sensors = ["bending_velocity_m_s", "twist_rate_rad_s"]
gain_bounds = [0.2, 0.5]
[speeds]
min_m_s = 60.0
max_flutter_ratio = 1.4
count = 3
closed_loop_max_flutter_ratio = 1.8
[trim]
lift_N = 7819.0
[objective]
n_starts = 1
seed = 0
"""


@pytest.fixture(scope="module")
def open_loop(coarse_case):
    """The coarse wing's open-loop flutter point (the workflow's own first stage, run once
    here and handed to both designs through the spec)."""
    from aeroservo.aeroelastic import flutter_sweep

    sweep = flutter_sweep(
        coarse_case,
        [60.0, 90.0, 120.0],
        speed_tol_m_s=1.0,
        trim_lift_N=7819.0,
        alpha_rad=math.radians(2.0),
    )
    return {
        "open_loop_flutter_m_s": sweep.flutter_speed_m_s,
        "open_loop_flutter_frequency_rad_s": sweep.flutter_frequency_rad_s,
    }


def _radius(case, law, speed, alpha_guess):
    model = linearize(case, speed_m_s=speed, trim_lift_N=7819.0, alpha_rad=alpha_guess)
    actuator = Actuator(
        max_deflection_rad=math.radians(case.aileron.max_deflection_deg),
        max_rate_rad_s=math.radians(case.aileron.max_rate_deg_s),
    )
    loop = close_loop(model.system, law, speed_m_s=speed, actuator=actuator)
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A)))))


def test_velocity_design_closed_loop_flutter_speed_by_direct_eigenvalues(
    coarse_case, open_loop, tmp_path
):
    path = tmp_path / "spec.toml"
    path.write_text(VELOCITY_SPEC)
    spec = load_spec(path)
    spec = spec.model_copy(update={"speeds": spec.speeds.model_copy(update=open_loop)})
    calls = []
    result = design_controller(coarse_case, spec, progress=lambda *call: calls.append(call))
    # every stage reported, in the chain's order, from 0 to its total (the open-loop point
    # is the spec's: no sweep); 3 design speeds, one synthesis
    _check_progress(
        calls,
        [("linear models", 3), ("reduction", 3), ("synthesis", 1), ("certificate", 3)],
        last="closed-loop flutter",
    )
    v_f = result.open_loop_flutter_speed_m_s
    assert 60.0 < v_f < 120.0
    out = result.to_json()
    assert out["closed_loop_flutter_speed_m_s"] == result.closed_loop_flutter_speed_m_s
    assert out["synthesis"]["damping_met"] is result.synthesis.damping_met
    v_cl = result.closed_loop_flutter_speed_m_s
    row = [r for r in result.requirements if r["name"].startswith("closed_loop_flutter_ratio")]
    assert len(row) == 1
    if v_cl is None:
        # stable to the top of the search: check the top directly
        top = result.closed_loop_searched_to_m_s
        assert top == pytest.approx(1.8 * v_f)
        alpha = float(result.closed_loop_sweep.alpha_rad[-1]) - math.radians(0.5)
        assert _radius(coarse_case, result.law, top, alpha) < 1.0
        assert row[0]["measured"] == pytest.approx(top / v_f)
    else:
        # the sweep bisects to 1 m/s: stable 1.5 m/s below, unstable 1.5 m/s above
        assert v_cl > 1.4 * v_f * 0.5
        guess = float(np.nanmin(result.closed_loop_sweep.alpha_rad)) - math.radians(0.5)
        assert _radius(coarse_case, result.law, v_cl - 1.5, guess) < 1.0
        assert _radius(coarse_case, result.law, v_cl + 1.5, guess) > 1.0
        assert row[0]["measured"] == pytest.approx(v_cl / v_f)
    assert row[0]["passed"] == (row[0]["measured"] >= 1.5)
    # the design's models are returned for reuse, keyed by the design speeds
    assert sorted(result.linear_models) == pytest.approx(list(result.design_speeds_m_s))


def _check_progress(calls, stages, last=None):
    """``calls`` of ``progress(stage, done, total)``: each of ``stages`` ``(name, total)`` in
    order, starting at 0 and ending at its total with ``done`` never falling, then (when
    given) the stage ``last`` of any size."""
    names = list(dict.fromkeys(stage for stage, _, _ in calls))
    assert names == [name for name, _ in stages] + ([last] if last else []), names
    for name, total in stages:
        done = [d for stage, d, n in calls if stage == name]
        sizes = {n for stage, _, n in calls if stage == name}
        assert sizes == {total} and done[0] == 0 and done[-1] == total, (name, done, sizes)
        assert done == sorted(done)


def _flies_the_lqg_of(law, red, spec, point=None):
    """``law`` flown at the reduction's speed is the discrete LQG designed on that reduced
    plant (frequency responses of the two compensators), and that LQG's loop on its own
    reduced plant is stable (separation principle)."""
    from aeroservo.design.closed_loop import closed_loop_matrices
    from aeroservo.design.lqg import lqg_design
    from aeroservo.design.reduce import reduce_controller

    def own(name, default):
        value = None if point is None else getattr(point, name)
        return default if value is None else value

    lqg = lqg_design(
        red.plant,
        spec.sensor_noise_rms,
        control_weight=own("control_weight", spec.control_weight),
        input_noise_rms=own("input_noise_rms", spec.lqg_input_noise_rms),
    )
    dt = red.plant.dt_s
    flown = law.for_march(speed_m_s=red.plant.speed_m_s, dt_s=dt).realisation()
    Ad, Bd, Cd, Dd = lqg.controller
    c_tol, c_order = own("controller_hankel_tol", None), own("controller_order", None)
    if c_tol is not None or c_order is not None:
        # the point's order reduction, sensors weighed by their noise rms (as the workflow)
        Ad, Bd, Cd, Dd = reduce_controller(
            Ad,
            Bd,
            Cd,
            Dd,
            dt,
            hankel_tol=c_tol,
            order=c_order,
            input_scale=spec.sensor_noise_rms,
        ).controller
    for w in (1.0, 19.0, 120.0):
        z = np.exp(1j * w * dt)
        ref = Cd @ np.linalg.solve(z * np.eye(Ad.shape[0]) - Ad, Bd) + Dd
        ours = flown[2] @ np.linalg.solve(z * np.eye(flown[0].shape[0]) - flown[0], flown[1])
        ours = ours + flown[3]
        # Tustin(inverse Tustin) = identity up to the round-off of two ~20-state solves
        np.testing.assert_allclose(ours, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())
    A_cl = closed_loop_matrices(red.plant.matrices(), *lqg.controller)[0]
    assert np.max(np.abs(np.linalg.eigvals(A_cl))) < 1.0


def test_lqg_design_flies_the_discrete_lqg_compensator_at_its_speed(coarse_case, open_loop):
    spec = load_spec("lqg-accelerometers")
    speeds = spec.speeds.model_copy(
        update={"count": 3, "closed_loop_max_flutter_ratio": 0.0, **open_loop}
    )
    # the single-point form: one LQG at 1.28 x the open-loop flutter speed
    spec = spec.model_copy(
        update={
            "speeds": speeds,
            "lqg_points": None,
            "lqg_flutter_ratio": 1.28,
            "sensor_noise_rms": [0.05, 0.5, 50.0],  # the preset's is wing-relative
            "sensor_noise_ratio": None,
        }
    )
    calls = []
    result = design_controller(coarse_case, spec, progress=lambda *call: calls.append(call))
    # no reduction stage (the LQG point reduces its own plant), no closed-loop search
    n = len(result.design_speeds_m_s)
    _check_progress(calls, [("linear models", n), ("synthesis", 1), ("certificate", n)])
    assert result.closed_loop_flutter_speed_m_s is None
    assert result.closed_loop_searched_to_m_s is None
    # the LQG speed, added to the design speeds (3 from the range) unless one of them is
    # within 2 % of it, so it is certified
    speeds = result.design_speeds_m_s
    target = round(spec.lqg_flutter_ratio * result.open_loop_flutter_speed_m_s, 1)
    i = int(np.argmin(np.abs(speeds - target)))
    assert abs(speeds[i] - target) <= 0.02 * target
    assert len(speeds) == (3 if abs(speeds[i] - target) > 1e-9 else 4)
    (red,) = result.reductions
    assert red.plant.speed_m_s == pytest.approx(speeds[i])
    _flies_the_lqg_of(result.law, red, spec)
    # certified at every design speed on the full-order plants
    assert [c.speed_m_s for c in result.certificates] == pytest.approx(list(speeds))
    assert [a.speed_m_s for a in result.authority] == pytest.approx(list(speeds))


def test_speed_banded_lqg_flies_each_points_lqg_in_its_band(coarse_case, open_loop):
    """The preset's two points: below the band edge ("auto": the open-loop flutter speed)
    the law is the gust LQG (Dryden gust, moment weight, its own reduction tolerance), from
    the edge up the flutter LQG, each designed at the design speed of its band the rule
    chose ("auto", resolved in the design record: tests/workflows/test_lqg_points_auto.py)."""
    from aeroservo.controllers import SpeedBands

    spec = load_spec("lqg-accelerometers")
    speeds = spec.speeds.model_copy(
        update={"count": 3, "closed_loop_max_flutter_ratio": 0.0, **open_loop}
    )
    # the sensor noise stated absolutely (the preset's is wing-relative, resolved inside the
    # design; tests/design/test_lqg_relative.py checks that): the check below needs its value
    noise = {"sensor_noise_rms": [0.05, 0.5, 50.0], "sensor_noise_ratio": None}
    spec = spec.model_copy(update={"speeds": speeds, **noise})
    result = design_controller(coarse_case, spec)
    v_f = result.open_loop_flutter_speed_m_s
    assert isinstance(result.law, SpeedBands)
    assert result.law.edges_m_s == pytest.approx((round(1.0 * v_f, 1),))
    low, high = result.spec.lqg_points  # the record's: "auto" resolved to speeds
    red_low, red_high = result.reductions
    assert low.up_to_m_s == round(v_f, 1) and high.up_to_m_s is None
    assert red_low.plant.speed_m_s == low.speed_m_s < v_f <= high.speed_m_s
    assert red_high.plant.speed_m_s == high.speed_m_s
    assert {low.speed_m_s, high.speed_m_s} <= set(result.design_speeds_m_s.tolist())
    assert sum("'auto'" in n for n in result.notes) == 3
    saved = result.file_record()["spec"]["lqg_points"]  # the controller file's design record
    assert [(p["speed_m_s"], p["flutter_ratio"], p["up_to_m_s"]) for p in saved] == [
        (low.speed_m_s, None, low.up_to_m_s),
        (high.speed_m_s, None, None),
    ]
    assert red_low.plant.gust_filter == {"kind": "dryden", "length_m": 100.0, "rms_m_s": 1.0}
    assert red_high.plant.gust_filter is None
    assert "root_bending_moment_N_m" in red_low.plant.performance
    assert "root_bending_moment_N_m" not in red_high.plant.performance
    # the points' modal weighting reached their plants: torsion modes 4, 5 weighted in both,
    # modal noise on modes 2, 4, 5 (gust point) and 4, 5 (flutter point)
    for red in (red_low, red_high):
        assert {"mode4_velocity", "mode5_velocity"} <= set(red.plant.performance)
    assert [s for s in red_low.plant.system.input_labels if s.endswith("_noise")] == [
        "mode2_noise",
        "mode4_noise",
        "mode5_noise",
    ]
    assert [s for s in red_high.plant.system.input_labels if s.endswith("_noise")] == [
        "mode4_noise",
        "mode5_noise",
    ]
    assert result.law.band_index(red_low.plant.speed_m_s) == 0
    assert result.law.band_index(red_high.plant.speed_m_s) == 1
    _flies_the_lqg_of(result.law, red_low, spec, low)
    _flies_the_lqg_of(result.law, red_high, spec, high)
    rec = result.to_json()
    assert [b["up_to_m_s"] for b in rec["bands"]] == [result.law.edges_m_s[0], None]
