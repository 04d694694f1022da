r"""Far-field (treecode) velocity of a vortex-ring wake, with an error bound (issue 12).

The free wake's convection (:meth:`aeroservo.aero.uvlm.UVLM.advance`) evaluates the velocity
of every wake ring at every wake point: n_points x n_segments pairs per step, the cost that
bounds the linearisation's developed wake at fine lattices. Far from a cluster of rings the
velocity is smooth, and a truncated multipole expansion about the cluster's centre replaces
the cluster's segments (Barnes & Hut 1986; Cartesian Taylor coefficients as in Lindsay &
Krasny 2001, J. Comput. Phys. 172).

**Tree.** The wake's rings (a structured grid, row = age, column = position along the
separation edge) are split recursively in index space, along whichever direction of the
block is longer in space, until a block holds at most :attr:`FarField.leaf_rings` rings.
The grid's segments carry their *net* circulation (the difference of the two rings they
separate, as in :func:`aeroservo.aero.uvlm.wake_segments`), and each segment belongs to one
leaf. So a block's sources are the wake's vorticity (the trailing vortices and the
shed-circulation changes), not its rings: inside a steady sheet the rings' circulations
are large and nearly equal, and a block of rings would carry the strong vortex of its own
boundary, cancelled only by its neighbours (its truncation error does not cancel; measured
at 16 x 32 the ring form had 6x the rms error). Each block has the centre ``c`` of its
vertices' bounding box and the radius ``rho`` of the smallest sphere about ``c`` holding its
vertices (every point of its segments lies within).

**Expansion.** With ``R = P - c`` and ``s = x - c`` for a point x of a segment,

.. math::

    \frac{1}{|R - s|} = \sum_k a_k(R) s^k,\qquad
    a_k = \frac{1}{k!}\,\partial_s^k \frac{1}{|R - s|}\Big|_{s=0}

(multi-indices k), and the Biot–Savart law of the block's segments becomes

.. math::

    v_i(P) = \frac{1}{4\pi} \sum_{k'} a_{k'}(R) \sum_{j,m} \epsilon_{ijm}\, k'_m\,
        \mu_{j,\,k' - e_m},\qquad
    \mu_{j,k} = \sum_{\rm segments} \Gamma \int s^k\, dl_j ,

truncated at ``|k| <= ORDER`` (:data:`ORDER` = 3). The moments of a straight segment are
exact by two-point Gauss quadrature (the integrand is a polynomial of degree <= 3 in the
arc length); a parent's moments are its children's moved
to its centre (binomial shift). The ``a_k`` follow from the recurrence
``|k| r^2 a_k = (2|k| - 1) sum_i R_i a_{k-e_i} - (|k| - 1) sum_i a_{k-2e_i}``,
``a_0 = 1/r``.

**Opening criterion and error bound.** A block is used through its expansion when
``rho <= theta |R|`` (``theta``: :attr:`FarField.opening_angle`); otherwise its children are
visited, and a leaf's segments are summed exactly with the same formula as
:func:`aeroservo.aero.biot_savart.induced_velocity` (net circulation of the shared segments,
the same core model). The Legendre expansion of ``1/|R - s|`` bounds what the truncation
drops: the degree-n term ``|s|^n r^-(n+1) P_n(cos g)`` has an R-gradient of at most
``(n + 1) |s|^n / r^(n+2)`` (because ``(1 - x^2) P_n'^2 <= n (n + 1)(1 - P_n^2)``), so for a
block

.. math::

    |\delta v| \le \frac{\sum_{\rm segments}|\Gamma| L}{4\pi r^2}
        \sum_{n > p} (n + 1)\,\theta^n
    = \frac{\sum|\Gamma| L}{4\pi r^2}\,
      \frac{\theta^{p+1}\,((p + 2) - (p + 1)\theta)}{(1 - \theta)^2},
    \qquad \theta = \rho / r ,

(sums over the block's segments) plus the difference between the exact kernel's vortex
core and the singular law the expansion represents, at most
``sum|Gamma| (h + L h^2 / d^2) / (4 pi d^2)`` with h the core radius and ``d = r - rho``
(a far point is inside a cut-off core only beyond a segment's end,
where the singular velocity is below ``Gamma h / (4 pi d^2)``). :func:`wake_velocity` returns
the sum of these bounds over the blocks it expanded, point by point: a rigorous a-posteriori
bound of its difference from the exact kernel (pessimistic: it ignores the cancellation
between segments; ``tests/aero/test_wake_far_field.py`` measures both).

**Evaluation in batches** (issue 24). The points are listed along a Morton (Z-order) curve
and taken 64 at a time; a batch walks the tree together, each point testing the opening
criterion for itself, so the blocks expanded and the leaves summed are those of each point's
own walk, in the same order (each point's velocity is the same sum of the same terms: the
results change by round-off only, 2e-16 of the largest velocity at 16 x 32). What the batch
buys is that a block's expansion, or a leaf's segments, is applied to all the points of the
batch that reach it in one loop over the points, which vectorises (AVX2). The error bound
costs a square root and three divisions per expansion: ``error_bound=False`` (the wake's
convection, which does not read it) skips it. Measured on the full 16 x 32 developed wake
(7 889 points, one thread, min of 7 interleaved calls, load 9): 101 ms per call before,
71 ms with the bound, 64 ms without (docs/linear-models.md, "The 16 x 32 linearisation
toward 8 s").

The image system of a symmetric wing (``symmetric=True``) is handled as in
:mod:`aeroservo.aero.biot_savart`: the image's velocity at P is the mirror of the wake's
velocity at the mirror point.

**Measured** (16 x 32 developed wake of ``luton1991``, 160 rows, 7 889 points, one core): at
``theta`` = 0.2 / 0.3 / 0.5 the wake-on-wake velocity costs 1/2.4, 1/4.5, 1/8.6 of the exact
kernel with a largest error of 5e-6, 5e-5, 7e-4 of the largest velocity. That is not
accurate enough for the linear model: the free-wake roll-up amplifies any change of the
velocities (the oldest rows of the tip vortex moved by 0.15 m at theta = 0.3), and the
torsion branch's damping ratio moves by 1e-5 (0.3), 5e-6 (0.2), 6e-7 (0.1, already slower
than the exact kernel) relative; a random relative noise of 1e-9 on the exact velocities
already moves it 2.7e-7. What users read moves far less than the lattice's own error:
the 16 x 32 flutter speed changes by 5e-7 relative at theta = 0.3 (3e-6 at 0.2), against
a discretisation error of ~0.2 % (docs/linear-models.md, "The treecode as a case setting").
So a case's ``aero.wake_far_field_opening_angle = "auto"`` (the default) runs the treecode at
:data:`AUTO_OPENING_ANGLE` for wakes of at least :data:`AUTO_MIN_WAKE_RINGS` rings
(:func:`far_field_for_wake`; ``UVLM.far_field``), and the exact kernel below.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import boolean, float64, int64, njit, prange, types

from aeroservo.aero.biot_savart import CORE_MODELS, LatticeSoup, VortexGrid, induced_velocity
from aeroservo.errors import AeroservoError

__all__ = [
    "AUTO_MIN_WAKE_RINGS",
    "AUTO_OPENING_ANGLE",
    "ORDER",
    "FarField",
    "FarFieldError",
    "KERNELS",
    "far_field_for_wake",
    "kernel_summary",
    "wake_velocity",
]

#: Highest moment order |k| of the expansion (3: up to the octupole).
ORDER = 3
#: Opening angle of the setting ``"auto"`` (``aero.wake_far_field_opening_angle``): measured
#: at 16 x 32, it moves the flutter speed of ``luton1991`` far less than the lattice's own
#: discretisation error (docs/linear-models.md, "The treecode as a case setting").
AUTO_OPENING_ANGLE = 0.3
#: ``"auto"`` uses the treecode only for wakes that hold at least this many rings when full:
#: above every wake the test suite builds from a case (largest ~2 500) and the default
#: 4 x 16 lattice of ``luton1991`` at every speed above 10 m/s (960 rings at 47 m/s and
#: above, 4 780 at 10 m/s, where Hamming's step limit adds rows), so those stay exact bit for
#: bit; the 16 x 32 benchmark (7 680) and 16 x 16 (6 144) use the tree.
AUTO_MIN_WAKE_RINGS = 5000

_FOUR_PI_INV = 1.0 / (4.0 * math.pi)
_TINY = 1.0e-300
#: Two-point Gauss-Legendre nodes on [0, 1] (weights 1/2): exact for cubics.
_GAUSS = (0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0))


class FarFieldError(AeroservoError, ValueError):
    """A far-field option is out of range (names the field, the value and what is allowed)."""


@dataclasses.dataclass(frozen=True)
class FarField:
    """Accuracy of the wake's far-field approximation (see the module notes).

    Parameters
    ----------
    opening_angle : float
        theta in [0, 0.7]: a block of rings of radius rho is expanded at a point at distance
        r from its centre when ``rho <= theta r``. 0 expands nothing (the exact kernel).
    leaf_rings : int
        Largest number of rings in a block that is not split further (>= 1).
    min_rings : int
        Wakes with fewer rings use the exact kernel (the tree does not pay there).
    """

    opening_angle: float = 0.3
    leaf_rings: int = 16
    min_rings: int = 512

    def __post_init__(self):
        t = self.opening_angle
        if isinstance(t, bool) or not (isinstance(t, (int, float)) and 0.0 <= t <= 0.7):
            raise FarFieldError(f"opening_angle={t!r} must be a number in [0, 0.7]")
        for name in ("leaf_rings", "min_rings"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise FarFieldError(f"{name}={v!r} must be an integer >= 1")


def far_field_for_wake(
    opening_angle: float | str | None, min_rings: int, wake_rings: int
) -> FarField | None:
    """The far field a setting gives a wake of ``wake_rings`` rings when full (None: exact).

    Parameters
    ----------
    opening_angle : float, "auto" or None
        ``aero.wake_far_field_opening_angle``: None or 0 the exact kernel; a number in
        (0, 0.7] the treecode at that angle; ``"auto"`` the treecode at
        :data:`AUTO_OPENING_ANGLE` when ``wake_rings >= AUTO_MIN_WAKE_RINGS``, else exact.
    min_rings : int
        :attr:`FarField.min_rings`: a step whose wake holds fewer rings uses the exact kernel.
    wake_rings : int
        Rings of the full (truncated) wake: rows x separation-edge segments.

    Returns
    -------
    FarField or None
        None when no step of this wake would use the tree (the exact kernel, bit for bit).
    """
    theta = opening_angle
    if theta == "auto":
        theta = AUTO_OPENING_ANGLE if wake_rings >= AUTO_MIN_WAKE_RINGS else None
    elif isinstance(theta, str):
        raise FarFieldError(
            f"opening_angle={theta!r} is not known; allowed: 'auto', None or a number in [0, 0.7]"
        )
    if theta is None:
        FarField(min_rings=min_rings)  # still check min_rings
        return None
    far_field = FarField(opening_angle=theta, min_rings=min_rings)
    if far_field.opening_angle == 0.0 or wake_rings < far_field.min_rings:
        return None
    return far_field


def kernel_summary(far_field: FarField | None) -> dict:
    """Which kernel convects a wake, for metadata and ``--json``.

    Returns
    -------
    dict
        ``wake_kernel`` ("exact" or "treecode"), ``wake_far_field_opening_angle`` (theta, or
        None for the exact kernel) and ``wake_far_field_min_rings`` (None when exact).
    """
    if far_field is None or far_field.opening_angle == 0.0:
        return {
            "wake_kernel": "exact",
            "wake_far_field_opening_angle": None,
            "wake_far_field_min_rings": None,
        }
    return {
        "wake_kernel": "treecode",
        "wake_far_field_opening_angle": float(far_field.opening_angle),
        "wake_far_field_min_rings": int(far_field.min_rings),
    }


# ---------------------------------------------------------------------- multi-index tables
def _multi_index_tables(order: int):
    """Exponents of |k| <= order + 1, and the index tables the kernels use."""
    ks = [
        (a, b, n - a - b)
        for n in range(order + 2)
        for a in range(n, -1, -1)
        for b in range(n - a, -1, -1)
    ]
    index = {k: i for i, k in enumerate(ks)}
    n_q = len(ks)
    n_p = sum(1 for k in ks if sum(k) <= order)
    exps = np.array(ks, dtype=np.int64)
    deg = exps.sum(axis=1)
    minus1 = np.full((n_q, 3), -1, dtype=np.int64)
    minus2 = np.full((n_q, 3), -1, dtype=np.int64)
    for q, k in enumerate(ks):
        for i in range(3):
            if k[i] >= 1:
                minus1[q, i] = index[tuple(k[m] - (m == i) for m in range(3))]
            if k[i] >= 2:
                minus2[q, i] = index[tuple(k[m] - 2 * (m == i) for m in range(3))]
    # C[i, q'] = sum factor * mu[j, src]: (q', i, j, src, factor)
    eps = np.zeros((3, 3, 3))
    for i, j, m in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, m], eps[i, m, j] = 1.0, -1.0
    coef = []
    for q, k in enumerate(ks):
        if sum(k) == 0:
            continue
        for m in range(3):
            if k[m] == 0:
                continue
            src = index[tuple(k[t] - (t == m) for t in range(3))]
            for i in range(3):
                for j in range(3):
                    if eps[i, j, m] != 0.0:
                        coef.append((q, i, j, src, eps[i, j, m] * k[m] * _FOUR_PI_INV))
    c_int = np.array([c[:4] for c in coef], dtype=np.int64)
    c_val = np.array([c[4] for c in coef])
    # shift: mu'[j, k] = sum_{l <= k} binom(k, l) t^(k - l) mu[j, l]
    shift = []
    for q, k in enumerate(ks[:n_p]):
        for l_idx, l in enumerate(ks[:n_p]):
            if all(l[m] <= k[m] for m in range(3)):
                b = math.comb(k[0], l[0]) * math.comb(k[1], l[1]) * math.comb(k[2], l[2])
                shift.append((q, l_idx, k[0] - l[0], k[1] - l[1], k[2] - l[2], b))
    s_arr = np.array(shift, dtype=np.int64)
    return exps, deg, minus1, minus2, c_int, c_val, s_arr, n_p


_EXPS, _DEG, _MINUS1, _MINUS2, _COEF_INT, _COEF_VAL, _SHIFT, _N_P = _multi_index_tables(ORDER)
_N_Q = _EXPS.shape[0]


# ---------------------------------------------------------------------- tree
@njit(cache=True)
def _build_tree(verts, leaf_rings):
    """Blocks (r0, r1, k0, k1) of rings, half-open, and their children (-1: a leaf).

    Breadth first, so every parent precedes its children."""
    nr = verts.shape[0] - 1
    ne = verts.shape[1] - 1
    cap = 2 * nr * ne + 1
    box = np.empty((cap, 4), dtype=np.int64)
    child = np.full((cap, 2), -1, dtype=np.int64)
    box[0, 0], box[0, 1], box[0, 2], box[0, 3] = 0, nr, 0, ne
    n = 1
    i = 0
    while i < n:
        r0, r1, k0, k1 = box[i, 0], box[i, 1], box[i, 2], box[i, 3]
        if (r1 - r0) * (k1 - k0) > leaf_rings:
            rm = (r0 + r1) // 2
            km = (k0 + k1) // 2
            er = 0.0
            ek = 0.0
            if r1 - r0 > 1:
                er = np.sqrt(np.sum((verts[r1, km] - verts[r0, km]) ** 2))
            if k1 - k0 > 1:
                ek = np.sqrt(np.sum((verts[rm, k1] - verts[rm, k0]) ** 2))
            box[n] = box[i]
            box[n + 1] = box[i]
            if er >= ek:
                box[n, 1] = rm
                box[n + 1, 0] = rm
            else:
                box[n, 3] = km
                box[n + 1, 2] = km
            child[i, 0] = n
            child[i, 1] = n + 1
            n += 2
        i += 1
    return box[:n].copy(), child[:n].copy()


@njit(cache=True)
def _add_segment_moments(mu, ax, ay, az, bx, by, bz, g, exps, n_p, pw):
    """mu[j, k] += g int s^k dl_j over the segment a -> b (a, b relative to the centre).

    ``pw``: scratch of shape (3, 4) for the powers (allocated once by the caller: one
    allocation per segment was a third of the tree's set-up).
    """
    dx = bx - ax
    dy = by - ay
    dz = bz - az
    for gi in range(2):
        t = _GAUSS[gi]
        x = ax + t * dx
        y = ay + t * dy
        z = az + t * dz
        pw[0, 0] = pw[1, 0] = pw[2, 0] = 1.0
        for e in range(1, 4):
            pw[0, e] = pw[0, e - 1] * x
            pw[1, e] = pw[1, e - 1] * y
            pw[2, e] = pw[2, e - 1] * z
        for q in range(n_p):
            w = 0.5 * g * pw[0, exps[q, 0]] * pw[1, exps[q, 1]] * pw[2, exps[q, 2]]
            mu[0, q] += w * dx
            mu[1, q] += w * dy
            mu[2, q] += w * dz


@njit(cache=True)
def _node_data(verts, box, child, off, seg, exps, shift, c_int, c_val, n_p, n_q):
    """Centre, radius^2, far-field coefficients and error-bound sums of every block."""
    n_nodes = box.shape[0]
    center = np.empty((n_nodes, 3))
    rho2 = np.empty(n_nodes)
    mu = np.zeros((n_nodes, 3, n_p))
    s_gl = np.zeros(n_nodes)  # sum |Gamma| L over the block's segments
    s_g = np.zeros(n_nodes)  # sum |Gamma| over the block's segments
    lmax = np.zeros(n_nodes)
    pw = np.empty((3, 4))
    for i in range(n_nodes):
        r0, r1, k0, k1 = box[i, 0], box[i, 1], box[i, 2], box[i, 3]
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for r in range(r0, r1 + 1):
            for k in range(k0, k1 + 1):
                for d in range(3):
                    lo[d] = min(lo[d], verts[r, k, d])
                    hi[d] = max(hi[d], verts[r, k, d])
        for d in range(3):
            center[i, d] = 0.5 * (lo[d] + hi[d])
        m2 = 0.0
        for r in range(r0, r1 + 1):
            for k in range(k0, k1 + 1):
                e = 0.0
                for d in range(3):
                    e += (verts[r, k, d] - center[i, d]) ** 2
                m2 = max(m2, e)
        rho2[i] = m2
    for i in range(n_nodes - 1, -1, -1):
        cx, cy, cz = center[i, 0], center[i, 1], center[i, 2]
        if child[i, 0] < 0:
            for p in range(off[i], off[i + 1]):
                g = seg[p, 6]
                length = math.sqrt(
                    (seg[p, 3] - seg[p, 0]) ** 2
                    + (seg[p, 4] - seg[p, 1]) ** 2
                    + (seg[p, 5] - seg[p, 2]) ** 2
                )
                s_gl[i] += abs(g) * length
                s_g[i] += abs(g)
                lmax[i] = max(lmax[i], length)
                _add_segment_moments(
                    mu[i], seg[p, 0] - cx, seg[p, 1] - cy, seg[p, 2] - cz,
                    seg[p, 3] - cx, seg[p, 4] - cy, seg[p, 5] - cz, g, exps, n_p, pw,
                )  # fmt: skip
        else:
            for c in range(2):
                ch = child[i, c]
                tx = center[ch, 0] - cx
                ty = center[ch, 1] - cy
                tz = center[ch, 2] - cz
                pw[0, 0] = pw[1, 0] = pw[2, 0] = 1.0
                for e in range(1, 4):  # powers by products, not pow() calls
                    pw[0, e] = pw[0, e - 1] * tx
                    pw[1, e] = pw[1, e - 1] * ty
                    pw[2, e] = pw[2, e - 1] * tz
                for row in range(shift.shape[0]):
                    q, src = shift[row, 0], shift[row, 1]
                    f = (
                        shift[row, 5]
                        * pw[0, shift[row, 2]]
                        * pw[1, shift[row, 3]]
                        * pw[2, shift[row, 4]]
                    )
                    for j in range(3):
                        mu[i, j, q] += f * mu[ch, j, src]
                s_gl[i] += s_gl[ch]
                s_g[i] += s_g[ch]
                lmax[i] = max(lmax[i], lmax[ch])
    coef = np.zeros((n_nodes, n_q, 3))
    for i in range(n_nodes):
        for row in range(c_int.shape[0]):
            coef[i, c_int[row, 0], c_int[row, 1]] += (
                c_val[row] * mu[i, c_int[row, 2], c_int[row, 3]]
            )
    return center, rho2, coef, s_gl, s_g, lmax


@njit(cache=True)
def _leaf_segments(verts, gam, box, child, rc2):
    """The grid's segments with their net circulations, each owned by one leaf.

    Row segment ``V[r, k] -> V[r, k+1]`` (circulation ``Gamma(r-1, k) - Gamma(r, k)``) belongs
    to the leaf of ring (min(r, n_rows - 1), k); column segment ``V[r, k] -> V[r+1, k]``
    (``Gamma(r, k) - Gamma(r, k-1)``) to the leaf of ring (r, min(k, n_edge - 1)). Returns the
    offsets of each block's segments (empty for inner blocks) and the segments (a, b, Gamma,
    core threshold ``rc2 |b - a|^2``).
    """
    nr = gam.shape[0]
    ne = gam.shape[1]
    n_nodes = box.shape[0]
    off = np.zeros(n_nodes + 1, dtype=np.int64)
    for i in range(n_nodes):
        n = 0
        if child[i, 0] < 0:
            rows = box[i, 1] - box[i, 0] + (1 if box[i, 1] == nr else 0)
            cols = box[i, 3] - box[i, 2] + (1 if box[i, 3] == ne else 0)
            n = rows * (box[i, 3] - box[i, 2]) + cols * (box[i, 1] - box[i, 0])
        off[i + 1] = off[i] + n
    seg = np.empty((off[-1], 8))
    for i in range(n_nodes):
        if child[i, 0] >= 0:
            continue
        r0, r1, k0, k1 = box[i, 0], box[i, 1], box[i, 2], box[i, 3]
        p = off[i]
        for r in range(r0, r1 + (1 if r1 == nr else 0)):
            for k in range(k0, k1):
                seg[p, 0:3] = verts[r, k]
                seg[p, 3:6] = verts[r, k + 1]
                seg[p, 6] = (gam[r - 1, k] if r > 0 else 0.0) - (gam[r, k] if r < nr else 0.0)
                p += 1
        for k in range(k0, k1 + (1 if k1 == ne else 0)):
            for r in range(r0, r1):
                seg[p, 0:3] = verts[r, k]
                seg[p, 3:6] = verts[r + 1, k]
                seg[p, 6] = (gam[r, k] if k < ne else 0.0) - (gam[r, k - 1] if k > 0 else 0.0)
                p += 1
    for p in range(seg.shape[0]):
        seg[p, 7] = rc2 * (
            (seg[p, 3] - seg[p, 0]) ** 2
            + (seg[p, 4] - seg[p, 1]) ** 2
            + (seg[p, 5] - seg[p, 2]) ** 2
        )
    return off, seg


# ---------------------------------------------------------------------- evaluation
@njit(fastmath=True, error_model="numpy", inline="always")
def _far_bound(r2, inv_r2, inv_r, rho2, s_gl, s_g, lmax, core_h):
    """Bound of one expanded block's error (module notes), for ORDER = 3."""
    th = math.sqrt(rho2) * inv_r
    th2 = th * th
    d = r2 * inv_r - math.sqrt(rho2)
    d2 = d * d
    trunc = s_gl * inv_r2 * th2 * th2 * ((ORDER + 2) - (ORDER + 1) * th) / ((1.0 - th) * (1.0 - th))
    core = s_g * (core_h + lmax * core_h * core_h / d2) / d2
    return _FOUR_PI_INV * (trunc + core)


