"""The design record's gust-load rows (``predict_design_gust_loads``, GLA22b item 5) against the
linear time march of the same loop: independent of the prediction's Lyapunov solve and of its
own 1-cos stepping.

``luton1991-two-surface`` on the several-surfaces tests' coarse lattice, the ``gla-two-surface``
preset's sensors and a hand-set law on both surfaces (flap and aileron, every sensor), the
design speeds 65 and 110 m/s with a stated open-loop flutter speed of 85 m/s: the gust band
holds 65 m/s only. References:

- 1-cos gusts: ``control.forced_response`` of the loop driven by the gust history of
  CS 25.341(a) (``U_ds = U_ref (H / 107)^(1/6)``, written out here) for the gust and 20 s
  after it; the peak root bending moment open and closed loop and each surface's peak
  deflection and rate (``numpy.diff`` of the deflection over the step, as the march forms
  it) equal the record's to 1e-9 relative (both are exact linear recursions; the reference's
  longer tail can only raise a peak, and does not here).
- Turbulence: the same loop driven by the von Karman filter from seeded white noise (variance
  1 / dt per sample), 20 batches of 60 s; the record's RMS root bending moment and tip twist
  within 4 standard errors of the batch means (a scale length of 20 m, so the batches, 195
  correlation times each, are nearly independent; a false failure about 1 in 16 000 per
  quantity).
"""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest

from aeroservo.config import load_case
from aeroservo.controllers import StateSpaceController, close_loop
from aeroservo.design.gla import von_karman_filter
from aeroservo.design.spec import load_spec, parse_spec
from aeroservo.workflows.stages import (
    OpenLoopFlutter,
    design_plants,
    design_speeds,
    predict_design_gust_loads,
)

pytestmark = pytest.mark.slow  # two linearisations, a 20-minute linear turbulence record

GRADIENTS_M = [9.0, 57.6, 107.0]
SCALE_M = 20.0
N_BATCHES, BATCH_S = 20, 60.0
#: flap, aileron rows; columns bending velocity [m/s], twist rate [rad/s], RBM [N m]
GAINS = np.array([[1.6e-4, 0.0100, 3.0e-6], [-6.5e-4, 0.0526, -1.0e-6]])


@pytest.fixture(scope="module")
def record(surface_overrides):
    case = load_case("luton1991-two-surface", surface_overrides)
    data = load_spec("gla-two-surface").model_dump()
    data["speeds"] = {
        "speeds_m_s": [65.0, 110.0],
        "open_loop_flutter_m_s": 85.0,
        "open_loop_flutter_frequency_rad_s": 19.0,
        "closed_loop_max_flutter_ratio": 0.0,
    }
    data["gust_loads"].update(gradients_m=GRADIENTS_M, turbulence_scale_m=SCALE_M)
    spec = parse_spec(data)
    open_loop = OpenLoopFlutter(85.0, 19.0)
    plants = design_plants(case, spec, design_speeds(spec, open_loop), open_loop)
    law = StateSpaceController(
        A=np.zeros((0, 0)),
        B=np.zeros((0, 3)),
        C=np.zeros((2, 0)),
        D=GAINS,
        sensors=tuple(spec.sensors),
        dt_s=0.0,
        outputs=("flap_command_rad", "aileron_command_rad"),
    )
    gust = predict_design_gust_loads(case, spec, law, plants, open_loop)
    (prediction,) = gust.predictions  # 65 m/s, the one speed of the gust band
    model = plants.models[0]
    loop = close_loop(model.system, law, speed_m_s=65.0, actuator=plants.options.actuator())
    return spec, json.loads(json.dumps(prediction.to_json())), model.system, loop


def _gust_column(sys, outputs):
    j = list(sys.input_labels).index("gust_velocity_m_s")
    rows = [list(sys.output_labels).index(o) for o in outputs]
    return ct.ss(
        sys.A,
        np.asarray(sys.B)[:, [j]],
        np.asarray(sys.C)[rows],
        np.asarray(sys.D)[rows][:, [j]],
        sys.dt,
    )


def test_the_record_is_the_design_speed_in_the_gust_band(record):
    spec, rec, _, _ = record
    assert rec["source"] == "linear" and rec["speed_m_s"] == 65.0
    assert [r["gradient_m"] for r in rec["gust"]] == GRADIENTS_M
    assert set(rec["limits"]) == {"flap", "aileron"}


def test_one_minus_cosine_rows_equal_the_linear_march(record):
    spec, rec, wing, loop = record
    names = ["root_bending_moment_N_m", "flap_deflection_rad", "aileron_deflection_rad"]
    closed, open_ = _gust_column(loop, names), _gust_column(wing, names[:1])
    dt, v = float(loop.dt), 65.0
    for row in rec["gust"]:
        h = row["gradient_m"]
        u = spec.gust_loads.reference_gust_velocity_m_s * (h / 107.0) ** (1.0 / 6.0)
        assert row["gust_velocity_m_s"] == pytest.approx(u, rel=1e-12)
        t = dt * np.arange(int(math.ceil((2 * h / v + 20.0) / dt)))
        w = np.where(v * t <= 2 * h, 0.5 * u * (1 - np.cos(np.pi * v * t / h)), 0.0)
        yc = np.atleast_2d(ct.forced_response(closed, T=t, U=w).outputs)
        yo = np.atleast_2d(ct.forced_response(open_, T=t, U=w).outputs)
        assert row["closed_peak_rbm_N_m"] == pytest.approx(np.max(np.abs(yc[0])), rel=1e-9)
        assert row["open_peak_rbm_N_m"] == pytest.approx(np.max(np.abs(yo[0])), rel=1e-9)
        for k, s in enumerate(("flap", "aileron"), start=1):
            peak_deg = math.degrees(np.max(np.abs(yc[k])))
            rate_deg_s = math.degrees(np.max(np.abs(np.diff(np.r_[0.0, yc[k]]))) / dt)
            assert row["max_deflection_deg"][s] == pytest.approx(peak_deg, rel=1e-9)
            assert row["max_rate_deg_s"][s] == pytest.approx(rate_deg_s, rel=1e-9)


def test_turbulence_rows_equal_the_linear_march_statistically(record):
    _, rec, wing, loop = record
    names = ["root_bending_moment_N_m", "tip_twist_rad"]
    dt, v = float(loop.dt), 65.0
    shaped = von_karman_filter(SCALE_M, v, dt_s=dt)
    n = int(round(BATCH_S / dt))
    noise = np.random.default_rng(7).standard_normal(N_BATCHES * n) / math.sqrt(dt)
    w = np.asarray(ct.forced_response(shaped, U=noise).outputs).ravel()
    t = dt * np.arange(w.size)
    turb = rec["turbulence"]
    for loop_, key in ((loop, "closed"), (wing, "open")):
        y = np.asarray(ct.forced_response(_gust_column(loop_, names), T=t, U=w).outputs)
        for i, (name, unit) in enumerate(((names[0], "rbm_N_m"), (names[1], "tip_twist_deg"))):
            batches = np.sqrt(np.mean(y[i].reshape(N_BATCHES, n) ** 2, axis=1))
            value = batches if unit == "rbm_N_m" else np.degrees(batches)
            mean, se = value.mean(), value.std(ddof=1) / math.sqrt(N_BATCHES)
            assert abs(turb[f"{key}_rms_{unit}"] - mean) <= 4 * se, (key, name)
