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
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from aeroservo.aero.biot_savart import (
    CORE_MODELS,
    LatticeSoup,
    SegmentSoup,
    VortexGrid,
    induced_velocity,
    normal_influence,
)
from aeroservo.aero.lattice import (
    BoundGeometry,
    Planform,
    SurfaceKinematics,
    build_bound_geometry,
    surface_kinematics,
)
from aeroservo.aero.theory import log_downwash_moments, log_downwash_response, thin_aerofoil_moments
from aeroservo.aero.wake_far_field import FarField, FarFieldError, far_field_for_wake, wake_velocity
from aeroservo.errors import CaseError

__all__ = [
    "CIRCULATION_RATES",
    "LOAD_MODELS",
    "NEAR_WAKE_MODELS",
    "SHED_PLACEMENTS",
    "TRAILING_EDGE_DOWNWASH",
    "VORTICITY_MOMENTS",
    "AeroOptions",
    "AeroSolution",
    "SectionLoads",
    "SeparationEdges",
    "UVLM",
    "WakeState",
    "wake_segments",
]

#: Load models: ``"thesis"`` — eq. 2.37–2.38 with the sheet strength averaged from the two
#: neighbouring filaments at the control point (F = 2 on the leading-edge row), force at the
#: control point; ``"filament"`` — the same unsteady term, but the quasi-steady part as the
#: Kutta–Joukowski force on each bound filament at its own mid-point (see docs/aerodynamics.md
#: for why this is the default).
LOAD_MODELS = ("filament", "thesis")

#: Where the newest shed vortex (the last ring's aft edge, the separation edge of the trailing
#: edge) lies: ``"thesis"`` — a quarter of the last bound panel behind the trailing edge (the
#: thesis lattice, right only when one step is one panel chord of travel); ``"step_fraction"``
#: — ``shed_fraction`` of the trailing edge's travel in one step, ``f V dt`` (Katz & Plotkin's
#: 0.2-0.3), so the time step and the lattice refine independently. The two coincide for
#: uniform panels, a rectangular wing, one panel chord per step and f = 0.25. Default
#: ``"step_fraction"``; the linearisation builds its lattice with the same placement.
SHED_PLACEMENTS = ("step_fraction", "thesis")
#: dGamma/dt in the unsteady Bernoulli term: ``"backward"`` — (G_n - G_{n-1}) / dt (thesis
#: eq. 2.35, first order: it is the rate at t_{n-1/2}); ``"bdf2"`` — (3 G_n - 4 G_{n-1} +
#: G_{n-2}) / (2 dt), second order at t_n like the rest of the load.
CIRCULATION_RATES = ("backward", "bdf2")
#: Wake-induced normal velocity at the last control point of each strip: ``"point"`` — at the
#: control point (thesis); ``"panel_average"`` — averaged over the last panel with the
#: thin-aerofoil weight sqrt(x / (c - x)), which integrates the logarithmic downwash of the
#: shed vorticity just behind the trailing edge instead of sampling it (docs/aerodynamics.md).
TRAILING_EDGE_DOWNWASH = ("point", "panel_average")
#: The vorticity shed during the last step (the net spanwise vortex on the trailing edge's
#: separation line), as the control points see it: ``"point"`` — a point vortex at the
#: separation line (the thesis lattice, and ``step_fraction``'s f V dt); ``"sheet"`` — a
#: uniform vortex sheet over the trailing edge's travel in that step, [0, V dt] behind it
#: (its centroid, V dt / 2, is the separation line), with the logarithmic downwash that
#: sheet induces near the trailing edge resolved by a two-point correction at the last two
#: control points that makes the lattice's lift and moment response to it exact (2-D,
#: :func:`aeroservo.aero.theory.log_downwash_response`). Older shed vorticity stays point
#: vortices at the centres of the segments it was shed over. See docs/aerodynamics.md.
NEAR_WAKE_MODELS = ("sheet", "point")
#: The bound vorticity's first and second moments about each strip's leading edge, which set
#: the quasi-steady moment and the unsteady (dGamma/dt) lift and moment: ``"lattice"`` — the
#: lumped vortices' own (exact for a uniform downwash's circulation and first moment only;
#: second order, but the flutter speed amplifies the 0.5-0.7 % moment errors at 4 chordwise
#: panels about 1.5-fold); ``"calibrated"`` — each strip's moments corrected by a combination
#: of its circulation and its lattice moments, ``M_k + c_k . (Gamma, M1 / c, M2 / c^2)``,
#: with constants of the chord fractions chosen so that both moments are exact (2-D) for the
#: three downwash shapes of an unsteady section: uniform (angle, plunge rate), linear (pitch
#: rate) and the trailing-edge logarithm of the shed sheet (needs the sheet near wake and at
#: least 3 chordwise panels). See docs/aerodynamics.md.
VORTICITY_MOMENTS = ("calibrated", "lattice")
#: Gauss points of the last-panel average (in u, x = c - dx u^2).
_TE_GAUSS_POINTS = 12

#: Length of the straight "semi-infinite" wake of the steady solution and of the tail of a
#: truncated wake, in multiples of (semi-span + root chord): the missing part beyond changes
#: the induced velocity at the wing by O((c / L_far)^2) ~ 1e-6, negligible.
_FAR_WAKE_FACTOR = 1.0e3
#: The filament core must be small against the panels, or it removes real interactions
#: between neighbouring filaments (the lift slope of a fine cosine lattice drifts upward
#: once the tip strips approach h0): limit h0 to this fraction of the smallest panel size.
_MAX_CORE_FRACTION = 0.05


