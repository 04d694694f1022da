"""The stages of a design, each a function with a named result (SI units).

:func:`aeroservo.workflows.design.design_controller` composes them in this order:

1. :func:`open_loop_flutter` -> :class:`OpenLoopFlutter`
2. :func:`design_speeds` -> :class:`DesignSpeeds`
3. :func:`design_plants` -> :class:`DesignPlants` (linear models, full-order design plants)
4. :func:`reduce_design_plants` -> :class:`PlantReductions`
5. :func:`synthesize_law` -> :class:`LawSynthesis` (dispatch on the spec's type)
6. :func:`certify_law` -> :class:`Certification` (on every full-order plant)
7. :func:`closed_loop_flutter` -> :class:`ClosedLoopFlutter` (full-order models)
8. :func:`requirement_rows`: pass/fail per requirement.

The nonlinear verification and the report of a design are
:func:`aeroservo.verify.clear_controller`'s (a layer above). Each stage takes the objects a
user holds (a ``WingCase``, a spec model, the previous stages' results) and reports
``progress(stage, done, total)`` when given a callback.

Parallel stages (issue 24 items 3, 4): :func:`open_loop_flutter`, :func:`design_plants`,
:func:`reduce_design_plants`, :func:`synthesize_law` (the IPOPT starts), :func:`certify_law`
and :func:`closed_loop_flutter` take ``executor``: None (serially, in this process, as
before), an :class:`aeroservo.sweeps.ExecutorOptions` or an open session of one (anything
with ``map(fn, tasks, on_result=...)`` returning results in task order; this layer sits
below ``sweeps`` and never imports it). On a cluster each design speed (its linearisation
and plant, its reduction, its certificate) and each IPOPT start is one task; the results
are those of the serial run bit for bit. A lift trim's chain of guesses (each speed's trim
starts from the previous speed's trimmed angle) is found first in this process by the
static trims alone (no linearisation), so every worker trims from the serial guess: a guess
from the rigid wing's angle instead moved the trimmed angle within the trim's lift
tolerance (1e-6 of the lift), and that alone took IPOPT from 17 and 83 iterations to 200
and 180 on the coarse benchmark (the reduced NLP is that sensitive to its data).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import time

import numpy as np

from aeroservo import signals
from aeroservo.controllers import (
    Actuator,
    StateSpaceController,
    StaticOutputFeedback,
    SurfaceActuators,
)
from aeroservo.controllers.laws import OnSurface
from aeroservo.design.authority import keep_static_gains
from aeroservo.design.certificate import certify
from aeroservo.design.output_feedback import ControllerStructure, synthesize
from aeroservo.design.plant import design_plant
from aeroservo.design.reduce import reduce_plant
from aeroservo.design.spec import DesignSpec, FixedStructureSpec, LQGSpec, surface_selection
from aeroservo.errors import CaseError, DivergenceError
from aeroservo.progress import ProgressCallback, notify, stage_callback
from aeroservo.workflows.lqg_points import lqg_law

__all__ = [
    "Certification",
    "ClosedLoopFlutter",
    "DesignPlants",
    "DesignSpeeds",
    "LawSynthesis",
    "OpenLoopFlutter",
    "PlantOptions",
    "PlantReductions",
    "GustPredictions",
    "certify_law",
    "closed_loop_flutter",
    "design_plants",
    "design_speeds",
    "gust_requirement_rows",
    "open_executor",
    "open_loop_flutter",
    "parallel",
    "plant_options",
    "predict_design_gust_loads",
    "reduce_design_plants",
    "requirement_rows",
    "synthesize_law",
]


def _quiet(stage: str, done: int, total: int) -> None:
    return None


def parallel(executor) -> bool:
    """True when ``executor`` runs tasks elsewhere than in this process, one after another.

    Examples
    --------
    >>> from aeroservo.workflows.stages import parallel
    >>> parallel(None), parallel(type("Serial", (), {"serial": True})())
    (False, False)
    """
    return executor is not None and not getattr(executor, "serial", False)


@contextlib.contextmanager
def open_executor(executor):
    """An open session of ``executor`` for the ``with`` block: ``executor`` itself when it is
    one (has ``map``) or is serial/None, else ``executor.session()`` opened here.

    Examples
    --------
    >>> from aeroservo.workflows.stages import open_executor
    >>> with open_executor(None) as session:
    ...     session is None
    True
    """
    opens = getattr(executor, "session", None)
    if not parallel(executor) or callable(getattr(executor, "map", None)):
        yield executor
    elif callable(opens):
        with opens() as session:
            yield session
    else:
        raise CaseError(f"executor = {executor!r}: expected ExecutorOptions, a session or None")


@dataclasses.dataclass(frozen=True, eq=False)
class OpenLoopFlutter:
    """Stage 1: the open-loop flutter point the design suppresses.

    Attributes
    ----------
    speed_m_s : float
        Flutter speed [m/s].
    frequency_rad_s : float
        Flutter frequency [rad/s] (labels the certificates' flutter branch).
    sweep : FlutterResult or None
        The sweep that found it (its last bracket); None when the spec gave the point.
    seconds : float
        Wall time [s].
    estimate : WingEstimate or None
        The wing's p-k and divergence estimates the search bracketed from
        (:func:`aeroservo.workflows.envelope.wing_estimate`).
    searched_m_s : tuple of float
        Every speed the UVLM search linearised at before the bisection [m/s].
    """

    speed_m_s: float
    frequency_rad_s: float
    sweep: object = None
    seconds: float = 0.0
    estimate: object = None
    searched_m_s: tuple = ()


#: The UVLM search's first speeds, x the p-k flutter estimate (strip theory and the lattice
#: differ by 5-15 % on the benchmark wings: luton1991 75.8 / 81.2 m/s, Goland 146.7 / 168
#: m/s), then steps of x 1.25 (or / 1.25) while the bracket is open; at most this many steps.
UVLM_BRACKET = (0.8, 1.0, 1.25)
_BRACKET_STEP, _BRACKET_STEPS = 1.25, 4


def _first_unstable(sweep) -> bool:
    """The sweep's first speed already has an undamped branch (the bracket lies lower)."""
    zeta = np.asarray(sweep.damping_ratio, dtype=float)
    return bool(zeta.size and np.nanmin(zeta[0]) < 0.0)


def _uvlm_grids(centre_m_s: float, limit_m_s: float | None):
    """The first UVLM grid around the estimate, capped below the envelope's limit."""
    grid = [r * centre_m_s for r in UVLM_BRACKET]
    if limit_m_s is not None:
        grid = [min(v, limit_m_s) for v in grid]
    return sorted(set(round(v, 1) for v in grid))


def _search_open_loop(case, trim, estimate, limit_m_s, say, executor=None):
    """The UVLM flutter sweep bracketed from the p-k estimate, widened until it brackets."""
    from aeroservo.aeroelastic.flutter import flutter_sweep

    centre = estimate.pk_flutter_speed_m_s
    if centre is None and limit_m_s is None:
        return None, ()
    if centre is None:  # no p-k flutter below divergence: search the whole envelope
        grid = [round(f * limit_m_s, 1) for f in (0.3, 0.5, 0.7, 0.85, 1.0)]
    else:
        grid = _uvlm_grids(centre, limit_m_s)
    searched: list[float] = []
    for _ in range(_BRACKET_STEPS + 1):
        searched.extend(grid)
        kwargs = trim.trim_kwargs(math.radians(2.0))
        if trim.lift_N is not None:
            kwargs["alpha_rad"] = None  # each speed's trim from the rigid wing's angle
        sweep = flutter_sweep(
            case, grid, speed_tol_m_s=1.0, progress=say, executor=executor, **kwargs
        )
        if sweep.flutter_speed_m_s is not None:
            return sweep, tuple(sorted(set(searched)))
        if _first_unstable(sweep) and grid[0] > 1.0:
            grid = [round(grid[0] / _BRACKET_STEP, 1), grid[0]]
        else:
            nxt = grid[-1] * _BRACKET_STEP
            if limit_m_s is not None and grid[-1] >= limit_m_s - 1e-9:
                break
            grid = [grid[-1], round(min(nxt, limit_m_s or nxt), 1)]
    return None, tuple(sorted(set(searched)))


def open_loop_flutter(
    case,
    spec: DesignSpec,
    *,
    progress: ProgressCallback | None = None,
    estimate=None,
    executor=None,
) -> OpenLoopFlutter:
    """The open-loop flutter point: the spec's, or the UVLM linear models' bracketed from
    the wing's own p-k estimate (:data:`UVLM_BRACKET` x its flutter speed, capped below the
    divergence-bounded limit, widened by x 1.25 until it brackets), trimmed as the spec or
    the case says, bisected to 1 m/s.

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
    progress : ProgressCallback, optional
        ``progress("open-loop flutter", done, total)`` per speed of each sweep.
    estimate : WingEstimate, optional
        The wing's estimates (:func:`aeroservo.workflows.envelope.wing_estimate`; computed
        here when not given).
    executor : ExecutorOptions or open session, optional
        Where each sweep's speeds run (the module notes; the same result as serial).

    Returns
    -------
    OpenLoopFlutter

    Raises
    ------
    CaseError
        No flutter below the divergence-bounded limit: names the speeds searched and the
        fields to change.

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> from aeroservo.workflows.stages import open_loop_flutter
    >>> spec = parse_spec({"speeds": {"open_loop_flutter_m_s": 120.0,
    ...                               "open_loop_flutter_frequency_rad_s": 19.0}})
    >>> open_loop_flutter(None, spec).speed_m_s   # given: no sweep, no case needed
    120.0
    """
    from aeroservo.workflows.envelope import speed_limit, wing_estimate

    if spec.speeds.open_loop_flutter_m_s is not None:
        return OpenLoopFlutter(
            spec.speeds.open_loop_flutter_m_s,
            spec.speeds.open_loop_flutter_frequency_rad_s,
            estimate=estimate,
        )
    t0 = time.perf_counter()
    estimate = wing_estimate(case) if estimate is None else estimate
    limit = speed_limit(spec, estimate.divergence_speed_m_s)
    trim = spec.trim.for_case(case)
    notify(progress, "open-loop flutter", 0, len(UVLM_BRACKET))
    sweep, searched = _search_open_loop(
        case, trim, estimate, limit, stage_callback(progress, "open-loop flutter"), executor
    )
    if sweep is None:
        below = "" if limit is None else f" (the divergence-bounded limit {limit:.1f} m/s)"
        raise CaseError(
            f"open-loop flutter: no flutter of the UVLM models at {list(searched)} m/s{below}, "
            f"{trim.describe()}; {estimate.describe()}: nothing to suppress below divergence "
            "(give speeds.open_loop_flutter_m_s and speeds.open_loop_flutter_frequency_rad_s "
            "if the point is known, or change the case)"
        )
    return OpenLoopFlutter(
        sweep.flutter_speed_m_s,
        sweep.flutter_frequency_rad_s,
        sweep,
        time.perf_counter() - t0,
        estimate,
        searched,
    )


@dataclasses.dataclass(frozen=True, eq=False)
class DesignSpeeds:
    """Stage 2: the speeds the law is designed and certified at.

    Attributes
    ----------
    speeds_m_s : ndarray, shape (n_speeds,)
        Ascending [m/s].
    added_m_s : tuple of float
        The LQG points' own speeds added to the spec's (none within 2 % of them) [m/s].
    cuts : tuple of str
        What the divergence-bounded limit cut from the requested speeds (one sentence each).
    """

    speeds_m_s: np.ndarray
    added_m_s: tuple = ()
    cuts: tuple = ()


def _requested_speeds(spec, flutter_m_s, limit_m_s):
    """The spec's speeds (explicit or the relative range), cut at the limit, and the cuts."""
    from aeroservo.workflows.envelope import cut_speeds

    if spec.speeds.speeds_m_s:
        kept, cut = cut_speeds(
            sorted(spec.speeds.speeds_m_s), limit_m_s, "design speeds", "speeds.speeds_m_s"
        )
        if not kept:
            raise CaseError(f"design speeds: {cut}; lower speeds.speeds_m_s")
        return np.array(kept, dtype=float), () if cut is None else (cut,)
    low = spec.speeds.lowest_m_s(flutter_m_s)
    field = "speeds.min_m_s" if spec.speeds.min_m_s is not None else "speeds.min_flutter_ratio"
    top = spec.speeds.max_flutter_ratio * flutter_m_s
    cuts = ()
    if limit_m_s is not None and top > limit_m_s:
        cuts = (
            f"design speeds: the top {top:.1f} m/s (speeds.max_flutter_ratio = "
            f"{spec.speeds.max_flutter_ratio:g} x flutter {flutter_m_s:.1f} m/s) cut to the "
            f"divergence-bounded limit {limit_m_s:.1f} m/s (speeds.max_divergence_ratio = "
            f"{spec.speeds.max_divergence_ratio:g} x divergence)",
        )
        top = limit_m_s
    if top <= low:
        raise CaseError(
            f"design speeds: the top speed {top:.1f} m/s "
            + ("(divergence-bounded) " if cuts else "(speeds.max_flutter_ratio) ")
            + f"is not above the lowest {low:.1f} m/s ({field}): lower {field}"
            + ("" if cuts else " or raise speeds.max_flutter_ratio")
        )
    return np.linspace(low, top, spec.speeds.count), cuts


def design_speeds(
    spec: DesignSpec, open_loop: OpenLoopFlutter, *, limit_m_s: float | None = None
) -> DesignSpeeds:
    """The spec's design speeds, or ``count`` from the lowest (``min_flutter_ratio`` x the
    flutter speed, or ``min_m_s``) to ``max_flutter_ratio`` x the flutter speed, cut at
    ``limit_m_s``; an LQG point's own speed is added unless one is within 2 % of it.

    Parameters
    ----------
    spec : DesignSpec
    open_loop : OpenLoopFlutter
    limit_m_s : float, optional
        The divergence-bounded limit (:func:`aeroservo.workflows.envelope.speed_limit`) [m/s]:
        no design speed above it (a cut is said in ``cuts``).

    Returns
    -------
    DesignSpeeds

    Raises
    ------
    CaseError
        No design speed left: names the speeds and the field to change.

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> from aeroservo.workflows.stages import OpenLoopFlutter, design_speeds
    >>> spec = parse_spec({"speeds": {"min_flutter_ratio": 0.6, "max_flutter_ratio": 1.5,
    ...                               "count": 4}})
    >>> design_speeds(spec, OpenLoopFlutter(100.0, 19.0)).speeds_m_s
    array([ 60.,  90., 120., 150.])
    >>> cut = design_speeds(spec, OpenLoopFlutter(100.0, 19.0), limit_m_s=120.0)
    >>> cut.speeds_m_s, len(cut.cuts)
    (array([ 60.,  80., 100., 120.]), 1)
    >>> lqg = parse_spec({"structure": "lqg", "sensor_noise_rms": [0.1, 0.1],
    ...                   "lqg_flutter_ratio": 1.28, "speeds": {"speeds_m_s": [60.0, 90.0]}})
    >>> design_speeds(lqg, OpenLoopFlutter(100.0, 19.0)).added_m_s
    (128.0,)
    """
    flutter_m_s = open_loop.speed_m_s
    speeds, cuts = _requested_speeds(spec, flutter_m_s, limit_m_s)
    added = []
    points = spec.design_points() if isinstance(spec, LQGSpec) else []
    for point in points:
        if point is None or point.auto_speed:  # "auto": one of these speeds, chosen later
            continue
        explicit = point.design_speed(flutter_m_s)
        if limit_m_s is not None and explicit > limit_m_s:
            cuts = (
                *cuts,
                f"LQG design point {explicit:.1f} m/s not added: above the divergence-bounded "
                f"limit {limit_m_s:.1f} m/s",
            )
            continue
        # a design speed within 2 % of it serves (one model and certificate fewer)
        if not np.any(np.abs(speeds - explicit) <= 0.02 * explicit):
            speeds = np.sort(np.append(speeds, float(explicit)))
            added.append(float(explicit))
    return DesignSpeeds(speeds, tuple(added), tuple(cuts))


@dataclasses.dataclass(frozen=True)
class PlantOptions:
    """The design plant's weights and actuator (``design_plant``'s keywords), SI.

    Attributes
    ----------
    performance_max : dict
        Bryson scale per performance output (tip twist [rad], root bending moment [N m]).
    max_deflection_rad, max_rate_rad_s : float or tuple of float
        The case's aileron limits [rad], [rad/s]; a law on several surfaces: one per
        surface, in the case's order.
    gust_intensity_m2_s : float
        White gust intensity [m^2/s].
    surfaces : SurfaceActuators or None
        A law on several surfaces: the case's actuators of those surfaces (their dynamics
        and limits), appended to the design plant and flown in every loop; None: one
        surface, the ideal actuator with the limits above.
    """

    performance_max: dict
    max_deflection_rad: float
    max_rate_rad_s: float
    gust_intensity_m2_s: float
    surfaces: SurfaceActuators | None = None

    def plant_kwargs(self) -> dict:
        """The keywords of :func:`aeroservo.design.plant.design_plant` (a fresh dict).

        Examples
        --------
        >>> from aeroservo.workflows.stages import PlantOptions
        >>> options = PlantOptions({"tip_twist_rad": 0.0175}, 0.17, 1.7, 1.0)
        >>> sorted(options.plant_kwargs())
        ['gust_intensity_m2_s', 'max_deflection_rad', 'max_rate_rad_s', 'performance_max']
        """
        out = {
            "performance_max": dict(self.performance_max),
            "max_deflection_rad": self.max_deflection_rad,
            "max_rate_rad_s": self.max_rate_rad_s,
            "gust_intensity_m2_s": self.gust_intensity_m2_s,
        }
        if self.surfaces is not None:
            out["actuator"] = self.surfaces
        return out

    def actuator(self) -> Actuator | SurfaceActuators:
        """The aileron the loop flies (the case's limits); several surfaces: their actuators.

        Examples
        --------
        >>> from aeroservo.workflows.stages import PlantOptions
        >>> options = PlantOptions({"tip_twist_rad": 0.0175}, 0.17, 1.7, 1.0)
        >>> options.actuator().max_deflection_rad
        0.17
        """
        if self.surfaces is not None:
            return self.surfaces
        return Actuator(
            max_deflection_rad=self.max_deflection_rad, max_rate_rad_s=self.max_rate_rad_s
        )


def plant_options(case, spec: DesignSpec) -> PlantOptions:
    """The design plant's options: the spec's objective scales, the case's aileron limits.

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec

    Returns
    -------
    PlantOptions

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.design.spec import load_spec
    >>> from aeroservo.workflows.stages import plant_options
    >>> options = plant_options(load_case("luton1991"), load_spec("velocity-multipoint"))
    >>> round(options.performance_max["tip_twist_rad"], 5)   # 1 deg
    0.01745
    """
    perf = {signals.TIP_TWIST: math.radians(spec.objective.max_tip_twist_deg)}
    if spec.objective.max_root_bending_moment_N_m is not None:
        perf[signals.ROOT_BENDING_MOMENT] = spec.objective.max_root_bending_moment_N_m
    chosen = selected_surface(case, spec)
    # several surfaces: each one's own actuator and limits, in the case's order
    bank = None if commanded_surfaces(case, spec) is None else SurfaceActuators.from_case(case)
    if bank is not None:
        deflection = tuple(a.max_deflection_rad for a in bank.actuators)
        rate = tuple(a.max_rate_rad_s for a in bank.actuators)
    else:
        surface = next((sf for sf in case.surfaces if sf.name == chosen), case.aileron)
        deflection = math.radians(surface.max_deflection_deg)
        rate = math.radians(surface.max_rate_deg_s)
    return PlantOptions(
        performance_max=perf,
        max_deflection_rad=deflection,
        max_rate_rad_s=rate,
        gust_intensity_m2_s=spec.objective.gust_intensity_m2_s,
        surfaces=bank,
    )


def commanded_surfaces(case, spec: DesignSpec) -> tuple[str, ...] | None:
    """The surfaces a law on several surfaces commands (every surface of the case, in its
    order), or None for the single-input design (one surface named or the wing's only one).

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec

    Returns
    -------
    tuple of str or None

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.design.spec import parse_spec
    >>> from aeroservo.workflows.stages import commanded_surfaces
    >>> two = load_case("luton1991-two-surface")
    >>> law = {"structure": "static-output"}
    >>> commanded_surfaces(two, parse_spec({**law, "control_surface": "all"}))
    ('flap', 'aileron')
    >>> commanded_surfaces(two, parse_spec({**law, "control_surface": "aileron"})) is None
    True
    """
    names = list(case.surface_names)
    chosen = getattr(spec, "control_surface", None)
    if chosen is None and len(names) > 1:
        raise CaseError(
            f"control_surface: the wing has the surfaces {names}; allowed: one of them, a "
            "list of them or 'all'"
        )
    several = surface_selection(chosen, names)
    if several is None:
        return None
    if list(several) != names:
        # the wing's linear model carries every surface; dropping some of several columns
        # is not built (LinearModel.for_surface keeps one)
        raise CaseError(
            f"control_surface = {spec.control_surface!r}: a law on some of the surfaces "
            f"{names}; allowed: one name or every surface ('all')"
        )
    if isinstance(spec, LQGSpec):
        raise CaseError(
            f"control_surface = {spec.control_surface!r} with structure = 'lqg': the LQG "
            "design is single-input; allowed: one surface, or a static or fixed-order law"
        )
    return several


def selected_surface(case, spec: DesignSpec) -> str | None:
    """The one surface a single-input design flies (its name), or None: the wing's only
    surface unselected, or a law on several surfaces (:func:`commanded_surfaces`).

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.design.spec import parse_spec
    >>> from aeroservo.workflows.stages import selected_surface
    >>> law = {"structure": "static-output"}
    >>> selected_surface(load_case("luton1991"), parse_spec({**law, "control_surface": "all"}))
    'aileron'
    >>> selected_surface(load_case("luton1991"), parse_spec(law)) is None
    True
    """
    chosen = getattr(spec, "control_surface", None)
    if chosen is None or commanded_surfaces(case, spec) is not None:
        return None
    if isinstance(chosen, str) and chosen != "all":
        return chosen
    names = list(case.surface_names)
    picked = [n for n in names if chosen == "all" or n in chosen]
    if not picked:
        raise CaseError(f"control_surface = {chosen!r}: not a surface; allowed: {names}")
    return picked[0]


@dataclasses.dataclass(frozen=True, eq=False)
class DesignPlants:
    """Stage 3: the linear models and the full-order design plants at the design speeds.

    Attributes
    ----------
    speeds_m_s : ndarray, shape (n_speeds,)
    models : list of LinearModel
    plants : list of DesignPlant
        Full order, one per speed.
    flutter_references : list of tuple
        Per speed ``(structural state indices, eigenvector part)`` of the pole nearest the
        open-loop flutter frequency (the certificate's flutter branch).
    options : PlantOptions
    linear_models : dict
        ``{speed [m/s]: LinearModel}``: the cache given to :func:`design_plants`, filled
        (reusable by another design of the case and trim).
    seconds : float
        Wall time [s].
    """

    speeds_m_s: np.ndarray
    models: list
    plants: list
    flutter_references: list
    options: PlantOptions
    linear_models: dict = dataclasses.field(default_factory=dict)
    seconds: float = 0.0


def _linear_model(case, spec, v, guess):
    from aeroservo.linear.linearize import linearize

    trim = spec.trim.for_case(case)
    try:
        model = linearize(case, speed_m_s=float(v), **trim.trim_kwargs(guess))
    except DivergenceError:
        # the trim's second probe is 0.5 deg above the guess, which at high speed can
        # leave the model's range: start 0.5 deg lower (as the flutter sweep does)
        lower = trim.trim_kwargs(guess - math.radians(0.5))
        model = linearize(case, speed_m_s=float(v), **lower)
    if commanded_surfaces(case, spec) is not None:
        return model  # a law on every surface: one input per surface, in the case's order
    surface = selected_surface(case, spec)
    # every surface's steady gains kept before the others' columns go (design.authority)
    return model if surface is None else keep_static_gains(model).for_surface(surface)


@dataclasses.dataclass(frozen=True)
class _SpeedTask:
    """One design speed's linear model (given, or made from the trim guess) and plant."""

    case: object
    spec: DesignSpec
    speed_m_s: float
    guess_rad: float
    model: object
    frequency_rad_s: float
    plant_kwargs: dict


def _speed_task(case, spec, v, guess, cache, open_loop, options) -> _SpeedTask:
    return _SpeedTask(
        case,
        spec,
        float(v),
        guess,
        cache.get(float(v)),
        open_loop.frequency_rad_s,
        options.plant_kwargs(),
    )


def _speed_plant(task: _SpeedTask):
    """``(model, plant, flutter reference)`` at one design speed."""
    v = task.speed_m_s
    model = task.model
    if model is None:
        model = _linear_model(task.case, task.spec, v, task.guess_rad)
    z, vecs, _ = model.eigen()
    s = np.log(z.astype(complex)) / model.dt_s
    k = int(np.argmin(np.abs(np.abs(s) - task.frequency_rad_s)))
    sl = model.structural_slice()
    ref = (np.arange(sl.start, sl.stop), vecs[sl, k])
    plant = design_plant(model.system, task.spec.sensors, speed_m_s=float(v), **task.plant_kwargs)
    return model, plant, ref


def _trimmed_angle(case, v, lift_N, guess):
    """The angle :func:`_linear_model`'s linearisation trims to from ``guess`` (the same
    static trim, without the linearisation) [rad]."""
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.coupled.trim import trim_alpha

    def make(alpha):
        return AeroelasticSystem(case, speed_m_s=float(v), alpha_rad=float(alpha))

    try:
        return trim_alpha(make, float(lift_N), alpha0_rad=float(guess))[0]
    except DivergenceError:  # as _linear_model: start 0.5 deg lower
        return trim_alpha(make, float(lift_N), alpha0_rad=float(guess) - math.radians(0.5))[0]


def _serial_guesses(case, spec, grid, cache):
    """The trim guesses of the serial chain (each speed's from the previous speed's trimmed
    angle), found by the static trims alone, here: the parallel linearisations then trim
    from exactly the serial guesses, so they are the serial models bit for bit."""
    trim = spec.trim.for_case(case)
    guesses, alpha_prev, v_prev = [], None, None
    for v in grid:
        guess = trim.first_guess_rad() if alpha_prev is None else alpha_prev * (v_prev / v) ** 2
        guesses.append(guess)
        model = cache.get(float(v))
        if model is not None:
            alpha_prev = model.operating_point["alpha_rad"]
        elif trim.lift_N is not None:
            alpha_prev = _trimmed_angle(case, v, trim.lift_N, guess)
        else:
            alpha_prev = math.radians(trim.alpha_deg)
        v_prev = float(v)
    return guesses


def _parallel_plants(case, spec, grid, open_loop, cache, options, session, say):
    """Every design speed one task, from the serial chain's trim guess."""
    guesses = _serial_guesses(case, spec, grid, cache)
    tasks = [
        _speed_task(case, spec, v, guess, cache, open_loop, options)
        for v, guess in zip(grid, guesses, strict=True)
    ]
    done = []

    def take(result):
        # kept as it arrives (a store saves it on the progress call): the plant's speed is
        # the task's float(v)
        cache.setdefault(float(result[1].speed_m_s), result[0])
        done.append(result)
        say("linear models", len(done), len(grid))

    out = session.map(_speed_plant, tasks, on_result=take)
    for v, (model, _, _) in zip(grid, out, strict=True):
        cache[float(v)] = cache.get(float(v), model)
    return out


def design_plants(
    case,
    spec: DesignSpec,
    speeds: DesignSpeeds,
    open_loop: OpenLoopFlutter,
    *,
    linear_models=None,
    progress: ProgressCallback | None = None,
    executor=None,
) -> DesignPlants:
    """Linearise at each design speed (trim continued from the previous speed's angle) and
    build the full-order design plant there.

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
    speeds : DesignSpeeds
    open_loop : OpenLoopFlutter
    linear_models : dict, optional
        ``{speed [m/s]: LinearModel}`` reused and filled.
    progress : ProgressCallback, optional
        ``progress("linear models", done, n_speeds)``.
    executor : ExecutorOptions or open session, optional
        Each speed one task (the module notes: a lift trim then starts from the rigid
        wing's angle at each speed, not from the previous speed's trim).

    Returns
    -------
    DesignPlants

    Examples
    --------
    >>> plants = design_plants(case, spec, speeds, open_loop)  # doctest: +SKIP

    (Linearisations: run by tests/design/test_workflow.py.)
    """
    say = progress or _quiet
    options = plant_options(case, spec)
    cache = {} if linear_models is None else linear_models
    t0 = time.perf_counter()
    grid = speeds.speeds_m_s
    say("linear models", 0, len(grid))
    if parallel(executor):
        with open_executor(executor) as session:
            out = _parallel_plants(case, spec, grid, open_loop, cache, options, session, say)
    else:
        out, alpha_prev, v_prev = [], None, None
        for v in grid:
            guess = (
                spec.trim.for_case(case).first_guess_rad()
                if alpha_prev is None
                else alpha_prev * (v_prev / v) ** 2
            )
            out.append(_speed_plant(_speed_task(case, spec, v, guess, cache, open_loop, options)))
            model = cache[float(v)] = out[-1][0]
            alpha_prev, v_prev = model.operating_point["alpha_rad"], float(v)
            say("linear models", len(out), len(grid))
    models, plants, refs = (list(column) for column in zip(*out, strict=True))
    return DesignPlants(grid, models, plants, refs, options, cache, time.perf_counter() - t0)


@dataclasses.dataclass(frozen=True, eq=False)
class PlantReductions:
    """Stage 4: the reduced design plants the synthesis works on.

    Attributes
    ----------
    reductions : list of DesignReduction
        One per design speed (a fixed-structure spec); empty for an LQG spec, whose points
        reduce their own plants in :func:`synthesize_law`.
    seconds : float
        Wall time [s].
    """

    reductions: list
    seconds: float = 0.0


def reduce_design_plants(
    spec: DesignSpec,
    plants: DesignPlants,
    *,
    progress: ProgressCallback | None = None,
    executor=None,
) -> PlantReductions:
    """Balanced truncation of every design plant to ``objective.hankel_tol`` (a
    fixed-structure spec; an LQG spec's points reduce their own plants).

    Parameters
    ----------
    spec : DesignSpec
    plants : DesignPlants
    progress : ProgressCallback, optional
        ``progress("reduction", done, n_speeds)``.
    executor : ExecutorOptions or open session, optional
        Each plant one task (bit for bit the serial reductions).

    Returns
    -------
    PlantReductions

    Examples
    --------
    >>> reductions = reduce_design_plants(spec, plants)  # doctest: +SKIP

    (Needs the full-order plants: run by tests/design/test_workflow.py.)
    """
    if isinstance(spec, LQGSpec):
        return PlantReductions([])
    say = progress or _quiet
    t0 = time.perf_counter()
    reds = []
    n = len(plants.plants)
    say("reduction", 0, n)
    reduce_one = functools.partial(reduce_plant, hankel_tol=spec.objective.hankel_tol)
    if parallel(executor):
        with open_executor(executor) as session:
            count = iter(range(1, n + 1))
            reds = session.map(
                reduce_one, plants.plants, on_result=lambda _: say("reduction", next(count), n)
            )
    else:
        for plant in plants.plants:
            reds.append(reduce_one(plant))
            say("reduction", len(reds), n)
    return PlantReductions(list(reds), time.perf_counter() - t0)


@dataclasses.dataclass(frozen=True, eq=False)
class LawSynthesis:
    """Stage 5: the designed law and how it was found.

    Attributes
    ----------
    law : aeroservo.controllers.Controller
        What the march flies.
    result : SynthesisResult, LQGResult or list of LQGResult
        The synthesis (fixed structure), the LQG, or one LQG per band.
    reductions : list of DesignReduction
        The reduced plants the law was designed on.
    controller_reductions : list
        LQG: per point its ControllerReduction, or None (the full compensator).
    notes : tuple of str
        What the synthesis settled for (a margin or damping target out of reach), and the
        LQG compensators' orders.
    seconds : float
        Wall time [s].
    """

    law: object
    result: object
    reductions: list
    controller_reductions: list = dataclasses.field(default_factory=list)
    notes: tuple = ()
    seconds: float = 0.0


@functools.singledispatch
def _synthesize(spec, case, plants, reductions, open_loop, say, **parallel_kw) -> LawSynthesis:
    raise CaseError(f"structure = {getattr(spec, 'structure', None)!r}: no synthesis for it")


@_synthesize.register
def _(
    spec: FixedStructureSpec,
    case,
    plants,
    reductions,
    open_loop,
    say,
    *,
    executor=None,
    initial_theta=None,
    kept_starts=None,
) -> LawSynthesis:
    speeds = plants.speeds_m_s
    structure = ControllerStructure(
        tuple(spec.sensors),
        tuple(spec.gain_bounds),
        n_states=getattr(spec, "order", 0),
        schedule=getattr(spec, "schedule", "none"),
        reference_speed_m_s=float(np.mean(speeds)),
        n_inputs=plants.plants[0].n_u,
    )
    margins = (
        spec.requirements.gain_margin_db + spec.objective.gain_margin_allowance_db,
        spec.requirements.phase_margin_deg + spec.objective.phase_margin_allowance_deg,
    )
    gust = _gust_band(spec, reductions, open_loop)
    if gust is not None:
        # the margin stage (a penalised Nelder-Mead on the H2 objective) has no gust terms:
        # it traded them away (measured on gla-two-surface, coarse: the RMS root-bending-
        # moment ratio 0.90 of IPOPT's start -> 1.85); with [gust_loads] the margins are
        # certified and judged, not targeted in the synthesis
        margins = None
    say("synthesis", 0, 1)
    synthesis = synthesize(
        [r.plant for r in reductions.reductions],
        structure,
        decay_rate_1_s=spec.objective.decay_rate_1_s,
        damping_ratio=spec.objective.damping_ratio,
        n_starts=spec.objective.n_starts,
        seed=spec.objective.seed,
        margins=margins,
        initial_theta=None if initial_theta is None else initial_theta(structure, speeds),
        executor=executor,
        kept_starts=kept_starts,
        gust_loads=gust,
    )
    say("synthesis", 1, 1)
    notes = [f"synthesis objective {synthesis.objective:.4g}"]
    if gust is not None:
        band = ", ".join(f"{p.speed_m_s:.1f}" for p in gust[1])
        notes.append(f"gust-load terms in the synthesis at {band} m/s (the gust band)")
        if not any(r.get("gust_constraints_met") for r in synthesis.starts):
            notes.append(
                "no start meets the gust-load constraints (tip-twist rise, surfaces at the "
                "design intensity; each start's record: gust_constraints_met): the best "
                "start that misses them is certified instead"
            )
    if gust is not None:
        notes.append(
            "margins not targeted in the synthesis (its margin stage has no gust-load terms): "
            "certified and judged on the full-order loops"
        )
    if synthesis.margins_met is False:
        notes.append(
            f"no start meets {margins[0]:g} dB / {margins[1]:g} deg on the reduced loops: the "
            "best objective is certified instead"
        )
    if not synthesis.damping_met:
        notes.append(
            f"damping ratio {spec.objective.damping_ratio:g} out of reach of this structure "
            "at some design speed: the decay-rate optimum is certified instead"
        )
    law = _fixed_law(spec, structure, synthesis, speeds, plants.plants[0].controls)
    return LawSynthesis(law, synthesis, list(reductions.reductions), [], tuple(notes))


def _gust_band(spec, reductions, open_loop):
    """``(GustLoadSpec, the reduced plants at or below up_to_flutter_ratio x V_f)`` of a spec
    with ``[gust_loads]``, else None (every speed when no open-loop flutter was found)."""
    return _band_of(spec, [r.plant for r in reductions.reductions], open_loop)


def _band_of(spec, plants, open_loop):
    """:func:`_gust_band` of the design plants ``plants``."""
    gspec = getattr(spec, "gust_loads", None)
    if gspec is None:
        return None
    top = _gust_band_top(gspec, open_loop)
    band = [p for p in plants if p.speed_m_s <= top * (1.0 + 1e-12)]
    if not band:
        lowest = min(p.speed_m_s for p in plants)
        raise CaseError(
            f"gust_loads.up_to_flutter_ratio = {gspec.up_to_flutter_ratio!r}: no design speed "
            f"at or below {top:.4g} m/s (the ratio x the open-loop flutter speed); allowed: "
            f"a ratio that reaches the lowest design speed, {lowest:.4g} m/s"
        )
    return gspec, band


def _gust_band_top(gspec, open_loop) -> float:
    """The top of the gust band [m/s]: ``up_to_flutter_ratio`` x the open-loop flutter
    speed (infinite when none was found)."""
    v_f = getattr(open_loop, "speed_m_s", None)
    return math.inf if v_f is None else gspec.up_to_flutter_ratio * float(v_f)


@_synthesize.register
def _(spec: LQGSpec, case, plants, reductions, open_loop, say, **parallel_kw) -> LawSynthesis:
    # one LQG per point (workflows.lqg_points): no starts to spread over workers
    if getattr(spec, "gust_loads", None) is not None:
        raise CaseError(
            "gust_loads: the LQG path has no gust-load term yet; allowed: a fixed-structure "
            "spec (structure = static or fixed-order) for [gust_loads]"
        )
    law, results, reds, creds, notes = lqg_law(
        case,
        spec,
        plants.speeds_m_s,
        plants.models,
        plants.options.plant_kwargs(),
        open_loop.speed_m_s,
        flutter_frequency_rad_s=open_loop.frequency_rad_s,
        progress=say,
    )
    return LawSynthesis(law, results, reds, creds, tuple(notes))


def synthesize_law(
    case,
    spec: DesignSpec,
    plants: DesignPlants,
    reductions: PlantReductions,
    open_loop: OpenLoopFlutter,
    *,
    progress: ProgressCallback | None = None,
    executor=None,
    initial_theta=None,
    kept_starts=None,
) -> LawSynthesis:
    """The law: a fixed structure optimised on every reduced plant at once
    (:func:`aeroservo.design.synthesize`), or one LQG per design point on its own reduced
    plant, carried to continuous time (several points fly as speed bands). Dispatched on
    the spec's type.

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
    plants : DesignPlants
    reductions : PlantReductions
    open_loop : OpenLoopFlutter
    progress : ProgressCallback, optional
        ``progress("synthesis", done, total)`` (total: 1, or the LQG points).
    executor : ExecutorOptions or open session, optional
        A fixed structure's IPOPT starts, one task each
        (:func:`aeroservo.design.synthesize`'s ``executor``; the same result as serial).
    initial_theta : callable, optional
        ``initial_theta(structure, speeds_m_s) -> theta or None``: an extra first start of a
        fixed structure (the warm start from a previous design, :mod:`aeroservo.workflows.
        design`).
    kept_starts : mapping, optional
        A fixed structure's finished IPOPT starts, read and filled
        (:func:`aeroservo.design.synthesize`'s ``kept_starts``; a design's work folder).

    Returns
    -------
    LawSynthesis

    Examples
    --------
    >>> synthesis = synthesize_law(case, spec, plants, reductions, open_loop)  # doctest: +SKIP

    (A synthesis on wing plants: run by tests/design/test_workflow.py; on toy plants,
    :func:`aeroservo.design.synthesize` in tests/design/test_output_feedback.py.)
    """
    t0 = time.perf_counter()
    first = _SurfaceStart(initial_theta, spec, reductions, open_loop, executor)
    out = _synthesize(
        spec,
        case,
        plants,
        reductions,
        open_loop,
        progress or _quiet,
        executor=executor,
        initial_theta=first,
        kept_starts=kept_starts,
    )
    return dataclasses.replace(
        out, notes=(*first.notes, *out.notes), seconds=time.perf_counter() - t0
    )


def _one_surface_plant(plant, k: int):
    """The several-surface design plant with only its ``k``-th command: the other commands'
    columns dropped (their actuators stay, at rest: uncontrollable, unexcited states)."""
    keep = [j for j in range(plant.system.ninputs) if j == k or j >= plant.n_u]
    one = plant.system[:, keep]  # python-control keeps the labels and the step
    return dataclasses.replace(plant, system=one, controls=(plant.controls[k],))


def _embed_theta(theta, structure, k: int) -> np.ndarray:
    """A one-input law's scaled parameters as ``structure``'s (``n_inputs`` surfaces): the
    same law on surface ``k``, zero gains on the others (the rows are surface by surface)."""
    theta = np.asarray(theta, dtype=float).ravel()
    N, ny, nu = structure.n_states, structure.n_y, structure.n_inputs
    if N == 0:
        rows = theta.reshape(-1, 1, ny)
        out = np.zeros((rows.shape[0], nu, ny))
        out[:, k : k + 1] = rows
        return out.ravel()
    a, b = theta[: N * N], theta[N * N : N * N + N * ny]
    C, D = np.zeros((nu, N)), np.zeros((nu, ny))
    C[k] = theta[N * N + N * ny : N * N + N * ny + N]
    D[k] = theta[N * N + N * ny + N :]
    return np.concatenate([a, b, C.ravel(), D.ravel()])


class _SurfaceStart:
    """The first IPOPT start of a fixed structure: the work folder's warm start when it has
    one, else, on several surfaces, the one-surface optimum on the primary surface (the
    aileron, else the first) embedded with zero gains on the others (measured on the coarse
    two-surface wing: 36 IPOPT iterations to the same optimum against 438 from the box's
    seeded samples, docs/design.md "Several surfaces"). Called as ``initial_theta``."""

    def __init__(self, warm, spec, reductions, open_loop, executor):
        self.warm, self.spec, self.reductions = warm, spec, reductions
        self.open_loop, self.executor = open_loop, executor
        self.notes: tuple = ()

    def __call__(self, structure, speeds_m_s):
        theta = None if self.warm is None else self.warm(structure, speeds_m_s)
        if theta is not None or structure.n_inputs == 1:
            return theta
        controls = self.reductions.reductions[0].plant.controls
        names = [c[: -len("_command_rad")] for c in controls]
        k = names.index("aileron") if "aileron" in names else 0
        t0 = time.perf_counter()
        one = [_one_surface_plant(r.plant, k) for r in self.reductions.reductions]
        gust = _band_of(self.spec, one, self.open_loop)
        result = synthesize(
            one,
            dataclasses.replace(structure, n_inputs=1),
            decay_rate_1_s=self.spec.objective.decay_rate_1_s,
            damping_ratio=self.spec.objective.damping_ratio,
            n_starts=self.spec.objective.n_starts,
            seed=self.spec.objective.seed,
            executor=self.executor,
            gust_loads=gust,
        )
        self.notes = (
            f"first start of the {structure.n_inputs}-surface synthesis: the {names[k]}-only "
            f"optimum (objective {result.objective:.4g}, converged {result.converged}, "
            f"{time.perf_counter() - t0:.1f} s), zero gains on the other surfaces",
        )
        return _embed_theta(result.theta, structure, k)


def _fixed_law(spec, structure, synthesis, speeds, controls=(signals.AILERON_COMMAND,)):
    """The designed law as a controller the march flies (aeroservo.controllers).

    A scheduled static law is stored as its gains at the design speeds; the march flies
    them linearly interpolated in speed (exact for ``schedule = "linear"``, a
    piecewise-linear approximation of the quadratic within the design range). A law on
    several surfaces is a :class:`StateSpaceController` with one output per surface
    (``<surface>_command_rad``; no states for a static gain matrix)."""
    if structure.n_inputs > 1:
        return _surfaces_law(spec, structure, synthesis, tuple(controls))
    if structure.n_states == 0:
        coeffs = structure.gains_si(synthesis.theta)
        if structure.schedule == "none":
            return StaticOutputFeedback(sensors=tuple(spec.sensors), gains=coeffs[:1])
        table = np.array([structure.basis(float(v)) @ coeffs for v in speeds])
        return StaticOutputFeedback(
            sensors=tuple(spec.sensors),
            gains=table[:1],
            schedule_speeds_m_s=np.asarray(speeds, dtype=float),
            schedule_gains=table,
        )
    Ac, Bc, Cc, Dc = structure.continuous(synthesis.theta)
    return StateSpaceController(A=Ac, B=Bc, C=Cc, D=Dc, sensors=tuple(spec.sensors), dt_s=0.0)


def _surfaces_law(spec, structure, synthesis, controls):
    if structure.n_states == 0:
        if structure.schedule != "none":
            raise CaseError(
                f"schedule = {structure.schedule!r} with {structure.n_inputs} surfaces: "
                "allowed 'none' (a scheduled gain matrix is not flown)"
            )
        K = structure.gains_si(synthesis.theta)[0]
        ny = structure.n_y
        return StateSpaceController(
            A=np.zeros((0, 0)),
            B=np.zeros((0, ny)),
            C=np.zeros((structure.n_inputs, 0)),
            D=K,
            sensors=tuple(spec.sensors),
            dt_s=0.0,
            outputs=controls,
        )
    Ac, Bc, Cc, Dc = structure.continuous(synthesis.theta)
    return StateSpaceController(
        A=Ac, B=Bc, C=Cc, D=Dc, sensors=tuple(spec.sensors), dt_s=0.0, outputs=controls
    )


@dataclasses.dataclass(frozen=True, eq=False)
class Certification:
    """Stage 6: the law's certificate on every full-order plant.

    Attributes
    ----------
    certificates : list of Certificate
        One per design speed.
    seconds : float
        Wall time [s].
    """

    certificates: list
    seconds: float = 0.0

    @property
    def all_stable(self) -> bool:
        """Every design speed's closed loop has spectral radius < 1.

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> from aeroservo.workflows.stages import Certification
        >>> Certification([SimpleNamespace(spectral_radius=0.99),
        ...                SimpleNamespace(spectral_radius=1.01)]).all_stable
        False
        """
        return all(c.spectral_radius < 1.0 for c in self.certificates)


#: Structural share above which a closed-loop pole counts as an aeroelastic mode besides the
#: n_q largest (velocity_locus.structural_mode_mask). The share is non-dimensional: the
#: eigenvector's squared norm in the modal coordinates over that norm plus the circulations'
#: per unit incidence (divided by pi V c), so it reads the same on any wing and speed. 1e-3
#: counts a pole whose structural amplitude is at least sqrt(1e-3) ~ 3 % of its circulation
#: amplitude per unit incidence: a mode the wing visibly moves in. The lattice's own lag
#: poles (a wake convecting past a wing that hardly moves) lie below it: measured at 60 m/s
#: on luton1991 1e-5 and less, while its 7 structural modes have 1.6e-3 .. 6e-2 and the
#: two-gain loop's slow real poles 4e-2 and 0.27 (those pushed the 100.5 rad/s mode, zeta
#: 0.016, out of the 7 largest: "every mode" read 0.030 without this threshold).
MIN_STRUCTURAL_SHARE = 1e-3


def _select_modes(zv, V, *, labels, n_q, circ):
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask

    return structural_mode_mask(zv, V, labels, n_q, circ, min_share=MIN_STRUCTURAL_SHARE)


@dataclasses.dataclass(frozen=True)
class _CertificateTask:
    """One design speed's certificate: the linear model, its full-order plant, the law."""

    model: object
    plant: object
    flutter_reference: tuple
    law: object
    actuator: object
    root_chord_m: float


def _certify_one(task: _CertificateTask):
    from aeroservo.controllers import close_loop

    model, full = task.model, task.plant
    circ = math.pi * model.operating_point["speed_m_s"] * task.root_chord_m
    select = functools.partial(
        _select_modes, labels=list(model.system.state_labels), n_q=model.n_q, circ=circ
    )
    flown = task.law.for_march(speed_m_s=full.speed_m_s, dt_s=full.dt_s)
    loop = close_loop(model.system, task.law, speed_m_s=full.speed_m_s, actuator=task.actuator)
    return certify(
        full,
        flown.realisation(),
        select_modes=select,
        flutter_reference=task.flutter_reference,
        closed_loop_A=np.asarray(loop.A),
    )


def certify_law(
    case,
    law,
    plants: DesignPlants,
    *,
    progress: ProgressCallback | None = None,
    executor=None,
) -> Certification:
    """The law on each full-order plant, flown as the march flies it (its discrete
    realisation at the plant's step, the actuator in the loop).

    Parameters
    ----------
    case : WingCase
    law : aeroservo.controllers.Controller
    plants : DesignPlants
    progress : ProgressCallback, optional
        ``progress("certificate", done, n_speeds)``.
    executor : ExecutorOptions or open session, optional
        Each design speed one task (bit for bit the serial certificates).

    Returns
    -------
    Certification

    Examples
    --------
    >>> certification = certify_law(case, law, plants)  # doctest: +SKIP

    (Full-order wing plants: run by tests/design/test_workflow.py; the certificate on toy
    plants: tests/design/test_certificate.py.)
    """
    say = progress or _quiet
    t0 = time.perf_counter()
    actuator = plants.options.actuator()
    n = len(plants.plants)
    items = zip(plants.models, plants.plants, plants.flutter_references, strict=True)
    tasks = [
        _CertificateTask(model, full, ref, law, actuator, case.geometry.root_chord_m)
        for model, full, ref in items
    ]
    say("certificate", 0, n)
    certs = []
    if parallel(executor):
        with open_executor(executor) as session:
            count = iter(range(1, n + 1))
            certs = session.map(
                _certify_one, tasks, on_result=lambda _: say("certificate", next(count), n)
            )
    else:
        for task in tasks:
            certs.append(_certify_one(task))
            say("certificate", len(certs), n)
    return Certification(list(certs), time.perf_counter() - t0)


def _on_wing(case, spec, law, actuator):
    """The law and actuator on the wing's full model: a one-surface law on a wing with
    several surfaces drives its surface, the others held (ideal actuators at zero command),
    as on the design's selected model (:class:`aeroservo.controllers.laws.OnSurface`)."""
    names = tuple(case.surface_names)
    if len(names) <= 1 or commanded_surfaces(case, spec) is not None:
        return law, actuator
    surface = selected_surface(case, spec)
    bank = SurfaceActuators(names, tuple(actuator if n == surface else Actuator() for n in names))
    return OnSurface(law, surface, names), bank


@dataclasses.dataclass(frozen=True, eq=False)
class ClosedLoopFlutter:
    """Stage 7: the closed-loop flutter speed on full-order models.

    Attributes
    ----------
    speed_m_s, frequency_rad_s : float or None
        None when the loop stays stable up to ``searched_to_m_s`` (or the search was
        skipped); an unstable first design speed is the speed with no frequency.
    searched_to_m_s : float or None
        Top of the search [m/s]; None: skipped (``closed_loop_max_flutter_ratio = 0``).
    sweep : FlutterResult or None
        The closed-loop sweep (V-g, V-omega).
    seconds : float
        Wall time [s].
    """

    speed_m_s: float | None = None
    frequency_rad_s: float | None = None
    searched_to_m_s: float | None = None
    sweep: object = None
    seconds: float = 0.0
    #: the search's top cut to the divergence-bounded limit (a sentence), or ""
    cut: str = ""


def closed_loop_flutter(
    case,
    spec: DesignSpec,
    law,
    plants: DesignPlants,
    certification: Certification,
    open_loop: OpenLoopFlutter,
    *,
    progress: ProgressCallback | None = None,
    limit_m_s: float | None = None,
    executor=None,
) -> ClosedLoopFlutter:
    """Bisect between the last stable and the first unstable design speed, or sweep above
    the design speeds up to ``closed_loop_max_flutter_ratio`` x the open-loop flutter speed
    (or the divergence-bounded ``limit_m_s``, said in ``cut``).

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
    law : aeroservo.controllers.Controller
    plants : DesignPlants
    certification : Certification
    open_loop : OpenLoopFlutter
    progress : ProgressCallback, optional
        ``progress("closed-loop flutter", done, total)`` per speed of the sweep.
    limit_m_s : float, optional
        No speed of the search above this [m/s] (the divergence-bounded limit).
    executor : ExecutorOptions or open session, optional
        Where the sweep's speeds and bisection midpoints run (the same result as serial).

    Returns
    -------
    ClosedLoopFlutter

    Examples
    --------
    >>> closed = closed_loop_flutter(  # doctest: +SKIP
    ...     case, spec, law, plants, certification, open_loop)

    (Linear sweeps with the law in the loop: run by tests/design/test_workflow.py, checked
    there by direct eigenvalues.)
    """
    from aeroservo.aeroelastic.flutter import flutter_sweep

    if spec.speeds.closed_loop_max_flutter_ratio <= 0:
        return ClosedLoopFlutter()
    t0 = time.perf_counter()
    speeds, models = plants.speeds_m_s, plants.models
    top = spec.speeds.closed_loop_max_flutter_ratio * open_loop.speed_m_s
    cut = ""
    if limit_m_s is not None and top > limit_m_s:
        cut = (
            f"closed-loop flutter search: its top {top:.1f} m/s (speeds."
            f"closed_loop_max_flutter_ratio) cut to the divergence-bounded limit "
            f"{limit_m_s:.1f} m/s"
        )
        top = limit_m_s
    stable = [c.spectral_radius < 1.0 for c in certification.certificates]
    if not stable[0]:
        return ClosedLoopFlutter(float(speeds[0]), None, float(speeds[0]), None, 0.0)
    if all(stable):
        if top <= speeds[-1]:
            return ClosedLoopFlutter(None, None, float(speeds[-1]), None, 0.0, cut)
        grid, start = np.linspace(speeds[-1], top, 4), len(speeds) - 1
    else:
        start = stable.index(False) - 1
        grid = np.array([speeds[start], speeds[start + 1]])
    trim = spec.trim.for_case(case).trim_kwargs(models[start].operating_point["alpha_rad"])
    notify(progress, "closed-loop flutter", 0, len(grid))
    flown, actuator = _on_wing(case, spec, law, plants.options.actuator())
    sweep = flutter_sweep(
        case,
        grid,
        speed_tol_m_s=1.0,
        controller=flown,
        actuator=actuator,
        progress=stage_callback(progress, "closed-loop flutter"),
        executor=executor,
        **trim,
    )
    seconds = time.perf_counter() - t0
    if sweep.flutter_speed_m_s is None:
        return ClosedLoopFlutter(None, None, float(grid[-1]), sweep, seconds, cut)
    return ClosedLoopFlutter(
        float(sweep.flutter_speed_m_s),
        sweep.flutter_frequency_rad_s,
        float(grid[-1]),
        sweep,
        seconds,
        cut,
    )


def requirement_rows(
    spec: DesignSpec,
    certification: Certification,
    open_loop: OpenLoopFlutter,
    closed_loop: ClosedLoopFlutter,
) -> list[dict]:
    """Pass/fail per requirement, with the measured value (a requirement not met is
    reported, never raised).

    Parameters
    ----------
    spec : DesignSpec
    certification : Certification
    open_loop : OpenLoopFlutter
    closed_loop : ClosedLoopFlutter
        Its row is left out when the search was skipped.

    Returns
    -------
    list of dict
        ``name``, ``required``, ``measured``, ``passed``, ``shortfall`` (None when met).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from aeroservo.design.spec import parse_spec
    >>> from aeroservo.workflows.stages import (Certification, ClosedLoopFlutter,
    ...     OpenLoopFlutter, requirement_rows)
    >>> cert = SimpleNamespace(spectral_radius=0.99, flutter_branch_damping_ratio=0.05,
    ...                        min_damping_ratio=0.01, gain_margin_db=7.0, phase_margin_deg=50.0,
    ...                        delay_margin_steps=2.5, sensitivity_peak_db=3.0)
    >>> rows = requirement_rows(parse_spec({}), Certification([cert]), OpenLoopFlutter(100.0, 19.0),
    ...                         ClosedLoopFlutter(None, None, 180.0))
    >>> [(r["name"], r["passed"]) for r in rows]  # doctest: +NORMALIZE_WHITESPACE
    [('all design speeds stable (spectral radius < 1)', True),
     ('flutter_branch_min_damping_ratio', True), ('min_damping_ratio', False),
     ('gain_margin_db', True), ('phase_margin_deg', True), ('delay_margin_steps', True),
     ('sensitivity_peak_db', True), ('closed_loop_flutter_ratio (stable up to 180.0 m/s)', True)]
    """
    req = spec.requirements
    certs = certification.certificates
    rows = [
        (
            "all design speeds stable (spectral radius < 1)",
            1.0,
            max(c.spectral_radius for c in certs),
            lambda m, r: m < r,
        ),
        (
            "flutter_branch_min_damping_ratio",
            req.flutter_branch_min_damping_ratio,
            min(c.flutter_branch_damping_ratio for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "min_damping_ratio",
            req.min_damping_ratio,
            min(c.min_damping_ratio for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "gain_margin_db",
            req.gain_margin_db,
            min(c.gain_margin_db for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "phase_margin_deg",
            req.phase_margin_deg,
            min(abs(c.phase_margin_deg) for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "delay_margin_steps",
            req.delay_margin_steps,
            min(c.delay_margin_steps for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "sensitivity_peak_db",
            req.sensitivity_peak_db,
            max(c.sensitivity_peak_db for c in certs),
            lambda m, r: m <= r,
        ),
    ]
    if req.disk_margin_db is not None:  # the multiloop disk margin at the sensors
        multiloop = min(c.multiloop_disk_gain_margin_db for c in certs)
        rows.append(
            (
                "disk_margin_db (multiloop at the sensors)",
                req.disk_margin_db,
                multiloop,
                lambda m, r: m >= r,
            )
        )
    if closed_loop.searched_to_m_s is not None:
        speed, searched = closed_loop.speed_m_s, closed_loop.searched_to_m_s
        # no closed-loop flutter up to the top of the search: the ratio is at least that
        ratio = (searched if speed is None else speed) / float(open_loop.speed_m_s)
        rows.append(
            (
                "closed_loop_flutter_ratio"
                + (f" (stable up to {searched:.1f} m/s)" if speed is None else ""),
                req.closed_loop_flutter_ratio,
                ratio,
                lambda m, r: m >= r,
            )
        )
    out = []
    for name, required, measured, ok in rows:
        measured = float(measured)
        out.append(
            {
                "name": name,
                "required": required,
                "measured": measured if math.isfinite(measured) else str(measured),
                "passed": bool(ok(measured, required)),
                "shortfall": None if ok(measured, required) else float(required - measured),
            }
        )
    return out


# ------------------------------------------------------------ the gust-load prediction


@dataclasses.dataclass(frozen=True, eq=False)
class GustPredictions:
    """Stage 8 (a spec with ``[gust_loads]``): the linear prediction of the CS 25.341 gust
    loads of the designed law on the full-order model at each design speed of the gust band.

    Attributes
    ----------
    predictions : list of GustLoadPrediction
        One per gust-band design speed (:func:`aeroservo.design.gla.predict_gust_loads`).
    seconds : float
        Wall time [s].
    """

    predictions: list = dataclasses.field(default_factory=list)
    seconds: float = 0.0


def _limits_of(actuator) -> dict:
    """``{surface: (max deflection [rad], max rate [rad/s])}`` of the loop's actuator (one
    :class:`Actuator` is the aileron)."""
    if isinstance(actuator, SurfaceActuators):
        pairs = zip(actuator.names, actuator.actuators, strict=True)
        return {n: (float(a.max_deflection_rad), float(a.max_rate_rad_s)) for n, a in pairs}
    return {"aileron": (float(actuator.max_deflection_rad), float(actuator.max_rate_rad_s))}


def predict_design_gust_loads(
    case,
    spec: DesignSpec,
    law,
    plants: DesignPlants,
    open_loop: OpenLoopFlutter,
    *,
    progress: ProgressCallback | None = None,
) -> GustPredictions:
    """The gust loads the law is predicted to meet, before any march: at every design speed
    in the gust band (``gust_loads.up_to_flutter_ratio`` x the open-loop flutter speed), the
    law flown on the full-order linear model as the certificate flies it
    (:func:`aeroservo.controllers.close_loop`, the actuator in the loop) against the wing
    model itself (its gust column, the surfaces at rest), by
    :func:`aeroservo.design.gla.predict_gust_loads` with the spec's ``[gust_loads]``.

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
        No ``[gust_loads]``: nothing is predicted.
    law : aeroservo.controllers.Controller
    plants : DesignPlants
    open_loop : OpenLoopFlutter
    progress : ProgressCallback, optional
        ``progress("gust loads", done, n_speeds)``.

    Returns
    -------
    GustPredictions

    Examples
    --------
    A spec without ``[gust_loads]`` predicts nothing:

    >>> from aeroservo.design.spec import parse_spec
    >>> predict_design_gust_loads(None, parse_spec({}), None, None, None).predictions
    []

    (On a wing: tests/workflows/test_gla_record.py, checked against the linear march.)
    """
    from aeroservo.controllers import close_loop
    from aeroservo.design.gla import predict_gust_loads

    gspec = getattr(spec, "gust_loads", None)
    if gspec is None:
        return GustPredictions()
    t0 = time.perf_counter()
    say = progress or _quiet
    top = _gust_band_top(gspec, open_loop)
    actuator = plants.options.actuator()  # as the certificate flies the law (certify_law)
    band = [
        (float(v), m)
        for v, m in zip(plants.speeds_m_s, plants.models, strict=True)
        if v <= top * (1.0 + 1e-12)
    ]
    out = []
    say("gust loads", 0, len(band))
    for v, model in band:
        loop = close_loop(model.system, law, speed_m_s=v, actuator=actuator)
        out.append(
            predict_gust_loads(
                loop, model.system, speed_m_s=v, surface_limits=_limits_of(actuator), spec=gspec
            )
        )
        say("gust loads", len(out), len(band))
    return GustPredictions(out, time.perf_counter() - t0)


def gust_requirement_rows(gust: GustPredictions) -> list[dict]:
    """The gust-load checks of each prediction as requirement rows of the design's verdict
    (named ``gust loads at V m/s: <check>``; the same keys as :func:`requirement_rows`).

    Parameters
    ----------
    gust : GustPredictions

    Returns
    -------
    list of dict
        ``name``, ``required``, ``measured``, ``passed``, ``shortfall`` (None when met,
        else how far the value is on the wrong side), ``sense``, ``reason``.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> p = SimpleNamespace(speed_m_s=65.0, checks=({"name": "RMS tip twist ratio",
    ...     "value": 1.3, "required": 1.1, "sense": "<=", "passed": False},))
    >>> row, = gust_requirement_rows(GustPredictions([p]))
    >>> row["name"], row["passed"], round(row["shortfall"], 3)
    ('gust loads at 65 m/s: RMS tip twist ratio', False, 0.2)
    """
    rows = []
    for p in gust.predictions:
        for c in p.checks:
            value = float(c["value"])
            rows.append(
                {
                    "name": f"gust loads at {p.speed_m_s:g} m/s: {c['name']}",
                    "required": float(c["required"]),
                    "measured": value if math.isfinite(value) else str(value),
                    "passed": bool(c["passed"]),
                    "shortfall": None if c["passed"] else abs(float(c["required"]) - value),
                    "sense": c["sense"],
                    "reason": "linear prediction on the full-order loop (design.gla)",
                }
            )
    return rows
