r"""Flutter and divergence boundaries from speed sweeps of the linear models.

``method="uvlm"``: at every speed the static equilibrium is solved again (angle fixed, or
trimmed to a lift as thesis 5.3, each trim starting from :func:`trim_guess_rad`) and the
frozen-wake model of :mod:`aeroservo.linear.linearize` built; its aeroelastic eigenvalues
``z`` map to ``s = ln(z) / dt``. Each speed is a pure function of its :class:`SpeedTask`
(:func:`analyse_speed`), so the speeds are one map — serially, or on dask workers through
``executor`` — and the tracking and the bisections run here on the gathered points, each
bisection step a further map round. The branches are followed across speeds by the continuity of the
structural part of their eigenvectors (:func:`aeroservo.lti.tracking.track_eigenvalues`).
The flutter speed is the first downward zero crossing of a branch's damping ratio, refined
by bisection (re-linearising, the branch identified by eigenvector overlap) to
``speed_tol_m_s``; divergence is a real eigenvalue of the static aeroelastic stiffness
``K_ae = K - dQ/dq`` through zero (or no equilibrium at all), bisected the same way.

``method="pk"``: the strip-theory p-k solver (Theodorsen's function) on the same modal model
(:func:`aeroservo.aeroelastic.pk.wing_pk`), an independent quick estimate.

:func:`march_growth_check` is the built-in cross-check: the nonlinear march's dominant
growth rate at two speeds that bracket the flutter speed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import tomllib
from collections.abc import Callable

import numpy as np

from aeroservo.coupled.trim import helmbold_lift_slope, trim_alpha, trim_guess_rad
from aeroservo.errors import CaseError, DivergenceError, SolverError

__all__ = [
    "FLUTTER_METHODS",
    "LABEL_MIN_FRACTION",
    "NYQUIST_FLAG_FRACTION",
    "FlutterResult",
    "SpeedPoint",
    "SpeedTask",
    "analyse_speed",
    "branch_names",
    "flutter_sweep",
    "helmbold_lift_slope",
    "march_growth_check",
    "parse_speeds",
    "trim_guess_rad",
]

FLUTTER_METHODS = ("uvlm", "pk")
#: Branches at or above this fraction of the sampling Nyquist frequency pi / dt are flagged
#: and left out of the flutter search.
NYQUIST_FLAG_FRACTION = 0.9
#: A secondary structural coordinate appears in a branch's name from this energy fraction.
LABEL_MIN_FRACTION = 0.10


@dataclasses.dataclass(frozen=True, eq=False)
class FlutterResult:
    """A speed sweep's tracked branches and the boundaries found."""

    #: ``"uvlm"`` (linearised UVLM at each speed) or ``"pk"`` (strip-theory p-k).
    method: str
    #: The sweep's speeds (the bisections' speeds are not added), shape (n_speeds,) [m/s].
    speeds_m_s: np.ndarray
    #: Angle of attack at each speed (constant, or the trim angle), NaN for p-k, shape
    #: (n_speeds,) [rad].
    alpha_rad: np.ndarray
    #: Natural frequency |s| of each branch (NaN where no equilibrium exists), shape
    #: (n_speeds, n_branches) [rad/s].
    frequencies_rad_s: np.ndarray
    #: -Re s / |s| (positive: decaying), shape (n_speeds, n_branches) [-].
    damping_ratio: np.ndarray
    #: Name of each branch from its energy fractions (:func:`branch_names`,
    #: ``"C1 (B1 23 %)"``).
    branch_labels: tuple
    #: First downward zero crossing of a branch's damping ratio, bisected to
    #: ``speed_tol_m_s``; None when no branch crosses [m/s].
    flutter_speed_m_s: float | None
    #: Frequency of that branch at the flutter speed, or None [rad/s].
    flutter_frequency_rad_s: float | None
    #: Index into ``branch_labels`` of the fluttering branch, or None.
    flutter_branch: int | None
    #: Where a real eigenvalue of the static aeroelastic stiffness passes zero (or the
    #: equilibrium is lost), bisected the same way; None when the sweep finds none [m/s].
    divergence_speed_m_s: float | None
    #: Wall time of the sweep (with the refinements) [s].
    seconds: float = 0.0
    #: Linear models built and solved, the flutter bisection's included (0 for p-k).
    n_linearisations: int = 0
    #: ``"solved"``, or why a speed has no modes (no equilibrium: the solver's one-line
    #: reason; ``"after static divergence at ... m/s"``); length n_speeds.
    row_status: tuple = ()
    #: Sampling Nyquist frequency pi / dt of each speed's model (NaN where unsolved), shape
    #: (n_speeds,) [rad/s]; branches at or above 0.9 of it are flagged ``near_nyquist`` in
    #: the table and take no part in the flutter search (their damping is the sampling's,
    #: not the wing's).
    nyquist_rad_s: np.ndarray | None = None
    #: Per branch, the energy fractions of its dominant structural coordinates at the first
    #: solved speed (``{"C1": 0.77, "B1": 0.23}``); the branch labels are built from them.
    branch_energy: tuple = ()

    def table(self) -> list[dict]:
        """One row per speed: speed and, per branch, frequency and damping."""
        rows = []
        nyq = self.nyquist_rad_s
        for i, v in enumerate(self.speeds_m_s):
            row = {
                "speed_m_s": float(v),
                "alpha_rad": _none_if_nan(self.alpha_rad[i]),
                "modes": [
                    {
                        "branch": self.branch_labels[b],
                        "frequency_rad_s": _none_if_nan(self.frequencies_rad_s[i, b]),
                        "damping_ratio": _none_if_nan(self.damping_ratio[i, b]),
                    }
                    for b in range(len(self.branch_labels))
                ],
            }
            if self.row_status:
                row["status"] = self.row_status[i]
            if nyq is not None:
                row["nyquist_rad_s"] = _none_if_nan(nyq[i])
                for b, mode in enumerate(row["modes"]):
                    mode["near_nyquist"] = bool(
                        np.isfinite(nyq[i])
                        and self.frequencies_rad_s[i, b] >= NYQUIST_FLAG_FRACTION * nyq[i]
                    )
            rows.append(row)
        return rows

    def to_json(self) -> dict:
        return {
            "method": self.method,
            "flutter_speed_m_s": self.flutter_speed_m_s,
            "flutter_frequency_rad_s": self.flutter_frequency_rad_s,
            "flutter_branch": None
            if self.flutter_branch is None
            else self.branch_labels[self.flutter_branch],
            "divergence_speed_m_s": self.divergence_speed_m_s,
            "n_speeds": int(self.speeds_m_s.size),
            "n_speeds_requested": int(self.speeds_m_s.size),
            "n_speeds_solved": int(
                sum(st == "solved" for st in self.row_status)
                if self.row_status
                else np.sum(np.any(np.isfinite(self.frequencies_rad_s), axis=1))
            ),
            "branch_energy": list(self.branch_energy),
            "seconds": self.seconds,
            "n_linearisations": self.n_linearisations,
            "table": self.table(),
        }


