r"""Verification of a controller in the nonlinear march against its linear closed loop.

At every verification speed (:func:`verify_controller`):

1. the static equilibrium (fixed angle or trimmed to a lift) and the full-order
   frozen-wake linear model about it (:func:`aeroservo.linear.linearize`, one march step
   per sample);
2. the linear closed loop ``close_loop(model, controller, actuator)`` — the one model of
   how the march applies a controller (docs/control.md) — and its aeroelastic eigenvalues
   (dense eigen-decomposition of the full-order loop, branches picked by structural share,
   :func:`aeroservo.aeroelastic.structural_mode_mask`);
3. the nonlinear march from the static equilibrium with a kick of the first torsion mode,
   closed loop (actuator limits active) and open loop; the dominant mode of the tip twist
   is fitted (matrix pencil, :func:`aeroservo.results.dominant_mode`) and compared with the
   closed-loop eigenvalue nearest the fitted pole (same speed, same step);
4. the linear closed loop marched from the same initial state (the kick's modal offsets;
   every other state at its operating point) for the overlay;
5. optional gust runs (seeded von Kármán turbulence or a 1-cos gust) open and closed loop:
   RMS of the tip twist, tip bending and root bending moment about the equilibrium.

Each run is checked against the requirements (``RunCheck``): decays (where decay is
required), ``|zeta_nonlinear - zeta_linear| <= damping_tolerance``, the aileron command
inside the deflection limit and the surface rate inside the rate limit (a command beyond a
limit is saturated by the march: the law is no longer the linear one it was designed as),
and for a gust case with ``min_rbm_rms_reduction`` the RMS root bending moment reduction.
Runs are independent tasks (:mod:`aeroservo.verify.task`), run one after the other here or on
workers (progress callback). The modules: :mod:`~aeroservo.verify.results` (the data model),
:mod:`~aeroservo.verify.point` (a speed's operating point), :mod:`~aeroservo.verify.task` (one
run), :mod:`~aeroservo.verify.checks` (the requirements) and this one (the orchestration,
:func:`verify_controller` with its :class:`VerifySettings`), which re-exports their public
names.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from aeroservo.errors import CaseError
from aeroservo.progress import ProgressCallback, notify
from aeroservo.verify.checks import DAMPING_TOLERANCE, apply_checks
from aeroservo.verify.point import trim_at_speed as trim_at_speed  # importable here as before
from aeroservo.verify.results import GUST_SIGNALS as GUST_SIGNALS  # importable here as before
from aeroservo.verify.results import HISTORY_SIGNALS as HISTORY_SIGNALS  # (the same)
from aeroservo.verify.results import GustCase, RunResult, VerificationResult, failed_run
from aeroservo.verify.results import RunCheck as RunCheck  # importable here as before
from aeroservo.verify.task import NO_EQUILIBRIUM, VerifyTask, VerifyTaskResult, run_verify_task

__all__ = ["VerifySettings", "verify_controller"]


def _check_speeds(speeds_m_s) -> np.ndarray:
    speeds = np.atleast_1d(np.asarray(speeds_m_s, dtype=float)).ravel()
    if speeds.size == 0:
        raise CaseError("speeds_m_s = []: give at least one verification speed > 0 [m/s]")
    if not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise CaseError(f"speeds_m_s = {speeds.tolist()}: every speed must be finite and > 0 [m/s]")
    return speeds


@dataclasses.dataclass(frozen=True, eq=False)
class VerifySettings:
    """What :func:`verify_controller` flies (frozen, validated).

    Attributes
    ----------
    speeds_m_s : array_like of float
        Verification speeds [m/s] (design speeds, off-design speeds, past the closed-loop
        flutter speed); kept as a float array.
    alpha_rad, trim_lift_N : float, optional
        Fixed root angle [rad], or trim each speed to this lift [N] (the trim starts from a
        rule of the speed alone, :func:`trim_at_speed`; ``alpha_rad`` is then not used).
        One of them is required.
    actuator : Actuator or SurfaceActuators, optional
        Default: :func:`aeroservo.verify.surfaces.case_actuator` (``[aileron]``: the ideal
        actuator with its limits; ``[[control_surfaces]]``: each surface's own actuator and
        limits, every surface's deflection and rate checked against its own).
    kick_tip_twist_rad : float
        Tip twist given through the first torsion mode at release [rad].
    duration_s : float
        Length of each kick run [s].
    fit_window : float
        Fraction of the record (its end) the damping is fitted on; 1 (default): from the
        release, where a heavily damped mode is largest (the fit's model holds the
        transient, :mod:`aeroservo.verify.fit`).
    gusts : sequence of GustCase
        Gust runs, open and closed loop.
    open_loop : bool
        Also march each kick run open loop.
    require_decay_m_s : float, optional
        Speeds above this need not decay (past the closed-loop flutter speed: only the
        agreement with the linear prediction is checked); default: all must decay.
    damping_tolerance : float
        Allowed ``|zeta_nonlinear - zeta_linear|``.
    root_locus_scales : array_like, optional
        Gain scales of the designed loop's root locus at each verification speed (e.g.
        ``numpy.linspace(0, 1.5, 16)``; full-order models, :mod:`aeroservo.verify.locus`);
        default none.

    Examples
    --------
    >>> s = VerifySettings(speeds_m_s=[100.0, 120.0], trim_lift_N=7819.0, duration_s=0.5)
    >>> s.speeds_m_s.tolist(), s.open_loop
    ([100.0, 120.0], True)
    >>> VerifySettings(speeds_m_s=[100.0])
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: give alpha_rad [rad] or trim_lift_N [N]
    """

    speeds_m_s: np.ndarray
    alpha_rad: float | None = None
    trim_lift_N: float | None = None
    actuator: object = None
    kick_tip_twist_rad: float = math.radians(0.2)
    duration_s: float = 1.5
    fit_window: float = 1.0
    gusts: tuple = ()
    open_loop: bool = True
    require_decay_m_s: float | None = None
    damping_tolerance: float = DAMPING_TOLERANCE
    root_locus_scales: tuple | None = None

    def __post_init__(self):
        speeds = _check_speeds(self.speeds_m_s)
        speeds.flags.writeable = False
        object.__setattr__(self, "speeds_m_s", speeds)
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise CaseError(f"duration_s = {self.duration_s!r}: must be > 0 [s]")
        if not (0 < self.fit_window <= 1):
            raise CaseError(f"fit_window = {self.fit_window!r}: must be in (0, 1]")
        if self.trim_lift_N is None and self.alpha_rad is None:
            raise CaseError("give alpha_rad [rad] or trim_lift_N [N]")
        gusts = tuple(self.gusts)
        bad = [g for g in gusts if not isinstance(g, GustCase)]
        if bad:
            raise CaseError(f"gusts: {bad[0]!r} is not a GustCase")
        object.__setattr__(self, "gusts", gusts)
        if self.root_locus_scales is not None:
            from aeroservo.verify.locus import check_scales

            scales = tuple(float(k) for k in check_scales(self.root_locus_scales))
            object.__setattr__(self, "root_locus_scales", scales)

    def decay_required(self, speed_m_s: float) -> bool:
        """Whether a closed-loop kick run at ``speed_m_s`` [m/s] must decay."""
        return self.require_decay_m_s is None or speed_m_s <= self.require_decay_m_s


_SETTINGS = frozenset(f.name for f in dataclasses.fields(VerifySettings))


def _settings(settings: VerifySettings | None, keywords: dict) -> VerifySettings:
    """``settings`` with the keywords' fields replaced (or made from the keywords alone)."""
    unknown = sorted(set(keywords) - _SETTINGS)
    if unknown:
        raise CaseError(
            f"verify_controller: {unknown[0]!r} is not a setting; allowed: {sorted(_SETTINGS)}"
        )
    if settings is None:
        if "speeds_m_s" not in keywords:
            raise CaseError("speeds_m_s is missing: give at least one verification speed [m/s]")
        return VerifySettings(**keywords)
    if not isinstance(settings, VerifySettings):
        raise CaseError(f"settings is a {type(settings).__name__}; a VerifySettings is required")
    return dataclasses.replace(settings, **keywords) if keywords else settings


