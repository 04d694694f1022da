"""Unsteady vortex-lattice method with a free wake (thesis 2.6.4–2.6.7).

One time step, at time t_n with the wake shed up to t_{n-1}:

1. :meth:`UVLM.solve` places the bound lattice for the kinematics at t_n, attaches the wake
   (its first row of points is the current separation edge), and solves the no-penetration
   condition at the control points (eqs. 2.17–2.18)

   .. math:: \\sum_j A_{ij} G_j = -(\\mathbf V_\\infty + \\mathbf w_g + \\mathbf V_{wake}
             - \\mathbf V_{surface})\\cdot\\mathbf n_i,

   then the loads from the unsteady Bernoulli equation (eq. 2.38). It does not change the
   state, so a predictor–corrector may call it several times per step.
2. :meth:`UVLM.advance` sheds the edge circulations onto a new first wake row (unsteady
   Kutta condition, 2.6.5) and convects every wake point with the local velocity
   (eq. 2.19, first-order explicit): freestream + gust + velocity induced by the bound and
   free lattices. The result is a new :class:`WakeState` value.

Shedding edges: the trailing edge and, with ``tip_shedding`` (default, as the thesis), the
free tip edge(s) — the tip (and, for an isolated wing, the root) chordwise edge segments shed
wake elements too, so the Kutta condition holds along the tips. The edges form one polyline
(tip leading edge -> tip trailing edge -> root trailing edge [-> root leading edge]) that
follows the circulation sense of the bound rings owning them, and the wake is a structured
grid of rings behind it.

Frames and signs as in :mod:`aeroservo.aero.lattice`. SI units throughout.

The method lives in modules along its seams: :mod:`aeroservo.aero.options` (the options and
the model choices), :mod:`aeroservo.aero.influence` (separation edges, bound segments, the
influence matrix), :mod:`aeroservo.aero.wake` (the wake's state and segments),
:mod:`aeroservo.aero.loads` (the loads) and this module, the step (:class:`UVLM`'s solve and
advance). Their public names stay importable from here.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse

from aeroservo.aero.biot_savart import LatticeSoup, SegmentSoup, VortexGrid, induced_velocity
from aeroservo.aero.influence import (
    SeparationEdges,
    bound_segment_ends,
    bound_segments,
    build_separation_edges,
    near_wake_coefficients,
    near_wake_edge_influence,
    normal_influence_matrix,
    trailing_edge_quadrature,
)
from aeroservo.aero.lattice import (
    BoundGeometry,
    Planform,
    SurfaceKinematics,
    build_bound_geometry,
    freeze_arrays,
    surface_kinematics,
)
from aeroservo.aero.loads import SectionLoads, integrate_loads, moment_terms, section_loads
from aeroservo.aero.options import CIRCULATION_RATES as CIRCULATION_RATES  # re-exported
from aeroservo.aero.options import LOAD_MODELS as LOAD_MODELS
from aeroservo.aero.options import NEAR_WAKE_MODELS as NEAR_WAKE_MODELS
from aeroservo.aero.options import SHED_PLACEMENTS as SHED_PLACEMENTS
from aeroservo.aero.options import TRAILING_EDGE_DOWNWASH as TRAILING_EDGE_DOWNWASH
from aeroservo.aero.options import VORTICITY_MOMENTS as VORTICITY_MOMENTS
from aeroservo.aero.options import AeroOptions
from aeroservo.aero.wake import WakeState, lattice_induced_velocity, wake_segments
from aeroservo.aero.wake_far_field import FarField, far_field_for_wake
from aeroservo.errors import CaseError

#: The step's own names and the classes of the other modules; the model choices of
#: :mod:`aeroservo.aero.options` stay importable from here too.
__all__ = [
    "AeroOptions",
    "AeroSolution",
    "SectionLoads",
    "SeparationEdges",
    "UVLM",
    "WakeState",
    "wake_segments",
]

#: Length of the straight "semi-infinite" wake of the steady solution and of the tail of a
#: truncated wake, in multiples of (semi-span + root chord): the missing part beyond changes
#: the induced velocity at the wing by O((c / L_far)^2) ~ 1e-6, negligible.
_FAR_WAKE_FACTOR = 1.0e3
#: The filament core must be small against the panels, or it removes real interactions
#: between neighbouring filaments (the lift slope of a fine cosine lattice drifts upward
#: once the tip strips approach h0): limit h0 to this fraction of the smallest panel size.
_MAX_CORE_FRACTION = 0.05


@dataclass(frozen=True)
class AeroSolution:
    """Bound circulation, wake attachment and loads at one instant."""

    #: Time [s].
    t_s: float
    #: Ring circulations G, shape (n_span, n_chord) [m^2/s].
    bound_circulation: np.ndarray
    #: Bound lattice used.
    geometry: BoundGeometry
    #: None when solved with ``with_loads=False``.
    loads: SectionLoads | None
    #: Wake grid including its first row (the separation edge), shape
    #: (n_rows + 1, n_edge + 1, 3) [m].
    wake_points_m: np.ndarray
    #: Wake ring circulations, shape (n_rows, n_edge) [m^2/s].
    wake_circulation: np.ndarray
    #: Whether the wake's last row extends to infinity.
    wake_tail: bool
    #: True for :meth:`UVLM.solve_steady`.
    steady: bool = False

    @property
    def CL(self) -> float:
        """Lift coefficient of the modelled wing [-]."""
        return self.loads.CL

    @property
    def CM_ea(self) -> float:
        """Moment coefficient about the elastic axis, nose-up [-]."""
        return self.loads.CM_ea

    @property
    def hinge_moment_N_m(self) -> float:
        """Aileron hinge moment (positive trailing-edge down) [N m]."""
        return self.loads.hinge_moment_N_m


class UVLM:
    """Unsteady vortex-lattice model of one wing.

    Parameters
    ----------
    planform : Planform
    speed_m_s : float
        Freestream speed V (> 0) [m/s].
    alpha_rad : float
        Angle of the freestream to the undeformed wing: the air moves at
        ``V (cos a, 0, sin a)`` in body axes [rad].
    air_density_kg_m3 : float
        Air density [kg/m^3].
    dt_s : float
        Time step [s]; the thesis uses one bound-panel chord of travel,
        ``dt = (root_chord / n_chord) / V``.
    options : AeroOptions, optional
    gust : object with ``vertical_velocity_m_s(x_m, t_s)``, optional
        Vertical gust field (+z up) added at control points and wake points.
    """

    def __init__(
        self,
        planform: Planform,
        speed_m_s: float,
        alpha_rad: float,
        air_density_kg_m3: float,
        dt_s: float,
        options: AeroOptions | None = None,
        gust=None,
    ):
        for name, value in (
            ("speed_m_s", speed_m_s),
            ("air_density_kg_m3", air_density_kg_m3),
            ("dt_s", dt_s),
        ):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float, np.number))
                or not (math.isfinite(value) and value > 0.0)
            ):
                raise CaseError(f"{name}={value!r} must be a finite number > 0")
        if not (
            isinstance(alpha_rad, (int, float, np.number))
            and math.isfinite(alpha_rad)
            and abs(alpha_rad) < 0.5 * math.pi
        ):
            raise CaseError(f"alpha_rad={alpha_rad!r} must be finite with |alpha| < pi/2")
        if gust is not None and not callable(getattr(gust, "vertical_velocity_m_s", None)):
            raise CaseError("gust must provide vertical_velocity_m_s(x_m, t_s) (or be None)")
        opts = options if options is not None else AeroOptions()
        smallest = min(
            float(planform.strip_widths_m.min()),
            float(
                np.diff(planform.chord_fractions).min()
                * min(planform.root_chord_m, planform.tip_chord_m)
            ),
        )
        if opts.core_radius_m > _MAX_CORE_FRACTION * smallest:
            raise CaseError(
                f"aero.core_radius_m={opts.core_radius_m!r} is too large for the lattice; allowed: "
                f"<= {_MAX_CORE_FRACTION} x the smallest panel dimension ({smallest:.3g} m)"
            )
        self.planform = planform
        self.speed_m_s = float(speed_m_s)
        self.alpha_rad = float(alpha_rad)
        self.air_density_kg_m3 = float(air_density_kg_m3)
        self.dt_s = float(dt_s)
        self.options = options if options is not None else AeroOptions()
        self.gust = gust
        self.freestream_m_s = self.speed_m_s * np.array(
            [math.cos(self.alpha_rad), 0.0, math.sin(self.alpha_rad)]
        )
        self.freestream_direction = self.freestream_m_s / self.speed_m_s
        self.lift_direction = np.array([-math.sin(self.alpha_rad), 0.0, math.cos(self.alpha_rad)])
        self.far_length_m = _FAR_WAKE_FACTOR * (planform.semispan_m + planform.root_chord_m)
        self.separation_edges = build_separation_edges(planform, self.options.tip_shedding)
        travel = self.speed_m_s * self.dt_s
        self.max_wake_rows = max(
            1,
            int(math.ceil(self.options.wake_length_chords * planform.root_chord_m / travel - 1e-9)),
        )
        #: The treecode of the wake on itself in :meth:`advance` (None: the exact kernel at
        #: every step), resolved from the options for this wake's full size (a prescribed
        #: wake, ``free_wake = False``, evaluates no velocities: None).
        self.far_field = (
            far_field_for_wake(
                self.options.wake_far_field_opening_angle,
                self.options.wake_far_field_min_rings,
                self.max_wake_rows * int(self.separation_edges.owner.size),
            )
            if self.options.free_wake
            else None
        )
        fw = self.options.free_wake_length_chords
        self.free_wake_rows = (
            10**9 if math.isinf(fw) else int(math.ceil(fw * planform.root_chord_m / travel - 1e-9))
        )
        self._lu_cache: dict[str, tuple[bytes, tuple]] = {}
        self._incidence: scipy.sparse.csr_array | None = None
        #: Distance of the trailing edge's separation line behind the trailing edge [m];
        #: None: the thesis's quarter panel (see :data:`SHED_PLACEMENTS`).
        self.te_offset_m = (
            None if self.options.shed_placement == "thesis" else self.options.shed_fraction * travel
        )
        #: The calibrated vorticity moments' per-strip constants
        #: (:func:`aeroservo.aero.loads.moment_terms`); None with the lattice's own moments.
        self.moment_terms = moment_terms(planform, self.options)
        self._near_wake_coeff = (
            near_wake_coefficients(planform, travel) if self.options.near_wake == "sheet" else None
        )
        self._near_wake_wake: np.ndarray | None = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_case(
        cls,
        case,
        speed_m_s: float,
        alpha_rad: float,
        gust=None,
        planform: Planform | None = None,
        options: AeroOptions | None = None,
    ) -> UVLM:
        """UVLM for a :class:`aeroservo.config.WingCase`.

        The time step is ``discretisation.time_step_s`` when given, else
        ``time_step_panel_chords * (root_chord / n_chord) / V`` (the aerodynamic resolution;
        the coupled system may choose a smaller one for the structure, see
        :func:`aeroservo.coupled.system.choose_time_step`).

        Parameters
        ----------
        case : WingCase
            Gives the air density, the time step and, unless given, the planform and options.
        speed_m_s, alpha_rad, gust
            As for :class:`UVLM`.
        planform : Planform, optional
            Defaults to ``Planform.from_case(case)``.
        options : AeroOptions, optional
            Defaults to ``AeroOptions.from_case(case)``.

        Returns
        -------
        UVLM
        """
        planform = planform if planform is not None else Planform.from_case(case)
        options = options if options is not None else AeroOptions.from_case(case)
        if not (isinstance(speed_m_s, (int, float)) and math.isfinite(speed_m_s) and speed_m_s > 0):
            raise CaseError(f"speed_m_s={speed_m_s!r} must be a finite number > 0")
        dt = getattr(case.discretisation, "time_step_s", None)
        if dt is None:
            dt = case.discretisation.time_step_panel_chords * planform.panel_chord_m / speed_m_s
        return cls(
            planform,
            speed_m_s,
            alpha_rad,
            case.flight.air_density_kg_m3,
            dt,
            options=options,
            gust=gust,
        )

    def at_flight(self, speed_m_s: float, alpha_rad: float | None = None) -> UVLM:
        """The same model in a changed free stream: a speed (and angle) that varies in time.

        A march whose speed follows a ramp solves each step with the model at that step's
        speed: the free stream of the solve, the loads' dynamic pressure, the convection of
        the wake (the shed row's length ``V(t) dt``) and the pieces that scale with the travel
        per step (the shed vortex's placement, the sheet near wake) use ``speed_m_s``; the
        step ``dt_s``, the wake's size (``max_wake_rows``, ``free_wake_rows``: those of this
        model) and the gust are kept, so the wake carried from step to step keeps its rows.

        Parameters
        ----------
        speed_m_s : float
            Free-stream speed of the copy (> 0) [m/s].
        alpha_rad : float, optional
            Its angle of attack [rad]; default this model's.

        Returns
        -------
        UVLM
            A new model (this one is not changed); this model itself when nothing changes.
        """
        alpha = self.alpha_rad if alpha_rad is None else float(alpha_rad)
        speed = float(speed_m_s)
        if speed == self.speed_m_s and alpha == self.alpha_rad:
            return self
        if not (math.isfinite(speed) and speed > 0.0):
            raise CaseError(f"speed_m_s={speed_m_s!r} must be a finite number > 0")
        if not (math.isfinite(alpha) and abs(alpha) < 0.5 * math.pi):
            raise CaseError(f"alpha_rad={alpha_rad!r} must be finite with |alpha| < pi/2")
        other = copy.copy(self)
        other.speed_m_s, other.alpha_rad = speed, alpha
        other.freestream_m_s = speed * np.array([math.cos(alpha), 0.0, math.sin(alpha)])
        other.freestream_direction = other.freestream_m_s / speed
        other.lift_direction = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])
        travel = speed * self.dt_s
        other._lu_cache = {}
        if self.options.shed_placement != "thesis":
            other.te_offset_m = self.options.shed_fraction * travel
        if self.options.near_wake == "sheet":
            other._near_wake_coeff = near_wake_coefficients(self.planform, travel)
            other._near_wake_wake = None
        return other

    def rigid_kinematics(self) -> SurfaceKinematics:
        """Kinematics of the undeformed, motionless wing."""
        return surface_kinematics(self.planform)

    def initial_state(self) -> WakeState:
        """Impulsive start (2.6.7): no wake, zero bound circulation, t = 0."""
        pf = self.planform
        n_e = self.separation_edges.owner.size
        return freeze_arrays(
            WakeState(
                t_s=0.0,
                step=0,
                points_m=np.zeros((0, n_e + 1, 3)),
                circulation=np.zeros((0, n_e)),
                bound_circulation=np.zeros((pf.n_span, pf.n_chord)),
                tail=False,
            )
        )

    # ------------------------------------------------------------------ helpers
    def core_options(self) -> dict:
        """Keyword arguments of the Biot-Savart kernels: vortex core model and radius, symmetry."""
        o = self.options
        return dict(
            core_model=o.core_model,
            core_radius_m=o.core_radius_m,
            symmetric=self.planform.symmetric,
        )

    def bound_geometry(self, kin: SurfaceKinematics, t_s: float = 0.0) -> BoundGeometry:
        """Bound lattice for ``kin`` at ``t_s`` with this model's shed-vortex placement.

        Every solve builds its lattice here; code that needs the lattice (or its separation
        edge) of a state should too, so the placement of :data:`SHED_PLACEMENTS` applies.
        """
        return build_bound_geometry(self.planform, kin, t_s, self.te_offset_m)

    def separation_edge_points(self, geom: BoundGeometry) -> np.ndarray:
        """Vertices of the separation polyline on ``geom``, shape (n_edge + 1, 3) [m]."""
        e = self.separation_edges
        return geom.ring_vertices_m[e.vertex_j, e.vertex_i]

    def gust_velocity(self, points: np.ndarray, t_s: float) -> np.ndarray:
        """The gust's velocity at ``points`` (shape (..., 3)) at ``t_s``, zero without one [m/s]."""
        out = np.zeros_like(points)
        if self.gust is not None:
            w = np.asarray(
                self.gust.vertical_velocity_m_s(points[..., 0].ravel(), float(t_s)), dtype=float
            )
            out[..., 2] = w.reshape(points.shape[:-1])
        return out

    def influence_lu(self, geom: BoundGeometry, name: str, wake_points=None):
        """LU factors of the bound rings' normal-influence matrix on ``geom`` (cached by name).

        ``A[i, j]`` is the normal velocity at control point i induced by unit circulation of
        ring j [1/m]; ``wake_points`` (steady solve only, shape (2, n_edge + 1, 3)) adds the
        first wake ring of each separation edge to its owner's column. Returns
        ``scipy.linalg.lu_factor`` output; raises CaseError for a degenerate lattice.
        """
        key = geom.key() + (b"" if wake_points is None else wake_points.tobytes())
        cached = self._lu_cache.get(name)
        if cached is not None and cached[0] == key:
            return cached[1]
        unsteady = name == "unsteady"
        te_average = unsteady and self.options.trailing_edge_downwash == "panel_average"
        a = normal_influence_matrix(
            geom,
            self._segments(geom),
            self.core_options(),
            te_quadrature=self.trailing_edge_quadrature(geom) if te_average else None,
            near_wake=self._near_wake_coeff if unsteady else None,
            wake_points=wake_points,
            edge_owner=self.separation_edges.owner,
        )
        lu = scipy.linalg.lu_factor(a, check_finite=False)
        if not np.all(np.isfinite(lu[0])):
            raise CaseError(
                "the vortex lattice is degenerate (singular influence matrix); "
                "check the planform and deflections"
            )
        self._lu_cache[name] = (key, lu)
        return lu

    def near_wake_wake_influence(self) -> np.ndarray | None:
        """The sheet near wake's normal velocity per unit circulation of the wake's first row.

        With ``near_wake = "sheet"``, the velocity the solve adds at the control points for
        the wake part of the newest shed vortex: column k is the first-row segment k of
        :func:`wake_segments` (its own sense; trailing-edge segments only, tip ones are
        zero). The bound part (the last rings' aft edges) is in the influence matrix. None
        with ``"point"``.

        Returns
        -------
        ndarray, shape (n_bound, n_edge), or None [1/m]
        """
        if self._near_wake_coeff is None:
            return None
        if self._near_wake_wake is not None:
            return self._near_wake_wake
        self._near_wake_wake = near_wake_edge_influence(
            self._near_wake_coeff, self.separation_edges, self.planform.n_chord
        )
        return self._near_wake_wake

    def trailing_edge_quadrature(self, geom: BoundGeometry) -> tuple[np.ndarray, np.ndarray]:
        """Points and weights of the last-panel average (``trailing_edge_downwash``).

        See :func:`aeroservo.aero.influence.trailing_edge_quadrature` (at this model's
        shed-vortex placement, :attr:`te_offset_m`).

        Returns
        -------
        points_m : ndarray, shape (n_span, n_q, 3)
        weights : ndarray, shape (n_span, n_q)
        """
        return trailing_edge_quadrature(self.planform, geom, self.te_offset_m)

    def _te_averaged_velocity(self, geom: BoundGeometry, soup: SegmentSoup) -> np.ndarray:
        """Velocity induced by ``soup`` averaged over each strip's last panel (n_span, 3)."""
        qp, qw = self.trailing_edge_quadrature(geom)
        v = induced_velocity(qp.reshape(-1, 3), soup, **self.core_options())
        return np.einsum("jq,jqk->jk", qw, v.reshape(qp.shape))

    def _segments(self, geom: BoundGeometry):
        if self._incidence is None:
            # sparse (two entries per segment): the influence matrix's product and the
            # soups' circulations read it
            self._incidence = scipy.sparse.csr_array(bound_segments(geom.ring_vertices_m)[2])
        return (*bound_segment_ends(geom.ring_vertices_m), self._incidence)

    def bound_segment_soup(self, geom: BoundGeometry, g: np.ndarray) -> SegmentSoup:
        """Bound filaments on ``geom`` with net circulations for the ring values ``g``."""
        starts, ends, inc = self._segments(geom)
        gam = inc @ g.ravel()
        ns, nc = self.planform.n_span, self.planform.n_chord
        n_a = ns * (nc + 1)  # spanwise segments first, then chordwise (see bound_segments)
        grid = VortexGrid(
            geom.ring_vertices_m, gam[:n_a].reshape(ns, nc + 1), gam[n_a:].reshape(ns + 1, nc)
        )
        return LatticeSoup(starts, ends, gam, (grid,))

    # ------------------------------------------------------------------ solve
    def solve(
        self, state: WakeState, kin: SurfaceKinematics, t_s: float, *, with_loads: bool = True
    ) -> AeroSolution:
        """Bound circulation and loads at ``t_s`` for the wake in ``state`` (pure).

        Parameters
        ----------
        state : WakeState
            Wake and previous bound circulation (not modified).
        kin : SurfaceKinematics
            Deflections and rates at the span stations at ``t_s``.
        t_s : float
            Time [s] (for the gust and the body motion).
        with_loads : bool
            False skips the loads (the solution's ``loads`` is then None): for a hold that
            only needs the circulation and the wake to :meth:`advance` (the static start).

        Returns
        -------
        AeroSolution
        """
        if not math.isfinite(t_s):
            raise CaseError(f"t_s={t_s!r} must be finite")
        geom = self.bound_geometry(kin, t_s)
        edge = self.separation_edge_points(geom)
        wake_pts = np.concatenate([edge[None], state.points_m], axis=0)
        wake_soup = wake_segments(
            wake_pts, state.circulation, state.tail, self.freestream_direction, self.far_length_m
        )
        return self._solve_with_wake(
            geom,
            wake_pts,
            wake_soup,
            state.circulation,
            state.tail,
            state.bound_circulation,
            t_s,
            steady=False,
            g_prev2=state.bound_circulation_prev if state.step >= 2 else None,
            with_loads=with_loads,
        )

    def solve_steady(self, kin: SurfaceKinematics | None = None) -> AeroSolution:
        """Steady vortex-lattice solution with a flat wake along the freestream.

        The wake is one row of very long rings from the separation edge along the freestream
        direction carrying the edge circulations (the horseshoe-equivalent steady wake);
        loads have no dG/dt term. Surface velocities in ``kin`` are included (quasi-steady).

        Parameters
        ----------
        kin : SurfaceKinematics, optional
            Defaults to the rigid wing. Body motion is ignored.

        Returns
        -------
        AeroSolution
        """
        kin = kin if kin is not None else self.rigid_kinematics()
        if kin.body_motion is not None:
            kin = dataclasses.replace(kin, body_motion=None)
        geom = self.bound_geometry(kin, 0.0)
        edge = self.separation_edge_points(geom)
        wake_pts = np.stack([edge, edge + self.far_length_m * self.freestream_direction])
        lu = self.influence_lu(geom, "steady", wake_pts)
        cps = geom.control_points_m.reshape(-1, 3)
        nrm = geom.normals.reshape(-1, 3)
        onset = (
            self.freestream_m_s
            + self.gust_velocity(cps, 0.0)
            - geom.surface_velocity_m_s.reshape(-1, 3)
        )
        rhs = -np.einsum("ij,ij->i", onset, nrm)
        g = scipy.linalg.lu_solve(lu, rhs, check_finite=False)
        g = g.reshape(self.planform.n_span, self.planform.n_chord)
        wake_circ = g.ravel()[self.separation_edges.owner][None, :]
        wake_soup = wake_segments(
            wake_pts, wake_circ, False, self.freestream_direction, self.far_length_m
        )
        loads = self.loads(geom, g, g, wake_soup, wake_circ, 0.0, steady=True)
        return freeze_arrays(
            AeroSolution(
                t_s=0.0,
                bound_circulation=g,
                geometry=geom,
                loads=loads,
                wake_points_m=wake_pts,
                wake_circulation=wake_circ,
                wake_tail=False,
                steady=True,
            )
        )

    def _solve_with_wake(
        self, geom, wake_pts, wake_soup, wake_circ, tail, g_prev, t_s, steady, g_prev2=None,
        with_loads=True,
    ):  # fmt: skip
        lu = self.influence_lu(geom, "unsteady")
        cps = geom.control_points_m.reshape(-1, 3)
        nrm = geom.normals.reshape(-1, 3)
        v_wake = induced_velocity(cps, wake_soup, **self.core_options())
        if self.options.trailing_edge_downwash == "panel_average" and wake_soup.n_segments:
            nc = self.planform.n_chord
            v_wake = v_wake.reshape(-1, nc, 3)
            v_wake[:, -1] = self._te_averaged_velocity(geom, wake_soup)
            v_wake = v_wake.reshape(-1, 3)
        onset = (
            self.freestream_m_s
            + self.gust_velocity(cps, t_s)
            + v_wake
            - geom.surface_velocity_m_s.reshape(-1, 3)
        )
        rhs = -np.einsum("ij,ij->i", onset, nrm)
        near = self.near_wake_wake_influence()
        if near is not None and wake_circ.shape[0] > 0:
            rhs -= near @ wake_soup.circulation[: near.shape[1]]
        g = scipy.linalg.lu_solve(lu, rhs, check_finite=False)
        g = g.reshape(self.planform.n_span, self.planform.n_chord)
        loads = (
            self.loads(geom, g, g_prev, wake_soup, wake_circ, t_s, steady=steady, g_prev2=g_prev2)
            if with_loads
            else None
        )
        return freeze_arrays(
            AeroSolution(
                t_s=float(t_s),
                bound_circulation=g,
                geometry=geom,
                loads=loads,
                wake_points_m=wake_pts,
                wake_circulation=wake_circ,
                wake_tail=tail,
                steady=steady,
            )
        )

    # ------------------------------------------------------------------ loads
    def loads(
        self, geom, g, g_prev, wake_soup, wake_circ, t_s, steady, g_prev2=None
    ) -> SectionLoads:
        """Section loads from the bound circulation (thesis eqs. 2.36-2.40).

        :func:`aeroservo.aero.loads.section_loads` with this model: the arguments are its
        (the lattice, this step's and the previous steps' ring circulations, the wake's
        segments and rings, the time, whether steady).

        Returns
        -------
        SectionLoads
        """
        return section_loads(self, geom, g, g_prev, wake_soup, wake_circ, t_s, steady, g_prev2)

    def integrate_loads(self, geom, forces, dp, points) -> SectionLoads:
        """Strip loads, moments about the elastic axis and hinge, and coefficients.

        See :func:`aeroservo.aero.loads.integrate_loads` (with this model).

        Returns
        -------
        SectionLoads
        """
        return integrate_loads(self, geom, forces, dp, points)

    # ------------------------------------------------------------------ advance
    def advance(
        self, state: WakeState, solution: AeroSolution, far_field: FarField | None = None
    ) -> WakeState:
        """Shed the edge circulation and convect the wake one step (eq. 2.19).

        Parameters
        ----------
        state : WakeState
            The state ``solution`` was computed from.
        solution : AeroSolution
            The accepted solution at ``state.t_s``.
        far_field : FarField, optional
            Evaluate the wake's velocity on itself through the treecode of
            :mod:`aeroservo.aero.wake_far_field` (an approximation with a bounded error)
            with these settings; None (default): :attr:`far_field`, the options' setting.
            An opening angle of 0 or a wake of fewer than ``min_rings`` rings: the exact
            kernel.

        Returns
        -------
        WakeState
            The state at ``t + dt`` (a new value).
        """
        if solution.steady:
            raise CaseError("advance() needs an unsteady solution from solve(), not solve_steady()")
        if solution.wake_points_m.shape[0] != state.n_rows + 1:
            raise CaseError(
                "advance(): the solution was not computed from this state "
                f"(wake rows {solution.wake_points_m.shape[0] - 1} != {state.n_rows})"
            )
        pts = solution.wake_points_m  # (n_rows + 1, n_e + 1, 3), row 0 = edge
        t = solution.t_s
        if far_field is None:
            far_field = self.far_field
        vel = np.broadcast_to(self.freestream_m_s, pts.shape).copy()
        if self.options.free_wake:
            n_free = min(pts.shape[0], self.free_wake_rows + 1)
            free = pts[:n_free].reshape(-1, 3)
            bound_soup = self.bound_segment_soup(solution.geometry, solution.bound_circulation)
            v_ind = lattice_induced_velocity(
                free,
                pts,
                state.circulation,
                state.tail,
                bound_soup,
                self.core_options(),
                tail_direction=self.freestream_direction,
                far_length_m=self.far_length_m,
                far_field=far_field,
            )
            vel[:n_free] += v_ind.reshape(n_free, -1, 3)
            vel += self.gust_velocity(pts, t)
        new_pts = pts + vel * self.dt_s
        shed = solution.bound_circulation.ravel()[self.separation_edges.owner]
        new_circ = np.concatenate([shed[None, :], state.circulation], axis=0)
        tail = state.tail
        if new_circ.shape[0] > self.max_wake_rows:
            new_pts = new_pts[: self.max_wake_rows]
            new_circ = new_circ[: self.max_wake_rows]
            tail = True
        return freeze_arrays(
            WakeState(
                t_s=t + self.dt_s,
                step=state.step + 1,
                points_m=np.ascontiguousarray(new_pts),
                circulation=np.ascontiguousarray(new_circ),
                bound_circulation=solution.bound_circulation.copy(),
                tail=tail,
                bound_circulation_prev=state.bound_circulation.copy(),
            )
        )

    # ------------------------------------------------------------------ convenience
    def run(
        self, kin_of_t, n_steps: int, state: WakeState | None = None, progress=None
    ) -> tuple[WakeState, list[AeroSolution]]:
        """March ``n_steps`` with prescribed kinematics (a callable ``t -> kin`` or a value).

        Parameters
        ----------
        kin_of_t : SurfaceKinematics or callable
        n_steps : int
        state : WakeState, optional
            Start state; the impulsive start by default.
        progress : callable, optional
            Called with the step index after each step.

        Returns
        -------
        state : WakeState
            The state after the last step.
        solutions : list of AeroSolution
            One per step, at t = 0, dt, ...
        """
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise CaseError(f"n_steps={n_steps!r} must be an integer >= 0")
        state = state if state is not None else self.initial_state()
        sols = []
        for k in range(int(n_steps)):
            kin = kin_of_t(state.t_s) if callable(kin_of_t) else kin_of_t
            sol = self.solve(state, kin, state.t_s)
            sols.append(sol)
            state = self.advance(state, sol)
            if progress is not None:
                progress(k)
        return state, sols