@njit(fastmath=True, error_model="numpy", inline="always")
def _far_batch(m, far, c, f):
    """Velocities at ``m`` points of one block's coefficients ``c`` (n_q, 3), into ``f``.

    ``far[:, t]`` is (R_x, R_y, R_z, 1/|R|^2) of point t; component d of its velocity goes
    to ``f[t + d * _BATCH_POINTS]``. The recurrence of the module notes for the ``a_k``
    written out for ORDER = 3 (|k| <= 4, the order of ``_EXPS``; the tests check the
    velocities against the exact kernel and the error bound), then ``v = sum_k c_k a_k``
    (k >= 1), per point; the ``a_k`` are held in scalars so that the loop over the points
    vectorises. The three components are stored at constant offsets of one
    flat array: written to three rows of a 2-d array (or to three arrays), LLVM cannot
    prove that the stores do not overlap and leaves the loop scalar (measured: 3x slower).
    """
    for t in range(m):
        x = far[0, t]
        y = far[1, t]
        z = far[2, t]
        s = far[3, t]
        a0 = math.sqrt(s)
        a1 = (x * a0) * s
        a2 = (y * a0) * s
        a3 = (z * a0) * s
        a4 = (3.0 * x * a1 - a0) * s * 0.5
        a5 = (3.0 * (x * a2 + y * a1)) * s * 0.5
        a6 = (3.0 * (x * a3 + z * a1)) * s * 0.5
        a7 = (3.0 * y * a2 - a0) * s * 0.5
        a8 = (3.0 * (y * a3 + z * a2)) * s * 0.5
        a9 = (3.0 * z * a3 - a0) * s * 0.5
        a10 = (5.0 * x * a4 - 2.0 * a1) * s / 3.0
        a11 = (5.0 * (x * a5 + y * a4) - 2.0 * a2) * s / 3.0
        a12 = (5.0 * (x * a6 + z * a4) - 2.0 * a3) * s / 3.0
        a13 = (5.0 * (x * a7 + y * a5) - 2.0 * a1) * s / 3.0
        a14 = (5.0 * (x * a8 + y * a6 + z * a5)) * s / 3.0
        a15 = (5.0 * (x * a9 + z * a6) - 2.0 * a1) * s / 3.0
        a16 = (5.0 * y * a7 - 2.0 * a2) * s / 3.0
        a17 = (5.0 * (y * a8 + z * a7) - 2.0 * a3) * s / 3.0
        a18 = (5.0 * (y * a9 + z * a8) - 2.0 * a2) * s / 3.0
        a19 = (5.0 * z * a9 - 2.0 * a3) * s / 3.0
        a20 = (7.0 * x * a10 - 3.0 * a4) * s * 0.25
        a21 = (7.0 * (x * a11 + y * a10) - 3.0 * a5) * s * 0.25
        a22 = (7.0 * (x * a12 + z * a10) - 3.0 * a6) * s * 0.25
        a23 = (7.0 * (x * a13 + y * a11) - 3.0 * (a7 + a4)) * s * 0.25
        a24 = (7.0 * (x * a14 + y * a12 + z * a11) - 3.0 * a8) * s * 0.25
        a25 = (7.0 * (x * a15 + z * a12) - 3.0 * (a9 + a4)) * s * 0.25
        a26 = (7.0 * (x * a16 + y * a13) - 3.0 * a5) * s * 0.25
        a27 = (7.0 * (x * a17 + y * a14 + z * a13) - 3.0 * a6) * s * 0.25
        a28 = (7.0 * (x * a18 + y * a15 + z * a14) - 3.0 * a5) * s * 0.25
        a29 = (7.0 * (x * a19 + z * a15) - 3.0 * a6) * s * 0.25
        a30 = (7.0 * y * a16 - 3.0 * a7) * s * 0.25
        a31 = (7.0 * (y * a17 + z * a16) - 3.0 * a8) * s * 0.25
        a32 = (7.0 * (y * a18 + z * a17) - 3.0 * (a9 + a7)) * s * 0.25
        a33 = (7.0 * (y * a19 + z * a18) - 3.0 * a8) * s * 0.25
        a34 = (7.0 * z * a19 - 3.0 * a9) * s * 0.25
        # the three components written out: a loop over them (one expression) leaves the
        # loop over the points scalar (measured 3.7x slower); four terms a line, kept so
        # fmt: off
        f[t] = (
            c[1, 0] * a1 + c[2, 0] * a2 + c[3, 0] * a3 + c[4, 0] * a4
            + c[5, 0] * a5 + c[6, 0] * a6 + c[7, 0] * a7 + c[8, 0] * a8
            + c[9, 0] * a9 + c[10, 0] * a10 + c[11, 0] * a11 + c[12, 0] * a12
            + c[13, 0] * a13 + c[14, 0] * a14 + c[15, 0] * a15 + c[16, 0] * a16
            + c[17, 0] * a17 + c[18, 0] * a18 + c[19, 0] * a19 + c[20, 0] * a20
            + c[21, 0] * a21 + c[22, 0] * a22 + c[23, 0] * a23 + c[24, 0] * a24
            + c[25, 0] * a25 + c[26, 0] * a26 + c[27, 0] * a27 + c[28, 0] * a28
            + c[29, 0] * a29 + c[30, 0] * a30 + c[31, 0] * a31 + c[32, 0] * a32
            + c[33, 0] * a33 + c[34, 0] * a34
        )
        f[t + _BATCH_POINTS] = (
            c[1, 1] * a1 + c[2, 1] * a2 + c[3, 1] * a3 + c[4, 1] * a4
            + c[5, 1] * a5 + c[6, 1] * a6 + c[7, 1] * a7 + c[8, 1] * a8
            + c[9, 1] * a9 + c[10, 1] * a10 + c[11, 1] * a11 + c[12, 1] * a12
            + c[13, 1] * a13 + c[14, 1] * a14 + c[15, 1] * a15 + c[16, 1] * a16
            + c[17, 1] * a17 + c[18, 1] * a18 + c[19, 1] * a19 + c[20, 1] * a20
            + c[21, 1] * a21 + c[22, 1] * a22 + c[23, 1] * a23 + c[24, 1] * a24
            + c[25, 1] * a25 + c[26, 1] * a26 + c[27, 1] * a27 + c[28, 1] * a28
            + c[29, 1] * a29 + c[30, 1] * a30 + c[31, 1] * a31 + c[32, 1] * a32
            + c[33, 1] * a33 + c[34, 1] * a34
        )
        f[t + 2 * _BATCH_POINTS] = (
            c[1, 2] * a1 + c[2, 2] * a2 + c[3, 2] * a3 + c[4, 2] * a4
            + c[5, 2] * a5 + c[6, 2] * a6 + c[7, 2] * a7 + c[8, 2] * a8
            + c[9, 2] * a9 + c[10, 2] * a10 + c[11, 2] * a11 + c[12, 2] * a12
            + c[13, 2] * a13 + c[14, 2] * a14 + c[15, 2] * a15 + c[16, 2] * a16
            + c[17, 2] * a17 + c[18, 2] * a18 + c[19, 2] * a19 + c[20, 2] * a20
            + c[21, 2] * a21 + c[22, 2] * a22 + c[23, 2] * a23 + c[24, 2] * a24
            + c[25, 2] * a25 + c[26, 2] * a26 + c[27, 2] * a27 + c[28, 2] * a28
            + c[29, 2] * a29 + c[30, 2] * a30 + c[31, 2] * a31 + c[32, 2] * a32
            + c[33, 2] * a33 + c[34, 2] * a34
        )
        # fmt: on


