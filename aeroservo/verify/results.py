"""The data model of a verification: gust cases, runs, their checks and the whole result.

:class:`GustCase` (a gust run's field and requirements), :class:`RunCheck` (one requirement
on one run), :class:`RunResult` (one march beside its linear prediction) and
:class:`VerificationResult` (all runs of :func:`aeroservo.verify.runs.verify_controller`),
with their JSON forms. SI units.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError
from aeroservo.verify.stats import rms

__all__ = [
    "GUST_DELAY_STEPS",
    "GUST_KINDS",
    "GUST_SIGNALS",
    "HISTORY_SIGNALS",
    "GustCase",
    "RunCheck",
    "RunResult",
    "VerificationResult",
    "failed_run",
]

#: Signals overlaid linear / nonlinear (deviations from the equilibrium, SI).
HISTORY_SIGNALS = (
    signals.TIP_TWIST,
    signals.TIP_BENDING,
    signals.ROOT_BENDING_MOMENT,
    signals.AILERON_DEFLECTION,
)
#: Signals whose RMS the gust runs compare.
GUST_SIGNALS = (signals.TIP_TWIST, signals.TIP_BENDING, signals.ROOT_BENDING_MOMENT)
#: Gust kinds accepted by :class:`GustCase`.
GUST_KINDS = ("von_karman", "one_minus_cosine")
#: The gust reaches the wing after this many steps, so each gust run's first samples are the
#: undisturbed equilibrium (the reference of its RMS).
GUST_DELAY_STEPS = 2


@dataclasses.dataclass(frozen=True)
class GustCase:
    """A gust run at one speed, open and closed loop in the same seeded field.

    Attributes
    ----------
    speed_m_s : float
    kind : {"von_karman", "one_minus_cosine"}
    intensity_m_s : float
        RMS ``sigma`` of the turbulence, or the 1-cos peak ``U_ds`` [m/s].
    length_m : float
        Turbulence length scale ``L``, or the 1-cos gradient distance ``H`` [m].
    seed : int
        Seed of the turbulence's phases.
    duration_s : float
        Length of the gust runs [s].
    min_rbm_rms_reduction : float, optional
        Required reduction of the RMS root bending moment, closed vs open loop (0.2: 20 %).
    max_tip_twist_rms_ratio : float, optional
        Largest RMS tip twist allowed closed loop, as a ratio to open loop (1: no rise).
    """

    speed_m_s: float
    kind: str = "von_karman"
    intensity_m_s: float = 1.0
    length_m: float = 100.0
    seed: int = 1
    duration_s: float = 2.0
    min_rbm_rms_reduction: float | None = None
    max_tip_twist_rms_ratio: float | None = None

    def __post_init__(self):
        if self.kind not in GUST_KINDS:
            raise CaseError(f"GustCase.kind = {self.kind!r}: choose from {list(GUST_KINDS)}")
        for name in ("speed_m_s", "length_m", "duration_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise CaseError(f"GustCase.{name} = {value!r}: must be a finite number > 0")
        if not (math.isfinite(self.intensity_m_s)):
            raise CaseError(f"GustCase.intensity_m_s = {self.intensity_m_s!r}: must be finite")
        r = self.min_rbm_rms_reduction
        if r is not None and not (0 <= r < 1):
            raise CaseError(f"GustCase.min_rbm_rms_reduction = {r!r}: must be in [0, 1)")
        r = self.max_tip_twist_rms_ratio
        if r is not None and not (isinstance(r, (int, float)) and math.isfinite(r) and r > 0):
            raise CaseError(f"GustCase.max_tip_twist_rms_ratio = {r!r}: must be a number > 0")

    def field(self, dt_s: float):
        """The gust field (starts ``GUST_DELAY_STEPS`` steps after the release)."""
        from aeroservo.aero.gusts import OneMinusCosine, VonKarmanTurbulence

        start = GUST_DELAY_STEPS * dt_s
        if self.kind == "von_karman":
            return VonKarmanTurbulence(
                sigma_m_s=float(self.intensity_m_s),
                length_scale_m=float(self.length_m),
                speed_m_s=float(self.speed_m_s),
                seed=int(self.seed),
                duration_s=float(self.duration_s) + 2.0,
                start_s=start,
            )
        return OneMinusCosine(
            gradient_length_m=float(self.length_m),
            amplitude_m_s=float(self.intensity_m_s),
            speed_m_s=float(self.speed_m_s),
            start_s=start,
        )

    def describe(self) -> str:
        if self.kind == "von_karman":
            return (
                f"von Kármán turbulence sigma {self.intensity_m_s:g} m/s, L {self.length_m:g} m,"
                f" seed {self.seed}"
            )
        return f"1-cos gust U_ds {self.intensity_m_s:g} m/s, H {self.length_m:g} m"


@dataclasses.dataclass(frozen=True)
class RunCheck:
    """One requirement evaluated on one run (``passed`` None: not evaluated)."""

    name: str
    achieved: float | None
    required: float
    unit: str
    sense: str
    passed: bool | None
    reason: str = ""


@dataclasses.dataclass(frozen=True, eq=False)
class RunResult:
    """One nonlinear march (closed loop, or open loop beside it) and its linear prediction.

    Attributes
    ----------
    name : str
        Entity name, e.g. ``"kick_100mps_closed"`` (the netCDF file stem and Rerun path).
    speed_m_s, alpha_rad, dt_s : float
    loop : {"closed", "open"}
    disturbance : str
    time_s : ndarray
    nonlinear, linear : dict of str -> ndarray
        :data:`HISTORY_SIGNALS` as deviations from the equilibrium (SI); ``linear`` is the
        linear model marched from the same start with the same gust.
    nonlinear_damping_ratio, nonlinear_frequency_rad_s : float or None
        Identified from the march's tip twist (kick runs) with every mode free
        (:func:`aeroservo.verify.fit.free_fit`): the least-damped oscillatory mode carrying
        >= 5 % of the response's energy.
    linear_damping_ratio, linear_frequency_rad_s : float or None
        The linear loop's aeroelastic eigenvalue paired with that mode after the fit
        (:func:`aeroservo.verify.fit.pair_modes`; None: no predicted pole near it).
    peak, rms : dict of str -> float
        Of each history signal (deviation) and of ``aileron_rate_rad_s``.
    max_aileron_command_rad, max_aileron_rad, max_aileron_rate_rad_s : float
    completed : bool
        False when the march stopped (out of the model's range).
    checks : tuple of RunCheck
    fitted_modes : tuple of dict
        The identified modes carrying >= 5 % of the response: the reported (least-damped)
        one, then the others by energy (``select`` "reported", "dominant" for the most
        energetic if it is another, "other"); keys ``nonlinear_damping_ratio``,
        ``frequency_rad_s``, ``energy_share`` and the paired prediction's
        ``linear_damping_ratio``, ``linear_frequency_rad_s``, ``pair_distance`` (None when
        unpaired).
    fit_residual : float or None
        RMS residual of the free fit over the RMS of the tip twist [1].
    identified : bool or None
        The free fit met its residual bound and its order-spread bound (None: not fitted, e.g.
        a gust run). A run that is not identified is not passed.
    fit_note : str
        Why the fit is not identified (the bound missed), else "".
    path : Path or None
        The run's netCDF file.
    seconds : float
    """

    name: str
    speed_m_s: float
    alpha_rad: float
    dt_s: float
    loop: str
    disturbance: str
    time_s: np.ndarray
    nonlinear: dict
    linear: dict
    nonlinear_damping_ratio: float | None
    nonlinear_frequency_rad_s: float | None
    linear_damping_ratio: float | None
    linear_frequency_rad_s: float | None
    peak: dict
    rms: dict
    max_aileron_command_rad: float
    max_aileron_rad: float
    max_aileron_rate_rad_s: float
    completed: bool
    stop_reason: str
    checks: tuple = ()
    fitted_modes: tuple = ()
    path: Path | None = None
    seconds: float = 0.0
    fit_residual: float | None = None
    identified: bool | None = None
    fit_note: str = ""

    @property
    def passed(self) -> bool | None:
        """All evaluated checks met (None: nothing evaluated, e.g. an open-loop run)."""
        evaluated = [c.passed for c in self.checks if c.passed is not None]
        if not evaluated:
            return None
        return all(evaluated)

    @property
    def reasons(self) -> list[str]:
        return [f"{c.name}: {c.reason}" for c in self.checks if c.passed is False]

    def to_json(self) -> dict:
        def f(x):
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "name": self.name,
            "speed_m_s": self.speed_m_s,
            "loop": self.loop,
            "disturbance": self.disturbance,
            "linear_damping_ratio": f(self.linear_damping_ratio),
            "nonlinear_damping_ratio": f(self.nonlinear_damping_ratio),
            "frequency_rad_s": f(self.nonlinear_frequency_rad_s),
            "linear_frequency_rad_s": f(self.linear_frequency_rad_s),
            "max_aileron_deg": math.degrees(self.max_aileron_rad),
            "max_aileron_command_deg": math.degrees(self.max_aileron_command_rad),
            "max_aileron_rate_deg_s": math.degrees(self.max_aileron_rate_rad_s),
            "peak": {k: f(v) for k, v in self.peak.items()},
            "rms": {k: f(v) for k, v in self.rms.items()},
            "completed": self.completed,
            "passed": self.passed,
            "reasons": self.reasons,
            "fitted_modes": [{k: _json_value(v) for k, v in m.items()} for m in self.fitted_modes],
            "fit_residual": f(self.fit_residual),
            "identified": self.identified,
            "fit_note": self.fit_note,
            "netcdf": None if self.path is None else str(self.path),
            "seconds": self.seconds,
        }


@dataclasses.dataclass(frozen=True, eq=False)
class VerificationResult:
    """All runs of a verification.

    Attributes
    ----------
    case_name : str
    controller : dict
        ``controller.describe()``.
    actuator : dict
    speeds_m_s : ndarray
    runs : tuple of RunResult
        Kick runs (closed, then open loop) per speed, then the gust runs.
    gust_cases : tuple of GustCase
    eigenvalues : dict
        Per speed (key: speed): ``open`` / ``closed`` aeroelastic eigenvalues ``s`` [1/s].
    seconds : float
    aileron_limits : (float, float)
        Deflection [rad] and rate [rad/s] limits of the actuator flown.
    rerun_path : Path or None
    root_loci : tuple of aeroservo.report.RootLocusData
        The designed loop's root locus per verification speed (``root_locus_scales``).
    executor : str
        Where the marches ran.
    """

    case_name: str
    controller: dict
    actuator: dict
    speeds_m_s: np.ndarray
    runs: tuple
    gust_cases: tuple
    eigenvalues: dict
    seconds: float
    aileron_limits: tuple = (math.nan, math.nan)
    rerun_path: Path | None = None
    root_loci: tuple = ()
    executor: str = "serial (in process)"

    @property
    def closed_loop_runs(self) -> tuple:
        return tuple(r for r in self.runs if r.loop == "closed")

    @property
    def all_passed(self) -> bool:
        evaluated = [r.passed for r in self.closed_loop_runs if r.passed is not None]
        return bool(evaluated) and all(evaluated)

    def gust_pairs(self) -> list[tuple[GustCase, RunResult, RunResult]]:
        """``(gust case, open-loop run, closed-loop run)`` per gust case."""
        out = []
        for i, g in enumerate(self.gust_cases):
            tag = f"gust{i + 1}"
            o = [r for r in self.runs if r.name.startswith(tag + "_") and r.loop == "open"]
            c = [r for r in self.runs if r.name.startswith(tag + "_") and r.loop == "closed"]
            if o and c:
                out.append((g, o[0], c[0]))
        return out

    def to_json(self) -> dict:
        return {
            "case": self.case_name,
            "controller": self.controller,
            "actuator": self.actuator,
            "speeds_m_s": [float(v) for v in self.speeds_m_s],
            "runs": [r.to_json() for r in self.closed_loop_runs],
            "open_loop_runs": [r.to_json() for r in self.runs if r.loop == "open"],
            "all_passed": self.all_passed,
            "gust_rms": self.gust_rms_json(),
            "root_loci": [_locus_json(r) for r in self.root_loci],
            "executor": self.executor,
            "seconds": self.seconds,
            "rerun": None if self.rerun_path is None else str(self.rerun_path),
        }

    def gust_rms_json(self) -> list[dict]:
        """Per gust case: RMS about the equilibrium of :data:`GUST_SIGNALS`, open and closed
        loop, from the nonlinear march and from the linear model in the same field, and the
        ratios closed / open (SI; ``rbm_rms_reduction`` = 1 - the march's RBM ratio)."""
        out = []
        for g, o, c in self.gust_pairs():
            row: dict = {"speed_m_s": g.speed_m_s, "gust": g.describe(), "seed": g.seed}
            for source, attr in (("nonlinear", "nonlinear"), ("linear", "linear")):
                ho, hc = getattr(o, attr), getattr(c, attr)
                names = [n for n in GUST_SIGNALS if n in ho and n in hc]
                ro = {n: rms(ho[n]) for n in names}
                rc = {n: rms(hc[n]) for n in names}
                row[source] = {
                    "rms_open": ro,
                    "rms_closed": rc,
                    "ratio": {n: (rc[n] / ro[n] if ro[n] > 0 else None) for n in names},
                }
            ratio = row["nonlinear"]["ratio"].get(signals.ROOT_BENDING_MOMENT)
            row["rbm_rms_reduction"] = None if ratio is None else 1.0 - ratio
            row["tip_twist_rms_ratio"] = row["nonlinear"]["ratio"].get(signals.TIP_TWIST)
            out.append(row)
        return out


def _locus_json(locus) -> dict:
    s = np.asarray(locus.s_plane())
    return {
        "speed_m_s": float(locus.speed_m_s),
        "scales": [float(k) for k in locus.scales],
        "eigenvalues_1_s": {"real": s.real.tolist(), "imag": s.imag.tolist()},
    }


def _json_value(x):
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


def failed_run(name: str, speed: float, reason: str, loop: str = "closed") -> RunResult:
    """A run that could not be flown (listed as failed with the reason, never raised).

    Examples
    --------
    >>> run = failed_run("kick_170mps_closed", 170.0, "no static equilibrium: tip beyond range")
    >>> run.passed, run.completed
    (False, False)
    >>> run.reasons
    ['march completed: no static equilibrium: tip beyond range']
    """
    empty = np.zeros(0)
    return RunResult(
        name=name,
        speed_m_s=speed,
        alpha_rad=math.nan,
        dt_s=math.nan,
        loop=loop,
        disturbance="none",
        time_s=empty,
        nonlinear={},
        linear={},
        nonlinear_damping_ratio=None,
        nonlinear_frequency_rad_s=None,
        linear_damping_ratio=None,
        linear_frequency_rad_s=None,
        peak={},
        rms={},
        max_aileron_command_rad=0.0,
        max_aileron_rad=0.0,
        max_aileron_rate_rad_s=0.0,
        completed=False,
        stop_reason=reason,
        checks=(RunCheck("march completed", 0.0, 1.0, "1", ">=", False, reason),),
    )
