"""Eigenvalue tracking, damping crossings and bisection against closed forms.

The flutter reference is a typical section with quasi-steady aerodynamics (Theodorsen's
loads with C(k) = 1, apparent mass included; Hodges & Pierce 2011, sec. 5.4-5.5). Its
characteristic polynomial det(M s^2 + D(U) s + K(U)) is a quartic whose coefficients are
polynomials in the airspeed U; the flutter speed is where the Routh-Hurwitz determinant
a3 a2 a1 - a4 a1^2 - a0 a3^2 first vanishes. It is found here from polynomial algebra only,
without any eigenvalue, and compared with the tracked eigenvalues of the sampled model
expm(A dt).
"""

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
import scipy.signal

from aeroservo.errors import CaseError
from aeroservo.lti.tracking import (
    EigenBranches,
    bisect_speed,
    crossing,
    damping_ratio,
    discrete_to_continuous,
    drive_search,
    growth_rate_indicator,
    natural_frequency_rad_s,
    sign_change_search,
    track_eigenvalues,
)

# Typical section: semichord b, elastic axis at a b aft of mid-chord, CG x_theta b aft of the
# elastic axis, radius of gyration r b, mass ratio mu = m / (pi rho b^2).
RHO, B, A_EA, X_THETA, R2, MU = 1.225, 0.5, -0.4, 0.2, 0.25, 20.0
OMEGA_H, OMEGA_THETA = 15.0, 25.0
DT_S = 0.01  # sample time: Nyquist 314 rad/s, far above the 28 rad/s of the section


def section_matrices(speed_m_s):
    """M, D, K of [h (down), theta (nose-up)] with quasi-steady loads at speed U."""
    m = MU * np.pi * RHO * B**2
    s_theta, i_theta = m * B * X_THETA, m * B**2 * R2
    apparent = np.pi * RHO * B**2
    c = 2 * np.pi * RHO * speed_m_s * B
    M = np.array(
        [
            [m + apparent, s_theta - apparent * B * A_EA],
            [s_theta - apparent * B * A_EA, i_theta + apparent * B**2 * (1 / 8 + A_EA**2)],
        ]
    )
    D = np.array(
        [
            [c, apparent * speed_m_s + c * B * (0.5 - A_EA)],
            [
                -c * B * (A_EA + 0.5),
                apparent * speed_m_s * B * (0.5 - A_EA) - c * B * (A_EA + 0.5) * B * (0.5 - A_EA),
            ],
        ]
    )
    K = np.array(
        [
            [m * OMEGA_H**2, c * speed_m_s],
            [0.0, i_theta * OMEGA_THETA**2 - c * speed_m_s * B * (A_EA + 0.5)],
        ]
    )
    return M, D, K


def continuous_a(speed_m_s):
    M, D, K = section_matrices(speed_m_s)
    Minv = np.linalg.inv(M)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ D]])


def discrete_a(speed_m_s):
    return scipy.linalg.expm(continuous_a(speed_m_s) * DT_S)


def routh_hurwitz_flutter_speed():
    """Smallest U > 0 where the quartic's Hurwitz determinant changes sign (no eigenvalues)."""
    M, D1, K0 = section_matrices(0.0)
    D1 = section_matrices(1.0)[1]  # D is linear in U
    K2 = section_matrices(1.0)[2] - K0  # K = K0 + U^2 K2
    # Entry (i, j) as coefficients c[power of s, power of U].
    entries = np.zeros((2, 2, 3, 3))
    entries[:, :, 2, 0] = M
    entries[:, :, 1, 1] = D1
    entries[:, :, 0, 0] = K0
    entries[:, :, 0, 2] = K2
    det = scipy.signal.convolve2d(entries[0, 0], entries[1, 1]) - scipy.signal.convolve2d(
        entries[0, 1], entries[1, 0]
    )
    a = [np.polynomial.Polynomial(det[k]) for k in range(5)]  # a_k(U), ascending in U
    hurwitz = a[3] * a[2] * a[1] - a[4] * a[1] ** 2 - a[0] * a[3] ** 2
    roots = hurwitz.roots()
    real = np.sort(roots[(abs(roots.imag) < 1e-9) & (roots.real > 1e-6)].real)
    for u in real:
        if all(a[k](u) > 0 for k in range(5)):
            return float(u)
    raise AssertionError("no flutter speed below divergence")