@njit(fastmath=True, error_model="numpy", inline="always")
def _direct_batch(m, p3, seg, lo, hi, smooth, f):
    """Exact velocity of the segments lo..hi-1 at ``m`` points ``p3[:, :m]``, into ``f``.

    Thesis eq. 2.4 with the core of eq. 2.5 (the formula of
    :func:`aeroservo.aero.biot_savart.induced_velocity`), the segments' net circulations and
    core thresholds from ``seg``; ``f`` as :func:`_far_batch`'s. Each point sums the
    segments in order; the loop over the points (inside the loop over the segments)
    vectorises.
    """
    for t in range(m):
        f[t] = 0.0
        f[t + _BATCH_POINTS] = 0.0
        f[t + 2 * _BATCH_POINTS] = 0.0
    for p in range(lo, hi):
        ax, ay, az = seg[p, 0], seg[p, 1], seg[p, 2]
        bx, by, bz = seg[p, 3], seg[p, 4], seg[p, 5]
        g = seg[p, 6] * _FOUR_PI_INV
        core = seg[p, 7]
        for t in range(m):
            r1x = p3[0, t] - ax
            r1y = p3[1, t] - ay
            r1z = p3[2, t] - az
            r2x = p3[0, t] - bx
            r2y = p3[1, t] - by
            r2z = p3[2, t] - bz
            cx = r1y * r2z - r1z * r2y
            cy = r1z * r2x - r1x * r2z
            cz = r1x * r2y - r1y * r2x
            c2 = cx * cx + cy * cy + cz * cz
            n1 = math.sqrt(r1x * r1x + r1y * r1y + r1z * r1z)
            n2 = math.sqrt(r2x * r2x + r2y * r2y + r2z * r2z)
            n12 = n1 * n2
            w = g * (n1 + n2) / (n12 * (n12 + r1x * r2x + r1y * r2y + r1z * r2z) + _TINY)
            if smooth:
                w = w * c2 / (c2 + core + _TINY)
                w = w if c2 > 0.0 else 0.0
            else:
                w = w if c2 > core else 0.0
            f[t] += w * cx
            f[t + _BATCH_POINTS] += w * cy
            f[t + 2 * _BATCH_POINTS] += w * cz