def _none_if_nan(x):
    x = float(x)
    return None if not math.isfinite(x) else x


def parse_speeds(text: str) -> np.ndarray:
    """``"40:160:5"`` (start:stop:step, stop included) or ``"50,75,100"`` -> speeds [m/s].

    :func:`aeroservo.config.parse_range` for ``--speeds`` (values > 0; one speed is a sweep).
    """
    from aeroservo.config import parse_range

    return parse_range(text, "--speeds", minimum=0.0, inclusive=False, unit="m/s", min_count=1)


# ---------------------------------------------------------------------- per-speed map
@dataclasses.dataclass(frozen=True)
class SpeedTask:
    """The whole input of one point of the map :func:`analyse_speed` (small, picklable).

    Attributes
    ----------
    case_toml : str
        The case as TOML text (:func:`aeroservo.config.case_to_toml`).
    speed_m_s : float
        Freestream speed [m/s].
    alpha_rad : float or None
        Fixed angle of attack [rad] (not used with ``trim_lift_N``).
    trim_lift_N : float or None
        Trim the angle to carry this lift [N]; the trim starts from :func:`trim_guess_rad`.
    curvature : {"linear", "nonlinear"} or None
    linearize_kwargs : tuple of (str, value)
        Passed to :func:`aeroservo.linear.linearize.linearize`.
    loop : tuple (controller, actuator) or None
        Close this loop before the eigen-analysis (the closed-loop boundary).
    modes : bool
        False: the equilibrium and its stiffness indicator only (the divergence bisection).
    """

    case_toml: str
    speed_m_s: float
    alpha_rad: float | None = None
    trim_lift_N: float | None = None
    curvature: str | None = None
    linearize_kwargs: tuple = ()
    loop: tuple | None = None
    modes: bool = True


