"""The Biot–Savart kernels against a direct per-segment sum written independently in numpy.

The reference evaluates thesis eq. 2.4 in its textbook form,
``v = Γ/(4π) (r1 × r2)/|r1 × r2|² r0 · (r1/|r1| − r2/|r2|)``, one segment at a time (no shared
vertices, no algebraic identity), with the cut-off of eq. 2.5 (zero inside the distance h0 from
the segment's line) or the smooth factor ``h²/(h² + rc²)``, and the images in y = 0 added as
explicit segments B' -> A'. The kernels use the identity
``r0 · (r1/|r1| − r2/|r2|)/|r1 × r2|² = (|r1| + |r2|)/(|r1||r2|(|r1||r2| + r1 · r2))`` and, for
lattice soups, the vector to each shared vertex formed once per point and images evaluated
at the mirrored point; all of these are exact rewritings, so the two agree to round-off.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import rectangular, uvlm

from aeroservo.aero import biot_savart
from aeroservo.aero.biot_savart import LatticeSoup, SegmentSoup, VortexGrid, induced_velocity
from aeroservo.aero.uvlm import wake_segments
from aeroservo.errors import CaseError

#: Round-off bound relative to the largest velocity: the sums have a few thousand terms of
#: up to Γ/(4π h) with h down to the core radius; float64 round-off of such sums is ~1e-13
#: of the largest term, and a wrong index or image would be O(1).
RTOL = 1.0e-10
CORE_M = 1.0e-3


def direct_sum(points, starts, ends, gam, core_model, rc, symmetric):
    """Velocity at ``points`` of the segments, one segment at a time (thesis eqs. 2.4, 2.5)."""
    if symmetric:
        mirror = np.array([1.0, -1.0, 1.0])
        starts, ends = (
            np.concatenate([starts, ends * mirror]),
            np.concatenate([ends, starts * mirror]),
        )
        gam = np.concatenate([gam, gam])
    out = np.zeros((points.shape[0], 3))
    for a, b, g in zip(starts, ends, gam, strict=True):
        r0 = b - a
        r1 = points - a
        r2 = points - b
        c = np.cross(r1, r2)
        c2 = np.einsum("ij,ij->i", c, c)
        n1 = np.linalg.norm(r1, axis=1)
        n2 = np.linalg.norm(r2, axis=1)
        l0 = np.linalg.norm(r0)
        with np.errstate(divide="ignore", invalid="ignore"):
            u1 = np.where(n1[:, None] > 0, r1 / n1[:, None], 0.0)
            u2 = np.where(n2[:, None] > 0, r2 / n2[:, None], 0.0)
            law = (u1 - u2) @ r0 / c2
            h = np.sqrt(c2) / l0 if l0 > 0 else np.zeros_like(c2)
            if core_model == "cutoff":
                factor = np.where(h > rc, 1.0, 0.0)
            else:
                factor = h**2 / (h**2 + rc**2)
            scale = np.where(c2 > 0, g / (4.0 * np.pi) * law * factor, 0.0)
        out += scale[:, None] * c
    return out


def wavy_wake(n_rows, n_edge, seed):
    """A structured wake-like grid: rows behind a polyline, displaced and rolled a little."""
    rng = np.random.default_rng(seed)
    r = np.arange(n_rows + 1)[:, None]
    k = np.arange(n_edge + 1)[None, :]
    y = 5.0 * k / n_edge
    x = 1.0 + 0.25 * r + 0.02 * np.sin(y)
    z = 0.05 * np.sin(0.7 * r) * y / 5.0 + 0.01 * rng.standard_normal((n_rows + 1, n_edge + 1))
    pts = np.stack(np.broadcast_arrays(x, y + 0.0 * r, z), axis=-1)
    circ = rng.standard_normal((n_rows, n_edge))
    return pts, circ


def loose(soup: SegmentSoup) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    starts = np.stack([soup.sx, soup.sy, soup.sz], axis=1)
    ends = np.stack([soup.ex, soup.ey, soup.ez], axis=1)
    return starts, ends, np.asarray(soup.circulation)


def evaluation_points(grid_pts, seed):
    """Random points near the lattice plus the lattice's own vertices (on its segments)."""
    rng = np.random.default_rng(seed)
    lo, hi = grid_pts.reshape(-1, 3).min(axis=0), grid_pts.reshape(-1, 3).max(axis=0)
    near = lo + (hi - lo) * rng.random((60, 3)) + np.array([0.0, 0.0, -0.1])
    return np.concatenate([near, grid_pts.reshape(-1, 3)[::3]])


