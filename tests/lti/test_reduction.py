"""Balanced and modal truncation against the balanced-truncation error bounds and closed forms.

Independent references: the Hankel singular values from the Gramians (SciPy's Lyapunov
solvers, not SLICOT); the H-infinity norm of the error from a dense grid of the unit circle
(or the imaginary axis), evaluated with plain linear solves; the bound
sigma_{r+1} <= ||G - G_r||_inf <= 2 sum_{i>r} sigma_i (Glover 1984; Al-Saggaf & Franklin
1987 for discrete time); the partial-fraction form of the discarded modes.
"""

import control as ct
import numpy as np
import pytest
import scipy.linalg

from aeroservo.errors import CaseError
from aeroservo.lti.reduction import (
    balanced_truncation,
    hankel_singular_values,
    modal_truncation,
)

DT_S = 0.02


def frequency_response(A, B, C, D, points):
    """G(p) = C (p I - A)^{-1} B + D at each point p, shape (n_points, n_out, n_in)."""
    n = A.shape[0]
    resolvent = points[:, None, None] * np.eye(n)[None] - A[None]
    return (
        np.einsum(
            "ij,kjl->kil",
            C,
            np.linalg.solve(resolvent, np.broadcast_to(B, (points.size,) + B.shape)),
        )
        + D
    )


def unit_circle(n_points=20001):
    return np.exp(1j * np.linspace(0.0, np.pi, n_points))  # G(conj z) = conj G(z)


def hinf_error(sys, reduced, points):
    full = frequency_response(sys.A, sys.B, sys.C, sys.D, points)
    red = frequency_response(reduced.A, reduced.B, reduced.C, reduced.D, points)
    return float(np.max(np.linalg.norm(full - red, ord=2, axis=(1, 2))))


def separated_discrete_system():
    """Order 12, 2x2, modal poles with geometrically decreasing residues -> spread Hankel values."""
    rng = np.random.default_rng(11)
    blocks, weights = [], []
    for k in range(6):
        radius = 0.95 - 0.1 * k
        angle = 0.2 + 0.35 * k
        blocks.append(
            radius * np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        )
        weights += [0.4**k] * 2
    A_modal = scipy.linalg.block_diag(*blocks)
    T = np.eye(12) + 0.2 * rng.standard_normal((12, 12))
    A = T @ A_modal @ np.linalg.inv(T)
    B = T @ (np.array(weights)[:, None] * rng.standard_normal((12, 2)))
    C = rng.standard_normal((2, 12)) @ np.diag(weights) @ np.linalg.inv(T)
    D = 0.1 * rng.standard_normal((2, 2))
    return ct.ss(A, B, C, D, DT_S, inputs=["aileron", "gust"], outputs=["tip_z", "tip_twist"])


def aeroelastic_like_system():
    """Lightly damped 2-DOF (6.3 and 17 rad/s) plus 4 fast, well-damped lag states, sampled."""
    omega = np.array([6.3, 17.0])
    zeta = np.array([0.015, 0.03])
    M = np.array([[1.0, 0.2], [0.2, 0.5]])
    K_modal = np.diag(omega**2)
    # Build M, K with the given modes: K = M Phi diag(w^2) Phi^-1 with Phi mass-normalised.
    L = np.linalg.cholesky(M)
    Phi = np.linalg.solve(L.T, np.eye(2))
    K = np.linalg.inv(Phi.T) @ K_modal @ np.linalg.inv(Phi)
    Dm = np.linalg.inv(Phi.T) @ np.diag(2 * zeta * omega) @ np.linalg.inv(Phi)
    Minv = np.linalg.inv(M)
    lag_poles = np.array([-60.0, -90.0, -140.0, -200.0])
    A = np.zeros((8, 8))
    A[:2, 2:4] = np.eye(2)
    A[2:4, :2] = -Minv @ K
    A[2:4, 2:4] = -Minv @ Dm
    A[4:, 4:] = np.diag(lag_poles)
    A[4:, 2:4] = np.array([[1.0, 0.5], [0.3, 1.0], [0.5, 0.2], [1.0, 1.0]])  # driven by rates
    A[2:4, 4:] = -0.05 * np.ones((2, 4)) @ np.diag(-lag_poles) / 100.0  # weak lag feedback
    B = np.zeros((8, 1))
    B[2:4, 0] = Minv @ np.array([1.0, 0.4])
    B[4:, 0] = 1.0
    C = np.zeros((2, 8))
    C[0, 0] = 1.0
    C[1, 1] = 1.0
    C[:, 4:] = 0.01
    continuous = ct.ss(A, B, C, np.zeros((2, 1)))
    return ct.sample_system(continuous, DT_S, method="zoh"), continuous


def test_hankel_singular_values_match_gramians():
    sys = separated_discrete_system()
    result = balanced_truncation(sys, order=6)
    reference = hankel_singular_values(sys)
    # Two different algorithms (SLICOT square root vs Bartels-Stewart): agreement to round-off
    # amplified by the condition of the Gramians (~1e6 here).
    # Two algorithms (SLICOT square root vs eigenvalues of P Q from Bartels-Stewart): the
    # latter gets sigma^2 to an absolute ~eps ||P|| ||Q||, so compare squares absolutely.
    np.testing.assert_allclose(
        result.hankel_singular_values**2, reference**2, rtol=1e-8, atol=1e-12 * reference[0] ** 2
    )
    assert np.all(np.diff(reference) < 0)


