"""Geometry and influence of the bound lattice of :class:`aeroservo.aero.uvlm.UVLM`.

The separation polyline (:class:`SeparationEdges`: the trailing edge and, with tip
shedding, the tips), the bound ring lattice's shared segments and their incidence on the
rings (:func:`bound_segments`), the normal-influence matrix of the no-penetration condition
(:func:`normal_influence_matrix`, thesis eqs. 2.17-2.18) with its two trailing-edge
refinements — the last-panel average (:func:`trailing_edge_quadrature`) and the sheet near
wake (:func:`near_wake_coefficients`, :func:`near_wake_edge_influence`, with the two-point
correction :func:`log_downwash_correction`). Frames and signs as in
:mod:`aeroservo.aero.lattice`. SI units.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from aeroservo.aero.biot_savart import SegmentSoup, normal_influence
from aeroservo.aero.lattice import BoundGeometry, Planform
from aeroservo.aero.theory import log_downwash_response

__all__ = [
    "TE_GAUSS_POINTS",
    "SeparationEdges",
    "bound_segment_ends",
    "bound_segments",
    "build_separation_edges",
    "log_downwash_correction",
    "near_wake_coefficients",
    "near_wake_edge_influence",
    "normal_influence_matrix",
    "trailing_edge_quadrature",
]

#: Gauss points of the last-panel average (in u, x = c - dx u^2).
TE_GAUSS_POINTS = 12


@dataclass(frozen=True)
class SeparationEdges:
    """Separation polyline (trailing edge, and tips when they shed) of the ring grid.

    Attributes
    ----------
    vertex_j, vertex_i : ndarray, shape (n_edge + 1,)
        Spanwise and chordwise indices of the polyline's vertices in the ring-vertex grid.
    owner : ndarray, shape (n_edge,)
        Flat index ``j * n_chord + i`` of the bound ring that sheds into each edge segment.
    kind : ndarray, shape (n_edge,)
        0 tip, 1 trailing edge, 2 root (isolated wing).
    """

    vertex_j: np.ndarray  # (n_edge + 1,)
    vertex_i: np.ndarray
    owner: np.ndarray  # (n_edge,) flat ring index j * n_chord + i
    kind: np.ndarray  # (n_edge,) 0 tip, 1 trailing edge, 2 root


def build_separation_edges(planform: Planform, tip_shedding: bool) -> SeparationEdges:
    """The separation polyline of ``planform``'s ring grid.

    The polyline runs tip leading edge -> tip trailing edge -> root trailing edge [-> root
    leading edge] (tip segments with ``tip_shedding``, root ones also for an isolated wing),
    in the circulation sense of the bound rings owning its segments.

    Parameters
    ----------
    planform : Planform
    tip_shedding : bool
        Whether the tip edge(s) shed too.

    Returns
    -------
    SeparationEdges
    """
    ns, nc = planform.n_span, planform.n_chord
    vj, vi, owner, kind = [], [], [], []
    if tip_shedding:
        vj += [ns] * nc
        vi += list(range(nc))
        owner += [(ns - 1) * nc + i for i in range(nc)]
        kind += [0] * nc
    vj += list(range(ns, 0, -1))
    vi += [nc] * ns
    owner += [j * nc + nc - 1 for j in range(ns - 1, -1, -1)]
    kind += [1] * ns
    if tip_shedding and not planform.symmetric:
        vj += [0] * nc
        vi += list(range(nc, 0, -1))
        owner += [i for i in range(nc - 1, -1, -1)]
        kind += [2] * nc
        vj.append(0)
        vi.append(0)
    else:
        vj.append(0)
        vi.append(nc)
    return SeparationEdges(np.array(vj), np.array(vi), np.array(owner), np.array(kind))


@functools.lru_cache(maxsize=32)
def log_downwash_correction(fractions: tuple) -> tuple[float, float]:
    """Two-point correction of the lattice's response to a trailing-edge logarithm (2-D).

    On a unit-chord plate with the lattice's chord fractions (vortex at each panel's quarter,
    control point at its three-quarter chord), the lumped-vortex solve samples the downwash
    ``-ln(1 - x) / (2 pi)`` of a unit sheet starting at the trailing edge at the control
    points, which resolves its singular end to O(sqrt(dx)) only. Returns the values
    ``(d_last, d_second)`` to add to the sampled downwash at the last and second-last control
    point so that the lattice's circulation and first moment equal the exact ones
    (:func:`~aeroservo.aero.theory.log_downwash_response`); with one panel, only the
    circulation is matched (``d_second = 0``).
    """
    f = np.asarray(fractions, dtype=float)
    xi = f[:-1] + 0.25 * np.diff(f)
    xc = f[:-1] + 0.75 * np.diff(f)
    a = 1.0 / (2.0 * np.pi * (xi[None, :] - xc[:, None]))  # upward velocity per unit vortex
    n = xc.size
    rhs = np.column_stack([-np.log(1.0 - xc) / (2.0 * np.pi), np.eye(n)[:, -min(n, 2) :][:, ::-1]])
    g = np.linalg.solve(a, rhs)
    circ, moment = g.sum(axis=0), xi @ g
    exact_circ, exact_moment = log_downwash_response()
    if n == 1:
        return float((exact_circ - circ[0]) / circ[1]), 0.0
    d = np.linalg.solve(
        np.array([[circ[1], circ[2]], [moment[1], moment[2]]]),
        np.array([exact_circ - circ[0], exact_moment - moment[0]]),
    )
    return float(d[0]), float(d[1])


def near_wake_coefficients(planform: Planform, travel_m: float) -> np.ndarray:
    """Upward velocity at each control point per unit circulation of its strip's newest shed
    vortex (lift sense, +y), sheet minus point vortex, shape (n_span, n_chord) [1/m].

    The vorticity shed in the last step, ``Gamma0`` of strip j, is a uniform sheet over
    [0, h] behind the trailing edge (h = V dt, the travel in one step) instead of a point
    vortex at h / 2: at a control point s ahead of the trailing edge that adds
    ``(ln(1 + h / s) / h - 1 / (s + h / 2)) / (2 pi)`` per unit ``Gamma0`` (2-D, the strip's
    own chord), and ``d / h`` at the last two control points (:func:`log_downwash_correction`, the
    sheet's strength at the trailing edge being ``Gamma0 / h``).
    """
    f = planform.chord_fractions
    xc = planform.control_fractions()
    chord = planform.chord_m(planform.strip_centres_m)
    s = chord[:, None] * (1.0 - xc[None, :])
    h = float(travel_m)
    coeff = (np.log1p(h / s) / h - 1.0 / (s + 0.5 * h)) / (2.0 * np.pi)
    d_last, d_second = log_downwash_correction(tuple(float(v) for v in f))
    coeff[:, -1] += d_last / h
    if planform.n_chord > 1:
        coeff[:, -2] += d_second / h
    return coeff


def bound_segment_ends(rings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points of the ring lattice's shared segments.

    Parameters
    ----------
    rings : ndarray, shape (n_span + 1, n_chord + 1, 3)
        Ring vertices [m].

    Returns
    -------
    starts, ends : ndarray, shape (n_seg, 3)
        Spanwise segments (n_span * (n_chord + 1), along +y) then chordwise segments
        ((n_span + 1) * n_chord, along +x) [m].
    """
    starts = np.concatenate([rings[:-1, :, :].reshape(-1, 3), rings[:, :-1, :].reshape(-1, 3)])
    ends = np.concatenate([rings[1:, :, :].reshape(-1, 3), rings[:, 1:, :].reshape(-1, 3)])
    return starts, ends


def bound_segments(rings: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shared segments of the ring lattice and their incidence on the rings.

    Returns
    -------
    starts, ends : ndarray, shape (n_seg, 3)
        As :func:`bound_segment_ends`.
    incidence : ndarray, shape (n_seg, n_ring)
        Segment circulation per unit ring circulation (+1, -1 or 0).
    """
    nsp1, ncp1, _ = rings.shape
    ns, nc = nsp1 - 1, ncp1 - 1
    n_span_seg = ns * (nc + 1)
    inc = np.zeros((n_span_seg + (ns + 1) * nc, ns * nc))
    j, i = np.meshgrid(np.arange(ns), np.arange(nc), indexing="ij")
    ring = (j * nc + i).ravel()
    jr, ir = j.ravel(), i.ravel()
    # front edge of ring (j, i): spanwise segment (j, i), +1; aft edge: (j, i+1), -1
    inc[jr * (nc + 1) + ir, ring] += 1.0
    inc[jr * (nc + 1) + ir + 1, ring] -= 1.0
    # inboard side: chordwise segment (j, i), -1; outboard side (j+1, i), +1
    inc[n_span_seg + jr * nc + ir, ring] -= 1.0
    inc[n_span_seg + (jr + 1) * nc + ir, ring] += 1.0
    return (*bound_segment_ends(rings), inc)


def trailing_edge_quadrature(
    planform: Planform, geom: BoundGeometry, te_offset_m: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Points and weights of the last-panel average (``trailing_edge_downwash``).

    Along the mid-strip chord line of each strip's last panel, chord fraction
    ``x = 1 - dx u^2`` at Gauss-Legendre points u in (0, 1), weights proportional to the
    thin-aerofoil weight ``sqrt(x / (1 - x))`` (with dx/du, ``2 dx u du``) and normalised
    to 1: a uniform downwash keeps its value, so steady results are unchanged.

    Parameters
    ----------
    planform : Planform
    geom : BoundGeometry
        The bound lattice (its last two ring-vertex rows bound the last panel).
    te_offset_m : float or None
        Distance of the trailing edge's separation line behind the trailing edge [m]; None:
        the thesis's quarter panel (:attr:`aeroservo.aero.uvlm.UVLM.te_offset_m`).

    Returns
    -------
    points_m : ndarray, shape (n_span, n_q, 3)
    weights : ndarray, shape (n_span, n_q)
    """
    pf = planform
    f = pf.chord_fractions
    u, wg = np.polynomial.legendre.leggauss(TE_GAUSS_POINTS)
    u = 0.5 * (u + 1.0)
    wg = 0.5 * wg
    dx = f[-1] - f[-2]
    x = 1.0 - dx * u**2  # (n_q,)
    w = wg * np.sqrt(x)
    w = w / w.sum()
    r = geom.ring_vertices_m
    chord = pf.chord_m(pf.span_stations_m)  # (n_span + 1,)
    phi_a = f[-2] + 0.25 * dx
    if te_offset_m is None:
        phi_b = np.full(chord.shape, 1.0 + 0.25 * dx)
    else:
        phi_b = 1.0 + te_offset_m / chord
    t = (x[None, :] - phi_a) / (phi_b[:, None] - phi_a)  # (n_span + 1, n_q)
    a, b = r[:, -2], r[:, -1]
    line = a[:, None, :] + t[..., None] * (b - a)[:, None, :]
    points = 0.5 * (line[:-1] + line[1:])
    return points, np.broadcast_to(w, points.shape[:2]).copy()


def near_wake_edge_influence(
    coefficients: np.ndarray, edges: SeparationEdges, n_chord: int
) -> np.ndarray:
    """The sheet near wake's normal velocity per unit circulation of the wake's first row.

    Column k is the first-row segment k of :func:`aeroservo.aero.wake.wake_segments` (its own
    sense; trailing-edge segments only, tip ones are zero); the bound part of the newest
    shed vortex (the last rings' aft edges) is in :func:`normal_influence_matrix`.

    Parameters
    ----------
    coefficients : ndarray, shape (n_span, n_chord)
        :func:`near_wake_coefficients` [1/m].
    edges : SeparationEdges
    n_chord : int
        Chordwise panels.

    Returns
    -------
    ndarray, shape (n_span * n_chord, n_edge), read-only [1/m]
    """
    nc = n_chord
    e = edges
    out = np.zeros((coefficients.shape[0] * nc, e.owner.size))
    for k in np.flatnonzero(e.kind == 1):
        j = e.owner[k] // nc
        sense = float(e.vertex_j[k + 1] - e.vertex_j[k])  # +1 along +y, -1 along -y
        out[j * nc : (j + 1) * nc, k] = sense * coefficients[j]
    out.flags.writeable = False
    return out


def normal_influence_matrix(
    geom: BoundGeometry,
    segments: tuple[np.ndarray, np.ndarray, np.ndarray],
    core: dict,
    *,
    te_quadrature: tuple[np.ndarray, np.ndarray] | None = None,
    near_wake: np.ndarray | None = None,
    wake_points: np.ndarray | None = None,
    edge_owner: np.ndarray | None = None,
) -> np.ndarray:
    """Normal velocity at the control points per unit ring circulation (eqs. 2.17-2.18).

    ``A[i, j]`` is the normal velocity at control point i induced by unit circulation of
    ring j [1/m].

    Parameters
    ----------
    geom : BoundGeometry
    segments : (starts, ends, incidence)
        The lattice's segments on ``geom`` and their incidence (:func:`bound_segments`; dense,
        or a scipy.sparse array as the UVLM keeps it).
    core : dict
        Keyword arguments of the Biot-Savart kernels
        (:meth:`aeroservo.aero.uvlm.UVLM.core_options`).
    te_quadrature : (points_m, weights), optional
        :func:`trailing_edge_quadrature`: the trailing edge's separation segments (aft edges
        of the last rings) seen from the last control points are averaged over the last
        panel like the wake (``trailing_edge_downwash = "panel_average"``).
    near_wake : ndarray, shape (n_span, n_chord), optional
        :func:`near_wake_coefficients`: added to the last rings' aft edges (+y), the bound
        part of the newest shed vortex (the sheet near wake).
    wake_points : ndarray, shape (2, n_edge + 1, 3), optional
        Steady solve: the first wake ring of each separation edge, added to its owner's
        column (``edge_owner``, :attr:`SeparationEdges.owner`).
    edge_owner : ndarray, shape (n_edge,), optional
        With ``wake_points``.

    Returns
    -------
    ndarray, shape (n_span * n_chord, n_span * n_chord) [1/m]
    """
    starts, ends, inc = segments
    ns, nc = geom.control_points_m.shape[:2]
    cps = geom.control_points_m.reshape(-1, 3)
    nrm = geom.normals.reshape(-1, 3)
    un = normal_influence(cps, nrm, SegmentSoup(starts, ends), **core)
    if te_quadrature is not None:
        te_seg = np.arange(ns) * (nc + 1) + nc
        rows = np.arange(ns) * nc + nc - 1
        qp, qw = te_quadrature
        sub = SegmentSoup(starts[te_seg], ends[te_seg])
        unq = normal_influence(
            qp.reshape(-1, 3),
            np.repeat(nrm[rows], qp.shape[1], axis=0),
            sub,
            **core,
        ).reshape(ns, qp.shape[1], ns)
        un[np.ix_(rows, te_seg)] = np.einsum("jq,jqk->jk", qw, unq)
    if near_wake is not None:
        te_seg = np.arange(ns) * (nc + 1) + nc
        un[np.arange(ns * nc), np.repeat(te_seg, nc)] += near_wake.ravel()
    # the incidence has two entries per segment: a sparse product, not a dense GEMM over its
    # zeros (16 x 32: 2 ms of CPU against 15 ms, 48 ms with OpenBLAS's threads, per matrix;
    # the same terms, so round-off only)
    if not scipy.sparse.issparse(inc):
        inc = scipy.sparse.csr_array(inc)
    a = np.ascontiguousarray((inc.T @ un.T).T)
    if wake_points is not None:  # steady: unit wake rings attached to the edge owners
        n_e = edge_owner.size
        w0, w1 = wake_points[0], wake_points[1]
        s = np.concatenate([w0[1:], w0[:-1], w1[:-1], w1[1:]])
        e = np.concatenate([w0[:-1], w1[:-1], w1[1:], w0[1:]])
        uw = normal_influence(cps, nrm, SegmentSoup(s, e), **core)
        uw = uw.reshape(cps.shape[0], 4, n_e).sum(axis=1)
        np.add.at(a.T, edge_owner, uw.T)
    return a
