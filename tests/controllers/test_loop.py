"""``close_loop``: against the root locus's closed loop and a step-by-step recursion.

References: ``aeroservo.lti.rootlocus.closed_loop_matrix`` on
``aeroservo.aeroelastic.velocity_feedback_plant`` (an existing, independently tested path,
tests/cli/test_identify_rootlocus.py), and a plain time recursion written here from the
agreed timing (docs/control.md) on a small plant.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo import signals
from aeroservo.config import load_case
from aeroservo.controllers import (
    Actuator,
    StateSpaceController,
    StaticOutputFeedback,
    VelocityFeedback,
    close_loop,
)
from aeroservo.errors import CaseError

COARSE = ["discretisation.n_chord=2", "discretisation.n_span=8"]


@pytest.fixture(scope="module")
def wing_model():
    from aeroservo.linear.linearize import linearize

    case = load_case("luton1991", COARSE)
    return linearize(case, speed_m_s=100.0, alpha_rad=math.radians(1.2))


@pytest.mark.parametrize("tau_s", [0.0, 0.02])
def test_velocity_feedback_loop_equals_the_root_locus_closed_loop(wing_model, tau_s):
    from aeroservo.aeroelastic.velocity_locus import velocity_feedback_plant
    from aeroservo.lti.rootlocus import closed_loop_matrix

    law = VelocityFeedback.from_convention(-0.5, 5.0, "thesis", speed_m_s=100.0, panel_chord_m=0.5)
    loop = close_loop(
        wing_model.system,
        law,
        speed_m_s=100.0,
        actuator=Actuator(time_constant_s=tau_s),
        hold="zoh",
    )
    plant = velocity_feedback_plant(wing_model.system, tau_s)
    reference = closed_loop_matrix(plant, [[law.g1_rad_per_m_s, law.g2_s]])
    # the same algebra on the same matrices (A + B (I - K D)^-1 K C): equal to round-off
    np.testing.assert_allclose(loop.A, reference, rtol=0, atol=1e-12 * np.abs(reference).max())
    assert list(loop.input_labels) == [signals.GUST_VELOCITY]
    assert loop.output_labels[-2:] == [signals.AILERON_COMMAND, signals.AILERON_DEFLECTION]


def _small_plant(rng):
    """A stable 4-state discrete plant with feedthrough, outputs named like a wing model."""
    A = rng.normal(size=(4, 4))
    A *= 0.9 / max(abs(np.linalg.eigvals(A)))
    B = rng.normal(size=(4, 2))
    C = rng.normal(size=(3, 4))
    D = 0.3 * rng.normal(size=(3, 2))
    return ct.ss(
        A,
        B,
        C,
        D,
        0.01,
        inputs=[signals.AILERON_DEFLECTION, signals.GUST_VELOCITY],
        outputs=[signals.TWIST_RATE, signals.BENDING_ACCELERATION, signals.TIP_TWIST],
    )


def test_closed_loop_equals_the_step_by_step_recursion_of_the_march_timing():
    rng = np.random.default_rng(7)
    plant = _small_plant(rng)
    dt = plant.dt
    law = StateSpaceController(
        [[-3.0]],
        [[1.0, 0.5]],
        [[0.7]],
        [[0.2, -0.15]],
        (signals.TWIST_RATE, signals.BENDING_ACCELERATION),
    )
    actuator = Actuator(time_constant_s=0.03)
    loop = close_loop(plant, law, speed_m_s=50.0, actuator=actuator)
    bound = law.for_march(speed_m_s=50.0, dt_s=dt)
    act = actuator.linear_model(dt)
    A, B, C, D = (np.asarray(M) for M in (plant.A, plant.B, plant.C, plant.D))
    Ac, Bc, Cc, Dc = bound.realisation()
    Aa, Ba, Ca, Da = (np.asarray(M) for M in (act.A, act.B, act.C, act.D))
    n = 80
    w = rng.normal(size=n)
    x, xi, xc, acc_prev = np.zeros(4), np.zeros(1), np.zeros(1), 0.0
    tip = []
    for k in range(n):
        # sensors at step k: twist rate now, the acceleration of step k-1; the command
        # solves u = Cc xc + Dc s(u) (twist rate depends on u through D and the actuator)
        def sensors(u, x=x, xi=xi, k=k, acc_prev=acc_prev):
            beta = (Ca @ xi)[0] + Da[0, 0] * u
            y = C @ x + D[:, 0] * beta + D[:, 1] * w[k]
            return np.array([y[0], acc_prev]), y, beta

        s0, _, _ = sensors(0.0)
        s1, _, _ = sensors(1.0)
        # affine in u: u = c0 + c1 u
        c0 = (Cc @ xc + Dc @ s0)[0]
        c1 = (Dc @ (s1 - s0))[0]
        u = c0 / (1.0 - c1)
        s, y, beta = sensors(u)
        tip.append(y[2])
        acc_prev = y[1]
        x = A @ x + B[:, 0] * beta + B[:, 1] * w[k]
        xi = Aa @ xi + Ba[:, 0] * u
        xc = Ac @ xc + Bc @ s
    linear = ct.forced_response(loop, np.arange(n) * dt, w[None, :]).outputs
    row = list(loop.output_labels).index(signals.TIP_TWIST)
    np.testing.assert_allclose(linear[row], tip, rtol=1e-10, atol=1e-12)


def test_missing_sensor_and_continuous_plant_are_one_line_errors():
    rng = np.random.default_rng(1)
    plant = _small_plant(rng)
    law = StaticOutputFeedback((signals.BENDING_VELOCITY,), [[0.1]])
    with pytest.raises(CaseError, match="lack the controller's sensors") as info:
        close_loop(plant, law, speed_m_s=50.0)
    assert "\n" not in str(info.value)
    continuous = ct.ss(plant.A, plant.B, plant.C, plant.D)
    with pytest.raises(CaseError, match="discrete plant"):
        close_loop(continuous, law, speed_m_s=50.0)


def test_singular_algebraic_loop_is_refused():
    plant = ct.ss(
        [[0.5]],
        [[1.0]],
        [[1.0]],
        [[2.0]],
        0.01,
        inputs=[signals.AILERON_DEFLECTION],
        outputs=[signals.TWIST_RATE],
    )
    law = StaticOutputFeedback((signals.TWIST_RATE,), [[0.5]])  # 1 - 0.5 * 2 = 0
    with pytest.raises(CaseError, match="singular"):
        close_loop(plant, law, speed_m_s=50.0)