@pytest.mark.parametrize("order", [2, 4, 6, 8])
def test_balanced_truncation_error_between_first_discarded_sigma_and_bound(order):
    sys = separated_discrete_system()
    result = balanced_truncation(sys, order=order)
    sigma = result.hankel_singular_values
    assert result.order == order
    assert result.error_bound == pytest.approx(2 * np.sum(sigma[order:]), rel=1e-12)
    error = hinf_error(sys, result.system, unit_circle())
    # Upper bound: rigorous; the grid can only underestimate the supremum, so no slack needed.
    assert error <= result.error_bound
    # Lower bound: ||G - G_r|| >= sigma_{r+1} for any order-r model; the 20001-point grid
    # resolves the error peaks to better than 0.1 %, so allow that much.
    assert error >= 0.999 * sigma[order]


def test_balanced_truncation_keeps_dt_labels_and_dc_gain_within_bound():
    sys = separated_discrete_system()
    result = balanced_truncation(sys, order=4)
    reduced = result.system
    assert reduced.dt == sys.dt
    assert list(reduced.input_labels) == ["aileron", "gust"]
    assert list(reduced.output_labels) == ["tip_z", "tip_twist"]
    dc_full = sys.C @ np.linalg.solve(np.eye(12) - sys.A, sys.B) + sys.D
    dc_red = reduced.C @ np.linalg.solve(np.eye(4) - reduced.A, reduced.B) + reduced.D
    # z = 1 is on the unit circle, so the H-infinity bound holds there too.
    assert np.linalg.norm(dc_full - dc_red, 2) <= result.error_bound
    assert np.all(np.abs(np.linalg.eigvals(reduced.A)) < 1)  # truncation preserves stability


def test_python_control_balred_is_wrong_for_discrete_but_ours_meets_the_bound():
    sys = separated_discrete_system()
    ours = balanced_truncation(sys, order=4)
    error = hinf_error(sys, ours.system, unit_circle())
    assert error <= ours.error_bound
    with pytest.warns(Warning):  # slycot complains that the order is below the "unstable" part
        theirs = ct.balred(sys, 4)
    dc_full = sys.C @ np.linalg.solve(np.eye(12) - sys.A, sys.B) + sys.D
    # python-control 0.10.2 reduces with dico='C' and returns a continuous model (dt = 0);
    # read as a discrete model its DC gain is far from the original's.
    # (SLICOT even takes the discrete poles with Re z > 0 for unstable ones and keeps them.)
    n_theirs = theirs.nstates
    dc_theirs = theirs.C @ np.linalg.solve(np.eye(n_theirs) - theirs.A, theirs.B) + theirs.D
    assert (
        theirs.dt != sys.dt
        or n_theirs != 4
        or (np.linalg.norm(dc_full - dc_theirs, 2) > ours.error_bound)
    )


def test_hankel_tol_selects_order_from_relative_singular_values():
    sys = separated_discrete_system()
    sigma = hankel_singular_values(sys)
    tol = 0.5 * (sigma[5] + sigma[6]) / sigma[0]  # between the 6th and the 7th
    result = balanced_truncation(sys, hankel_tol=tol)
    assert result.order == 6
    minimal = balanced_truncation(sys)
    assert minimal.order == 12  # minimal realisation of a minimal system is itself


def test_dominant_lightly_damped_eigenvalues_kept_by_both_methods():
    sysd, continuous = aeroelastic_like_system()
    eigenvalues = np.linalg.eigvals(sysd.A)
    dominant = eigenvalues[np.argsort(-np.abs(eigenvalues))[:4]]
    bt = balanced_truncation(sysd, order=4)
    modal = modal_truncation(sysd, keep=4)
    for result in (bt, modal):
        assert result.order == 4
        reduced = np.linalg.eigvals(result.system.A)
        # Match each dominant eigenvalue to its nearest reduced one.
        gap = np.array([np.min(np.abs(reduced - d)) for d in dominant])
        if result.method == "modal":
            assert np.all(gap < 1e-10)  # exact subset up to round-off
        else:
            # Balanced truncation does not keep eigenvalues exactly: the kept poles move by an
            # amount that grows with the discarded Hankel values relative to the kept ones
            # (sigma_5 / sigma_4 = 0.036 here). Measured: 0.13 % in frequency and 4e-4 in
            # damping ratio on the 17 rad/s mode; required: the 0.5 % / 0.005 accuracy asked
            # of identified modes, so that both routes are interchangeable for flutter work.
            s_red = np.log(reduced.astype(complex)) / DT_S
            s_ref = np.log(dominant.astype(complex)) / DT_S
            for s in s_ref:
                nearest = s_red[np.argmin(np.abs(s_red - s))]
                assert abs(abs(nearest) - abs(s)) / abs(s) < 5e-3
                assert abs(-nearest.real / abs(nearest) + s.real / abs(s)) < 5e-3
        assert result.system.dt == sysd.dt
    error = hinf_error(sysd, bt.system, unit_circle())
    assert bt.hankel_singular_values[4] * 0.999 <= error <= bt.error_bound


