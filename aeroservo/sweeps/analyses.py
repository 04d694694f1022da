"""The analyses a sweep runs at each grid point, and the task function the workers execute.

Every analysis is a frozen dataclass of settings (SI units) with ``run(case, ...)`` returning
a small dict of plain values. A :class:`SweepTask` carries the point's case as TOML text and
the analysis: :func:`run_task` is a pure function of it, so any worker (or the client itself,
serially) computes the same result, and a lost task can simply be run again.

- :class:`FlutterAnalysis`: flutter and divergence boundary over speeds, open loop
  (:func:`aeroservo.aeroelastic.flutter.flutter_sweep`, ``method="uvlm"`` or ``"pk"``); one task
  per grid point.
- :class:`StaticAnalysis`: static equilibrium at each speed and the static aeroelastic
  stiffness, divergence where it reaches zero; one task per grid point.
- :class:`MarchAnalysis`: the nonlinear march (:func:`aeroservo.coupled.march.simulate`)
  summarised (growth rate, frequency, peak and RMS responses, aileron use); one task per
  grid point x speed x gust seed.
"""

from __future__ import annotations

import dataclasses
import math
import time
import tomllib
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from aeroservo.aero.gusts import make_gust
from aeroservo.aeroelastic.flutter import FLUTTER_METHODS, flutter_sweep
from aeroservo.config import case_from_dict
from aeroservo.controllers import Actuator, VelocityFeedback
from aeroservo.coupled.march import Disturbance, MarchSettings, simulate
from aeroservo.coupled.static import STATIC_METHODS, aeroelastic_stiffness, solve_static
from aeroservo.coupled.system import AeroelasticSystem
from aeroservo.coupled.trim import trim_alpha
from aeroservo.errors import AeroservoError, CaseError, DivergenceError, SolverError
from aeroservo.lti.tracking import drive_search, sign_change_search
from aeroservo.results import dominant_mode

__all__ = [
    "ANALYSES",
    "FlutterAnalysis",
    "MarchAnalysis",
    "StaticAnalysis",
    "SweepTask",
    "Variable",
    "analysis_from_dict",
    "case_from_toml",
    "run_task",
]

#: CLI gust names -> gust registry kinds (:data:`aeroservo.aero.gusts.GUSTS`), as ``simulate``.
GUST_KINDS = {
    "random": "random",
    "1-cos": "one_minus_cosine",
    "dryden": "dryden",
    "von-karman": "von_karman",
    "sharp-edged": "sharp_edged",
}
_CURVATURES = ("linear", "nonlinear")


@dataclasses.dataclass(frozen=True)
class Variable:
    """A result variable: its dimensions beyond the grid, unit and meaning."""

    dims: tuple[str, ...]
    units: str
    description: str
    dtype: str = "float"  # "float", "bool" or "str"