#: Evaluation points per batch of :func:`_tree_velocity`: the batch descends the tree
#: together, each point taking its own branch (the opening criterion is tested per point), so
#: that a block's expansion or a leaf's segments are applied to all the points that reach
#: it in one loop (vectorised over the points).
_BATCH_POINTS = 64
#: Stack entries of one batch's traversal (each holds the points still descending): a
#: depth-first walk of a binary tree of depth d holds at most d + 1 (the tree has 2 n / 16
#: blocks for n rings, so 64 allows any wake that fits in memory).
_STACK_ENTRIES = 64


@njit(fastmath=True, error_model="numpy", inline="always")
def _partition(m, p3, slots, cx, cy, cz, limit, theta2, far, far_slots):
    """Split a stack entry's ``m`` points into the far ones and the ones that descend.

    A point is far from the block when ``limit <= theta2 |R|^2`` (``limit`` the block's
    radius squared; the test of the per-point walk); its ``R`` and ``1/|R|^2`` go to
    ``far`` and its slot to ``far_slots``, the others are compacted in place at the front
    of the entry (``p3``, ``slots``). Returns the numbers of far and descending points.
    """
    n_far = 0
    n_near = 0
    for t in range(m):
        x = p3[0, t]
        y = p3[1, t]
        z = p3[2, t]
        slot = slots[t]
        rx = x - cx
        ry = y - cy
        rz = z - cz
        r2 = rx * rx + ry * ry + rz * rz
        # written to both lists, kept in one: no branch to mispredict (half the points go
        # either way near a block's criterion); a descending point's entry is overwritten
        # by the next one, as t >= n_near
        far[0, n_far] = rx
        far[1, n_far] = ry
        far[2, n_far] = rz
        far[3, n_far] = 1.0 / r2
        far_slots[n_far] = slot
        p3[0, n_near] = x
        p3[1, n_near] = y
        p3[2, n_near] = z
        slots[n_near] = slot
        is_far = 1 if limit <= theta2 * r2 else 0
        n_far += is_far
        n_near += 1 - is_far
    return n_far, n_near