@dataclasses.dataclass(frozen=True, eq=False)
class SpeedPoint:
    """What the tracking and the bisections need of one speed (the result of the map).

    Attributes
    ----------
    speed_m_s, alpha_rad : float
        Speed [m/s] and angle of the equilibrium [rad] (NaN: none).
    z : ndarray, shape (n_modes,) or None
        Aeroelastic eigenvalues of the discrete model (None: no equilibrium, or ``modes``
        was False).
    vectors : ndarray, shape (2 n_q, n_modes) or None
        Their structural parts ``[q, qdot]``, unit columns.
    dt_s : float
        The model's sample time [s] (NaN without modes).
    stiffness_min : float
        Smallest real eigenvalue of ``K_ae`` over ``max diag K`` (<= 0: static divergence;
        -1 when the static iteration diverged; NaN: no equilibrium for another reason) [-].
    reason : str
        ``"solved"``, ``"static only"``, or why there is no equilibrium (one line).
    """

    speed_m_s: float
    alpha_rad: float
    z: np.ndarray | None
    vectors: np.ndarray | None
    dt_s: float
    stiffness_min: float
    reason: str = "solved"

    @property
    def solved(self) -> bool:
        return self.z is not None

    @property
    def diverged(self) -> bool:
        """No equilibrium because of static divergence."""
        return self.z is None and self.stiffness_min < 0


@functools.lru_cache(maxsize=4)
def _case_of(case_toml: str):
    from aeroservo.config import case_from_dict

    return case_from_dict(tomllib.loads(case_toml), "flutter sweep")


def _stiffness_indicator(system, q) -> float:
    from aeroservo.coupled.static import aeroelastic_stiffness

    K_ae = aeroelastic_stiffness(system, q)
    ev = np.linalg.eigvals(K_ae / np.diag(system.model.stiffness_matrix).max())
    real = ev[np.abs(ev.imag) <= 1e-9 * np.abs(ev).max()].real
    return float(real.min()) if real.size else float(ev.real.min())


#: Half-width of the trim's two starting probes about the guess (trim_alpha steps 0.5 deg).
TRIM_PROBE_HALF_RAD = math.radians(0.25)


def _trim(make, lift_N, guess_rad):
    """:func:`aeroservo.coupled.trim.trim_alpha` with its two probes 0.25 deg either side of
    the guess (the trim's own safeguards handle a probe that leaves the model's range)."""
    return trim_alpha(make, lift_N, alpha0_rad=guess_rad - TRIM_PROBE_HALF_RAD)


def _equilibrium(case, task: SpeedTask):
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem

    def make(alpha):
        return AeroelasticSystem(
            case, speed_m_s=task.speed_m_s, alpha_rad=alpha, curvature=task.curvature
        )

    if task.trim_lift_N is not None:
        guess = trim_guess_rad(case, task.speed_m_s, task.trim_lift_N)
        alpha, static = _trim(make, task.trim_lift_N, guess)
    else:
        alpha, static = task.alpha_rad, solve_static(make(task.alpha_rad))
    return make(alpha), float(alpha), static


def analyse_speed(task: SpeedTask) -> SpeedPoint:
    """One speed of the sweep: equilibrium, linear model, eigen-data (a pure function).

    The static equilibrium (at the fixed angle, or trimmed from :func:`trim_guess_rad`),
    the static stiffness indicator, the frozen-wake linear model about it and its
    aeroelastic eigenvalues with the structural parts of their eigenvectors (open loop, or
    the closed ``task.loop``). Depends on ``task`` alone, so it runs anywhere (a dask worker)
    with the same result; :func:`flutter_sweep` maps it over the speeds.

    Returns
    -------
    SpeedPoint
        Without modes (``z`` None) where there is no equilibrium: static divergence
        (``stiffness_min = -1``) or a deflection beyond the model's range (NaN).
    """
    from aeroservo.linear.linearize import linearize

    case = _case_of(task.case_toml)
    speed = task.speed_m_s
    try:
        system, alpha, static = _equilibrium(case, task)
    except (DivergenceError, SolverError) as exc:
        # no equilibrium: static divergence, or a deflection beyond the model's range
        # (not a divergence: the indicator is left undefined)
        diverged = getattr(exc, "cause", "") == "static divergence"
        reason = "no equilibrium: " + (str(exc).splitlines() or [type(exc).__name__])[0]
        indicator = -1.0 if diverged else math.nan
        return SpeedPoint(speed, math.nan, None, None, math.nan, indicator, reason)
    indicator = _stiffness_indicator(system, static.q)
    if not task.modes:
        return SpeedPoint(speed, alpha, None, None, math.nan, indicator, "static only")
    model = linearize(
        case,
        speed_m_s=speed,
        alpha_rad=alpha,
        curvature=task.curvature,
        static_solution=static,
        **dict(task.linearize_kwargs),
    )
    if task.loop is None:
        z, vecs = model.eigen()[:2]
    else:
        z, vecs = _closed_loop_modes(case, speed, model, *task.loop)
    ys = vecs[model.structural_slice()]
    ys = ys / np.maximum(np.linalg.norm(ys, axis=0), 1e-300)
    return SpeedPoint(speed, alpha, z, ys, model.dt_s, indicator)