def case_from_toml(text: str, source: str = "sweep point"):
    """Validate a case given as TOML text (what a task carries) into a WingCase."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{source}: case TOML is not valid: {' '.join(str(exc).split())}") from None
    return case_from_dict(data, source)


def _speeds(speeds_m_s, *, at_least: int) -> tuple[float, ...]:
    speeds = tuple(float(v) for v in np.asarray(speeds_m_s, dtype=float).ravel())
    if len(speeds) < at_least or not all(math.isfinite(v) and v > 0 for v in speeds):
        raise CaseError(
            f"speeds_m_s = {list(speeds)!r}: need at least {at_least} finite speeds > 0 [m/s]"
        )
    if any(b <= a for a, b in zip(speeds, speeds[1:], strict=False)):
        raise CaseError(f"speeds_m_s = {list(speeds)!r}: speeds must increase strictly [m/s]")
    return speeds


def _check_angle(alpha_rad: float | None, trim_lift_N: float | None, needed: bool) -> None:
    if alpha_rad is not None and trim_lift_N is not None:
        raise CaseError("alpha_rad and trim_lift_N exclude each other; give one")
    if needed and alpha_rad is None and trim_lift_N is None:
        raise CaseError("give alpha_rad (--alpha-deg) or trim_lift_N (--trim-lift-N)")
    if alpha_rad is not None and not (
        math.isfinite(alpha_rad) and abs(alpha_rad) < math.radians(30)
    ):
        raise CaseError(f"alpha = {math.degrees(alpha_rad)!r} deg: allowed |alpha| < 30 deg")
    if trim_lift_N is not None and not math.isfinite(trim_lift_N):
        raise CaseError(f"trim lift = {trim_lift_N!r} N: must be finite")


def _nan(x) -> float:
    return float("nan") if x is None else float(x)


class _Analysis:
    """Shared behaviour: name, task axes, the spec as plain data."""

    name: ClassVar[str]
    #: dimensions of one task beyond the grid (each a coordinate of the analysis)
    task_dims: ClassVar[tuple[str, ...]] = ()

    def coords(self) -> dict[str, tuple]:
        return {"speed_m_s": self.speeds_m_s}

    def to_dict(self) -> dict[str, Any]:
        return {"analysis": self.name, **dataclasses.asdict(self)}

    def task_indices(self) -> list[tuple[int, ...]]:
        return [()]


@dataclasses.dataclass(frozen=True)
class FlutterAnalysis(_Analysis):
    """Open-loop flutter and divergence boundary over ``speeds_m_s`` at each grid point.

    Attributes
    ----------
    speeds_m_s : tuple of float
        Strictly increasing sweep speeds [m/s].
    method : {"uvlm", "pk"}
        Linearised vortex lattice (needs ``alpha_rad`` or ``trim_lift_N``) or strip p-k.
    alpha_rad, trim_lift_N : float, optional
        Fixed angle of attack [rad], or the lift [N] to re-trim to at each speed.
    curvature : {"linear", "nonlinear"}, optional
        Beam model of the equilibrium (None: the case's).
    speed_tol_m_s : float
        Bisection bracket of the flutter and divergence speeds [m/s].
    """

    name: ClassVar[str] = "flutter"
    speeds_m_s: tuple[float, ...]
    method: str = "uvlm"
    alpha_rad: float | None = None
    trim_lift_N: float | None = None
    curvature: str | None = None
    speed_tol_m_s: float = 0.1

    def __post_init__(self):
        object.__setattr__(self, "speeds_m_s", _speeds(self.speeds_m_s, at_least=2))
        if self.method not in FLUTTER_METHODS:
            raise CaseError(f"--method = {self.method!r}: choose from {list(FLUTTER_METHODS)}")
        _check_angle(self.alpha_rad, self.trim_lift_N, needed=self.method == "uvlm")
        if self.curvature is not None and self.curvature not in _CURVATURES:
            raise CaseError(f"curvature = {self.curvature!r}: choose from {list(_CURVATURES)}")
        if not (self.speed_tol_m_s > 0):
            raise CaseError(f"speed_tol_m_s = {self.speed_tol_m_s!r}: must be > 0 [m/s]")

    @staticmethod
    def variables() -> dict[str, Variable]:
        return {
            "flutter_speed_m_s": Variable((), "m/s", "flutter speed (NaN: none in the sweep)"),
            "flutter_frequency_rad_s": Variable((), "rad/s", "flutter frequency"),
            "divergence_speed_m_s": Variable((), "m/s", "static divergence speed (NaN: none)"),
            "alpha_rad": Variable(("speed_m_s",), "rad", "angle of attack (NaN for p-k)"),
            "frequency_rad_s": Variable(
                ("speed_m_s", "branch"), "rad/s", "natural frequency |s| of each tracked branch"
            ),
            "damping_ratio": Variable(
                ("speed_m_s", "branch"), "1", "damping ratio -Re s/|s| (positive: decaying)"
            ),
        }

    def run(self, case) -> dict[str, Any]:
        res = flutter_sweep(
            case,
            np.asarray(self.speeds_m_s),
            alpha_rad=self.alpha_rad,
            trim_lift_N=self.trim_lift_N,
            method=self.method,
            curvature=self.curvature,
            speed_tol_m_s=self.speed_tol_m_s,
        )
        return {
            "flutter_speed_m_s": _nan(res.flutter_speed_m_s),
            "flutter_frequency_rad_s": _nan(res.flutter_frequency_rad_s),
            "divergence_speed_m_s": _nan(res.divergence_speed_m_s),
            "alpha_rad": np.asarray(res.alpha_rad, dtype=float).tolist(),
            "frequency_rad_s": np.asarray(res.frequencies_rad_s, dtype=float).tolist(),
            "damping_ratio": np.asarray(res.damping_ratio, dtype=float).tolist(),
        }


def _stiffness_ratio(system, q) -> float:
    """Smallest real eigenvalue of K^-1 K_ae: 1 with no air, <= 0 at static divergence."""
    K = system.model.stiffness_matrix
    ev = np.linalg.eigvals(np.linalg.solve(K, aeroelastic_stiffness(system, q)))
    real = ev[np.abs(ev.imag) <= 1e-9 * np.abs(ev).max()].real
    return float(real.min()) if real.size else float(ev.real.min())


@dataclasses.dataclass(frozen=True)
class StaticAnalysis(_Analysis):
    """Static aeroelastic equilibrium over ``speeds_m_s`` and the divergence speed.

    At each speed: the equilibrium at ``alpha_rad`` (or trimmed to ``trim_lift_N``) and the
    smallest real eigenvalue of ``K^-1 K_ae``, the static aeroelastic stiffness
    ``K_ae = d(f_int - Q)/dq`` relative to the structural one (1 with no air, 0 at
    divergence). The divergence speed is where that ratio first reaches zero (or the static
    iteration diverges) between two speeds, bisected to ``speed_tol_m_s``.

    Attributes
    ----------
    speeds_m_s : tuple of float  [m/s]
    alpha_rad, trim_lift_N : float, optional  [rad], [N]
    curvature : {"linear", "nonlinear"}, optional
        Beam model (None: the case's ``structure.curvature``).
    method : {"newton", "fixed-point"}
    speed_tol_m_s : float  [m/s]
    """

    name: ClassVar[str] = "static"
    speeds_m_s: tuple[float, ...]
    alpha_rad: float | None = None
    trim_lift_N: float | None = None
    curvature: str | None = None
    method: str = "newton"
    speed_tol_m_s: float = 0.1

    def __post_init__(self):
        object.__setattr__(self, "speeds_m_s", _speeds(self.speeds_m_s, at_least=1))
        if self.alpha_rad is None and self.trim_lift_N is None:
            object.__setattr__(self, "alpha_rad", 0.0)
        _check_angle(self.alpha_rad, self.trim_lift_N, needed=True)
        if self.curvature is not None and self.curvature not in _CURVATURES:
            raise CaseError(f"curvature = {self.curvature!r}: choose from {list(_CURVATURES)}")
        if self.method not in STATIC_METHODS:
            raise CaseError(f"--method = {self.method!r}: choose from {list(STATIC_METHODS)}")
        if not (self.speed_tol_m_s > 0):
            raise CaseError(f"speed_tol_m_s = {self.speed_tol_m_s!r}: must be > 0 [m/s]")

    @staticmethod
    def variables() -> dict[str, Variable]:
        s = ("speed_m_s",)
        return {
            "divergence_speed_m_s": Variable((), "m/s", "static divergence speed (NaN: none)"),
            "alpha_rad": Variable(s, "rad", "root angle of attack of the equilibrium"),
            "tip_bending_m": Variable(s, "m", "tip deflection, up positive"),
            "tip_twist_rad": Variable(s, "rad", "tip twist, nose-up positive"),
            "lift_N": Variable(s, "N", "lift of the modelled wing"),
            "CL": Variable(s, "1", "lift coefficient of the modelled wing"),
            "stiffness_ratio": Variable(
                s, "1", "smallest real eigenvalue of K^-1 K_ae (1: no air, <= 0: divergence)"
            ),
            "static_reason": Variable(s, "", "why no equilibrium at this speed ('' if one)", "str"),
        }

    def _solve(self, case, speed_m_s: float, guess_rad: float):
        def make(alpha_rad: float):
            return AeroelasticSystem(
                case, speed_m_s=speed_m_s, alpha_rad=alpha_rad, curvature=self.curvature
            )

        if self.trim_lift_N is None:
            sol = solve_static(make(self.alpha_rad), method=self.method)
            return self.alpha_rad, sol, make(self.alpha_rad)
        alpha, sol = trim_alpha(make, self.trim_lift_N, alpha0_rad=guess_rad, method=self.method)
        return alpha, sol, make(alpha)

    def _ratio(self, case, speed_m_s: float, guess_rad: float) -> float:
        """The stiffness ratio at one speed: -1 for a static divergence, NaN for no solution."""
        try:
            _, sol, system = self._solve(case, speed_m_s, guess_rad)
        except (DivergenceError, SolverError) as exc:
            return -1.0 if getattr(exc, "cause", "") == "static divergence" else float("nan")
        return _stiffness_ratio(system, sol.q)

    def run(self, case) -> dict[str, Any]:
        n = len(self.speeds_m_s)
        out = {k: [float("nan")] * n for k in self.variables() if k != "divergence_speed_m_s"}
        out["static_reason"] = [""] * n
        guess = math.radians(2.0) if self.alpha_rad is None else self.alpha_rad
        ratio = [float("nan")] * n
        for i, v in enumerate(self.speeds_m_s):
            try:
                alpha, sol, system = self._solve(case, v, guess)
            except (DivergenceError, SolverError) as exc:
                out["static_reason"][i] = " ".join(str(exc).split())
                diverged = getattr(exc, "cause", "") == "static divergence"
                ratio[i] = -1.0 if diverged else float("nan")
                continue
            guess = alpha
            ratio[i] = _stiffness_ratio(system, sol.q)
            for key, value in (
                ("alpha_rad", alpha),
                ("tip_bending_m", sol.tip_bending_m),
                ("tip_twist_rad", sol.tip_twist_rad),
                ("lift_N", sol.lift_N),
                ("CL", sol.CL),
                ("stiffness_ratio", ratio[i]),
            ):
                out[key][i] = float(value)
        out["divergence_speed_m_s"] = self._divergence(case, ratio, guess)
        return out

    def _divergence(self, case, ratio: list[float], guess: float) -> float:
        speeds = self.speeds_m_s
        for k in range(len(speeds) - 1):
            if ratio[k] > 0 and ratio[k + 1] <= 0:  # NaN (out of range, not divergence) skips
                search = sign_change_search(
                    speeds[k], speeds[k + 1], ratio[k], ratio[k + 1], self.speed_tol_m_s
                )
                return drive_search(search, lambda v: self._ratio(case, v, guess))
        return float("nan")


@dataclasses.dataclass(frozen=True)
class MarchAnalysis(_Analysis):
    """Nonlinear time march summarised, one task per grid point x speed x gust seed.

    Attributes
    ----------
    speeds_m_s : tuple of float  [m/s]
    seeds : tuple of int
        Gust seeds (random and turbulence gusts; one seed ``(0,)`` otherwise).
    duration_s : float
        Simulated time per run [s] (the step is the case's, at each speed).
    alpha_rad : float
        Root angle of attack [rad].
    curvature : {"linear", "nonlinear"}, optional
        Beam model (None: the case's ``structure.curvature``).
    start : {"static", "rest"}
    disturb_twist_rad : float
        Tip twist added to the start [rad].
    gust : str or None
        ``random``, ``1-cos``, ``dryden``, ``von-karman``, ``sharp-edged`` (as ``simulate``).
    gust_amplitude_m_s, gust_length_m, gust_start_s : float
        Gust amplitude (sigma for turbulence) [m/s], length (gradient or scale) [m], start [s].
    gains : tuple of two floats or None
        Velocity feedback (thesis eq. 5.1) gains in ``gain_convention``; None: open loop.
    gain_convention : {"si", "thesis", "thesis-deg"}
    fit_fraction : float
        Fraction of the run (its end) in which the dominant mode is fitted.

    Notes
    -----
    Peak and RMS responses are of the deviation from the first sample (the starting
    equilibrium): ``max |x - x(0)|`` and ``sqrt(mean (x - x(0))^2)``.
    """

    name: ClassVar[str] = "march"
    task_dims: ClassVar[tuple[str, ...]] = ("speed_m_s", "seed")
    speeds_m_s: tuple[float, ...]
    seeds: tuple[int, ...] = (0,)
    duration_s: float = 1.0
    alpha_rad: float = math.radians(1.0)
    curvature: str | None = None
    start: str = "static"
    disturb_twist_rad: float = math.radians(0.5)
    gust: str | None = None
    gust_amplitude_m_s: float = 2.5
    gust_length_m: float = 10.0
    gust_start_s: float = 0.0
    gains: tuple[float, float] | None = None
    gain_convention: str = "si"
    fit_fraction: float = 0.5

    def __post_init__(self):
        object.__setattr__(self, "speeds_m_s", _speeds(self.speeds_m_s, at_least=1))
        seeds = tuple(self.seeds)
        if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds):
            raise CaseError(f"seeds = {list(seeds)!r}: need one or more integers")
        if len(set(seeds)) != len(seeds):
            raise CaseError(f"seeds = {list(seeds)!r}: repeated seed")
        object.__setattr__(self, "seeds", seeds)
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise CaseError(f"--duration-s = {self.duration_s!r}: must be > 0 [s]")
        _check_angle(self.alpha_rad, None, needed=True)
        if self.curvature is not None and self.curvature not in _CURVATURES:
            raise CaseError(f"curvature = {self.curvature!r}: choose from {list(_CURVATURES)}")
        if self.gust is not None and self.gust not in GUST_KINDS:
            raise CaseError(f"--gust = {self.gust!r}: choose from {sorted(GUST_KINDS)}")
        if self.gains is not None:
            gains = tuple(float(g) for g in self.gains)
            if len(gains) != 2 or not all(math.isfinite(g) for g in gains):
                raise CaseError(f"--gains = {self.gains!r}: expected two finite numbers G1,G2")
            object.__setattr__(self, "gains", gains)
        if not (0 < self.fit_fraction <= 1):
            raise CaseError(f"fit_fraction = {self.fit_fraction!r}: allowed (0, 1]")

    def coords(self) -> dict[str, tuple]:
        return {"speed_m_s": self.speeds_m_s, "seed": self.seeds}

    def task_indices(self) -> list[tuple[int, ...]]:
        return [(i, j) for i in range(len(self.speeds_m_s)) for j in range(len(self.seeds))]

    @staticmethod
    def variables() -> dict[str, Variable]:
        v = {
            "growth_rate_1_s": Variable((), "1/s", "growth rate of the dominant tip-twist mode"),
            "frequency_rad_s": Variable((), "rad/s", "frequency of the dominant tip-twist mode"),
            "damping_ratio": Variable((), "1", "damping ratio of the dominant mode"),
            "steps": Variable((), "1", "steps marched"),
            "completed": Variable((), "", "the march reached its end", "bool"),
        }
        for name, unit, what in (
            ("tip_bending_m", "m", "tip deflection"),
            ("tip_twist_rad", "rad", "tip twist"),
            ("aileron_deflection_rad", "rad", "aileron deflection"),
            ("root_bending_moment_N_m", "N m", "root bending moment"),
        ):
            v[f"peak_{name}"] = Variable((), unit, f"max |x - x(0)| of the {what}")
            v[f"rms_{name}"] = Variable((), unit, f"RMS of x - x(0) of the {what}")
        return v

    def _gust(self, speed_m_s: float, dt_s: float, seed: int, n_steps: int):
        if self.gust is None:
            return None

        kind = GUST_KINDS[self.gust]
        common = dict(speed_m_s=speed_m_s, start_s=self.gust_start_s)
        if kind == "random":
            params = dict(max_velocity_m_s=self.gust_amplitude_m_s, dt_s=dt_s, seed=seed)
        elif kind == "one_minus_cosine":
            params = dict(
                gradient_length_m=self.gust_length_m, amplitude_m_s=self.gust_amplitude_m_s
            )
        elif kind == "sharp_edged":
            params = dict(amplitude_m_s=self.gust_amplitude_m_s)
        else:
            params = dict(
                sigma_m_s=self.gust_amplitude_m_s,
                length_scale_m=self.gust_length_m,
                seed=seed,
                duration_s=n_steps * dt_s + 1.0,
            )
        return make_gust(kind, **common, **params)

    def run(self, case, speed_index: int, seed_index: int) -> tuple[dict[str, Any], str]:
        """One march; returns the summary and '' (or the reason the march stopped early)."""
        speed, seed = self.speeds_m_s[speed_index], self.seeds[seed_index]

        def make(gust=None):
            return AeroelasticSystem(
                case, speed_m_s=speed, alpha_rad=self.alpha_rad, gust=gust, curvature=self.curvature
            )

        system = make()
        n_steps = max(1, int(round(self.duration_s / system.dt_s)))
        gust = self._gust(speed, system.dt_s, seed, n_steps)
        if gust is not None:
            system = make(gust)
        controller = None
        if self.gains is not None:
            controller = VelocityFeedback.from_convention(
                *self.gains,
                self.gain_convention,
                speed_m_s=speed,
                panel_chord_m=system.panel_chord_m,
            )
        settings = MarchSettings(
            n_steps=n_steps,
            start=self.start,
            disturbance=Disturbance(tip_twist_rad=self.disturb_twist_rad),
            controller=controller,
            actuator=Actuator(
                max_deflection_rad=case.aileron.max_deflection_rad,
                max_rate_rad_s=case.aileron.max_rate_rad_s,
            ),
        )
        result = simulate(system, settings)
        ds = result.dataset
        t = ds["time"].values
        out: dict[str, Any] = {"steps": float(result.steps), "completed": bool(result.completed)}
        tip_b = ds["tip_bending_pct"].values * case.geometry.semispan_m / 100.0
        for name, x in (
            ("tip_bending_m", tip_b),
            ("tip_twist_rad", ds["tip_twist_rad"].values),
            ("aileron_deflection_rad", ds["aileron_deflection_rad"].values),
            ("root_bending_moment_N_m", ds["root_bending_moment_N_m"].values),
        ):
            dev = np.asarray(x, dtype=float) - float(x[0])
            out[f"peak_{name}"] = float(np.max(np.abs(dev)))
            out[f"rms_{name}"] = float(np.sqrt(np.mean(dev**2)))
        fit = None
        if t.size >= 16:
            try:
                fit = dominant_mode(t, ds["tip_twist_rad"].values, fit_window=self.fit_fraction)
            except AeroservoError:
                fit = None
        out["growth_rate_1_s"] = _nan(None if fit is None else fit.growth_rate_1_s)
        out["frequency_rad_s"] = _nan(None if fit is None else fit.frequency_rad_s)
        out["damping_ratio"] = _nan(None if fit is None else fit.damping_ratio)
        return out, "" if result.completed else " ".join(result.stop_reason.split())


#: Analysis name -> settings class (``--analysis``).
ANALYSES: dict[str, type] = {
    "flutter": FlutterAnalysis,
    "static": StaticAnalysis,
    "march": MarchAnalysis,
}


def analysis_from_dict(data: Mapping[str, Any]):
    """Rebuild an analysis from :meth:`to_dict` data (the ``analysis`` key names the class)."""
    data = dict(data)
    name = data.pop("analysis", None)
    if name not in ANALYSES:
        raise CaseError(f"analysis = {name!r}: choose from {sorted(ANALYSES)}")
    for key in ("speeds_m_s", "seeds", "gains"):
        if isinstance(data.get(key), list):
            data[key] = tuple(data[key])
    return ANALYSES[name](**data)


@dataclasses.dataclass(frozen=True)
class SweepTask:
    """One unit of work: a grid point's case (TOML text), the analysis, and the task index.

    ``point`` indexes the grid axes, ``sub`` the analysis's own task dimensions (speed and
    seed for the march, empty otherwise). ``key`` names the task (and its part file).
    """

    key: str
    point: tuple[int, ...]
    sub: tuple[int, ...]
    case_toml: str
    analysis: Any


def run_task(task: SweepTask) -> dict[str, Any]:
    """Run one task: a pure function of ``task``, returning a small JSON-ready dict.

    A point whose analysis raises an :class:`~aeroservo.errors.AeroservoError` (static
    divergence, a trim or solver failure, ...) is returned with ``failed`` true and the
    message as ``reason``; any other exception is a bug and propagates. ``seconds`` is the
    task's wall time, ``cpu_seconds`` the CPU time of its process meanwhile (the work itself,
    without the time other processes had the core) [s].
    """
    t0, c0 = time.perf_counter(), time.process_time()
    values: dict[str, Any] = {}
    reason = ""
    try:
        case = case_from_toml(task.case_toml, f"sweep point {task.key}")
        if task.sub:
            values, reason = task.analysis.run(case, *task.sub)
        else:
            values = task.analysis.run(case)
    except AeroservoError as exc:
        reason = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    return {
        "key": task.key,
        "point": list(task.point),
        "sub": list(task.sub),
        "failed": bool(reason),
        "reason": reason,
        "values": values,
        "seconds": time.perf_counter() - t0,
        "cpu_seconds": time.process_time() - c0,
    }
