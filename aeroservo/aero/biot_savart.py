"""Biot–Savart law for straight vortex segments (thesis section 2.3).

The velocity induced at a point P by a straight filament from A to B of circulation Γ is
(thesis eq. 2.4, written with vectors)

.. math::

    \\mathbf v = \\frac{\\Gamma}{4\\pi}
        \\frac{\\mathbf r_1 \\times \\mathbf r_2}{|\\mathbf r_1 \\times \\mathbf r_2|^2}
        \\, \\mathbf r_0 \\cdot \\left(\\frac{\\mathbf r_1}{|\\mathbf r_1|}
        - \\frac{\\mathbf r_2}{|\\mathbf r_2|}\\right),
    \\qquad \\mathbf r_0 = B - A,\\; \\mathbf r_1 = P - A,\\; \\mathbf r_2 = P - B,

with the sense of the circulation running from A to B (right-hand rule). The singularity on
the filament's line is removed by one of two core models:

``"cutoff"``
    thesis eq. 2.5: the velocity is zero when the perpendicular distance
    :math:`h = |\\mathbf r_1\\times\\mathbf r_2|/|\\mathbf r_0|` from the filament's *line* is
    below ``core_radius``.
``"smooth"``
    a smooth core (Scully / Vatistas n = 1 profile): the factor
    :math:`h^2/(h^2 + r_c^2)` multiplies the singular law, so the velocity goes linearly to zero
    on the line and is within 1 % of the singular law beyond :math:`h = 10 r_c`.

Kernels work on segment *soups* stored as structure-of-arrays (``sx, sy, sz, ex, ey, ez``) so
that the inner loop over segments vectorises; the outer loop over evaluation points runs in
parallel (``prange``). With ``symmetric=True`` every segment also acts through its mirror
image in the plane y = 0: the image of A → B is B' → A' (primes: y negated), which is the
image system of a flow symmetric about y = 0 (a wing with a symmetry plane at its root).

**Compile time.** The kernels are compiled on their first call and cached on disk
(``cache=True``). A parallel kernel and its serial twin (:func:`_grid_velocity_kernel` and
:func:`_grid_velocity_serial`, :func:`_induced_velocity_kernel` and
:func:`_induced_velocity_serial`) call one compiled, cached function for their points
(:func:`_grid_points`, :func:`_point_velocity`) instead of each inlining the loops: the loops
are compiled once, and the parallel kernel's parfor passes see one call (measured: the grid
pair 9.4 -> 5.8 s of compile CPU time, results bit for bit). :data:`KERNELS` lists every
cached kernel with the argument types the public functions call it with, for
``aeroservo compile`` (docs/linear-models.md, "First run: compiling the kernels").
"""

from __future__ import annotations

import math

import numpy as np
from numba import boolean, float64, int64, njit, prange

from aeroservo.errors import CaseError

__all__ = [
    "CORE_MODELS",
    "KERNELS",
    "LatticeSoup",
    "SegmentSoup",
    "VortexGrid",
    "adjoint_normal_influence",
    "induced_velocity",
    "normal_influence",
    "segment_velocity_dense",
]

#: Core models and the integer code the kernels use.
CORE_MODELS: dict[str, int] = {"cutoff": 0, "smooth": 1}

_FOUR_PI_INV = 1.0 / (4.0 * math.pi)


_TINY = 1.0e-300  # keeps the kernel's quotient finite on a segment's line (it multiplies 0)

#: Point-segment pairs below which :func:`induced_velocity` runs the serial kernel (about
#: 13 ms of work on one core at 3.3 ns a pair). A parallel region waits for its slowest
#: thread; on a machine whose cores are busy with other processes a descheduled worker
#: costs a scheduler time slice per call. Measured on the shared 2-core machine, 6 x 20
#: benchmark, 25th step: 7 ms serial, 58 ms with 2 threads and parallel calls of 1e6 pairs.
PARALLEL_MIN_PAIRS = 4_000_000


