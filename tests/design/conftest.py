"""Small synthetic wing-like plants for the design tests (exact, fast)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from aeroservo import signals


def toy_wing(speed_m_s: float, flutter_speed_m_s: float = 90.0) -> ct.StateSpace:
    """A bending-torsion oscillator whose torsion damping falls linearly with speed.

    Continuous 2-DOF model (bending h [m], twist a [rad]) with an aerodynamic coupling,
    torsion damping ratio ``0.03 (1 - V / V_f)`` (negative above ``V_f``), discretised by
    a zero-order hold at ``dt = 0.25 / V`` (one panel chord of 0.25 m per step, as the
    UVLM models). Inputs aileron deflection and gust; outputs as the wing models.
    """
    V = float(speed_m_s)
    wh, wa = 5.0, 20.0
    zh, za = 0.05, 0.03 * (1.0 - V / flutter_speed_m_s)
    K = np.array([[wh**2, -0.02 * V], [0.0, wa**2]])
    Dm = np.array([[2 * zh * wh, 0.0], [0.004 * V, 2 * za * wa]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -Dm]])
    Bb = np.array([[0.0], [0.0], [0.004 * V**2 / 100], [-0.03 * V**2 / 100]])
    Bg = np.array([[0.0], [0.0], [0.05 * V], [0.02 * V]])
    B = np.hstack([Bb, Bg])
    C = np.array(
        [
            [0, 0, 1, 0],  # bending velocity
            [0, 0, 0, 1],  # twist rate
            *(-K[0:1] @ np.eye(2, 4)).tolist(),  # placeholder row replaced below
            [1, 0, 0, 0],  # tip bending
            [0, 1, 0, 0],  # tip twist
            [2000.0, 0, 0, 0],  # root bending moment ~ bending
        ],
        dtype=float,
    )
    # accelerations: rows of A (second half) for bending and twist
    C = np.vstack([C[:2], A[2:3], A[3:4], C[3:]])
    D = np.zeros((C.shape[0], 2))
    D[2:4] = B[2:4]
    sysc = ct.ss(A, B, C, D)
    dt = 0.25 / V
    sysd = ct.sample_system(sysc, dt, method="zoh")
    return ct.ss(
        sysd.A,
        sysd.B,
        sysd.C,
        sysd.D,
        dt,
        inputs=[signals.AILERON_DEFLECTION, signals.GUST_VELOCITY],
        outputs=[
            signals.BENDING_VELOCITY,
            signals.TWIST_RATE,
            signals.BENDING_ACCELERATION,
            signals.TWIST_ACCELERATION,
            signals.TIP_BENDING,
            signals.TIP_TWIST,
            signals.ROOT_BENDING_MOMENT,
        ],
    )


@pytest.fixture
def toy():
    return toy_wing


def gust_plant(toy_wing_fn, speed_m_s: float = 60.0):
    """The toy wing's design plant read by its bending velocity and twist rate, weighing the
    tip twist and the root bending moment (the gust-load tests' plant)."""
    from aeroservo.design.plant import design_plant

    return design_plant(
        toy_wing_fn(speed_m_s),
        [signals.BENDING_VELOCITY, signals.TWIST_RATE],
        {signals.TIP_TWIST: 0.0175, signals.ROOT_BENDING_MOMENT: 400.0},
        max_deflection_rad=0.26,
        max_rate_rad_s=3.5,
        speed_m_s=speed_m_s,
    )
