"""One march of a verification, a pure function of picklable values (:func:`run_verify_task`).

A :class:`VerifyTask` names the speed, the loop (closed or open), the kick or the gust and
the law; :func:`run_verify_task` finds the speed's operating point
(:func:`aeroservo.verify.point.operating_point`, reused by the next task at that speed in
the same process), marches the nonlinear wing (:func:`aeroservo.coupled.march.simulate`),
marches the linear loop from the same start with the same gust, fits the dominant mode of
the tip twist and hands back a :class:`VerifyTaskResult` (its run not yet checked:
:mod:`aeroservo.verify.checks`). The same task gives the same result in this process or on a
worker (:func:`aeroservo.sweeps.run_tasks`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import pickle
import time
from pathlib import Path

import numpy as np

from aeroservo import signals
from aeroservo.errors import AeroservoError, DivergenceError, SolverError
from aeroservo.verify.point import LoopModes, OperatingPoint, operating_point
from aeroservo.verify.results import HISTORY_SIGNALS, GustCase, RunResult
from aeroservo.verify.stats import rms

__all__ = ["NO_EQUILIBRIUM", "VerifyTask", "VerifyTaskResult", "run_verify_task"]


@dataclasses.dataclass(frozen=True)
class VerifyTask:
    """One march of a verification: a pure function of these (picklable) values.

    The operating point (equilibrium, full-order linear model, closed loop and its
    eigen-decomposition) is computed by the task itself, so a task runs the same in this
    process or on any worker (:func:`run_verify_task`); consecutive tasks at one speed in one
    process reuse it (:data:`_POINT_CACHE`).
    """

    index: int
    name: str
    case_toml: str
    controller: object
    actuator: object
    speed_m_s: float
    alpha_rad: float | None
    trim_lift_N: float | None
    loop: str
    kick_tip_twist_rad: float
    gust: GustCase | None
    duration_s: float
    fit_window: float
    root_locus_scales: tuple | None = None


@dataclasses.dataclass(frozen=True, eq=False)
class VerifyTaskResult:
    """What a task hands back: the run (checks not yet applied), its dataset, the speed's
    aeroelastic eigenvalues, the designed loop's root locus (closed-loop kick tasks asked for
    one), or the reason no equilibrium was found."""

    index: int
    run: RunResult | None
    dataset: object = None
    eigenvalues: dict | None = None
    root_locus: object = None
    failure: str = ""


#: Operating points kept per process (the closed- and open-loop task of a speed share one).
_POINT_CACHE: dict = {}
_POINT_CACHE_SIZE = 1


def _march_linear(loop, x0: np.ndarray, w: np.ndarray | None, n: int) -> dict:
    """March the discrete loop ``n`` samples from ``x0`` with gust input ``w`` (or none)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (loop.A, loop.B, loop.C, loop.D))
    inputs = list(loop.input_labels)
    u = np.zeros((n, B.shape[1]))
    if w is not None and signals.GUST_VELOCITY in inputs:
        u[:, inputs.index(signals.GUST_VELOCITY)] = w[:n]
    x = x0.copy()
    Y = np.empty((n, C.shape[0]))
    for k in range(n):
        Y[k] = C @ x + D @ u[k]
        x = A @ x + B @ u[k]
    outs = list(loop.output_labels)
    return {name: Y[:, outs.index(name)] for name in outs}


def _initial_state(loop, system, disturbance) -> np.ndarray:
    """The kick's modal offsets in the loop's state (``q_*``, ``qdot_*``), the rest zero."""
    n_q = system.model.stiffness_matrix.shape[0]
    dq, dqd = disturbance.apply(system, np.zeros(n_q), np.zeros(n_q))
    labels = list(loop.state_labels)
    x0 = np.zeros(len(labels))
    for i, lab in enumerate(system.model.labels):
        if f"q_{lab}" in labels:
            x0[labels.index(f"q_{lab}")] = dq[i]
        if f"qdot_{lab}" in labels:
            x0[labels.index(f"qdot_{lab}")] = dqd[i]
    return x0


def _fit_kick(t, twist, modes: LoopModes, fit_window: float) -> tuple:
    """The march's tip twist identified with every mode free (:func:`aeroservo.verify.fit.
    free_fit`), then paired with the loop's predicted aeroelastic poles
    (:func:`aeroservo.verify.fit.pair_modes`): ``(modes, fit)``, each mode a dict (the
    reported one first); ``((), None)`` when nothing is left to fit."""
    from aeroservo.verify.fit import free_fit, pair_modes

    try:
        fit = free_fit(t, twist, modes.dt_s, fit_window=fit_window)
    except AeroservoError:  # e.g. a response decayed to round-off
        return (), None
    paired = pair_modes(fit, modes.s)
    dominant = max(range(len(paired)), key=lambda i: paired[i]["energy_share"])
    if dominant:
        paired[dominant]["select"] = "dominant"
    return tuple(paired), fit