@njit(fastmath=True, error_model="numpy", inline="always")
def _scatter_add(m, slots, f, acc):
    """``acc[slots[t]] += f[t + d * _BATCH_POINTS]``, d = 0, 1, 2, for t < m."""
    for t in range(m):
        s = slots[t]
        acc[s, 0] += f[t]
        acc[s, 1] += f[t + _BATCH_POINTS]
        acc[s, 2] += f[t + 2 * _BATCH_POINTS]


@njit(fastmath=True, error_model="numpy")
def _tree_batch(p3, tree, theta2, core_h, smooth, want_bound, acc, err):
    """Velocity (and error bound) of the whole tree at the points ``p3`` (3, n), into acc, err.

    The per-point walk of the module notes for all the batch's points at once: the same
    blocks are expanded and the same leaves summed for each point, in the same order (a
    depth-first walk, the second child first), so each point's velocity is the sum of
    the same terms in the same order.
    """
    center, rho2, coef, s_gl, s_g, lmax, child, off, seg = tree
    n = p3.shape[1]
    stack = np.empty((_STACK_ENTRIES, 3, n))
    slots = np.empty((_STACK_ENTRIES, n), dtype=np.int64)
    nodes = np.empty(_STACK_ENTRIES, dtype=np.int64)
    counts = np.empty(_STACK_ENTRIES, dtype=np.int64)
    far = np.empty((4, n))
    far_slots = np.empty(n, dtype=np.int64)
    f = np.empty(3 * _BATCH_POINTS)
    for t in range(n):
        for d in range(3):
            stack[0, d, t] = p3[d, t]
            acc[t, d] = 0.0
        slots[0, t] = t
        err[t] = 0.0
    nodes[0] = 0
    counts[0] = n
    top = 1
    while top > 0:
        top -= 1
        node = nodes[top]
        n_far, n_near = _partition(
            counts[top], stack[top], slots[top], center[node, 0], center[node, 1],
            center[node, 2], rho2[node], theta2, far, far_slots,
        )  # fmt: skip
        if n_far:
            _far_batch(n_far, far, coef[node], f)
            _scatter_add(n_far, far_slots, f, acc)
            if want_bound:
                for t in range(n_far):
                    err[far_slots[t]] += _far_bound(
                        1.0 / far[3, t], far[3, t], math.sqrt(far[3, t]), rho2[node],
                        s_gl[node], s_g[node], lmax[node], core_h,
                    )  # fmt: skip
        if n_near == 0:
            continue
        if child[node, 0] < 0:
            _direct_batch(n_near, stack[top], seg, off[node], off[node + 1], smooth, f)
            _scatter_add(n_near, slots[top], f, acc)
            continue
        # both children get the descending points; the second child is walked first
        stack[top + 1, :, :n_near] = stack[top, :, :n_near]
        slots[top + 1, :n_near] = slots[top, :n_near]
        nodes[top] = child[node, 0]
        nodes[top + 1] = child[node, 1]
        counts[top] = counts[top + 1] = n_near
        top += 2


