"""The wake's far-field treecode against the exact Biot–Savart law.

The reference is the per-segment numpy sum of thesis eq. 2.4 with the core of eq. 2.5 in
``test_kernels.direct_sum`` (written independently of both kernels), on a wake rolled up by
a real UVLM march (a symmetric rectangular wing at 0.1 rad, 59 steps: tip vortex, starting
vortex, trailing sheet). The treecode returns a rigorous bound of its error (the Legendre
remainder of the truncated expansion plus the core's effect on far segments, see
:mod:`aeroservo.aero.wake_far_field`); the tests check the error against that bound point by
point, the expansion's order, and that with no block far enough the treecode is the exact
kernel.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import rectangular, uvlm
from test_kernels import direct_sum, loose

from aeroservo.aero.biot_savart import induced_velocity
from aeroservo.aero.uvlm import wake_segments
from aeroservo.aero.wake_far_field import ORDER, FarField, FarFieldError, wake_velocity

CORE_M = 1.0e-3
#: Round-off allowance relative to the largest velocity (sums of ~1e3 terms in float64).
ROUND_OFF = 1.0e-11


@pytest.fixture(scope="module")
def rolled():
    model = uvlm(
        rectangular(4.0, 3, 8, root="symmetry"),
        alpha_rad=0.1,
        core_radius_m=CORE_M,
        wake_length_chords=30.0,
    )
    kin = model.rigid_kinematics()
    state, _ = model.run(kin, 59)
    return model, state, model.solve(state, kin, state.t_s)


def reference(points, wake_pts, circ, tail, model, core_model, symmetric):
    soup = wake_segments(wake_pts, circ, tail, model.freestream_direction, model.far_length_m)
    return direct_sum(points, *loose(soup), core_model, CORE_M, symmetric)


@pytest.mark.slow
@pytest.mark.parametrize("core_model", ["cutoff", "smooth"])
@pytest.mark.parametrize("symmetric", [False, True])
@pytest.mark.parametrize("tail", [False, True])
def test_far_field_error_is_within_its_bound(rolled, core_model, symmetric, tail):
    model, state, sol = rolled
    pts, circ = sol.wake_points_m, state.circulation
    assert circ.shape[0] == 59 and circ.size >= 600
    p = pts.reshape(-1, 3)
    ref = reference(p, pts, circ, tail, model, core_model, symmetric)
    ff = FarField(opening_angle=0.4, leaf_rings=8)
    got, bound = wake_velocity(
        p, pts, circ, ff, core_model, CORE_M, symmetric, tail, model.freestream_direction,
        model.far_length_m,
    )  # fmt: skip
    err = np.linalg.norm(got - ref, axis=1)
    scale = np.abs(ref).max()
    assert np.all(err <= bound + ROUND_OFF * scale)
    # the tree did expand blocks at every point (measured at theta = 0.4: largest error
    # 1.1e-3 - 1.5e-3 of the largest velocity; the bound 23-120x above the error, as it
    # ignores the cancellation between segments)
    assert np.all(bound > 0.0)


def test_far_field_error_falls_with_the_opening_angle_at_the_expansion_order(rolled):
    """Halving theta cuts the error by at least 2^(ORDER + 1): the first term dropped."""
    model, state, sol = rolled
    pts, circ = sol.wake_points_m, state.circulation
    p = pts.reshape(-1, 3)
    exact = induced_velocity(
        p, wake_segments(pts, circ, False, model.freestream_direction, model.far_length_m),
        "cutoff", CORE_M, True,
    )  # fmt: skip
    errs = []
    for theta in (0.4, 0.2):
        got, _ = wake_velocity(p, pts, circ, FarField(theta, leaf_rings=8), "cutoff", CORE_M, True)
        errs.append(np.abs(got - exact).max())
    assert errs[0] / errs[1] > 2.0 ** (ORDER + 1)


@pytest.mark.slow
@pytest.mark.parametrize("tail", [False, True])
def test_with_no_block_far_enough_the_treecode_is_the_exact_kernel(rolled, tail):
    """Every leaf summed directly: checks that each net segment is owned by one leaf."""
    model, state, sol = rolled
    pts, circ = sol.wake_points_m, state.circulation
    p = np.concatenate([pts.reshape(-1, 3), pts.reshape(-1, 3)[::7] + [0.01, 0.02, -0.03]])
    ref = reference(p, pts, circ, tail, model, "cutoff", True)
    got, bound = wake_velocity(
        p, pts, circ, FarField(opening_angle=1e-6, leaf_rings=5), "cutoff", CORE_M, True, tail,
        model.freestream_direction, model.far_length_m,
    )  # fmt: skip
    assert np.all(bound == 0.0)
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=ROUND_OFF * np.abs(ref).max())


@pytest.mark.slow
def test_single_segment_expansion_converges_to_the_biot_savart_law():
    """A lone segment far away: the expansion against eq. 2.4 at growing distance."""
    pts = np.array([[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[0.3, 0.0, 0.1], [0.3, 1.0, 0.0]]])
    circ = np.array([[1.7]])
    errs = []
    for dist in (4.0, 8.0, 16.0):
        p = np.array([[dist, 0.4, 0.7], [-0.3 * dist, dist, -0.2 * dist]])
        ref = direct_sum(p, *loose(wake_segments(pts, circ, False, np.ones(3), 1.0)), "cutoff",
                         CORE_M, False)  # fmt: skip
        got, bound = wake_velocity(p, pts, circ, FarField(0.7, leaf_rings=1), "cutoff", CORE_M)
        err = np.linalg.norm(got - ref, axis=1)
        assert np.all(bound > 0.0) and np.all(err <= bound)
        errs.append(err)
    # the first term dropped is of degree ORDER + 1 in rho: its velocity falls as
    # r^-(ORDER + 3), so doubling the distance cuts the error by 2^(ORDER + 3) (measured ~100)
    assert np.all(errs[0] / errs[1] > 2.0 ** (ORDER + 3))
    assert np.all(errs[1] / errs[2] > 2.0 ** (ORDER + 3))


def test_advance_with_the_far_field_moves_the_wake_within_dt_times_the_bound(rolled):
    model, state, sol = rolled
    exact = model.advance(state, sol)
    ff = FarField(opening_angle=0.4, leaf_rings=8, min_rings=1)
    approx = model.advance(state, sol, far_field=ff)
    pts = sol.wake_points_m
    _, bound = wake_velocity(pts.reshape(-1, 3), pts, state.circulation, ff, **model.core_options())
    moved = np.linalg.norm(approx.points_m - exact.points_m, axis=2).ravel()
    n = moved.size
    assert 0.0 < moved.max() and np.all(moved <= model.dt_s * bound[:n] + 1e-12)
    np.testing.assert_array_equal(approx.circulation, exact.circulation)
    # below min_rings (or theta = 0) the exact kernel runs: bit-identical
    same = model.advance(state, sol, far_field=FarField(min_rings=10**6))
    np.testing.assert_array_equal(same.points_m, exact.points_m)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"opening_angle": -0.1},
        {"opening_angle": 0.9},
        {"opening_angle": True},
        {"leaf_rings": 0},
        {"min_rings": 2.5},
    ],
)
def test_far_field_options_are_checked(kwargs):
    with pytest.raises(FarFieldError):
        FarField(**kwargs)


def test_wake_velocity_checks_its_arguments():
    pts = np.zeros((3, 4, 3))
    with pytest.raises(FarFieldError):
        wake_velocity(np.zeros((1, 3)), pts, np.zeros((3, 3)), FarField())
    with pytest.raises(FarFieldError):
        wake_velocity(np.zeros((1, 3)), pts, np.zeros((2, 3)), FarField(), core_model="soft")


def test_batched_walk_on_a_random_wake_is_within_its_bound_and_each_point_is_its_own():
    """The treecode evaluates its points in batches that descend the tree together.

    On a random wake grid (jittered vertices, random circulations) and random points, each
    point's velocity is within its bound of the exact per-segment sum, and does not depend
    on the points evaluated with it: all at once, shuffled, and one point at a time (a batch
    of one is the per-point walk) agree to round-off. ``error_bound=False`` returns the same
    velocities.
    """
    rng = np.random.default_rng(24)
    n_rows, n_edge = 14, 9
    grid = np.stack(
        np.meshgrid(np.arange(n_rows + 1) * 0.3, np.arange(n_edge + 1) * 0.5, [0.0], indexing="ij"),
        axis=-1,
    )[:, :, 0, :]
    grid = grid + 0.05 * rng.standard_normal(grid.shape) + [0.0, 0.2, 0.0]
    circ = rng.standard_normal((n_rows, n_edge))
    far = grid.reshape(-1, 3).max(axis=0) + 1.0
    points = np.concatenate([grid.reshape(-1, 3)[::2], rng.random((50, 3)) * far - [0.5, 0, 0.5]])
    ff = FarField(opening_angle=0.5, leaf_rings=4, min_rings=1)
    ref = reference(points, grid, circ, False, _Freestream(), "cutoff", True)
    got, bound = wake_velocity(points, grid, circ, ff, "cutoff", CORE_M, True)
    scale = np.abs(ref).max()
    err = np.linalg.norm(got - ref, axis=1)
    assert np.all(err <= bound + ROUND_OFF * scale)
    assert np.count_nonzero(bound) > points.shape[0] // 2  # the tree did expand blocks
    perm = rng.permutation(points.shape[0])
    shuffled, _ = wake_velocity(points[perm], grid, circ, ff, "cutoff", CORE_M, True)
    np.testing.assert_allclose(shuffled, got[perm], rtol=0.0, atol=1e-14 * scale)
    alone = np.concatenate(
        [wake_velocity(p[None], grid, circ, ff, "cutoff", CORE_M, True)[0] for p in points[::3]]
    )
    np.testing.assert_allclose(alone, got[::3], rtol=0.0, atol=1e-14 * scale)
    quick, none = wake_velocity(points, grid, circ, ff, "cutoff", CORE_M, True, error_bound=False)
    assert none is None
    np.testing.assert_array_equal(quick, got)


class _Freestream:
    """What :func:`reference` reads of a model for a wake without a tail."""

    freestream_direction = np.array([1.0, 0.0, 0.0])
    far_length_m = 1.0
