"""Schur-form frequency responses and disk margins against python-control.

References: ``control.StateSpace.frequency_response`` (SLICOT TB05AD, Laub's Hessenberg
method: an independent algorithm) and ``control.disk_margins`` (python-control's own
state-space computation of the balanced sensitivity).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo.errors import ArgumentError
from aeroservo.lti.frequency import SchurResponse, disk_margins_from_response


def _system_with_shift_register(rng, n_osc=6, n_shift=40, dt=0.01):
    """Stable discrete oscillators coupled to a pure shift register (a defective block:
    eigenvalue 0 of multiplicity n_shift, one eigenvector), like a UVLM wake."""
    n = 2 * n_osc + n_shift
    A = np.zeros((n, n))
    for k in range(n_osc):
        w, zeta = 5.0 + 30.0 * k, 0.02
        r, th = math.exp(-zeta * w * dt), w * dt * math.sqrt(1 - zeta**2)
        A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = r * np.array(
            [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
        )
    s0 = 2 * n_osc
    A[s0 + 1 :, s0:-1] += np.eye(n_shift - 1)  # the shift register
    A[:s0, s0:] = 0.01 * rng.standard_normal((s0, n_shift))  # wake acts on the wing
    A[s0, :s0] = 0.1 * rng.standard_normal(s0)  # the wing sheds into the register
    B = rng.standard_normal((n, 2))
    C = rng.standard_normal((3, n))
    D = rng.standard_normal((3, 2))
    return A, B, C, D, dt


def test_schur_response_equals_python_control_on_a_defective_system():
    rng = np.random.default_rng(7)
    A, B, C, D, dt = _system_with_shift_register(rng)
    assert np.max(np.abs(np.linalg.eigvals(A))) < 1.0
    omega = np.concatenate([[0.0], np.logspace(-2, math.log10(math.pi / dt), 400)])
    ours = SchurResponse(A, B, C, D, dt)(omega)  # (n_omega, p, m)
    ref = np.moveaxis(np.asarray(ct.ss(A, B, C, D, dt).frequency_response(omega).complex), -1, 0)
    # both backward stable, condition of zI - A at most ~1e3 here: 1e-10 of the response
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-10 * scale)


def test_schur_response_static_system_and_bad_sample_time():
    D = np.array([[2.0, -1.0]])
    r = SchurResponse(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), D, 0.1)
    np.testing.assert_array_equal(r(np.array([0.0, 3.0])), np.stack([D, D]).astype(complex))
    with pytest.raises(ArgumentError, match="dt_s"):
        SchurResponse(np.eye(1), np.eye(1), np.eye(1), np.eye(1), 0.0)


@pytest.mark.parametrize("gain", [0.3, 1.0, 2.5])
def test_disk_margins_equal_python_control(gain):
    """A stable SISO loop with a lightly damped mode and a delay-like lag: the margins from
    the frequency response equal control.disk_margins on the same grid (same formula,
    independent frequency response): to round-off of the response."""
    dt = 0.005
    Lc = ct.tf([gain * 40.0], [1.0, 3.0, 40.0]) * ct.tf([1.0], [0.05, 1.0])
    L = ct.ss(ct.sample_system(Lc, dt, method="zoh"))
    omega = np.logspace(-2, math.log10(math.pi / dt * 0.999), 3000)
    L_jw = SchurResponse(L.A, L.B, L.C, L.D, dt)(omega)[:, 0, 0]
    ours = disk_margins_from_response(L_jw)
    ref = ct.disk_margins(L, omega, skew=0.0)
    for a, b in zip(ours, ref, strict=True):
        if math.isinf(b):
            assert math.isinf(a)
        else:
            assert a == pytest.approx(float(b), rel=1e-8)