@njit(parallel=True, fastmath=True, error_model="numpy", cache=True)
def _tree_velocity(pts, order, tree, theta2, core_h, smooth, symmetric, want_bound):
    """Velocity and error bound at every point (parallel over batches of points).

    ``order`` lists the points so that consecutive ones lie close together (a batch then
    descends the tree mostly together); the results are per point, whatever the order.
    """
    n_p = pts.shape[0]
    out = np.zeros((n_p, 3))
    err = np.zeros(n_p)
    n_batches = (n_p + _BATCH_POINTS - 1) // _BATCH_POINTS
    for b in prange(n_batches):
        idx = order[b * _BATCH_POINTS : min(n_p, (b + 1) * _BATCH_POINTS)]
        n = idx.shape[0]
        p3 = np.empty((3, n))
        for t in range(n):
            for d in range(3):
                p3[d, t] = pts[idx[t], d]
        acc = np.empty((n, 3))
        e = np.empty(n)
        _tree_batch(p3, tree, theta2, core_h, smooth, want_bound, acc, e)
        for t in range(n):
            for d in range(3):
                out[idx[t], d] = acc[t, d]
            err[idx[t]] = e[t]
        if symmetric:
            # the image's velocity at P is the mirror of the wake's at the mirror point
            for t in range(n):
                p3[1, t] = -p3[1, t]
            _tree_batch(p3, tree, theta2, core_h, smooth, want_bound, acc, e)
            for t in range(n):
                out[idx[t], 0] += acc[t, 0]
                out[idx[t], 1] -= acc[t, 1]
                out[idx[t], 2] += acc[t, 2]
                err[idx[t]] += e[t]
    return out, err


