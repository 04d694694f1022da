"""Typed, validated description of a wing case (SI units).

Every model is a frozen pydantic v2 model with ``extra="forbid"``: unknown keys, wrong types,
non-finite numbers and out-of-range values are rejected once, on entry. The sections and keys
are those of ``docs/architecture.md``; ``docs/case-file.md`` documents each key (unit, default,
allowed range).

A spanwise section property is either a number (uniform along the span) or a
:class:`SpanTable` ``{span_frac = [...], value = [...]}`` interpolated linearly in the
span fraction ``y / L``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

__all__ = [
    "SECTION_PROPERTY_NAMES",
    "POSITIVE_SECTION_PROPERTIES",
    "SpanTable",
    "TaperedSemispan",
    "Geometry",
    "Aileron",
    "ControlSurface",
    "Sections",
    "Flight",
    "StructureSettings",
    "Discretisation",
    "AeroSettings",
    "WingCase",
]

_MODEL_CONFIG = ConfigDict(frozen=True, extra="forbid", validate_default=True)

# Strict scalars: no silent string -> number or bool -> number coercion; NaN/inf rejected.
FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0)]
Fraction01 = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=1.0)]
OpenFraction = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, lt=1.0)]
StrictBool = Annotated[bool, Field(strict=True)]


def _count(upper: int) -> Any:
    """A strict positive integer with an upper bound (catches typos that would exhaust memory)."""
    return Annotated[int, Field(strict=True, ge=1, le=upper)]


def _custom(message: str) -> PydanticCustomError:
    return PydanticCustomError("aeroservo", message)


class SpanTable(BaseModel):
    """A spanwise property tabulated against the span fraction and interpolated linearly.

    Attributes
    ----------
    span_frac : tuple of float, shape (n_points,)
        Span fractions ``y / L``, strictly increasing from exactly 0 to exactly 1.
    value : tuple of float, shape (n_points,)
        Property values at those fractions, in the unit of the property they describe.
    """

    model_config = _MODEL_CONFIG

    span_frac: tuple[FiniteFloat, ...]
    value: tuple[FiniteFloat, ...]

    @field_validator("span_frac")
    @classmethod
    def _check_span_frac(cls, span_frac: tuple[float, ...]) -> tuple[float, ...]:
        if len(span_frac) < 2:
            raise _custom("needs at least two points (from 0 to 1)")
        if span_frac[0] != 0.0 or span_frac[-1] != 1.0:
            raise _custom("must start at 0 and end at 1")
        if any(b <= a for a, b in zip(span_frac[:-1], span_frac[1:], strict=True)):
            raise _custom("must be strictly increasing")
        return span_frac

    @field_validator("value")
    @classmethod
    def _check_value_length(
        cls, value: tuple[float, ...], info: ValidationInfo
    ) -> tuple[float, ...]:
        span_frac = info.data.get("span_frac")
        if span_frac is not None and len(value) != len(span_frac):
            raise _custom(f"needs {len(span_frac)} entries, one per span_frac, got {len(value)}")
        return value

    def evaluate(self, span_frac: np.ndarray | float) -> np.ndarray:
        """Linear interpolation at span fractions (held constant outside [0, 1]).

        Parameters
        ----------
        span_frac : array_like, shape (n,)
            Span fractions ``y / L`` [-].

        Returns
        -------
        ndarray, shape (n,)
            Interpolated values, in the unit of the property.
        """
        return np.interp(np.asarray(span_frac, dtype=float), self.span_frac, self.value)


SectionValue = float | SpanTable

SECTION_PROPERTY_NAMES: tuple[str, ...] = (
    "mass_per_length_kg_m",
    "inertia_per_length_kg_m",
    "cg_offset_m",
    "bending_stiffness_N_m2",
    "torsion_stiffness_N_m2",
)
POSITIVE_SECTION_PROPERTIES: frozenset[str] = frozenset(SECTION_PROPERTY_NAMES) - {"cg_offset_m"}


class TaperedSemispan:
    """Shape of a linearly tapered semi-span whose elastic axis is straight along +y.

    The one home of these formulas, for any class with ``semispan_m``, ``root_chord_m``,
    ``tip_chord_m`` [m] and ``elastic_axis_chord_frac`` [-] (:class:`Geometry`, the UVLM's
    :class:`~aeroservo.aero.lattice.Planform`). The elastic axis is the line ``x =
    elastic_axis_chord_frac * root_chord_m``; with taper the leading edge is placed so that the
    elastic axis stays at the same chord fraction at every station (``docs/conventions.md``).
    """

    #: The attributes the formulas read.
    SHAPE_FIELDS = ("semispan_m", "root_chord_m", "tip_chord_m", "elastic_axis_chord_frac")

    @property
    def elastic_axis_x_m(self) -> float:
        """Chordwise position of the (straight) elastic axis in body axes [m]."""
        return self.elastic_axis_chord_frac * self.root_chord_m

    @property
    def area_m2(self) -> float:
        """Planform area ``(root + tip chord) / 2 * semispan_m`` of the modelled wing [m^2]."""
        return 0.5 * (self.root_chord_m + self.tip_chord_m) * self.semispan_m

    @property
    def mean_chord_m(self) -> float:
        """Mean geometric chord [m]."""
        return 0.5 * (self.root_chord_m + self.tip_chord_m)

    @property
    def semispan_aspect_ratio(self) -> float:
        """Semi-span over mean chord (the thesis's "aspect ratio 10") [-]."""
        return self.semispan_m / self.mean_chord_m

    @property
    def taper_ratio(self) -> float:
        """Tip chord over root chord [-]."""
        return self.tip_chord_m / self.root_chord_m

    def chord_m(self, y_m: np.ndarray | float) -> np.ndarray:
        """Local chord at span stations.

        Parameters
        ----------
        y_m : array_like, shape (n,)
            Span stations, 0 at the root [m].

        Returns
        -------
        ndarray, shape (n,)
            Chord, linear between root and tip [m].
        """
        xi = np.asarray(y_m, dtype=float) / self.semispan_m
        return self.root_chord_m + (self.tip_chord_m - self.root_chord_m) * xi

    def leading_edge_x_m(self, y_m: np.ndarray | float) -> np.ndarray:
        """Leading-edge position (body x, aft positive) at span stations [m]."""
        return self.elastic_axis_chord_frac * (self.root_chord_m - self.chord_m(y_m))

    def trailing_edge_x_m(self, y_m: np.ndarray | float) -> np.ndarray:
        """Trailing-edge position (body x, aft positive) at span stations [m]."""
        return self.leading_edge_x_m(y_m) + self.chord_m(y_m)


class Geometry(TaperedSemispan, BaseModel):
    """Planform of the semi-span wing (straight elastic axis along +y, linear taper).

    Its shape (chords, edges, elastic axis, area) is :class:`TaperedSemispan`'s.
    """

    model_config = _MODEL_CONFIG

    semispan_m: PositiveFloat
    root_chord_m: PositiveFloat
    tip_chord_m: PositiveFloat
    elastic_axis_chord_frac: OpenFraction
    root: Literal["symmetry", "isolated"] = "symmetry"

    @model_validator(mode="before")
    @classmethod
    def _default_tip_chord(cls, data: Any) -> Any:
        # A rectangular wing needs only the root chord; the tip chord then equals it.
        if isinstance(data, dict) and "tip_chord_m" not in data and "root_chord_m" in data:
            data = {**data, "tip_chord_m": data["root_chord_m"]}
        return data


class _TrailingEdgeSurface(BaseModel):
    """What every trailing-edge surface derives from its chord fraction and limits."""

    #: How the errors name the inboard edge.
    start_key: ClassVar[str] = "span_start_frac"

    @field_validator("span_end_frac", check_fields=False)
    @classmethod
    def _end_after_start(cls, end: float, info: ValidationInfo) -> float:
        start = info.data.get("span_start_frac")
        if start is not None and not end > start:
            raise _custom(f"must be greater than {cls.start_key} = {start!r} (and <= 1)")
        return end

    @property
    def hinge_chord_frac(self) -> float:
        """Hinge line position as a fraction of the local chord from the leading edge [-]."""
        return 1.0 - self.chord_frac

    @property
    def max_deflection_rad(self) -> float:
        """Deflection limit [rad]."""
        return math.radians(self.max_deflection_deg)

    @property
    def max_rate_rad_s(self) -> float:
        """Deflection-rate limit [rad/s]."""
        return math.radians(self.max_rate_deg_s)


class Aileron(_TrailingEdgeSurface):
    """Trailing-edge control surface (deflection positive trailing-edge down)."""

    model_config = _MODEL_CONFIG
    start_key: ClassVar[str] = "aileron.span_start_frac"

    enabled: StrictBool = True
    span_start_frac: Fraction01 = 0.75
    span_end_frac: Fraction01 = 1.0
    chord_frac: OpenFraction = 0.25
    max_deflection_deg: Annotated[
        float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=90.0)
    ] = 15.0
    max_rate_deg_s: PositiveFloat = 200.0