def _tasks(case, controller, actuator, settings: VerifySettings) -> list[VerifyTask]:
    """Kick tasks (closed, then open loop) per speed, then the gust pairs (open, closed)."""
    from aeroservo.config import case_to_toml

    toml = case_to_toml(case)
    common = dict(
        case_toml=toml,
        controller=controller,
        actuator=actuator,
        alpha_rad=None if settings.alpha_rad is None else float(settings.alpha_rad),
        trim_lift_N=None if settings.trim_lift_N is None else float(settings.trim_lift_N),
        kick_tip_twist_rad=float(settings.kick_tip_twist_rad),
        fit_window=float(settings.fit_window),
    )
    tasks = []
    for v in settings.speeds_m_s:
        tag = f"{v:g}".replace(".", "p")
        for loop in ("closed", "open"):
            if loop == "open" and not settings.open_loop:
                continue
            tasks.append(
                VerifyTask(
                    index=len(tasks),
                    name=f"kick_{tag}mps_{loop}",
                    speed_m_s=float(v),
                    loop=loop,
                    gust=None,
                    duration_s=float(settings.duration_s),
                    root_locus_scales=settings.root_locus_scales,
                    **common,
                )
            )
    for i, g in enumerate(settings.gusts):
        for loop in ("open", "closed"):
            tasks.append(
                VerifyTask(
                    index=len(tasks),
                    name=f"gust{i + 1}_{g.speed_m_s:g}mps_{loop}".replace(".", "p"),
                    speed_m_s=float(g.speed_m_s),
                    loop=loop,
                    gust=g,
                    duration_s=float(g.duration_s),
                    **common,
                )
            )
    return tasks


