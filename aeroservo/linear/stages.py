r"""Named stages of the finite-difference linear model (see docs/linear-models.md).

:func:`aeroservo.linear.linearize.linearize` runs them in this order; each is a function of
the aeroelastic system and the earlier stages' results, returning a small frozen record
(``benchmarks/linearize_scaling.py`` times each one):

1. static equilibrium (:mod:`aeroservo.coupled.static`);
2. :func:`developed_wake` — the wing held at ``q_s`` until the truncated wake is full;
3. :func:`wake_influence` — the frozen wake's segment incidence, ``dG/dGamma_w = -A^-1 N_w``
   and the reference circulation (the fixed point of the frozen-wake map);
4. :func:`load_columns` — the loads' derivatives with respect to the bound, previous-bound
   (G_(k-1), and G_(k-2) with the second-order dG/dt) and wake circulations at fixed
   geometry (exact: the loads are quadratic in them);
5. :func:`geometric_columns` — central differences of the full UVLM solve in ``q``, ``qdot``,
   the aileron and the gust; :func:`near_wake_columns` — the youngest wake rows following the
   trailing edge (chain rule through the wake-induced velocities).

The step maps, the exact structural step and the output equation follow in
:mod:`aeroservo.linear.assembly`.

The load functional ``phi`` collects the generalised aerodynamic force (n_q), the lift [N]
and the aerodynamic root bending moment [N m] of a solution.
"""

from __future__ import annotations

import dataclasses
import functools
import types

import numpy as np
import scipy.linalg
import scipy.sparse

from aeroservo.aero.biot_savart import (
    SegmentSoup,
    adjoint_normal_influence,
    induced_velocity,
    normal_influence,
)
from aeroservo.aero.wake_far_field import FarField
from aeroservo.errors import SolverError

__all__ = [
    "GeometricColumns",
    "LoadColumns",
    "NearWakeColumns",
    "WakeInfluence",
    "developed_wake",
    "geometric_columns",
    "surface_variables",
    "load_columns",
    "load_functional",
    "near_wake_columns",
    "wake_evaluation_points",
    "wake_influence",
    "wake_normal_influence",
    "wake_ring_incidence",
]

#: Relative agreement demanded between the analytic load derivatives and a central difference
#: of ``UVLM.loads`` in one random direction. The loads are exactly quadratic in the
#: circulations, so the two agree to round-off (measured 1e-12); a larger difference means
#: the UVLM's load model changed and this module must follow it.
_SELF_CHECK_RTOL = 1.0e-7


def load_functional(system, q, loads) -> np.ndarray:
    """phi: generalised force (n_q), lift [N], aerodynamic root moment [N m] of ``loads``."""
    width = system.strip_width_m
    y = system.strip_y_m
    Q = system.model.generalised_aero_force(q, y, width, loads.force_z_N_per_m, loads.moment_ea_N)
    lift = float(np.sum(loads.lift_N_per_m * width))
    rbm = float(np.sum(y * width * loads.force_z_N_per_m))
    return np.concatenate([Q, [lift, rbm]])


# ---------------------------------------------------------------------- stage 2
def developed_wake(system, q, far_field: FarField | None = None):
    """Hold the wing at ``q`` until the truncated wake is full (as the march's static start).

    The hold needs only the circulations and the wake, so its solves skip the loads. The
    wake's velocity on itself is the case's kernel (``system.uvlm.far_field``, from
    ``aero.wake_far_field_opening_angle``: exact, or the treecode of
    :mod:`aeroservo.aero.wake_far_field` for large wakes); ``far_field`` overrides it
    (``FarField(opening_angle=0.0)``: exact). docs/linear-models.md, "The treecode as a case
    setting", measures what it does to the flutter speed.

    Returns
    -------
    WakeState
        The wake after ``max_wake_rows`` steps (full, not yet truncated).
    """
    uvlm = system.uvlm
    kin = system.kinematics(q, np.zeros_like(q))
    wake = uvlm.initial_state()
    n_hold = int(uvlm.max_wake_rows)
    for k in range(n_hold):
        sol = uvlm.solve(wake, kin, -(n_hold - k) * system.dt_s, with_loads=False)
        wake = uvlm.advance(wake, sol, far_field=far_field)
    return wake


# ---------------------------------------------------------------------- stage 3
def wake_evaluation_points(uvlm, geom) -> tuple[np.ndarray, np.ndarray]:
    """Where the solve samples the wake's velocity at the control points, and the weights.

    Every control point samples it at itself, except the last one of each strip with
    ``trailing_edge_downwash = "panel_average"``, which averages it over the last panel
    (:meth:`UVLM.trailing_edge_quadrature`), as :meth:`UVLM.solve` does.

    Returns
    -------
    points_m : ndarray, shape (n_points, 3)
        The control points, then (panel average) the quadrature points of each strip [m].
    weights : scipy.sparse.csr_array, shape (n_bound, n_points)
        Velocity at control point i = ``sum_p weights[i, p] v(points_m[p])``.
    """
    cps = geom.control_points_m.reshape(-1, 3)
    n_b = cps.shape[0]
    if uvlm.options.trailing_edge_downwash != "panel_average":
        return cps, scipy.sparse.identity(n_b, format="csr")
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    qp, qw = uvlm.trailing_edge_quadrature(geom)  # (n_span, n_gauss, 3), (n_span, n_gauss)
    n_g = qw.shape[1]
    last = np.arange(ns) * nc + nc - 1
    keep = np.setdiff1d(np.arange(n_b), last)
    rows = np.concatenate([keep, np.repeat(last, n_g)])
    cols = np.concatenate([keep, n_b + np.arange(ns * n_g)])
    vals = np.concatenate([np.ones(keep.size), qw.ravel()])
    weights = scipy.sparse.coo_array((vals, (rows, cols)), shape=(n_b, n_b + ns * n_g))
    return np.concatenate([cps, qp.reshape(-1, 3)]), weights.tocsr()