U_FLUTTER = routh_hurwitz_flutter_speed()


def upper_half(values):
    return values.imag > 0


def test_reference_flutter_speed_is_a_neutral_root():
    # Sanity of the closed form: at U_F the section has a root on the imaginary axis.
    eigenvalues = np.linalg.eigvals(continuous_a(U_FLUTTER))
    assert np.max(eigenvalues.real) == pytest.approx(0.0, abs=1e-8)  # round-off of eig
    assert 5.0 < U_FLUTTER < 40.0


def test_tracked_damping_crossing_gives_routh_hurwitz_flutter_speed():
    speeds = np.arange(0.0, 30.01, 0.5)
    branches = track_eigenvalues(
        [discrete_a(u) for u in speeds], speeds, dt_s=DT_S, select=upper_half
    )
    assert branches.n_branches == 2
    found = branches.first_instability("damping_ratio")
    assert found is not None
    speed, _ = found
    # Linear interpolation over a 0.5 m/s step of a smooth damping curve: error ~ h^2 f''/8,
    # far below the 0.1 m/s required by the brief.
    assert speed == pytest.approx(U_FLUTTER, abs=0.1)
    growth_speed, growth_branch = branches.first_instability("growth_rate")
    assert growth_speed == pytest.approx(U_FLUTTER, abs=0.1)
    # The unstable branch is the one that started at the pitch frequency (highest at U = 0).
    assert growth_branch == int(np.argmax(branches.frequency_rad_s[0]))


def test_bisection_on_growth_rate_gives_flutter_speed():
    result = bisect_speed(lambda u: growth_rate_indicator(discrete_a(u), DT_S), 1.0, 30.0, tol=0.02)
    # Bisection error <= tol/2 = 0.01 m/s, plus nothing else: the indicator is exact.
    assert result.speed == pytest.approx(U_FLUTTER, abs=0.1)
    assert abs(result.speed - U_FLUTTER) <= 0.011
    assert result.stable_side < U_FLUTTER < result.unstable_side
    # Either end may be the stable one; a boolean indicator works too.
    flipped = bisect_speed(
        lambda u: growth_rate_indicator(continuous_a(u)) > 0, 30.0, 1.0, tol=0.02
    )
    assert abs(flipped.speed - U_FLUTTER) <= 0.011


def test_bisection_rejects_a_non_bracket():
    with pytest.raises(CaseError, match="does not bracket"):
        bisect_speed(lambda u: -1.0, 0.0, 1.0)
    with pytest.raises(CaseError, match="tol"):
        bisect_speed(lambda u: u - 0.5, 0.0, 1.0, tol=0.0)


def _naive_distance_tracking(eigenvalue_sets):
    """Nearest-eigenvalue continuation (Hungarian on |dlambda|), no eigenvectors, no predictor."""
    out = [eigenvalue_sets[0]]
    for values in eigenvalue_sets[1:]:
        cost = np.abs(out[-1][:, None] - values[None, :])
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        assigned = np.empty_like(out[-1])
        assigned[rows] = values[cols]
        out.append(assigned)
    return np.array(out)


def test_coarse_flutter_sweep_follows_fine_reference_branches():
    # Reference: nearest-eigenvalue continuation on a grid 100 times finer, where eigenvalues
    # move ~0.03 rad/s per step, far less than their separation (> 1 rad/s): unambiguous.
    fine = np.linspace(0.0, 40.0, 4001)
    fine_sets = []
    for u in fine:
        values = np.linalg.eigvals(continuous_a(u))
        fine_sets.append(values[values.imag > 0])  # two oscillatory pairs up to 40 m/s
    reference = _naive_distance_tracking(fine_sets)
    coarse = np.arange(0.0, 40.01, 2.5)
    branches = track_eigenvalues([continuous_a(u) for u in coarse], coarse, select=upper_half)
    ref_at_coarse = reference[::250]
    # Same branch identity: each tracked branch equals one reference branch at every speed.
    for b in range(branches.n_branches):
        j = int(np.argmin(np.abs(ref_at_coarse[0] - branches.eigenvalues[0, b])))
        np.testing.assert_allclose(branches.eigenvalues[:, b], ref_at_coarse[:, j], atol=1e-9)


