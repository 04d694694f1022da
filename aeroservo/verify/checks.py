"""The requirements of a verification, applied to its runs (:func:`apply_checks`).

Each run is checked (:func:`run_checks`): the march completed; the free fit of its tip
twist identified it (residual and order spread within their bounds: otherwise the run is
'not identified' and its decay and agreement are not evaluated, so it cannot pass); it
decays where decay is required; ``|zeta_nonlinear - zeta_linear| <= damping_tolerance`` for
every identified mode, against the predicted pole paired with it after the fit (a mode
with no predicted partner fails); the
aileron command inside the deflection limit and the surface rate inside the rate limit (a
command beyond a limit is saturated by the march: the law is no longer the linear one it was
designed as); and for a gust case its RMS requirements, closed against open loop
(:func:`gust_checks`).
"""

from __future__ import annotations

import dataclasses
import math

from aeroservo import signals
from aeroservo.verify.fit import FIT_RESIDUAL_BOUND
from aeroservo.verify.results import GustCase, RunCheck, RunResult

__all__ = [
    "AGREEMENT_CHECK",
    "DAMPING_TOLERANCE",
    "FIT_CHECK",
    "apply_checks",
    "gust_checks",
    "run_checks",
]

#: |zeta_nonlinear - zeta_linear| allowed (issue 8: "fitted damping within 0.01").
DAMPING_TOLERANCE = 0.01
#: Name of the check that the free fit identified the march (residual and order spread).
FIT_CHECK = "free fit identified (residual)"
#: Name of the check of every identified mode against its paired prediction.
AGREEMENT_CHECK = "|zeta_nonlinear - zeta_linear|"


def run_checks(
    run: RunResult, *, require_decay: bool, tol: float, limits: tuple[float, float]
) -> tuple:
    """The requirements of one run, each a :class:`~aeroservo.verify.results.RunCheck`.

    Parameters
    ----------
    run : RunResult
    require_decay : bool
        The run must decay (fitted nonlinear damping ratio > 0).
    tol : float
        Allowed ``|zeta_nonlinear - zeta_linear|`` of every fitted mode.
    limits : (float, float)
        The actuator's deflection [rad] and rate [rad/s] limits (closed-loop runs).

    Returns
    -------
    tuple of RunCheck

    Examples
    --------
    A closed-loop kick run (its fitted and linear damping, its largest command and rate):

    >>> import dataclasses, math
    >>> from aeroservo.verify.results import failed_run
    >>> run = dataclasses.replace(failed_run("kick_100mps_closed", 100.0, ""), completed=True,
    ...     nonlinear_damping_ratio=0.050, linear_damping_ratio=0.052, checks=(),
    ...     identified=True, fit_residual=2e-5,
    ...     max_aileron_command_rad=0.01, max_aileron_rate_rad_s=0.2)
    >>> checks = run_checks(run, require_decay=True, tol=0.01, limits=(math.radians(10.0), 1.0))
    >>> [(c.name, c.passed) for c in checks]  # doctest: +NORMALIZE_WHITESPACE
    [('free fit identified (residual)', True), ('decays (nonlinear damping ratio)', True),
     ('|zeta_nonlinear - zeta_linear|', True), ('aileron deflection', True),
     ('aileron rate', True)]

    The same run with a fit that missed its residual bound: not identified, so its decay
    and agreement are not evaluated, and the run does not pass:

    >>> noisy = dataclasses.replace(run, identified=False, fit_residual=0.05,
    ...     fit_note="fit residual 5.00e-02 > 0.01")
    >>> checks = run_checks(noisy, require_decay=True, tol=0.01, limits=(math.radians(10.0), 1.0))
    >>> [(c.name, c.passed) for c in checks][:3]  # doctest: +NORMALIZE_WHITESPACE
    [('free fit identified (residual)', False), ('decays (nonlinear damping ratio)', None),
     ('|zeta_nonlinear - zeta_linear|', None)]
    >>> dataclasses.replace(noisy, checks=checks).passed
    False
    """
    max_defl, max_rate = limits
    checks = []
    if not run.completed:
        checks.append(
            RunCheck("march completed", 0.0, 1.0, "1", ">=", False, f"stopped: {run.stop_reason}")
        )
    checks += _damping_checks(run, require_decay, tol)
    if run.loop == "closed":
        ok = run.max_aileron_command_rad <= max_defl * (1 + 1e-9)
        checks.append(
            RunCheck(
                "aileron deflection",
                run.max_aileron_command_rad,
                max_defl,
                "rad",
                "<=",
                ok,
                ""
                if ok
                else f"command {math.degrees(run.max_aileron_command_rad):.2f} deg exceeds the "
                f"{math.degrees(max_defl):.2f} deg limit (saturated)",
            )
        )
        ok = run.max_aileron_rate_rad_s <= max_rate * (1 - 1e-6)
        checks.append(
            RunCheck(
                "aileron rate",
                run.max_aileron_rate_rad_s,
                max_rate,
                "rad/s",
                "<=",
                ok,
                ""
                if ok
                else f"{math.degrees(run.max_aileron_rate_rad_s):.1f} deg/s reaches the "
                f"{math.degrees(max_rate):.1f} deg/s rate limit",
            )
        )
    return tuple(checks)