def wake_normal_influence(uvlm, geom, soup: SegmentSoup) -> np.ndarray:
    """Normal velocity at the control points per unit circulation of each wake segment.

    Sampled as :meth:`UVLM.solve` samples the wake (:func:`wake_evaluation_points`), with the
    sheet near wake's correction on the first row (:meth:`UVLM.near_wake_wake_influence`).

    Returns
    -------
    ndarray, shape (n_bound, n_segments) [1/m]
    """
    points, weights = wake_evaluation_points(uvlm, geom)
    nrm = geom.normals.reshape(-1, 3)
    if points.shape[0] == nrm.shape[0]:
        un = normal_influence(points, nrm, soup, **uvlm.core_options())
    else:
        # each evaluation point with the normal of the control point it serves
        owner = np.asarray(weights.tocsc().argmax(axis=0)).ravel()
        un = np.asarray(weights @ normal_influence(points, nrm[owner], soup, **uvlm.core_options()))
    near = uvlm.near_wake_wake_influence()
    if near is not None and soup.n_segments:
        un[:, : near.shape[1]] += near  # the first row's segments come first in the soup
    return un


@functools.lru_cache(maxsize=8)
def wake_ring_incidence(n_rows: int, n_edge: int, tail: bool) -> scipy.sparse.csr_array:
    """Circulation of each wake segment per unit ring circulation, in ``wake_segments`` order.

    Row segments r = 0..n_rows (the last omitted with a tail) carry ``G[r-1] - G[r]``, column
    segments (r, k) carry ``G[r, k] - G[r, k-1]``, and the tail's segments repeat the last
    row's column segments.

    The topology depends on the lattice and the wake length only (the number of rows is the
    wake length over one panel chord of travel, the same at every speed), so it is cached:
    a flutter sweep builds it once. Treat the result as read-only.

    Returns
    -------
    scipy.sparse.csr_array, shape (n_segments, n_rows * n_edge)
    """
    rows, cols, vals = [], [], []
    ring = np.arange(n_rows * n_edge).reshape(n_rows, n_edge)
    n_row_seg = n_rows if tail else n_rows + 1
    # row segment (r, k) is number r * n_edge + k: +G[r-1, k], -G[r, k]
    seg = np.arange(n_rows * n_edge).reshape(n_rows, n_edge)
    rows += [seg[: n_row_seg - 1].ravel() + n_edge, seg.ravel()[: n_row_seg * n_edge]]
    cols += [ring[: n_row_seg - 1].ravel(), ring.ravel()[: n_row_seg * n_edge]]
    vals += [np.ones((n_row_seg - 1) * n_edge), -np.ones(min(n_row_seg, n_rows) * n_edge)]
    # column segment (r, c), c = 0..n_edge: +G[r, c], -G[r, c-1]
    base = n_row_seg * n_edge
    col_seg = base + np.arange(n_rows * (n_edge + 1)).reshape(n_rows, n_edge + 1)
    rows += [col_seg[:, :-1].ravel(), col_seg[:, 1:].ravel()]
    cols += [ring.ravel(), ring.ravel()]
    vals += [np.ones(n_rows * n_edge), -np.ones(n_rows * n_edge)]
    n_seg = base + n_rows * (n_edge + 1)
    if tail:
        tail_seg = n_seg + np.arange(n_edge + 1)
        rows += [tail_seg[:-1], tail_seg[1:]]
        cols += [ring[-1], ring[-1]]
        vals += [np.ones(n_edge), -np.ones(n_edge)]
        n_seg += n_edge + 1
    inc = scipy.sparse.coo_array(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n_seg, n_rows * n_edge),
    )
    return inc.tocsr()


@dataclasses.dataclass(frozen=True)
class WakeInfluence:
    """The frozen developed wake and the bound circulation's affine dependence on it.

    Attributes
    ----------
    wake : WakeState
        The linearisation's wake: developed geometry (truncated regime, ``tail=True``), ring
        circulations of the frozen-wake fixed point, the previous two steps' bound
        circulations = the bound.
    kinematics : SurfaceKinematics
        The wing held at ``q_s`` (no rates, no aileron, no gust).
    geometry : BoundGeometry
        The bound lattice at ``q_s``.
    wake_points_m : ndarray, shape (n_rows + 1, n_edge + 1, 3)
        The frozen wake grid, row 0 the separation edge [m].
    wake_soup : SegmentSoup
        Its segments (geometry only).
    incidence : scipy.sparse.csr_array, shape (n_segments, n_wake)
        Segment circulation per unit ring circulation.
    dG_dwake : ndarray, shape (n_bound, n_wake)
        ``-A^-1 N_w`` [-].
    lu : tuple
        LU factors of the bound influence matrix at ``q_s``.
    solution : AeroSolution
        The UVLM solve at the linearisation point.
    """

    wake: object
    kinematics: object
    geometry: object
    wake_points_m: np.ndarray
    wake_soup: SegmentSoup
    incidence: scipy.sparse.csr_array
    dG_dwake: np.ndarray
    lu: tuple
    solution: object