def test_modal_truncation_error_is_the_discarded_partial_fractions():
    sys = separated_discrete_system()
    result = modal_truncation(sys, keep=6)
    eigenvalues, right = np.linalg.eig(sys.A)
    left = np.linalg.inv(right)
    dropped = np.argsort(-np.abs(eigenvalues))[6:]
    np.testing.assert_allclose(
        np.sort_complex(result.discarded_eigenvalues),
        np.sort_complex(eigenvalues[dropped]),
        atol=1e-12,
    )
    z = unit_circle(257)
    # G - G_r = sum over discarded modes of (C v_i)(w_i^T B) / (z - lambda_i).
    residues = np.einsum("pi,im->ipm", sys.C @ right[:, dropped], left[dropped] @ sys.B)
    expected = np.einsum("ipm,ki->kpm", residues, 1.0 / (z[:, None] - eigenvalues[dropped]))
    full = frequency_response(sys.A, sys.B, sys.C, sys.D, z)
    red = result.system
    actual = full - frequency_response(red.A, red.B, red.C, red.D, z)
    # Both sides are O(1); round-off of the eigenvector route ~ cond(V) eps ~ 1e-13.
    np.testing.assert_allclose(actual, expected, atol=1e-10)


def test_modal_truncation_with_dc_matching_keeps_static_gain():
    sys = separated_discrete_system()
    result = modal_truncation(sys, keep=4, match_dc=True)
    red = result.system
    dc_full = sys.C @ np.linalg.solve(np.eye(12) - sys.A, sys.B) + sys.D
    dc_red = red.C @ np.linalg.solve(np.eye(red.nstates) - red.A, red.B) + red.D
    np.testing.assert_allclose(dc_red, dc_full, atol=1e-12)  # exact residualisation
    plain = modal_truncation(sys, keep=4)
    np.testing.assert_allclose(plain.system.A, red.A)  # only D changes


def test_modal_truncation_by_predicate_and_pair_rules():
    sys = separated_discrete_system()
    result = modal_truncation(sys, keep=lambda lam: np.abs(lam) > 0.7)
    assert result.order == 6  # radii 0.95, 0.85, 0.75 -> three pairs
    assert modal_truncation(sys, keep=3).order == 4  # the count splits a pair: keep it whole
    with pytest.raises(CaseError, match="conjugate"):
        modal_truncation(sys, keep=lambda lam: lam.imag > 0)


def test_unstable_part_is_kept_exactly_and_bound_holds_for_the_stable_part():
    stable = separated_discrete_system()
    rng = np.random.default_rng(3)
    growing = 1.02 * np.array([[np.cos(0.4), -np.sin(0.4)], [np.sin(0.4), np.cos(0.4)]])
    A = scipy.linalg.block_diag(stable.A, growing)
    B = np.vstack([stable.B, rng.standard_normal((2, 2))])
    C = np.hstack([stable.C, rng.standard_normal((2, 2))])
    sys = ct.ss(A, B, C, stable.D, DT_S)
    result = balanced_truncation(sys, order=6)
    assert result.n_unstable == 2
    assert result.order == 6
    reduced = np.linalg.eigvals(result.system.A)
    unstable_expected = np.linalg.eigvals(growing)
    for lam in unstable_expected:
        assert np.min(np.abs(reduced - lam)) < 1e-10
    # The split is exact, so the stable part reduces as alone (same Hankel values) and the
    # error obeys its bound on the unit circle (no pole of the error lies on it).
    np.testing.assert_allclose(
        result.hankel_singular_values[:6], hankel_singular_values(stable)[:6], rtol=1e-6
    )
    error = hinf_error(sys, result.system, unit_circle())
    assert error <= result.error_bound
    with pytest.raises(CaseError, match="order"):
        balanced_truncation(sys, order=1)  # fewer states than unstable ones


def test_continuous_balanced_truncation_meets_bound_on_imaginary_axis():
    _, continuous = aeroelastic_like_system()
    result = balanced_truncation(continuous, order=4)
    assert result.system.dt == 0
    omega = np.concatenate([[0.0], np.logspace(-2, 4, 20001)])
    error = hinf_error(continuous, result.system, 1j * omega)
    assert error <= result.error_bound
    assert error >= 0.999 * result.hankel_singular_values[4]


def test_bad_arguments_raise_case_error():
    sys = separated_discrete_system()
    with pytest.raises(CaseError, match="StateSpace"):
        balanced_truncation(ct.tf([1], [1, 2]), order=1)
    with pytest.raises(CaseError, match="not both"):
        balanced_truncation(sys, order=2, hankel_tol=0.1)
    with pytest.raises(CaseError, match="order"):
        balanced_truncation(sys, order=40)
    with pytest.raises(CaseError, match="hankel_tol"):
        balanced_truncation(sys, hankel_tol=2.0)
    with pytest.raises(CaseError, match="keep"):
        modal_truncation(sys, keep=0)