def _damping_checks(run: RunResult, require_decay: bool, tol: float) -> list:
    """The free fit identified; decay; every identified mode against its paired prediction."""
    if run.identified is None and run.nonlinear_damping_ratio is None:
        if require_decay and run.completed:  # nothing was fitted
            return [RunCheck("decays (nonlinear damping ratio)", None, 0.0, "1", ">=", None)]
        return []
    out = []
    if run.identified is not None:
        ok = bool(run.identified)
        out.append(
            RunCheck(
                FIT_CHECK,
                run.fit_residual,
                FIT_RESIDUAL_BOUND,
                "1",
                "<=",
                ok,
                "" if ok else f"not identified: {run.fit_note}",
            )
        )
        if not ok:  # a fit that does not hold says nothing of decay or agreement
            if require_decay:
                out.append(RunCheck("decays (nonlinear damping ratio)", None, 0.0, "1", ">=", None))
            out.append(RunCheck(AGREEMENT_CHECK, None, tol, "1", "<=", None))
            return out
    zn = run.nonlinear_damping_ratio
    if require_decay:
        ok = zn > 0
        out.append(
            RunCheck(
                "decays (nonlinear damping ratio)",
                zn,
                0.0,
                "1",
                ">=",
                ok,
                "" if ok else f"the march grows: identified zeta = {zn:+.4f}",
            )
        )
    # every identified mode carrying the response must agree with its paired prediction
    modes = run.fitted_modes or (
        {
            "nonlinear_damping_ratio": zn,
            "linear_damping_ratio": run.linear_damping_ratio,
            "frequency_rad_s": run.nonlinear_frequency_rad_s or 0.0,
        },
    )
    unpaired = [m for m in modes if m["linear_damping_ratio"] is None]
    if unpaired:
        m = unpaired[0]
        out.append(
            RunCheck(
                AGREEMENT_CHECK,
                None,
                tol,
                "1",
                "<=",
                False,
                f"the march's mode at {m['frequency_rad_s']:.2f} rad/s (zeta "
                f"{m['nonlinear_damping_ratio']:+.4f}) has no predicted pole near it",
            )
        )
        return out
    worst = max(modes, key=lambda m: abs(m["nonlinear_damping_ratio"] - m["linear_damping_ratio"]))
    zn, zl = worst["nonlinear_damping_ratio"], worst["linear_damping_ratio"]
    diff = abs(zn - zl)
    ok = diff <= tol
    out.append(
        RunCheck(
            AGREEMENT_CHECK,
            diff,
            tol,
            "1",
            "<=",
            ok,
            "" if ok else f"{zn:+.4f} (march) vs {zl:+.4f} (linear), {diff:.4f} > {tol:g}",
        )
    )
    return out