def test_crossing_frequencies_do_not_swap_where_distance_tracking_does():
    # Two modes whose frequencies cross (10 + p and 20 - p rad/s, at p = 5) with different
    # damping, in coordinates mixed by a fixed non-orthogonal transformation.
    rng = np.random.default_rng(7)
    T = np.eye(4) + 0.3 * rng.standard_normal((4, 4))

    def a_of(p):
        blocks = []
        for omega, zeta in ((10.0 + p, 0.01), (20.0 - p, 0.05)):
            blocks.append(np.array([[0.0, 1.0], [-(omega**2), -2 * zeta * omega]]))
        return T @ scipy.linalg.block_diag(*blocks) @ np.linalg.inv(T)

    params = np.arange(0.0, 10.01, 1.5)  # 4.5 -> 6.0 straddles the crossing at 5
    matrices = [a_of(p) for p in params]
    branches = track_eigenvalues(matrices, params, select=upper_half)
    s = branches.eigenvalues
    start = np.argsort(s[0].imag)
    slow, fast = start  # the 10 rad/s and the 20 rad/s branches at p = 0
    # Closed form: omega = 10 + p with zeta 0.01 on the first, 20 - p with zeta 0.05 on the second.
    np.testing.assert_allclose(natural_frequency_rad_s(s[:, slow]), 10.0 + params, rtol=1e-9)
    np.testing.assert_allclose(natural_frequency_rad_s(s[:, fast]), 20.0 - params, rtol=1e-9)
    np.testing.assert_allclose(damping_ratio(s[:, slow]), 0.01, atol=1e-9)
    np.testing.assert_allclose(damping_ratio(s[:, fast]), 0.05, atol=1e-9)
    assert not branches.by_distance.any()
    # The test is meaningful: nearest-eigenvalue tracking swaps the two at the crossing.
    sets = []
    for M in matrices:
        v = np.linalg.eigvals(M)
        sets.append(v[v.imag > 0])
    naive = _naive_distance_tracking([sets[0][start]] + sets[1:])
    assert np.any(np.abs(damping_ratio(naive[:, 0]) - 0.01) > 0.01)


def test_discrete_to_continuous_recovers_frequency_and_damping():
    omega, zeta, dt = 37.0, 0.07, 0.004
    s = -zeta * omega + 1j * omega * np.sqrt(1 - zeta**2)
    z = np.exp(np.array([s, np.conj(s)]) * dt)
    back = discrete_to_continuous(z, dt)
    np.testing.assert_allclose(back, [s, np.conj(s)], rtol=1e-12)
    np.testing.assert_allclose(natural_frequency_rad_s(back), omega, rtol=1e-12)
    np.testing.assert_allclose(damping_ratio(back), zeta, rtol=1e-10)
    assert damping_ratio(discrete_to_continuous(0.0, dt)) == 1.0  # dead-beat root
    with pytest.raises(CaseError, match="dt_s"):
        discrete_to_continuous(z, -1.0)


def test_crossing_interpolates_linearly_and_respects_direction():
    x = np.linspace(0.0, 10.0, 11)
    assert crossing(x, 3.3 - x) == pytest.approx(3.3, abs=1e-12)  # exact for a line
    assert crossing(x, 3.3 - x, direction="up") is None
    assert crossing(x, x - 3.3, direction="up") == pytest.approx(3.3, abs=1e-12)
    assert crossing(x, np.ones_like(x)) is None
    assert crossing(x, 2.0 * x, level=5.0) == pytest.approx(2.5, abs=1e-12)
    with pytest.raises(CaseError, match="increasing"):
        crossing(x[::-1], x)


def test_track_eigenvalues_bad_input_names_the_argument():
    with pytest.raises(CaseError, match="square"):
        track_eigenvalues([np.zeros((2, 3))])
    with pytest.raises(CaseError, match="parameter"):
        track_eigenvalues([np.eye(2), np.eye(2)], [0.0])
    with pytest.raises(CaseError, match="n_branches"):
        track_eigenvalues([np.eye(2)], n_branches=3)


