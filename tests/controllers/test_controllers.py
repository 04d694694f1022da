"""Controller protocol: laws, Tustin, actuators' linear models, sensor noise.

References: python-control's ``sample_system`` (Tustin, FOH), closed forms of the lag and
second-order step/ramp responses, hand-evaluated gain schedules.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo import signals
from aeroservo.controllers import (
    Actuator,
    SensorNoise,
    StateSpaceController,
    StaticOutputFeedback,
    VelocityFeedback,
)
from aeroservo.errors import CaseError

#: A lead filter plus a lightly damped second-order part on two sensors (continuous).
LEAD = dict(
    A=[[-8.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -400.0, -4.0]],
    B=[[1.0, 0.0], [0.0, 0.0], [0.5, 1.0]],
    C=[[-3.0, 0.2, 0.01]],
    D=[[0.4, -0.1]],
    sensors=(signals.TWIST_RATE, signals.BENDING_VELOCITY),
)


def test_velocity_feedback_is_law_5_1_as_a_static_gain():
    law = VelocityFeedback(-0.05, 0.125, on_time_s=0.1)
    readings = {signals.BENDING_VELOCITY: 0.3, signals.TWIST_RATE: -0.2, signals.TWIST: 1.0}
    state = law.initial_state()
    assert state.shape == (0,)
    assert law.output(0.05, readings, state) == 0.0  # loop open before on_time_s
    assert law.output(0.2, readings, state) == pytest.approx(-0.05 * 0.3 + 0.125 * -0.2)
    model = law.linear_model(0.004)
    assert model.nstates == 0 and model.dt == 0.004
    assert list(model.input_labels) == list(signals.VELOCITY_SENSORS)
    assert list(model.output_labels) == [signals.AILERON_COMMAND]
    np.testing.assert_array_equal(model.D, [[-0.05, 0.125]])
    # from_convention is unchanged: (-5, 50) thesis at 100 m/s, L_c = 0.25 m
    thesis = VelocityFeedback.from_convention(
        -5.0, 50.0, "thesis", speed_m_s=100.0, panel_chord_m=0.25
    )
    assert (thesis.g1_rad_per_m_s, thesis.g2_s) == pytest.approx((-0.05, 0.125))


def test_tustin_equals_python_control_sample_system_frequency_response():
    law = StateSpaceController(**LEAD)
    dt = 0.0025
    ours = law.linear_model(dt)
    reference = ct.sample_system(ct.ss(LEAD["A"], LEAD["B"], LEAD["C"], LEAD["D"]), dt, "tustin")
    omega = np.logspace(-1, math.log10(0.99 * math.pi / dt), 60)
    # same map, different algebra (scipy's cont2discrete 'bilinear' vs our explicit
    # inverse): the responses agree to round-off of the (I - aA) solve (cond ~ 1)
    np.testing.assert_allclose(
        ours.frequency_response(omega).complex,
        reference.frequency_response(omega).complex,
        rtol=1e-10,
        atol=1e-12,
    )
    # the continuous response is approached at low frequency (the bilinear warp
    # w_d = (2/dt) tan(w dt/2) is 1e-5 relative at 2 rad/s, dt = 2.5 ms)
    cont = ct.ss(LEAD["A"], LEAD["B"], LEAD["C"], LEAD["D"])
    np.testing.assert_allclose(
        ours.frequency_response([2.0]).complex, cont.frequency_response([2.0]).complex, rtol=1e-3
    )


def test_discrete_controller_must_have_the_marchs_step():
    law = StateSpaceController(**LEAD).discretise(0.004)
    assert law.for_march(speed_m_s=100.0, dt_s=0.004) is law
    with pytest.raises(CaseError, match="differs from the march's step") as info:
        law.for_march(speed_m_s=80.0, dt_s=0.005)
    assert "\n" not in str(info.value)
    with pytest.raises(CaseError, match="continuous-time controller"):
        StateSpaceController(**LEAD).output(0.0, {}, np.zeros(3))


def test_output_is_pure_and_update_advances_the_discrete_state():
    law = StateSpaceController(**LEAD).for_march(speed_m_s=100.0, dt_s=0.004)
    readings = {signals.TWIST_RATE: 0.1, signals.BENDING_VELOCITY: -0.02}
    x = np.array([0.01, -0.2, 0.3])
    y = np.array([0.1, -0.02])
    u = law.output(0.0, readings, x)
    assert u == law.output(0.0, readings, x)  # pure: no hidden state
    assert u == pytest.approx(float(law.C[0] @ x + law.D[0] @ y), rel=1e-15)
    x_next = law.update(0.0, readings, x)
    np.testing.assert_allclose(x_next, law.A @ x + law.B @ y, rtol=1e-15)
    np.testing.assert_array_equal(x, [0.01, -0.2, 0.3])  # the old state is a value, untouched


def test_gain_schedule_is_linear_in_speed_and_held_beyond_its_ends():
    law = StaticOutputFeedback(
        (signals.BENDING_VELOCITY, signals.TWIST_RATE),
        [[0.0, 0.0]],
        schedule_speeds_m_s=[80.0, 120.0],
        schedule_gains=[[-0.02, 0.1], [-0.06, 0.02]],
    )
    at_100 = law.at_speed(100.0)
    np.testing.assert_allclose(at_100.gains, [[-0.04, 0.06]], rtol=1e-14)
    np.testing.assert_allclose(law.at_speed(200.0).gains, [[-0.06, 0.02]])
    np.testing.assert_allclose(law.for_march(speed_m_s=60.0, dt_s=0.01).gains, [[-0.02, 0.1]])
    with pytest.raises(CaseError, match="gain-scheduled"):
        law.linear_model(0.01)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(sensors=("twist_rate_rad_s", "foo"), gains=[[1.0, 2.0]]), "'foo' is not a sensor"),
        (dict(sensors=("twist_rate_rad_s",), gains=[[1.0, 2.0]]), r"shape \(1, 2\)"),
        (dict(sensors=("twist_rate_rad_s",), gains=[[math.nan]]), "NaN"),
        (dict(sensors=(), gains=[[]]), "empty"),
    ],
)
def test_bad_static_controllers_give_one_line_errors(kwargs, match):
    with pytest.raises(CaseError, match=match) as info:
        StaticOutputFeedback(**kwargs)
    assert "\n" not in str(info.value)


def test_sensor_noise_is_seeded_per_step():
    noise = SensorNoise({signals.TWIST_RATE: 0.01, signals.BENDING_VELOCITY: 0.0}, seed=3)
    a, b = noise.sample(17), noise.sample(17)
    assert a == b  # every trial evaluation of step 17 sees the same sample
    assert noise.sample(18) != a
    assert SensorNoise({signals.TWIST_RATE: 0.01}, seed=4).sample(17) != {
        signals.TWIST_RATE: a[signals.TWIST_RATE]
    }
    draws = np.array([noise.sample(k)[signals.TWIST_RATE] for k in range(4000)])
    # white: standard deviation within 4 sigma of its estimator (sigma/sqrt(2n) = 1.1e-4)
    assert abs(draws.std() - 0.01) < 4.5e-4
    assert abs(np.corrcoef(draws[:-1], draws[1:])[0, 1]) < 4 / math.sqrt(4000)


def test_second_order_actuator_zoh_step_response_is_the_closed_form():
    w, zeta, dt = 60.0, 0.5, 0.004
    model = Actuator(natural_frequency_rad_s=w, damping_ratio=zeta).linear_model(dt, hold="zoh")
    assert list(model.state_labels) == [signals.ACTUATOR_DEFLECTION, signals.ACTUATOR_RATE]
    n = 100
    t = np.arange(n) * dt
    response = ct.forced_response(model, t, np.ones(n)).outputs
    # a held step is exact for the zero-order hold: beta = 1 - e^{-zeta w t} (cos wd t +
    # zeta / sqrt(1 - zeta^2) sin wd t), one sample late (the command acts from step k on)
    wd = w * math.sqrt(1 - zeta**2)
    tk = t[:-1] + dt
    closed = 1 - np.exp(-zeta * w * tk) * (
        np.cos(wd * tk) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * tk)
    )
    np.testing.assert_allclose(response[1:], closed, atol=1e-12)


def test_lag_actuator_foh_is_exact_for_a_ramp_and_zoh_matches_the_root_locus_lag():
    tau, dt = 0.02, 0.004
    actuator = Actuator(time_constant_s=tau)
    n = 60
    t = np.arange(n) * dt
    foh = ct.forced_response(actuator.linear_model(dt, "foh"), t, t).outputs
    # the first-order hold interpolates a ramp exactly: beta = t - tau (1 - e^{-t/tau})
    np.testing.assert_allclose(foh, t - tau * (1 - np.exp(-t / tau)), atol=1e-14)
    zoh = actuator.linear_model(dt, "zoh")
    a = math.exp(-dt / tau)
    np.testing.assert_allclose(zoh.A, [[a]], rtol=1e-14)
    np.testing.assert_allclose(np.asarray(zoh.B) @ np.asarray(zoh.C), [[1 - a]], rtol=1e-14)
    ideal = Actuator().linear_model(dt)
    assert ideal.nstates == 0 and float(ideal.D[0, 0]) == 1.0


def test_actuator_refuses_both_orders_at_once():
    with pytest.raises(CaseError, match="give one"):
        Actuator(time_constant_s=0.02, natural_frequency_rad_s=50.0)