def _closed_loop_modes(case, speed, model, controller, actuator):
    """Aeroelastic eigenvalues of the full-order closed loop (``close_loop``: exactly as the
    march applies the controller), the structural branches picked by eigenvector share."""
    from aeroservo.aeroelastic.velocity_locus import circulation_scale_m2_s, structural_mode_mask
    from aeroservo.controllers import close_loop

    loop = close_loop(model.system, controller, speed_m_s=speed, actuator=actuator)
    values, vectors = np.linalg.eig(np.asarray(loop.A))
    scale = circulation_scale_m2_s(case, speed)
    mask = structural_mode_mask(values, vectors, loop.state_labels, model.n_q, scale)
    z, v = values[mask].astype(complex), vectors[:, mask]
    order = np.argsort(np.abs(np.log(z) / model.dt_s))
    return z[order], v[:, order]


def _damping(z, dt):
    """Damping ratio (:func:`aeroservo.lti.tracking.damping_ratio`) and ``|s|`` of discrete
    eigenvalues ``z`` of step ``dt`` [s]."""
    from aeroservo.lti.tracking import damping_ratio

    s = np.log(np.asarray(z, dtype=complex)) / dt
    return damping_ratio(s), np.abs(s)


def _match(point: SpeedPoint, reference_vector: np.ndarray) -> int:
    ov = np.abs(point.vectors.conj().T @ reference_vector)
    return int(np.argmax(ov))


# ---------------------------------------------------------------------- executors
def _serial_map(fn, tasks, on_result=None, stop=None) -> list:
    """``[fn(t) for t in tasks]`` in this process, ending early after a result that ``stop``
    accepts (a static divergence: no speed beyond it is needed)."""
    out = []
    for task in tasks:
        result = fn(task)
        out.append(result)
        if on_result is not None:
            on_result(result)
        if stop is not None and stop(result):
            break
    return out


@contextlib.contextmanager
def _mapper(executor):
    """A ``map(fn, tasks, on_result=None, stop=None) -> list`` (task order) for ``executor``.

    None or a serial executor: :func:`_serial_map`. Otherwise an
    :class:`aeroservo.sweeps.ExecutorOptions` (anything with ``session()``), opened once for
    every round of the sweep, or an open session (anything with ``map``). A cluster computes
    every task (``stop`` is not applied; the rows beyond a divergence are replaced anyway).
    """
    if executor is None or getattr(executor, "serial", False):
        yield _serial_map
        return
    if callable(getattr(executor, "map", None)):
        yield lambda fn, tasks, on_result=None, stop=None: executor.map(
            fn, tasks, on_result=on_result
        )
        return
    if not callable(getattr(executor, "session", None)):
        raise CaseError(
            f"executor = {executor!r}: give an aeroservo.sweeps.ExecutorOptions, an open "
            "session of one, or None (serial)"
        )
    with executor.session() as session:
        yield lambda fn, tasks, on_result=None, stop=None: session.map(
            fn, tasks, on_result=on_result
        )


# ---------------------------------------------------------------------- UVLM sweep
def _after_divergence(points: list, speeds: np.ndarray) -> list:
    """The points up to the first static divergence, and rows that say so beyond it."""
    for i, p in enumerate(points):
        if p.diverged:
            why = f"after static divergence at {float(p.speed_m_s):g} m/s"
            rest = [
                SpeedPoint(float(w), math.nan, None, None, math.nan, -1.0, why)
                for w in speeds[i + 1 :]
            ]
            return [*points[: i + 1], *rest]
    return list(points)


def _map_speeds(run, template: SpeedTask, speeds: np.ndarray, progress) -> list:
    tasks = [dataclasses.replace(template, speed_m_s=float(v)) for v in speeds]
    done = [0]

    def tick(_point):
        done[0] += 1
        if progress is not None:
            progress(done[0], speeds.size)

    points = run(analyse_speed, tasks, on_result=tick, stop=lambda p: p.diverged)
    if progress is not None and done[0] < speeds.size:
        progress(speeds.size, speeds.size)
    return _after_divergence(points, speeds)