def wake_influence(system, developed, q_s) -> WakeInfluence:
    """The frozen wake's influence on the bound circulation and the reference circulation.

    The bound circulation is affine in the wake's: ``G = G_free + dG_dwake Gamma_w``. In the
    frozen-wake map every row sheds the edge owners' circulation, so the reference is the
    fixed point ``G = G_free + dG_dwake R G`` (R copies ``G[owner]`` into every row).
    """
    from aeroservo.aero.uvlm import wake_segments

    uvlm = system.uvlm
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    n_b = ns * nc
    owner = uvlm.separation_edges.owner
    n_e = owner.size
    # the developed wake is full but not yet truncated; from the next step on the march's wake
    # ends in a straight tail (no closing starting vortex): linearise that regime
    wake = dataclasses.replace(developed, tail=True)
    n_rows = wake.n_rows
    kin0 = system.kinematics(q_s, np.zeros_like(q_s))
    empty = dataclasses.replace(
        wake, circulation=np.zeros_like(wake.circulation), bound_circulation=np.zeros((ns, nc))
    )
    sol_free = uvlm.solve(empty, kin0, 0.0)
    geom = sol_free.geometry
    pts = sol_free.wake_points_m
    soup = wake_segments(
        pts, np.zeros((n_rows, n_e)), True, uvlm.freestream_direction, uvlm.far_length_m
    )
    inc = wake_ring_incidence(n_rows, n_e, tail=True)
    lu = uvlm.influence_lu(geom, "unsteady")
    un = wake_normal_influence(uvlm, geom, soup)  # (n_b, n_seg)
    dG_dwake = -scipy.linalg.lu_solve(lu, np.asarray((inc.T @ un.T).T), check_finite=False)
    per_edge = dG_dwake.reshape(n_b, n_rows, n_e).sum(axis=1)  # every row carries G[owner]
    fixed = np.eye(n_b)
    np.add.at(fixed.T, owner, -per_edge.T)
    g_ref = np.linalg.solve(fixed, sol_free.bound_circulation.ravel())
    circ_ref = np.ascontiguousarray(np.broadcast_to(g_ref[owner], (n_rows, n_e)))
    # at the equilibrium every earlier step's bound circulation is the reference (dG/dt = 0
    # to either order)
    wake_ref = dataclasses.replace(
        wake,
        circulation=circ_ref,
        bound_circulation=g_ref.reshape(ns, nc),
        bound_circulation_prev=g_ref.reshape(ns, nc),
    )
    check = wake_segments(pts, circ_ref, True, uvlm.freestream_direction, uvlm.far_length_m)
    if check.n_segments != inc.shape[0] or not np.allclose(
        inc @ circ_ref.ravel(), check.circulation, rtol=0.0, atol=1e-12 * np.abs(g_ref).max()
    ):
        raise SolverError("linearize: the wake segment layout changed (update wake_ring_incidence)")
    return WakeInfluence(
        wake=wake_ref,
        kinematics=kin0,
        geometry=geom,
        wake_points_m=pts,
        wake_soup=soup,
        incidence=inc,
        dG_dwake=dG_dwake,
        lu=lu,
        solution=uvlm.solve(wake_ref, kin0, 0.0),
    )


# ---------------------------------------------------------------------- stage 4
def _filaments(uvlm, geom):
    """Bound filaments of the filament load model: mid-points, vectors, circulation map.

    Spanwise filaments are the ring fronts (j, i) carrying ``G[j, i] - G[j, i-1]``; chordwise
    filaments lie on the strip edges j = 0..n_span carrying ``G[j-1, i] - G[j, i]`` (zero at a
    symmetry plane or a shedding edge, whose circulation the wake's first row carries).

    Returns
    -------
    mids, lvec : ndarray, shape (n_filaments, 3)
    gamma_map : scipy.sparse.csr_array, shape (n_filaments, n_bound)
    vel : ndarray, shape (n_filaments, 3)
        Surface velocity at the mid-points [m/s].
    """
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    r = geom.ring_vertices_m
    rv = geom.ring_vertex_velocity_m_s
    s_a, s_b, c_a, c_b = r[:-1, :-1], r[1:, :-1], r[:, :-1], r[:, 1:]
    mids = np.concatenate([0.5 * (s_a + s_b).reshape(-1, 3), 0.5 * (c_a + c_b).reshape(-1, 3)])
    lvec = np.concatenate([(s_b - s_a).reshape(-1, 3), (c_b - c_a).reshape(-1, 3)])
    vel = np.concatenate(
        [
            (0.5 * (rv[:-1, :-1] + rv[1:, :-1])).reshape(-1, 3),
            (0.5 * (rv[:, :-1] + rv[:, 1:])).reshape(-1, 3),
        ]
    )
    ring = np.arange(ns * nc).reshape(ns, nc)
    n_s = ns * nc
    rows = [np.arange(n_s), ring[:, 1:].ravel()]
    cols = [ring.ravel(), ring[:, :-1].ravel()]
    vals = [np.ones(n_s), -np.ones(ns * (nc - 1))]
    line = n_s + np.arange((ns + 1) * nc).reshape(ns + 1, nc)
    rows += [line[1:-1].ravel(), line[1:-1].ravel()]
    cols += [ring[:-1].ravel(), ring[1:].ravel()]
    vals += [np.ones((ns - 1) * nc), -np.ones((ns - 1) * nc)]
    tip_free = uvlm.options.tip_shedding
    if not tip_free:
        rows.append(line[-1])
        cols.append(ring[-1])
        vals.append(np.ones(nc))
        if not pf.symmetric:
            rows.append(line[0])
            cols.append(ring[0])
            vals.append(-np.ones(nc))
    gamma_map = scipy.sparse.coo_array(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(mids.shape[0], n_s),
    ).tocsr()
    return mids, lvec, gamma_map, vel