class ControlSurface(_TrailingEdgeSurface):
    """One trailing-edge control surface of a ``[[control_surfaces]]`` list.

    Deflection positive trailing-edge down. The actuator fields give the surface's own
    actuator model (``aeroservo.controllers.Actuator``): ideal when both the time constant
    and the natural frequency are 0, a first-order lag with a time constant, a second-order
    actuator with a natural frequency.
    """

    model_config = _MODEL_CONFIG

    name: Annotated[str, Field(strict=True, pattern=r"^[A-Za-z][A-Za-z0-9_]{0,31}$")]
    span_start_frac: Fraction01
    span_end_frac: Fraction01
    chord_frac: OpenFraction = 0.25
    max_deflection_deg: Annotated[
        float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=90.0)
    ] = 15.0
    max_rate_deg_s: PositiveFloat = 200.0
    actuator_time_constant_s: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0)] = (
        0.0
    )
    actuator_natural_frequency_rad_s: Annotated[
        float, Field(strict=True, allow_inf_nan=False, ge=0.0)
    ] = 0.0
    actuator_damping_ratio: PositiveFloat = 0.7

    @model_validator(mode="after")
    def _one_actuator_order(self) -> ControlSurface:
        if self.actuator_time_constant_s > 0.0 and self.actuator_natural_frequency_rad_s > 0.0:
            raise _custom(
                f"control surface {self.name!r}: actuator_time_constant_s and "
                "actuator_natural_frequency_rad_s are both > 0; give one (first or second order)"
            )
        return self