def test_dataset_export_carries_units():
    speeds = np.array([0.0, 5.0, 10.0])
    branches = track_eigenvalues([discrete_a(u) for u in speeds], speeds, dt_s=DT_S)
    assert isinstance(branches, EigenBranches)
    ds = branches.to_dataset()
    assert ds["frequency_rad_s"].attrs["units"] == "rad/s"
    assert ds.sizes == {"parameter": 3, "branch": 4}


def test_damping_ratio_closed_forms_and_its_conventions_at_the_origin():
    """zeta of the roots of s^2 + 2 zeta w s + w^2 (closed form), and the documented points.

    The roots of the characteristic polynomial (numpy.roots, not the formula under test) give
    back the zeta they were built with, over- and under-critical; real roots give +-1; the
    origin (z = 1 of any step) is neutral, 0; dead-beat (z = 0, s = -inf) is 1.
    """
    for omega in (0.3, 10.0, 2.0e3):
        for zeta in (-0.4, -0.01, 0.0, 0.02, 0.5, 0.999):
            roots = np.roots([1.0, 2.0 * zeta * omega, omega**2])
            np.testing.assert_allclose(damping_ratio(roots), zeta, atol=1e-12)
    np.testing.assert_array_equal(damping_ratio([-3.0, -1e-9, 2.0, 1e-9]), [1, 1, -1, -1])
    assert damping_ratio(0.0) == 0.0 and damping_ratio(0j) == 0.0
    for dt in (1e-4, 0.01, 1.0):
        assert damping_ratio(discrete_to_continuous(1.0, dt)) == 0.0
        assert damping_ratio(discrete_to_continuous(0.0, dt)) == 1.0
    assert damping_ratio(complex(-np.inf, 0.0)) == 1.0
    assert damping_ratio(np.zeros((2, 3))).shape == (2, 3)


def test_design_region_reads_the_lti_damping_ratio():
    """The synthesis' damping shortfall of a pole pair of damping 0.03 against 0.05: 0.02.

    The pair is built from its closed form ``z = exp(s dt)``; a real pole (damping 1) and a
    pole at z = 1 (s = 0: no oscillation, so no damping requirement) add no shortfall.
    """
    from aeroservo.design.region import region_shortfall

    dt, omega, zeta = 0.01, 20.0, 0.03
    s = -zeta * omega + 1j * omega * np.sqrt(1 - zeta**2)
    z = np.exp(np.array([s, np.conj(s)]) * dt)
    assert region_shortfall(z, dt, 0.0, 0.05) == pytest.approx(0.02, abs=1e-12)
    with_real = np.concatenate([z, [np.exp(-5.0 * dt), 1.0]])
    assert region_shortfall(with_real, dt, 0.0, 0.05) == pytest.approx(0.02, abs=1e-12)


def test_sign_change_search_ends_on_the_secant_of_its_last_bracket():
    # f(x) = 2 - x^2 on [0, 2]: the zero is sqrt(2). After bisection to a bracket of width
    # <= tol the secant's error is bounded by |f''| w^2 / (8 min |f'|) = 2 w^2 / (8 * 2.8)
    # (f'' = -2, |f'| >= 2.8 near the root), far inside tol itself.
    tol = 1e-3
    calls = []

    def f(x):
        calls.append(x)
        return 2.0 - x * x

    x0 = drive_search(sign_change_search(0.0, 2.0, f(0.0), f(2.0), tol), f)
    assert abs(x0 - math.sqrt(2.0)) < 2.0 * tol**2 / (8.0 * 2.8)
    # bisection halves 2 to <= 1e-3 in ceil(log2(2 / 1e-3)) = 11 midpoints (plus the 2 ends)
    assert len(calls) == 2 + math.ceil(math.log2(2.0 / tol))


def test_sign_change_search_stops_at_a_non_finite_value():
    # a NaN at the first midpoint ends the search on the secant of the original bracket
    search = sign_change_search(1.0, 3.0, 4.0, -4.0, 1e-6)
    x0 = drive_search(search, lambda x: math.nan)
    assert x0 == pytest.approx(2.0, abs=0.0)