def _stats(x: np.ndarray) -> tuple[float, float]:
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else 0.0, rms(x)


def _nonlinear_histories(ds, system, statics: dict, gust_run: bool) -> dict:
    out = {}
    span = float(system.case.geometry.semispan_m)
    for name in HISTORY_SIGNALS:
        if name == signals.TIP_BENDING:
            if "tip_bending_m" in ds:
                x = np.asarray(ds["tip_bending_m"].values, dtype=float)
            else:
                x = np.asarray(ds["tip_bending_pct"].values, dtype=float) / 100.0 * span
        else:
            x = np.asarray(ds[name].values, dtype=float)
        # gust runs: the first samples are the equilibrium itself (the gust arrives later)
        ref = x[0] if gust_run and name != signals.AILERON_DEFLECTION else statics[name]
        out[name] = x - ref
    return out


def _run(
    point: OperatingPoint,
    case,
    *,
    name: str,
    controller,
    actuator,
    disturbance,
    gust: GustCase | None,
    duration_s: float,
    fit_window: float,
    out_dir: Path | None,
) -> tuple[RunResult, object]:
    from aeroservo.coupled.march import Disturbance, MarchSettings, simulate
    from aeroservo.coupled.system import AeroelasticSystem

    t0 = time.perf_counter()
    speed = point.speed_m_s
    plain = AeroelasticSystem(case, speed_m_s=speed, alpha_rad=point.alpha_rad)
    field = None if gust is None else gust.field(plain.dt_s)
    system = (
        plain
        if field is None
        else AeroelasticSystem(case, speed_m_s=speed, alpha_rad=point.alpha_rad, gust=field)
    )
    dist = disturbance if disturbance is not None else Disturbance()
    n_steps = int(math.ceil(duration_s / system.dt_s))
    settings = MarchSettings(
        n_steps=n_steps, disturbance=dist, controller=controller, actuator=actuator
    )
    res = simulate(system, settings)
    ds = res.dataset
    t = np.asarray(ds["time"].values, dtype=float)
    nl = _nonlinear_histories(ds, system, point.statics, gust is not None)

    loop = point.closed_loop if controller is not None else point.open_loop
    x0 = _initial_state(loop, system, dist)
    w = None
    if field is not None:
        # the linear model's gust input is uniform over the wing: the field at the root
        # leading edge (the wavelengths of interest are tens of chords)
        w = np.array([float(np.ravel(field.vertical_velocity_m_s(np.zeros(1), tk))[0]) for tk in t])
    lin_all = _march_linear(loop, x0, w, t.size)
    lin = {}
    for nm in HISTORY_SIGNALS:
        if nm in lin_all:
            lin[nm] = lin_all[nm]
        elif nm == signals.AILERON_DEFLECTION:
            lin[nm] = np.zeros(t.size)  # open loop: the aileron stays at zero
    if len(case.surfaces) > 1:  # several surfaces: each one's linear deflection too
        for sf in case.surfaces:
            nm = f"{sf.name}_deflection_rad"
            lin[nm] = lin_all[nm] if nm in lin_all else np.zeros(t.size)

    zeta_nl = om_nl = zeta_lin = om_lin = fit = None
    fitted: tuple = ()
    if gust is None and res.completed:
        modes = point.closed_modes if controller is not None else point.open_modes
        fitted, fit = _fit_kick(t, nl[signals.TIP_TWIST], modes, fit_window)
        if fitted:
            f = fitted[0]
            zeta_nl, om_nl = f["nonlinear_damping_ratio"], f["frequency_rad_s"]
            zeta_lin, om_lin = f["linear_damping_ratio"], f["linear_frequency_rad_s"]

    beta = np.asarray(ds[signals.AILERON_DEFLECTION].values, dtype=float)
    cmd = np.asarray(ds[signals.AILERON_COMMAND].values, dtype=float)
    if "actuator_rate_rad_s" in ds:
        rate = np.asarray(ds["actuator_rate_rad_s"].values, dtype=float)
    else:
        rate = np.gradient(beta, t)
    peak, rms = {}, {}
    for nm, x in nl.items():
        peak[nm], rms[nm] = _stats(x)
    peak["aileron_rate_rad_s"], rms["aileron_rate_rad_s"] = _stats(rate)
    path = None
    if out_dir is not None:
        from aeroservo.results.dataset import write_dataset_atomic

        path = write_dataset_atomic(ds, Path(out_dir) / f"{name}.nc")
    result = RunResult(
        name=name,
        speed_m_s=float(speed),
        alpha_rad=float(point.alpha_rad),
        dt_s=float(system.dt_s),
        loop="closed" if controller is not None else "open",
        disturbance=_describe_disturbance(dist, gust),
        time_s=t,
        nonlinear=nl,
        linear=lin,
        nonlinear_damping_ratio=zeta_nl,
        nonlinear_frequency_rad_s=om_nl,
        linear_damping_ratio=zeta_lin,
        linear_frequency_rad_s=om_lin,
        peak=peak,
        rms=rms,
        max_aileron_command_rad=float(np.max(np.abs(cmd))) if cmd.size else 0.0,
        max_aileron_rad=float(np.max(np.abs(beta))) if beta.size else 0.0,
        max_aileron_rate_rad_s=peak["aileron_rate_rad_s"],
        completed=bool(res.completed),
        stop_reason=str(ds.attrs.get("stop_reason", "")),
        fitted_modes=fitted,
        path=path,
        seconds=time.perf_counter() - t0,
        fit_residual=None if fit is None else fit.residual,
        identified=None if fit is None else fit.identified,
        fit_note="" if fit is None else fit.why_not,
    )
    return result, ds