@njit(fastmath=True, error_model="numpy", inline="always")
def _arms(r1x, r1y, r1z, r2x, r2y, r2z, n1, n2, gamma):
    """``r1 x r2``, ``|r1 x r2|^2`` and the singular law's factor of a segment from its arms.

    The arms are r1 = P - A and r2 = P - B, ``n1``, ``n2`` their lengths and ``gamma`` the
    circulation; the velocity is ``factor * (r1 x r2)`` before the core model. Uses the
    identity ``r0 . (r1/|r1| - r2/|r2|) / |r1 x r2|^2 = (|r1| + |r2|) / (|r1||r2| (|r1||r2| +
    r1 . r2))`` (one division). Degenerate cases need no branch: a zero-length segment or a
    point on the segment's line has r1 x r2 = 0, which the core model cuts off or multiplies
    by 0; ``_TINY`` keeps the quotient finite there. Returns ``(cx, cy, cz, c2, factor)``.
    """
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    c2 = cx * cx + cy * cy + cz * cz
    n12 = n1 * n2
    d12 = r1x * r2x + r1y * r2y + r1z * r2z
    return cx, cy, cz, c2, gamma * _FOUR_PI_INV * (n1 + n2) / (n12 * (n12 + d12) + _TINY)


@njit(fastmath=True, error_model="numpy", inline="always")
def _segment(px, py, pz, ax, ay, az, bx, by, bz, smooth, rc2):
    """Unit-circulation velocity at P of the segment A -> B (branch-free, returns a 3-tuple)."""
    r1x = px - ax
    r1y = py - ay
    r1z = pz - az
    r2x = px - bx
    r2y = py - by
    r2z = pz - bz
    r0x = bx - ax
    r0y = by - ay
    r0z = bz - az
    n1 = math.sqrt(r1x * r1x + r1y * r1y + r1z * r1z)
    n2 = math.sqrt(r2x * r2x + r2y * r2y + r2z * r2z)
    cx, cy, cz, c2, f = _arms(r1x, r1y, r1z, r2x, r2y, r2z, n1, n2, 1.0)
    # |r1 x r2|^2 = h^2 |r0|^2 with h the distance from the segment's line.
    core = rc2 * (r0x * r0x + r0y * r0y + r0z * r0z)
    if smooth:
        f = f * c2 / (c2 + core + _TINY)
    else:
        f = f if c2 > core else 0.0
    return f * cx, f * cy, f * cz


@njit(fastmath=True, error_model="numpy", inline="always")
def _segment_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2):
    """:func:`_segment` of the soup's segment ``j``."""
    return _segment(x, y, z, sx[j], sy[j], sz[j], ex[j], ey[j], ez[j], smooth, rc2)


@njit(fastmath=True, error_model="numpy", inline="always")
def _image_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2):
    """:func:`_segment` of the image of segment ``j`` in y = 0: A -> B mirrors to B' -> A'."""
    return _segment(x, y, z, ex[j], -ey[j], ez[j], sx[j], -sy[j], sz[j], smooth, rc2)


@njit(fastmath=True, error_model="numpy", inline="always")
def _segment_sym(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2, symmetric):
    """:func:`_segment_of` plus, when ``symmetric``, :func:`_image_of` (a 3-tuple)."""
    ux, uy, uz = _segment_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2)
    if symmetric:
        wx, wy, wz = _image_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2)
        ux += wx
        uy += wy
        uz += wz
    return ux, uy, uz


@njit(fastmath=True, error_model="numpy", cache=True)
def _point_velocity(x, y, z, sx, sy, sz, ex, ey, ez, gam, smooth, rc2, symmetric):
    """Velocity at one point of all segments (and their images in y = 0), a 3-tuple.

    Compiled once and called by :func:`_induced_velocity_kernel` and its serial twin, not
    inlined into each ("Compile time" in the module notes)."""
    vx = 0.0
    vy = 0.0
    vz = 0.0
    for j in range(sx.shape[0]):
        g = gam[j]
        ux, uy, uz = _segment_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2)
        vx += g * ux
        vy += g * uy
        vz += g * uz
    if symmetric:
        for j in range(sx.shape[0]):
            g = gam[j]
            ux, uy, uz = _image_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2)
            vx += g * ux
            vy += g * uy
            vz += g * uz
    return vx, vy, vz