@dataclasses.dataclass(frozen=True, eq=False)
class _Branches:
    """The tracked branches of a sweep, per speed row (NaN where unsolved)."""

    good: list
    frequencies_rad_s: np.ndarray  # (n_speeds, n_b)
    damping_ratio: np.ndarray  # (n_speeds, n_b)
    vectors: np.ndarray  # (n_speeds, 2 n_q, n_b)
    labels: tuple
    energy: tuple
    nyquist_rad_s: np.ndarray  # (n_speeds,)

    @property
    def near_nyquist(self) -> np.ndarray:
        return self.frequencies_rad_s >= NYQUIST_FLAG_FRACTION * self.nyquist_rad_s[:, None]


def _track(case, points: list, speeds: np.ndarray) -> _Branches:
    """Branches across the solved speeds (eigenvector continuity), named by their energy."""
    from aeroservo.lti.tracking import track_eigenvalues
    from aeroservo.structure import build_modal_model

    good = [i for i, p in enumerate(points) if p.solved]
    if not good:
        raise SolverError("no static equilibrium at any speed of the sweep (divergence)")
    branches = track_eigenvalues([(points[i].z, points[i].vectors) for i in good], speeds[good])
    n_b = branches.n_branches
    freq = np.full((speeds.size, n_b), np.nan)
    zeta = np.full((speeds.size, n_b), np.nan)
    vecs = np.full((speeds.size, points[good[0]].vectors.shape[0], n_b), np.nan, dtype=complex)
    for k, i in enumerate(good):
        d, m = _damping(branches.eigenvalues[k], points[i].dt_s)
        freq[i], zeta[i] = m, d
        vecs[i] = branches.eigenvectors[k]
    modal = build_modal_model(case)
    energy = _energy_fractions(modal, vecs[good[0]])
    branch_energy = tuple(
        {modal.labels[j]: round(float(e[j]), 4) for j in np.argsort(e)[::-1] if e[j] >= 0.01}
        for e in energy
    )
    nyquist = np.array([math.pi / p.dt_s if p.solved else np.nan for p in points])
    labels = branch_names(energy, tuple(modal.labels))
    return _Branches(good, freq, zeta, vecs, labels, branch_energy, nyquist)


def _flutter_crossing(br: _Branches):
    """``(i, j, b)``: the first downward damping zero crossing of a branch between two
    solved speeds (branches near the Nyquist frequency left out), or None."""
    zeta, near = br.damping_ratio, br.near_nyquist
    for i, j in zip(br.good[:-1], br.good[1:], strict=True):
        cross = [
            b
            for b in range(zeta.shape[1])
            if zeta[i, b] > 0 >= zeta[j, b] and not (near[i, b] or near[j, b])
        ]
        if cross:
            return i, j, min(cross, key=lambda b: zeta[i, b] / (zeta[i, b] - zeta[j, b]))
    return None


def _flutter_bisection(br: _Branches, speeds, crossing, tol_m_s):
    """Bisection of the flutter bracket (a generator: yields ``(speed, modes)`` requests and
    receives their :class:`SpeedPoint`); returns ``(speed, frequency, branch)``."""
    i, j, b = crossing
    lo, hi = speeds[i], speeds[j]
    z_lo, z_hi = br.damping_ratio[i, b], br.damping_ratio[j, b]
    w_lo, w_hi = br.frequencies_rad_s[i, b], br.frequencies_rad_s[j, b]
    ref = br.vectors[i, :, b]
    while hi - lo > tol_m_s:
        mid = 0.5 * (lo + hi)
        p = yield mid, True
        if not p.solved:
            raise SolverError(
                f"flutter bisection: no static equilibrium at {mid:.2f} m/s between two "
                "speeds that have one"
            )
        k_m = _match(p, ref)
        d, m = _damping(p.z[k_m], p.dt_s)
        if d > 0:
            lo, z_lo, w_lo, ref = mid, d, m, p.vectors[:, k_m]
        else:
            hi, z_hi, w_hi = mid, d, m
    frac = z_lo / (z_lo - z_hi) if z_lo != z_hi else 0.5
    return float(lo + frac * (hi - lo)), float(w_lo + frac * (w_hi - w_lo)), b