@functools.lru_cache(maxsize=8)
def _bound_ring_incidence(ns: int, nc: int) -> scipy.sparse.csr_array:
    """Bound segment circulation per unit ring circulation (``bound_segment_soup`` order)."""
    ring = np.arange(ns * nc).reshape(ns, nc)
    span = np.arange(ns * (nc + 1)).reshape(ns, nc + 1)
    chord = ns * (nc + 1) + np.arange((ns + 1) * nc).reshape(ns + 1, nc)
    rows = [span[:, :-1].ravel(), span[:, 1:].ravel(), chord[:-1].ravel(), chord[1:].ravel()]
    cols = [ring.ravel()] * 4
    vals = [np.ones(ns * nc), -np.ones(ns * nc), -np.ones(ns * nc), np.ones(ns * nc)]
    return scipy.sparse.coo_array(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(ns * (nc + 1) + (ns + 1) * nc, ns * nc),
    ).tocsr()


def _strip_map(system, q, ns: int) -> np.ndarray:
    """d phi / d (strip force_z, moment_ea, lift per span), shape (n_phi, 3, n_span)."""
    zero = np.zeros(ns)

    def phi(fz, m, lift):
        ns_ = types.SimpleNamespace(force_z_N_per_m=fz, moment_ea_N=m, lift_N_per_m=lift)
        return load_functional(system, q, ns_)

    phi0 = phi(zero, zero, zero)
    out = np.empty((phi0.size, 3, ns))
    for j in range(ns):
        unit = np.zeros(ns)
        unit[j] = 1.0
        out[:, 0, j] = phi(unit, zero, zero) - phi0
        out[:, 1, j] = phi(zero, unit, zero) - phi0
        out[:, 2, j] = phi(zero, zero, unit) - phi0
    return out


def _strips(loads) -> np.ndarray:
    return np.stack([loads.force_z_N_per_m, loads.moment_ea_N, loads.lift_N_per_m])


def _force_weights(system, uvlm, geom, q, strip_map) -> np.ndarray:
    """d phi / d (filament force), shape (n_phi, n_filaments, 3), by probing the integration.

    The load integration is linear in the filament forces at fixed geometry and strip-local
    (a spanwise filament loads its strip; a chordwise one, half to each neighbour), so one
    probe loads the same filament of every strip at once (chordwise ones on every other
    line): 9 n_chord probes instead of 3 n_filaments.
    """
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    r = geom.ring_vertices_m
    s_mid = 0.5 * (r[:-1, :-1] + r[1:, :-1])
    c_mid = 0.5 * (r[:, :-1] + r[:, 1:])
    zero_span = np.zeros((ns, nc, 3))
    zero_chord = np.zeros((ns + 1, nc, 3))
    dp = np.zeros((ns, nc))

    def strips(f_span, f_chord):
        forces = f_span + 0.5 * (f_chord[:-1] + f_chord[1:])
        loads = uvlm.integrate_loads(geom, forces, dp, (s_mid, f_span, c_mid, f_chord, zero_span))
        return _strips(loads)

    base = strips(zero_span, zero_chord)
    n_phi = strip_map.shape[0]
    w_span = np.zeros((n_phi, ns, nc, 3))
    w_chord = np.zeros((n_phi, ns + 1, nc, 3))
    for i in range(nc):
        for c in range(3):
            fs = zero_span.copy()
            fs[:, i, c] = 1.0
            w_span[:, :, i, c] = np.einsum("ptj,tj->pj", strip_map, strips(fs, zero_chord) - base)
            for parity in (0, 1):
                fc = zero_chord.copy()
                fc[parity::2, i, c] = 1.0
                per_strip = np.einsum("ptj,tj->pj", strip_map, strips(zero_span, fc) - base)
                for line in range(parity, ns + 1, 2):
                    total = np.zeros(n_phi)
                    if line >= 1:
                        total += per_strip[:, line - 1]
                    if line < ns:
                        total += per_strip[:, line]
                    w_chord[:, line, i, c] = total
    return np.concatenate([w_span.reshape(n_phi, -1, 3), w_chord.reshape(n_phi, -1, 3)], axis=1)


