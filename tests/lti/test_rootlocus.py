"""Root loci of static output feedback against python-control, Routh-Hurwitz and Jury.

References: python-control's SISO ``root_locus_map`` (an independent polynomial-root
implementation, convention 1 + k G = 0); closed-loop state matrices from ``control.feedback``;
stabilising gain ranges from the Routh-Hurwitz conditions of a quartic and the Jury
conditions of a quadratic, computed from characteristic-polynomial coefficients written out
by hand (no eigenvalues).
"""

import control as ct
import numpy as np
import pytest
import scipy.optimize
import scipy.signal

from aeroservo.errors import CaseError
from aeroservo.figures.rootlocus import plot_root_locus
from aeroservo.lti.rootlocus import (
    closed_loop_matrix,
    gain_root_locus,
    siso_root_locus,
)


def matched_max_distance(a, b):
    """Largest distance between two eigenvalue sets after optimal matching."""
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    return float(np.max(cost[rows, cols]))


def test_siso_locus_equals_python_control_root_locus_map():
    plant = ct.sample_system(ct.tf([2.0, 3.0], [1.0, 0.8, 9.0, 2.0]), 0.05, method="zoh")
    plant_ss = ct.ss(plant)
    gains = np.linspace(0.0, 40.0, 81)
    pc_gains, pc_loci = siso_root_locus(plant, gains)
    # 1 + k G = 0 is u = -k y: our positive-feedback direction K0 = -1.
    locus = gain_root_locus(plant_ss, [[-1.0]], gains)
    for i in range(gains.size):
        # Polynomial roots vs eigenvalues of the closed-loop matrix: both well conditioned
        # here (distinct roots), agreement to ~1e-12; 1e-9 leaves room for root polishing.
        assert matched_max_distance(locus.eigenvalues[i], pc_loci[i]) < 1e-9
    np.testing.assert_allclose(pc_gains, gains)


def test_closed_loop_matrix_matches_control_feedback_with_feedthrough():
    rng = np.random.default_rng(0)
    sys = ct.ss(
        rng.standard_normal((5, 5)) * 0.3,
        rng.standard_normal((5, 2)),
        rng.standard_normal((3, 5)),
        0.2 * rng.standard_normal((3, 2)),
        0.1,
    )
    K = 0.3 * rng.standard_normal((2, 3))
    closed = ct.feedback(sys, ct.ss([], [], [], K, 0.1), sign=+1)  # u = r + K y
    assert (
        matched_max_distance(
            np.linalg.eigvals(closed_loop_matrix(sys, K)), np.linalg.eigvals(closed.A)
        )
        < 1e-10
    )


# 2-DOF plant with a negatively damped second mode (flutter-like), force on DOF 1, velocity
# of DOF 1 measured; u = -kappa * q1dot adds damping.
M2 = np.array([[2.0, 0.3], [0.3, 1.0]])
D2 = np.array([[0.1, 0.0], [0.0, -0.2]])
K2 = np.array([[40.0, -8.0], [-8.0, 90.0]])
B2 = np.array([1.0, 0.0])


def two_dof_plant():
    Minv = np.linalg.inv(M2)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K2, -Minv @ D2]])
    B = np.concatenate([np.zeros(2), Minv @ B2])[:, None]
    C = np.array([[0.0, 0.0, 1.0, 0.0]])
    return ct.ss(A, B, C, 0)


def routh_hurwitz_stable_interval():
    """Stable kappa range of det(M s^2 + (D + kappa B2 e1^T) s + K) from Hurwitz conditions."""
    # Entry (i, j) as coefficients c[power of s, power of kappa].
    entries = np.zeros((2, 2, 3, 2))
    entries[:, :, 2, 0] = M2
    entries[:, :, 1, 0] = D2
    entries[:, :, 1, 1] = np.outer(B2, [1.0, 0.0])
    entries[:, :, 0, 0] = K2
    det = scipy.signal.convolve2d(entries[0, 0], entries[1, 1]) - scipy.signal.convolve2d(
        entries[0, 1], entries[1, 0]
    )
    a = [np.polynomial.Polynomial(det[k]) for k in range(5)]
    conditions = [a[k] for k in range(5)] + [
        a[3] * a[2] * a[1] - a[4] * a[1] ** 2 - a[0] * a[3] ** 2
    ]
    edges = sorted(
        r.real
        for c in conditions
        if c.degree() > 0
        for r in c.roots()
        if abs(r.imag) < 1e-12 and r.real > 0
    )
    points = [0.0] + edges + [edges[-1] * 2 + 1]
    intervals = []
    for lo, hi in zip(points[:-1], points[1:], strict=True):
        mid = 0.5 * (lo + hi)
        if all(c(mid) > 0 for c in conditions):
            intervals.append((lo, hi))
    assert len(intervals) == 1
    return intervals[0]


def test_two_dof_stabilising_range_matches_routh_hurwitz():
    lo, hi = routh_hurwitz_stable_interval()
    assert lo > 0  # open loop is unstable, as designed
    scales = np.linspace(0.0, 1.5 * hi, 301)
    locus = gain_root_locus(two_dof_plant(), [[-1.0]], scales)
    assert not locus.stable[0]
    # Brent refinement to 1e-9 of a grid step; the Hurwitz roots are exact to round-off.
    assert locus.first_stabilising_scale == pytest.approx(lo, rel=1e-6)
    assert locus.first_destabilising_scale == pytest.approx(hi, rel=1e-6)
    [(s_lo, s_hi)] = locus.stable_intervals
    assert (s_lo, s_hi) == pytest.approx((lo, hi), rel=1e-6)


