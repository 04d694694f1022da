"""The multiloop disk margin at the sensors against closed forms and independent computations.

- decoupled loops (a diagonal ``L_o``): the multiloop margin is the smallest loop's own SISO
  disk margin, computed by python-control's ``disk_margins`` on a dense grid;
- a rank-one ``M = u v^H``: ``mu = sum_i |u_i v_i|`` (the D-scaled bound is then
  ``min_D |D u| |D^-1 v|``, Cauchy-Schwarz);
- random 3 x 3 matrices: the D-scaled bound equals ``mu`` (exact for three complex scalar
  blocks), checked against ``max_Q rho(Q M)`` by brute force over a lattice of phases;
- a wing-like loop with three sensors and one actuator: the certificate's multiloop margin
  against the closed form of a rank-one loop, evaluated here independently (the quadratic in
  ``alpha^2`` written out again) on a dense grid and minimised by scipy; and no larger than
  any loop-at-a-time disk margin at a sensor (a perturbation of one channel is a diagonal
  perturbation).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import scipy.optimize

from aeroservo import signals
from aeroservo.design.certificate import certify, loop_at_actuator, sensor_response
from aeroservo.design.plant import design_plant
from aeroservo.lti.multiloop import (
    disk_numbers,
    mu_lower_bound,
    mu_upper_bound,
    multiloop_disk_margin,
    rank_one_mu,
)

DT = 0.005


def _tf(num, den):
    """A discrete SISO transfer function in z, evaluated on the unit circle."""

    def L(w):
        z = np.exp(1j * np.atleast_1d(w) * DT)
        return np.polyval(num, z) / np.polyval(den, z)

    return L


def _response(sys, omega):
    return np.asarray(sys.frequency_response(omega).complex).reshape(-1)


def test_decoupled_loops_have_the_smallest_loop_at_a_time_disk_margin():
    """``L_o = diag(L_1, L_2)``: ``M`` is diagonal, ``mu = max |S_i - 1/2|``, so the
    multiloop margin is ``min_i`` of the SISO disk margins ``1 / |S_i - 1/2|`` (each
    minimised on a dense grid and polished by scipy, independently of the module)."""
    loops = [
        _tf([0.3], np.polymul([1, -0.6], [1, -0.2])),  # a well-damped loop
        _tf([0.05, 0.0], [1, -1.9 * math.cos(0.1), 0.9025]),  # a resonance near 20 rad/s
    ]
    omega = np.linspace(0.0, math.pi / DT, 400)

    def evaluate(w):
        w = np.atleast_1d(w)
        out = np.zeros((w.size, 2, 2), complex)
        out[:, 0, 0], out[:, 1, 1] = loops[0](w), loops[1](w)
        return out

    ours = multiloop_disk_margin(evaluate(omega), omega, evaluate)
    dense = np.linspace(0.0, math.pi / DT, 200_001)
    refs = []
    for L in loops:

        def alpha(w, L=L):
            return 1.0 / np.abs(1.0 / (1.0 + L(w)) - 0.5)

        i = int(np.argmin(alpha(dense)))
        lo, hi = dense[max(i - 1, 0)], dense[min(i + 1, dense.size - 1)]
        res = scipy.optimize.minimize_scalar(
            lambda w, a=alpha: a(w)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
        )
        refs.append(min(res.fun, float(alpha(dense)[i])))
    # python-control's disk margin of the worse loop on a coarse grid: never below ours
    sys2 = ct.tf([0.05, 0.0], [1, -1.9 * math.cos(0.1), 0.9025], DT)
    assert ct.disk_margins(sys2, omega, skew=0.0)[0] >= ours.disk_margin * (1 - 1e-12)
    assert ours.disk_margin == pytest.approx(min(refs), rel=1e-8)
    assert ours.disk_margin_upper == pytest.approx(ours.disk_margin, rel=1e-9)
    assert ours.method == "d-scaled"


@pytest.mark.parametrize("p", [2, 3])
def test_rank_one_mu_is_the_sum_of_the_products(p):
    rng = np.random.default_rng(p)
    u = rng.standard_normal(p) + 1j * rng.standard_normal(p)
    v = rng.standard_normal(p) + 1j * rng.standard_normal(p)
    M = np.outer(u, v.conj())
    exact = float(np.sum(np.abs(u * v)))
    upper, d = mu_upper_bound(M)
    lower, delta = mu_lower_bound(M)
    assert upper == pytest.approx(exact, rel=1e-9)
    assert lower == pytest.approx(exact, rel=1e-9)
    # the lower bound's perturbation does make I - M Delta singular, with |delta_i| = 1/mu
    assert abs(np.linalg.det(np.eye(p) - M @ np.diag(delta))) < 1e-9
    np.testing.assert_allclose(np.abs(delta), 1.0 / lower, rtol=1e-12)


def test_three_channel_bound_equals_mu_by_brute_force():
    """mu = max_Q rho(Q M) over diagonal unitary Q; on a 121 x 121 lattice of phases the
    brute-force maximum is within about (2 pi / 121)^2 ~ 2.7e-3 relative of mu (quadratic at
    the maximum), and below mu; the D-scaled bound is an upper bound and exact for p = 3."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 2 * math.pi, 121, endpoint=False)
    t2, t3 = np.meshgrid(t, t)
    q = np.exp(1j * np.stack([np.zeros(t2.size), t2.ravel(), t3.ravel()], axis=1))
    for _ in range(3):
        M = rng.standard_normal((3, 3)) + 1j * rng.standard_normal((3, 3))
        brute = float(np.max(np.abs(np.linalg.eigvals(M[None] * q[:, None, :])), axis=1).max())
        upper = mu_upper_bound(M)[0]
        lower = mu_lower_bound(M)[0]
        assert brute <= upper * (1 + 1e-12)
        assert upper == pytest.approx(brute, rel=3e-3)
        assert lower <= upper * (1 + 1e-12)
        assert lower == pytest.approx(upper, rel=1e-8)


