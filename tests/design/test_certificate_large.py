"""The eigenvalue part of a certificate on a loop too large for a dense solve (Goland's
5718-state loops at 0.67 ms): the outermost eigenpairs that Arnoldi converges, polished by
Newton on the copies-eliminated S(z) and counted by the argument principle, and the least
damping then a certified lower bound.

Reference, independent of what it checks: ``numpy.linalg.eig`` of the whole matrix (every
eigenvalue, dense LAPACK). The system is built like a UVLM loop: a kept block of lightly
damped modes near the unit circle and long chains of copies (a wake) that feed back weakly,
so that their own eigenvalues crowd a ring just inside the modes (the ring that stalled a
full Arnoldi convergence on Goland).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.design import certificate

DT_S = 0.001
#: the modes as built [rad/s] and their damping ratios
OMEGAS_RAD_S = np.array([30.0, 75.0, 160.0, 250.0, 400.0])
ZETAS = np.array([0.05, 0.004, 0.02, 0.01, 0.03])


def _ringed_loop(seed: int = 3):
    """``(A, n_kept)``: 5 modes (frequencies 30-400 rad/s, damping 0.004-0.05) in a kept block
    of 10 states, 8 chains of 60 copies, each read back into the kept rows with weight 1e-3
    (their eigenvalues near |z| = 1e-3^(1/60) = 0.89: the ring)."""
    rng = np.random.default_rng(seed)
    omegas, zetas = OMEGAS_RAD_S, ZETAS
    n_kept, n_chains, depth = 2 * omegas.size, 8, 60
    A = np.zeros((n_kept + n_chains * depth,) * 2)
    for k, (w, zeta) in enumerate(zip(omegas, zetas, strict=True)):
        s = complex(-zeta * w, w * math.sqrt(1 - zeta**2))
        z = np.exp(s * DT_S)
        A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[z.real, -z.imag], [z.imag, z.real]]
    row = n_kept
    for c in range(n_chains):
        src = c % n_kept
        for _ in range(depth):
            A[row, src] = 1.0
            src, row = row, row + 1
        A[:n_kept, src] = 1e-3 * rng.standard_normal(n_kept)  # the chain's end read back
    return A, n_kept


def _near_a_mode(z, V):
    """Chosen: the eigenvalues (upper half-plane) within 2 % of a built mode's frequency and
    damped at less than 0.2 (a selector that, like the wing's, sees only the pairs given)."""
    s = np.log(z.astype(complex)) / DT_S
    near = np.min(np.abs(s.imag[:, None] - OMEGAS_RAD_S) / OMEGAS_RAD_S, axis=1) < 0.02
    return near & (z.imag >= 0) & (-s.real < 0.2 * np.abs(s))


@pytest.fixture(scope="module")
def dense():
    A, _ = _ringed_loop()
    z, V = np.linalg.eig(A)
    return A, z, V


def test_large_loop_outer_pairs_are_the_dense_ones(dense, monkeypatch):
    A, z_all, V_all = dense
    monkeypatch.setattr(certificate, "DENSE_MAX_STATES", 100)  # this 490-state loop is large
    modes = certificate._closed_loop_modes(A, DT_S, A.shape[0], _near_a_mode, None)
    assert modes["eigenvalue_method"] == "arnoldi"
    radius = modes["eigenvalue_circle_radius"]
    outside = z_all[np.abs(z_all) > radius]
    found = modes["eigenvalues_z"]
    # every dense eigenvalue outside the circle is found, nothing else (1e-9: both are
    # eigenvalues of a well-conditioned block to rounding; Newton polished the found ones)
    assert found.size == outside.size
    for z in outside:
        assert np.min(np.abs(found - z)) < 1e-9 * abs(z)
    assert modes["spectral_radius"] == pytest.approx(np.max(np.abs(z_all)), rel=1e-12)
    # the ring lies inside the circle: the circle sits between the modes and the wake
    assert radius > np.quantile(np.abs(z_all), 0.9)


def test_large_loop_least_damping_is_a_lower_bound(dense, monkeypatch):
    A, z_all, V_all = dense
    monkeypatch.setattr(certificate, "DENSE_MAX_STATES", 100)
    modes = certificate._closed_loop_modes(A, DT_S, A.shape[0], _near_a_mode, None)
    mask = _near_a_mode(z_all, V_all)
    s = np.log(z_all[mask]) / DT_S
    true_min = float(np.min(-s.real / np.abs(s)))
    # the 75 rad/s mode (built at 0.004, moved by the wake's feedback: the dense value counts)
    assert abs(s[np.argmin(-s.real / np.abs(s))].imag - 75.0) < 1.5
    assert not modes["min_damping_exact"]
    # a lower bound of the true least damping, and not a vacuous one: here the least damped
    # mode is outside the circle, so the bound is that mode's damping itself
    assert modes["min_damping_ratio"] <= true_min + 1e-12
    assert modes["least_found_damping_ratio"] == pytest.approx(true_min, rel=1e-9)
    assert modes["min_damping_ratio"] == pytest.approx(true_min, rel=1e-9)


def test_small_loop_keeps_the_exact_path(dense):
    """Below DENSE_MAX_STATES nothing changes: an exact least damping (the circle's bound
    holds or the dense solve runs)."""
    A, z_all, V_all = dense
    modes = certificate._closed_loop_modes(A, DT_S, A.shape[0], _near_a_mode, None)
    s = np.log(z_all[_near_a_mode(z_all, V_all)]) / DT_S
    assert modes["min_damping_exact"]
    assert modes["min_damping_ratio"] == pytest.approx(np.min(-s.real / np.abs(s)), rel=1e-9)


def test_the_design_notes_name_the_speeds_judged_on_a_bound():
    """A design whose certificate reports a lower bound says so, per speed; an exact one
    adds nothing."""
    from types import SimpleNamespace

    from aeroservo.workflows.design import _damping_bound_notes

    bound = SimpleNamespace(
        speed_m_s=124.2,
        min_damping_exact=False,
        min_damping_ratio=0.0025,
        least_found_damping_ratio=0.0031,
    )
    exact = SimpleNamespace(speed_m_s=130.0, min_damping_exact=True)
    (note,) = _damping_bound_notes([bound, exact])
    assert "124.2 m/s (>= 0.0025; least found 0.0031)" in note and "130.0" not in note
    assert _damping_bound_notes([exact]) == ()
