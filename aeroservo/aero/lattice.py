"""Planform, surface kinematics and the bound vortex lattice (thesis 2.6.1, 2.6.3).

Frames (``docs/architecture.md``): body axes with the origin at the root leading edge, x aft,
y toward the tip, z up. The undeformed wing is the flat plate z = 0. A section at span station
y is deformed by

1. the aileron (where present): points aft of the hinge rotate by ``beta`` about the hinge,
   trailing edge down for ``beta > 0`` (a right-hand rotation about +y, as the twist);
2. the twist ``phi`` (nose-up positive, right-hand about +y) about the elastic axis;
3. the bending deflection ``v`` (up).

With a prescribed rigid-body motion (:class:`BodyMotion`, 3-2-1 Euler angles of thesis eqs.
2.7–2.16) the body frame moves relative to the *reference frame*, which translates with the
undisturbed flight path (the air moves past it at ``V (cos a, 0, sin a)``) and in which the
wake is stored and convected. Without body motion the two frames coincide.

Vortex rings (thesis 2.6.1, Fig. 2.3): the leading edge of ring i lies at the quarter chord of
bound panel i, its aft edge at the quarter chord of panel i+1; the last ring's aft edge lies
one quarter panel behind the trailing edge (the thesis), or, with ``te_offset_m`` given to
:func:`build_bound_geometry`, that distance behind the trailing edge (the UVLM's
``shed_placement = "step_fraction"``: a fraction of the trailing edge's travel in one time
step). The control point is the panel's three-quarter chord point at mid-strip.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from aeroservo.config.schema import TaperedSemispan
from aeroservo.errors import CaseError

__all__ = [
    "ROOT_CONDITIONS",
    "SPACINGS",
    "BodyMotion",
    "BoundGeometry",
    "Planform",
    "SurfaceKinematics",
    "build_bound_geometry",
    "case_panel_chord_m",
    "freeze_arrays",
    "panel_chord_m",
    "section_points",
    "surface_kinematics",
]

ROOT_CONDITIONS = ("symmetry", "isolated")
SPACINGS = ("uniform", "cosine")


def freeze_arrays(obj):
    """Make every ndarray field of the dataclass value ``obj`` read-only; returns ``obj``.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> import numpy as np
    >>> @dataclass(frozen=True)
    ... class Value:
    ...     x: np.ndarray
    >>> freeze_arrays(Value(np.zeros(2))).x.flags.writeable
    False
    """
    for f_ in dataclasses.fields(obj):
        value = getattr(obj, f_.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return obj


def panel_chord_m(root_chord_m: float, n_chord: int) -> float:
    """Reference bound-panel chord ``L_c = root_chord / n_chord`` (thesis) [m].

    The one place this length is computed: the time step (``dt = time_step_panel_chords *
    L_c / V``), the thesis's non-dimensional gains and the lattice all use it.
    """
    return root_chord_m / n_chord


def case_panel_chord_m(case) -> float:
    """:func:`panel_chord_m` of a :class:`~aeroservo.config.WingCase` [m].

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> case_panel_chord_m(load_case("luton1991", ["discretisation.n_chord=4"]))
    0.25
    """
    return panel_chord_m(case.geometry.root_chord_m, case.discretisation.n_chord)


def _finite_positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise CaseError(f"{name}={value!r} must be a finite number > 0")
    if not (math.isfinite(value) and value > 0.0):
        raise CaseError(f"{name}={value!r} must be a finite number > 0")
    return float(value)


def _split_counts(
    lengths: np.ndarray, n_total: int, what: str, by: str = "the aileron edges"
) -> np.ndarray:
    """Split ``n_total`` panels over segments in proportion to ``lengths`` (each >= 1)."""
    n_seg = len(lengths)
    if n_total < n_seg:
        raise CaseError(
            f"{what}={n_total} is too small: {by} split it into {n_seg} parts, "
            f"each needs >= 1 panel; allowed: >= {n_seg}"
        )
    ideal = lengths / lengths.sum() * n_total
    counts = np.maximum(1, np.floor(ideal + 1e-9).astype(int))
    while counts.sum() < n_total:
        counts[np.argmax(ideal - counts)] += 1
    while counts.sum() > n_total:
        candidates = np.where(counts > 1)[0]
        counts[candidates[np.argmin((ideal - counts)[candidates])]] -= 1
    return counts


def _piecewise(
    breaks_u: np.ndarray, n_total: int, what: str, by: str = "the aileron edges"
) -> np.ndarray:
    """Points uniform in a parameter u on each segment between the breakpoints ``breaks_u``."""
    counts = _split_counts(np.diff(breaks_u), n_total, what, by)
    pieces = [
        np.linspace(a, b, n + 1)[:-1]
        for a, b, n in zip(breaks_u[:-1], breaks_u[1:], counts, strict=True)
    ]
    return np.concatenate(pieces + [breaks_u[-1:]])


@dataclass(frozen=True)
class Planform(TaperedSemispan):
    """Wing planform and its lattice resolution (frozen; derived grids set on creation).

    Chords, edges, elastic axis and area are :class:`~aeroservo.config.TaperedSemispan`'s.

    Parameters
    ----------
    semispan_m : float
        Modelled span L: the semi-span for ``root="symmetry"``, the whole span for
        ``root="isolated"`` [m].
    root_chord_m, tip_chord_m : float
        Chords at y = 0 and y = L; linear taper between [m].
    elastic_axis_chord_frac : float
        Elastic axis as a fraction of the chord from the leading edge, in (0, 1). The elastic
        axis is the straight line x = frac * root_chord; the leading edge is placed so that
        it stays at this fraction at every station (unswept for a rectangular wing).
    n_chord, n_span : int
        Bound panels chordwise and spanwise.
    root : {"symmetry", "isolated"}
        ``"symmetry"``: mirror image in y = 0 (a symmetric full wing of span 2L);
        ``"isolated"``: the modelled span alone, with a free edge at y = 0 as well.
    chord_spacing, span_spacing : {"uniform", "cosine"}
        Panel distributions. Cosine spanwise spacing clusters at free edges (the tip, and the
        root too for an isolated wing).
    aileron_enabled : bool
        Whether a trailing-edge aileron exists.
    aileron_span_start_frac, aileron_span_end_frac : float
        Spanwise extent of the aileron as fractions of L.
    aileron_chord_frac : float
        Flap chord over local chord (hinge at ``1 - aileron_chord_frac``).
    surfaces : tuple of (str, float, float, float)
        Trailing-edge control surfaces ``(name, span_start_frac, span_end_frac, chord_frac)``
        (the case's ``[[control_surfaces]]``); empty with an aileron: the aileron is the one
        surface, named ``"aileron"``. Not together with ``aileron_enabled``.

    Notes
    -----
    Every hinge lies on a chordwise panel line and every span edge on a strip edge: the
    panels are distributed piecewise (uniform or cosine in each piece) with counts in
    proportion to the piece lengths; with uniform spacing and breakpoints that already fall on
    the uniform grid the result is the uniform grid.
    """

    semispan_m: float
    root_chord_m: float
    tip_chord_m: float
    elastic_axis_chord_frac: float
    n_chord: int
    n_span: int
    root: str = "symmetry"
    chord_spacing: str = "uniform"
    span_spacing: str = "uniform"
    aileron_enabled: bool = False
    aileron_span_start_frac: float = 0.75
    aileron_span_end_frac: float = 1.0
    aileron_chord_frac: float = 0.25
    surfaces: tuple = ()
    # derived (set in __post_init__)
    span_stations_m: np.ndarray = field(init=False, repr=False, compare=False)
    strip_centres_m: np.ndarray = field(init=False, repr=False, compare=False)
    strip_widths_m: np.ndarray = field(init=False, repr=False, compare=False)
    chord_fractions: np.ndarray = field(init=False, repr=False, compare=False)
    aileron_strips: np.ndarray = field(init=False, repr=False, compare=False)
    aileron_stations: np.ndarray = field(init=False, repr=False, compare=False)
    hinge_row: int = field(init=False, repr=False, compare=False)
    surface_strips: np.ndarray = field(init=False, repr=False, compare=False)
    surface_station_weights: np.ndarray = field(init=False, repr=False, compare=False)
    surface_hinge_rows: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        self._set_surfaces()
        self._validate()
        self._set_chord_fractions()
        self._set_span_stations()
        for arr in (
            self.span_stations_m,
            self.strip_centres_m,
            self.strip_widths_m,
            self.chord_fractions,
            self.aileron_strips,
            self.aileron_stations,
            self.surface_strips,
            self.surface_station_weights,
        ):
            arr.flags.writeable = False

    def _set_surfaces(self) -> None:
        """Normalise ``surfaces``: the aileron as the one surface when none is listed."""
        if self.surfaces and self.aileron_enabled:
            raise CaseError(
                "aileron.enabled = true and control_surfaces given; allowed: one of them"
            )
        if self.aileron_enabled:
            surfaces = (
                (
                    "aileron",
                    self.aileron_span_start_frac,
                    self.aileron_span_end_frac,
                    self.aileron_chord_frac,
                ),
            )
        else:
            surfaces = tuple(
                (str(n), float(s0), float(s1), float(cf)) for n, s0, s1, cf in self.surfaces
            )
        object.__setattr__(self, "surfaces", surfaces)

    def _validate(self) -> None:
        """Check every field once (one-line CaseError naming the case field)."""
        _finite_positive("geometry.semispan_m", self.semispan_m)
        _finite_positive("geometry.root_chord_m", self.root_chord_m)
        _finite_positive("geometry.tip_chord_m", self.tip_chord_m)
        e = self.elastic_axis_chord_frac
        if not (isinstance(e, (int, float)) and math.isfinite(e) and 0.0 < e < 1.0):
            raise CaseError(f"geometry.elastic_axis_chord_frac={e!r} must lie in (0, 1)")
        for name, n, upper in (
            ("discretisation.n_chord", self.n_chord, 200),
            ("discretisation.n_span", self.n_span, 2000),
        ):
            if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= upper:
                raise CaseError(f"{name}={n!r} must be an integer in [1, {upper}]")
        if self.root not in ROOT_CONDITIONS:
            raise CaseError(
                f"geometry.root={self.root!r} is not known; allowed: {list(ROOT_CONDITIONS)}"
            )
        for name, value in (
            ("discretisation.chord_spacing", self.chord_spacing),
            ("span_spacing", self.span_spacing),
        ):
            if value not in SPACINGS:
                raise CaseError(f"{name}={value!r} is not known; allowed: {list(SPACINGS)}")
        for name, s0, s1, cf in self.surfaces:
            what = "aileron" if self.aileron_enabled else f"control surface {name!r}"
            key = "aileron" if self.aileron_enabled else "control_surfaces"
            if not (0.0 <= s0 < s1 <= 1.0):
                raise CaseError(
                    f"{what} span fractions ({s0!r}, {s1!r}) must satisfy 0 <= start < end <= 1"
                )
            if not (0.0 < cf < 1.0):
                raise CaseError(f"{key}.chord_frac={cf!r} must lie in (0, 1)")
            if self.n_chord < 2:
                raise CaseError(
                    f"discretisation.n_chord={self.n_chord} is too small for an aileron; "
                    "allowed: >= 2"
                )
        ordered = sorted(self.surfaces, key=lambda sf: sf[1])
        for a, b in zip(ordered[:-1], ordered[1:], strict=True):
            if b[1] < a[2] or (b[1] == a[2] and b[3] != a[3]):
                raise CaseError(
                    f"control_surfaces: {b[0]!r} (span_start_frac = {b[1]!r}) overlaps {a[0]!r} "
                    f"(span_end_frac = {a[2]!r}) or touches it with another chord_frac; "
                    "allowed: no overlap, touching surfaces share chord_frac"
                )

    def _set_chord_fractions(self) -> None:
        """Chordwise panel lines as fractions of the local chord (a line on the hinge)."""
        set_ = object.__setattr__
        # --- chordwise panel lines (fractions of the local chord) ---
        cosine_c = self.chord_spacing == "cosine"

        def chord_map(u):  # u in [0, 1] -> fraction, clustered at both ends when cosine
            return 0.5 * (1.0 - np.cos(np.pi * u)) if cosine_c else u

        hinges = sorted({1.0 - sf[3] for sf in self.surfaces})
        if len(hinges) == 1:
            cf = self.surfaces[0][3]
            xh = 1.0 - cf
            n_aft = int(np.clip(round(self.n_chord * cf), 1, self.n_chord - 1))
            n_fore = self.n_chord - n_aft
            fore = xh * chord_map(np.linspace(0.0, 1.0, n_fore + 1))
            aft = xh + (1.0 - xh) * chord_map(np.linspace(0.0, 1.0, n_aft + 1))
            fractions = np.concatenate([fore, aft[1:]])
        elif hinges:  # several hinge lines: one panel line on each, panels by piece length
            breaks = np.array([0.0, *hinges, 1.0])
            counts = _split_counts(
                np.diff(breaks), self.n_chord, "discretisation.n_chord", "the hinge lines"
            )
            pieces = [
                a + (b - a) * chord_map(np.linspace(0.0, 1.0, n + 1))[:-1]
                for a, b, n in zip(breaks[:-1], breaks[1:], counts, strict=True)
            ]
            fractions = np.concatenate(pieces + [np.ones(1)])
            for k, xh in enumerate(hinges):  # exact hinge lines
                fractions[int(counts[: k + 1].sum())] = xh
        else:
            fractions = chord_map(np.linspace(0.0, 1.0, self.n_chord + 1))
        fractions[0], fractions[-1] = 0.0, 1.0
        rows = tuple(int(np.argmin(np.abs(fractions - (1.0 - sf[3])))) for sf in self.surfaces)
        set_(self, "surface_hinge_rows", rows)
        set_(self, "hinge_row", rows[0] if rows else self.n_chord)
        set_(self, "chord_fractions", fractions)

    def _set_span_stations(self) -> None:
        """Span stations (a station on each aileron edge), strips and the aileron masks."""
        set_ = object.__setattr__
        symmetric = self.root == "symmetry"
        if self.span_spacing == "cosine":
            if symmetric:

                def f(u):
                    return np.sin(0.5 * np.pi * u)

                def f_inv(eta):
                    return 2.0 / np.pi * np.arcsin(np.clip(eta, 0.0, 1.0))
            else:

                def f(u):
                    return 0.5 * (1.0 - np.cos(np.pi * u))

                def f_inv(eta):
                    return np.arccos(np.clip(1.0 - 2.0 * eta, -1.0, 1.0)) / np.pi
        else:

            def f(u):
                return u

            def f_inv(eta):
                return eta

        edges = [b for sf in self.surfaces for b in (sf[1], sf[2])]
        breaks = [0.0, 1.0] + [b for b in edges if 0.0 < b < 1.0]
        by = "the aileron edges" if len(self.surfaces) < 2 else "the control-surface edges"
        breaks_u = f_inv(np.array(sorted(set(breaks))))
        u = _piecewise(breaks_u, self.n_span, "discretisation.n_span", by)
        eta = f(u)
        eta[0], eta[-1] = 0.0, 1.0
        for b in edges:  # exact breakpoints (no round-off from f(f_inv(.)))
            eta[np.argmin(np.abs(eta - b))] = b
        stations = self.semispan_m * eta
        set_(self, "span_stations_m", stations)
        set_(self, "strip_centres_m", 0.5 * (stations[1:] + stations[:-1]))
        set_(self, "strip_widths_m", np.diff(stations))
        n_sf = len(self.surfaces)
        strips = np.zeros((n_sf, self.n_span), dtype=bool)
        st = np.zeros((n_sf, self.n_span + 1), dtype=bool)
        tol = 1e-12 * self.semispan_m
        for k, (_, s0, s1, _) in enumerate(self.surfaces):
            lo, hi = s0 * self.semispan_m, s1 * self.semispan_m
            strips[k] = (self.strip_centres_m > lo) & (self.strip_centres_m < hi)
            st[k] = (stations >= lo - tol) & (stations <= hi + tol)
        # a station on the shared edge of two touching surfaces takes their mean deflection
        shared = st.sum(axis=0)
        weights = st / np.maximum(shared, 1)[None, :]
        set_(self, "surface_strips", strips)
        set_(self, "surface_station_weights", weights)
        set_(self, "aileron_strips", strips.any(axis=0))
        set_(self, "aileron_stations", st.any(axis=0))

    # ------------------------------------------------------------------ factories
    @classmethod
    def from_case(cls, case, *, span_spacing: str = "uniform") -> Planform:
        """Planform of a validated :class:`aeroservo.config.WingCase`.

        Parameters
        ----------
        case : WingCase
            Reads ``geometry.*``, ``aileron.*`` and ``discretisation.n_chord/n_span/
            chord_spacing``.
        span_spacing : {"uniform", "cosine"}
            Spanwise panel distribution (not a case key; uniform as the thesis).

        Returns
        -------
        Planform
        """
        g, a, d = case.geometry, case.aileron, case.discretisation
        aileron = ("enabled", "span_start_frac", "span_end_frac", "chord_frac")
        surfaces = tuple(
            (sf.name, sf.span_start_frac, sf.span_end_frac, sf.chord_frac)
            for sf in case.control_surfaces
        )
        return cls(
            **{name: getattr(g, name) for name in TaperedSemispan.SHAPE_FIELDS},
            n_chord=d.n_chord,
            n_span=d.n_span,
            root=g.root,
            chord_spacing=d.chord_spacing,
            span_spacing=span_spacing,
            **{f"aileron_{name}": getattr(a, name) for name in aileron},
            surfaces=surfaces,
        )

    # ------------------------------------------------------------------ geometry helpers
    @property
    def n_stations(self) -> int:
        """Number of span stations (strip edges), n_span + 1."""
        return self.n_span + 1

    @property
    def symmetric(self) -> bool:
        """True when the root is a symmetry plane."""
        return self.root == "symmetry"

    @property
    def mean_aerodynamic_chord_m(self) -> float:
        """Mean aerodynamic chord of the linearly tapered planform [m]."""
        lam = self.tip_chord_m / self.root_chord_m
        return 2.0 / 3.0 * self.root_chord_m * (1.0 + lam + lam**2) / (1.0 + lam)

    @property
    def hinge_chord_frac(self) -> float:
        """Hinge line of the first surface as a chord fraction (1 without a surface) [-]."""
        return 1.0 - self.surfaces[0][3] if self.surfaces else 1.0

    @property
    def n_surfaces(self) -> int:
        """Number of trailing-edge control surfaces."""
        return len(self.surfaces)

    @property
    def surface_names(self) -> tuple[str, ...]:
        """Names of the control surfaces, in case order."""
        return tuple(sf[0] for sf in self.surfaces)

    def station_hinge_fractions(self) -> np.ndarray:
        """Hinge chord fraction at each span station (the first surface's off the surfaces)."""
        out = np.full(self.n_stations, self.hinge_chord_frac)
        for k, sf in enumerate(self.surfaces):
            out[self.surface_station_weights[k] > 0.0] = 1.0 - sf[3]
        return out

    def strip_hinge_fractions(self) -> np.ndarray:
        """Hinge chord fraction of each strip (the first surface's off the surfaces)."""
        out = np.full(self.n_span, self.hinge_chord_frac)
        for k, sf in enumerate(self.surfaces):
            out[self.surface_strips[k]] = 1.0 - sf[3]
        return out

    @property
    def panel_chord_m(self) -> float:
        """Reference bound-panel chord root_chord / n_chord (thesis L_c) [m]."""
        return panel_chord_m(self.root_chord_m, self.n_chord)

    def ring_fractions(self) -> np.ndarray:
        """Chord fractions of the ring lines, quarter-panel shifted, shape (n_chord + 1,)."""
        f = self.chord_fractions
        g = np.empty(self.n_chord + 1)
        g[:-1] = f[:-1] + 0.25 * np.diff(f)
        g[-1] = 1.0 + 0.25 * (f[-1] - f[-2])
        return g

    def control_fractions(self) -> np.ndarray:
        """Chord fractions of the control points (panel 3/4 chord), shape (n_chord,)."""
        f = self.chord_fractions
        return f[:-1] + 0.75 * np.diff(f)


# ---------------------------------------------------------------------------- kinematics
@dataclass(frozen=True)
class BodyMotion:
    """Prescribed rigid-body motion of the body frame (thesis 2.6.3, eqs. 2.7–2.16).

    The orientation is a 3-2-1 sequence written in *our* body axes (x aft, y span, z up):
    yaw ``psi`` about z, then pitch ``theta`` about the new y, then roll ``phi`` about the
    new x; ``R = R1(phi) R2(theta) R3(psi)`` (eq. 2.9) maps reference-frame components to
    body components, so ``r_ref = R^T r_body + origin``. Positive pitch is nose-up (a point
    aft of the origin moves down), as the twist.

    Parameters
    ----------
    origin_m : callable t -> ndarray (3,)
        Position of the body origin in the reference frame [m].
    origin_velocity_m_s : callable t -> ndarray (3,)
        Its velocity [m/s].
    euler_rad : callable t -> ndarray (3,)
        ``(roll phi, pitch theta, yaw psi)`` [rad].
    euler_rate_rad_s : callable t -> ndarray (3,)
        Their time derivatives [rad/s].
    """

    origin_m: Callable[[float], np.ndarray]
    origin_velocity_m_s: Callable[[float], np.ndarray]
    euler_rad: Callable[[float], np.ndarray]
    euler_rate_rad_s: Callable[[float], np.ndarray]

    @staticmethod
    def harmonic(
        omega_rad_s: float,
        plunge_amp_m: float = 0.0,
        pitch_amp_rad: float = 0.0,
        pitch_axis_x_m: float = 0.0,
        phase_rad: float = 0.0,
    ) -> BodyMotion:
        """Harmonic plunge ``h = h0 sin(w t)`` (up) and pitch ``a = a0 sin(w t + phase)``.

        Pitch is about the spanwise axis through ``x = pitch_axis_x_m`` (z = 0). Starting
        from rest at the mean position: ``h(0) = 0`` and, for ``phase = 0``, ``a(0) = 0``.

        Parameters
        ----------
        omega_rad_s : float
            Circular frequency [rad/s].
        plunge_amp_m, pitch_amp_rad : float
            Amplitudes [m], [rad].
        pitch_axis_x_m : float
            x of the pitch axis in body axes [m].
        phase_rad : float
            Phase lead of pitch over plunge [rad].

        Returns
        -------
        BodyMotion
        """
        w, h0, a0, xp, ph = (
            float(omega_rad_s),
            float(plunge_amp_m),
            float(pitch_amp_rad),
            float(pitch_axis_x_m),
            float(phase_rad),
        )
        pivot = np.array([xp, 0.0, 0.0])

        def theta(t):
            return a0 * math.sin(w * t + ph)

        def theta_dot(t):
            return a0 * w * math.cos(w * t + ph)

        def origin(t):
            # r_ref(pivot) must stay at pivot + h ez: origin = pivot + h ez - R^T pivot
            th = theta(t)
            rt_pivot = np.array([math.cos(th) * xp, 0.0, -math.sin(th) * xp])
            return pivot + np.array([0.0, 0.0, h0 * math.sin(w * t)]) - rt_pivot

        def origin_velocity(t):
            th, thd = theta(t), theta_dot(t)
            d_rt_pivot = np.array([-math.sin(th) * xp * thd, 0.0, -math.cos(th) * xp * thd])
            return np.array([0.0, 0.0, h0 * w * math.cos(w * t)]) - d_rt_pivot

        return BodyMotion(
            origin_m=origin,
            origin_velocity_m_s=origin_velocity,
            euler_rad=lambda t: np.array([0.0, theta(t), 0.0]),
            euler_rate_rad_s=lambda t: np.array([0.0, theta_dot(t), 0.0]),
        )

    def pose(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rotation, origin, origin velocity and body angular velocity at ``t_s``.

        Returns
        -------
        R : ndarray, shape (3, 3)
            Reference -> body component matrix (eq. 2.9).
        origin_m : ndarray, shape (3,)
            Body origin in the reference frame [m].
        origin_velocity_m_s : ndarray, shape (3,)
            [m/s].
        omega_body_rad_s : ndarray, shape (3,)
            Angular velocity in body components (inverse of eq. 2.16) [rad/s].
        """
        phi, theta, psi = (float(v) for v in self.euler_rad(t_s))
        phid, thetad, psid = (float(v) for v in self.euler_rate_rad_s(t_s))
        cf, sf, ct, st, cp, sp = (
            math.cos(phi),
            math.sin(phi),
            math.cos(theta),
            math.sin(theta),
            math.cos(psi),
            math.sin(psi),
        )
        R = np.array(
            [
                [cp * ct, sp * ct, -st],
                [-sp * cf + cp * st * sf, cp * cf + sp * st * sf, ct * sf],
                [sp * sf + cp * st * cf, -cp * sf + sp * st * cf, ct * cf],
            ]
        )
        omega = np.array(
            [
                phid - psid * st,
                thetad * cf + psid * ct * sf,
                -thetad * sf + psid * ct * cf,
            ]
        )
        return (
            R,
            np.asarray(self.origin_m(t_s), dtype=float),
            np.asarray(self.origin_velocity_m_s(t_s), dtype=float),
            omega,
        )


@dataclass(frozen=True)
class SurfaceKinematics:
    """Deflections and rates at the span stations (strip edges) of a planform.

    Attributes
    ----------
    v_m, phi_rad, vdot_m_s, phidot_rad_s : ndarray, shape (n_span + 1,)
        Bending deflection (up) [m], twist (nose-up) [rad] and their rates [m/s], [rad/s].
    beta_rad, betadot_rad_s : float or ndarray, shape (n_surfaces,)
        Control-surface deflections (trailing-edge down) [rad] and rates [rad/s]: a float
        for a planform with at most one surface, one value per surface (in the planform's
        order) for several.
    body_motion : BodyMotion or None
        Prescribed rigid-body motion of the body frame.
    """

    v_m: np.ndarray
    phi_rad: np.ndarray
    vdot_m_s: np.ndarray
    phidot_rad_s: np.ndarray
    beta_rad: float | np.ndarray = 0.0
    betadot_rad_s: float | np.ndarray = 0.0
    body_motion: BodyMotion | None = None


def _surface_values(planform: Planform, name: str, value) -> float | np.ndarray:
    """A deflection (or rate) argument checked against the planform's surfaces."""
    n_sf = planform.n_surfaces
    arr = np.asarray(value, dtype=float)
    if n_sf <= 1 and arr.ndim == 0:
        return float(arr)
    if n_sf <= 1 and arr.shape == (1,):
        return float(arr[0])
    if arr.ndim == 0 and float(arr) == 0.0:
        arr = np.zeros(n_sf)
    if arr.shape != (n_sf,):
        raise CaseError(
            f"{name} has shape {arr.shape}; allowed: shape ({n_sf},), one value per control "
            f"surface {list(planform.surface_names)}"
        )
    if not np.all(np.isfinite(arr)):
        raise CaseError(f"{name} contains NaN or inf; allowed: finite values")
    if np.any(np.abs(arr) >= 0.5 * math.pi) and name == "beta_rad":
        raise CaseError(f"beta_rad={arr.tolist()!r} is out of range; allowed: |beta| < pi/2")
    arr = arr.copy()
    arr.flags.writeable = False
    return arr


def surface_kinematics(
    planform: Planform,
    v_m=0.0,
    phi_rad=0.0,
    vdot_m_s=0.0,
    phidot_rad_s=0.0,
    beta_rad: float = 0.0,
    betadot_rad_s: float = 0.0,
    body_motion: BodyMotion | None = None,
) -> SurfaceKinematics:
    """Validated kinematics of the lifting surface at ``planform.span_stations_m``.

    Scalars are spread over the span stations, arrays checked against them, and the copies
    frozen; a non-zero aileron angle or rate needs a planform with an aileron.

    Parameters
    ----------
    planform : Planform
        Gives the span stations (``n_span + 1``) and whether there is an aileron.
    v_m, phi_rad, vdot_m_s, phidot_rad_s : float or array_like, shape (n_span + 1,)
        Bending deflection (up) [m], twist (nose-up) [rad], and rates [m/s], [rad/s] at the
        span stations; scalars are broadcast.
    beta_rad, betadot_rad_s : float or array_like, shape (n_surfaces,)
        Control-surface deflection (trailing-edge down) [rad] and its rate [rad/s]: a float
        with one surface (the aileron), one value per surface with several (0 for all).
    body_motion : BodyMotion, optional
        Prescribed rigid-body pitch/plunge of the body frame.

    Returns
    -------
    SurfaceKinematics
    """
    n = planform.n_stations
    out = {}
    for name, value in (
        ("v_m", v_m),
        ("phi_rad", phi_rad),
        ("vdot_m_s", vdot_m_s),
        ("phidot_rad_s", phidot_rad_s),
    ):
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        if arr.shape != (n,):
            raise CaseError(
                f"{name} has shape {arr.shape}; allowed: a scalar or shape ({n},) "
                "(one value per span station)"
            )
        if not np.all(np.isfinite(arr)):
            raise CaseError(f"{name} contains NaN or inf; allowed: finite values")
        arr = arr.copy()
        arr.flags.writeable = False
        out[name] = arr
    if planform.n_surfaces > 1:
        return SurfaceKinematics(
            beta_rad=_surface_values(planform, "beta_rad", beta_rad),
            betadot_rad_s=_surface_values(planform, "betadot_rad_s", betadot_rad_s),
            body_motion=body_motion,
            **out,
        )
    beta_rad = _surface_values(planform, "beta_rad", beta_rad)
    betadot_rad_s = _surface_values(planform, "betadot_rad_s", betadot_rad_s)
    for name, value in (("beta_rad", beta_rad), ("betadot_rad_s", betadot_rad_s)):
        if not math.isfinite(float(value)):
            raise CaseError(f"{name}={value!r} must be finite")
    if abs(float(beta_rad)) >= 0.5 * math.pi:
        raise CaseError(f"beta_rad={beta_rad!r} is out of range; allowed: |beta| < pi/2")
    if (beta_rad != 0.0 or betadot_rad_s != 0.0) and not planform.n_surfaces:
        raise CaseError(
            "beta_rad/betadot_rad_s are non-zero but the planform has no aileron "
            "(aileron.enabled = false)"
        )
    return SurfaceKinematics(
        beta_rad=float(beta_rad), betadot_rad_s=float(betadot_rad_s), body_motion=body_motion, **out
    )


# ---------------------------------------------------------------------------- geometry
def section_points(
    planform: Planform,
    fractions: np.ndarray,
    station_index: np.ndarray,
    v_m: np.ndarray,
    phi_rad: np.ndarray,
    vdot_m_s: np.ndarray,
    phidot_rad_s: np.ndarray,
    beta_rad: np.ndarray,
    betadot_rad_s: np.ndarray,
    hinge_frac: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of chordwise points of deformed sections, in body axes.

    Parameters
    ----------
    planform : Planform
    fractions : ndarray, shape (n_f,) or (n_s, n_f)
        Chord fractions from the leading edge (may exceed 1 behind the trailing edge), common
        to all stations or one row per station.
    station_index : ndarray of int, shape (n_s,)
        Span stations evaluated.
    v_m, phi_rad, vdot_m_s, phidot_rad_s, beta_rad, betadot_rad_s : ndarray, shape (n_s,)
        Section kinematics at those stations [m, rad, m/s, rad/s, rad, rad/s]; beta applies
        to points aft of the hinge.
    hinge_frac : ndarray, shape (n_s,), optional
        Hinge chord fraction of each station (several surfaces); default the planform's
        :attr:`Planform.hinge_chord_frac` everywhere.

    Returns
    -------
    points_m : ndarray, shape (n_s, n_f, 3)
        Positions in body axes [m].
    velocity_m_s : ndarray, shape (n_s, n_f, 3)
        Velocities relative to the body frame [m/s].
    """
    y = planform.span_stations_m[station_index]
    chord = planform.chord_m(y)[:, None]
    x_le = planform.leading_edge_x_m(y)[:, None]
    x_ea = planform.elastic_axis_x_m
    f = np.asarray(fractions, dtype=float)
    f = f[None, :] if f.ndim == 1 else f
    x_u = x_le + f * chord
    xh_frac = planform.hinge_chord_frac if hinge_frac is None else np.asarray(hinge_frac)[:, None]
    x_h = x_le + xh_frac * chord
    aft = (f > xh_frac) & np.ones_like(x_u, dtype=bool)
    xi = np.where(aft, x_u - x_h, 0.0)
    b = beta_rad[:, None]
    bd = betadot_rad_s[:, None]
    # section coordinates after the flap rotation (x, z), and their rates
    xs = np.where(aft, x_h + xi * np.cos(b), x_u)
    zs = np.where(aft, -xi * np.sin(b), 0.0)
    xs_dot = np.where(aft, -xi * np.sin(b) * bd, 0.0)
    zs_dot = np.where(aft, -xi * np.cos(b) * bd, 0.0)
    ph = phi_rad[:, None]
    c, s = np.cos(ph), np.sin(ph)
    dx, dz = xs - x_ea, zs
    xr = dx * c + dz * s
    zr = -dx * s + dz * c
    pts = np.empty(x_u.shape + (3,))
    pts[..., 0] = x_ea + xr
    pts[..., 1] = y[:, None]
    pts[..., 2] = v_m[:, None] + zr
    vel = np.empty_like(pts)
    phd = phidot_rad_s[:, None]
    vel[..., 0] = phd * zr + xs_dot * c + zs_dot * s
    vel[..., 1] = 0.0
    vel[..., 2] = vdot_m_s[:, None] - phd * xr - xs_dot * s + zs_dot * c
    return pts, vel


@dataclass(frozen=True)
class BoundGeometry:
    """The bound lattice at one instant, in the reference frame (see module notes).

    Attributes
    ----------
    ring_vertices_m : ndarray, shape (n_span + 1, n_chord + 1, 3)
        Corners of the vortex rings [m].
    ring_vertex_velocity_m_s : ndarray, shape (n_span + 1, n_chord + 1, 3)
        Velocities of those corners (deformation + body motion) [m/s].
    control_points_m : ndarray, shape (n_span, n_chord, 3)
        Control points (panel 3/4 chord, mid-strip) [m].
    normals : ndarray, shape (n_span, n_chord, 3)
        Unit upward normals of the panels.
    surface_velocity_m_s : ndarray, shape (n_span, n_chord, 3)
        Velocity of the surface at the control points [m/s].
    ring_areas_m2 : ndarray, shape (n_span, n_chord)
        Ring (element) areas [m^2].
    elastic_axis_points_m, hinge_points_m : ndarray, shape (n_span, 3)
        Deformed elastic-axis and hinge points at mid-strip [m].
    span_axis : ndarray, shape (3,)
        Body +y in reference components (moment axis).
    rotation : ndarray, shape (3, 3)
        Reference -> body component matrix.
    last_ring_plate_fraction : ndarray, shape (n_span,)
        Fraction of the last ring's chord that lies on the plate (ahead of the trailing
        edge): 0.75 for the thesis's quarter-panel offset [-].
    """

    ring_vertices_m: np.ndarray
    ring_vertex_velocity_m_s: np.ndarray
    control_points_m: np.ndarray
    normals: np.ndarray
    surface_velocity_m_s: np.ndarray
    ring_areas_m2: np.ndarray
    elastic_axis_points_m: np.ndarray
    hinge_points_m: np.ndarray
    span_axis: np.ndarray
    rotation: np.ndarray
    last_ring_plate_fraction: np.ndarray

    def key(self) -> bytes:
        """Bytes identifying the geometry (for the influence-matrix cache)."""
        return self.ring_vertices_m.tobytes() + self.normals.tobytes()


def _to_reference(points, velocity, pose):
    if pose is None:
        return points, velocity
    R, origin, v_origin, omega = pose
    rot_v = np.cross(omega, points) + velocity
    return points @ R + origin, rot_v @ R + v_origin


def build_bound_geometry(
    planform: Planform,
    kin: SurfaceKinematics,
    t_s: float = 0.0,
    te_offset_m: float | None = None,
) -> BoundGeometry:
    """Bound lattice, control points, normals and surface velocities for given kinematics.

    Parameters
    ----------
    planform : Planform
    kin : SurfaceKinematics
    t_s : float
        Time, used for the body motion [s].
    te_offset_m : float, optional
        Distance of the last ring's aft edge (the separation edge of the trailing edge)
        behind the trailing edge, along the deformed chord [m]. None: a quarter of the last
        panel (the thesis's quarter-panel shift, :meth:`Planform.ring_fractions`).

    Returns
    -------
    BoundGeometry
    """
    ns, nc = planform.n_span, planform.n_chord
    st_all = np.arange(ns + 1)
    several = planform.n_surfaces > 1
    if several:  # each surface's deflection on its stations (the mean on a shared edge)
        w_st = planform.surface_station_weights
        beta_st = np.asarray(kin.beta_rad) @ w_st
        betad_st = np.asarray(kin.betadot_rad_s) @ w_st
        hinge_st, hinge_strip = planform.station_hinge_fractions(), planform.strip_hinge_fractions()
    else:
        beta_st = np.where(planform.aileron_stations, kin.beta_rad, 0.0)
        betad_st = np.where(planform.aileron_stations, kin.betadot_rad_s, 0.0)
        hinge_st = hinge_strip = None
    ring_fr = planform.ring_fractions()
    f = planform.chord_fractions
    if te_offset_m is not None:
        if not (math.isfinite(te_offset_m) and te_offset_m > 0.0):
            raise CaseError(f"te_offset_m={te_offset_m!r} must be a finite number > 0 [m]")
        chord_st = planform.chord_m(planform.span_stations_m)
        ring_fr = np.broadcast_to(ring_fr, (ns + 1, nc + 1)).copy()
        ring_fr[:, -1] = 1.0 + te_offset_m / chord_st
        last_len = (ring_fr[:, -1] - ring_fr[:, -2]) * chord_st
        plate_st = 0.75 * (f[-1] - f[-2]) * chord_st / last_len
        plate_frac = 0.5 * (plate_st[:-1] + plate_st[1:])
    else:
        plate_frac = np.full(ns, 0.75)
    rings, ring_vel = section_points(
        planform,
        ring_fr,
        st_all,
        kin.v_m,
        kin.phi_rad,
        kin.vdot_m_s,
        kin.phidot_rad_s,
        beta_st,
        betad_st,
        hinge_st,
    )
    # per-strip geometry with the strip's own surface deflection (both edges)
    lo, hi = st_all[:-1], st_all[1:]
    if several:
        strips = planform.surface_strips.astype(float)
        beta_strip = np.asarray(kin.beta_rad) @ strips
        betad_strip = np.asarray(kin.betadot_rad_s) @ strips
        fr = np.empty((ns, 2 * nc + 3))
        fr[:, : 2 * nc + 1] = np.concatenate(
            [planform.chord_fractions, planform.control_fractions()]
        )
        fr[:, -2] = planform.elastic_axis_chord_frac
        fr[:, -1] = hinge_strip
    else:
        beta_strip = np.where(planform.aileron_strips, kin.beta_rad, 0.0)
        betad_strip = np.where(planform.aileron_strips, kin.betadot_rad_s, 0.0)
        extra = np.array([planform.elastic_axis_chord_frac, planform.hinge_chord_frac])
        fr = np.concatenate([planform.chord_fractions, planform.control_fractions(), extra])
    pts, vel = [], []
    for idx in (lo, hi):
        p, v = section_points(
            planform,
            fr,
            idx,
            kin.v_m[idx],
            kin.phi_rad[idx],
            kin.vdot_m_s[idx],
            kin.phidot_rad_s[idx],
            beta_strip,
            betad_strip,
            hinge_strip,
        )
        pts.append(p)
        vel.append(v)
    corners_in, corners_out = pts[0][:, : nc + 1], pts[1][:, : nc + 1]
    cp = 0.5 * (pts[0][:, nc + 1 : 2 * nc + 1] + pts[1][:, nc + 1 : 2 * nc + 1])
    cp_vel = 0.5 * (vel[0][:, nc + 1 : 2 * nc + 1] + vel[1][:, nc + 1 : 2 * nc + 1])
    ea = 0.5 * (pts[0][:, -2] + pts[1][:, -2])
    hinge = 0.5 * (pts[0][:, -1] + pts[1][:, -1])
    d_a = corners_in[:, 1:] - corners_out[:, :-1]
    d_b = corners_out[:, 1:] - corners_in[:, :-1]
    normals = np.cross(d_a, d_b)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    # ring areas from the ring diagonals
    r = rings
    diag1 = r[1:, 1:] - r[:-1, :-1]
    diag2 = r[:-1, 1:] - r[1:, :-1]
    areas = 0.5 * np.linalg.norm(np.cross(diag2, diag1), axis=-1)
    pose = kin.body_motion.pose(t_s) if kin.body_motion is not None else None
    rings, ring_vel = _to_reference(rings, ring_vel, pose)
    cp, cp_vel = _to_reference(cp, cp_vel, pose)
    ea, _ = _to_reference(ea, np.zeros_like(ea), pose)
    hinge, _ = _to_reference(hinge, np.zeros_like(hinge), pose)
    if pose is not None:
        R = pose[0]
        normals = normals @ R
    else:
        R = np.eye(3)
    out = BoundGeometry(
        ring_vertices_m=np.ascontiguousarray(rings),
        ring_vertex_velocity_m_s=ring_vel,
        control_points_m=np.ascontiguousarray(cp),
        normals=np.ascontiguousarray(normals),
        surface_velocity_m_s=cp_vel,
        ring_areas_m2=areas,
        elastic_axis_points_m=ea,
        hinge_points_m=hinge,
        span_axis=R[1].copy(),
        rotation=R,
        last_ring_plate_fraction=np.ascontiguousarray(plate_frac),
    )
    for f_ in dataclasses.fields(out):
        getattr(out, f_.name).flags.writeable = False
    return out