@njit(fastmath=True, error_model="numpy", inline="always")
def _points_velocity(out, i, px, py, pz, sx, sy, sz, ex, ey, ez, gam, core_code, rc2, symmetric):
    """Row ``i`` of :func:`_induced_velocity_kernel`'s output (and of its serial twin's)."""
    out[i, 0], out[i, 1], out[i, 2] = _point_velocity(
        px[i], py[i], pz[i], sx, sy, sz, ex, ey, ez, gam, core_code == 1, rc2, symmetric
    )


@njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def _induced_velocity_kernel(px, py, pz, sx, sy, sz, ex, ey, ez, gam, core_code, rc2, symmetric):
    out = np.zeros((px.shape[0], 3))
    for i in prange(px.shape[0]):
        _points_velocity(out, i, px, py, pz, sx, sy, sz, ex, ey, ez, gam, core_code, rc2, symmetric)
    return out


@njit(fastmath=True, error_model="numpy", cache=True)
def _induced_velocity_serial(px, py, pz, sx, sy, sz, ex, ey, ez, gam, core_code, rc2, symmetric):
    """Serial twin of :func:`_induced_velocity_kernel` (same per-point arithmetic)."""
    out = np.zeros((px.shape[0], 3))
    for i in range(px.shape[0]):
        _points_velocity(out, i, px, py, pz, sx, sy, sz, ex, ey, ez, gam, core_code, rc2, symmetric)
    return out


@njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def _normal_influence_kernel(
    px, py, pz, nx, ny, nz, sx, sy, sz, ex, ey, ez, core_code, rc2, symmetric
):
    n_s = sx.shape[0]
    out = np.empty((px.shape[0], n_s))
    smooth = core_code == 1
    for i in prange(px.shape[0]):
        x = px[i]
        y = py[i]
        z = pz[i]
        for j in range(n_s):
            ux, uy, uz = _segment_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2)
            out[i, j] = ux * nx[i] + uy * ny[i] + uz * nz[i]
        if symmetric:
            for j in range(n_s):
                ux, uy, uz = _image_of(x, y, z, sx, sy, sz, ex, ey, ez, j, smooth, rc2)
                out[i, j] += ux * nx[i] + uy * ny[i] + uz * nz[i]
    return out


@njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def _dense_kernel(px, py, pz, sx, sy, sz, ex, ey, ez, core_code, rc2, symmetric):
    n_s = sx.shape[0]
    out = np.empty((px.shape[0], n_s, 3))
    smooth = core_code == 1
    for i in prange(px.shape[0]):
        for j in range(n_s):
            out[i, j, 0], out[i, j, 1], out[i, j, 2] = _segment_sym(
                px[i], py[i], pz[i], sx, sy, sz, ex, ey, ez, j, smooth, rc2, symmetric
            )
    return out


@njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def _adjoint_kernel(px, py, pz, wts, sx, sy, sz, ex, ey, ez, core_code, rc2, symmetric):
    """out[k, j] = sum_i wts[i, k, :] . u(P_i, segment j); parallel over segments (no races)."""
    n_w = wts.shape[1]
    out = np.zeros((n_w, sx.shape[0]))
    smooth = core_code == 1
    for j in prange(sx.shape[0]):
        for i in range(px.shape[0]):
            ux, uy, uz = _segment_sym(
                px[i], py[i], pz[i], sx, sy, sz, ex, ey, ez, j, smooth, rc2, symmetric
            )
            for k in range(n_w):
                out[k, j] += wts[i, k, 0] * ux + wts[i, k, 1] * uy + wts[i, k, 2] * uz
    return out


#: Evaluation points per task of :func:`_grid_velocity_kernel` (each task allocates its own
#: scratch of per-vertex distances, so a task must hold enough work to hide the allocation).
_GRID_BLOCK_POINTS = 8