def _check_surface_layout(surfaces: tuple[ControlSurface, ...]) -> None:
    """Distinct names, no spanwise overlap; surfaces sharing an edge share a hinge line."""
    names = [s.name for s in surfaces]
    for name in names:
        if names.count(name) > 1:
            raise _custom(f"name {name!r} is used twice; names must be unique")
    ordered = sorted(surfaces, key=lambda s: s.span_start_frac)
    for a, b in zip(ordered[:-1], ordered[1:], strict=True):
        if b.span_start_frac < a.span_end_frac:
            raise _custom(
                f"{b.name!r} (span_start_frac = {b.span_start_frac!r}) overlaps "
                f"{a.name!r} (span_end_frac = {a.span_end_frac!r}); allowed: no overlap"
            )
        if b.span_start_frac == a.span_end_frac and b.chord_frac != a.chord_frac:
            raise _custom(
                f"{a.name!r} and {b.name!r} share the span edge "
                f"{a.span_end_frac!r} with chord_frac {a.chord_frac!r} and {b.chord_frac!r}; "
                "surfaces that touch must share chord_frac (leave a gap otherwise)"
            )


class Sections(BaseModel):
    """Spanwise structural section properties (each a number or a :class:`SpanTable`).

    Attributes
    ----------
    mass_per_length_kg_m : float or SpanTable
        Mass per unit span [kg/m].
    inertia_per_length_kg_m : float or SpanTable
        Mass moment of inertia per unit span about the elastic axis [kg m^2/m = kg m].
    cg_offset_m : float or SpanTable
        Distance of the section centre of gravity aft of the elastic axis [m].
    bending_stiffness_N_m2 : float or SpanTable
        Bending stiffness EI [N m^2].
    torsion_stiffness_N_m2 : float or SpanTable
        Torsional stiffness GJ [N m^2].
    """

    model_config = _MODEL_CONFIG

    mass_per_length_kg_m: SectionValue
    inertia_per_length_kg_m: SectionValue
    cg_offset_m: SectionValue = 0.0
    bending_stiffness_N_m2: SectionValue
    torsion_stiffness_N_m2: SectionValue

    @field_validator(*SECTION_PROPERTY_NAMES, mode="before")
    @classmethod
    def _number_or_table(cls, value: Any, info: ValidationInfo) -> Any:
        positive = info.field_name in POSITIVE_SECTION_PROPERTIES
        allowed = "a finite number > 0" if positive else "a finite number"
        if isinstance(value, SpanTable | dict):
            table = value if isinstance(value, SpanTable) else SpanTable.model_validate(value)
            if positive and min(table.value) <= 0.0:
                raise _custom(f"table values must all be > 0 (got min {min(table.value)!r})")
            return table
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _custom(f"expected {allowed} or a table {{span_frac = [...], value = [...]}}")
        if not math.isfinite(value):
            raise _custom(f"must be {allowed} (NaN and inf are not allowed)")
        if positive and value <= 0.0:
            raise _custom(f"must be {allowed}")
        return float(value)

    @field_validator("cg_offset_m", mode="after")
    @classmethod
    def _inertia_about_cg_not_negative(cls, cg: SectionValue, info: ValidationInfo) -> Any:
        # I_ea = I_cg + m d^2 with I_cg >= 0: an inertia about the elastic axis below m d^2
        # is no physical section (the section mass matrix [[m, -m d], [-m d, I_ea]] would be
        # indefinite and the modes undefined). Checked where the tables interpolate linearly.
        mass, inertia = (
            info.data.get("mass_per_length_kg_m"),
            info.data.get("inertia_per_length_kg_m"),
        )
        if mass is None or inertia is None:
            return cg
        frac = {0.0, 1.0}
        for value in (mass, inertia, cg):
            if isinstance(value, SpanTable):
                frac.update(value.span_frac)
        knots = np.array(sorted(frac))
        x = np.union1d(knots, np.linspace(0.0, 1.0, 201))

        def at(value: SectionValue) -> np.ndarray:
            return value.evaluate(x) if isinstance(value, SpanTable) else np.full(x.shape, value)

        m, i_ea, d = at(mass), at(inertia), at(cg)
        deficit = m * d**2 - i_ea
        k = int(np.argmax(deficit))
        if deficit[k] > 1e-12 * max(float(i_ea[k]), 1e-300):
            limit = math.sqrt(i_ea[k] / m[k])
            raise _custom(
                f"the inertia about the CG would be negative at span fraction {x[k]:.3g}: "
                f"inertia_per_length_kg_m {i_ea[k]:.6g} < mass_per_length_kg_m x cg_offset_m^2 "
                f"= {m[k] * d[k] ** 2:.6g} kg m; raise sections.inertia_per_length_kg_m to at "
                f"least {m[k] * d[k] ** 2:.6g} or keep |cg_offset_m| <= {limit:.6g} m there"
            )
        return cg

    @property
    def is_uniform(self) -> bool:
        """True when every property is a single number."""
        return all(not isinstance(getattr(self, n), SpanTable) for n in SECTION_PROPERTY_NAMES)

    @property
    def breakpoints(self) -> np.ndarray:
        """Sorted union of the span fractions of all tables, with 0 and 1, shape (n,) [-]."""
        points = {0.0, 1.0}
        for name in SECTION_PROPERTY_NAMES:
            value = getattr(self, name)
            if isinstance(value, SpanTable):
                points.update(value.span_frac)
        return np.array(sorted(points))

    def evaluate(self, name: str, span_frac: np.ndarray | float) -> np.ndarray:
        """Evaluate a section property at span fractions.

        Parameters
        ----------
        name : str
            One of :data:`SECTION_PROPERTY_NAMES`.
        span_frac : array_like, shape (n,)
            Span fractions ``y / L`` [-].

        Returns
        -------
        ndarray, shape (n,)
            Property values in the property's unit.
        """
        from aeroservo.errors import CaseError

        if name not in SECTION_PROPERTY_NAMES:
            raise CaseError(
                f"section property {name!r} is unknown; choose from {list(SECTION_PROPERTY_NAMES)}"
            )
        value = getattr(self, name)
        frac = np.asarray(span_frac, dtype=float)
        if isinstance(value, SpanTable):
            return value.evaluate(frac)
        return np.full(frac.shape, value)