def verify_controller(
    case,
    controller,
    settings: VerifySettings | None = None,
    *,
    executor=None,
    out_dir=None,
    recorder=None,
    progress: ProgressCallback | None = None,
    **keywords,
) -> VerificationResult:
    """Fly ``controller`` in the nonlinear march beside its linear closed loop.

    Parameters
    ----------
    case : WingCase or str
    controller : Controller
        Any law of the controller protocol (``aeroservo.controllers``).
    settings : VerifySettings, optional
        What to fly: the speeds, the angle or trim, the kick, the gusts, the requirements.
    executor : aeroservo.sweeps.ExecutorOptions, optional
        Where the marches run (:func:`aeroservo.sweeps.run_tasks`); default serially in
        this process. Results are the same either way.
    out_dir : path-like, optional
        Folder for the runs' netCDF files (written atomically as each run arrives).
    recorder : RunRecorder, optional
        Open Rerun recorder: each run's histories go to ``runs/<name>/<signal>``.
    progress : ProgressCallback, optional
        ``progress(run name, done, total)`` after each run (:mod:`aeroservo.progress`).
    **keywords
        Fields of :class:`VerifySettings` (``speeds_m_s=...``, ``trim_lift_N=...``): the
        settings without ``settings``, or replacing its fields.

    Returns
    -------
    VerificationResult

    Examples
    --------
    A verification marches the wing (minutes); ``tests/verify/test_verify.py`` runs it:

    >>> import aeroservo as asv
    >>> from aeroservo.verify import thesis_velocity_law
    >>> case = asv.load_case("luton1991")
    >>> law = thesis_velocity_law(case, -5.0, 50.0, [100.0, 125.0])
    >>> result = verify_controller(  # doctest: +SKIP
    ...     case, law, speeds_m_s=[100.0, 125.0], trim_lift_N=7819.0
    ... )
    >>> result.all_passed  # doctest: +SKIP
    True
    """
    from aeroservo.config import load_case
    from aeroservo.controllers import Controller
    from aeroservo.sweeps.executor import ExecutorOptions, run_tasks
    from aeroservo.verify.surfaces import case_actuator, primary_surface, surface_limits

    t_start = time.perf_counter()
    if isinstance(case, str):
        case = load_case(case)
    if not isinstance(controller, Controller):
        raise CaseError(
            f"controller is a {type(controller).__name__}; a Controller of "
            "aeroservo.controllers is required"
        )
    settings = _settings(settings, keywords)
    actuator = case_actuator(case) if settings.actuator is None else settings.actuator
    by_surface = surface_limits(case, actuator)
    primary = primary_surface(case).name if case.surfaces else next(iter(by_surface))
    limits = by_surface[primary]
    options = ExecutorOptions(workers=0) if executor is None else executor
    if not isinstance(options, ExecutorOptions):
        raise CaseError(f"executor is a {type(options).__name__}; an ExecutorOptions is required")
    out = None if out_dir is None else Path(out_dir)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    tasks = _tasks(case, controller, actuator, settings)
    arrived: dict[int, VerifyTaskResult] = {}
    others: dict[int, tuple] = {}  # the other surfaces' limit checks (several surfaces)

    def take(result: VerifyTaskResult):
        task = tasks[result.index]
        if len(by_surface) > 1 and result.dataset is not None and task.loop == "closed":
            others[result.index] = _surface_checks(result.dataset, by_surface, primary)
        if result.run is None:
            result = dataclasses.replace(
                result, run=failed_run(task.name, task.speed_m_s, result.failure, task.loop)
            )
        elif out is not None:
            from aeroservo.results.dataset import write_dataset_atomic

            path = write_dataset_atomic(result.dataset, out / f"{task.name}.nc")
            result = dataclasses.replace(result, run=dataclasses.replace(result.run, path=path))
        arrived[result.index] = dataclasses.replace(result, dataset=None)
        if recorder is not None and result.run.time_s.size:
            _log_run(recorder, result.run)
        notify(progress, task.name, len(arrived), len(tasks))

    run_tasks(run_verify_task, tasks, options, on_result=take)
    tasks, ordered = _listed(tasks, [arrived[t.index] for t in tasks])
    runs = apply_checks(
        [r.run for r in ordered], tasks, settings.decay_required, settings.damping_tolerance, limits
    )
    runs = [
        dataclasses.replace(run, checks=tuple(run.checks) + others[t.index])
        if t.index in others
        else run
        for t, run in zip(tasks, runs, strict=True)
    ]
    eig = {}
    for t, r in zip(tasks, ordered, strict=True):
        if r.eigenvalues is not None:
            eig.setdefault(float(t.speed_m_s), r.eigenvalues)
    return VerificationResult(
        case_name=case.name,
        controller=controller.describe(),
        actuator=actuator.describe() if hasattr(actuator, "describe") else {},
        speeds_m_s=settings.speeds_m_s,
        runs=tuple(runs),
        gust_cases=settings.gusts,
        eigenvalues=eig,
        seconds=time.perf_counter() - t_start,
        aileron_limits=limits,
        rerun_path=None if recorder is None else getattr(recorder, "path", None),
        root_loci=tuple(r.root_locus for r in ordered if r.root_locus is not None),
        executor=options.describe(),
    )