@njit(fastmath=True, error_model="numpy", inline="always")
def _grid_point_velocity(x, y, z, vx, vy, vz, rx, ry, rz, rn, runs, gam, thr, smooth):
    """Velocity at one point of all vertex-grid runs (a 3-tuple; see :class:`VortexGrid`).

    The vectors to the vertices and their lengths are formed once per point (one square
    root per vertex instead of two per segment); the segments then read them by index.
    """
    for v in range(vx.shape[0]):
        ax = x - vx[v]
        ay = y - vy[v]
        az = z - vz[v]
        rx[v] = ax
        ry[v] = ay
        rz[v] = az
        rn[v] = math.sqrt(ax * ax + ay * ay + az * az)
    ux = 0.0
    uy = 0.0
    uz = 0.0
    for k in range(runs.shape[0]):
        # views, so that every load below is indexed by the loop counter alone (an index
        # like ``t + stride`` gets numba's negative-index wrap-around and stops the SIMD loop)
        a0 = runs[k, 0]
        b0 = a0 + runs[k, 2]
        n = runs[k, 1]
        c0 = runs[k, 3]
        rxa, rya, rza, rna = rx[a0 : a0 + n], ry[a0 : a0 + n], rz[a0 : a0 + n], rn[a0 : a0 + n]
        rxb, ryb, rzb, rnb = rx[b0 : b0 + n], ry[b0 : b0 + n], rz[b0 : b0 + n], rn[b0 : b0 + n]
        gk = gam[c0 : c0 + n]
        tk = thr[c0 : c0 + n]
        for t in range(n):
            cx, cy, cz, c2, f = _arms(
                rxa[t], rya[t], rza[t], rxb[t], ryb[t], rzb[t], rna[t], rnb[t], gk[t]
            )
            core = tk[t]
            if smooth:
                # a point on a vertex has f ~ 1/_TINY; the select (not the product with
                # c2 = 0, which fastmath may fold into an underflowing quotient) zeroes it
                f = f * c2 / (c2 + core + _TINY)
                f = f if c2 > 0.0 else 0.0
            else:
                f = f if c2 > core else 0.0
            ux += f * cx
            uy += f * cy
            uz += f * cz
    return ux, uy, uz


@njit(fastmath=True, error_model="numpy", cache=True)
def _grid_points(out, start, stop, px, py, pz, vx, vy, vz, runs, gam, thr, smooth, symmetric):
    """Velocity at the points ``start..stop - 1`` of the vertex-grid runs into ``out``.

    Allocates its own scratch of per-vertex distances (one block of points of
    :func:`_grid_velocity_kernel`, or all of them in :func:`_grid_velocity_serial`).
    Compiled once and called by both, not inlined into each ("Compile time" in the module
    notes).
    """
    n_v = vx.shape[0]
    rx = np.empty(n_v)
    ry = np.empty(n_v)
    rz = np.empty(n_v)
    rn = np.empty(n_v)
    for i in range(start, stop):
        ux, uy, uz = _grid_point_velocity(
            px[i], py[i], pz[i], vx, vy, vz, rx, ry, rz, rn, runs, gam, thr, smooth
        )
        if symmetric:
            # the image of A -> B in y = 0 is B' -> A'; its velocity at P is the mirror
            # of the velocity of A -> B at the mirror point P' (velocity: a pseudo-vector)
            wx, wy, wz = _grid_point_velocity(
                px[i], -py[i], pz[i], vx, vy, vz, rx, ry, rz, rn, runs, gam, thr, smooth
            )
            ux += wx
            uy -= wy
            uz += wz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz


@njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def _grid_velocity_kernel(px, py, pz, vx, vy, vz, runs, gam, thr, core_code, symmetric):
    """Induced velocity at the points of the vertex-grid runs (parallel over point blocks)."""
    n_p = px.shape[0]
    out = np.zeros((n_p, 3))
    smooth = core_code == 1
    n_blocks = (n_p + _GRID_BLOCK_POINTS - 1) // _GRID_BLOCK_POINTS
    for blk in prange(n_blocks):
        start = blk * _GRID_BLOCK_POINTS
        stop = min(n_p, (blk + 1) * _GRID_BLOCK_POINTS)
        _grid_points(out, start, stop, px, py, pz, vx, vy, vz, runs, gam, thr, smooth, symmetric)
    return out