class Flight(BaseModel):
    """Atmosphere and gravity."""

    model_config = _MODEL_CONFIG

    air_density_kg_m3: PositiveFloat = 1.225
    gravity: StrictBool = True
    gravity_m_s2: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0)] = 9.80665
    #: the wing's lift requirement [N] (e.g. the weight it carries): the design chain trims
    #: every speed to it unless the design spec says otherwise; absent: a fixed root angle
    trim_lift_N: PositiveFloat | None = None

    @property
    def effective_gravity_m_s2(self) -> float:
        """Gravitational acceleration applied to the structure (0 when gravity is off) [m/s^2]."""
        return self.gravity_m_s2 if self.gravity else 0.0


class StructureSettings(BaseModel):
    """Structural model: modal basis size, curvature model, FE mesh, damping."""

    model_config = _MODEL_CONFIG

    n_bending_modes: _count(20) = 4
    n_torsion_modes: _count(20) = 3
    curvature: Literal["linear", "nonlinear"] = "linear"
    n_elements: _count(2000) = 40
    damping_ratio: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, lt=1.0)] = 0.0


class Discretisation(BaseModel):
    """Vortex-lattice and time-step resolution."""

    model_config = _MODEL_CONFIG

    n_chord: _count(100) = 4
    n_span: _count(1000) = 16
    chord_spacing: Literal["uniform", "cosine"] = "uniform"
    wake_length_chords: Annotated[
        float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=1000.0)
    ] = 12.0
    #: Aerodynamic resolution: at most this many bound-panel chords of travel per step.
    time_step_panel_chords: Annotated[
        float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=100.0)
    ] = 1.0
    #: "auto": the largest step within both the aerodynamic resolution above and the Hamming
    #: stability limit of the highest retained mode (with margin); "panel_chords": exactly
    #: time_step_panel_chords of travel (the thesis; a step Hamming cannot march is refused).
    time_step_rule: Literal["auto", "panel_chords"] = "auto"
    #: Explicit time step [s]; overrides the rule when given.
    time_step_s: (
        Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=10.0)] | None
    ) = None


