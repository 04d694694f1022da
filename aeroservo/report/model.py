"""The clearance report's data model: frozen dataclasses, SI units, arrays time-first.

A :class:`Report` gathers what a control engineer hands on after a design: the spec, the plant
and its reduction, the controller, the requirement table, the open- and closed-loop flutter
branches, root loci, margins versus speed, linear beside nonlinear time histories, gust RMS
open versus closed loop, actuator usage and run times. Every section is optional: a report of
a design that has not been verified still renders and says what is missing.

Arrays are converted to read-only ``float`` (or ``complex``) ndarrays on construction and
their shapes are checked once; bad input raises :class:`ReportError` naming the field.

Examples
--------
>>> import numpy as np
>>> from aeroservo.report import Report, requirement
>>> r = requirement("flutter branch damping", achieved=0.018, required=0.03, unit="1")
>>> r.passed, r.note
(False, 'not met by 0.012')
>>> Report(title="demo", requirements=(r,)).verdict
'FAIL'
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from aeroservo import signals
from aeroservo.errors import AeroservoError

__all__ = [
    "ActuatorUsage",
    "AttachedFigure",
    "ControllerSummary",
    "EnvelopeCurve",
    "FlutterBranches",
    "GustRMS",
    "LoopResponse",
    "MarginsVsSpeed",
    "PlantSummary",
    "Reduction",
    "Report",
    "ReportError",
    "Requirement",
    "RootLocusData",
    "SynthesisStart",
    "VerificationRun",
    "requirement",
    "unit_of",
]

SENSES = (">=", "<=")


class ReportError(AeroservoError, ValueError):
    """Invalid report data (the message names the field, the value and what is allowed)."""


# ---------------------------------------------------------------- validation helpers


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


def _array(obj, name: str, *, ndim: int, dtype=float, optional: bool = False):
    value = getattr(obj, name)
    if value is None:
        if optional:
            return None
        raise ReportError(f"{type(obj).__name__}.{name}: required, got None")
    try:
        arr = np.array(value, dtype=dtype)
    except (TypeError, ValueError):
        raise ReportError(
            f"{type(obj).__name__}.{name}: expected numbers, got {type(value).__name__}"
        ) from None
    if arr.ndim != ndim:
        raise ReportError(
            f"{type(obj).__name__}.{name}: expected a {ndim}-D array, got shape {arr.shape}"
        )
    arr.setflags(write=False)
    _set(obj, name, arr)
    return arr


def _shape(obj, name: str, expected: tuple, meaning: str) -> None:
    arr = getattr(obj, name)
    if arr is not None and arr.shape != expected:
        raise ReportError(
            f"{type(obj).__name__}.{name}: shape {arr.shape} does not match {meaning} = {expected}"
        )


def _float(obj, name: str, *, optional: bool = True) -> None:
    value = getattr(obj, name)
    if value is None and optional:
        return
    try:
        _set(obj, name, float(value))
    except (TypeError, ValueError):
        raise ReportError(
            f"{type(obj).__name__}.{name}: expected a number, got {value!r}"
        ) from None


def _strings(obj, name: str) -> tuple[str, ...]:
    value = getattr(obj, name)
    if isinstance(value, str):
        raise ReportError(f"{type(obj).__name__}.{name}: expected a sequence of names, got a str")
    names = tuple(str(v) for v in value)
    _set(obj, name, names)
    return names


def _tuple_of(obj, name: str, cls) -> tuple:
    value = tuple(getattr(obj, name))
    for i, item in enumerate(value):
        if not isinstance(item, cls):
            raise ReportError(
                f"{type(obj).__name__}.{name}[{i}]: expected {cls.__name__}, "
                f"got {type(item).__name__}"
            )
    _set(obj, name, value)
    return value


def _optional(obj, name: str, cls) -> None:
    value = getattr(obj, name)
    if value is not None and not isinstance(value, cls):
        raise ReportError(
            f"{type(obj).__name__}.{name}: expected {cls.__name__} or None, "
            f"got {type(value).__name__}"
        )


def unit_of(signal: str, units: Mapping[str, str] | None = None) -> str:
    """Unit of a signal: from ``units`` if given there, else the project's vocabulary.

    Raises
    ------
    ReportError
        If the unit is known nowhere (give it in the section's ``units`` mapping).

    Examples
    --------
    >>> from aeroservo.report.model import unit_of
    >>> unit_of("tip_twist_rad"), unit_of("lift", {"lift": "N"})
    ('rad', 'N')
    """
    if units and signal in units:
        return units[signal]
    name = signals.canonical(signal)
    if name in signals.UNITS:
        return signals.UNITS[name]
    raise ReportError(f"signal {signal!r}: unit unknown; give it in the section's 'units' mapping")


# ---------------------------------------------------------------- sections


@dataclasses.dataclass(frozen=True, eq=False)
class Reduction:
    """Model reduction of one design model (unstable part kept exactly).

    Attributes
    ----------
    speed_m_s : float
        Speed of the design model [m/s].
    full_order, reduced_order : int
        State counts before and after the reduction.
    n_unstable : int
        Unstable states kept exactly.
    error_bound : float or None
        A-priori bound on the H-infinity norm of the error of the scaled plant [1]
        (twice the sum of the discarded Hankel singular values); None if not reduced.
    """

    speed_m_s: float
    full_order: int
    reduced_order: int
    n_unstable: int = 0
    error_bound: float | None = None

    def __post_init__(self):
        _float(self, "speed_m_s", optional=False)
        _float(self, "error_bound")
        for name in ("full_order", "reduced_order", "n_unstable"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < 0:
                raise ReportError(f"Reduction.{name}: expected an integer >= 0, got {value!r}")
            _set(self, name, int(value))
        if self.reduced_order > self.full_order:
            raise ReportError(
                f"Reduction.reduced_order: {self.reduced_order} exceeds full_order "
                f"{self.full_order}"
            )


@dataclasses.dataclass(frozen=True, eq=False)
class PlantSummary:
    """The design plant: its signals, sample time and reductions.

    Attributes
    ----------
    description : str
        What the models are (``"finite-difference UVLM models, constant lift 7819 N"``).
    inputs, measured_outputs, performance_outputs : tuple of str
        Signal names (units from :mod:`aeroservo.signals` or ``units``).
    dt_s : float
        Sample time of the design models [s] (0: continuous time).
    reductions : tuple of Reduction
        One per design model.
    units : mapping of str to str
        Units of signals outside the project's vocabulary.
    """

    description: str = ""
    inputs: tuple = ()
    measured_outputs: tuple = ()
    performance_outputs: tuple = ()
    dt_s: float = 0.0
    reductions: tuple = ()
    units: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        _set(self, "units", dict(self.units))
        for name in ("inputs", "measured_outputs", "performance_outputs"):
            for sig in _strings(self, name):
                unit_of(sig, self.units)
        _float(self, "dt_s", optional=False)
        _tuple_of(self, "reductions", Reduction)


@dataclasses.dataclass(frozen=True, eq=False)
class ControllerSummary:
    """The designed law: a static gain matrix, or a state-space compensator.

    Attributes
    ----------
    kind : str
        ``"velocity"``, ``"static"``, ``"statespace"`` or ``"speed_bands"`` (as in the
        controller file).
    sensors : tuple of str
        Measured signals fed back (canonical names, SI).
    outputs : tuple of str
        Commanded signals (``("aileron_command_rad",)``).
    gains : ndarray, shape (n_outputs, n_sensors) or None
        Static gains, SI (output unit per sensor unit).
    A, B, C, D : ndarray or None
        State-space compensator, shapes (n_x, n_x), (n_x, n_sensors), (n_outputs, n_x),
        (n_outputs, n_sensors).
    dt_s : float
        Sample time [s] (0: continuous time, discretised per speed by the march).
    states : tuple of str
        Compensator state names.
    schedule_speeds_m_s : ndarray, shape (n_schedule,) or None
    schedule_gains : ndarray, shape (n_schedule, n_outputs, n_sensors) or None
        Gain schedule in speed (linear interpolation).
    units : mapping of str to str
        Units of signals outside the project's vocabulary.
    bands : tuple of ControllerSummary
        ``speed_bands``: the law of each band, lowest first (none of them banded).
    band_edges_m_s : ndarray, shape (n_bands - 1,) or None
        ``speed_bands``: the band edges [m/s] (a speed on an edge flies the upper band).
    file_name : str
        The controller file the law was read from or written to (the report links it; a
        state-space law's matrices are summarised there, never printed).
    poles, zeros : tuple of dict
        A state-space law's poles (eigenvalues of ``A``) and the zeros of each sensor's
        channel: rows ``{"sensor" (zeros only), "real", "imag", "frequency_rad_s",
        "damping_ratio"}`` (``z`` for a discrete law, ``s`` for a continuous one; frequency
        and damping of ``s = ln z / dt``, None for a real root at ``z <= 0``).
    """

    kind: str
    sensors: tuple
    outputs: tuple = (signals.AILERON_COMMAND,)
    gains: Any = None
    A: Any = None
    B: Any = None
    C: Any = None
    D: Any = None
    dt_s: float = 0.0
    states: tuple = ()
    schedule_speeds_m_s: Any = None
    schedule_gains: Any = None
    units: Mapping[str, str] = dataclasses.field(default_factory=dict)
    bands: tuple = ()
    band_edges_m_s: Any = None
    file_name: str = ""
    poles: tuple = ()
    zeros: tuple = ()

    KINDS = ("velocity", "static", "statespace", "speed_bands")

    def __post_init__(self):
        if self.kind not in self.KINDS:
            raise ReportError(
                f"ControllerSummary.kind: {self.kind!r} is not one of {list(self.KINDS)}"
            )
        _set(self, "units", dict(self.units))
        n_s = len(_strings(self, "sensors"))
        n_o = len(_strings(self, "outputs"))
        for sig in self.sensors + self.outputs:
            unit_of(sig, self.units)
        _strings(self, "states")
        _float(self, "dt_s", optional=False)
        _set(self, "poles", tuple(dict(r) for r in self.poles))
        _set(self, "zeros", tuple(dict(r) for r in self.zeros))
        if self.kind == "speed_bands":
            self._check_bands()
            return
        if self.kind == "statespace":
            for name in "ABCD":
                _array(self, name, ndim=2)
            n_x = self.A.shape[0]
            _shape(self, "A", (n_x, n_x), "(n_x, n_x)")
            _shape(self, "B", (n_x, n_s), "(n_x, n_sensors)")
            _shape(self, "C", (n_o, n_x), "(n_outputs, n_x)")
            _shape(self, "D", (n_o, n_s), "(n_outputs, n_sensors)")
            if self.states and len(self.states) != n_x:
                raise ReportError(
                    f"ControllerSummary.states: {len(self.states)} names for {n_x} states"
                )
        else:
            _array(self, "gains", ndim=2)
            _shape(self, "gains", (n_o, n_s), "(n_outputs, n_sensors)")
        sched = _array(self, "schedule_speeds_m_s", ndim=1, optional=True)
        gains = _array(self, "schedule_gains", ndim=3, optional=True)
        if (sched is None) != (gains is None):
            raise ReportError(
                "ControllerSummary.schedule_gains: give both schedule_speeds_m_s and "
                "schedule_gains, or neither"
            )
        if sched is not None:
            _shape(self, "schedule_gains", (sched.size, n_o, n_s), "(n_schedule, n_o, n_s)")

    def _check_bands(self):
        bands = tuple(self.bands)
        _set(self, "bands", bands)
        if not bands or any(
            not isinstance(b, ControllerSummary) or b.kind == "speed_bands" for b in bands
        ):
            raise ReportError(
                "ControllerSummary.bands: a speed_bands law needs a non-empty tuple of "
                "non-banded ControllerSummary"
            )
        edges = _array(self, "band_edges_m_s", ndim=1, optional=True)
        n_edges = 0 if edges is None else edges.size
        if n_edges != len(bands) - 1:
            raise ReportError(
                f"ControllerSummary.band_edges_m_s: {n_edges} edges for {len(bands)} bands"
            )

    def gain_unit(self, output: str, sensor: str) -> str:
        """Unit of one gain entry, e.g. ``"rad/(m/s)"``.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.report.model import ControllerSummary
        >>> law = ControllerSummary("static", ("bending_velocity_m_s",), gains=np.array([[0.05]]))
        >>> law.gain_unit(law.outputs[0], "bending_velocity_m_s")
        'rad/(m/s)'
        """
        out, inp = unit_of(output, self.units), unit_of(sensor, self.units)
        return f"{out}/({inp})" if any(c in inp for c in " /^") else f"{out}/{inp}"


@dataclasses.dataclass(frozen=True, eq=False)
class Requirement:
    """One row of the requirement table.

    Attributes
    ----------
    name : str
        What is required (``"flutter branch damping ratio"``).
    required : float
        The bound, in ``unit``.
    achieved : float or None
        What was measured (None or NaN: not evaluated).
    unit : str
        Unit of ``required`` and ``achieved`` (``"1"`` for ratios).
    sense : str
        ``">="`` (achieved must be at least ``required``) or ``"<="``.
    passed : bool or None
        None when not evaluated.
    where : str
        Where it was evaluated (``"worst over 10 design speeds"``, ``"nonlinear, 125 m/s"``).
    note : str
        Why it passed or failed (``"not met by 0.012"``).
    """

    name: str
    required: float
    achieved: float | None
    unit: str
    passed: bool | None
    sense: str = ">="
    where: str = ""
    note: str = ""

    def __post_init__(self):
        _float(self, "required", optional=False)
        _float(self, "achieved")
        if self.achieved is not None and math.isnan(self.achieved):
            _set(self, "achieved", None)
        if self.sense not in SENSES:
            raise ReportError(f"Requirement.sense: {self.sense!r} is not one of {list(SENSES)}")
        if self.passed is not None:
            _set(self, "passed", bool(self.passed))


def requirement(
    name: str,
    *,
    achieved: float | None,
    required: float,
    unit: str,
    sense: str = ">=",
    where: str = "",
    note: str = "",
) -> Requirement:
    """A requirement row with ``passed`` and the shortfall note computed from the numbers.

    ``achieved`` None (or NaN) gives ``passed = None`` and the note ``"not evaluated"``.

    Examples
    --------
    >>> from aeroservo.report.model import requirement
    >>> row = requirement("gain margin", achieved=4.5, required=6.0, unit="dB")
    >>> row.passed, row.note
    (False, 'not met by 1.5 dB')
    >>> requirement("peak aileron", achieved=3.0, required=5.0, unit="deg", sense="<=").note
    'margin 2 deg'
    """
    if sense not in SENSES:
        raise ReportError(f"requirement sense: {sense!r} is not one of {list(SENSES)}")
    if achieved is None or math.isnan(float(achieved)):
        return Requirement(name, required, None, unit, None, sense, where, note or "not evaluated")
    achieved = float(achieved)
    margin = achieved - required if sense == ">=" else required - achieved
    passed = margin >= 0.0
    if not note:
        amount = _g(margin if passed else -margin) + ("" if unit in ("", "1") else f" {unit}")
        note = f"margin {amount}" if passed else f"not met by {amount}"
    return Requirement(name, required, achieved, unit, passed, sense, where, note)


def _g(x: float) -> str:
    return "inf" if math.isinf(x) else f"{x:.3g}"


@dataclasses.dataclass(frozen=True, eq=False)
class FlutterBranches:
    """Tracked eigenvalue branches versus speed (V-g and V-omega).

    Attributes
    ----------
    speeds_m_s : ndarray, shape (n_speeds,)
    frequencies_rad_s : ndarray, shape (n_speeds, n_branches)
        Natural frequency of each branch [rad/s] (NaN where undefined).
    damping_ratio : ndarray, shape (n_speeds, n_branches)
        Damping ratio, positive decaying [1] (structural damping g = 2 zeta).
    branch_labels : tuple of str, length n_branches
    flutter_speed_m_s, flutter_frequency_rad_s : float or None
        The first crossing to zero damping, if any in the range.
    label : str
        ``"open loop"`` / ``"closed loop"`` or a controller name.
    """

    speeds_m_s: Any
    frequencies_rad_s: Any
    damping_ratio: Any
    branch_labels: tuple
    flutter_speed_m_s: float | None = None
    flutter_frequency_rad_s: float | None = None
    label: str = ""

    def __post_init__(self):
        v = _array(self, "speeds_m_s", ndim=1)
        _array(self, "frequencies_rad_s", ndim=2)
        _array(self, "damping_ratio", ndim=2)
        n_b = len(_strings(self, "branch_labels"))
        _shape(self, "frequencies_rad_s", (v.size, n_b), "(n_speeds, n_branches)")
        _shape(self, "damping_ratio", (v.size, n_b), "(n_speeds, n_branches)")
        _float(self, "flutter_speed_m_s")
        _float(self, "flutter_frequency_rad_s")

    @classmethod
    def from_sweep(cls, sweep, label: str = "") -> FlutterBranches:
        """From any sweep result with the attributes of ``aeroservo.linear.FlutterResult``
        (``speeds_m_s``, ``frequencies_rad_s``, ``damping_ratio``, ``branch_labels``,
        ``flutter_speed_m_s``, ``flutter_frequency_rad_s``); read by name, not imported.

        Examples
        --------
        >>> import numpy as np
        >>> from types import SimpleNamespace
        >>> from aeroservo.report.model import FlutterBranches
        >>> sweep = SimpleNamespace(speeds_m_s=np.array([60.0, 90.0]),
        ...     frequencies_rad_s=np.array([[19.0], [19.2]]),
        ...     damping_ratio=np.array([[0.02], [-0.01]]),
        ...     branch_labels=("torsion",), flutter_speed_m_s=80.0, flutter_frequency_rad_s=19.1)
        >>> FlutterBranches.from_sweep(sweep, label="open loop").flutter_speed_m_s
        80.0
        """
        try:
            return cls(
                sweep.speeds_m_s,
                sweep.frequencies_rad_s,
                sweep.damping_ratio,
                tuple(sweep.branch_labels),
                sweep.flutter_speed_m_s,
                sweep.flutter_frequency_rad_s,
                label,
            )
        except AttributeError as exc:
            raise ReportError(f"FlutterBranches.from_sweep: not a sweep result ({exc})") from None


@dataclasses.dataclass(frozen=True, eq=False)
class RootLocusData:
    """Eigenvalues of the designed loop as the gain is scaled (scale 1 = the design).

    Attributes
    ----------
    scales : ndarray, shape (n_scales,)
        Gain scale factors [1] (0 = open loop).
    eigenvalues : ndarray of complex, shape (n_scales, n_branches)
        Closed-loop eigenvalues: s-plane [1/s] when ``dt_s`` is 0, else z-plane [1].
    dt_s : float
        Sample time of a discrete locus [s] (0: continuous); discrete eigenvalues are drawn
        in the s-plane as ln(z)/dt.
    speed_m_s : float
    branch_labels : tuple of str (empty: unnamed)
    """

    scales: Any
    eigenvalues: Any
    dt_s: float = 0.0
    speed_m_s: float = math.nan
    branch_labels: tuple = ()

    def __post_init__(self):
        k = _array(self, "scales", ndim=1)
        z = _array(self, "eigenvalues", ndim=2, dtype=complex)
        _shape(self, "eigenvalues", (k.size, z.shape[1]), "(n_scales, n_branches)")
        _float(self, "dt_s", optional=False)
        _float(self, "speed_m_s", optional=False)
        names = _strings(self, "branch_labels")
        if names and len(names) != z.shape[1]:
            raise ReportError(
                f"RootLocusData.branch_labels: {len(names)} names for {z.shape[1]} branches"
            )

    @classmethod
    def from_locus(cls, locus, *, speed_m_s: float = math.nan, keep=None) -> RootLocusData:
        """From any locus with the attributes of ``aeroservo.linear.RootLocus`` (``scales``,
        ``branches.eigenvalues``, ``branches.dt_s``); ``keep`` selects branches (indices or a
        boolean mask over them), e.g. the aeroelastic ones of a large model.

        Examples
        --------
        >>> import numpy as np
        >>> from types import SimpleNamespace
        >>> from aeroservo.report.model import RootLocusData
        >>> branches = SimpleNamespace(eigenvalues=np.array([[0.99, 0.5], [0.98, 0.4]]), dt_s=0.005)
        >>> locus = SimpleNamespace(scales=np.array([0.0, 1.0]), branches=branches)
        >>> RootLocusData.from_locus(locus, keep=[0]).eigenvalues.shape
        (2, 1)
        """
        try:
            eig = np.asarray(locus.branches.eigenvalues)
            dt = locus.branches.dt_s or 0.0
            scales = locus.scales
        except AttributeError as exc:
            raise ReportError(f"RootLocusData.from_locus: not a root locus ({exc})") from None
        if keep is not None:
            eig = eig[:, np.asarray(keep)]
        return cls(scales, eig, dt_s=dt, speed_m_s=speed_m_s)

    def s_plane(self) -> np.ndarray:
        """The eigenvalues as continuous-time equivalents [1/s], shape (n_scales, n_branches).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.report.model import RootLocusData
        >>> z = np.exp(np.array([[-1 + 19j]]) * 0.005)
        >>> np.round(RootLocusData([1.0], z, dt_s=0.005).s_plane(), 6)
        array([[-1.+19.j]])
        """
        if self.dt_s == 0.0:
            return self.eigenvalues
        with np.errstate(divide="ignore"):
            return np.log(self.eigenvalues.astype(complex)) / self.dt_s


@dataclasses.dataclass(frozen=True, eq=False)
class SynthesisStart:
    """One start of the fixed-structure synthesis: what IPOPT said of it.

    Attributes
    ----------
    start : int
        Its index.
    status : str
        IPOPT's return status (``"Solve_Succeeded"``, ...).
    converged : bool
        A converged status and a constraint violation below 1 (the Lyapunov residual against
        its slack: the solve's Gramian proves the decay rate).
    iterations : int or None
    constraint_violation : float or None
    objective : float or None
        Mean shifted H2 norm squared at its end point (None: infeasible).
    kept : bool
        The law the design returned came from this start.
    from_start : bool
        IPOPT's end point missed the decay rate: the start itself was kept.
    seconds : float or None
    """

    start: int
    status: str
    converged: bool
    iterations: int | None = None
    constraint_violation: float | None = None
    objective: float | None = None
    kept: bool = False
    from_start: bool = False
    seconds: float | None = None

    def __post_init__(self):
        _set(self, "start", int(self.start))
        _set(self, "status", str(self.status))
        for name in ("constraint_violation", "objective", "seconds"):
            _float(self, name)
        if self.iterations is not None:
            _set(self, "iterations", int(self.iterations))


@dataclasses.dataclass(frozen=True, eq=False)
class AttachedFigure:
    """A figure another layer drew (a PNG), embedded in the HTML (a data URI) and written
    beside it as ``file_name``.

    Attributes
    ----------
    title : str
    file_name : str
        The PNG beside the report (the HTML links it).
    png_base64 : str
        The PNG itself, base64 (so the JSON twin renders the same report).
    caption : str
    """

    title: str
    file_name: str
    png_base64: str
    caption: str = ""

    def __post_init__(self):
        import base64
        import binascii

        try:
            head = base64.b64decode(self.png_base64[:24], validate=True)
        except (binascii.Error, ValueError, TypeError):
            head = b""
        if not head.startswith(b"\x89PNG"):
            raise ReportError(f"AttachedFigure.png_base64 ({self.title!r}): not a base64 PNG")

    @classmethod
    def from_png(cls, title: str, file_name: str, png: bytes, caption: str = "") -> AttachedFigure:
        """From the PNG's bytes.

        Examples
        --------
        >>> from aeroservo.report.model import AttachedFigure
        >>> png = bytes([137, 80, 78, 71, 13, 10, 26, 10]) + bytes(16)  # a PNG signature
        >>> AttachedFigure.from_png("toy", "toy.png", png).png_base64[:8]
        'iVBORw0K'
        """
        import base64

        return cls(title, file_name, base64.b64encode(png).decode("ascii"), caption)


@dataclasses.dataclass(frozen=True, eq=False)
class MarginsVsSpeed:
    """Stability margins with the loop broken at the actuator input, versus speed.

    Attributes
    ----------
    speeds_m_s : ndarray, shape (n_speeds,)
    gain_margin_db : ndarray, shape (n_speeds,)
        Classical gain margin (the smaller side of a two-sided margin) [dB]; inf if none.
    phase_margin_deg : ndarray, shape (n_speeds,)
        Classical phase margin [deg].
    disk_margin : ndarray, shape (n_speeds,)
        Balanced disk margin alpha [1].
    disk_gain_margin_db, disk_phase_margin_deg : ndarray, shape (n_speeds,) or None
        The gain and phase variations the disk guarantees [dB] / [deg].
    required_gain_margin_db, required_phase_margin_deg : float or None
        Requirement lines drawn on the figure (e.g. 6 dB / 45 deg, MIL-F-9490D).
    multiloop_disk_margin, multiloop_disk_gain_margin_db : ndarray, shape (n_speeds,) or None
    multiloop_disk_phase_margin_deg : ndarray, shape (n_speeds,) or None
        The multiloop disk margin at the sensors (every sensor perturbed at once,
        independently): alpha [1] and its simultaneous gain / phase variations [dB] / [deg].
    """

    speeds_m_s: Any
    gain_margin_db: Any
    phase_margin_deg: Any
    disk_margin: Any
    disk_gain_margin_db: Any = None
    disk_phase_margin_deg: Any = None
    required_gain_margin_db: float | None = None
    required_phase_margin_deg: float | None = None
    multiloop_disk_margin: Any = None
    multiloop_disk_gain_margin_db: Any = None
    multiloop_disk_phase_margin_deg: Any = None

    def __post_init__(self):
        v = _array(self, "speeds_m_s", ndim=1)
        for name in ("gain_margin_db", "phase_margin_deg", "disk_margin"):
            _array(self, name, ndim=1)
            _shape(self, name, (v.size,), "(n_speeds,)")
        for name in (
            "disk_gain_margin_db",
            "disk_phase_margin_deg",
            "multiloop_disk_margin",
            "multiloop_disk_gain_margin_db",
            "multiloop_disk_phase_margin_deg",
        ):
            _array(self, name, ndim=1, optional=True)
            _shape(self, name, (v.size,), "(n_speeds,)")
        _float(self, "required_gain_margin_db")
        _float(self, "required_phase_margin_deg")


@dataclasses.dataclass(frozen=True, eq=False)
class EnvelopeCurve:
    """The envelope certificate's every-mode minimum damping ratio versus speed.

    Attributes
    ----------
    speeds_m_s, min_damping_ratio : ndarray, shape (n_speeds,)
        Certified speeds [m/s] and the minimum damping ratio there [1].
    required_damping_ratio : float or None
        Requirement line [1].
    design_speeds_m_s, band_edges_m_s : ndarray
        Marked on the figure [m/s].
    absolute_flutter_speed_m_s, robust_flutter_speed_m_s : float or None
        First instability, first margin shortfall [m/s] (None: none in the envelope).
    """

    speeds_m_s: Any
    min_damping_ratio: Any
    required_damping_ratio: float | None = None
    design_speeds_m_s: Any = ()
    band_edges_m_s: Any = ()
    absolute_flutter_speed_m_s: float | None = None
    robust_flutter_speed_m_s: float | None = None

    def __post_init__(self):
        v = _array(self, "speeds_m_s", ndim=1)
        _array(self, "min_damping_ratio", ndim=1)
        _shape(self, "min_damping_ratio", (v.size,), "(n_speeds,)")
        _array(self, "design_speeds_m_s", ndim=1)
        _array(self, "band_edges_m_s", ndim=1)
        for name in (
            "required_damping_ratio",
            "absolute_flutter_speed_m_s",
            "robust_flutter_speed_m_s",
        ):
            _float(self, name)


@dataclasses.dataclass(frozen=True, eq=False)
class LoopResponse:
    """The loop broken at the actuator, ``L(e^{j omega dt})``, at one speed.

    Attributes
    ----------
    speed_m_s : float
    omega_rad_s : ndarray, shape (n,)
        Increasing frequencies [rad/s].
    loop_real, loop_imag : ndarray, shape (n,)
        ``L`` (negative-feedback convention: closed loop ``1 + L``).
    disk_margin : float or None
        Balanced disk margin alpha [1] (its disk drawn on the Nyquist plot).
    required_gain_margin_db, required_phase_margin_deg : float or None
        The Nichols exclusion zone [dB], [deg].
    """

    speed_m_s: float
    omega_rad_s: Any
    loop_real: Any
    loop_imag: Any
    disk_margin: float | None = None
    required_gain_margin_db: float | None = None
    required_phase_margin_deg: float | None = None

    def __post_init__(self):
        w = _array(self, "omega_rad_s", ndim=1)
        for name in ("loop_real", "loop_imag"):
            _array(self, name, ndim=1)
            _shape(self, name, (w.size,), "(n_omega,)")
        for name in (
            "speed_m_s",
            "disk_margin",
            "required_gain_margin_db",
            "required_phase_margin_deg",
        ):
            _float(self, name)


@dataclasses.dataclass(frozen=True, eq=False)
class VerificationRun:
    """One nonlinear verification march beside the linear closed-loop prediction."""

    #: Run label (``"125 m/s, 1-cos gust"``).
    name: str
    #: Freestream speed of the march [m/s].
    speed_m_s: float
    #: Sample times of every history, shape (n_steps,) [s].
    time_s: Any
    #: Signal name -> linear closed-loop prediction, SI, each shape (n_steps,); a signal may
    #: be in one of ``linear`` and ``nonlinear`` only.
    linear: Mapping[str, Any]
    #: Signal name -> history of the nonlinear march, SI, each shape (n_steps,).
    nonlinear: Mapping[str, Any]
    #: What excited the run (``"tip twist kick 0.5 deg"``, ``"von Karman, sigma 1 m/s"``).
    disturbance: str = ""
    #: Damping of the dominant mode predicted by the linear model [1].
    linear_damping_ratio: float | None = None
    #: Damping of the dominant mode fitted to the march [1].
    nonlinear_damping_ratio: float | None = None
    #: Fitted frequency of the dominant mode [rad/s].
    frequency_rad_s: float | None = None
    #: Whether the run met its requirements (None: not judged).
    passed: bool | None = None
    #: Units of signals outside the project's vocabulary.
    units: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        _float(self, "speed_m_s", optional=False)
        t = _array(self, "time_s", ndim=1)
        _set(self, "units", dict(self.units))
        for side in ("linear", "nonlinear"):
            histories = {}
            for sig, values in dict(getattr(self, side)).items():
                arr = np.array(values, dtype=float)
                if arr.shape != t.shape:
                    raise ReportError(
                        f"VerificationRun.{side}[{sig!r}]: shape {arr.shape} does not match "
                        f"time_s {t.shape}"
                    )
                unit_of(sig, self.units)
                arr.setflags(write=False)
                histories[str(sig)] = arr
            _set(self, side, histories)
        if not self.linear and not self.nonlinear:
            raise ReportError(f"VerificationRun {self.name!r}: no signals in linear or nonlinear")
        for name in ("linear_damping_ratio", "nonlinear_damping_ratio", "frequency_rad_s"):
            _float(self, name)
        if self.passed is not None:
            _set(self, "passed", bool(self.passed))

    @property
    def signal_names(self) -> tuple[str, ...]:
        """Signals in either history, linear ones first, in their given order.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.report.model import VerificationRun
        >>> t = np.linspace(0.0, 1.0, 3)
        >>> run = VerificationRun("kick", 90.0, t, linear={"tip_twist_rad": t},
        ...     nonlinear={"tip_twist_rad": t, "aileron_deflection_rad": t})
        >>> run.signal_names
        ('tip_twist_rad', 'aileron_deflection_rad')
        """
        return tuple(dict.fromkeys([*self.linear, *self.nonlinear]))


@dataclasses.dataclass(frozen=True, eq=False)
class GustRMS:
    """RMS responses to one gust case, open loop beside closed loop."""

    #: The gust (``"von Karman, sigma 1 m/s, L 762 m, seed 3"``).
    case: str
    #: Freestream speed of the gust runs [m/s].
    speed_m_s: float
    #: Names of the signals compared (tuple of str, length n_signals).
    signals: tuple
    #: Open-loop RMS about the equilibrium, SI, shape (n_signals,).
    open_loop_rms: Any
    #: Closed-loop RMS about the equilibrium, SI, shape (n_signals,).
    closed_loop_rms: Any
    #: ``"nonlinear march"`` or ``"linear model"``.
    source: str = "nonlinear march"
    #: Units of signals outside the project's vocabulary.
    units: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        _float(self, "speed_m_s", optional=False)
        _set(self, "units", dict(self.units))
        names = _strings(self, "signals")
        for sig in names:
            unit_of(sig, self.units)
        for name in ("open_loop_rms", "closed_loop_rms"):
            _array(self, name, ndim=1)
            _shape(self, name, (len(names),), "(n_signals,)")

    def ratio(self) -> np.ndarray:
        """Closed-loop RMS over open-loop RMS [1] per signal (NaN where the open loop is 0).

        Examples
        --------
        >>> from aeroservo.report.model import GustRMS
        >>> gust = GustRMS("von Karman", 74.0, ("root_bending_moment_N_m",), [900.0], [630.0])
        >>> gust.ratio().tolist()
        [0.7]
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            out = self.closed_loop_rms / self.open_loop_rms
        return np.where(self.open_loop_rms == 0, np.nan, out)

    def change_percent(self) -> np.ndarray:
        """Closed-loop RMS change relative to open loop [%] (negative: reduced).

        Examples
        --------
        >>> from aeroservo.report.model import GustRMS
        >>> gust = GustRMS("von Karman", 74.0, ("root_bending_moment_N_m",), [900.0], [630.0])
        >>> [round(x, 6) for x in gust.change_percent().tolist()]
        [-30.0]
        """
        return 100.0 * (self.ratio() - 1.0)


@dataclasses.dataclass(frozen=True, eq=False)
class ActuatorUsage:
    """Peak aileron deflection and rate per verification run against the limits.

    Attributes
    ----------
    runs : tuple of str, length n_runs
    peak_deflection_rad : ndarray, shape (n_runs,)
    peak_rate_rad_s : ndarray, shape (n_runs,)
    deflection_limit_rad : float
    rate_limit_rad_s : float
    """

    runs: tuple
    peak_deflection_rad: Any
    peak_rate_rad_s: Any
    deflection_limit_rad: float
    rate_limit_rad_s: float

    def __post_init__(self):
        n = len(_strings(self, "runs"))
        for name in ("peak_deflection_rad", "peak_rate_rad_s"):
            _array(self, name, ndim=1)
            _shape(self, name, (n,), "(n_runs,)")
        for name in ("deflection_limit_rad", "rate_limit_rad_s"):
            _float(self, name, optional=False)
            if not getattr(self, name) > 0.0:
                raise ReportError(f"ActuatorUsage.{name}: must be > 0, got {getattr(self, name)}")

    def deflection_used(self) -> np.ndarray:
        """Peak deflection as a fraction of the limit [1].

        Examples
        --------
        >>> from aeroservo.report.model import ActuatorUsage
        >>> usage = ActuatorUsage(("kick",), [0.085], [0.34], 0.17, 1.7)
        >>> usage.deflection_used().tolist()
        [0.5]
        """
        return np.abs(self.peak_deflection_rad) / self.deflection_limit_rad

    def rate_used(self) -> np.ndarray:
        """Peak rate as a fraction of the limit [1].

        Examples
        --------
        >>> from aeroservo.report.model import ActuatorUsage
        >>> usage = ActuatorUsage(("kick",), [0.085], [0.34], 0.17, 1.7)
        >>> [round(x, 6) for x in usage.rate_used().tolist()]
        [0.2]
        """
        return np.abs(self.peak_rate_rad_s) / self.rate_limit_rad_s


@dataclasses.dataclass(frozen=True, eq=False)
class Report:
    """Everything the clearance report shows; every section optional."""

    #: Heading of the report.
    title: str = "Clearance report"
    #: Name of the wing case the report is about.
    case_name: str = ""
    #: ISO 8601 time stamp (the writer does not invent one).
    created_utc: str = ""
    #: A paragraph written by the workflow (what was designed, how).
    summary: str = ""
    #: The design spec as loaded (JSON-compatible values).
    spec: Mapping[str, Any] | None = None
    #: The design plant's section (signals, sample time, reductions).
    plant: PlantSummary | None = None
    #: The designed law's section.
    controller: ControllerSummary | None = None
    #: The requirement table, tuple of :class:`Requirement`.
    requirements: tuple = ()
    #: V-g and V-omega branches of the open loop.
    open_loop_flutter: FlutterBranches | None = None
    #: V-g and V-omega branches with the designed law closed.
    closed_loop_flutter: FlutterBranches | None = None
    #: Gain-scaled root loci, tuple of :class:`RootLocusData`.
    root_loci: tuple = ()
    #: Stability margins versus speed.
    margins: MarginsVsSpeed | None = None
    #: The envelope certificate's minimum damping curve.
    envelope: EnvelopeCurve | None = None
    #: The loop at the actuator (Bode, Nyquist, Nichols).
    loop: LoopResponse | None = None
    #: Nonlinear verification marches, tuple of :class:`VerificationRun`.
    runs: tuple = ()
    #: Gust RMS comparisons, tuple of :class:`GustRMS`.
    gust_rms: tuple = ()
    #: Peak aileron deflection and rate against the limits.
    actuator: ActuatorUsage | None = None
    #: Wall time per stage, in order (``{"design": 41.2, "verify": 95.0}``) [s].
    stage_seconds: Mapping[str, float] = dataclasses.field(default_factory=dict)
    #: Findings the workflow wants in the summary (``"aileron authority: ..."``).
    notes: tuple = ()
    #: The synthesis's starts (IPOPT's status, iterations, constraint violation), tuple of
    #: :class:`SynthesisStart`.
    synthesis: tuple = ()
    #: Figures drawn elsewhere (the Monte Carlo histogram, the gust ladder), tuple of
    #: :class:`AttachedFigure`.
    attached_figures: tuple = ()

    def __post_init__(self):
        if self.spec is not None and not isinstance(self.spec, Mapping):
            raise ReportError(f"Report.spec: expected a mapping, got {type(self.spec).__name__}")
        _optional(self, "plant", PlantSummary)
        _optional(self, "controller", ControllerSummary)
        _optional(self, "open_loop_flutter", FlutterBranches)
        _optional(self, "closed_loop_flutter", FlutterBranches)
        _optional(self, "margins", MarginsVsSpeed)
        _optional(self, "envelope", EnvelopeCurve)
        _optional(self, "loop", LoopResponse)
        _optional(self, "actuator", ActuatorUsage)
        _tuple_of(self, "requirements", Requirement)
        _tuple_of(self, "root_loci", RootLocusData)
        _tuple_of(self, "runs", VerificationRun)
        _tuple_of(self, "gust_rms", GustRMS)
        _tuple_of(self, "synthesis", SynthesisStart)
        _tuple_of(self, "attached_figures", AttachedFigure)
        _strings(self, "notes")
        stages = {}
        for stage, seconds in dict(self.stage_seconds).items():
            try:
                stages[str(stage)] = float(seconds)
            except (TypeError, ValueError):
                raise ReportError(
                    f"Report.stage_seconds[{stage!r}]: expected seconds, got {seconds!r}"
                ) from None
        _set(self, "stage_seconds", stages)

    @property
    def verdict(self) -> str:
        """``"FAIL"`` if any requirement failed; ``"PASS"`` if all were evaluated and met;
        ``"INCOMPLETE"`` if none failed but some were not evaluated, or there are none.

        Examples
        --------
        >>> from aeroservo.report.model import Report, requirement
        >>> met = requirement("gain margin", achieved=7.0, required=6.0, unit="dB")
        >>> open_ = requirement("phase margin", achieved=None, required=45.0, unit="deg")
        >>> Report(requirements=(met,)).verdict, Report(requirements=(met, open_)).verdict
        ('PASS', 'INCOMPLETE')
        """
        states = [r.passed for r in self.requirements]
        if any(s is False for s in states):
            return "FAIL"
        if states and all(s is True for s in states):
            return "PASS"
        return "INCOMPLETE"

    def missing(self) -> list[str]:
        """One sentence per section that has no data (shown in the report's summary).

        Examples
        --------
        >>> from aeroservo.report.model import Report
        >>> len(Report().missing()) > 0   # an empty report misses every section
        True
        """
        checks = [
            (self.spec is None, "design spec"),
            (self.plant is None, "design plant and reduction"),
            (self.controller is None, "controller gains"),
            (not self.requirements, "requirement table"),
            (self.open_loop_flutter is None, "open-loop flutter boundary"),
            (self.closed_loop_flutter is None, "closed-loop flutter boundary"),
            (not self.root_loci, "root locus of the designed loop"),
            (self.margins is None, "stability margins versus speed"),
            (not self.runs, "nonlinear verification runs"),
            (not self.gust_rms, "gust response (RMS open vs closed loop)"),
            (self.actuator is None, "actuator usage"),
            (not self.stage_seconds, "run times"),
        ]
        return [what for absent, what in checks if absent]