def _spatial_order(points: np.ndarray) -> np.ndarray:
    """Indices of ``points`` along a Morton (Z-order) curve of their bounding box.

    Consecutive points then lie close together in space, which is what makes a batch of
    :func:`_tree_velocity` descend the tree together (wake points listed row by row are
    a span apart within a row of the batch's size).
    """
    lo = points.min(axis=0)
    extent = float(np.max(points.max(axis=0) - lo)) or 1.0
    cells = np.minimum((points - lo) / extent * 1024.0, 1023.0).astype(np.int64)
    # spread each coordinate's 10 bits to every third bit ("part1by2"), then interleave
    for shift, mask in ((16, 0x030000FF), (8, 0x0300F00F), (4, 0x030C30C3), (2, 0x09249249)):
        cells = (cells | (cells << shift)) & mask
    code = cells[:, 0] | (cells[:, 1] << 1) | (cells[:, 2] << 2)
    return np.argsort(code, kind="stable")


_F1, _F2, _F3 = float64[::1], float64[:, ::1], float64[:, :, ::1]
_I1, _I2 = int64[::1], int64[:, ::1]
#: ``(center, rho2, coef, s_gl, s_g, lmax, child, off, seg)`` as :func:`wake_velocity` passes it.
_TREE = types.Tuple((_F2, _F1, _F3, _F1, _F1, _F1, _I2, _I1, _F2))
#: The cached kernels and the argument types :func:`wake_velocity` calls them with (one
#: signature each): ``aeroservo compile`` compiles these ahead
#: (:func:`aeroservo.kernels.compile_kernels`).
KERNELS = {
    "build_tree": (_build_tree, ((_F3, int64),)),
    "leaf_segments": (_leaf_segments, ((_F3, _F2, _I2, _I2, float64),)),
    "node_data": (_node_data, ((_F3, _I2, _I2, _I1, _F2, _I2, _I2, _I2, _F1, int64, int64),)),
    "tree_velocity": (
        _tree_velocity,
        ((_F2, _I1, _TREE, float64, float64, boolean, boolean, boolean),),
    ),
}


