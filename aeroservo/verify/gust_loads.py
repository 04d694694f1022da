"""Gust loads in the nonlinear march: the CS 25.341 gusts at design size, open and closed loop.

:func:`gust_loads` flies a controller through

- the discrete "1-cos" gusts of CS 25.341(a) at one speed, every gradient ``H`` of
  ``gradients_m`` (five, 9 to 107 m, by default) at its design gust velocity ``U_ds``
  (:func:`aeroservo.verify.ladder.design_gust_velocity_m_s`, times ``fraction``), and
- continuous von Kármán turbulence (the CS 25.341(b) spectrum, scale length
  ``turbulence_scale_m``, 762 m by default, RMS ``turbulence_sigma_m_s``) at each of
  ``turbulence_speeds_m_s`` (:func:`turbulence_speeds`: three speeds in the gust band and one
  in every further band of a banded law, issue 20 item 4),

open and closed loop, in the nonlinear march with every surface's deflection and rate limits
active (:func:`aeroservo.verify.surfaces.case_actuator`), and the linear model (the same loop,
:func:`aeroservo.verify.surfaces.surface_closed_loop`) marched beside each run in the same
gust: the linear prediction.

A march with no gust at each speed (open and closed loop, as long as the longest run there)
comes first: its history is subtracted from every gust run's at that speed, so the free
wake's slow relaxation from the frozen-wake equilibrium is not counted as gust load (as in
the amplitude ladder, :mod:`aeroservo.verify.ladder`).

Per 1-cos gradient (a ``gust`` row): the peak and RMS root bending moment open and closed
loop (march and linear), ``peak_rbm_reduction`` and ``rms_rbm_reduction`` (1 - closed/open),
``tip_twist_rms_ratio`` (closed/open), per surface ``max_deflection_deg`` and
``max_rate_deg_s`` (a dict by surface name, the closed-loop march, absolute as the limits
are), ``gust_deflection_deg`` (the same less the no-gust march's motion: the gust's own part,
comparable with the linear prediction ``max_deflection_linear_deg`` beside it) and which
limit the surface reached (``saturated``: a dict, ``"deflection"``, ``"rate"`` or ``""``;
a limit counts as reached within 0.1 %: the actuator clips at it).

Per turbulence speed (a ``turbulence`` row): RMS root bending moment and tip twist open and
closed loop, march and linear, the reductions and ratios, the surfaces' peaks, and
``rbm_rms_per_sigma`` (the CS 25.341(b) ``A_bar``, the RMS load per unit RMS gust velocity of
the closed loop, march) with the limit load ``U_sigma A_bar`` (``cs25_limit_rbm_N_m``) at the
design turbulence intensity (:func:`design_turbulence_intensity_m_s`): a linear-theory number,
as CS 25.341(b) defines it; the march flies ``sigma``, not ``U_sigma``.

Limits: the linear model takes the gust uniform over the wing at the root leading edge, so
short gradients differ from it by the penetration effect (a few %, see the ladder); a
turbulence record is ``V x (duration + 2 s)`` long, periodic, so for a record shorter than the
scale length the spectrum's low end (below one cycle per record) is not in it: the RMS loads
are those of the wing's own frequencies (the short-period band the alleviation acts on), not
of the quasi-steady part; RMS values over a few seconds carry sampling scatter (the open and
closed loop fly the same seeded field, so their ratio is far steadier than either).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError
from aeroservo.verify.ladder import (
    CS25_GRADIENTS_M,
    design_gust_velocity_m_s,
    gust_tasks,
    isa_altitude_m,
)
from aeroservo.verify.stats import rms

__all__ = [
    "GustLoads",
    "design_turbulence_intensity_m_s",
    "gust_loads",
    "gust_loads_png",
    "gust_loads_report",
    "turbulence_speeds",
]

#: CS 25.341(b)(3) reference turbulence intensity [m/s TAS] against altitude [m], linear
#: between, constant above 7315 m.
U_SIGMA_REF_TABLE = ((0.0, 27.43), (7315.0, 24.08), (18288.0, 24.08))
#: Default turbulence scale length [m] (CS 25.341(b)(2): 762 m, 2500 ft).
TURBULENCE_SCALE_M = 762.0
#: A surface counts as at its limit within this fraction of it (the actuator clips exactly).
AT_LIMIT = 0.999


def design_turbulence_intensity_m_s(
    air_density_kg_m3: float, flight_profile_factor: float = 1.0
) -> float:
    """CS 25.341(b)(3) limit turbulence intensity ``U_sigma = U_sigma_ref F_g`` [m/s TAS].

    ``U_sigma_ref`` is 27.43 m/s TAS at sea level falling linearly to 24.08 m/s at 7315 m,
    constant above; the altitude is the ISA altitude of the density.

    Examples
    --------
    >>> round(design_turbulence_intensity_m_s(1.225), 2)
    27.43
    >>> round(design_turbulence_intensity_m_s(0.5), 2)  # ISA 0.5 kg/m^3: 8.4 km, above 7315 m
    24.08
    """
    fg = float(flight_profile_factor)
    if not (math.isfinite(fg) and 0.0 < fg <= 1.0):
        raise CaseError(f"flight_profile_factor = {flight_profile_factor!r}: must be in (0, 1]")
    heights, values = zip(*U_SIGMA_REF_TABLE, strict=True)
    return float(np.interp(isa_altitude_m(air_density_kg_m3), heights, values)) * fg


def turbulence_speeds(controller, gust_speed_m_s: float, top_speed_m_s: float) -> list:
    """Turbulence speeds: three in the gust band, one in every further band of a banded law.

    The gust band runs from ``gust_speed_m_s`` to the law's first band edge above it (a
    banded law) or to ``top_speed_m_s``; its three speeds are at 1/6, 1/2 and 5/6 of it (each
    inside the band: a band edge belongs to the band above). Every further band up to
    ``top_speed_m_s`` adds its middle.

    Returns
    -------
    list of dict
        ``{"speed_m_s", "band"}`` (``band``: the law's band index, None for a law without
        bands), by speed.

    Examples
    --------
    >>> from aeroservo.controllers import SpeedBands, StaticOutputFeedback
    >>> gain = StaticOutputFeedback(["twist_rate_rad_s"], [[0.05]])
    >>> [round(x["speed_m_s"], 1) for x in turbulence_speeds(gain, 60.0, 90.0)]
    [65.0, 75.0, 85.0]
    >>> banded = SpeedBands((gain, gain), (80.0,))
    >>> [(round(x["speed_m_s"], 1), x["band"]) for x in turbulence_speeds(banded, 65.0, 120.0)]
    [(67.5, 0), (72.5, 0), (77.5, 0), (100.0, 1)]
    """
    lo, top = float(gust_speed_m_s), float(top_speed_m_s)
    if not (math.isfinite(lo) and math.isfinite(top) and 0 < lo < top):
        raise CaseError(
            f"turbulence speeds: gust speed {gust_speed_m_s!r} and top speed {top_speed_m_s!r}: "
            "need finite 0 < gust speed < top speed [m/s]"
        )
    edges = [float(e) for e in getattr(controller, "edges_m_s", ())]
    banded = hasattr(controller, "band_index")
    above = [e for e in edges if lo < e < top]
    hi = above[0] if above else top
    speeds = [lo + f * (hi - lo) for f in (1 / 6, 1 / 2, 5 / 6)]
    bounds = [*above, top]
    speeds += [0.5 * (a + b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    return [
        {"speed_m_s": v, "band": int(controller.band_index(v)) if banded else None} for v in speeds
    ]


@dataclasses.dataclass(frozen=True, eq=False)
class GustLoads:
    """Outcome of :func:`gust_loads`.

    Attributes
    ----------
    speed_m_s : float
        Speed of the 1-cos gusts [m/s].
    gust_rows, turbulence_rows : tuple of dict
        See the module notes.
    limits : dict
        ``{surface: {"max_deflection_deg", "max_rate_deg_s"}}``.
    exceedance : tuple of dict
        Per turbulence speed the load exceedance of the root bending moment: ``speed_m_s``,
        ``levels_N_m`` and, per ``open``/``closed`` x ``march``/``linear``
        (``<loop>_<source>_fraction``), the fraction of the record in which ``|RBM|``
        exceeds each level.
    reference : tuple of dict
        Per speed the closed-loop march with no gust: ``speed_m_s``, ``max_deflection_deg``
        and ``max_rate_deg_s`` per surface (the surfaces' own motion as the free wake relaxes:
        the rows' peaks are absolute, as the limits are, and include it).
    turbulence_scale_m, turbulence_sigma_m_s, flight_profile_factor, fraction : float
    seconds : float
    """

    speed_m_s: float
    gust_rows: tuple
    turbulence_rows: tuple
    limits: dict
    exceedance: tuple
    reference: tuple
    turbulence_scale_m: float
    turbulence_sigma_m_s: float
    flight_profile_factor: float
    fraction: float
    seconds: float

    @property
    def failures(self) -> list[str]:
        """Named failures: a surface at its limit in a closed-loop run, a march that stopped."""
        out = []
        for r in (*self.gust_rows, *self.turbulence_rows):
            where = (
                f"H = {r['gradient_m']:g} m, {self.speed_m_s:g} m/s"
                if "gradient_m" in r
                else f"turbulence at {r['speed_m_s']:g} m/s"
            )
            out += [
                f"gust loads: {name} within its {what} limit ({where})"
                for name, what in r["saturated"].items()
                if what
            ]
            if not r["completed"]:
                out.append(f"gust loads: march completed ({where}: {r.get('stop_reason', '')})")
        return out

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_json(self) -> dict:
        return {
            "passed": self.passed,
            "failures": self.failures,
            "speed_m_s": self.speed_m_s,
            "fraction_of_design_gust": self.fraction,
            "flight_profile_factor": self.flight_profile_factor,
            "turbulence_scale_m": self.turbulence_scale_m,
            "turbulence_sigma_m_s": self.turbulence_sigma_m_s,
            "limits": {k: dict(v) for k, v in self.limits.items()},
            "gust": [dict(r) for r in self.gust_rows],
            "turbulence": [dict(r) for r in self.turbulence_rows],
            "reference": [dict(r) for r in self.reference],
            "exceedance": [dict(x) for x in self.exceedance],
            "seconds": self.seconds,
        }


def _deviation(run, reference, name: str) -> np.ndarray:
    """The march's ``name`` minus the no-gust march's (the free wake's own relaxation)."""
    return _minus(run.nonlinear.get(name, np.zeros(0)), reference.nonlinear.get(name, np.zeros(0)))


def _minus(x, ref) -> np.ndarray:
    n = min(np.size(x), np.size(ref))
    return np.asarray(x[:n], dtype=float) - np.asarray(ref[:n], dtype=float)


def _linear(run, name: str) -> np.ndarray:
    return np.asarray(run.linear.get(name, ()), dtype=float)


def _peak(x) -> float:
    return float(np.max(np.abs(x))) if np.size(x) else math.nan


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else math.nan


def _linear_surfaces(run, names, dt_s: float) -> dict:
    """The linear loop's per-surface peak deflection [rad] and rate [rad/s] (backward
    difference, as the march's ideal actuator reports it)."""
    out = {}
    for name in names:
        key = f"{name}_deflection_rad" if len(names) > 1 else signals.AILERON_DEFLECTION
        beta = _linear(run, key)
        rate = np.diff(beta, prepend=beta[:1]) / dt_s if beta.size else beta
        out[name] = (_peak(beta), _peak(rate))
    return out


def _pair(runs, references, surfaces, limits, dt_s) -> dict:
    """The loads of one open/closed pair (with its no-gust pair) as a row's fields."""
    o, c = runs
    rbm, twist = signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST
    d = {
        loop: _deviation(r, ref, rbm)
        for loop, r, ref in (("open", o, references[0]), ("closed", c, references[1]))
    }
    t = {
        loop: _deviation(r, ref, twist)
        for loop, r, ref in (("open", o, references[0]), ("closed", c, references[1]))
    }
    lin = {
        "open": (_linear(o, rbm), _linear(o, twist)),
        "closed": (_linear(c, rbm), _linear(c, twist)),
    }
    row = {
        "open_peak_rbm_N_m": _peak(d["open"]),
        "closed_peak_rbm_N_m": _peak(d["closed"]),
        "open_peak_rbm_linear_N_m": _peak(lin["open"][0]),
        "closed_peak_rbm_linear_N_m": _peak(lin["closed"][0]),
        "open_rms_rbm_N_m": rms(d["open"]),
        "closed_rms_rbm_N_m": rms(d["closed"]),
        "open_rms_rbm_linear_N_m": rms(lin["open"][0]),
        "closed_rms_rbm_linear_N_m": rms(lin["closed"][0]),
        "open_rms_tip_twist_deg": math.degrees(rms(t["open"])),
        "closed_rms_tip_twist_deg": math.degrees(rms(t["closed"])),
        "open_rms_tip_twist_linear_deg": math.degrees(rms(lin["open"][1])),
        "closed_rms_tip_twist_linear_deg": math.degrees(rms(lin["closed"][1])),
    }
    row["peak_rbm_reduction"] = 1.0 - _ratio(row["closed_peak_rbm_N_m"], row["open_peak_rbm_N_m"])
    row["peak_rbm_reduction_linear"] = 1.0 - _ratio(
        row["closed_peak_rbm_linear_N_m"], row["open_peak_rbm_linear_N_m"]
    )
    row["rms_rbm_reduction"] = 1.0 - _ratio(row["closed_rms_rbm_N_m"], row["open_rms_rbm_N_m"])
    row["rms_rbm_reduction_linear"] = 1.0 - _ratio(
        row["closed_rms_rbm_linear_N_m"], row["open_rms_rbm_linear_N_m"]
    )
    row["tip_twist_rms_ratio"] = _ratio(rms(t["closed"]), rms(t["open"]))
    row["tip_twist_rms_ratio_linear"] = _ratio(rms(lin["closed"][1]), rms(lin["open"][1]))
    names = list(limits)
    lin_sf = _linear_surfaces(c, names, dt_s)
    hist, quiet = surfaces
    peak = {k: (_peak(hist[k][0]), _peak(hist[k][1])) for k in names}
    row["max_deflection_deg"] = {k: math.degrees(peak[k][0]) for k in names}
    row["max_rate_deg_s"] = {k: math.degrees(peak[k][1]) for k in names}
    # the gust's own part (the no-gust march's motion taken off): what the linear loop predicts
    row["gust_deflection_deg"] = {
        k: math.degrees(_peak(_minus(hist[k][0], quiet[k][0]))) for k in names
    }
    row["max_deflection_linear_deg"] = {k: math.degrees(lin_sf[k][0]) for k in names}
    row["max_rate_linear_deg_s"] = {k: math.degrees(lin_sf[k][1]) for k in names}
    row["saturated"] = {
        k: "deflection"
        if peak[k][0] >= AT_LIMIT * limits[k][0]
        else "rate"
        if peak[k][1] >= AT_LIMIT * limits[k][1]
        else ""
        for k in names
    }
    # the open loop past its flutter speed diverges: only the closed loop must complete
    row["completed"], row["open_completed"] = bool(c.completed), bool(o.completed)
    row["stop_reason"] = "" if c.completed else str(c.stop_reason)
    return row


def _exceedance(speed, runs, references, n_levels: int = 40) -> dict:
    """The load exceedance curve: the fraction of the record in which ``|RBM|`` exceeds each
    level (monotone by construction, steadier on a short record than a level-crossing
    count)."""
    rbm = signals.ROOT_BENDING_MOMENT
    series = {
        ("open", "march"): _deviation(runs[0], references[0], rbm),
        ("closed", "march"): _deviation(runs[1], references[1], rbm),
        ("open", "linear"): _linear(runs[0], rbm),
        ("closed", "linear"): _linear(runs[1], rbm),
    }
    top = max((_peak(x) for x in series.values() if x.size), default=0.0)
    top = top if math.isfinite(top) and top > 0 else 1.0
    levels = np.linspace(0.0, top, n_levels)
    out = {"speed_m_s": float(speed), "levels_N_m": levels.tolist()}
    for (loop, source), x in series.items():
        above = np.abs(x)[:, None] > levels[None, :] if x.size else np.zeros((1, n_levels))
        out[f"{loop}_{source}_fraction"] = np.mean(above, axis=0).tolist()
    return out


def _plan(case, speed, grads, fraction, fg, turb, sigma, scale, turb_duration, settle):
    """The gust cases by speed: ``{speed: [(tag, GustCase), ...]}``, the no-gust one first."""
    from aeroservo.verify.results import GustCase

    rho = float(case.flight.air_density_kg_m3)
    plan: dict = {}
    for h in grads:
        u = fraction * design_gust_velocity_m_s(h, rho, fg)
        g = GustCase(
            speed_m_s=speed,
            kind="one_minus_cosine",
            intensity_m_s=u,
            length_m=h,
            duration_s=2.0 * h / speed + settle,
        )
        plan.setdefault(speed, []).append((f"H{h:g}", g))
    for x in turb:
        v = float(x["speed_m_s"])
        g = GustCase(speed_m_s=v, intensity_m_s=sigma, length_m=scale, duration_s=turb_duration)
        plan.setdefault(v, []).append(("turbulence", g))
    for v, cases in plan.items():
        longest = max(g.duration_s for _, g in cases)
        quiet = GustCase(
            speed_m_s=v,
            kind="one_minus_cosine",
            intensity_m_s=0.0,
            length_m=max(grads),
            duration_s=longest,
        )
        cases.insert(0, ("reference", quiet))
    return plan


def gust_loads(
    case,
    controller,
    speed_m_s: float,
    *,
    turbulence_speeds_m_s=(),
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    gradients_m=CS25_GRADIENTS_M,
    fraction: float = 1.0,
    flight_profile_factor: float = 1.0,
    turbulence_sigma_m_s: float = 1.0,
    turbulence_scale_m: float = TURBULENCE_SCALE_M,
    turbulence_duration_s: float | None = None,
    actuator=None,
    executor=None,
    progress=None,
) -> GustLoads:
    """Fly ``controller`` through the CS 25.341 gusts at design size (see the module notes).

    Parameters
    ----------
    case : WingCase
    controller : Controller
    speed_m_s : float
        Speed of the 1-cos gusts [m/s].
    turbulence_speeds_m_s : sequence of float or of dict
        Turbulence speeds [m/s] (or :func:`turbulence_speeds`' dicts); none by default.
    alpha_rad, trim_lift_N : float, optional
        Fixed root angle [rad] or trim to this lift [N] (one is required).
    gradients_m : sequence of float
        Gust gradients ``H``, 9 to 107 m (default five, log-spaced).
    fraction : float
        Gust amplitude as a fraction of ``U_ds`` (default 1: the design gust).
    flight_profile_factor : float
        ``F_g`` of CS 25.341(a)(6)/(b)(3) in (0, 1].
    turbulence_sigma_m_s : float
        RMS vertical gust velocity of the turbulence runs [m/s] (> 0).
    turbulence_scale_m : float
        Von Kármán scale length [m] (CS 25.341(b): 762 m).
    turbulence_duration_s : float, optional
        Length of each turbulence run [s]; default ten periods of the wing's lowest mode.
    actuator : Actuator or SurfaceActuators, optional
        Default: :func:`aeroservo.verify.surfaces.case_actuator` (every surface's limits).
    executor : ExecutorOptions, optional
        Where the marches run (default serially).
    progress : ProgressCallback, optional

    Returns
    -------
    GustLoads

    Examples
    --------
    Five gradients and three turbulence speeds, open and closed loop, with the no-gust
    references: 24 marches (minutes; ``tests/verify/test_gust_loads.py`` flies short ones):

    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify.laws import thesis_velocity_law
    >>> wing = load_case("luton1991")
    >>> law = thesis_velocity_law(wing, -1.0, 10.0, [65.0])
    >>> loads = gust_loads(wing, law, 65.0, trim_lift_N=7819.0,  # doctest: +SKIP
    ...                    turbulence_speeds_m_s=turbulence_speeds(law, 65.0, 80.0))
    >>> [round(r["peak_rbm_reduction"], 2) for r in loads.gust_rows]  # doctest: +SKIP
    [...]
    """
    from aeroservo.progress import notify
    from aeroservo.sweeps.executor import ExecutorOptions, run_tasks
    from aeroservo.verify.ladder import settle_time_s
    from aeroservo.verify.results import failed_run
    from aeroservo.verify.surfaces import case_actuator, surface_histories, surface_limits
    from aeroservo.verify.task import run_verify_task

    t0 = time.perf_counter()
    speed, frac, sigma, scale = _check(
        speed_m_s, fraction, turbulence_sigma_m_s, turbulence_scale_m
    )
    grads = tuple(float(h) for h in np.atleast_1d(np.asarray(gradients_m, dtype=float)))
    for h in grads:
        design_gust_velocity_m_s(h, 1.225, flight_profile_factor)  # validates H and F_g
    if alpha_rad is None and trim_lift_N is None:
        raise CaseError("give alpha_rad [rad] or trim_lift_N [N]")
    trim = {"alpha_rad": alpha_rad} if trim_lift_N is None else {"trim_lift_N": trim_lift_N}
    actuator = case_actuator(case) if actuator is None else actuator
    limits = surface_limits(case, actuator)
    names = list(limits)
    turb = [
        x if isinstance(x, dict) else {"speed_m_s": float(x), "band": None}
        for x in turbulence_speeds_m_s
    ]
    settle = settle_time_s(case)
    duration = 5.0 * settle if turbulence_duration_s is None else float(turbulence_duration_s)
    if not (math.isfinite(duration) and duration > 0):
        raise CaseError(f"turbulence_duration_s = {turbulence_duration_s!r}: must be > 0 [s]")
    plan = _plan(
        case, speed, grads, frac, flight_profile_factor, turb, sigma, scale, duration, settle
    )
    flat = [(v, tag, g) for v, cases in plan.items() for tag, g in cases]
    tasks = gust_tasks(case, controller, actuator, trim, [(tag, g) for _, tag, g in flat], "loads")
    got: dict = {}
    surfaces: dict = {}

    def take(result):
        task = tasks[result.index]
        run = result.run or failed_run(task.name, task.speed_m_s, result.failure, task.loop)
        got[result.index] = run
        empty = (np.zeros(0), np.zeros(0))
        surfaces[result.index] = (
            surface_histories(result.dataset, names)
            if result.dataset is not None
            else dict.fromkeys(names, empty)
        )
        notify(progress, task.name, len(got), len(tasks))

    options = ExecutorOptions(workers=0) if executor is None else executor
    run_tasks(run_verify_task, tasks, options, on_result=take)
    gust_rows, turb_rows, exceedance = [], [], []
    reference, quiet, quiet_surfaces = {}, [], {}
    for k, (v, tag, g) in enumerate(flat):
        pair = (got[2 * k], got[2 * k + 1])
        if tag == "reference":
            reference[v], quiet_surfaces[v] = pair, surfaces[2 * k + 1]
            quiet.append(
                {
                    "speed_m_s": v,
                    "max_deflection_deg": {
                        n: math.degrees(_peak(surfaces[2 * k + 1][n][0])) for n in names
                    },
                    "max_rate_deg_s": {
                        n: math.degrees(_peak(surfaces[2 * k + 1][n][1])) for n in names
                    },
                }
            )
            continue
        dt = float(pair[1].dt_s) if pair[1].dt_s else 1.0
        row = _pair(pair, reference[v], (surfaces[2 * k + 1], quiet_surfaces[v]), limits, dt)
        if g.kind == "one_minus_cosine":
            gust_rows.append(
                {"gradient_m": g.length_m, "gust_velocity_m_s": g.intensity_m_s, **row}
            )
            continue
        band = next((x["band"] for x in turb if float(x["speed_m_s"]) == v), None)
        per_sigma = row["closed_rms_rbm_N_m"] / sigma
        turb_rows.append(
            {
                "speed_m_s": v,
                "band": band,
                "sigma_m_s": sigma,
                "scale_m": scale,
                "duration_s": g.duration_s,
                **row,
                "rbm_rms_per_sigma": per_sigma,
                "cs25_limit_rbm_N_m": per_sigma
                * design_turbulence_intensity_m_s(
                    float(case.flight.air_density_kg_m3), flight_profile_factor
                ),
            }
        )
        exceedance.append(_exceedance(v, pair, reference[v]))
    return GustLoads(
        speed_m_s=speed,
        gust_rows=tuple(gust_rows),
        turbulence_rows=tuple(turb_rows),
        limits={
            k: {"max_deflection_deg": math.degrees(a), "max_rate_deg_s": math.degrees(b)}
            for k, (a, b) in limits.items()
        },
        exceedance=tuple(exceedance),
        reference=tuple(quiet),
        turbulence_scale_m=scale,
        turbulence_sigma_m_s=sigma,
        flight_profile_factor=float(flight_profile_factor),
        fraction=frac,
        seconds=time.perf_counter() - t0,
    )


def _check(speed, fraction, sigma, scale) -> tuple:
    for name, value in (
        ("speed_m_s", speed),
        ("fraction", fraction),
        ("turbulence_sigma_m_s", sigma),
        ("turbulence_scale_m", scale),
    ):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise CaseError(f"{name} = {value!r}: must be a finite number > 0")
    return float(speed), float(fraction), float(sigma), float(scale)


def gust_loads_png(loads: GustLoads) -> bytes:
    """The loads as a PNG: the gust-gradient sweep of the peak root bending moment (open and
    closed loop, march solid, linear dashed, a cross where a surface reached a limit) and the
    load exceedance of the turbulence runs (the fraction of the record above each RBM level).

    Examples
    --------
    >>> row = dict(gradient_m=9.0, open_peak_rbm_N_m=3000.0, closed_peak_rbm_N_m=2500.0,
    ...            open_peak_rbm_linear_N_m=3050.0, closed_peak_rbm_linear_N_m=2520.0,
    ...            saturated={"aileron": ""})
    >>> curve = dict(speed_m_s=65.0, levels_N_m=[0.0, 100.0, 200.0],
    ...              open_march_fraction=[1.0, 0.4, 0.1], closed_march_fraction=[1.0, 0.2, 0.0],
    ...              open_linear_fraction=[1.0, 0.4, 0.1], closed_linear_fraction=[1.0, 0.2, 0.0])
    >>> loads = GustLoads(65.0, (row,), (), {}, (curve,), (), 762.0, 1.0, 1.0, 1.0, 1.0)
    >>> gust_loads_png(loads)[:4]
    b'\\x89PNG'
    """
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.4), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2)
    rows = sorted(loads.gust_rows, key=lambda r: r["gradient_m"])
    h = np.array([r["gradient_m"] for r in rows])
    for loop, marker in (("open", "s"), ("closed", "o")):
        (line,) = left.plot(
            h, [r[f"{loop}_peak_rbm_N_m"] for r in rows], f"{marker}-", label=f"{loop} loop"
        )
        left.plot(
            h,
            [r[f"{loop}_peak_rbm_linear_N_m"] for r in rows],
            "--",
            color=line.get_color(),
            label=f"{loop}, linear",
        )
    sat = [i for i, r in enumerate(rows) if any(r["saturated"].values())]
    if sat:
        left.plot(h[sat], [rows[i]["closed_peak_rbm_N_m"] for i in sat], "x", color="k", ms=9)
    left.set_xlabel("gust gradient H [m]")
    left.set_ylabel("peak root bending moment [N m]")
    left.set_title(
        f"1-cos at {loads.fraction:g} U_ds, {loads.speed_m_s:g} m/s (x: surface at a limit)"
    )
    for curve in loads.exceedance:
        levels = np.asarray(curve["levels_N_m"])
        for loop, style in (("open", "-"), ("closed", "-.")):
            rate = np.asarray(curve[f"{loop}_march_fraction"], dtype=float)
            keep = rate > 0
            (line,) = right.semilogy(
                levels[keep], rate[keep], style, label=f"{curve['speed_m_s']:g} m/s {loop}"
            )
            lin = np.asarray(curve[f"{loop}_linear_fraction"], dtype=float)
            right.semilogy(levels[lin > 0], lin[lin > 0], ":", color=line.get_color())
    right.set_xlabel("root bending moment level [N m]")
    right.set_ylabel("fraction of the record with |RBM| > level [-]")
    right.set_title(f"turbulence, sigma {loads.turbulence_sigma_m_s:g} m/s (dotted: linear)")
    for ax in (left, right):
        ax.grid(True, color="0.88", linewidth=0.6)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def gust_loads_report(loads: GustLoads) -> tuple[tuple, tuple]:
    """The report's rows and tables of the loads: ``(requirements, gust RMS tables)``.

    One requirement row per surface and run ("within its deflection and rate limits" in the
    closed-loop march, its deflection against the stop; a surface at either limit fails), its
    note the peak root bending moment open and closed, march and linear; one
    ``report.GustRMS`` per turbulence speed and source (march, linear).

    Examples
    --------
    >>> row = dict(gradient_m=9.0, max_deflection_deg={"aileron": 16.0},
    ...            saturated={"aileron": "deflection"}, open_peak_rbm_N_m=3000.0,
    ...            closed_peak_rbm_N_m=2500.0, open_peak_rbm_linear_N_m=3050.0,
    ...            closed_peak_rbm_linear_N_m=2520.0, peak_rbm_reduction=1 / 6,
    ...            completed=True)
    >>> limits = {"aileron": {"max_deflection_deg": 16.0, "max_rate_deg_s": 200.0}}
    >>> loads = GustLoads(65.0, (row,), (), limits, (), (), 762.0, 1.0, 1.0, 1.0, 1.0)
    >>> rows, tables = gust_loads_report(loads)
    >>> rows[0].name, rows[0].passed, tables
    ('gust loads: aileron within its deflection and rate limits (H = 9 m)', False, ())
    """
    from aeroservo.report import GustRMS
    from aeroservo.report.model import Requirement

    rows = []
    for r in (*loads.gust_rows, *loads.turbulence_rows):
        if "gradient_m" in r:
            what = f"H = {r['gradient_m']:g} m"
            where = f"1-cos {loads.fraction:g} U_ds, {loads.speed_m_s:g} m/s, march"
        else:
            what = f"turbulence {r['speed_m_s']:.4g} m/s"
            where = f"von Karman sigma {r['sigma_m_s']:g} m/s, L {r['scale_m']:g} m, march"
        loads_note = (
            f"peak RBM open/closed {r['open_peak_rbm_N_m']:.4g}/{r['closed_peak_rbm_N_m']:.4g} "
            f"N m (linear {r['open_peak_rbm_linear_N_m']:.4g}/"
            f"{r['closed_peak_rbm_linear_N_m']:.4g}), reduction {r['peak_rbm_reduction']:.3f}"
        )
        for name, limit in loads.limits.items():
            hit = r["saturated"][name]
            rows.append(
                Requirement(
                    f"gust loads: {name} within its deflection and rate limits ({what})",
                    limit["max_deflection_deg"],
                    r["max_deflection_deg"][name],
                    "deg",
                    bool(not hit and r["completed"]),
                    "<=",
                    where,
                    (f"at its {hit} limit; " if hit else "")
                    + ("" if r["completed"] else "march stopped; ")
                    + loads_note,
                )
            )
    names = (signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST)
    tables = []
    for source, suffix in (("nonlinear march", ""), ("linear model", "_linear")):
        for r in loads.turbulence_rows:
            twist = [
                math.radians(r[f"{loop}_rms_tip_twist{suffix}_deg"]) for loop in ("open", "closed")
            ]
            tables.append(
                GustRMS(
                    case=f"von Karman sigma {r['sigma_m_s']:g} m/s, L {r['scale_m']:g} m",
                    speed_m_s=r["speed_m_s"],
                    signals=names,
                    open_loop_rms=np.array([r[f"open_rms_rbm{suffix}_N_m"], twist[0]]),
                    closed_loop_rms=np.array([r[f"closed_rms_rbm{suffix}_N_m"], twist[1]]),
                    source=source,
                )
            )
    return tuple(rows), tuple(tables)