@pytest.mark.parametrize("tail", [False, True])
@pytest.mark.parametrize("symmetric", [False, True])
@pytest.mark.parametrize("core_model", ["cutoff", "smooth"])
def test_wake_grid_kernel_matches_a_direct_segment_sum(tail, symmetric, core_model):
    pts, circ = wavy_wake(7, 9, seed=1)
    soup = wake_segments(pts, circ, tail, np.array([0.99, 0.0, 0.1]), 40.0)
    assert isinstance(soup, LatticeSoup)  # the shared-vertex kernel runs
    p = evaluation_points(pts, seed=2)
    ref = direct_sum(p, *loose(soup), core_model, CORE_M, symmetric)
    got = induced_velocity(p, soup, core_model, CORE_M, symmetric)
    plain = induced_velocity(p, SegmentSoup(*loose(soup)), core_model, CORE_M, symmetric)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=RTOL * scale)
    np.testing.assert_allclose(plain, ref, rtol=0.0, atol=RTOL * scale)


@pytest.mark.parametrize("symmetric", [False, True])
def test_bound_and_wake_soup_kernel_matches_a_direct_segment_sum(symmetric):
    root = "symmetry" if symmetric else "isolated"
    model = uvlm(rectangular(4.0, 3, 5, root=root), alpha_rad=0.05, core_radius_m=CORE_M)
    geom = model.bound_geometry(model.rigid_kinematics())
    g = np.random.default_rng(3).standard_normal((5, 3))
    bound = model.bound_segment_soup(geom, g)
    edge = model.separation_edge_points(geom)
    pts, circ = wavy_wake(4, edge.shape[0] - 1, seed=4)
    pts = pts - pts[:1] + edge[None]
    wake = wake_segments(pts, circ, True, model.freestream_direction, 50.0)
    soup = SegmentSoup.concatenate([bound, wake])
    assert isinstance(soup, LatticeSoup) and len(soup.grids) == 2
    p = np.concatenate([geom.control_points_m.reshape(-1, 3), evaluation_points(pts, seed=5)])
    ref = direct_sum(p, *loose(soup), "cutoff", CORE_M, symmetric)
    got = induced_velocity(p, soup, "cutoff", CORE_M, symmetric)
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=RTOL * np.abs(ref).max())


def test_parallel_and_serial_grid_kernels_agree(monkeypatch):
    pts, circ = wavy_wake(30, 20, seed=6)
    soup = wake_segments(pts, circ, True, np.array([1.0, 0.0, 0.0]), 40.0)
    p = pts.reshape(-1, 3)
    monkeypatch.setattr(biot_savart, "PARALLEL_MIN_PAIRS", 0)
    par = induced_velocity(p, soup, symmetric=True)
    monkeypatch.setattr(biot_savart, "PARALLEL_MIN_PAIRS", 10**18)
    ser = induced_velocity(p, soup, symmetric=True)
    np.testing.assert_array_equal(par, ser)  # same per-point arithmetic, no cross-thread sums


def test_lattice_soup_circulation_is_read_only_and_grid_shapes_are_checked():
    pts, circ = wavy_wake(3, 4, seed=7)
    soup = wake_segments(pts, circ, False, np.array([1.0, 0.0, 0.0]), 40.0)
    with pytest.raises(ValueError):
        soup.circulation[0] = 1.0
    with pytest.raises(CaseError, match="circulations have shapes"):
        VortexGrid(pts, circ, circ)