def _previous_bound_columns(system, uvlm, geom, q, strip_map, n_edge):
    """d phi / d G_(k-1) and d phi / d G_(k-2), each (n_phi, n_bound), from ``UVLM.loads``.

    The load is affine in both (the unsteady term only). With G = 0 and no wake the filament
    forces vanish and the load is that term alone, which is strip-local: one call per
    chordwise index gives every strip's column. With the backward dG/dt the second block has
    no columns (shape (n_phi, 0)); with ``bdf2`` the loads are called with a G_(k-2), so they
    take the (3, -4, 1) / (2 dt) weights as the march does from its third step on.
    """
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    empty = SegmentSoup(np.zeros((0, 3)), np.zeros((0, 3)))
    no_rows = np.zeros((0, n_edge))
    g0 = np.zeros((ns, nc))
    bdf2 = uvlm.options.circulation_rate == "bdf2"

    def strips(gprev, gprev2):
        loads = uvlm.loads(
            geom, g0, gprev, empty, no_rows, 0.0, steady=False, g_prev2=gprev2 if bdf2 else None
        )
        return _strips(loads)

    base = strips(g0, g0)
    n_phi = strip_map.shape[0]
    blocks = []
    for which in (0, 1) if bdf2 else (0,):
        out = np.zeros((n_phi, ns, nc))
        for i in range(nc):
            unit = np.zeros((ns, nc))
            unit[:, i] = 1.0
            d = strips(unit, g0) if which == 0 else strips(g0, unit)
            out[:, :, i] = np.einsum("ptj,tj->pj", strip_map, d - base)
        blocks.append(out.reshape(n_phi, ns * nc))
    if not bdf2:
        blocks.append(np.zeros((n_phi, 0)))
    return blocks[0], blocks[1]


@dataclasses.dataclass(frozen=True)
class LoadColumns:
    """Derivatives of phi with respect to the circulations at fixed geometry.

    Attributes
    ----------
    d_bound, d_bound_prev : ndarray, shape (n_phi, n_bound)
        d phi / d G and d phi / d G_prev (the wake held) [phi units per m^2/s].
    d_bound_prev2 : ndarray, shape (n_phi, n_bound) or (n_phi, 0)
        d phi / d G_(k-2) with ``circulation_rate = "bdf2"``; no columns with "backward".
    d_wake_direct : ndarray, shape (n_phi, n_wake)
        d phi / d Gamma_w through the velocity the wake induces on the bound filaments.
    d_wake : ndarray, shape (n_phi, n_wake)
        Total: ``d_bound @ dG_dwake + d_wake_direct``.
    velocity_weights : ndarray, shape (n_phi, n_filaments, 3)
        d phi / d (velocity at the filament mid-points) [phi units per m/s].
    filament_points_m : ndarray, shape (n_filaments, 3)
    """

    d_bound: np.ndarray
    d_bound_prev: np.ndarray
    d_bound_prev2: np.ndarray
    d_wake_direct: np.ndarray
    d_wake: np.ndarray
    velocity_weights: np.ndarray
    filament_points_m: np.ndarray


def load_columns(system, infl: WakeInfluence, q_s) -> LoadColumns:
    """The loads' circulation columns, exact at fixed geometry (see the module notes).

    The filament force is ``F_f = rho gamma_f (u_f x l_f)`` with ``gamma = Gamma G`` and the
    onset ``u_f`` affine in G (bound-induced part) and in Gamma_w (wake part); so
    ``d phi/dG = rho (W . (u x l)) Gamma + m . dv_bound/dG + (unsteady)`` with the adjoint
    weights ``m_f = rho gamma_f (l_f x W_f)`` (W: the integration's filament weights). One
    :func:`adjoint_normal_influence` pass over all bound and wake segments gives both the
    bound and the wake-direct parts; ``d phi/dG_prev`` is the unsteady term. A central
    difference of ``UVLM.loads`` in a random direction checks the result.
    """
    uvlm = system.uvlm
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    rho = uvlm.air_density_kg_m3
    geom = infl.geometry
    core = uvlm.core_options()
    g0 = infl.solution.bound_circulation
    n_e = uvlm.separation_edges.owner.size
    smap = _strip_map(system, q_s, ns)
    W = _force_weights(system, uvlm, geom, q_s, smap)
    mids, lvec, gamma_map, vel = _filaments(uvlm, geom)
    gam = gamma_map @ g0.ravel()
    m = rho * gam[None, :, None] * np.cross(lvec[None], W)  # (n_phi, n_f, 3)
    from aeroservo.aero.uvlm import wake_segments

    circ = infl.wake.circulation
    wake_soup = wake_segments(
        infl.wake_points_m, circ, True, uvlm.freestream_direction, uvlm.far_length_m
    )
    bound_soup = uvlm.bound_segment_soup(geom, g0)
    both = SegmentSoup.concatenate([bound_soup, wake_soup])
    gust = np.zeros_like(mids)
    if system.gust is not None:
        gust[:, 2] = system.gust.vertical_velocity_m_s(mids[:, 0], 0.0)
    onset = uvlm.freestream_m_s + gust + induced_velocity(mids, both, **core) - vel
    d_gamma = rho * np.einsum("pfk,fk->pf", W, np.cross(onset, lvec))
    adj = adjoint_normal_influence(mids, m, both, **core)  # (n_phi, n_bseg + n_wseg)
    n_bseg = bound_soup.n_segments
    binc = _bound_ring_incidence(ns, nc)
    if binc.shape[0] != n_bseg or not np.allclose(
        binc @ g0.ravel(), bound_soup.circulation, rtol=0.0, atol=1e-12 * np.abs(g0).max()
    ):
        raise SolverError("linearize: the bound segment layout changed (update stages.py)")
    d_prev, d_prev2 = _previous_bound_columns(system, uvlm, geom, q_s, smap, n_e)
    # the rate's weights sum to zero ((1, -1) or (3, -4, 1) / 2): its G column is minus the
    # sum of the earlier ones
    d_bound = (
        np.asarray((gamma_map.T @ d_gamma.T).T)
        + np.asarray((binc.T @ adj[:, :n_bseg].T).T)
        - d_prev
    )
    if d_prev2.shape[1]:
        d_bound = d_bound - d_prev2
    d_wake_direct = np.asarray((infl.incidence.T @ adj[:, n_bseg:].T).T)
    _check_load_columns(system, infl, q_s, d_bound, d_prev, d_prev2)
    return LoadColumns(
        d_bound=d_bound,
        d_bound_prev=d_prev,
        d_bound_prev2=d_prev2,
        d_wake_direct=d_wake_direct,
        d_wake=d_bound @ infl.dG_dwake + d_wake_direct,
        velocity_weights=m,
        filament_points_m=mids,
    )