@njit(fastmath=True, error_model="numpy", cache=True)
def _grid_velocity_serial(px, py, pz, vx, vy, vz, runs, gam, thr, core_code, symmetric):
    """Serial twin of :func:`_grid_velocity_kernel` (same per-point arithmetic)."""
    out = np.zeros((px.shape[0], 3))
    smooth = core_code == 1
    # np.int64(0), not the literal 0: the parallel kernel's int64 start, one compiled signature
    start = np.int64(0)
    _grid_points(out, start, px.shape[0], px, py, pz, vx, vy, vz, runs, gam, thr, smooth, symmetric)
    return out


_V = float64[::1]
_POINTS = (_V, _V, _V)
_SEGMENTS = (_V, _V, _V, _V, _V, _V)
_CORE = (int64, float64, boolean)
_GRID = (_V, _V, _V, int64[:, ::1], _V, _V, int64, boolean)
#: The cached kernels and the argument types the public functions call them with (one
#: signature each): ``aeroservo compile`` compiles these ahead
#: (:func:`aeroservo.kernels.compile_kernels`).
KERNELS = {
    "induced_velocity_parallel": (_induced_velocity_kernel, ((*_POINTS, *_SEGMENTS, _V, *_CORE),)),
    "induced_velocity_serial": (_induced_velocity_serial, ((*_POINTS, *_SEGMENTS, _V, *_CORE),)),
    "grid_velocity_parallel": (_grid_velocity_kernel, ((*_POINTS, *_GRID),)),
    "grid_velocity_serial": (_grid_velocity_serial, ((*_POINTS, *_GRID),)),
    "normal_influence": (_normal_influence_kernel, ((*_POINTS, *_POINTS, *_SEGMENTS, *_CORE),)),
    "segment_velocity_dense": (_dense_kernel, ((*_POINTS, *_SEGMENTS, *_CORE),)),
    "adjoint_normal_influence": (
        _adjoint_kernel,
        ((*_POINTS, float64[:, :, ::1], *_SEGMENTS, *_CORE),),
    ),
}


class VortexGrid:
    """A structured grid of straight vortex segments that share their end points.

    A ring lattice (the bound rings, the wake) is such a grid: its segments run between
    neighbouring vertices, and each vertex is an end point of up to four segments, so the
    kernels form the vector from an evaluation point to each vertex, and its length, once.

    Parameters
    ----------
    vertices : ndarray, shape (n_a, n_b, 3)
        Grid vertices [m].
    circulation_a : ndarray, shape (n_a - 1, n_b)
        Circulation of the segments ``vertices[i, k] -> vertices[i + 1, k]`` [m^2/s].
    circulation_b : ndarray, shape (n_a, n_b - 1)
        Circulation of the segments ``vertices[i, k] -> vertices[i, k + 1]`` [m^2/s].
    """

    __slots__ = ("vertices", "circulation_a", "circulation_b")

    def __init__(self, vertices: np.ndarray, circulation_a: np.ndarray, circulation_b: np.ndarray):
        v = np.asarray(vertices, dtype=float)
        if v.ndim != 3 or v.shape[2] != 3 or v.shape[0] < 1 or v.shape[1] < 1:
            raise CaseError(f"vertices has shape {v.shape}; expected (n_a, n_b, 3), n_a, n_b >= 1")
        n_a, n_b = v.shape[:2]
        ga = np.asarray(circulation_a, dtype=float)
        gb = np.asarray(circulation_b, dtype=float)
        if ga.shape != (n_a - 1, n_b) or gb.shape != (n_a, n_b - 1):
            raise CaseError(
                f"circulations have shapes {ga.shape}, {gb.shape}; expected "
                f"{(n_a - 1, n_b)} and {(n_a, n_b - 1)} for vertices of shape {v.shape}"
            )
        self.vertices = v
        self.circulation_a = ga
        self.circulation_b = gb


