"""Options of the unsteady vortex-lattice method (:class:`AeroOptions`) and the model choices.

The model choices (:data:`LOAD_MODELS`, :data:`SHED_PLACEMENTS`, :data:`CIRCULATION_RATES`,
:data:`TRAILING_EDGE_DOWNWASH`, :data:`NEAR_WAKE_MODELS`, :data:`VORTICITY_MOMENTS`) are the
values the options accept; :class:`aeroservo.aero.uvlm.UVLM` applies them. SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aeroservo.aero.biot_savart import CORE_MODELS
from aeroservo.aero.wake_far_field import FarField, FarFieldError
from aeroservo.errors import CaseError

__all__ = [
    "CIRCULATION_RATES",
    "LOAD_MODELS",
    "NEAR_WAKE_MODELS",
    "SHED_PLACEMENTS",
    "TRAILING_EDGE_DOWNWASH",
    "VORTICITY_MOMENTS",
    "AeroOptions",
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


@dataclass(frozen=True)
class AeroOptions:
    """UVLM options (frozen, validated)."""

    #: Convect wake points with the local velocity (True, thesis) or with the freestream
    #: only (a prescribed, frozen wake).
    free_wake: bool = True
    #: Shed from the tip edge(s) as well as the trailing edge (thesis 2.6.7).
    tip_shedding: bool = True
    #: Filament core treatment, ``"cutoff"`` or ``"smooth"`` (see
    #: :mod:`aeroservo.aero.biot_savart`).
    core_model: str = "cutoff"
    #: Cut-off distance h0 (thesis eq. 2.5) or smooth-core radius [m].
    core_radius_m: float = 1.0e-3
    #: The wake is truncated beyond this many root chords of rows (the last ring row then
    #: continues to infinity along the freestream, so no spurious starting vortex remains).
    wake_length_chords: float = 12.0
    #: Only wake rows younger than this many root chords of travel are convected with the
    #: induced velocity; older rows move with the freestream (their influence is still
    #: computed exactly). ``inf`` (default) gives the full free wake.
    free_wake_length_chords: float = math.inf
    #: One of :data:`LOAD_MODELS` (``"filament"`` or ``"thesis"``).
    load_model: str = "filament"
    #: One of :data:`SHED_PLACEMENTS` (``"step_fraction"`` or ``"thesis"``).
    shed_placement: str = "step_fraction"
    #: Fraction of the step's travel V dt behind the trailing edge at which the newest shed
    #: vortex lies with ``shed_placement = "step_fraction"``, in (0, 1]; None: 0.5 with the
    #: sheet near wake (its centroid, the only value allowed there), else 0.25.
    shed_fraction: float | None = None
    #: One of :data:`CIRCULATION_RATES` (``"backward"``, ``"bdf2"``). None: ``"bdf2"``, unless
    #: ``shed_placement = "thesis"`` (the thesis lattice keeps its first-order rate, eq. 2.35).
    circulation_rate: str | None = None
    #: One of :data:`TRAILING_EDGE_DOWNWASH` (``"point"`` or ``"panel_average"``).
    trailing_edge_downwash: str = "point"
    #: One of :data:`NEAR_WAKE_MODELS` (``"sheet"``, ``"point"``). None: ``"sheet"``, unless the
    #: options ask for a point-vortex scheme (``shed_placement = "thesis"``, a ``shed_fraction`` or
    #: ``trailing_edge_downwash = "panel_average"``), which then get ``"point"``.
    near_wake: str | None = None
    #: One of :data:`VORTICITY_MOMENTS` (``"calibrated"``, ``"lattice"``). None: ``"calibrated"``
    #: with the sheet near wake and the filament load model, else ``"lattice"``. Lattices of fewer
    #: than 3 chordwise panels keep the lattice's moments (the three-shape calibration needs three
    #: vortices).
    vorticity_moments: str | None = None
    #: The wake's velocity on itself in :meth:`UVLM.advance`: None (default) or 0 the exact
    #: kernel; a number in (0, 0.7] the treecode of :mod:`aeroservo.aero.wake_far_field` at
    #: that opening angle; ``"auto"`` the treecode only for large wakes
    #: (:func:`~aeroservo.aero.wake_far_field.far_field_for_wake`). The case's default is
    #: ``"auto"`` (``aero.wake_far_field_opening_angle``).
    wake_far_field_opening_angle: float | str | None = None
    #: With the treecode, a step whose wake holds fewer rings uses the exact kernel.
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