def test_discrete_stabilising_range_matches_jury():
    A = np.array([[1.05, 0.2], [-0.3, 0.7]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[1.0, 0.5]])
    sys = ct.ss(A, b, c, 0, 0.1)
    F = b @ c  # A_cl = A + kappa F, rank one -> det affine in kappa
    trace0, trace1 = np.trace(A), np.trace(F)
    det0 = np.linalg.det(A)
    det1 = A[0, 0] * F[1, 1] + A[1, 1] * F[0, 0] - A[0, 1] * F[1, 0] - A[1, 0] * F[0, 1]
    # z^2 + a1 z + a0 with a1 = -(trace0 + kappa trace1), a0 = det0 + kappa det1.
    # Jury: a0 < 1, a0 > -1, 1 + a1 + a0 > 0, 1 - a1 + a0 > 0 -- each linear in kappa.
    lines = [
        (1 - det0, -det1),
        (1 + det0, det1),
        (1 - trace0 + det0, -trace1 + det1),
        (1 + trace0 + det0, trace1 + det1),
    ]  # constant + slope * kappa > 0
    lower, upper = -np.inf, np.inf
    for const, slope in lines:
        if slope > 0:
            lower = max(lower, -const / slope)
        elif slope < 0:
            upper = min(upper, -const / slope)
    assert lower < upper
    scales = np.linspace(lower - 1.0, upper + 1.0, 201)
    locus = gain_root_locus(sys, [[1.0]], scales)
    assert locus.first_stabilising_scale == pytest.approx(lower, abs=1e-8)
    assert locus.first_destabilising_scale == pytest.approx(upper, abs=1e-8)


def test_plot_writes_png(tmp_path):
    locus = gain_root_locus(two_dof_plant(), [[-1.0]], np.linspace(0.0, 30.0, 61))
    path = plot_root_locus(locus, tmp_path / "locus.png", title="2-DOF")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    discrete = ct.sample_system(two_dof_plant(), 0.05)
    dlocus = gain_root_locus(discrete, [[-1.0]], np.linspace(0.0, 30.0, 61))
    for plane in (False, True):
        out = plot_root_locus(dlocus, tmp_path / f"dlocus_{plane}.png", continuous_plane=plane)
        assert out.read_bytes()[:4] == b"\x89PNG"
    assert not list(tmp_path.glob("*.tmp"))  # atomic write left no temporary file


def test_bad_arguments_raise_case_error(tmp_path):
    plant = two_dof_plant()
    with pytest.raises(CaseError, match="gain_direction"):
        gain_root_locus(plant, np.ones((2, 2)), [0.0, 1.0])
    with pytest.raises(CaseError, match="scales"):
        gain_root_locus(plant, [[1.0]], [1.0, 0.5])
    with pytest.raises(CaseError, match="SISO"):
        siso_root_locus(ct.rss(3, 2, 1), [0.0, 1.0])
    locus = gain_root_locus(plant, [[-1.0]], [0.0, 1.0])
    with pytest.raises(CaseError, match="folder"):
        plot_root_locus(locus, tmp_path / "missing" / "x.png")


def _labelled_discrete_plant(dt=0.01):
    """A random stable discrete plant with the wing model's aileron and sensor names."""
    rng = np.random.default_rng(7)
    sys = ct.drss(6, 2, 1)
    sys = ct.ss(
        0.9 * sys.A / max(1.0, np.max(np.abs(np.linalg.eigvals(sys.A)))),
        sys.B,
        sys.C,
        rng.normal(size=(2, 1)),
        dt,
        inputs=["aileron_deflection_rad"],
        outputs=["bending_velocity_m_s", "twist_rate_rad_s"],
    )
    return sys


def test_actuator_lag_is_the_exact_discrete_first_order_lag():
    from aeroservo.aeroelastic.velocity_locus import velocity_feedback_plant

    dt, tau = 0.01, 0.03
    plant = _labelled_discrete_plant(dt)
    lagged = velocity_feedback_plant(plant, actuator_time_constant_s=tau)
    assert lagged.nstates == plant.nstates + 1
    assert lagged.state_labels[-1] == "actuator_deflection_rad"
    # the lag state after a unit command step is the zero-order-hold sample of 1 - exp(-t/tau)
    n = 40
    t = np.arange(n) * dt
    x = ct.forced_response(lagged, t, np.ones(n), return_x=True).states[-1]
    np.testing.assert_allclose(x, 1.0 - np.exp(-t / tau), atol=1e-12)
    # a lag of unit DC gain leaves the plant's steady-state gain unchanged
    np.testing.assert_allclose(ct.dcgain(lagged), ct.dcgain(plant), rtol=1e-9)
    # as tau -> 0 the zero-order-hold lag becomes the sampled controller's one-step delay:
    # the closed loop equals that of the plant behind a unit delay built by python-control
    gain = [[0.3, -0.2]]
    fast = velocity_feedback_plant(plant, actuator_time_constant_s=1e-6 * dt)
    delayed = ct.series(ct.ss(ct.tf([1.0], [1.0, 0.0], dt)), plant)
    expected = np.linalg.eigvals(closed_loop_matrix(delayed, gain))
    z = np.linalg.eigvals(closed_loop_matrix(fast, gain))
    assert matched_max_distance(z, expected) < 1e-9
    with pytest.raises(CaseError, match="actuator_time_constant_s"):
        velocity_feedback_plant(plant, actuator_time_constant_s=-1.0)
