"""One time march of a case: build the system (with its gust), the settings, and run it.

:func:`run_march` is what ``aeroservo simulate`` and ``aeroservo demo`` call; the summary of
the run (dominant mode of the tip twist, peaks) is :func:`aeroservo.results.march_summary`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

from aeroservo.coupled.march import MarchResult, MarchSettings, simulate
from aeroservo.coupled.system import AeroelasticSystem
from aeroservo.coupled.trim import TRIM_FIRST_STEP_RAD, trim_alpha, trim_guess_rad
from aeroservo.errors import ArgumentError

__all__ = ["CaseRun", "run_march"]


@dataclasses.dataclass(frozen=True)
class CaseRun:
    """A march of a case and the system it ran on."""

    #: The coupled system (``system.dt_s`` is the step [s]).
    system: AeroelasticSystem
    #: The march's outcome: dataset, ``completed``, ``stop_reason``, ``steps``.
    result: MarchResult
    #: The settings it ran with (``settings.n_steps`` the steps requested,
    #: ``settings.controller`` the law flown).
    settings: MarchSettings


def _n_steps(n_steps: int | None, duration_s: float | None, dt_s: float, min_steps: int) -> int:
    if (n_steps is None) == (duration_s is None):
        raise ArgumentError("give exactly one of --steps N or --duration-s T")
    if duration_s is not None:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ArgumentError(f"--duration-s = {duration_s!r}: must be > 0")
        n_steps = max(min_steps, int(round(duration_s / dt_s)))
    if not (isinstance(n_steps, int) and n_steps >= 1):
        raise ArgumentError(f"--steps = {n_steps!r}: must be an integer >= 1")
    return n_steps


def _trimmed_alpha(case, speed_m_s: float, lift_N: float, curvature) -> float:
    def make(alpha):
        return AeroelasticSystem(case, speed_m_s=speed_m_s, alpha_rad=alpha, curvature=curvature)

    start = trim_guess_rad(case, speed_m_s, lift_N) - TRIM_FIRST_STEP_RAD / 2
    return trim_alpha(make, lift_N, alpha0_rad=start)[0]


def run_march(
    case,
    *,
    speed_m_s: float,
    alpha_rad: float = 0.0,
    trim_lift_N: float | None = None,
    n_steps: int | None = None,
    duration_s: float | None = None,
    gust=None,
    controller=None,
    curvature: str | None = None,
    min_steps: int = 1,
    progress: Callable[[int, int], None] | None = None,
    recorder=None,
    resume: bool = False,
    **settings,
) -> CaseRun:
    """Build the coupled system of ``case`` and march it in time.

    The system is built first without a gust, so that its time step is known; then the
    number of steps, the gust field and the control law follow from that step (a gust
    changes the system, which is then built again with it), and
    :func:`~aeroservo.coupled.march.simulate` marches.

    Parameters
    ----------
    case, speed_m_s, alpha_rad
        As for :class:`~aeroservo.coupled.system.AeroelasticSystem` (``alpha_rad`` is not
        used with ``trim_lift_N``).
    trim_lift_N : float, optional
        Fly at the root angle whose static equilibrium carries this lift [N]
        (:func:`aeroservo.coupled.trim.trim_alpha` from :func:`~aeroservo.coupled.trim.
        trim_guess_rad`; the angle is the system's ``alpha_rad``).
    n_steps, duration_s : int or float
        Exactly one: the number of steps, or the simulated time [s] (rounded to whole steps,
        at least ``min_steps``).
    gust : GustField, callable or None
        A gust field, or ``gust(dt_s, duration_s) -> GustField`` called once the step is known
        (e.g. :func:`aeroservo.aero.gusts.gust_for_run`).
    controller : controller, callable or None
        A control law (:mod:`aeroservo.controllers`), or ``controller(dt_s) -> law`` called
        once the step is known (a discrete design is discretised to the march's step).
    curvature : {"linear", "nonlinear"} or None
        Bending curvature terms; None: the case's.
    min_steps : int
        Fewest steps a ``duration_s`` is rounded to.
    progress, recorder, resume
        As :func:`aeroservo.coupled.simulate`.
    **settings
        Fields of :class:`~aeroservo.coupled.MarchSettings` (``start``, ``disturbance``,
        ``actuator``, ``checkpoint_every``, ``checkpoint_path``, ``record_every``, ...).

    Returns
    -------
    CaseRun
    """

    if trim_lift_N is not None:
        alpha_rad = _trimmed_alpha(case, speed_m_s, float(trim_lift_N), curvature)

    def system(field=None):
        return AeroelasticSystem(
            case, speed_m_s=speed_m_s, alpha_rad=alpha_rad, gust=field, curvature=curvature
        )

    probe = system()
    n = _n_steps(n_steps, duration_s, probe.dt_s, min_steps)
    field = gust(probe.dt_s, n * probe.dt_s) if callable(gust) else gust
    coupled = probe if field is None else system(field)
    law = controller(coupled.dt_s) if callable(controller) else controller
    march_settings = MarchSettings(n_steps=n, controller=law, **settings)
    result = simulate(coupled, march_settings, progress=progress, recorder=recorder, resume=resume)
    return CaseRun(system=coupled, result=result, settings=march_settings)