def _check_load_columns(system, infl, q_s, d_bound, d_prev, d_prev2) -> None:
    """Compare with a central difference of ``UVLM.loads`` (exact for a quadratic)."""
    from aeroservo.aero.uvlm import wake_segments

    uvlm = system.uvlm
    g0 = infl.solution.bound_circulation
    gp0 = infl.wake.bound_circulation
    gpp0 = infl.wake.bound_circulation_prev
    bdf2 = d_prev2.shape[1] > 0
    circ = infl.wake.circulation
    soup = wake_segments(
        infl.wake_points_m, circ, True, uvlm.freestream_direction, uvlm.far_length_m
    )
    rng = np.random.default_rng(20261215)
    scale = 1e-3 * max(float(np.abs(g0).max()), 1e-12)
    dg = scale * rng.standard_normal(g0.shape)
    dp = scale * rng.standard_normal(g0.shape)
    dpp = scale * rng.standard_normal(g0.shape)

    def phi(sign):
        loads = uvlm.loads(
            infl.geometry, g0 + sign * dg, gp0 + sign * dp, soup, circ, 0.0, steady=False,
            g_prev2=gpp0 + sign * dpp if bdf2 else None,
        )  # fmt: skip
        return load_functional(system, q_s, loads)

    direct = 0.5 * (phi(1.0) - phi(-1.0))
    model = d_bound @ dg.ravel() + d_prev @ dp.ravel()
    if bdf2:
        model = model + d_prev2 @ dpp.ravel()
    tol = _SELF_CHECK_RTOL * (np.abs(d_bound) @ np.abs(dg.ravel()) + 1e-300)
    if not np.all(np.abs(direct - model) <= tol):
        worst = float(np.max(np.abs(direct - model) / tol)) * _SELF_CHECK_RTOL
        raise SolverError(
            f"linearize: load derivatives differ from UVLM.loads by {worst:.1e} (relative; "
            f"allowed {_SELF_CHECK_RTOL:g}): the load model changed, update aeroservo.linear.stages"
        )


# ---------------------------------------------------------------------- stage 5
@dataclasses.dataclass(frozen=True)
class GeometricColumns:
    """Central differences of the full solve (the geometry moves with the variables).

    Attributes
    ----------
    d_bound : ndarray, shape (n_bound, n_var)
        dG / d(variable) [m^2/s per unit].
    d_phi : ndarray, shape (n_phi, n_var)
        d phi / d(variable).
    variables : tuple of str
        ``q_*`` (n_q), ``qdot_*`` (n_q), then each surface's deflection and rate
        (:func:`surface_variables`: ``beta``, ``betadot`` with one surface) and ``gust``.
    steps : ndarray, shape (n_var,)
        The central-difference steps [m, rad, m/s, rad/s].
    """

    d_bound: np.ndarray
    d_phi: np.ndarray
    variables: tuple
    steps: np.ndarray


def surface_variables(names) -> tuple[list[str], list[str]]:
    """Column names of the surfaces' deflections and rates (``beta``, ``betadot`` for one).

    Examples
    --------
    >>> surface_variables(("aileron",))
    (['beta'], ['betadot'])
    >>> surface_variables(("flap", "aileron"))
    (['beta_flap', 'beta_aileron'], ['betadot_flap', 'betadot_aileron'])
    """
    names = tuple(names)
    if len(names) == 1:
        return ["beta"], ["betadot"]
    return [f"beta_{n}" for n in names], [f"betadot_{n}" for n in names]


#: Steps of the columns in which the solve is exactly quadratic (rates, gust), as fractions of
#: V / span, V / chord and V: the central difference is exact; these keep round-off small.
RATE_STEP = 1.0e-3