# ---------------------------------------------------------------------- public
def wake_velocity(
    points: np.ndarray,
    wake_points: np.ndarray,
    circulation: np.ndarray,
    far_field: FarField,
    core_model: str = "cutoff",
    core_radius_m: float = 1.0e-3,
    symmetric: bool = False,
    tail: bool = False,
    tail_direction: np.ndarray | None = None,
    far_length_m: float = 0.0,
    error_bound: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Velocity induced at ``points`` by the vortex rings of a structured wake grid.

    Parameters
    ----------
    points : ndarray, shape (n_points, 3)
        Evaluation points [m].
    wake_points : ndarray, shape (n_rows + 1, n_edge + 1, 3)
        Grid vertices [m]; ring (r, k) runs ``V[r, k] -> V[r+1, k] -> V[r+1, k+1] ->
        V[r, k+1]`` (the UVLM wake's rings, row 0 at the separation edge).
    circulation : ndarray, shape (n_rows, n_edge)
        Ring circulations [m^2/s].
    far_field : FarField
        Accuracy of the approximation.
    core_model, core_radius_m, symmetric
        As in :func:`aeroservo.aero.biot_savart.induced_velocity`.
    tail, tail_direction, far_length_m
        As in :func:`aeroservo.aero.uvlm.wake_segments`: with ``tail`` the last ring row
        continues ``far_length_m`` along ``tail_direction`` without a closing segment. That
        row (not a closed ring) is summed exactly, the others through the tree.
    error_bound : bool
        False skips the error bound (returned as None): the velocities are the same, and
        the wake's convection (:func:`aeroservo.aero.wake.lattice_induced_velocity`) does
        not read it.

    Returns
    -------
    velocity : ndarray, shape (n_points, 3)
        Induced velocity [m/s].
    error_bound : ndarray, shape (n_points,), or None
        Bound of the difference from the exact kernel at each point [m/s] (module notes).
    """
    if core_model not in CORE_MODELS:
        raise FarFieldError(
            f"core_model={core_model!r} is not known; allowed: {sorted(CORE_MODELS)}"
        )
    # contiguous and writeable: the library's wakes are frozen (read-only) arrays, and a
    # read-only argument is another numba signature (compiled again, not in KERNELS)
    verts = np.require(wake_points, dtype=float, requirements=("C", "W"))
    gam = np.require(circulation, dtype=float, requirements=("C", "W"))
    pts = np.require(np.asarray(points, dtype=float).reshape(-1, 3), requirements=("C", "W"))
    if verts.ndim != 3 or gam.shape != (verts.shape[0] - 1, verts.shape[1] - 1):
        raise FarFieldError(
            f"circulation has shape {gam.shape}; expected (n_rows, n_edge) for wake points of "
            f"shape {verts.shape}"
        )
    if gam.size == 0 or pts.shape[0] == 0:
        return np.zeros((pts.shape[0], 3)), np.zeros(pts.shape[0])
    extra = np.zeros((pts.shape[0], 3))
    if tail:
        extra = induced_velocity(
            pts,
            _tail_soup(verts[-2:], gam[-1], np.asarray(tail_direction, dtype=float), far_length_m),
            core_model,
            core_radius_m,
            symmetric,
        )
        verts, gam = verts[:-1], gam[:-1]
        if gam.shape[0] == 0:
            return extra, np.zeros(pts.shape[0])
    rc2 = float(core_radius_m) ** 2
    box, child = _build_tree(verts, int(far_field.leaf_rings))
    off, seg = _leaf_segments(verts, gam, box, child, rc2)
    center, rho2, coef, s_gl, s_g, lmax = _node_data(
        verts, box, child, off, seg, _EXPS, _SHIFT, _COEF_INT, _COEF_VAL, _N_P, _N_Q
    )
    tree = (center, rho2, coef, s_gl, s_g, lmax, child, off, seg)
    velocity, bound = _tree_velocity(
        pts,
        _spatial_order(pts),
        tree,
        float(far_field.opening_angle) ** 2,
        math.sqrt(rc2),
        CORE_MODELS[core_model] == 1,
        bool(symmetric),
        bool(error_bound),
    )
    return velocity + extra, (bound if error_bound else None)


def _tail_soup(verts, gam, direction, far_length_m) -> LatticeSoup:
    """The last ring row continued to infinity: its leading row, its sides and the tail."""
    n_e = gam.shape[0]
    far = verts[1] + far_length_m * direction
    grid_v = np.concatenate([verts, far[None]])
    side = np.zeros(n_e + 1)
    side[:-1] += gam
    side[1:] -= gam  # column k: Gamma(k) - Gamma(k - 1)
    grid_a = np.stack([side, side])
    grid_b = np.zeros((3, n_e))
    grid_b[0] = -gam
    starts = np.concatenate([grid_v[0, :-1], grid_v[0], grid_v[1]])
    ends = np.concatenate([grid_v[0, 1:], grid_v[1], grid_v[2]])
    circ = np.concatenate([-gam, side, side])
    return LatticeSoup(starts, ends, circ, (VortexGrid(grid_v, grid_a, grid_b),))