def _divergence_bisection(points: list, speeds, tol_m_s):
    """Bisection of the static stiffness indicator through zero (a generator as
    :func:`_flutter_bisection`, requesting static-only points); returns the speed or None."""
    from aeroservo.lti.tracking import sign_change_search

    ind = np.array([p.stiffness_min for p in points])
    for k in range(speeds.size - 1):
        if ind[k] > 0 and ind[k + 1] <= 0:  # NaN (no equilibrium, not divergence) skips
            search = sign_change_search(speeds[k], speeds[k + 1], ind[k], ind[k + 1], tol_m_s)
            try:
                mid = next(search)
                while True:
                    mid = search.send((yield mid, False).stiffness_min)
            except StopIteration as stop:
                return stop.value
    return None


def _run_searches(run, template: SpeedTask, searches: list) -> tuple[list, int]:
    """Drive the bisections together: each round maps the next midpoint of every unfinished
    search as one batch (a further map round). Returns their results and the number of
    linear models built."""
    results: list = [None] * len(searches)
    pending: dict = {}
    n_models = 0

    def advance(k, value):
        try:
            pending[k] = searches[k].send(value)
        except StopIteration as stop:
            results[k] = stop.value
            pending.pop(k, None)

    for k in range(len(searches)):
        advance(k, None)
    while pending:
        keys = sorted(pending)
        tasks = [
            dataclasses.replace(template, speed_m_s=float(pending[k][0]), modes=pending[k][1])
            for k in keys
        ]
        n_models += sum(t.modes for t in tasks)
        for k, point in zip(keys, run(analyse_speed, tasks), strict=True):
            advance(k, point)
    return results, n_models


def _check_sweep(case, speeds_m_s, method, speed_tol_m_s, alpha_rad, trim_lift_N, controller):
    from aeroservo.config import load_case

    if isinstance(case, str):
        case = load_case(case)
    if method not in FLUTTER_METHODS:
        raise CaseError(f"method = {method!r}: choose from {list(FLUTTER_METHODS)}")
    speeds = np.asarray(speeds_m_s, dtype=float).ravel()
    if speeds.size < 1 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise CaseError("speeds_m_s: need one or more finite speeds > 0 [m/s]")
    if np.any(np.diff(speeds) <= 0):
        raise CaseError("speeds_m_s: speeds must increase strictly [m/s]")
    if not (speed_tol_m_s > 0):
        raise CaseError(f"speed_tol_m_s = {speed_tol_m_s!r}: must be > 0 [m/s]")
    if method == "pk" and controller is not None:
        raise CaseError("controller: the closed-loop boundary needs method = 'uvlm' (not 'pk')")
    if method == "uvlm" and trim_lift_N is None and alpha_rad is None:
        raise CaseError("give alpha_rad or trim_lift_N for the UVLM sweep")
    return case, speeds


