"""The discrete-gust amplitude ladder: where the linear prediction stops holding.

A clearance that flies only small kicks checks the linearisation, not the nonlinear wing.
:func:`gust_ladder` flies a controller through the CS 25.341(a) "1-cos" gusts at one speed:
every gradient ``H`` of ``gradients_m`` (9 to 107 m by default) and every amplitude of
``fractions`` (fractions of that gradient's design gust velocity ``U_ds``, from small to
the full design gust), open and closed loop, in the nonlinear march with the actuator's
deflection and rate limits active, the linear closed loop marched beside each run with the
same gust.

A march with no gust at the same speed (as long as the longest run) comes first: its
history is subtracted from every gust run's, so the free wake's own slow relaxation from the
frozen-wake equilibrium (docs/verification.md) is not counted as gust load.

Per run it reports the peak root bending moment (nonlinear and linear), the closed loop's
peak reduction, the peak deflection and rate of the surface and whether either reached its
limit. Per gradient it finds where the wing stops behaving linearly: the smallest amplitude
at which

- the peak root bending moment per unit gust velocity departs from its small-amplitude value
  (the smallest amplitude of the ladder, the march's own linear limit) by more than
  ``linearity_tolerance``, or
- the surface reaches its deflection or rate limit.

The comparison with the march's own small-amplitude response measures the wing's
nonlinearity (large curvature, the free wake, saturation) apart from the linearisation's
error, which the linear column beside it shows (the linear model takes the gust uniform over
the wing, at the root leading edge: short gradients differ from it by the penetration
effect).

The design gust velocity (CS 25.341(a)(5)): ``U_ds = U_ref F_g (H / 107 m)^(1/6)``, with
``U_ref`` 17.07 m/s EAS at sea level, falling linearly to 13.41 m/s EAS at 4572 m and to
6.36 m/s EAS at 18288 m, and the flight profile alleviation factor ``F_g`` (aircraft-specific,
CS 25.341(a)(6); 1 by default, the conservative bound). The altitude is the ISA altitude of
the case's air density; the velocity is converted to true airspeed with that density.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from aeroservo import signals
from aeroservo.aero.gusts import design_gust_velocity_m_s, isa_altitude_m
from aeroservo.errors import CaseError

__all__ = [
    "CS25_GRADIENTS_M",
    "GustLadder",
    "design_gust_velocity_m_s",
    "gust_ladder",
    "gust_ladder_png",
    "gust_tasks",
    "isa_altitude_m",
    "settle_time_s",
]

#: Five gust gradients spanning CS 25.341(a)'s 9 to 107 m, evenly in log H [m].
CS25_GRADIENTS_M = tuple(float(round(h, 1)) for h in np.geomspace(9.0, 107.0, 5))
#: Default ladder amplitudes, as fractions of each gradient's design gust ``U_ds``.
DEFAULT_FRACTIONS = (0.01, 0.03, 0.1, 0.3, 1.0)


@dataclasses.dataclass(frozen=True, eq=False)
class GustLadder:
    """Outcome of :func:`gust_ladder`.

    Attributes
    ----------
    speed_m_s : float
    rows : tuple of dict
        One per gradient and amplitude: ``gradient_m``, ``fraction`` (of ``U_ds``),
        ``gust_velocity_m_s``, ``open_peak_rbm_N_m`` / ``closed_peak_rbm_N_m`` (nonlinear)
        and ``open_peak_rbm_linear_N_m`` / ``closed_peak_rbm_linear_N_m``,
        ``peak_rbm_reduction`` (nonlinear, 1 - closed/open), ``closed_rbm_per_gust`` [N m
        per m/s], ``amplitude_deviation`` (of that from the smallest amplitude's),
        ``linear_deviation`` (closed nonlinear peak vs linear, relative),
        ``max_deflection_deg``, ``max_rate_deg_s``, ``deflection_saturated``,
        ``rate_saturated`` (with several surfaces: any surface at its own limit), ``completed``;
        with several surfaces ``surfaces``: per surface ``deflection_saturated``,
        ``rate_saturated``, ``max_deflection_deg``, ``max_rate_deg_s`` (the ``max_*`` fields
        above are the primary surface's: the aileron, else the first).
    limits : tuple of dict
        One per gradient: ``gradient_m``, ``design_gust_m_s``, ``linear_up_to_fraction``
        (the largest amplitude before the first departure; None when even the smallest
        departs), ``first_departure_fraction`` and ``departure`` (why: ``"deflection limit"``,
        ``"rate limit"``, ``"march stopped"``, ``"nonlinear response"``, or ``""``; a limit
        the undisturbed march reaches by itself is marked ``"(reached with no gust too)"``).
    reference : dict
        The undisturbed closed-loop march: ``max_deflection_deg``, ``max_rate_deg_s``.
    deflection_limit_rad, rate_limit_rad_s : float
    linearity_tolerance : float
    seconds : float
    """

    speed_m_s: float
    rows: tuple
    limits: tuple
    reference: dict
    deflection_limit_rad: float
    rate_limit_rad_s: float
    linearity_tolerance: float
    seconds: float

    @property
    def failures(self) -> list[str]:
        """The requirement "linear to the design gust" per gradient that departs, named with
        the amplitude and the reason (empty: every gradient linear to its largest amplitude).
        """
        return [
            f"gust ladder linear to the design gust (H = {x['gradient_m']:g} m): "
            f"{x['departure']} at {x['first_departure_fraction']:g} U_ds"
            + (
                f" (linear up to {x['linear_up_to_fraction']:g} U_ds)"
                if x["linear_up_to_fraction"] is not None
                else " (already at the smallest amplitude)"
            )
            for x in self.limits
            if x["first_departure_fraction"] is not None
        ]

    @property
    def passed(self) -> bool:
        """Every gradient linear, within the surface's limits, to its largest amplitude."""
        return not self.failures

    def to_json(self) -> dict:
        return {
            "passed": self.passed,
            "failures": self.failures,
            "speed_m_s": self.speed_m_s,
            "rows": [dict(r) for r in self.rows],
            "limits": [dict(x) for x in self.limits],
            "reference": dict(self.reference),
            "deflection_limit_deg": math.degrees(self.deflection_limit_rad),
            "rate_limit_deg_s": math.degrees(self.rate_limit_rad_s),
            "linearity_tolerance": self.linearity_tolerance,
            "seconds": self.seconds,
        }


def _check_ladder(gradients_m, fractions, linearity_tolerance):
    grads = tuple(float(h) for h in np.atleast_1d(np.asarray(gradients_m, dtype=float)))
    fr = tuple(sorted(float(f) for f in np.atleast_1d(np.asarray(fractions, dtype=float))))
    if not grads:
        raise CaseError("gradients_m = []: give at least one gust gradient, 9 to 107 m")
    if len(fr) < 2 or not all(math.isfinite(f) and f > 0 for f in fr):
        raise CaseError(
            f"fractions = {list(fr)}: give at least two amplitudes > 0 (fractions of U_ds)"
        )
    tol = float(linearity_tolerance)
    if not (math.isfinite(tol) and 0 < tol < 1):
        raise CaseError(f"linearity_tolerance = {linearity_tolerance!r}: must be in (0, 1)")
    return grads, fr, tol


def settle_time_s(case) -> float:
    """Two periods of the wing's lowest structural mode [s]: the response after a gust.

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> round(settle_time_s(load_case("luton1991")), 3)
    1.862
    """
    from aeroservo.structure import build_modal_model

    omega = float(np.min(build_modal_model(case).natural_frequencies_rad_s))
    return 2.0 * 2.0 * math.pi / omega


def gust_tasks(case, controller, actuator, trim: dict, gusts, prefix: str) -> list:
    """One open- and one closed-loop march task per gust (the ladder's and the gust loads').

    Parameters
    ----------
    case : WingCase
    controller : Controller
    actuator : Actuator or SurfaceActuators
    trim : dict
        ``{"alpha_rad": ...}`` or ``{"trim_lift_N": ...}``.
    gusts : sequence of (str, GustCase)
        A tag (in the task's name) and the gust, each at its own speed.
    prefix : str
        First part of the tasks' names (``"ladder"``).

    Returns
    -------
    list of VerifyTask
        Named ``<prefix>_<tag>_<speed>mps_<loop>`` (dots as ``p``), open loop first.

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify.results import GustCase
    >>> gust = GustCase(speed_m_s=65.0, kind="one_minus_cosine", intensity_m_s=1.0, length_m=9.0)
    >>> tasks = gust_tasks(load_case("luton1991"), None, None, {"alpha_rad": 0.02},
    ...                    [("H9", gust)], "ladder")
    >>> [t.name for t in tasks]
    ['ladder_H9_65mps_open', 'ladder_H9_65mps_closed']
    """
    from aeroservo.config import case_to_toml
    from aeroservo.verify.task import VerifyTask

    toml = case_to_toml(case)
    tasks = []
    for tag, g in gusts:
        for loop in ("open", "closed"):
            tasks.append(
                VerifyTask(
                    index=len(tasks),
                    name=f"{prefix}_{tag}_{g.speed_m_s:g}mps_{loop}".replace(".", "p"),
                    case_toml=toml,
                    controller=controller,
                    actuator=actuator,
                    speed_m_s=float(g.speed_m_s),
                    alpha_rad=trim.get("alpha_rad"),
                    trim_lift_N=trim.get("trim_lift_N"),
                    loop=loop,
                    kick_tip_twist_rad=0.0,
                    gust=g,
                    duration_s=float(g.duration_s),
                    fit_window=1.0,
                )
            )
    return tasks


def _peak(run, reference, name: str) -> float:
    """Peak of ``|x - x_reference|`` of the nonlinear history ``name`` (the reference: the
    same march with no gust, which carries the free wake's own relaxation)."""
    x = np.asarray(run.nonlinear.get(name, ()), dtype=float)
    if x.size == 0:
        return math.nan
    ref = np.asarray(reference.nonlinear.get(name, ()), dtype=float)
    n = min(x.size, ref.size)
    if n == 0:
        return math.nan
    return float(np.max(np.abs(x[:n] - ref[:n])))


def _linear_peak(run, name: str) -> float:
    x = np.asarray(run.linear.get(name, ()), dtype=float)
    return float(np.max(np.abs(x))) if x.size else math.nan


def _row(h, fraction, u, runs, references, limits) -> dict:
    rbm = signals.ROOT_BENDING_MOMENT
    open_run, closed_run = runs
    o, c = _peak(open_run, references[0], rbm), _peak(closed_run, references[1], rbm)
    c_lin = _linear_peak(closed_run, rbm)
    defl, rate = closed_run.max_aileron_rad, closed_run.max_aileron_rate_rad_s
    # a limit counts as reached within 0.1 % (the actuator clips exactly at it)
    return {
        "gradient_m": h,
        "fraction": fraction,
        "gust_velocity_m_s": u,
        "open_peak_rbm_N_m": o,
        "closed_peak_rbm_N_m": c,
        "open_peak_rbm_linear_N_m": _linear_peak(open_run, rbm),
        "closed_peak_rbm_linear_N_m": c_lin,
        "peak_rbm_reduction": 1.0 - c / o if o > 0 else math.nan,
        "closed_rbm_per_gust": c / u,
        "open_tip_twist_peak_deg": math.degrees(_peak(open_run, references[0], signals.TIP_TWIST)),
        "closed_tip_twist_peak_deg": math.degrees(
            _peak(closed_run, references[1], signals.TIP_TWIST)
        ),
        "linear_deviation": abs(c - c_lin) / c_lin if c_lin > 0 else math.nan,
        "max_deflection_deg": math.degrees(defl),
        "max_rate_deg_s": math.degrees(rate),
        "deflection_saturated": bool(defl >= 0.999 * limits[0]),
        "rate_saturated": bool(rate >= 0.999 * limits[1]),
        "completed": bool(open_run.completed and closed_run.completed),
    }


def _other_surfaces(dataset, by_surface: dict) -> dict:
    """Per surface of several: ``deflection_saturated``, ``rate_saturated`` (each against
    its own limits), ``max_deflection_deg``, ``max_rate_deg_s``."""
    from aeroservo.verify.surfaces import surface_histories

    out = {}
    for name, (beta, rate) in surface_histories(dataset, list(by_surface)).items():
        d, r = (float(np.max(np.abs(x))) if x.size else 0.0 for x in (beta, rate))
        lim = by_surface[name]
        out[name] = {
            "deflection_saturated": bool(d >= 0.999 * lim[0]),
            "rate_saturated": bool(r >= 0.999 * lim[1]),
            "max_deflection_deg": math.degrees(d),
            "max_rate_deg_s": math.degrees(r),
        }
    return out


def _limit(h, u_ds, rows, tol, reference_saturated) -> dict:
    """Where the ladder of one gradient stops behaving linearly (rows sorted by amplitude);
    ``reference_saturated``: which limits the undisturbed march reaches by itself."""
    base = rows[0]["closed_rbm_per_gust"]
    last_linear, first, why = None, None, ""
    for r in rows:
        dev = abs(r["closed_rbm_per_gust"] - base) / base if base > 0 else math.nan
        r["amplitude_deviation"] = dev
        reason = (
            "deflection limit"
            if r["deflection_saturated"]
            else "rate limit"
            if r["rate_saturated"]
            else "march stopped"
            if not r["completed"]
            else "nonlinear response"
            if not dev <= tol
            else ""
        )
        if reason in reference_saturated:
            reason += " (reached with no gust too)"
        if reason and first is None:
            first, why = r["fraction"], reason
        if first is None:
            last_linear = r["fraction"]
    return {
        "gradient_m": h,
        "design_gust_m_s": u_ds,
        "linear_up_to_fraction": last_linear,
        "first_departure_fraction": first,
        "departure": why,
    }


def gust_ladder(
    case,
    controller,
    speed_m_s: float,
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    gradients_m=CS25_GRADIENTS_M,
    fractions=DEFAULT_FRACTIONS,
    flight_profile_factor: float = 1.0,
    linearity_tolerance: float = 0.05,
    actuator=None,
    executor=None,
    progress=None,
) -> GustLadder:
    """Fly ``controller`` through the CS 25.341(a) 1-cos gusts from small to design size.

    Parameters
    ----------
    case : WingCase
    controller : Controller
    speed_m_s : float
        Flight speed [m/s].
    alpha_rad, trim_lift_N : float, optional
        Fixed root angle [rad] or trim to this lift [N] (one is required).
    gradients_m : sequence of float
        Gust gradients ``H``, 9 to 107 m (default five, log-spaced).
    fractions : sequence of float
        Amplitudes as fractions of each gradient's design gust ``U_ds`` (>= 2; the smallest
        is the reference of the linearity check, so make it small: default 0.01).
    flight_profile_factor : float
        ``F_g`` of CS 25.341(a)(6) in (0, 1].
    linearity_tolerance : float
        Allowed relative departure of the closed loop's peak root bending moment per unit
        gust velocity from its small-amplitude value (default 5 %, a departure that matters
        for loads: on the thesis wing (8x2 lattice, 65 m/s, 9 m gradient) the march's own
        scatter between 1 %, 3 % and 30 % of U_ds is 0.2 %, 25 times smaller, so a departure
        above 5 % is the wing's and not the march's).
    actuator : Actuator or SurfaceActuators, optional
        Default: :func:`aeroservo.verify.surfaces.case_actuator` (``[aileron]``: the ideal
        actuator with its limits; ``[[control_surfaces]]``: each surface's own).
    executor : ExecutorOptions, optional
        Where the marches run (default serially).
    progress : ProgressCallback, optional

    Returns
    -------
    GustLadder

    Examples
    --------
    Five gradients, five amplitudes, open and closed loop: 52 marches (minutes;
    ``tests/verify/test_ladder.py`` flies a short one):

    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify.laws import thesis_velocity_law
    >>> wing = load_case("luton1991")
    >>> ladder = gust_ladder(  # doctest: +SKIP
    ...     wing, thesis_velocity_law(wing, -1.0, 10.0, [65.0]), 65.0, trim_lift_N=7819.0
    ... )
    >>> [(x["gradient_m"], x["linear_up_to_fraction"], x["departure"])  # doctest: +SKIP
    ...  for x in ladder.limits]
    [(9.0, 0.3, 'deflection limit'), ...]
    """
    import time

    from aeroservo.progress import notify
    from aeroservo.sweeps.executor import ExecutorOptions, run_tasks
    from aeroservo.verify.results import GustCase, failed_run
    from aeroservo.verify.surfaces import case_actuator, primary_surface, surface_limits
    from aeroservo.verify.task import run_verify_task

    t0 = time.perf_counter()
    grads, fr, tol = _check_ladder(gradients_m, fractions, linearity_tolerance)
    if alpha_rad is None and trim_lift_N is None:
        raise CaseError("give alpha_rad [rad] or trim_lift_N [N]")
    trim = {"alpha_rad": alpha_rad} if trim_lift_N is None else {"trim_lift_N": trim_lift_N}
    actuator = case_actuator(case) if actuator is None else actuator
    by_surface = surface_limits(case, actuator)
    limits = by_surface[primary_surface(case).name if case.surfaces else next(iter(by_surface))]
    rho = float(case.flight.air_density_kg_m3)
    settle = settle_time_s(case)
    speed = float(speed_m_s)
    u_ds = {h: design_gust_velocity_m_s(h, rho, flight_profile_factor) for h in grads}
    duration = {h: 2.0 * h / speed + settle for h in grads}
    # first the undisturbed pair (a zero gust, as long as the longest run): the reference
    gusts = [
        GustCase(
            speed_m_s=speed,
            kind="one_minus_cosine",
            intensity_m_s=0.0,
            length_m=max(grads),
            duration_s=max(duration.values()),
        )
    ] + [
        GustCase(
            speed_m_s=speed,
            kind="one_minus_cosine",
            intensity_m_s=f * u_ds[h],
            length_m=h,
            duration_s=duration[h],
        )
        for h in grads
        for f in fr
    ]
    tags = [
        f"H{g.length_m:g}_{g.intensity_m_s:.4g}" if g.intensity_m_s else "reference" for g in gusts
    ]
    tasks = gust_tasks(
        case, controller, actuator, trim, list(zip(tags, gusts, strict=True)), "ladder"
    )
    got: dict = {}

    others: dict = {}  # several surfaces: which of the others reached a limit, per run

    def take(result):
        task = tasks[result.index]
        run = result.run or failed_run(task.name, task.speed_m_s, result.failure, task.loop)
        got[result.index] = run
        if len(by_surface) > 1 and result.dataset is not None:
            others[result.index] = _other_surfaces(result.dataset, by_surface)
        notify(progress, task.name, len(got), len(tasks))

    options = ExecutorOptions(workers=0) if executor is None else executor
    run_tasks(run_verify_task, tasks, options, on_result=take)
    references = (got[0], got[1])
    ref_closed = got[1]
    reference_saturated = {
        name
        for name, hit in (
            ("deflection limit", ref_closed.max_aileron_rad >= 0.999 * limits[0]),
            ("rate limit", ref_closed.max_aileron_rate_rad_s >= 0.999 * limits[1]),
        )
        if hit
    }
    rows, out_limits, k = [], [], 2
    for h in grads:
        block = []
        for f in fr:
            row = _row(h, f, f * u_ds[h], (got[k], got[k + 1]), references, limits)
            if k + 1 in others:  # another surface at its stop is a saturation too
                row["surfaces"] = others[k + 1]
                for key in ("deflection_saturated", "rate_saturated"):
                    row[key] |= any(v[key] for v in others[k + 1].values())
            block.append(row)
            k += 2
        out_limits.append(_limit(h, u_ds[h], block, tol, reference_saturated))
        rows.extend(block)
    return GustLadder(
        speed_m_s=speed,
        rows=tuple(rows),
        limits=tuple(out_limits),
        reference={
            "max_deflection_deg": math.degrees(ref_closed.max_aileron_rad),
            "max_rate_deg_s": math.degrees(ref_closed.max_aileron_rate_rad_s),
        },
        deflection_limit_rad=limits[0],
        rate_limit_rad_s=limits[1],
        linearity_tolerance=tol,
        seconds=time.perf_counter() - t0,
    )


def gust_ladder_png(ladder: GustLadder) -> bytes:
    """The ladder as a PNG: peak root bending moment per unit gust velocity against the
    amplitude (closed loop, nonlinear solid, linear dashed; a cross where the surface reaches
    a limit), and the gradient sweep at the largest amplitude (open and closed loop).

    Examples
    --------
    >>> rows = [
    ...     dict(gradient_m=9.0, fraction=f, gust_velocity_m_s=11.0 * f,
    ...          closed_rbm_per_gust=2000.0, closed_peak_rbm_linear_N_m=2000.0 * 11.0 * f,
    ...          open_peak_rbm_N_m=2400.0 * 11.0 * f, closed_peak_rbm_N_m=2000.0 * 11.0 * f,
    ...          deflection_saturated=f > 0.5, rate_saturated=False)
    ...     for f in (0.01, 0.1, 1.0)
    ... ]
    >>> ladder = GustLadder(65.0, tuple(rows), (), {}, 0.26, 3.5, 0.05, 1.0)
    >>> gust_ladder_png(ladder)[:4]
    b'\\x89PNG'
    """
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.4), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2)
    grads = sorted({r["gradient_m"] for r in ladder.rows})
    top = []
    for h in grads:
        rows = [r for r in ladder.rows if r["gradient_m"] == h]
        f = np.array([r["fraction"] for r in rows])
        u = np.array([r["gust_velocity_m_s"] for r in rows])
        nl = np.array([r["closed_rbm_per_gust"] for r in rows])
        lin = np.array([r["closed_peak_rbm_linear_N_m"] for r in rows]) / u
        (line,) = left.semilogx(f, nl, "o-", label=f"H = {h:g} m")
        left.semilogx(f, lin, "--", color=line.get_color())
        sat = np.array([r["deflection_saturated"] or r["rate_saturated"] for r in rows])
        if sat.any():
            left.semilogx(f[sat], nl[sat], "x", color="k", markersize=9)
        top.append(rows[-1])
    left.set_xlabel("gust amplitude / U_ds [-]")
    left.set_ylabel("closed-loop peak RBM per gust [N m/(m/s)]")
    left.set_title(f"amplitude ladder at {ladder.speed_m_s:g} m/s (x: surface at a limit)")
    left.legend(fontsize=7)
    h = np.array([r["gradient_m"] for r in top])
    right.plot(h, [r["open_peak_rbm_N_m"] for r in top], "s-", label="open loop")
    right.plot(h, [r["closed_peak_rbm_N_m"] for r in top], "o-", label="closed loop")
    right.plot(h, [r["closed_peak_rbm_linear_N_m"] for r in top], "--", label="closed, linear")
    right.set_xlabel("gust gradient H [m]")
    right.set_ylabel("peak root bending moment [N m]")
    right.set_title("largest amplitude of the ladder")
    right.legend(fontsize=7)
    for ax in (left, right):
        ax.grid(True, color="0.88", linewidth=0.6)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