def geometric_columns(
    system, infl: WakeInfluence, loads: LoadColumns, q_s, gust, fd_tip_step: float
) -> GeometricColumns:
    """Structural, rate, aileron and gust columns of G and phi.

    The coordinate and aileron columns move the lattice: central differences of
    ``UVLM.solve`` with steps of ``fd_tip_step`` of tip motion (``coordinate_fd_steps``) and
    ``fd_tip_step`` rad. The rates and the gust leave the geometry at ``q_s`` and enter the
    solve only through the onset velocity at the control points (linearly) and at the filament
    mid-points (in the loads): their columns are exact, ``dG = A^-1 (du . n)`` and
    ``dphi = d_bound dG + velocity_weights . du``, with ``du`` the surface (minus the gust)
    velocity per unit rate from the lattice kinematics; one of them is checked against a
    central difference of the full solve.
    """
    from aeroservo.coupled.static import coordinate_fd_steps

    uvlm = system.uvlm
    pf = uvlm.planform
    n_q = system.n_q
    V = system.speed_m_s
    span = system.case.geometry.semispan_m
    steps_q = coordinate_fd_steps(system, fd_tip_step)
    rate_scale = np.where(np.arange(n_q) < system.n_bending, V / span, V / pf.root_chord_m)
    names = [f"q_{lab}" for lab in system.model.labels]
    names += [f"qdot_{lab}" for lab in system.model.labels]
    steps = list(steps_q) + list(steps_q * rate_scale)
    deflections, deflection_rates = surface_variables(pf.surface_names)
    for pair in zip(deflections, deflection_rates, strict=True):
        names += list(pair)
        steps += [fd_tip_step, RATE_STEP * V / pf.root_chord_m]
    names += ["gust"]
    steps += [RATE_STEP * V]
    n_sf = pf.n_surfaces

    def arguments(j, h):
        q, qdot = q_s.copy(), np.zeros(n_q)
        beta = betadot = 0.0 if n_sf <= 1 else np.zeros(n_sf)
        w = 0.0
        if j < n_q:
            q[j] += h
        elif j < 2 * n_q:
            qdot[j - n_q] += h
        elif names[j] in deflections:
            k = deflections.index(names[j])
            beta = h if n_sf <= 1 else np.where(np.arange(n_sf) == k, h, 0.0)
        elif names[j] in deflection_rates:
            k = deflection_rates.index(names[j])
            betadot = h if n_sf <= 1 else np.where(np.arange(n_sf) == k, h, 0.0)
        else:
            w = h
        return q, qdot, beta, betadot, w

    def solve(j, h):
        q, qdot, beta, betadot, w = arguments(j, h)
        gust.w_m_s = w
        try:
            sol = uvlm.solve(infl.wake, system.kinematics(q, qdot, beta, betadot), 0.0)
        finally:
            gust.w_m_s = 0.0
        return sol.bound_circulation.ravel(), load_functional(system, q, sol.loads)

    def central(j):
        gp, pp = solve(j, steps[j])
        gm, pm = solve(j, -steps[j])
        return (gp - gm) / (2 * steps[j]), (pp - pm) / (2 * steps[j])

    n_var = len(names)
    d_bound = np.zeros((pf.n_span * pf.n_chord, n_var))
    d_phi = np.zeros((loads.d_bound.shape[0], n_var))
    rates = [j for j in range(n_var) if j >= n_q and names[j] not in deflections]
    for j in range(n_var):
        if j not in rates:
            d_bound[:, j], d_phi[:, j] = central(j)
    d_bound[:, rates], d_phi[:, rates] = _rate_columns(
        system, infl, loads, [arguments(j, 1.0) for j in rates]
    )
    check = rates[n_q - 1]  # the highest torsion rate
    g_fd, p_fd = central(check)
    tol = 1e-6 * max(float(np.abs(p_fd).max()), 1e-300)
    if not np.abs(p_fd - d_phi[:, check]).max() <= tol:
        raise SolverError(
            "linearize: the rate columns differ from central differences of UVLM.solve: the "
            "solve's use of surface velocities changed, update aeroservo.linear.stages"
        )
    return GeometricColumns(
        d_bound=d_bound, d_phi=d_phi, variables=tuple(names), steps=np.array(steps)
    )


def _rate_columns(system, infl: WakeInfluence, loads: LoadColumns, unit_arguments):
    """Exact columns of variables that change only the onset velocity (rates, uniform gust)."""
    uvlm = system.uvlm
    geom = infl.geometry
    nrm = geom.normals.reshape(-1, 3)
    n_cp = nrm.shape[0]
    rhs = np.zeros((n_cp, len(unit_arguments)))
    direct = np.zeros((loads.d_bound.shape[0], len(unit_arguments)))
    for col, (q, qdot, beta, betadot, w) in enumerate(unit_arguments):
        # the model's own lattice (its shed placement sets the last ring's aft vertices)
        moving = uvlm.bound_geometry(system.kinematics(q, qdot, beta, betadot))
        du_cp = -moving.surface_velocity_m_s.reshape(-1, 3)
        du_f = -_filaments(uvlm, moving)[3]
        du_cp[:, 2] += w  # the linearisation's gust is uniform
        du_f[:, 2] += w
        rhs[:, col] = -np.einsum("ij,ij->i", du_cp, nrm)
        direct[:, col] = np.einsum("pfk,fk->p", loads.velocity_weights, du_f)
    dG = scipy.linalg.lu_solve(infl.lu, rhs, check_finite=False)
    return dG, loads.d_bound @ dG + direct