def _describe_disturbance(dist, gust: GustCase | None) -> str:
    if gust is not None:
        return gust.describe()
    parts = []
    if dist.tip_twist_rad:
        parts.append(f"tip twist kick {math.degrees(dist.tip_twist_rad):g} deg")
    if dist.tip_bending_m:
        parts.append(f"tip bending kick {dist.tip_bending_m:g} m")
    if dist.tip_twist_rate_rad_s:
        parts.append(f"tip twist rate kick {math.degrees(dist.tip_twist_rate_rad_s):g} deg/s")
    return ", ".join(parts) or "none"


NO_EQUILIBRIUM = "no static equilibrium"


def _cached_point(task: VerifyTask, case):
    law = hashlib.sha256(pickle.dumps((task.controller, task.actuator))).hexdigest()
    key = (task.case_toml, task.speed_m_s, task.alpha_rad, task.trim_lift_N, law)
    if key not in _POINT_CACHE:
        if len(_POINT_CACHE) >= _POINT_CACHE_SIZE:
            _POINT_CACHE.clear()
        alpha = None if task.alpha_rad is None else float(task.alpha_rad)
        _POINT_CACHE[key] = operating_point(
            case, task.speed_m_s, alpha, task.trim_lift_N, task.controller, task.actuator
        )
    return _POINT_CACHE[key]


NO_EQUILIBRIUM = "no static equilibrium"


def run_verify_task(task: VerifyTask) -> VerifyTaskResult:
    """Fly one verification task (the function :func:`aeroservo.sweeps.run_tasks` maps).

    Examples
    --------
    A task marches the wing (seconds to minutes); ``tests/verify/test_verify_executor.py``
    runs the same tasks serially and on dask workers:

    >>> from aeroservo.config import case_to_toml, load_case
    >>> from aeroservo.verify import thesis_velocity_law
    >>> case = load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> task = VerifyTask(
    ...     index=0, name="kick_100mps_closed", case_toml=case_to_toml(case),
    ...     controller=thesis_velocity_law(case, -1.0, 10.0, [100.0]), actuator=None,
    ...     speed_m_s=100.0, alpha_rad=0.02, trim_lift_N=None, loop="closed",
    ...     kick_tip_twist_rad=0.0035, gust=None, duration_s=0.5, fit_window=1.0,
    ... )
    >>> result = run_verify_task(task)  # doctest: +SKIP
    >>> result.run.completed  # doctest: +SKIP
    True
    """
    import tomllib

    from aeroservo.config import case_from_dict
    from aeroservo.coupled.march import Disturbance

    case = case_from_dict(tomllib.loads(task.case_toml), "verification task")
    try:
        point = _cached_point(task, case)
    except (DivergenceError, SolverError) as exc:  # no equilibrium: a failed run, listed
        return VerifyTaskResult(task.index, None, failure=f"{NO_EQUILIBRIUM}: {exc}")
    kick = None if task.gust is not None else Disturbance(tip_twist_rad=task.kick_tip_twist_rad)
    try:
        run, ds = _run(
            point,
            case,
            name=task.name,
            controller=task.controller if task.loop == "closed" else None,
            actuator=task.actuator,
            disturbance=kick,
            gust=task.gust,
            duration_s=task.duration_s,
            fit_window=task.fit_window,
            out_dir=None,
        )
    except DivergenceError as exc:  # the march could not take its first step: a failed run
        return VerifyTaskResult(task.index, None, failure=f"the march could not start: {exc}")
    locus = None
    if task.root_locus_scales is not None and task.loop == "closed":
        from aeroservo.verify.locus import designed_loop_locus

        locus = designed_loop_locus(
            point.model,
            task.controller,
            speed_m_s=task.speed_m_s,
            actuator=task.actuator,
            scales=task.root_locus_scales,
            circulation_scale=math.pi * task.speed_m_s * case.geometry.root_chord_m,
        )
    eig = {"open": point.s_open, "closed": point.s_closed}
    return VerifyTaskResult(task.index, run, ds, eig, locus)
