"""The certificate's loop response (Schur form of the plant + the controller's realisation)
against python-control's series connection of the same loop (an independent computation)."""

from __future__ import annotations

import math

import control as ct
import numpy as np

from aeroservo import signals
from aeroservo.design.certificate import loop_at_actuator, loop_response, sensor_response
from aeroservo.design.plant import design_plant


def test_loop_response_equals_the_python_control_series_loop(toy):
    plant = design_plant(
        toy(100.0),
        (signals.BENDING_VELOCITY, signals.TWIST_RATE, signals.BENDING_ACCELERATION),
        {signals.TIP_TWIST: math.radians(1.0)},
        max_deflection_rad=math.radians(15.0),
        max_rate_rad_s=math.radians(200.0),
        speed_m_s=100.0,
    )
    rng = np.random.default_rng(4)
    # a 2-state discrete compensator (stable) on the three sensors
    Ad = np.array([[0.9, 0.05], [-0.05, 0.8]])
    Bd, Cd = rng.standard_normal((2, 3)), rng.standard_normal((1, 2))
    Dd = rng.standard_normal((1, 3))
    omega = np.logspace(-2, math.log10(math.pi / plant.dt_s * 0.999), 300)
    ours = loop_response(sensor_response(plant), (Ad, Bd, Cd, Dd), omega)
    L = loop_at_actuator(plant, (Ad, Bd, Cd, Dd))
    ref = np.asarray(L.frequency_response(omega).complex).reshape(-1)
    # the same loop by two algorithms (Schur back substitution / SLICOT TB05AD): round-off
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    # and a static gain (no controller states)
    K = rng.standard_normal((1, 3))
    static = (np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((1, 0)), K)
    ours = loop_response(sensor_response(plant), static, omega)
    ref = np.asarray(loop_at_actuator(plant, static).frequency_response(omega).complex).ravel()
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    assert isinstance(L, ct.StateSpace)