# ---------------------------------------------------------------------- stage 6
@dataclasses.dataclass(frozen=True)
class NearWakeColumns:
    """Columns of the youngest wake rows' positions, which follow the edge at their shedding.

    Attributes
    ----------
    d_bound : ndarray, shape (n_bound, n_hist * n_q)
        dG / d q_{k-r-1} (column r * n_q + j).
    d_phi : ndarray, shape (n_phi, n_hist * n_q)
    """

    d_bound: np.ndarray
    d_phi: np.ndarray


def near_wake_columns(
    system, infl: WakeInfluence, loads: LoadColumns, q_s, n_hist: int, fd_tip_step: float
) -> NearWakeColumns:
    """Central differences in the position of each young wake row (chain rule).

    Moving row r by ``h dEdge/dq_j`` changes only the segments that touch it; their velocity
    change at the control points and filament mid-points (a central difference of those
    segments alone) gives ``dG = -A^-1 (dv . n)`` and
    ``dphi = d_bound dG + velocity_weights . dv`` — the same as differencing the full solve,
    whose bound circulation is linear and whose loads are linear in the wake velocity.
    """
    from aeroservo.aero.uvlm import wake_segments
    from aeroservo.coupled.static import coordinate_fd_steps

    uvlm = system.uvlm
    pf = uvlm.planform
    n_q = system.n_q
    n_b = pf.n_span * pf.n_chord
    n_phi = loads.d_bound.shape[0]
    if n_hist == 0:
        return NearWakeColumns(np.zeros((n_b, 0)), np.zeros((n_phi, 0)))
    core = uvlm.core_options()
    geom = infl.geometry
    nrm = geom.normals.reshape(-1, 3)
    wake_pts, wake_weights = wake_evaluation_points(uvlm, geom)
    pts_eval = np.concatenate([wake_pts, loads.filament_points_m])
    n_cp = wake_pts.shape[0]
    steps = coordinate_fd_steps(system, fd_tip_step)
    zeros_q = np.zeros(n_q)
    circ = infl.wake.circulation
    base_pts = infl.wake_points_m
    first = base_pts.shape[0] - infl.wake.points_m.shape[0]  # grid rows before the shed ones

    def edge_of(q):
        # the separation edge the march sheds from: UVLM.bound_geometry applies the placement
        return uvlm.separation_edge_points(uvlm.bound_geometry(system.kinematics(q, zeros_q)))

    n_col = n_hist * n_q
    dv_n = np.zeros((nrm.shape[0], n_col))
    dphi_direct = np.zeros((n_phi, n_col))
    d_edges = []
    for j in range(n_q):
        dq = np.zeros(n_q)
        dq[j] = steps[j]
        d_edges.append((edge_of(q_s + dq) - edge_of(q_s - dq)) / (2 * steps[j]))
    direction, far = uvlm.freestream_direction, uvlm.far_length_m
    base = wake_segments(base_pts, circ, True, direction, far)
    for r in range(n_hist):
        # which segments end on grid row first + r, and at which of its vertices: the segment
        # end points are gathered from the grid, so a grid of vertex numbers tells
        marker = np.zeros_like(base_pts)
        marker[first + r, :, 0] = 1.0 + np.arange(base_pts.shape[1])
        tags = wake_segments(marker, circ, True, direction, 0.0)
        at_start, at_end = tags.sx.astype(int) - 1, tags.ex.astype(int) - 1
        moved = (at_start >= 0) | (at_end >= 0)
        seg = _subset(base, moved)
        s_idx, e_idx = at_start[moved], at_end[moved]
        for j in range(n_q):
            h = steps[j]
            d_s = np.where(s_idx[:, None] >= 0, d_edges[j][np.maximum(s_idx, 0)], 0.0)
            d_e = np.where(e_idx[:, None] >= 0, d_edges[j][np.maximum(e_idx, 0)], 0.0)
            starts = np.stack([seg.sx, seg.sy, seg.sz], axis=1)
            ends = np.stack([seg.ex, seg.ey, seg.ez], axis=1)
            plus = SegmentSoup(starts + h * d_s, ends + h * d_e, seg.circulation)
            minus = SegmentSoup(starts - h * d_s, ends - h * d_e, seg.circulation)
            dv = (
                induced_velocity(pts_eval, plus, **core) - induced_velocity(pts_eval, minus, **core)
            ) / (2 * h)
            col = r * n_q + j
            dv_n[:, col] = np.einsum("ij,ij->i", wake_weights @ dv[:n_cp], nrm)
            dphi_direct[:, col] = np.einsum("pfk,fk->p", loads.velocity_weights, dv[n_cp:])
    d_bound = -scipy.linalg.lu_solve(infl.lu, dv_n, check_finite=False)
    return NearWakeColumns(d_bound=d_bound, d_phi=loads.d_bound @ d_bound + dphi_direct)


def _subset(soup: SegmentSoup, mask: np.ndarray) -> SegmentSoup:
    out = SegmentSoup(np.zeros((0, 3)), np.zeros((0, 3)))
    for name in SegmentSoup.__slots__:
        setattr(out, name, np.ascontiguousarray(getattr(soup, name)[mask]))
    return out
