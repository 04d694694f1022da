"""Loads of a :class:`aeroservo.aero.uvlm.UVLM` solution (thesis eqs. 2.35-2.40).

The unsteady Bernoulli equation on the bound lattice: the quasi-steady part either as the
Kutta-Joukowski force on each bound filament (``load_model = "filament"``,
:func:`filament_forces`) or from the sheet strength at the control points (``"thesis"``,
:func:`thesis_forces`), plus the dGamma/dt term, with the calibrated vorticity moments
(:func:`moment_calibration`, :class:`MomentTerms`); :func:`integrate_loads` sums them into
:class:`SectionLoads`. The functions taking ``model`` read its flow condition (planform,
freestream, density, time step, options) through its public attributes. SI units.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from aeroservo.aero.biot_savart import SegmentSoup, induced_velocity
from aeroservo.aero.influence import log_downwash_correction
from aeroservo.aero.lattice import Planform, freeze_arrays
from aeroservo.aero.options import AeroOptions
from aeroservo.aero.theory import log_downwash_moments, thin_aerofoil_moments

__all__ = [
    "MomentTerms",
    "SectionLoads",
    "filament_forces",
    "integrate_loads",
    "moment_calibration",
    "moment_terms",
    "section_loads",
    "thesis_forces",
    "unsteady_moment_forces",
]


@dataclass(frozen=True)
class SectionLoads:
    """Aerodynamic loads of one solution.

    Attributes
    ----------
    y_m, width_m : ndarray, shape (n_span,)
        Strip centres and widths [m].
    force_z_N_per_m : ndarray, shape (n_span,)
        Section force along body +z per unit span [N/m].
    lift_N_per_m : ndarray, shape (n_span,)
        Section force perpendicular to the freestream (in the x-z plane, up) [N/m].
    moment_ea_N : ndarray, shape (n_span,)
        Section moment about the elastic axis, nose-up positive [N m/m].
    pressure_jump_Pa : ndarray, shape (n_span, n_chord)
        Lower minus upper pressure at the control points [Pa].
    panel_forces_N : ndarray, shape (n_span, n_chord, 3)
        Force of each element, reference-frame components [N].
    total_force_N : ndarray, shape (3,)
        Total force in body axes [N].
    lift_N : float
        Total lift (perpendicular to the freestream) [N].
    moment_ea_N_m : float
        Total moment about the elastic axis, nose-up [N m].
    hinge_moment_N_m : float
        Hinge moment of the first control surface (the aileron), positive in the sense of
        positive beta (trailing edge down) [N m].
    hinge_moments_N_m : ndarray, shape (n_surfaces,)
        Hinge moment of each control surface, in the planform's order [N m].
    CL, CM_ea : float
        Lift coefficient on the modelled planform area and moment coefficient about the
        elastic axis (reference: that area and the mean aerodynamic chord) [-].
    """

    y_m: np.ndarray
    width_m: np.ndarray
    force_z_N_per_m: np.ndarray
    lift_N_per_m: np.ndarray
    moment_ea_N: np.ndarray
    pressure_jump_Pa: np.ndarray
    panel_forces_N: np.ndarray
    total_force_N: np.ndarray
    lift_N: float
    moment_ea_N_m: float
    hinge_moment_N_m: float
    CL: float
    CM_ea: float
    hinge_moments_N_m: np.ndarray = field(default_factory=lambda: np.zeros(0))


@functools.lru_cache(maxsize=32)
def moment_calibration(fractions: tuple) -> np.ndarray | None:
    """Constants of the calibrated vorticity moments (2-D, unit chord), shape (2, 3).

    Row k - 1 holds ``c_k`` with ``M_k (calibrated) = M_k + c_k . (Gamma, M1, M2)``, the
    moments ``M_k = sum Gamma_j x_j^k`` of the lumped vortices about the leading edge. For
    each of three downwash shapes — uniform, linear ``x`` and the trailing-edge logarithm
    ``-ln(1 - x) / (2 pi)`` with the sheet's two-point correction
    (:func:`~aeroservo.aero.influence.log_downwash_correction`)
    — the lattice's (Gamma, M1, M2) are solved; ``c_k`` solves the 3 x 3 system that makes
    M_k exact for all three (:func:`~aeroservo.aero.theory.thin_aerofoil_moments`; the
    lattice's circulation is already exact for them, and its first moment for the first and
    the last). None below 3 panels (the three moments of two vortices are dependent).
    """
    f = np.asarray(fractions, dtype=float)
    n = f.size - 1
    if n < 3:
        return None
    xi = f[:-1] + 0.25 * np.diff(f)
    xc = f[:-1] + 0.75 * np.diff(f)
    a = 1.0 / (2.0 * np.pi * (xi[None, :] - xc[:, None]))  # upward velocity per unit vortex
    log_w = -np.log(1.0 - xc) / (2.0 * np.pi)
    d_last, d_second = log_downwash_correction(tuple(float(v) for v in f))
    log_w[-1] += d_last
    log_w[-2] += d_second
    g = np.linalg.solve(a, np.column_stack([np.ones(n), xc, log_w]))
    lattice = np.stack([g.sum(axis=0), xi @ g, xi**2 @ g], axis=1)  # (shape, moment)
    exact = np.array(
        [
            thin_aerofoil_moments(-1.0, 0.0, 0.0, 0.0),  # w = 1: A0 = -1
            thin_aerofoil_moments(-0.5, -0.5, 0.0, 0.0),  # w = x = (1 - cos t) / 2
            log_downwash_moments(),
        ]
    )
    return np.linalg.solve(lattice, exact[:, 1:] - lattice[:, 1:]).T


@dataclass(frozen=True)
class MomentTerms:
    """Per-strip constants of the calibrated vorticity moments (undeformed planform).

    ``coeffs`` (2, 3): :func:`moment_calibration`; ``chord_m`` (n_span,); ``vortex_x_m``
    (n_span, n_chord): the lumped vortices' distance behind the leading edge; ``shift_m``
    (n_span, n_chord): where each spanwise filament's quasi-steady force acts, ahead (< 0)
    or behind its mid-point along the chord, so that the strip's first moment is the
    calibrated one; ``first_x_m``, ``last_x_m`` (n_span,): where :func:`integrate_loads`
    applies the first ring's unsteady force (its control point; the ring's centroid for
    uniform panels) and the last ring's (its plate part's centroid), which carry the
    unsteady correction's two forces.
    """

    coeffs: np.ndarray
    chord_m: np.ndarray
    vortex_x_m: np.ndarray
    shift_m: np.ndarray
    first_x_m: np.ndarray
    last_x_m: np.ndarray


def moment_terms(planform: Planform, options: AeroOptions) -> MomentTerms | None:
    """The calibrated vorticity moments' per-strip constants of ``planform``.

    Parameters
    ----------
    planform : Planform
    options : AeroOptions

    Returns
    -------
    MomentTerms or None
        None unless ``options.vorticity_moments = "calibrated"`` and the lattice has at
        least 3 chordwise panels (:func:`moment_calibration`).
    """
    if options.vorticity_moments != "calibrated":
        return None
    coeffs = moment_calibration(tuple(float(v) for v in planform.chord_fractions))
    if coeffs is None:
        return None
    chord = planform.chord_m(planform.strip_centres_m)
    ring = planform.ring_fractions()
    xi = ring[:-1]
    c1 = coeffs[0]
    return MomentTerms(
        coeffs=coeffs,
        chord_m=chord,
        vortex_x_m=chord[:, None] * xi[None, :],
        shift_m=chord[:, None] * (c1[0] + c1[1] * xi + c1[2] * xi**2)[None, :],
        first_x_m=chord * planform.control_fractions()[0],  # where integrate_loads puts it
        last_x_m=chord * 0.5 * (ring[-2] + 1.0),
    )


def section_loads(
    model, geom, g, g_prev, wake_soup, wake_circ, t_s, steady, g_prev2=None
) -> SectionLoads:
    """Section loads from the bound circulation (thesis eqs. 2.36-2.40).

    Parameters
    ----------
    model : UVLM
        The model (planform, flow condition, options).
    geom : BoundGeometry
    g, g_prev : ndarray, shape (n_span, n_chord)
        Bound ring circulation at this and the previous step [m^2/s].
    wake_soup : SegmentSoup
        Wake segments with their circulations (see :func:`aeroservo.aero.wake.wake_segments`).
    wake_circ : ndarray, shape (n_rows, n_edge)
        Wake ring circulations, youngest row first [m^2/s].
    t_s : float
        Time (for the gust field) [s].
    steady : bool
        Drop the dGamma/dt term.
    g_prev2 : ndarray, shape (n_span, n_chord), optional
        Bound ring circulation two steps back: with ``circulation_rate = "bdf2"`` the
        rate is the second-order backward difference; without it (the first steps of an
        impulsive start, or "backward") the first-order one [m^2/s].
    """
    rho = model.air_density_kg_m3
    bound_soup = model.bound_segment_soup(geom, g)
    soup = SegmentSoup.concatenate([bound_soup, wake_soup])
    nrm = geom.normals
    areas = geom.ring_areas_m2
    if steady:
        dgdt = np.zeros_like(g)
    elif g_prev2 is not None and model.options.circulation_rate == "bdf2":
        dgdt = (3.0 * g - 4.0 * g_prev + g_prev2) / (2.0 * model.dt_s)
    else:
        dgdt = (g - g_prev) / model.dt_s
    unsteady = rho * dgdt  # [Pa]
    if model.options.load_model == "thesis":
        forces, dp, points = thesis_forces(model, geom, g, soup, wake_circ, unsteady, t_s)
    else:
        forces, dp, filaments = filament_forces(model, geom, g, soup, t_s)
        # d(potential jump)/dt acts on the plate only: the last ring reaches behind the
        # trailing edge (a quarter panel in the thesis lattice: 3/4 of it on the plate),
        # so only its plate part counts; that part's centroid is half the plate part's
        # chord behind the ring's front edge (3/8 of the ring chord for the thesis).
        plate_areas = areas.copy()
        plate_areas[:, -1] *= geom.last_ring_plate_fraction
        unsteady_forces = (unsteady * plate_areas)[..., None] * nrm
        if model.moment_terms is not None and not steady:
            unsteady_forces = unsteady_forces + unsteady_moment_forces(model, dgdt, nrm)
        forces = forces + unsteady_forces
        dp = dp + unsteady
        points = filaments + (unsteady_forces,)
    return integrate_loads(model, geom, forces, dp, points)


def thesis_forces(model, geom, g, soup, wake_circ, unsteady, t_s):
    """Element forces of the thesis load model (eqs. 2.36-2.38, ``load_model = "thesis"``).

    The sheet strength at each control point averaged from the net circulations of the
    filaments around its element (F = 2 on the leading-edge row), the pressure jump from it
    and the onset flow there plus the unsteady term, the force along the panel normal.

    Parameters
    ----------
    model : UVLM
    geom : BoundGeometry
    g : ndarray, shape (n_span, n_chord)
        Bound ring circulation [m^2/s].
    soup : SegmentSoup
        Bound and wake segments with their circulations.
    wake_circ : ndarray, shape (n_rows, n_edge)
        Wake ring circulations, youngest row first [m^2/s].
    unsteady : ndarray, shape (n_span, n_chord)
        ``rho dGamma/dt`` [Pa].
    t_s : float
        Time (for the gust field) [s].

    Returns
    -------
    forces_N : ndarray, shape (n_span, n_chord, 3)
    pressure_jump_Pa : ndarray, shape (n_span, n_chord)
    points_m : ndarray, shape (n_span, n_chord, 3)
        The control points, where the forces act.
    """
    pf = model.planform
    ns, nc = pf.n_span, pf.n_chord
    rho = model.air_density_kg_m3
    cps = geom.control_points_m.reshape(-1, 3)
    nrm = geom.normals
    areas = geom.ring_areas_m2
    e = model.separation_edges
    gw0 = wake_circ[0] if wake_circ.shape[0] > 0 else np.zeros(e.owner.size)
    # wake first-row circulation seen by each free edge of each ring
    te_w = np.zeros(ns)
    tip_w = np.zeros(nc)
    root_w = np.zeros(nc)
    for kind, arr in ((1, te_w), (0, tip_w), (2, root_w)):
        sel = e.kind == kind
        owners = e.owner[sel]
        idx = owners // nc if kind == 1 else owners % nc
        arr[idx] = gw0[sel]
    r = geom.ring_vertices_m
    v_cp = induced_velocity(cps, soup, **model.core_options()).reshape(ns, nc, 3)
    onset_cp = (
        model.freestream_m_s
        + model.gust_velocity(cps, t_s).reshape(ns, nc, 3)
        + v_cp
        - geom.surface_velocity_m_s
    )
    # net filament circulations around each element (eq. 2.36-2.37)
    gam1 = np.concatenate([g[:, :1], np.diff(g, axis=1)], axis=1)  # front, +y
    aft = np.concatenate([np.diff(g, axis=1), (te_w - g[:, -1])[:, None]], axis=1)
    fac = np.ones(nc)
    fac[0] = 2.0
    root_in = np.zeros((1, nc)) if pf.symmetric else (root_w - g[0])[None, :]
    inboard = np.concatenate([root_in, g[:-1] - g[1:]], axis=0)  # +x
    outboard = np.concatenate([g[:-1] - g[1:], (g[-1] - tip_w)[None, :]], axis=0)
    l_y = 0.5 * ((r[1:, :-1] - r[:-1, :-1]) + (r[1:, 1:] - r[:-1, 1:]))
    l_x = 0.5 * ((r[:-1, 1:] - r[:-1, :-1]) + (r[1:, 1:] - r[1:, :-1]))
    vort = ((fac * gam1 + aft)[..., None] * l_y + (inboard + outboard)[..., None] * l_x) / (
        2.0 * areas[..., None]
    )
    dv = -np.cross(nrm, vort)
    dp = unsteady + rho * np.einsum("ijk,ijk->ij", dv, onset_cp)
    forces = (dp * areas)[..., None] * nrm
    return forces, dp, geom.control_points_m


def unsteady_moment_forces(model, dgdt: np.ndarray, nrm: np.ndarray) -> np.ndarray:
    """The calibrated moments' change of the unsteady load, two forces per strip [N].

    The dGamma/dt term's lift is ``rho (c dGamma/dt - dM1/dt)`` per span and its moment
    about the leading edge ``rho (c^2 dGamma/dt - dM2/dt) / 2`` (the ring quadrature is
    exactly this for the lumped vortices); the calibration changes M1 and M2 by
    ``c c1 . b`` and ``c^2 c2 . b`` with ``b = (Gamma, M1 / c, M2 / c^2)``. The change is
    a force and a moment per strip, carried by two forces along the panel normals at the
    first ring's centroid and the last ring's plate centroid.

    Parameters
    ----------
    model : UVLM
        With ``moment_terms`` (:func:`moment_terms`) not None.
    dgdt : ndarray, shape (n_span, n_chord)
        dGamma/dt of the bound rings [m^2/s^2].
    nrm : ndarray, shape (n_span, n_chord, 3)
        Panel normals.

    Returns
    -------
    ndarray, shape (n_span, n_chord, 3) [N]
    """
    t = model.moment_terms
    xv, chord = t.vortex_x_m, t.chord_m
    gam = np.concatenate([dgdt[:, :1], np.diff(dgdt, axis=1)], axis=1)
    basis = np.stack(
        [gam.sum(axis=1), (gam * xv).sum(axis=1) / chord, (gam * xv**2).sum(axis=1) / chord**2],
        axis=1,
    )
    width = model.planform.strip_widths_m
    rho = model.air_density_kg_m3
    d_force = -rho * chord * (basis @ t.coeffs[0]) * width
    d_moment_le = -0.5 * rho * chord**2 * (basis @ t.coeffs[1]) * width
    f_last = (d_moment_le - d_force * t.first_x_m) / (t.last_x_m - t.first_x_m)
    out = np.zeros_like(nrm)
    out[:, 0] += (d_force - f_last)[:, None] * nrm[:, 0]
    out[:, -1] += f_last[:, None] * nrm[:, -1]
    return out


def filament_forces(model, geom, g, soup, t_s):
    """Kutta–Joukowski force on every bound filament (quasi-steady part of the load).

    Parameters
    ----------
    model, geom, g, soup, t_s
        As :func:`thesis_forces`.

    Returns
    -------
    forces_N : ndarray, shape (n_span, n_chord, 3)
        Per ring: its spanwise front filament's force and half of each chordwise side's.
    pressure_jump_Pa : ndarray, shape (n_span, n_chord)
    filaments : tuple
        ``(span mid-points, span forces, chord mid-points, chord forces)`` for
        :func:`integrate_loads`.
    """
    pf = model.planform
    ns, nc = pf.n_span, pf.n_chord
    rho = model.air_density_kg_m3
    r = geom.ring_vertices_m
    rv = geom.ring_vertex_velocity_m_s
    # spanwise filaments of ring fronts (j, i), i < n_chord: net G(j,i) - G(j,i-1)
    gs = np.concatenate([g[:, :1], np.diff(g, axis=1)], axis=1)
    s_a, s_b = r[:-1, :-1], r[1:, :-1]
    s_vel = 0.5 * (rv[:-1, :-1] + rv[1:, :-1])
    # chordwise filaments on lines j = 0..n_span: net G(j-1,i) - G(j,i) (+x)
    gc = np.zeros((ns + 1, nc))
    gc[1:-1] = g[:-1] - g[1:]
    tip_free = model.options.tip_shedding
    gc[-1] = 0.0 if tip_free else g[-1]
    gc[0] = 0.0 if (pf.symmetric or tip_free) else -g[0]
    c_a, c_b = r[:, :-1], r[:, 1:]
    c_vel = 0.5 * (rv[:, :-1] + rv[:, 1:])
    mids = np.concatenate([0.5 * (s_a + s_b).reshape(-1, 3), 0.5 * (c_a + c_b).reshape(-1, 3)])
    vel = np.concatenate([s_vel.reshape(-1, 3), c_vel.reshape(-1, 3)])
    v_ind = induced_velocity(mids, soup, **model.core_options())
    onset = model.freestream_m_s + model.gust_velocity(mids, t_s) + v_ind - vel
    lvec = np.concatenate([(s_b - s_a).reshape(-1, 3), (c_b - c_a).reshape(-1, 3)])
    gam = np.concatenate([gs.ravel(), gc.ravel()])
    f = rho * gam[:, None] * np.cross(onset, lvec)
    n_s = ns * nc
    f_span = f[:n_s].reshape(ns, nc, 3)
    f_chord = f[n_s:].reshape(ns + 1, nc, 3)
    forces = f_span + 0.5 * (f_chord[:-1] + f_chord[1:])
    dp = np.einsum("ijk,ijk->ij", forces, geom.normals) / geom.ring_areas_m2
    return forces, dp, (0.5 * (s_a + s_b), f_span, 0.5 * (c_a + c_b), f_chord)


def integrate_loads(model, geom, forces, dp, points) -> SectionLoads:
    """Strip loads, moments about the elastic axis and hinge, and coefficients.

    ``forces`` (n_span, n_chord, 3) [N] and ``dp`` (n_span, n_chord) [Pa] per ring;
    ``points`` is either the (n_span, n_chord, 3) points of application [m] or the
    filament tuple ``(span mid-points, span forces, chord mid-points, chord forces,
    unsteady ring forces)`` of the filament load model.

    Parameters
    ----------
    model : UVLM
    geom : BoundGeometry
    forces, dp, points
        As above.

    Returns
    -------
    SectionLoads
    """
    pf = model.planform
    width = pf.strip_widths_m
    axis = geom.span_axis
    ea = geom.elastic_axis_points_m[:, None, :]
    hinge = geom.hinge_points_m[:, None, :]
    if isinstance(points, np.ndarray):
        m_ea = np.einsum("ijk,k->ij", np.cross(points - ea, forces), axis).sum(axis=1)
        m_h_panels = np.einsum("ijk,k->ij", np.cross(points - hinge, forces), axis)
    else:
        # filament forces act at the filament mid-points; unsteady part at the ring centroid
        s_mid, f_span, c_mid, f_chord, unst = points
        cpp = geom.control_points_m.copy()
        r = geom.ring_vertices_m
        front = 0.5 * (r[:-1, -2] + r[1:, -2])
        back = 0.5 * (r[:-1, -1] + r[1:, -1])
        frac = 0.5 * geom.last_ring_plate_fraction[:, None]
        cpp[:, -1] = front + frac * (back - front)

        if model.moment_terms is not None:
            # calibrated first moment: each spanwise filament's force moved along the chord
            ahead = np.concatenate([s_mid[:, 1:], back[:, None]], axis=1) - s_mid
            ahead /= np.linalg.norm(ahead, axis=2, keepdims=True)
            s_mid = s_mid + model.moment_terms.shift_m[..., None] * ahead

        def moments(ref):
            m = np.cross(s_mid - ref, f_span) + np.cross(cpp - ref, unst)
            m = m + 0.5 * (
                np.cross(c_mid[:-1] - ref, f_chord[:-1]) + np.cross(c_mid[1:] - ref, f_chord[1:])
            )
            return np.einsum("ijk,k->ij", m, axis)

        m_ea = moments(ea).sum(axis=1)
        m_h_panels = moments(hinge)
    hr = pf.hinge_row
    hinge_moment = float(m_h_panels[pf.aileron_strips, hr:].sum()) if pf.n_surfaces else 0.0
    if pf.n_surfaces > 1:
        hinge_moments = np.array(
            [
                m_h_panels[pf.surface_strips[k], row:].sum()
                for k, row in enumerate(pf.surface_hinge_rows)
            ]
        )
        hinge_moment = float(hinge_moments[0])
    else:
        hinge_moments = np.full(pf.n_surfaces, hinge_moment)
    f_strip = forces.sum(axis=1)  # (n_span, 3) reference frame
    f_body = f_strip @ geom.rotation.T
    lift = f_strip @ model.lift_direction
    total_ref = f_strip.sum(axis=0)
    q = 0.5 * model.air_density_kg_m3 * model.speed_m_s**2
    area = pf.area_m2
    lift_total = float(lift.sum())
    m_total = float(m_ea.sum())
    return freeze_arrays(
        SectionLoads(
            y_m=pf.strip_centres_m.copy(),
            width_m=width.copy(),
            force_z_N_per_m=f_body[:, 2] / width,
            lift_N_per_m=lift / width,
            moment_ea_N=m_ea / width,
            pressure_jump_Pa=dp,
            panel_forces_N=forces,
            total_force_N=geom.rotation @ total_ref,
            lift_N=lift_total,
            moment_ea_N_m=m_total,
            hinge_moment_N_m=hinge_moment,
            CL=lift_total / (q * area),
            CM_ea=m_total / (q * area * pf.mean_aerodynamic_chord_m),
            hinge_moments_N_m=hinge_moments,
        )
    )