def _grid_arrays(grids, rc2: float):
    """Vertices, runs, circulations and core thresholds of grids for :func:`_grid_velocity_kernel`.

    Each grid gives two runs of segments between vertices ``v`` and ``v + stride``: the
    ``a`` segments (stride n_b, contiguous in v) and the ``b`` segments (stride 1; the
    segments that would join one row's last vertex to the next row's first carry zero
    circulation). ``thr`` is ``rc2 |B - A|^2``, the core test ``|r1 x r2|^2 > rc2 |r0|^2``
    of thesis eq. 2.5.
    """
    verts, runs, gams, thrs = [], [], [], []
    v_off = 0
    c_off = 0
    for g in grids:
        v = g.vertices
        n_a, n_b = v.shape[:2]
        flat = v.reshape(-1, 3)
        da = v[1:] - v[:-1]
        gb = np.zeros((n_a, n_b))
        gb[:, :-1] = g.circulation_b
        db = np.zeros((n_a, n_b, 3))
        db[:, :-1] = v[:, 1:] - v[:, :-1]
        n_run_a = (n_a - 1) * n_b
        n_run_b = n_a * n_b - 1
        runs.append((v_off, n_run_a, n_b, c_off))
        runs.append((v_off, n_run_b, 1, c_off + n_run_a))
        gams += [g.circulation_a.ravel(), gb.ravel()[:n_run_b]]
        thrs += [rc2 * np.einsum("ijk,ijk->ij", da, da).ravel()]
        thrs += [rc2 * np.einsum("ijk,ijk->ij", db, db).ravel()[:n_run_b]]
        verts.append(flat)
        v_off += flat.shape[0]
        c_off += n_run_a + n_run_b
    vx, vy, vz = _split(np.concatenate(verts) if verts else np.zeros((0, 3)))
    return (
        vx,
        vy,
        vz,
        np.array(runs, dtype=np.int64).reshape(-1, 4),
        np.ascontiguousarray(np.concatenate(gams)) if gams else np.zeros(0),
        np.ascontiguousarray(np.concatenate(thrs)) if thrs else np.zeros(0),
    )


class SegmentSoup:
    """Straight vortex segments as structure-of-arrays, with their circulations.

    Parameters
    ----------
    starts, ends : ndarray, shape (n_segments, 3)
        Segment end points [m]; positive circulation runs start -> end.
    circulation : ndarray, shape (n_segments,), optional
        Circulation of each segment [m^2/s] (zeros when omitted).
    """

    __slots__ = ("sx", "sy", "sz", "ex", "ey", "ez", "circulation")

    #: The same segments as structured grids (see :class:`LatticeSoup`); None: loose segments.
    grids: tuple[VortexGrid, ...] | None = None

    def __init__(self, starts: np.ndarray, ends: np.ndarray, circulation: np.ndarray | None = None):
        starts = np.asarray(starts, dtype=float).reshape(-1, 3)
        ends = np.asarray(ends, dtype=float).reshape(-1, 3)
        self.sx = np.ascontiguousarray(starts[:, 0])
        self.sy = np.ascontiguousarray(starts[:, 1])
        self.sz = np.ascontiguousarray(starts[:, 2])
        self.ex = np.ascontiguousarray(ends[:, 0])
        self.ey = np.ascontiguousarray(ends[:, 1])
        self.ez = np.ascontiguousarray(ends[:, 2])
        if circulation is None:
            circulation = np.zeros(starts.shape[0])
        self.circulation = np.ascontiguousarray(np.asarray(circulation, dtype=float).ravel())

    @property
    def n_segments(self) -> int:
        """Number of segments."""
        return self.sx.shape[0]

    @property
    def end_points(self) -> tuple[np.ndarray, ...]:
        """``(sx, sy, sz, ex, ey, ez)``, the kernels' segment arguments [m]."""
        return self.sx, self.sy, self.sz, self.ex, self.ey, self.ez

    @staticmethod
    def concatenate(soups: list[SegmentSoup]) -> SegmentSoup:
        """Join several soups into one (order kept; a :class:`LatticeSoup` if all parts are)."""
        out = SegmentSoup(np.zeros((0, 3)), np.zeros((0, 3)))
        for name in SegmentSoup.__slots__:
            parts = [getattr(s, name) for s in soups]
            setattr(out, name, np.ascontiguousarray(np.concatenate(parts)))
        grids = [s.grids if s.n_segments else () for s in soups]
        if any(g is None for g in grids):
            return out
        return _as_lattice_soup(out, tuple(g for part in grids for g in part))