@dataclass(frozen=True)
class AeroOptions:
    """UVLM options (frozen, validated).

    Parameters
    ----------
    free_wake : bool
        Convect wake points with the local velocity (True, thesis) or with the freestream only
        (a prescribed, frozen wake).
    tip_shedding : bool
        Shed from the tip edge(s) as well as the trailing edge (thesis 2.6.7).
    core_model : {"cutoff", "smooth"}
        Filament core treatment (see :mod:`aeroservo.aero.biot_savart`).
    core_radius_m : float
        Cut-off distance h0 (thesis eq. 2.5) or smooth-core radius [m].
    wake_length_chords : float
        The wake is truncated beyond this many root chords of rows (the last ring row then
        continues to infinity along the freestream, so no spurious starting vortex remains).
    free_wake_length_chords : float
        Only wake rows younger than this many root chords of travel are convected with the
        induced velocity; older rows move with the freestream (their influence is still
        computed exactly). ``inf`` (default) gives the full free wake.
    load_model : {"filament", "thesis"}
        See :data:`LOAD_MODELS`.
    shed_placement : {"step_fraction", "thesis"}
        See :data:`SHED_PLACEMENTS`.
    shed_fraction : float or None
        Fraction of the step's travel V dt behind the trailing edge at which the newest shed
        vortex lies with ``shed_placement = "step_fraction"``, in (0, 1]; None: 0.5 with the
        sheet near wake (its centroid, the only value allowed there), else 0.25.
    circulation_rate : {"backward", "bdf2"} or None
        See :data:`CIRCULATION_RATES`. None: ``"bdf2"``, unless ``shed_placement =
        "thesis"`` (the thesis lattice keeps its first-order rate, eq. 2.35).
    trailing_edge_downwash : {"point", "panel_average"}
        See :data:`TRAILING_EDGE_DOWNWASH`.
    near_wake : {"sheet", "point"} or None
        See :data:`NEAR_WAKE_MODELS`. None: ``"sheet"``, unless the options ask for a
        point-vortex scheme (``shed_placement = "thesis"``, a ``shed_fraction`` or
        ``trailing_edge_downwash = "panel_average"``), which then get ``"point"``.
    vorticity_moments : {"calibrated", "lattice"} or None
        See :data:`VORTICITY_MOMENTS`. None: ``"calibrated"`` with the sheet near wake and the
        filament load model, else ``"lattice"``. Lattices of fewer than 3 chordwise panels
        keep the lattice's moments (the three-shape calibration needs three vortices).
    wake_far_field_opening_angle : float, "auto" or None
        The wake's velocity on itself in :meth:`UVLM.advance`: None (default) or 0 the exact
        kernel; a number in (0, 0.7] the treecode of :mod:`aeroservo.aero.wake_far_field` at
        that opening angle; ``"auto"`` the treecode only for large wakes
        (:func:`~aeroservo.aero.wake_far_field.far_field_for_wake`). The case's default is
        ``"auto"`` (``aero.wake_far_field_opening_angle``).
    wake_far_field_min_rings : int
        With the treecode, a step whose wake holds fewer rings uses the exact kernel.
    """

    free_wake: bool = True
    tip_shedding: bool = True
    core_model: str = "cutoff"
    core_radius_m: float = 1.0e-3
    wake_length_chords: float = 12.0
    free_wake_length_chords: float = math.inf
    load_model: str = "filament"
    shed_placement: str = "step_fraction"
    shed_fraction: float | None = None
    circulation_rate: str | None = None
    trailing_edge_downwash: str = "point"
    near_wake: str | None = None
    vorticity_moments: str | None = None
    wake_far_field_opening_angle: float | str | None = None
    wake_far_field_min_rings: int = FarField.min_rings

    def __post_init__(self):
        for name in ("free_wake", "tip_shedding"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise CaseError(f"aero.{name}={getattr(self, name)!r} must be true or false")
        if self.core_model not in CORE_MODELS:
            raise CaseError(
                f"aero.core_model={self.core_model!r} is not known; allowed: {sorted(CORE_MODELS)}"
            )
        if not (math.isfinite(self.core_radius_m) and self.core_radius_m > 0.0):
            raise CaseError(
                f"aero.core_radius_m={self.core_radius_m!r} must be a finite number > 0 [m]"
            )
        if not (self.wake_length_chords > 0.0):
            raise CaseError(
                f"discretisation.wake_length_chords={self.wake_length_chords!r} must be > 0"
            )
        if not (self.free_wake_length_chords >= 0.0):
            raise CaseError(
                f"free_wake_length_chords={self.free_wake_length_chords!r} must be >= 0"
            )
        if self.load_model not in LOAD_MODELS:
            raise CaseError(
                f"load_model={self.load_model!r} is not known; allowed: {list(LOAD_MODELS)}"
            )
        if self.circulation_rate is None:
            rate = "backward" if self.shed_placement == "thesis" else "bdf2"
            object.__setattr__(self, "circulation_rate", rate)
        for name, allowed in (
            ("shed_placement", SHED_PLACEMENTS),
            ("circulation_rate", CIRCULATION_RATES),
            ("trailing_edge_downwash", TRAILING_EDGE_DOWNWASH),
        ):
            if getattr(self, name) not in allowed:
                raise CaseError(
                    f"aero.{name}={getattr(self, name)!r} is not known; allowed: {list(allowed)}"
                )
        f = self.shed_fraction
        if f is not None and (
            isinstance(f, bool) or not (isinstance(f, (int, float)) and 0.0 < f <= 1.0)
        ):
            raise CaseError(f"aero.shed_fraction={f!r} must be a number in (0, 1]")
        self._resolve_near_wake()
        self._resolve_vorticity_moments()
        self._check_far_field()

    def _resolve_vorticity_moments(self) -> None:
        moments = self.vorticity_moments
        if moments is None:
            sheet = self.near_wake == "sheet" and self.load_model == "filament"
            moments = "calibrated" if sheet else "lattice"
        if moments not in VORTICITY_MOMENTS:
            raise CaseError(
                f"aero.vorticity_moments={moments!r} is not known; allowed: "
                f"{list(VORTICITY_MOMENTS)}"
            )
        if moments == "calibrated" and (self.near_wake != "sheet" or self.load_model != "filament"):
            raise CaseError(
                f"aero.vorticity_moments='calibrated' with near_wake={self.near_wake!r}, "
                f"load_model={self.load_model!r} is not allowed; the calibration needs the sheet "
                "near wake and the filament load model"
            )
        object.__setattr__(self, "vorticity_moments", moments)

    def _check_far_field(self) -> None:
        theta = self.wake_far_field_opening_angle
        if theta is not None and theta != "auto":
            try:
                FarField(opening_angle=theta)
            except FarFieldError:
                raise CaseError(
                    f"aero.wake_far_field_opening_angle={theta!r} is not allowed; allowed: "
                    "'auto', None or 0 (exact kernel) or a number in (0, 0.7]"
                ) from None
        try:
            FarField(min_rings=self.wake_far_field_min_rings)
        except FarFieldError:
            raise CaseError(
                f"aero.wake_far_field_min_rings={self.wake_far_field_min_rings!r} "
                "must be an integer >= 1"
            ) from None

    def _resolve_near_wake(self) -> None:
        point_scheme = (
            self.shed_placement == "thesis"
            or self.shed_fraction is not None
            or self.trailing_edge_downwash == "panel_average"
        )
        near = self.near_wake
        if near is None:
            near = "point" if point_scheme else "sheet"
        if near not in NEAR_WAKE_MODELS:
            raise CaseError(
                f"aero.near_wake={near!r} is not known; allowed: {list(NEAR_WAKE_MODELS)}"
            )
        if near == "sheet" and (
            self.shed_placement != "step_fraction"
            or self.shed_fraction not in (None, 0.5)
            or self.trailing_edge_downwash != "point"
        ):
            raise CaseError(
                f"aero.near_wake='sheet' with shed_placement={self.shed_placement!r}, "
                f"shed_fraction={self.shed_fraction!r}, trailing_edge_downwash="
                f"{self.trailing_edge_downwash!r} is not allowed; the sheet needs "
                "step_fraction, shed_fraction absent or 0.5, and point downwash"
            )
        fraction = self.shed_fraction
        if fraction is None:
            fraction = 0.5 if near == "sheet" else 0.25
        object.__setattr__(self, "near_wake", near)
        object.__setattr__(self, "shed_fraction", float(fraction))

    @classmethod
    def from_case(cls, case, **changes) -> AeroOptions:
        """Options from a :class:`aeroservo.config.WingCase` (``aero.*`` and the wake length).

        Parameters
        ----------
        case : WingCase
        **changes
            Options that are not case keys (``load_model``), or overrides of those that are.

        Returns
        -------
        AeroOptions
        """
        a = case.aero
        base = dict(
            free_wake=a.free_wake,
            tip_shedding=a.tip_shedding,
            core_model=a.core_model,
            core_radius_m=a.core_radius_m,
            wake_length_chords=case.discretisation.wake_length_chords,
        )
        if a.free_wake_length_chords is not None:
            base["free_wake_length_chords"] = a.free_wake_length_chords
        for name in (
            "shed_placement",
            "shed_fraction",
            "circulation_rate",
            "trailing_edge_downwash",
            "near_wake",
            "vorticity_moments",
            "wake_far_field_opening_angle",
            "wake_far_field_min_rings",
        ):
            if hasattr(a, name):
                base[name] = getattr(a, name)
        base.update(changes)
        return cls(**base)


def _frozen(obj):
    for f_ in dataclasses.fields(obj):
        value = getattr(obj, f_.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return obj


@dataclass(frozen=True)
class WakeState:
    """The free lattice after an accepted step (an immutable value).

    Attributes
    ----------
    t_s : float
        Time of the next solve [s].
    step : int
        Number of accepted steps.
    points_m : ndarray, shape (n_rows, n_edge + 1, 3)
        Shed wake points in the reference frame, youngest row first (row 0 of the wake, the
        separation edge itself, is taken from the bound lattice at each solve) [m].
    circulation : ndarray, shape (n_rows, n_edge)
        Circulation of the wake rings, youngest first [m^2/s].
    bound_circulation : ndarray, shape (n_span, n_chord)
        Ring circulations of the last accepted step (for dG/dt) [m^2/s].
    tail : bool
        True once the wake has been truncated: the last ring row then extends to infinity.
    bound_circulation_prev : ndarray, shape (n_span, n_chord), or None
        Ring circulations of the step before (for the second-order dG/dt); None before the
        second step [m^2/s].
    """

    t_s: float
    step: int
    points_m: np.ndarray
    circulation: np.ndarray
    bound_circulation: np.ndarray
    tail: bool = False
    bound_circulation_prev: np.ndarray | None = None

    @property
    def n_rows(self) -> int:
        """Number of shed wake rows."""
        return self.circulation.shape[0]

    @property
    def n_wake_rings(self) -> int:
        """Number of wake rings."""
        return self.circulation.size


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
        Aileron hinge moment, positive in the sense of positive beta (trailing edge down) [N m].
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


@dataclass(frozen=True)
class AeroSolution:
    """Bound circulation, wake attachment and loads at one instant.

    Attributes
    ----------
    t_s : float
        Time [s].
    bound_circulation : ndarray, shape (n_span, n_chord)
        Ring circulations G [m^2/s].
    geometry : BoundGeometry
        Bound lattice used.
    loads : SectionLoads or None
        None when solved with ``with_loads=False``.
    wake_points_m : ndarray, shape (n_rows + 1, n_edge + 1, 3)
        Wake grid including its first row (the separation edge) [m].
    wake_circulation : ndarray, shape (n_rows, n_edge)
        Wake ring circulations [m^2/s].
    wake_tail : bool
        Whether the wake's last row extends to infinity.
    steady : bool
        True for :meth:`UVLM.solve_steady`.
    """

    t_s: float
    bound_circulation: np.ndarray
    geometry: BoundGeometry
    loads: SectionLoads | None
    wake_points_m: np.ndarray
    wake_circulation: np.ndarray
    wake_tail: bool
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


def _separation_edges(planform: Planform, tip_shedding: bool) -> SeparationEdges:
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
def _log_correction(fractions: tuple) -> tuple[float, float]:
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


@functools.lru_cache(maxsize=32)
def _moment_calibration(fractions: tuple) -> np.ndarray | None:
    """Constants of the calibrated vorticity moments (2-D, unit chord), shape (2, 3).

    Row k - 1 holds ``c_k`` with ``M_k (calibrated) = M_k + c_k . (Gamma, M1, M2)``, the
    moments ``M_k = sum Gamma_j x_j^k`` of the lumped vortices about the leading edge. For
    each of three downwash shapes — uniform, linear ``x`` and the trailing-edge logarithm
    ``-ln(1 - x) / (2 pi)`` with the sheet's two-point correction (:func:`_log_correction`)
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
    d_last, d_second = _log_correction(tuple(float(v) for v in f))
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
class _MomentTerms:
    """Per-strip constants of the calibrated vorticity moments (undeformed planform).

    ``coeffs`` (2, 3): :func:`_moment_calibration`; ``chord_m`` (n_span,); ``vortex_x_m``
    (n_span, n_chord): the lumped vortices' distance behind the leading edge; ``shift_m``
    (n_span, n_chord): where each spanwise filament's quasi-steady force acts, ahead (< 0)
    or behind its mid-point along the chord, so that the strip's first moment is the
    calibrated one; ``first_x_m``, ``last_x_m`` (n_span,): where :meth:`UVLM.integrate_loads`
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


def _moment_terms(planform: Planform, options: AeroOptions) -> _MomentTerms | None:
    if options.vorticity_moments != "calibrated":
        return None
    coeffs = _moment_calibration(tuple(float(v) for v in planform.chord_fractions))
    if coeffs is None:
        return None
    chord = planform.chord_m(planform.strip_centres_m)
    ring = planform.ring_fractions()
    xi = ring[:-1]
    c1 = coeffs[0]
    return _MomentTerms(
        coeffs=coeffs,
        chord_m=chord,
        vortex_x_m=chord[:, None] * xi[None, :],
        shift_m=chord[:, None] * (c1[0] + c1[1] * xi + c1[2] * xi**2)[None, :],
        first_x_m=chord * planform.control_fractions()[0],  # where integrate_loads puts it
        last_x_m=chord * 0.5 * (ring[-2] + 1.0),
    )


def _near_wake_coefficients(planform: Planform, travel_m: float) -> np.ndarray:
    """Upward velocity at each control point per unit circulation of its strip's newest shed
    vortex (lift sense, +y), sheet minus point vortex, shape (n_span, n_chord) [1/m].

    The vorticity shed in the last step, ``Gamma0`` of strip j, is a uniform sheet over
    [0, h] behind the trailing edge (h = V dt, the travel in one step) instead of a point
    vortex at h / 2: at a control point s ahead of the trailing edge that adds
    ``(ln(1 + h / s) / h - 1 / (s + h / 2)) / (2 pi)`` per unit ``Gamma0`` (2-D, the strip's
    own chord), and ``d / h`` at the last two control points (:func:`_log_correction`, the
    sheet's strength at the trailing edge being ``Gamma0 / h``).
    """
    f = planform.chord_fractions
    xc = planform.control_fractions()
    chord = planform.chord_m(planform.strip_centres_m)
    s = chord[:, None] * (1.0 - xc[None, :])
    h = float(travel_m)
    coeff = (np.log1p(h / s) / h - 1.0 / (s + 0.5 * h)) / (2.0 * np.pi)
    d_last, d_second = _log_correction(tuple(float(v) for v in f))
    coeff[:, -1] += d_last / h
    if planform.n_chord > 1:
        coeff[:, -2] += d_second / h
    return coeff


def _bound_segments(rings: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shared segments of the ring lattice and their incidence on the rings.

    Returns
    -------
    starts, ends : ndarray, shape (n_seg, 3)
        Spanwise segments (n_span * (n_chord + 1), along +y) then chordwise segments
        ((n_span + 1) * n_chord, along +x).
    incidence : ndarray, shape (n_seg, n_ring)
        Segment circulation per unit ring circulation (+1, -1 or 0).
    """
    nsp1, ncp1, _ = rings.shape
    ns, nc = nsp1 - 1, ncp1 - 1
    span_s = rings[:-1, :, :].reshape(-1, 3)
    span_e = rings[1:, :, :].reshape(-1, 3)
    chord_s = rings[:, :-1, :].reshape(-1, 3)
    chord_e = rings[:, 1:, :].reshape(-1, 3)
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
    return (np.concatenate([span_s, chord_s]), np.concatenate([span_e, chord_e]), inc)


def wake_segments(
    points: np.ndarray,
    circulation: np.ndarray,
    tail: bool,
    tail_direction: np.ndarray,
    far_length_m: float,
) -> SegmentSoup:
    """Segments of a structured wake grid (row 0 = separation edge) with net circulations."""
    n_rows = circulation.shape[0]
    n_e = circulation.shape[1] if circulation.ndim == 2 else points.shape[1] - 1
    if n_rows == 0:
        return SegmentSoup(np.zeros((0, 3)), np.zeros((0, 3)))
    g = circulation
    # row segments r = 0..n_rows along the polyline: Gamma(r-1, k) - Gamma(r, k)
    gpad = np.zeros((n_rows + 2, n_e))
    gpad[1:-1] = g
    row_gam = gpad[:-1] - gpad[1:]  # (n_rows + 1, n_e)
    row_s = points[:, :-1]
    row_e = points[:, 1:]
    if tail:  # the last row continues to infinity: no closing segment
        row_gam, row_s, row_e = row_gam[:-1], row_s[:-1], row_e[:-1]
    # column segments: Gamma(r, k) - Gamma(r, k-1)
    cpad = np.zeros((n_rows, n_e + 2))
    cpad[:, 1:-1] = g
    col_gam = cpad[:, 1:] - cpad[:, :-1]  # (n_rows, n_e + 1)
    col_s = points[:-1]
    col_e = points[1:]
    starts = [row_s.reshape(-1, 3), col_s.reshape(-1, 3)]
    ends = [row_e.reshape(-1, 3), col_e.reshape(-1, 3)]
    gams = [row_gam.ravel(), col_gam.ravel()]
    grid_pts, grid_a, grid_b = points, col_gam, row_gam
    if tail:
        last = points[-1]
        starts.append(last)
        ends.append(last + far_length_m * tail_direction)
        gams.append(col_gam[-1])
        # the same segments as one grid: a far row closes the tail's columns, and the rows
        # without a closing segment (the last one and the far one) carry zero circulation
        grid_pts = np.concatenate([points, (last + far_length_m * tail_direction)[None]])
        grid_a = np.concatenate([col_gam, col_gam[-1:]])
        grid_b = np.concatenate([row_gam, np.zeros((2, n_e))])
    grid = VortexGrid(grid_pts, grid_a, grid_b)
    return LatticeSoup(np.concatenate(starts), np.concatenate(ends), np.concatenate(gams), (grid,))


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
        self.separation_edges = _separation_edges(planform, self.options.tip_shedding)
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
        self._incidence: np.ndarray | None = None
        #: Distance of the trailing edge's separation line behind the trailing edge [m];
        #: None: the thesis's quarter panel (see :data:`SHED_PLACEMENTS`).
        self.te_offset_m = (
            None if self.options.shed_placement == "thesis" else self.options.shed_fraction * travel
        )
        self._moment_terms = _moment_terms(planform, self.options)
        self._near_wake_coeff = (
            _near_wake_coefficients(planform, travel) if self.options.near_wake == "sheet" else None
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
        speed_m_s : float
            Freestream speed [m/s].
        alpha_rad : float
            Freestream angle to the undeformed wing [rad].
        gust : GustField, optional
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

    def rigid_kinematics(self) -> SurfaceKinematics:
        """Kinematics of the undeformed, motionless wing."""
        return surface_kinematics(self.planform)

    def initial_state(self) -> WakeState:
        """Impulsive start (2.6.7): no wake, zero bound circulation, t = 0."""
        pf = self.planform
        n_e = self.separation_edges.owner.size
        return _frozen(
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

    def _gust_velocity(self, points: np.ndarray, t_s: float) -> np.ndarray:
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
        starts, ends, inc = self._segments(geom)
        cps = geom.control_points_m.reshape(-1, 3)
        nrm = geom.normals.reshape(-1, 3)
        un = normal_influence(cps, nrm, SegmentSoup(starts, ends), **self.core_options())
        if name == "unsteady" and self.options.trailing_edge_downwash == "panel_average":
            # the trailing edge's separation segments (aft edges of the last rings) seen from
            # the last control points: averaged over the last panel like the wake
            pf = self.planform
            ns, nc = pf.n_span, pf.n_chord
            te_seg = np.arange(ns) * (nc + 1) + nc
            rows = np.arange(ns) * nc + nc - 1
            qp, qw = self.trailing_edge_quadrature(geom)
            sub = SegmentSoup(starts[te_seg], ends[te_seg])
            unq = normal_influence(
                qp.reshape(-1, 3),
                np.repeat(nrm[rows], qp.shape[1], axis=0),
                sub,
                **self.core_options(),
            ).reshape(ns, qp.shape[1], ns)
            un[np.ix_(rows, te_seg)] = np.einsum("jq,jqk->jk", qw, unq)
        if name == "unsteady" and self._near_wake_coeff is not None:
            # the last rings' aft edges (+y) are the bound part of the newest shed vortex
            ns, nc = self.planform.n_span, self.planform.n_chord
            te_seg = np.arange(ns) * (nc + 1) + nc
            un[np.arange(ns * nc), np.repeat(te_seg, nc)] += self._near_wake_coeff.ravel()
        a = un @ inc
        if wake_points is not None:  # steady: unit wake rings attached to the edge owners
            n_e = self.separation_edges.owner.size
            w0, w1 = wake_points[0], wake_points[1]
            s = np.concatenate([w0[1:], w0[:-1], w1[:-1], w1[1:]])
            e = np.concatenate([w0[:-1], w1[:-1], w1[1:], w0[1:]])
            uw = normal_influence(cps, nrm, SegmentSoup(s, e), **self.core_options())
            uw = uw.reshape(cps.shape[0], 4, n_e).sum(axis=1)
            np.add.at(a.T, self.separation_edges.owner, uw.T)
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
        nc = self.planform.n_chord
        e = self.separation_edges
        out = np.zeros((self.planform.n_span * nc, e.owner.size))
        for k in np.flatnonzero(e.kind == 1):
            j = e.owner[k] // nc
            sense = float(e.vertex_j[k + 1] - e.vertex_j[k])  # +1 along +y, -1 along -y
            out[j * nc : (j + 1) * nc, k] = sense * self._near_wake_coeff[j]
        out.flags.writeable = False
        self._near_wake_wake = out
        return out

    def trailing_edge_quadrature(self, geom: BoundGeometry) -> tuple[np.ndarray, np.ndarray]:
        """Points and weights of the last-panel average (``trailing_edge_downwash``).

        Along the mid-strip chord line of each strip's last panel, chord fraction
        ``x = 1 - dx u^2`` at Gauss-Legendre points u in (0, 1), weights proportional to the
        thin-aerofoil weight ``sqrt(x / (1 - x))`` (with dx/du, ``2 dx u du``) and normalised
        to 1: a uniform downwash keeps its value, so steady results are unchanged.

        Returns
        -------
        points_m : ndarray, shape (n_span, n_q, 3)
        weights : ndarray, shape (n_span, n_q)
        """
        pf = self.planform
        f = pf.chord_fractions
        u, wg = np.polynomial.legendre.leggauss(_TE_GAUSS_POINTS)
        u = 0.5 * (u + 1.0)
        wg = 0.5 * wg
        dx = f[-1] - f[-2]
        x = 1.0 - dx * u**2  # (n_q,)
        w = wg * np.sqrt(x)
        w = w / w.sum()
        r = geom.ring_vertices_m
        chord = pf.chord_m(pf.span_stations_m)  # (n_span + 1,)
        phi_a = f[-2] + 0.25 * dx
        if self.te_offset_m is None:
            phi_b = np.full(chord.shape, 1.0 + 0.25 * dx)
        else:
            phi_b = 1.0 + self.te_offset_m / chord
        t = (x[None, :] - phi_a) / (phi_b[:, None] - phi_a)  # (n_span + 1, n_q)
        a, b = r[:, -2], r[:, -1]
        line = a[:, None, :] + t[..., None] * (b - a)[:, None, :]
        points = 0.5 * (line[:-1] + line[1:])
        return points, np.broadcast_to(w, points.shape[:2]).copy()

    def _te_averaged_velocity(self, geom: BoundGeometry, soup: SegmentSoup) -> np.ndarray:
        """Velocity induced by ``soup`` averaged over each strip's last panel (n_span, 3)."""
        qp, qw = self.trailing_edge_quadrature(geom)
        v = induced_velocity(qp.reshape(-1, 3), soup, **self.core_options())
        return np.einsum("jq,jqk->jk", qw, v.reshape(qp.shape))

    def _segments(self, geom: BoundGeometry):
        if self._incidence is None:
            self._incidence = _bound_segments(geom.ring_vertices_m)[2]
        r = geom.ring_vertices_m
        starts = np.concatenate([r[:-1, :, :].reshape(-1, 3), r[:, :-1, :].reshape(-1, 3)])
        ends = np.concatenate([r[1:, :, :].reshape(-1, 3), r[:, 1:, :].reshape(-1, 3)])
        return starts, ends, self._incidence

    def bound_segment_soup(self, geom: BoundGeometry, g: np.ndarray) -> SegmentSoup:
        """Bound filaments on ``geom`` with net circulations for the ring values ``g``."""
        starts, ends, inc = self._segments(geom)
        gam = inc @ g.ravel()
        ns, nc = self.planform.n_span, self.planform.n_chord
        n_a = ns * (nc + 1)  # spanwise segments first, then chordwise (see _bound_segments)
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
            + self._gust_velocity(cps, 0.0)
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
        return _frozen(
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
            + self._gust_velocity(cps, t_s)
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
        return _frozen(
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
    def _first_row_circulation(self, wake_circ: np.ndarray) -> np.ndarray:
        n_e = self.separation_edges.owner.size
        return wake_circ[0] if wake_circ.shape[0] > 0 else np.zeros(n_e)

    def loads(
        self, geom, g, g_prev, wake_soup, wake_circ, t_s, steady, g_prev2=None
    ) -> SectionLoads:
        """Section loads from the bound circulation (thesis eqs. 2.36-2.40).

        Parameters
        ----------
        geom : BoundGeometry
        g, g_prev : ndarray, shape (n_span, n_chord)
            Bound ring circulation at this and the previous step [m^2/s].
        wake_soup : SegmentSoup
            Wake segments with their circulations (see :func:`wake_segments`).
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
        pf = self.planform
        ns, nc = pf.n_span, pf.n_chord
        rho = self.air_density_kg_m3
        core = self.core_options()
        bound_soup = self.bound_segment_soup(geom, g)
        soup = SegmentSoup.concatenate([bound_soup, wake_soup])
        cps = geom.control_points_m.reshape(-1, 3)
        nrm = geom.normals
        areas = geom.ring_areas_m2
        if steady:
            dgdt = np.zeros_like(g)
        elif g_prev2 is not None and self.options.circulation_rate == "bdf2":
            dgdt = (3.0 * g - 4.0 * g_prev + g_prev2) / (2.0 * self.dt_s)
        else:
            dgdt = (g - g_prev) / self.dt_s
        gw0 = self._first_row_circulation(wake_circ)
        e = self.separation_edges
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
        unsteady = rho * dgdt  # [Pa]
        if self.options.load_model == "thesis":
            v_cp = induced_velocity(cps, soup, **core).reshape(ns, nc, 3)
            onset_cp = (
                self.freestream_m_s
                + self._gust_velocity(cps, t_s).reshape(ns, nc, 3)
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
            points = geom.control_points_m
        else:
            forces, dp, filaments = self._filament_forces(geom, g, soup, t_s)
            # d(potential jump)/dt acts on the plate only: the last ring reaches behind the
            # trailing edge (a quarter panel in the thesis lattice: 3/4 of it on the plate),
            # so only its plate part counts; that part's centroid is half the plate part's
            # chord behind the ring's front edge (3/8 of the ring chord for the thesis).
            plate_areas = areas.copy()
            plate_areas[:, -1] *= geom.last_ring_plate_fraction
            unsteady_forces = (unsteady * plate_areas)[..., None] * nrm
            if self._moment_terms is not None and not steady:
                unsteady_forces = unsteady_forces + self._unsteady_moment_forces(dgdt, nrm)
            forces = forces + unsteady_forces
            dp = dp + unsteady
            points = filaments + (unsteady_forces,)
        return self.integrate_loads(geom, forces, dp, points)

    def _unsteady_moment_forces(self, dgdt: np.ndarray, nrm: np.ndarray) -> np.ndarray:
        """The calibrated moments' change of the unsteady load, two forces per strip [N].

        The dGamma/dt term's lift is ``rho (c dGamma/dt - dM1/dt)`` per span and its moment
        about the leading edge ``rho (c^2 dGamma/dt - dM2/dt) / 2`` (the ring quadrature is
        exactly this for the lumped vortices); the calibration changes M1 and M2 by
        ``c c1 . b`` and ``c^2 c2 . b`` with ``b = (Gamma, M1 / c, M2 / c^2)``. The change is
        a force and a moment per strip, carried by two forces along the panel normals at the
        first ring's centroid and the last ring's plate centroid; shape (n_span, n_chord, 3).
        """
        t = self._moment_terms
        xv, chord = t.vortex_x_m, t.chord_m
        gam = np.concatenate([dgdt[:, :1], np.diff(dgdt, axis=1)], axis=1)
        basis = np.stack(
            [gam.sum(axis=1), (gam * xv).sum(axis=1) / chord, (gam * xv**2).sum(axis=1) / chord**2],
            axis=1,
        )
        width = self.planform.strip_widths_m
        rho = self.air_density_kg_m3
        d_force = -rho * chord * (basis @ t.coeffs[0]) * width
        d_moment_le = -0.5 * rho * chord**2 * (basis @ t.coeffs[1]) * width
        f_last = (d_moment_le - d_force * t.first_x_m) / (t.last_x_m - t.first_x_m)
        out = np.zeros_like(nrm)
        out[:, 0] += (d_force - f_last)[:, None] * nrm[:, 0]
        out[:, -1] += f_last[:, None] * nrm[:, -1]
        return out

    def _filament_forces(self, geom, g, soup, t_s):
        """Kutta–Joukowski force on every bound filament (quasi-steady part of the load)."""
        pf = self.planform
        ns, nc = pf.n_span, pf.n_chord
        rho = self.air_density_kg_m3
        r = geom.ring_vertices_m
        rv = geom.ring_vertex_velocity_m_s
        # spanwise filaments of ring fronts (j, i), i < n_chord: net G(j,i) - G(j,i-1)
        gs = np.concatenate([g[:, :1], np.diff(g, axis=1)], axis=1)
        s_a, s_b = r[:-1, :-1], r[1:, :-1]
        s_vel = 0.5 * (rv[:-1, :-1] + rv[1:, :-1])
        # chordwise filaments on lines j = 0..n_span: net G(j-1,i) - G(j,i) (+x)
        gc = np.zeros((ns + 1, nc))
        gc[1:-1] = g[:-1] - g[1:]
        tip_free = self.options.tip_shedding
        gc[-1] = 0.0 if tip_free else g[-1]
        gc[0] = 0.0 if (pf.symmetric or tip_free) else -g[0]
        c_a, c_b = r[:, :-1], r[:, 1:]
        c_vel = 0.5 * (rv[:, :-1] + rv[:, 1:])
        mids = np.concatenate([0.5 * (s_a + s_b).reshape(-1, 3), 0.5 * (c_a + c_b).reshape(-1, 3)])
        vel = np.concatenate([s_vel.reshape(-1, 3), c_vel.reshape(-1, 3)])
        v_ind = induced_velocity(mids, soup, **self.core_options())
        onset = self.freestream_m_s + self._gust_velocity(mids, t_s) + v_ind - vel
        lvec = np.concatenate([(s_b - s_a).reshape(-1, 3), (c_b - c_a).reshape(-1, 3)])
        gam = np.concatenate([gs.ravel(), gc.ravel()])
        f = rho * gam[:, None] * np.cross(onset, lvec)
        n_s = ns * nc
        f_span = f[:n_s].reshape(ns, nc, 3)
        f_chord = f[n_s:].reshape(ns + 1, nc, 3)
        forces = f_span + 0.5 * (f_chord[:-1] + f_chord[1:])
        dp = np.einsum("ijk,ijk->ij", forces, geom.normals) / geom.ring_areas_m2
        return forces, dp, (0.5 * (s_a + s_b), f_span, 0.5 * (c_a + c_b), f_chord)

    def integrate_loads(self, geom, forces, dp, points) -> SectionLoads:
        """Strip loads, moments about the elastic axis and hinge, and coefficients.

        ``forces`` (n_span, n_chord, 3) [N] and ``dp`` (n_span, n_chord) [Pa] per ring;
        ``points`` is either the (n_span, n_chord, 3) points of application [m] or the
        filament tuple ``(span mid-points, span forces, chord mid-points, chord forces,
        unsteady ring forces)`` of the filament load model.
        """
        pf = self.planform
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

            if self._moment_terms is not None:
                # calibrated first moment: each spanwise filament's force moved along the chord
                ahead = np.concatenate([s_mid[:, 1:], back[:, None]], axis=1) - s_mid
                ahead /= np.linalg.norm(ahead, axis=2, keepdims=True)
                s_mid = s_mid + self._moment_terms.shift_m[..., None] * ahead

            def moments(ref):
                m = np.cross(s_mid - ref, f_span) + np.cross(cpp - ref, unst)
                m = m + 0.5 * (
                    np.cross(c_mid[:-1] - ref, f_chord[:-1])
                    + np.cross(c_mid[1:] - ref, f_chord[1:])
                )
                return np.einsum("ijk,k->ij", m, axis)

            m_ea = moments(ea).sum(axis=1)
            m_h_panels = moments(hinge)
        hr = pf.hinge_row
        hinge_moment = (
            float(m_h_panels[pf.aileron_strips, hr:].sum()) if pf.aileron_enabled else 0.0
        )
        f_strip = forces.sum(axis=1)  # (n_span, 3) reference frame
        f_body = f_strip @ geom.rotation.T
        lift = f_strip @ self.lift_direction
        total_ref = f_strip.sum(axis=0)
        q = 0.5 * self.air_density_kg_m3 * self.speed_m_s**2
        area = pf.area_m2
        lift_total = float(lift.sum())
        m_total = float(m_ea.sum())
        return _frozen(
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
            )
        )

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
            if (
                far_field is None
                or far_field.opening_angle == 0.0
                or state.circulation.size < far_field.min_rings
            ):
                wake_soup = wake_segments(
                    pts, state.circulation, state.tail, self.freestream_direction, self.far_length_m
                )
                soup = SegmentSoup.concatenate([bound_soup, wake_soup])
                v_ind = induced_velocity(free, soup, **self.core_options())
            else:
                v_wake, _ = wake_velocity(
                    free, pts, state.circulation, far_field, **self.core_options(),
                    tail=state.tail, tail_direction=self.freestream_direction,
                    far_length_m=self.far_length_m,
                )  # fmt: skip
                v_ind = induced_velocity(free, bound_soup, **self.core_options()) + v_wake
            vel[:n_free] += v_ind.reshape(n_free, -1, 3)
            vel += self._gust_velocity(pts, t)
        new_pts = pts + vel * self.dt_s
        shed = solution.bound_circulation.ravel()[self.separation_edges.owner]
        new_circ = np.concatenate([shed[None, :], state.circulation], axis=0)
        tail = state.tail
        if new_circ.shape[0] > self.max_wake_rows:
            new_pts = new_pts[: self.max_wake_rows]
            new_circ = new_circ[: self.max_wake_rows]
            tail = True
        return _frozen(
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