def _rank_one_alpha(L, K_G):
    """The closed form of a single-input loop, written out here: with ``w_i = -K_i G_i /
    (1 + L)`` (``L = -K G``), ``T = sum w_i``, ``s = sum |w_i|``, ``m = 2T - 1``, alpha^2 is
    the smallest root of ``|m|^2 b^2 + (8 Re m - 16 s^2) b + 16`` (at most 4)."""
    T = L / (1 + L)
    s = np.sum(np.abs(K_G), axis=1) / np.abs(1 + L)
    m = 2 * T - 1
    a, b = np.abs(m) ** 2, 8 * m.real - 16 * s**2
    beta = np.where(
        a > 1e-14,
        (-b - np.sqrt(np.maximum(b * b - 64 * a, 0.0))) / (2 * np.maximum(a, 1e-300)),
        16.0 / np.maximum(-b, 1e-300),
    )
    return np.sqrt(np.minimum(beta, 4.0))


def test_wing_loop_multiloop_margin_equals_the_closed_form(toy):
    sensors = (signals.BENDING_VELOCITY, signals.TWIST_RATE, signals.BENDING_ACCELERATION)
    plant = design_plant(
        toy(80.0),
        sensors,
        {signals.TIP_TWIST: math.radians(1.0)},
        max_deflection_rad=math.radians(15.0),
        max_rate_rad_s=math.radians(200.0),
        speed_m_s=80.0,
    )
    law = (np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((1, 0)), np.array([[0.0, -0.05, 0.0]]))
    cert = certify(plant, law, response=sensor_response(plant))
    assert cert.stable
    # independent: the sensor path by dense solves of its (small) state-space model, and
    # python-control's series loop for L at the points checked
    G = plant.sensor_plant()
    A, B, C, D = (np.asarray(x) for x in (G.A, G.B, G.C, G.D))

    def alpha(w):
        z = np.exp(1j * np.atleast_1d(w) * plant.dt_s)
        X = np.linalg.solve(
            z[:, None, None] * np.eye(A.shape[0]) - A, np.broadcast_to(B, (z.size, *B.shape))
        )
        Gw = (C @ X)[:, :, 0] + D[:, 0]  # (n, 3)
        KG = law[3][0][None, :] * Gw
        return _rank_one_alpha(-np.sum(KG, axis=1), KG)

    check = np.array([1.0, 20.0, 300.0])
    KG = np.sum(
        law[3][0][None, :] * (np.asarray(G.frequency_response(check).complex)[:, 0, :].T), axis=1
    )
    np.testing.assert_allclose(_response(loop_at_actuator(plant, law), check), -KG, rtol=1e-9)
    dense = np.linspace(0.0, math.pi / plant.dt_s, 100_001)
    values = alpha(dense)
    i = int(np.argmin(values))
    ref = scipy.optimize.minimize_scalar(
        lambda w: alpha(w)[0],
        bounds=(dense[i - 1], dense[i + 1]),
        method="bounded",
        options={"xatol": 1e-10},
    ).fun
    assert cert.multiloop_disk_margin == pytest.approx(ref, rel=1e-8)
    assert cert.multiloop_disk_margin_upper == pytest.approx(ref, rel=1e-8)
    gm, pm = disk_numbers(ref)
    assert cert.multiloop_disk_gain_margin_db == pytest.approx(gm, rel=1e-7)
    assert cert.multiloop_disk_phase_margin_deg == pytest.approx(pm, rel=1e-7)
    for m in cert.sensor_margins:  # one channel perturbed is a diagonal perturbation
        assert cert.multiloop_disk_margin <= m["disk_margin"] * (1 + 1e-9)
    assert cert.to_json()["multiloop_disk_margin"] == pytest.approx(ref, rel=1e-8)


def test_rank_one_closed_form_equals_the_d_scaled_bound_for_three_channels():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((20, 3)) + 1j * rng.standard_normal((20, 3))
    b = rng.standard_normal((20, 3)) + 1j * rng.standard_normal((20, 3))
    L = a[:, :, None] * b[:, None, :] * 0.3
    exact = rank_one_mu(L)
    for Lk, mu in zip(L, exact, strict=True):
        M = np.linalg.inv(np.eye(3) + Lk) - np.eye(3) / 2
        assert mu == pytest.approx(mu_upper_bound(M)[0], rel=1e-8)
        assert mu == pytest.approx(mu_lower_bound(M)[0], rel=1e-8)