class LatticeSoup(SegmentSoup):
    """Segments of ring lattices (bound rings, wake) that also know their grid structure.

    :func:`induced_velocity` then runs the shared-vertex kernel on ``grids``; the other
    kernels, which return per-segment values, use the segments as listed.

    Parameters
    ----------
    starts, ends, circulation
        As in :class:`SegmentSoup`.
    grids : tuple of VortexGrid
        The same segments with the same circulations (a grid may add segments of zero
        circulation). The circulation is read-only, so the two cannot disagree.
    """

    __slots__ = ("grids",)

    def __init__(self, starts, ends, circulation, grids):
        super().__init__(starts, ends, circulation)
        self.circulation = self.circulation.copy()
        self.circulation.flags.writeable = False
        self.grids = tuple(grids)


def _as_lattice_soup(soup: SegmentSoup, grids) -> LatticeSoup:
    """``soup``'s arrays (not copied) as a :class:`LatticeSoup` with ``grids``."""
    out = LatticeSoup.__new__(LatticeSoup)
    for name in SegmentSoup.__slots__:
        setattr(out, name, getattr(soup, name))
    out.circulation.flags.writeable = False
    out.grids = tuple(grids)
    return out


def _core(core_model: str, core_radius_m: float) -> tuple[int, float]:
    try:
        code = CORE_MODELS[core_model]
    except KeyError:
        raise CaseError(
            f"aero.core_model={core_model!r} is not known; allowed: {sorted(CORE_MODELS)}"
        ) from None
    if not (core_radius_m > 0.0 and math.isfinite(core_radius_m)):
        raise CaseError(f"aero.core_radius_m={core_radius_m!r} must be a finite number > 0 [m]")
    return code, float(core_radius_m) ** 2