def flutter_sweep(
    case,
    speeds_m_s,
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    method: str = "uvlm",
    curvature: str | None = None,
    speed_tol_m_s: float = 0.1,
    progress: Callable[[int, int], None] | None = None,
    controller=None,
    actuator=None,
    executor=None,
    **linearize_kwargs,
) -> FlutterResult:
    """Flutter and divergence speeds from a sweep (see the module notes).

    Every speed is one linearisation and eigen-analysis (``method="uvlm"``) or one strip-theory
    p-k solution (``"pk"``); the first downward zero crossing of a branch's damping and the
    first loss of static stiffness are then bisected to ``speed_tol_m_s``.

    Parameters
    ----------
    case : WingCase or str
        The wing, or a preset name or TOML path (:func:`aeroservo.config.load_case`).
    speeds_m_s : array_like, shape (n_speeds,)
        Strictly increasing speeds > 0 [m/s].
    alpha_rad : float, optional
        Fixed angle of attack [rad] (not used with ``trim_lift_N``).
    trim_lift_N : float, optional
        Re-trim the angle at each speed to carry this lift [N] (thesis 5.3); each speed's
        trim starts from :func:`trim_guess_rad` (the rigid wing's angle at that speed).
    method : {"uvlm", "pk"}
    curvature : {"linear", "nonlinear"}, optional
    speed_tol_m_s : float
        Width of the final bisection bracket [m/s].
    progress : callable, optional
        ``progress(done, total)`` after each speed.
    controller : Controller, optional
        Close the loop at every speed (``aeroservo.controllers.close_loop`` on the full-order
        model, with ``actuator``) before the eigen-analysis: the closed-loop boundary.
    actuator : Actuator, optional
        The actuator of the closed loop (default ideal).
    executor : aeroservo.sweeps.ExecutorOptions, optional
        Where the speeds run (``method="uvlm"``): None or ``workers=0`` serially in this
        process; ``workers=N`` a local dask cluster, ``scheduler=ADDRESS`` a running one
        (an open ``ExecutorOptions.session()`` is accepted too, to share one cluster between
        sweeps). The speeds are one map of :func:`analyse_speed`, the bisection midpoints
        further rounds; the result equals the serial one (docs/sweeps.md).
    **linearize_kwargs
        Passed to :func:`aeroservo.linear.linearize.linearize` (e.g. ``near_wake_rows``).

    Returns
    -------
    FlutterResult
        The branches tracked over the speeds, the flutter and divergence speeds found.

    Examples
    --------
    >>> import numpy as np, aeroservo as asv
    >>> pk = asv.flutter_sweep("luton1991", np.arange(60.0, 91.0, 5.0), method="pk")
    >>> round(pk.flutter_speed_m_s, 1)  # strip theory: thesis 75.8 m/s
    75.8
    >>> case = asv.load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> uvlm = asv.flutter_sweep(case, [70.0, 80.0, 90.0], alpha_rad=0.03)  # doctest: +SKIP
    >>> from aeroservo.sweeps import ExecutorOptions
    >>> on_two = asv.flutter_sweep(
    ...     case, [70.0, 80.0, 90.0], alpha_rad=0.03, executor=ExecutorOptions(workers=2)
    ... )  # doctest: +SKIP
    """
    import time

    from aeroservo.config import case_to_toml

    t0 = time.perf_counter()
    case, speeds = _check_sweep(
        case, speeds_m_s, method, speed_tol_m_s, alpha_rad, trim_lift_N, controller
    )
    if method == "pk":
        if not (executor is None or getattr(executor, "serial", False)):
            raise CaseError("executor: the p-k sweep is one call in this process (method = 'pk')")
        return _pk(case, speeds, speed_tol_m_s, t0)
    template = SpeedTask(
        case_toml=case_to_toml(case),
        speed_m_s=float(speeds[0]),
        alpha_rad=None if trim_lift_N is not None else float(alpha_rad),
        trim_lift_N=None if trim_lift_N is None else float(trim_lift_N),
        curvature=curvature,
        linearize_kwargs=tuple(sorted(linearize_kwargs.items())),
        loop=None if controller is None else (controller, actuator),
    )
    with _mapper(executor) as run:
        points = _map_speeds(run, template, speeds, progress)
        br = _track(case, points, speeds)
        crossing = _flutter_crossing(br)
        searches = [_divergence_bisection(points, speeds, speed_tol_m_s)]
        if crossing is not None:
            searches.insert(0, _flutter_bisection(br, speeds, crossing, speed_tol_m_s))
        found, n_bisect = _run_searches(run, template, searches)
    f_speed, f_freq, f_branch = found[0] if crossing is not None else (None, None, None)
    return FlutterResult(
        method="uvlm",
        speeds_m_s=speeds,
        alpha_rad=np.array([p.alpha_rad for p in points]),
        frequencies_rad_s=br.frequencies_rad_s,
        damping_ratio=br.damping_ratio,
        branch_labels=br.labels,
        flutter_speed_m_s=f_speed,
        flutter_frequency_rad_s=f_freq,
        flutter_branch=f_branch,
        divergence_speed_m_s=found[-1],
        seconds=time.perf_counter() - t0,
        n_linearisations=sum(p.solved for p in points) + n_bisect,
        row_status=tuple(p.reason for p in points),
        nyquist_rad_s=br.nyquist_rad_s,
        branch_energy=br.energy,
    )


def _energy_fractions(modal, vectors: np.ndarray) -> np.ndarray:
    """Energy fraction of each structural coordinate in each branch, shape (n_b, n_q).

    ``vectors`` (2 n_q, n_b) holds the branches' structural eigenvector parts ``[q, qdot]``;
    coordinate j carries ``K_jj |q_j|^2 + M_jj |qdot_j|^2`` (twice its peak strain plus
    kinetic energy for a lightly damped mode), normalised over the coordinates.
    """
    n_q = modal.n_q
    k = np.diag(np.asarray(modal.stiffness_matrix, dtype=float))
    m = np.diag(np.asarray(modal.mass_matrix, dtype=float))
    q, qd = vectors[:n_q], vectors[n_q : 2 * n_q]
    e = k[:, None] * np.abs(q) ** 2 + m[:, None] * np.abs(qd) ** 2
    e = np.where(np.isfinite(e), e, 0.0)
    total = np.maximum(e.sum(axis=0, keepdims=True), 1e-300)
    return (e / total).T