class AeroSettings(BaseModel):
    """Unsteady vortex-lattice options."""

    model_config = _MODEL_CONFIG

    free_wake: StrictBool = True
    tip_shedding: StrictBool = True
    core_model: Literal["cutoff", "smooth"] = "cutoff"
    core_radius_m: PositiveFloat = 1.0e-3
    #: Wake rows younger than this many root chords of travel are free; older rows move with
    #: the freestream (their influence stays exact). Absent (None): the whole wake is free.
    free_wake_length_chords: (
        Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=1000.0)] | None
    ) = None
    #: Newest shed vortex: "step_fraction" at shed_fraction x V dt behind the trailing edge,
    #: "thesis" a quarter of the last panel behind it (docs/aerodynamics.md; the two are the
    #: same lattice for uniform panels at one panel chord per step, as the thesis runs).
    shed_placement: Literal["step_fraction", "thesis"] = "step_fraction"
    #: Absent: 0.5 with the sheet near wake (its centroid), 0.25 with the point one.
    shed_fraction: (
        Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0.0, le=1.0)] | None
    ) = None
    #: dGamma/dt in the unsteady Bernoulli term: first-order "backward" (thesis eq. 2.35) or
    #: second-order "bdf2". Absent: "bdf2", unless shed_placement = "thesis" (then "backward").
    circulation_rate: Literal["backward", "bdf2"] | None = None
    #: Wake downwash at the last control points: "point" (thesis) or "panel_average".
    trailing_edge_downwash: Literal["point", "panel_average"] = "point"
    #: The vorticity shed in the last step: "sheet" over the step's travel with the trailing
    #: edge's logarithmic downwash corrected, or "point" (the thesis). Absent: "sheet", unless
    #: shed_placement = "thesis", a shed_fraction or panel_average asks for a point scheme.
    near_wake: Literal["sheet", "point"] | None = None
    #: The bound vorticity's first and second moments in the loads: "calibrated" (exact in 2-D
    #: for uniform, linear and trailing-edge-logarithm downwash) or "lattice" (the lumped
    #: vortices' own, the thesis). Absent: "calibrated" with the sheet near wake, else "lattice".
    vorticity_moments: Literal["calibrated", "lattice"] | None = None
    #: The wake's velocity on itself (the free wake's convection, in the march and the linear
    #: model's developed wake): "auto" the treecode of aeroservo.aero.wake_far_field at its
    #: AUTO_OPENING_ANGLE for wakes of at least AUTO_MIN_WAKE_RINGS rings, else exact; 0
    #: (or None) the exact kernel; a number in (0, 0.7] the treecode at that opening angle.
    wake_far_field_opening_angle: float | Literal["auto"] | None = "auto"
    #: With the treecode, a step whose wake holds fewer rings uses the exact kernel (512:
    #: aeroservo.aero.wake_far_field.FarField's default, below which the tree does not pay).
    wake_far_field_min_rings: _count(10**9) = 512

    @field_validator("wake_far_field_opening_angle", mode="before")
    @classmethod
    def _auto_or_angle(cls, value: Any) -> Any:
        if value is None or (isinstance(value, str) and value == "auto"):
            return value
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (math.isfinite(value) and 0.0 <= value <= 0.7)
        ):
            raise _custom("must be 'auto', 0 (exact kernel) or a number in (0, 0.7]")
        return float(value)