def _split(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return (
        np.ascontiguousarray(p[:, 0]),
        np.ascontiguousarray(p[:, 1]),
        np.ascontiguousarray(p[:, 2]),
    )


def induced_velocity(
    points: np.ndarray,
    soup: SegmentSoup,
    core_model: str = "cutoff",
    core_radius_m: float = 1.0e-3,
    symmetric: bool = False,
) -> np.ndarray:
    """Velocity induced by a set of vortex segments at a set of points.

    Parameters
    ----------
    points : ndarray, shape (n_points, 3)
        Evaluation points [m].
    soup : SegmentSoup
        Segments and their circulations [m, m^2/s].
    core_model : {"cutoff", "smooth"}
        Treatment of the filament singularity (see module notes).
    core_radius_m : float
        Cut-off distance h0 of thesis eq. 2.5, or the smooth core radius [m].
    symmetric : bool
        Add the mirror images in y = 0 (symmetry plane at the wing root).

    Returns
    -------
    ndarray, shape (n_points, 3)
        Induced velocity [m/s].
    """
    code, rc2 = _core(core_model, core_radius_m)
    px, py, pz = _split(points)
    if soup.n_segments == 0 or px.shape[0] == 0:
        return np.zeros((px.shape[0], 3))
    pairs = px.shape[0] * soup.n_segments * (2 if symmetric else 1)
    if soup.grids is not None:
        vx, vy, vz, runs, gam, thr = _grid_arrays(soup.grids, rc2)
        kernel = _grid_velocity_kernel if pairs >= PARALLEL_MIN_PAIRS else _grid_velocity_serial
        return kernel(px, py, pz, vx, vy, vz, runs, gam, thr, code, bool(symmetric))
    kernel = _induced_velocity_kernel if pairs >= PARALLEL_MIN_PAIRS else _induced_velocity_serial
    return kernel(px, py, pz, *soup.end_points, soup.circulation, code, rc2, bool(symmetric))


def normal_influence(
    points: np.ndarray,
    normals: np.ndarray,
    soup: SegmentSoup,
    core_model: str = "cutoff",
    core_radius_m: float = 1.0e-3,
    symmetric: bool = False,
) -> np.ndarray:
    """Normal velocity at points per unit circulation of each segment.

    Parameters
    ----------
    points, normals : ndarray, shape (n_points, 3)
        Evaluation points [m] and unit normals there.
    soup : SegmentSoup
        Segments (their circulations are ignored).
    core_model, core_radius_m, symmetric
        As in :func:`induced_velocity`.

    Returns
    -------
    ndarray, shape (n_points, n_segments)
        Normal velocity per unit circulation [1/m].
    """
    code, rc2 = _core(core_model, core_radius_m)
    px, py, pz = _split(points)
    nx, ny, nz = _split(normals)
    return _normal_influence_kernel(
        px, py, pz, nx, ny, nz, *soup.end_points, code, rc2, bool(symmetric)
    )


def segment_velocity_dense(
    points: np.ndarray,
    soup: SegmentSoup,
    core_model: str = "cutoff",
    core_radius_m: float = 1.0e-3,
    symmetric: bool = False,
) -> np.ndarray:
    """Velocity at each point per unit circulation of each segment.

    Parameters
    ----------
    points : ndarray, shape (n_points, 3)
        Evaluation points [m].
    soup : SegmentSoup
        Segments (their circulations are ignored).
    core_model, core_radius_m, symmetric
        As in :func:`induced_velocity`.

    Returns
    -------
    ndarray, shape (n_points, n_segments, 3)
        Velocity per unit circulation [1/m].
    """
    code, rc2 = _core(core_model, core_radius_m)
    px, py, pz = _split(points)
    return _dense_kernel(px, py, pz, *soup.end_points, code, rc2, bool(symmetric))


def adjoint_normal_influence(
    points: np.ndarray,
    weights: np.ndarray,
    soup: SegmentSoup,
    core_model: str = "cutoff",
    core_radius_m: float = 1.0e-3,
    symmetric: bool = False,
) -> np.ndarray:
    """Weighted sums over points of the velocity per unit circulation of each segment.

    ``out[k, j] = sum_i weights[k, i] . u(points[i], segment j)``: for one weighting this is
    ``normal_influence(points, weights[k], soup).sum(axis=0)`` (the weights need not be unit
    vectors), computed for many weightings in one pass over the point-segment pairs. The
    linearisation uses it as an adjoint: with ``weights`` the derivative of a few outputs
    with respect to the velocity at the points, ``out @ incidence`` is the derivative of
    those outputs with respect to the ring circulations, without forming the
    (n_points, n_segments, 3) influence tensor.

    Parameters
    ----------
    points : ndarray, shape (n_points, 3)
        Evaluation points [m].
    weights : ndarray, shape (n_weights, n_points, 3)
        Weight vectors at the points [output per m/s].
    soup : SegmentSoup
        Segments (their circulations are ignored).
    core_model, core_radius_m, symmetric
        As in :func:`induced_velocity`.

    Returns
    -------
    ndarray, shape (n_weights, n_segments)
        Weighted velocity sums per unit circulation [output per m^2/s].
    """
    code, rc2 = _core(core_model, core_radius_m)
    px, py, pz = _split(points)
    w = np.asarray(weights, dtype=float)
    if w.ndim != 3 or w.shape[1] != px.shape[0] or w.shape[2] != 3:
        raise CaseError(
            f"weights has shape {w.shape}; expected (n_weights, {px.shape[0]}, 3) for the points"
        )
    wts = np.ascontiguousarray(np.transpose(w, (1, 0, 2)))
    return _adjoint_kernel(px, py, pz, wts, *soup.end_points, code, rc2, bool(symmetric))