def _surface_checks(dataset, by_surface: dict, primary: str) -> tuple:
    """Deflection and rate checks of the surfaces other than the primary one (whose checks
    :func:`~aeroservo.verify.checks.apply_checks` makes), each against its own limits: the
    deflection reached (the march clips the command at the stop) and the rate."""
    from aeroservo.verify.surfaces import surface_histories

    got = surface_histories(dataset, list(by_surface))
    checks = []
    for name, (max_defl, max_rate) in by_surface.items():
        if name == primary:
            continue
        beta, rate = (float(np.max(np.abs(x))) if x.size else 0.0 for x in got[name])
        ok = beta < 0.999 * max_defl
        reason = (
            ""
            if ok
            else f"{math.degrees(beta):.2f} deg at the {math.degrees(max_defl):.2f} deg stop"
        )
        checks.append(RunCheck(f"{name} deflection", beta, max_defl, "rad", "<=", ok, reason))
        ok = rate <= max_rate * (1 - 1e-6)
        reason = (
            ""
            if ok
            else f"{math.degrees(rate):.1f} deg/s reaches the {math.degrees(max_rate):.1f} "
            "deg/s rate limit"
        )
        checks.append(RunCheck(f"{name} rate", rate, max_rate, "rad/s", "<=", ok, reason))
    return tuple(checks)


def _listed(tasks: list, ordered: list) -> tuple[list, list]:
    """The tasks and results listed: a speed without equilibrium once, as its closed-loop run
    (a run whose march could not start is listed as itself)."""
    keep = [
        i
        for i, (t, r) in enumerate(zip(tasks, ordered, strict=True))
        if r.failure == "" or t.loop == "closed" or not r.failure.startswith(NO_EQUILIBRIUM)
    ]
    return [tasks[i] for i in keep], [ordered[i] for i in keep]


def _log_run(recorder, run: RunResult) -> None:
    """The run's histories at ``runs/<name>/{nonlinear,linear}/<signal>`` (one entity path
    per run in one recording)."""
    import rerun as rr

    rec = recorder.stream()
    indexes = [
        rr.TimeColumn("step", sequence=np.arange(run.time_s.size)),
        rr.TimeColumn("t", duration=run.time_s),
    ]
    for kind, hist in (("nonlinear", run.nonlinear), ("linear", run.linear)):
        for name, values in hist.items():
            entity = f"runs/{run.name}/{kind}/{name}"
            rec.log(entity, rr.SeriesLines(names=f"{run.name} {kind} {name}"), static=True)
            rec.send_columns(
                entity,
                indexes=indexes,
                columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)),
            )
