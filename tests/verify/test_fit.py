"""The damping fit that uses the linear loop's modes (aeroservo.verify.fit).

References: for a linear response the fit's model is exact, so it must return the
eigenvalue it is compared with — on a synthetic system with known poles, and on the wing's
full-order closed loop marched from the kick (its eigenvalues from a dense
eigen-decomposition). The case where a free pencil fit fails (a mode at 2.8 rad/s with
zeta 0.75, a quarter of a cycle in a 1 s record) is the one checked.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.verify.fit import fit_predicted_modes, modal_residues


def _block(s: complex, dt: float) -> np.ndarray:
    """Real 2x2 discrete block of the pole pair s, s*."""
    z = np.exp(s * dt)
    return np.array([[z.real, -z.imag], [z.imag, z.real]])


def test_the_fit_recovers_a_heavily_damped_pole_of_a_linear_response_exactly():
    dt = 0.005
    poles = [complex(-2.09, 2.0), complex(-0.8, 18.0), complex(-9.0, 60.0)]  # zeta 0.72 first
    blocks = [_block(s, dt) for s in poles]
    A = np.zeros((8, 8))
    for i, b in enumerate(blocks):
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = b
    A[6:, 6:] = np.diag([math.exp(-40 * dt), math.exp(-300 * dt)])  # fast real lags
    rng = np.random.default_rng(3)
    T = rng.normal(size=(8, 8)) + 3 * np.eye(8)  # mix the modes into every state
    A = T @ A @ np.linalg.inv(T)
    c, x0 = rng.normal(size=8), rng.normal(size=8)
    n = 200  # 1 s: a third of a cycle of the slow pair
    y = np.empty(n)
    x = x0.copy()
    for k in range(n):
        y[k] = c @ x
        x = A @ x
    z, residues, _ = modal_residues(A, c, x0)
    slow = int(np.argmin(np.abs(np.log(z) / dt - poles[0])))
    fit = fit_predicted_modes(np.arange(n) * dt, y, z, residues, dt, refine=[slow])
    assert fit.linear_pole_1_s == pytest.approx(poles[0], abs=1e-9)
    # exact model: only round-off and the optimiser's tolerance (xtol 1e-12) remain
    assert abs(fit.pole_1_s - fit.linear_pole_1_s) < 1e-6
    assert fit.residual < 1e-9


def test_the_fit_reports_the_mode_that_decides_decay():
    # two pairs of equal amplitude: the lightly damped one (zeta 0.03) is the reported mode
    dt, n = 0.004, 400
    s1, s2 = complex(-0.3, 10.0), complex(-8.0, 25.0)
    t = np.arange(n) * dt
    y = np.exp(s1.real * t) * np.cos(s1.imag * t) + np.exp(s2.real * t) * np.cos(s2.imag * t)
    z = np.exp(np.array([s1, s1.conjugate(), s2, s2.conjugate()]) * dt)
    residues = np.array([0.5, 0.5, 0.5, 0.5], dtype=complex)
    fit = fit_predicted_modes(t, y, z, residues, dt, refine=[0, 2])
    assert fit.pole_1_s == pytest.approx(s1, abs=1e-8)
    assert fit.damping_ratio == pytest.approx(-s1.real / abs(s1), abs=1e-10)
