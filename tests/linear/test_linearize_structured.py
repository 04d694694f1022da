"""The linearisation's fast paths against the direct computations they replace.

References: ``numpy.linalg.eig`` of the dense state matrix (the structured shift-invert
eigen-solver); ``wake_segments`` probed ring by ring (the sparse wake incidence);
``normal_influence`` summed over points (the adjoint kernel); central differences of
``UVLM.loads`` and ``UVLM.solve`` (the analytic load, rate and near-wake columns); the same
wing with its aileron held (a wing without an aileron).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aeroservo.aero.biot_savart import SegmentSoup, adjoint_normal_influence, normal_influence
from aeroservo.aero.uvlm import wake_segments
from aeroservo.config import load_case, with_overrides
from aeroservo.linear import stages
from aeroservo.linear.linearize import linearize

#: Coarse lattice whose hinge (0.75 c) and aileron edge (0.75 L) lie on panel lines with and
#: without the aileron, so both wings have the same lattice.
COARSE = ["discretisation.n_span=8", "discretisation.n_chord=4"]
SPEED, ALPHA = 90.0, math.radians(1.5)


@pytest.fixture(scope="module")
def case():
    # the first-order rate, explicitly (the default is bdf2 since issue 11's calibration):
    # the bdf2 test below compares its columns with these; the calibrated moments stay on
    return with_overrides(load_case("luton1991"), [*COARSE, "aero.circulation_rate=backward"])


@pytest.fixture(scope="module")
def model(case):
    return linearize(case, speed_m_s=SPEED, alpha_rad=ALPHA)


@pytest.mark.parametrize("rate", ["backward", "bdf2"])
def test_structured_eigenvalues_match_a_dense_solve(rate):
    """Shift-invert Arnoldi on the sparse structure against numpy.linalg.eig of dense A.

    Small lattice (2 x 6, 4-chord wake: a few hundred states) so the dense solve is cheap.
    Both are backward stable: the eigenvalues agree to ~1e-12 (1e-9 allowed), and each
    returned vector is an eigenvector of the dense matrix to round-off. Under ``bdf2`` the
    G_(k-2) block must be eliminated as a shift chain (not left in the dense Schur part).
    """
    from aeroservo.linear.state_matrix import ShiftInvert

    small = with_overrides(
        load_case("luton1991"),
        [
            "discretisation.n_span=6",
            "discretisation.n_chord=2",
            "discretisation.wake_length_chords=4",
            f"aero.circulation_rate={rate}",
        ],
    )
    m = linearize(small, speed_m_s=SPEED, alpha_rad=ALPHA)
    solver = ShiftInvert(m.state_matrix, m.layout)
    assert len(solver.chains) == (3 if rate == "bdf2" else 2)  # wake, q history (, G_(k-2))
    z, vecs, part = m.eigen()
    A = np.asarray(m.system.A)
    dense, _ = np.linalg.eig(A)
    assert z.size == m.n_q
    for zi, v in zip(z, vecs.T, strict=True):
        assert np.min(np.abs(dense - zi)) < 1e-9 * max(1.0, abs(zi))
        assert np.linalg.norm(A @ v - zi * v) < 1e-9 * np.linalg.norm(A, 1)
    assert np.all((part > 0) & (part <= 1))


@pytest.mark.parametrize("tail", [True, False])
def test_wake_ring_incidence_matches_wake_segments(tail):
    """Sparse incidence = the segment circulations of a unit ring, ring by ring."""
    n_rows, n_edge = 4, 5
    rng = np.random.default_rng(1)
    pts = rng.standard_normal((n_rows + 1, n_edge + 1, 3))
    inc = stages.wake_ring_incidence(n_rows, n_edge, tail).toarray()
    direction = np.array([1.0, 0.0, 0.0])
    for j in range(n_rows * n_edge):
        unit = np.zeros(n_rows * n_edge)
        unit[j] = 1.0
        soup = wake_segments(pts, unit.reshape(n_rows, n_edge), tail, direction, 100.0)
        assert inc.shape[0] == soup.n_segments
        np.testing.assert_array_equal(inc[:, j], soup.circulation)


@pytest.mark.parametrize("symmetric", [False, True])
def test_adjoint_kernel_equals_summed_normal_influence(symmetric):
    """out[k] = normal_influence(points, weights[k]).sum(axis=0), to round-off."""
    rng = np.random.default_rng(2)
    points = rng.uniform(0.1, 2.0, (40, 3))
    soup = SegmentSoup(rng.uniform(0.0, 2.0, (30, 3)), rng.uniform(0.0, 2.0, (30, 3)))
    weights = rng.standard_normal((3, 40, 3))
    out = adjoint_normal_influence(points, weights, soup, symmetric=symmetric)
    for k in range(3):
        ref = normal_influence(points, weights[k], soup, symmetric=symmetric).sum(axis=0)
        np.testing.assert_allclose(out[k], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_load_columns_match_central_differences_of_the_load_routine(model):
    """d phi/dG and d phi/dG_prev: columns equal central differences of UVLM.loads.

    The loads are quadratic in G and affine in G_prev at fixed geometry, so the central
    difference is exact up to round-off (1e-8 of the column's scale allowed).
    """
    ref = model.reference
    cols = ref.load_columns
    q = np.array(model.operating_point["q_static"])
    system, uvlm = ref.system, ref.system.uvlm
    circ = ref.wake.circulation
    soup = wake_segments(
        ref.influence.wake_points_m, circ, True, uvlm.freestream_direction, uvlm.far_length_m
    )
    g0, gp0 = ref.solution.bound_circulation, ref.wake.bound_circulation

    def phi(g, gp):
        loads = uvlm.loads(ref.influence.geometry, g, gp, soup, circ, 0.0, steady=False)
        return stages.load_functional(system, q, loads)

    h = 1e-3 * np.abs(g0).max()
    for ring in (0, 5, g0.size - 1):
        d = np.zeros(g0.size)
        d[ring] = h
        d = d.reshape(g0.shape)
        fd = (phi(g0 + d, gp0) - phi(g0 - d, gp0)) / (2 * h)
        scale = np.abs(cols.d_bound).max(axis=1)
        np.testing.assert_allclose(cols.d_bound[:, ring], fd, rtol=0, atol=1e-8 * scale.max())
        fd_p = (phi(g0, gp0 + d) - phi(g0, gp0 - d)) / (2 * h)
        np.testing.assert_allclose(
            cols.d_bound_prev[:, ring], fd_p, rtol=0, atol=1e-8 * scale.max()
        )


def test_bdf2_load_columns_are_the_backward_ones_times_the_bdf2_weights(case, model):
    """Under ``bdf2`` d phi/dG_(k-1) and d phi/dG_(k-2), against the backward model's column.

    The rate enters the load only as rho dG/dt times the plate area, so with the backward
    difference d phi/dG_(k-1) = -U / dt, and with (3 G_k - 4 G_(k-1) + G_(k-2)) / (2 dt)
    d phi/dG_(k-1) = -4 U / (2 dt) = 2x and d phi/dG_(k-2) = U / (2 dt) = -1/2x the backward
    column; d phi/dG_k moves by the difference of the G_k weights (3/2 - 1) U / dt. Same
    lattice and geometry: equal to round-off (1e-12 of the column scale). The G_(k-2) column
    also equals a central difference of ``UVLM.loads`` given a G_(k-2) (exact: affine).
    """
    bdf2 = linearize(
        with_overrides(case, ["aero.circulation_rate=bdf2"]), speed_m_s=SPEED, alpha_rad=ALPHA
    )
    back, new = model.reference.load_columns, bdf2.reference.load_columns
    scale = np.abs(back.d_bound_prev).max()
    atol = 1e-12 * scale
    assert back.d_bound_prev2.shape[1] == 0
    np.testing.assert_allclose(new.d_bound_prev, 2.0 * back.d_bound_prev, rtol=0, atol=atol)
    np.testing.assert_allclose(new.d_bound_prev2, -0.5 * back.d_bound_prev, rtol=0, atol=atol)
    np.testing.assert_allclose(
        new.d_bound - back.d_bound, -0.5 * back.d_bound_prev, rtol=0, atol=1e-9 * scale
    )
    ref = bdf2.reference
    q = np.array(bdf2.operating_point["q_static"])
    uvlm = ref.system.uvlm
    circ = ref.wake.circulation
    soup = wake_segments(
        ref.influence.wake_points_m, circ, True, uvlm.freestream_direction, uvlm.far_length_m
    )
    g0, gp0 = ref.solution.bound_circulation, ref.wake.bound_circulation
    gpp0 = ref.wake.bound_circulation_prev

    def phi(gpp):
        loads = uvlm.loads(
            ref.influence.geometry, g0, gp0, soup, circ, 0.0, steady=False, g_prev2=gpp
        )
        return stages.load_functional(ref.system, q, loads)

    h = 1e-3 * np.abs(g0).max()
    for ring in (0, 5, g0.size - 1):
        d = np.zeros(g0.size)
        d[ring] = h
        d = d.reshape(g0.shape)
        fd = (phi(gpp0 + d) - phi(gpp0 - d)) / (2 * h)
        np.testing.assert_allclose(new.d_bound_prev2[:, ring], fd, rtol=0, atol=1e-8 * scale)


def test_rate_and_near_wake_columns_match_full_solves(case, model):
    """Rate/gust columns (exact, from the kinematics) and a near-wake column (chain rule)
    equal central differences of the full UVLM solve.

    Rates and the gust: the solve is quadratic in them, so the central difference is exact
    (1e-7 relative allowed for round-off). Near-wake row 0 moved with the edge: the
    chain rule uses the same moved segments as the full solve, so the two agree to the
    second-order truncation of the central difference (1e-5 relative allowed).
    """
    ref = model.reference
    system, uvlm = ref.system, ref.system.uvlm
    q_s = np.array(model.operating_point["q_static"])
    n_q = model.n_q
    geo = stages.geometric_columns(system, ref.influence, ref.load_columns, q_s, ref.gust, 1e-4)
    names = list(geo.variables)
    for name in ("qdot_" + system.model.labels[0], "qdot_" + system.model.labels[-1], "gust"):
        j = names.index(name)
        h = geo.steps[j]
        res = []
        for sign in (1.0, -1.0):
            qdot = np.zeros(n_q)
            w = 0.0
            if name == "gust":
                w = sign * h
            else:
                qdot[j - n_q] = sign * h
            ref.gust.w_m_s = w
            try:
                sol = uvlm.solve(ref.wake, system.kinematics(q_s, qdot), 0.0)
            finally:
                ref.gust.w_m_s = 0.0
            res.append(stages.load_functional(system, q_s, sol.loads))
        fd = (res[0] - res[1]) / (2 * h)
        np.testing.assert_allclose(geo.d_phi[:, j], fd, rtol=0, atol=1e-7 * np.abs(fd).max())
    # near-wake row 0, torsion coordinate: move the first shed row with the edge (the march's
    # separation edge: UVLM.bound_geometry applies the shed placement, V dt / 2 behind the
    # trailing edge with the sheet near wake)
    from aeroservo.coupled.static import coordinate_fd_steps

    near = stages.near_wake_columns(system, ref.influence, ref.load_columns, q_s, 1, 1e-4)
    j = n_q - 1
    h = coordinate_fd_steps(system, 1e-4)[j]
    dq = np.zeros(n_q)
    dq[j] = h

    def edge(q):
        return uvlm.separation_edge_points(uvlm.bound_geometry(system.kinematics(q, np.zeros(n_q))))

    d_edge = (edge(q_s + dq) - edge(q_s - dq)) / (2 * h)
    res = []
    for sign in (1.0, -1.0):
        pts = np.array(ref.wake.points_m)
        pts[0] += sign * h * d_edge
        sol = uvlm.solve(dataclasses.replace(ref.wake, points_m=pts), ref.kinematics, 0.0)
        res.append(stages.load_functional(system, q_s, sol.loads))
    fd = (res[0] - res[1]) / (2 * h)
    np.testing.assert_allclose(near.d_phi[:, j], fd, rtol=0, atol=1e-5 * np.abs(fd).max())


def test_wing_without_an_aileron_linearises_like_the_held_aileron(case, model):
    """aileron.enabled = false: gust input only, no beta_prev state, same eigenvalues.

    On this lattice both wings have the same panels; with beta = 0 the aileron's hinge line
    changes nothing, and the beta_prev state of the aileron model has a zero row (it only
    feeds the others), so the spectra agree to round-off (1e-9 relative allowed).
    """
    off = linearize(
        with_overrides(case, ["aileron.enabled=false"]), speed_m_s=SPEED, alpha_rad=ALPHA
    )
    assert off.input_labels == ["gust_velocity_m_s"]
    assert off.n_states == model.n_states - 1
    assert "beta_prev_rad" not in off.system.state_labels
    s_on = np.log(model.eigen()[0]) / model.dt_s
    s_off = np.log(off.eigen()[0]) / off.dt_s
    np.testing.assert_allclose(s_off, s_on, rtol=1e-9)
    # the gust column is the same column of the aileron model
    np.testing.assert_allclose(
        np.asarray(off.system.D)[:, 0], np.asarray(model.system.D)[:, 1], rtol=1e-9, atol=1e-12
    )