def gust_checks(open_run: RunResult, closed_run: RunResult, gust: GustCase) -> tuple:
    """The gust case's RMS requirements on the closed-loop run (root bending moment
    reduction; optionally the tip twist's RMS ratio).

    Examples
    --------
    30 % less RMS root bending moment closed loop, 20 % less tip twist:

    >>> import dataclasses
    >>> from aeroservo.verify.results import GustCase, failed_run
    >>> gust = GustCase(speed_m_s=100.0, min_rbm_rms_reduction=0.2, max_tip_twist_rms_ratio=1.0)
    >>> empty = failed_run("gust1_100mps_open", 100.0, "")
    >>> open_run = dataclasses.replace(
    ...     empty, rms={"root_bending_moment_N_m": 100.0, "tip_twist_rad": 0.010}
    ... )
    >>> closed_run = dataclasses.replace(
    ...     empty, rms={"root_bending_moment_N_m": 70.0, "tip_twist_rad": 0.008}
    ... )
    >>> checks = gust_checks(open_run, closed_run, gust)
    >>> [(c.name, round(c.achieved, 3), c.passed) for c in checks]
    [('RMS root bending moment reduction', 0.3, True),
     ('RMS tip twist ratio (closed / open)', 0.8, True)]
    """
    checks = []
    if gust.min_rbm_rms_reduction is not None:
        o = open_run.rms[signals.ROOT_BENDING_MOMENT]
        c = closed_run.rms[signals.ROOT_BENDING_MOMENT]
        red = 1.0 - c / o if o > 0 else math.nan
        ok = bool(red >= gust.min_rbm_rms_reduction)
        checks.append(
            RunCheck(
                "RMS root bending moment reduction",
                red,
                gust.min_rbm_rms_reduction,
                "1",
                ">=",
                ok,
                ""
                if ok
                else f"{100 * red:.1f} % < {100 * gust.min_rbm_rms_reduction:.0f} % required",
            )
        )
    if gust.max_tip_twist_rms_ratio is not None:
        o = open_run.rms[signals.TIP_TWIST]
        ratio = closed_run.rms[signals.TIP_TWIST] / o if o > 0 else math.nan
        ok = bool(ratio <= gust.max_tip_twist_rms_ratio)
        checks.append(
            RunCheck(
                "RMS tip twist ratio (closed / open)",
                ratio,
                gust.max_tip_twist_rms_ratio,
                "1",
                "<=",
                ok,
                "" if ok else f"{ratio:.3f} > {gust.max_tip_twist_rms_ratio:g} allowed",
            )
        )
    return tuple(checks)


def apply_checks(runs: list, tasks: list, speeds_decay, tol: float, limits) -> list:
    """Apply every requirement to the gathered runs, in task order (serial and parallel
    verifications check the same runs the same way).

    Examples
    --------
    A closed-loop kick task at 100 m/s (decay required up to 120 m/s) and its run:

    >>> import dataclasses
    >>> from aeroservo.verify.results import failed_run
    >>> from aeroservo.verify.task import VerifyTask
    >>> task = VerifyTask(
    ...     index=0, name="kick_100mps_closed", case_toml="", controller=None, actuator=None,
    ...     speed_m_s=100.0, alpha_rad=0.02, trim_lift_N=None, loop="closed",
    ...     kick_tip_twist_rad=0.0035, gust=None, duration_s=1.5, fit_window=1.0,
    ... )
    >>> run = dataclasses.replace(failed_run(task.name, 100.0, ""), completed=True,
    ...     nonlinear_damping_ratio=0.050, linear_damping_ratio=0.052,
    ...     identified=True, fit_residual=2e-5)
    >>> (checked,) = apply_checks([run], [task], lambda v: v <= 120.0, 0.01, (0.17, 1.0))
    >>> checked.passed, len(checked.checks)
    (True, 5)
    """
    out = []
    by_name = {r.name: r for r in runs}
    for task, run in zip(tasks, runs, strict=True):
        if not run.completed and run.time_s.size == 0:  # no equilibrium: already failed
            out.append(run)
            continue
        if task.gust is None:
            decay = speeds_decay(task.speed_m_s) and task.loop == "closed"
            checks = run_checks(run, require_decay=decay, tol=tol, limits=limits)
            if task.loop == "open":  # reported beside the closed loop; only the fit's
                checks = tuple(c for c in checks if c.name in (AGREEMENT_CHECK, FIT_CHECK))
        elif task.loop == "open":
            checks = ()
        else:
            checks = run_checks(run, require_decay=False, tol=tol, limits=limits)
            twin = by_name.get(run.name.replace("_closed", "_open"))
            if twin is not None and twin.time_s.size:
                checks += gust_checks(twin, run, task.gust)
        out.append(dataclasses.replace(run, checks=checks))
    return out