class WingCase(BaseModel):
    """A validated wing case (SI units); build it with :func:`~aeroservo.config.load_case`."""

    model_config = _MODEL_CONFIG

    name: Annotated[str, Field(strict=True, min_length=1)] = "case"
    geometry: Geometry
    aileron: Aileron = Aileron()
    #: Trailing-edge control surfaces; when given, ``[aileron]`` must be absent or disabled.
    control_surfaces: tuple[ControlSurface, ...] = ()
    sections: Sections
    flight: Flight = Flight()
    structure: StructureSettings = StructureSettings()
    discretisation: Discretisation = Discretisation()
    aero: AeroSettings = AeroSettings()

    @model_validator(mode="before")
    @classmethod
    def _surfaces_or_aileron(cls, data: Any) -> Any:
        # [[control_surfaces]] replaces [aileron]: an absent [aileron] is then disabled.
        if isinstance(data, dict) and data.get("control_surfaces") and "aileron" not in data:
            data = {**data, "aileron": {"enabled": False}}
        return data

    @model_validator(mode="after")
    def _check_surfaces(self) -> WingCase:
        if self.control_surfaces:
            if self.aileron.enabled:
                raise _custom(
                    "aileron.enabled = true with [[control_surfaces]] given; allowed: one of "
                    "them (list the aileron as a control surface)"
                )
        return self

    @field_validator("control_surfaces")
    @classmethod
    def _surface_layout(cls, surfaces: tuple[ControlSurface, ...]) -> tuple:
        _check_surface_layout(surfaces)
        return surfaces

    @property
    def surfaces(self) -> tuple[ControlSurface, ...]:
        """The control surfaces: ``control_surfaces``, or ``[aileron]`` as one named "aileron"."""
        if self.control_surfaces:
            return self.control_surfaces
        if not self.aileron.enabled:
            return ()
        a = self.aileron
        return (
            ControlSurface(
                name="aileron",
                span_start_frac=a.span_start_frac,
                span_end_frac=a.span_end_frac,
                chord_frac=a.chord_frac,
                max_deflection_deg=a.max_deflection_deg,
                max_rate_deg_s=a.max_rate_deg_s,
            ),
        )

    @property
    def surface_names(self) -> tuple[str, ...]:
        """Names of :attr:`surfaces`, in case-file order."""
        return tuple(s.name for s in self.surfaces)

    @property
    def semispan_m(self) -> float:
        """Semi-span L [m]."""
        return self.geometry.semispan_m

    def span_frac(self, y_m: np.ndarray | float) -> np.ndarray:
        """Span fraction ``y / L`` of span stations [-]."""
        return np.asarray(y_m, dtype=float) / self.geometry.semispan_m

    def section_property(self, name: str, y_m: np.ndarray | float) -> np.ndarray:
        """Evaluate a section property (:meth:`Sections.evaluate`) at span stations ``y_m`` [m]."""
        return self.sections.evaluate(name, self.span_frac(y_m))

    @property
    def aileron_span_m(self) -> tuple[float, float]:
        """Span stations of the aileron's inboard and outboard edges [m]."""
        L = self.geometry.semispan_m
        return (self.aileron.span_start_frac * L, self.aileron.span_end_frac * L)

    def hinge_x_m(self, y_m: np.ndarray | float) -> np.ndarray:
        """Chordwise position of the aileron hinge line (body x, aft positive) [m]."""
        chord = self.geometry.chord_m(y_m)
        return self.geometry.leading_edge_x_m(y_m) + self.aileron.hinge_chord_frac * chord