def branch_names(energy: np.ndarray, labels: tuple) -> tuple:
    """Names of branches from their energy fractions, e.g. ``"C1 (B1 23 %)"``.

    The dominant coordinate names the branch; every other one with at least
    :data:`LABEL_MIN_FRACTION` of the energy follows in brackets with its percentage. Equal
    names get ``#2``, ``#3`` in order. The name depends on the eigenvector only, so a rerun of
    the same wing gives the same names.

    Parameters
    ----------
    energy : ndarray, shape (n_branches, n_q)
    labels : tuple of str, length n_q

    Returns
    -------
    tuple of str
    """
    names = []
    for e in np.asarray(energy, dtype=float):
        order = np.argsort(e)[::-1]
        head = labels[order[0]]
        extra = [f"{labels[j]} {100 * e[j]:.0f} %" for j in order[1:] if e[j] >= LABEL_MIN_FRACTION]
        names.append(head + (f" ({', '.join(extra)})" if extra else ""))
    seen: dict = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n} #{seen[n]}")
    return tuple(out)


def _pk(case, speeds, speed_tol_m_s, t0) -> FlutterResult:
    import time

    from aeroservo.aeroelastic.pk import wing_pk
    from aeroservo.structure import build_modal_model

    model = build_modal_model(case)
    res = wing_pk(model, case, speeds, speed_tol_m_s=speed_tol_m_s)
    freq = np.abs(np.asarray(res.eigenvalues))
    return FlutterResult(
        method="pk",
        speeds_m_s=np.asarray(res.speeds_m_s, dtype=float),
        alpha_rad=np.full(len(res.speeds_m_s), np.nan),
        frequencies_rad_s=freq,
        damping_ratio=np.asarray(res.damping_ratio, dtype=float),
        branch_labels=tuple(res.root_labels),
        flutter_speed_m_s=res.flutter_speed_m_s,
        flutter_frequency_rad_s=res.flutter_frequency_rad_s,
        flutter_branch=None if res.flutter is None else int(res.flutter.root),
        divergence_speed_m_s=res.divergence_speed_m_s,
        seconds=time.perf_counter() - t0,
    )


# ---------------------------------------------------------------------- march check
def march_growth_check(
    case,
    speeds_m_s,
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    duration_s: float = 2.0,
    tip_twist_rad: float = math.radians(0.5),
    fit_window: float = 0.8,
) -> list[dict]:
    """Dominant growth rate of the nonlinear march at each speed (released tip twist).

    The wing starts at the static equilibrium with the wake developed, receives
    ``tip_twist_rad`` through the first torsion mode, and the dominant mode of the tip twist
    over the last ``fit_window`` of ``duration_s`` is fitted (matrix pencil).

    Returns
    -------
    list of dict
        Per speed: ``speed_m_s``, ``alpha_rad``, ``growth_rate_1_s``, ``frequency_rad_s``,
        ``damping_ratio``, ``completed``.
    """
    from aeroservo.config import load_case
    from aeroservo.coupled.march import Disturbance, MarchSettings, simulate
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.results.modal_fit import dominant_mode

    if isinstance(case, str):
        case = load_case(case)
    if not (duration_s > 0):
        raise CaseError(f"duration_s = {duration_s!r}: must be > 0 [s]")
    out = []
    for v in np.atleast_1d(np.asarray(speeds_m_s, dtype=float)):
        v = float(v)
        if trim_lift_N is not None:

            def make(a, v=v):
                return AeroelasticSystem(case, speed_m_s=v, alpha_rad=a)

            alpha, _ = _trim(make, trim_lift_N, trim_guess_rad(case, v, trim_lift_N))
        else:
            if alpha_rad is None:
                raise CaseError("give alpha_rad or trim_lift_N")
            alpha = float(alpha_rad)
        system = AeroelasticSystem(case, speed_m_s=v, alpha_rad=alpha)
        n_steps = int(math.ceil(duration_s / system.dt_s))
        res = simulate(
            system,
            MarchSettings(n_steps=n_steps, disturbance=Disturbance(tip_twist_rad=tip_twist_rad)),
        )
        ds = res.dataset
        t = np.asarray(ds["time"])
        x = np.asarray(ds["tip_twist_rad"])
        fit = dominant_mode(t, x - x.mean(), fit_window=fit_window)
        out.append(
            {
                "speed_m_s": v,
                "alpha_rad": alpha,
                "growth_rate_1_s": float(fit.growth_rate_1_s),
                "frequency_rad_s": float(fit.frequency_rad_s),
                "damping_ratio": float(fit.damping_ratio),
                "completed": bool(res.completed),
            }
        )
    return out
