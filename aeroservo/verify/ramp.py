"""A slow speed ramp through every band switch and schedule range, in the nonlinear march.

A law scheduled or banded in speed is certified point by point at fixed speeds; in flight it
is flown while the speed changes, and a band switch swaps the compensator in mid-flight.
:func:`fly_speed_ramp` marches the wing from ``V_min`` to ``V_max``
(:class:`aeroservo.coupled.speed_ramp.SpeedRamp`: the vortex lattice at ``V(t)``, the law
re-evaluated at ``V(t)`` with the interpolation and band switch of ``for_march``), from the
static equilibrium at ``V_min`` with a small tip-twist kick and light continuous turbulence,
the aileron's deflection and rate limits active.

The ramp is slow: by default ``N = 20`` periods of the wing's own flutter frequency (the
strip-theory p-k estimate, :func:`aeroservo.workflows.envelope.wing_estimate`) pass between
consecutive band edges (``V_min``, every band edge inside the range, ``V_max``), so each
band is flown quasi-steadily; the schedule speeds inside the range cut the bands into the
reported segments. The speed holds
``V_min`` for ``HOLD_PERIODS`` flutter periods first (the kick's decay) and ``V_max`` for as
long at the end. With a trim lift the angle of attack follows the trim angles at the
breakpoints, interpolated in ``1/V^2`` (a level-flight ramp: the lift stays near the trim
lift and the equilibrium the controller reads deviations from stays near the start's).

Reported per segment (between consecutive breakpoints, and the two holds) and per band
switch (the ``WINDOW_PERIODS`` flutter periods after the crossing): the peak aileron
deflection and rate against the limits, the peak tip twist, and the loss of decay -- the
tip twist's oscillation (the twist less its moving average over one flutter period), its
envelope (peak per flutter period) fitted log-linearly over sliding windows of
``WINDOW_PERIODS`` periods; a window whose fitted envelope grows by more than
``growth_factor`` over the window is a growing response (a window across a band switch is
left out: the switch's transient is reported by its peaks, the decay after it judged by the
windows that start after it). A limit reached, a growing response or a march that stops is a
named failure.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "DEFAULT_GROWTH_FACTOR",
    "DEFAULT_PERIODS_PER_BAND",
    "LIGHT_TURBULENCE_SIGMA_M_S",
    "SpeedRampResult",
    "envelope_growth",
    "fly_speed_ramp",
    "ramp_breakpoints",
    "ramp_requirements",
    "speed_ramp_png",
]

#: Flutter periods between consecutive band edges (and the ends) of the default ramp
#: (issue 20: "slow enough to be quasi-steady").
DEFAULT_PERIODS_PER_BAND = 20
#: Flutter periods the speed holds at each end of the ramp, and the length of the envelope
#: windows and of a band switch's window.
HOLD_PERIODS = 10
WINDOW_PERIODS = 10
#: Light turbulence: MIL-HDBK-1797's low-altitude model, sigma_w = 0.1 W20 with the light
#: wind speed at 20 ft W20 = 15 kt (7.72 m/s) [m/s].
LIGHT_TURBULENCE_SIGMA_M_S = 0.1 * 7.72
#: The von Karman scale length of CS 25.341(b) [m].
TURBULENCE_SCALE_M = 762.0
#: Growth of the fitted tip-twist envelope over a window of ``WINDOW_PERIODS`` flutter
#: periods above which the response counts as growing: a factor 3 is an equivalent damping
#: ratio of -ln 3 / (2 pi 10) = -0.0175, beyond the envelope's random swell under light
#: turbulence measured on decaying runs (at most 2.33, docs/verification.md "The speed ramp").
DEFAULT_GROWTH_FACTOR = 3.0
#: Envelopes below this are round-off and turbulence-free noise, not a response [rad].
ENVELOPE_FLOOR_RAD = 1.0e-5


def ramp_breakpoints(controller, v_lo_m_s: float, v_hi_m_s: float) -> tuple[tuple, tuple]:
    """The band edges and the schedule speeds of ``controller`` strictly inside the range.

    Returns
    -------
    edges_m_s : tuple of float
        Band edges of a :class:`~aeroservo.controllers.SpeedBands` inside (lo, hi) [m/s].
    schedule_m_s : tuple of float
        Schedule speeds of the laws (each band's inside its band) inside (lo, hi) [m/s].

    Examples
    --------
    >>> from aeroservo.controllers import SpeedBands, StaticOutputFeedback
    >>> low = StaticOutputFeedback(("twist_rate_rad_s",), [[0.1]],
    ...     schedule_speeds_m_s=[60.0, 80.0, 95.0], schedule_gains=[[0.1], [0.2], [0.3]])
    >>> high = StaticOutputFeedback(("twist_rate_rad_s",), [[0.3]])
    >>> ramp_breakpoints(SpeedBands((low, high), (90.0,)), 50.0, 120.0)
    ((90.0,), (60.0, 80.0))
    """
    from aeroservo.controllers import SpeedBands

    lo, hi = float(v_lo_m_s), float(v_hi_m_s)
    if isinstance(controller, SpeedBands):
        edges = tuple(e for e in controller.edges_m_s if lo < e < hi)
        bounds = (0.0, *controller.edges_m_s, math.inf)
        laws = [(law, bounds[i], bounds[i + 1]) for i, law in enumerate(controller.laws)]
    else:
        edges, laws = (), [(controller, 0.0, math.inf)]
    schedule = set()
    for law, a, b in laws:
        speeds = getattr(law, "schedule_speeds_m_s", None)
        for v in () if speeds is None else np.asarray(speeds, dtype=float):
            if lo < v < hi and a <= v < b:
                schedule.add(float(v))
    return edges, tuple(sorted(schedule))


def envelope_growth(t_s, x, period_s: float, window_periods: int = WINDOW_PERIODS):
    """The oscillation of ``x``, its envelope per period and the envelope's growth.

    Parameters
    ----------
    t_s, x : array_like, shape (n,)
        Uniformly sampled history.
    period_s : float
        The oscillation's period [s]: the moving average removed and the envelope's chunk.
    window_periods : int
        Periods per growth window.

    Returns
    -------
    t_env_s : ndarray, shape (m,)
        Centre time of each period's chunk [s].
    envelope : ndarray, shape (m,)
        Peak ``|x - moving average|`` per chunk.
    growth : ndarray, shape (m,)
        Fitted growth factor of the envelope over the window ending at each chunk
        (``exp(slope * window_periods * period)`` of a least-squares line through
        ``log envelope``); NaN before the first full window or below the floor.

    Examples
    --------
    A growing oscillation ``e^(sigma t) sin(omega t)`` grows by ``e^(sigma 10 T)`` per window:

    >>> t = np.arange(0.0, 3.0, 0.001)
    >>> x = np.exp(0.5 * t) * np.sin(2 * np.pi * 10 * t)
    >>> _, _, g = envelope_growth(t, x, 0.1)
    >>> round(float(np.nanmedian(g)), 2), round(math.exp(0.5 * 10 * 0.1), 2)
    (1.65, 1.65)
    """
    t, x = np.asarray(t_s, dtype=float), np.asarray(x, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    n = max(int(round(period_s / dt)), 2)
    m = t.size // n
    if m == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    pad = np.pad(x, (n // 2, n - 1 - n // 2), mode="edge")
    mean = np.convolve(pad, np.ones(n) / n, mode="valid")
    osc = (x - mean)[: m * n].reshape(m, n)
    envelope = np.max(np.abs(osc), axis=1)
    t_env = t[: m * n].reshape(m, n).mean(axis=1)
    growth = np.full(m, np.nan)
    w = int(window_periods)
    for j in range(w - 1, m):
        e = envelope[j - w + 1 : j + 1]
        if np.min(e) < ENVELOPE_FLOOR_RAD:
            continue
        slope = np.polyfit(t_env[j - w + 1 : j + 1], np.log(e), 1)[0]
        growth[j] = math.exp(slope * w * period_s)
    return t_env, envelope, growth


@dataclasses.dataclass(frozen=True, eq=False)
class SpeedRampResult:
    """Outcome of :func:`fly_speed_ramp`.

    Attributes
    ----------
    ramp : SpeedRamp
    flutter_frequency_rad_s : float
        The frequency the ramp's rate and windows were chosen from [rad/s].
    band_edges_m_s, schedule_speeds_m_s : tuple of float
        The breakpoints inside the range [m/s].
    segments : tuple of dict
        Per segment: ``name``, ``band``, ``t_start_s``/``t_end_s``, ``v_start_m_s``/
        ``v_end_m_s``, ``peak_aileron_deg``, ``peak_rate_deg_s``, ``peak_tip_twist_deg``,
        ``peak_twist_oscillation_deg``, ``max_growth`` (envelope growth per window, NaN when
        no full window lies in it), ``deflection_limit_hit``, ``rate_limit_hit``, ``grows``.
    switches : tuple of dict
        Per band edge crossed: ``edge_m_s``, ``t_s``, ``from_band``/``to_band``,
        ``command_jump_deg`` (the command's change over the switching step), and the same
        peaks and growth over the window after the switch.
    limits : dict
        ``deflection_deg``, ``rate_deg_s``: the surface's limits.
    completed : bool
    stop_reason : str
    history : dict of ndarray
        ``t_s``, ``speed_m_s``, ``aileron_deg``, ``tip_twist_deg`` (the figure's).
    growth_factor : float
        The allowed envelope growth per window.
    window_periods : int
        Flutter periods per envelope window (and after a band switch).
    rate_periods : float
        Flutter periods between the closest band edges (the ends included) at the rate.
    seconds, cpu_seconds : float
        Wall and CPU time of the ramp [s].
    notes : tuple of str
    """

    ramp: object
    flutter_frequency_rad_s: float
    band_edges_m_s: tuple
    schedule_speeds_m_s: tuple
    segments: tuple
    switches: tuple
    limits: dict
    completed: bool
    stop_reason: str
    history: dict
    growth_factor: float
    rate_periods: float
    window_periods: int = WINDOW_PERIODS
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    notes: tuple = ()

    @property
    def failures(self) -> list[str]:
        """Named failures: a limit reached, a growing response, a march that stopped."""
        out = []
        for row in (*self.segments, *self.switches):
            where = row["name"]
            if row["deflection_limit_hit"]:
                out.append(f"speed ramp: aileron deflection limit reached ({where})")
            if row["rate_limit_hit"]:
                out.append(f"speed ramp: aileron rate limit reached ({where})")
            if row["grows"]:
                out.append(
                    f"speed ramp: response grows x{row['max_growth']:.2f} per "
                    f"{self.window_periods} flutter periods ({where})"
                )
        if not self.completed:
            out.append(f"speed ramp: march stopped ({self.stop_reason})")
        return out

    @property
    def passed(self) -> bool:
        return not self.failures

    @property
    def flutter_period_s(self) -> float:
        """The period of the flutter frequency [s]."""
        return 2.0 * math.pi / self.flutter_frequency_rad_s

    def to_json(self) -> dict:
        """The ``ramp`` object of ``aeroservo verify --json`` (SI, degrees where named)."""
        return {
            "passed": self.passed,
            "failures": self.failures,
            "ramp": self.ramp.describe(),
            "rate_m_s2": self.ramp.rate_m_s2,
            "rate_m_s_per_flutter_period": self.ramp.rate_m_s2 * self.flutter_period_s,
            "flutter_frequency_rad_s": self.flutter_frequency_rad_s,
            "flutter_periods_between_band_edges": self.rate_periods,
            "band_edges_m_s": list(self.band_edges_m_s),
            "schedule_speeds_m_s": list(self.schedule_speeds_m_s),
            "segments": [_jsonable(r) for r in self.segments],
            "switches": [_jsonable(r) for r in self.switches],
            "limits": dict(self.limits),
            "growth_factor": self.growth_factor,
            "window_periods": self.window_periods,
            "completed": self.completed,
            "stop_reason": self.stop_reason,
            "seconds": self.seconds,
            "cpu_seconds": self.cpu_seconds,
            "notes": list(self.notes),
        }


def _jsonable(row: dict) -> dict:
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()
    }


def _flutter_frequency(case, given) -> tuple[float, str]:
    if given is not None:
        omega = float(given)
        if not (math.isfinite(omega) and omega > 0):
            raise CaseError(f"flutter_frequency_rad_s = {given!r}: must be a finite number > 0")
        return omega, f"flutter frequency {omega:.1f} rad/s (given)"
    from aeroservo.workflows.envelope import wing_estimate

    est = wing_estimate(case)
    if est.pk_flutter_frequency_rad_s is not None:
        omega = float(est.pk_flutter_frequency_rad_s)
        return omega, f"flutter frequency {omega:.1f} rad/s (the wing's p-k estimate)"
    from aeroservo.structure import build_modal_model

    model = build_modal_model(case)
    omega = float(np.asarray(model.natural_frequencies_rad_s)[model.n_bending])
    return omega, f"no p-k flutter found: the first torsion frequency {omega:.1f} rad/s"


def _alpha_schedule(case, speeds, alpha_rad, trim_lift_N) -> tuple[tuple, tuple]:
    """The angle at the breakpoints: fixed, or trimmed to the lift at each."""
    if trim_lift_N is None:
        return (), ()
    from aeroservo.verify.point import trim_at_speed

    nodes = tuple(sorted(set(speeds)))
    return nodes, tuple(float(trim_at_speed(case, v, trim_lift_N)[0]) for v in nodes)


def _segment_rows(hist: dict, ramp, breaks, limits, windows, growth_factor, bands):
    """Per segment between breakpoints (and the holds), and per band switch."""
    (edges, schedule), (period_s, window) = breaks, windows
    t = hist["t_s"]
    _, _, growth = envelope_growth(t, hist["tip_twist_rad"], period_s, window)
    n = max(int(round(period_s / (t[1] - t[0]))), 2)
    # window j spans the chunks j - window + 1 .. j: its first sample's and last's times
    w_end = t[n - 1 :: n][: growth.size]
    w_start = np.full(growth.size, np.inf)
    w_start[window - 1 :] = t[::n][: growth.size][: growth.size - window + 1]
    switch_times = [x for x in (ramp.time_at_speed_s(e) for e in edges) if x is not None]
    # a window across a band switch would read the switch's transient (a step of the
    # envelope, reported by the peaks) as growth: the decay after a switch is judged by the
    # windows that start after it
    straddles = np.zeros(growth.size, dtype=bool)
    for ts in switch_times:
        straddles |= (w_start < ts) & (w_end > ts)
    growth = np.where(straddles, np.nan, growth)

    def row(name, band, t0, t1, after_switch=False):
        inside = (t >= t0) & (t <= t1)
        chosen = (
            (w_start >= t0) & (w_start <= t1) if after_switch else (w_end >= t0) & (w_end <= t1)
        )
        g = growth[chosen]
        g = g[np.isfinite(g)]
        beta, rate = hist["aileron_rad"][inside], hist["rate_rad_s"][inside]
        twist, osc = hist["tip_twist_rad"][inside], hist["twist_oscillation_rad"][inside]
        peak_beta = float(np.max(np.abs(beta))) if beta.size else math.nan
        peak_rate = float(np.max(np.abs(rate))) if rate.size else math.nan
        worst = float(np.max(g)) if g.size else math.nan
        return {
            "name": name,
            "band": band,
            "t_start_s": float(t0),
            "t_end_s": float(min(t1, t[-1])),
            "v_start_m_s": ramp.speed_m_s(t0),
            "v_end_m_s": ramp.speed_m_s(min(t1, t[-1])),
            "peak_aileron_deg": math.degrees(peak_beta),
            "peak_rate_deg_s": math.degrees(peak_rate),
            "peak_tip_twist_deg": math.degrees(float(np.max(np.abs(twist))))
            if twist.size
            else math.nan,
            "peak_twist_oscillation_deg": math.degrees(float(np.max(np.abs(osc))))
            if osc.size
            else math.nan,
            "max_growth": worst,
            "deflection_limit_hit": bool(peak_beta >= 0.999 * limits[0]),
            "rate_limit_hit": bool(peak_rate >= 0.999 * limits[1]),
            "grows": bool(worst > growth_factor),
        }

    marks = sorted({ramp.start_speed_m_s, ramp.end_speed_m_s, *edges, *schedule})
    times = [ramp.time_at_speed_s(v) for v in marks]
    times = sorted(x for x in times if x is not None)
    if ramp.direction == 0.0:
        times = [ramp.start_s]
    cuts = [0.0, *times, math.inf]
    segments = []
    for a, b in zip(cuts, cuts[1:], strict=False):
        if a >= t[-1]:
            break
        v_mid = ramp.speed_m_s(0.5 * (a + min(b, t[-1])))
        label = "hold" if (a == 0.0 or b == math.inf) else "ramp"
        name = f"{label} {ramp.speed_m_s(a):.1f}-{ramp.speed_m_s(min(b, t[-1])):.1f} m/s"
        segments.append(row(name, bands(v_mid), a, b))
    switches = []
    for e in edges:
        te = ramp.time_at_speed_s(e)
        if te is None or te >= t[-1]:
            continue
        k = int(np.searchsorted(t, te))
        sw = row(f"band switch at {e:g} m/s", bands(e), te, te + window * period_s, True)
        before = (t >= te - window * period_s) & (t < te)
        osc_before = float(np.max(np.abs(hist["twist_oscillation_rad"][before]), initial=0.0))
        k0, k1 = max(k - 1, 0), min(k, t.size - 1)
        sw |= {
            "edge_m_s": float(e),
            "t_s": float(te),
            "from_band": bands(ramp.speed_m_s(t[k0])),
            "to_band": bands(ramp.speed_m_s(t[k1])),
            "command_jump_deg": math.degrees(
                float(abs(hist["command_rad"][k1] - hist["command_rad"][k0]))
            ),
            "twist_oscillation_before_deg": math.degrees(osc_before),
        }
        switches.append(sw)
    return tuple(segments), tuple(switches)


def _history(ds, period_s: float) -> dict:
    t = np.asarray(ds["time"].values, dtype=float)
    twist = np.asarray(ds[signals.TIP_TWIST].values, dtype=float)
    n = max(int(round(period_s / (t[1] - t[0]))), 2) if t.size > 1 else 2
    pad = np.pad(twist, (n // 2, n - 1 - n // 2), mode="edge")
    osc = twist - np.convolve(pad, np.ones(n) / n, mode="valid")
    return {
        "t_s": t,
        "speed_m_s": np.asarray(ds["speed_m_s"].values, dtype=float),
        "aileron_rad": np.asarray(ds[signals.AILERON_DEFLECTION].values, dtype=float),
        "command_rad": np.asarray(ds[signals.AILERON_COMMAND].values, dtype=float),
        "rate_rad_s": np.asarray(ds[signals.ACTUATOR_RATE].values, dtype=float),
        "tip_twist_rad": twist,
        "twist_oscillation_rad": osc,
        "lift_N": np.asarray(ds[signals.LIFT].values, dtype=float),
    }


def _ramp_of(case, controller, speeds, timing, omega, trim):
    """The ramp (rate, holds, angle schedule) and the flutter periods between band edges."""
    from aeroservo.coupled.speed_ramp import SpeedRamp

    (v_min, v_max), (rate_m_s2, periods_per_band, hold_periods) = speeds, timing
    edges, schedule = ramp_breakpoints(controller, v_min, v_max)
    marks = sorted({v_min, v_max, *edges, *schedule})
    closest = float(np.min(np.diff(sorted({v_min, v_max, *edges}))))
    period = 2.0 * math.pi / omega
    if rate_m_s2 is None:
        n = float(periods_per_band)
        if not (math.isfinite(n) and n > 0):
            raise CaseError(f"periods_per_band = {periods_per_band!r}: must be a number > 0")
        rate_m_s2 = closest / (n * period)
    rate = float(rate_m_s2)
    if not (math.isfinite(rate) and rate >= 0):
        raise CaseError(f"rate_m_s2 = {rate_m_s2!r}: must be a finite number >= 0 [m/s^2]")
    nodes, alphas = _alpha_schedule(case, marks, trim.get("alpha_rad"), trim.get("trim_lift_N"))
    ramp = SpeedRamp(
        v_min, v_max, rate, float(hold_periods) * period, alpha_speeds_m_s=nodes, alpha_rad=alphas
    )
    periods = math.inf if rate == 0 else closest / rate / period
    return ramp, edges, schedule, periods


def _march(case, controller, ramp, v_max, settings: dict, progress):
    """The ramp's march: the system at the start speed with the step of the top speed."""
    from aeroservo.aero.gusts import VonKarmanTurbulence
    from aeroservo.config import with_overrides
    from aeroservo.controllers import Actuator, SurfaceActuators
    from aeroservo.coupled import AeroelasticSystem, Disturbance, MarchSettings, simulate
    from aeroservo.coupled.speed_ramp import RampGust
    from aeroservo.coupled.system import time_step_for_case

    dt = time_step_for_case(case, max(v_max, ramp.start_speed_m_s)).dt_s
    stepped = with_overrides(case, [f"discretisation.time_step_s={dt!r}"])
    v0 = ramp.start_speed_m_s
    alpha = ramp.alpha_at(v0)
    alpha = settings["alpha_rad"] if alpha is None else alpha
    duration = ramp.end_s + settings["hold_s"]
    gust = None
    if settings["sigma"] > 0:
        flown = v0 * duration + ramp.excess_distance_m(duration) + 10.0 * TURBULENCE_SCALE_M
        gust = RampGust(
            VonKarmanTurbulence(
                sigma_m_s=settings["sigma"],
                length_scale_m=settings["scale_m"],
                speed_m_s=v0,
                seed=settings["seed"],
                length_m=flown,
                n_points=2 ** int(math.ceil(math.log2(max(flown / 0.25, 8.0)))),
            ),
            ramp,
        )
    system = AeroelasticSystem(stepped, speed_m_s=v0, alpha_rad=alpha, gust=gust)
    actuator = settings["actuator"]
    if actuator is None and system.planform.n_surfaces > 1:
        actuator = SurfaceActuators.from_case(case)  # each surface's own limits
    elif actuator is None:
        actuator = Actuator(
            max_deflection_rad=case.aileron.max_deflection_rad,
            max_rate_rad_s=case.aileron.max_rate_rad_s,
        )
    march = MarchSettings(
        n_steps=int(math.ceil(duration / dt)),
        disturbance=Disturbance(tip_twist_rad=settings["kick_rad"]),
        controller=controller,
        actuator=actuator,
        speed_ramp=ramp,
    )
    report = None if progress is None else (lambda k, n: progress("speed ramp", k, n))
    return simulate(system, march, progress=report), actuator


def fly_speed_ramp(
    case,
    controller,
    v_min_m_s: float,
    v_max_m_s: float,
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    rate_m_s2: float | None = None,
    periods_per_band: float = DEFAULT_PERIODS_PER_BAND,
    flutter_frequency_rad_s: float | None = None,
    kick_tip_twist_rad: float = math.radians(0.2),
    turbulence_sigma_m_s: float = LIGHT_TURBULENCE_SIGMA_M_S,
    turbulence_scale_m: float = TURBULENCE_SCALE_M,
    seed: int = 1,
    growth_factor: float = DEFAULT_GROWTH_FACTOR,
    hold_periods: float = HOLD_PERIODS,
    window_periods: int = WINDOW_PERIODS,
    actuator=None,
    progress=None,
) -> SpeedRampResult:
    """March ``controller`` from ``v_min_m_s`` to ``v_max_m_s`` through every band switch.

    Parameters
    ----------
    case : WingCase
    controller : Controller
        Scheduled, banded or fixed.
    v_min_m_s, v_max_m_s : float
        The ramp's start and end speeds, ``0 < v_min < v_max`` [m/s].
    alpha_rad, trim_lift_N : float, optional
        A fixed angle [rad], or the lift to trim to at every breakpoint [N] (one is
        required; the angle then follows the trim angles, linear in ``1/V^2``).
    rate_m_s2 : float, optional
        The acceleration [m/s^2]; default: ``periods_per_band`` flutter periods between the
        closest band edges (the ends included). 0 freezes the speed at ``v_min_m_s``.
    periods_per_band : float
        Flutter periods between consecutive band edges (and the ends) of the default rate (20).
    flutter_frequency_rad_s : float, optional
        Default: the wing's p-k flutter frequency (the first torsion frequency if p-k
        finds none).
    kick_tip_twist_rad : float
        Tip-twist kick at the release [rad].
    turbulence_sigma_m_s, turbulence_scale_m : float
        Von Karman turbulence's RMS [m/s] (0: none; default light) and scale length [m].
    seed : int
        The turbulence's seed.
    growth_factor : float
        Allowed growth of the tip-twist envelope per window (> 1).
    hold_periods : float
        Flutter periods the speed holds at each end (default 10).
    window_periods : int
        Flutter periods per envelope window and after a band switch (default 10; >= 3).
    actuator : Actuator, optional
        Default: the case's aileron limits.
    progress : ProgressCallback, optional

    Returns
    -------
    SpeedRampResult

    Examples
    --------
    A fixed gain through 60-90 m/s on the coarse lattice (a march of minutes;
    ``tests/verify/test_ramp.py`` flies short ones):

    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify.laws import thesis_velocity_law
    >>> wing = load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> law = thesis_velocity_law(wing, -1.0, 10.0, [60.0, 90.0])
    >>> result = fly_speed_ramp(wing, law, 60.0, 90.0, alpha_rad=0.03)  # doctest: +SKIP
    >>> result.passed, [s["name"] for s in result.segments]  # doctest: +SKIP
    (True, ['hold 60.0-60.0 m/s', 'ramp 60.0-90.0 m/s', 'hold 90.0-90.0 m/s'])
    """
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    v_min, v_max = float(v_min_m_s), float(v_max_m_s)
    if not (math.isfinite(v_min) and math.isfinite(v_max) and 0 < v_min < v_max):
        raise CaseError(
            f"speed ramp {v_min_m_s!r}:{v_max_m_s!r}: need finite speeds 0 < VMIN < VMAX [m/s]"
        )
    if (alpha_rad is None) == (trim_lift_N is None):
        raise CaseError("speed ramp: give exactly one of alpha_rad [rad] and trim_lift_N [N]")
    g = float(growth_factor)
    if not (math.isfinite(g) and g > 1):
        raise CaseError(f"growth_factor = {growth_factor!r}: must be a finite number > 1")
    window = int(window_periods)
    if window < 3 or not math.isfinite(float(hold_periods)) or hold_periods < 0:
        raise CaseError(
            f"window_periods = {window_periods!r}, hold_periods = {hold_periods!r}: need an "
            "integer window >= 3 and a hold >= 0 [flutter periods]"
        )
    omega, source = _flutter_frequency(case, flutter_frequency_rad_s)
    period = 2.0 * math.pi / omega
    trim = {"alpha_rad": alpha_rad, "trim_lift_N": trim_lift_N}
    ramp, edges, schedule, periods = _ramp_of(
        case, controller, (v_min, v_max), (rate_m_s2, periods_per_band, hold_periods), omega, trim
    )
    settings = {
        "alpha_rad": alpha_rad,
        "hold_s": float(hold_periods) * period,
        "sigma": float(turbulence_sigma_m_s),
        "scale_m": float(turbulence_scale_m),
        "seed": int(seed),
        "kick_rad": float(kick_tip_twist_rad),
        "actuator": actuator,
    }
    result, actuator = _march(case, controller, ramp, v_max, settings, progress)
    hist = _history(result.dataset, period)
    names = getattr(actuator, "names", ("aileron",))
    judged = getattr(actuator, "actuators", (actuator,))[
        names.index("aileron") if "aileron" in names else 0
    ]  # the surface of the dataset's aileron channels (the aileron, else the first)
    limits = (float(judged.max_deflection_rad), float(judged.max_rate_rad_s))
    bands = getattr(controller, "band_index", lambda v: 0)
    segments, switches = _segment_rows(
        hist, ramp, (edges, schedule), limits, (period, window), g, bands
    )
    notes = (
        source,
        f"ramp {v_min:g} -> {v_max:g} m/s at {ramp.rate_m_s2:.4g} m/s^2, "
        f"{ramp.rate_m_s2 * period:.3g} m/s per flutter period "
        f"({periods:.1f} flutter periods between the closest band edges)",
        "angle of attack: "
        + (
            f"fixed {math.degrees(alpha_rad):.3f} deg"
            if trim_lift_N is None
            else f"trimmed to {trim_lift_N:g} N at "
            + ", ".join(f"{v:g}" for v in ramp.alpha_speeds_m_s)
            + " m/s"
        ),
        f"light turbulence: von Karman sigma {settings['sigma']:g} m/s, "
        f"L {settings['scale_m']:g} m",
    )
    return SpeedRampResult(
        ramp=ramp,
        flutter_frequency_rad_s=omega,
        band_edges_m_s=edges,
        schedule_speeds_m_s=schedule,
        segments=segments,
        switches=switches,
        limits={"deflection_deg": math.degrees(limits[0]), "rate_deg_s": math.degrees(limits[1])},
        completed=bool(result.completed),
        stop_reason=str(result.stop_reason),
        history={
            "t_s": hist["t_s"],
            "speed_m_s": hist["speed_m_s"],
            "aileron_deg": np.degrees(hist["aileron_rad"]),
            "tip_twist_deg": np.degrees(hist["tip_twist_rad"]),
        },
        growth_factor=g,
        rate_periods=periods,
        window_periods=window,
        seconds=time.perf_counter() - t_wall,
        cpu_seconds=time.process_time() - t_cpu,
        notes=notes,
    )


def ramp_requirements(result: SpeedRampResult) -> tuple:
    """The ramp's report rows: decay, peak deflection and rate against the limits.

    Examples
    --------
    >>> from aeroservo.coupled.speed_ramp import SpeedRamp
    >>> seg = dict(name="ramp 60.0-90.0 m/s", max_growth=1.2, peak_aileron_deg=2.0,
    ...            peak_rate_deg_s=30.0, deflection_limit_hit=False, rate_limit_hit=False,
    ...            grows=False)
    >>> result = SpeedRampResult(SpeedRamp(60.0, 90.0, 1.0), 100.0, (), (), (seg,), (),
    ...     {"deflection_deg": 15.0, "rate_deg_s": 200.0}, True, "completed", {}, 3.0, 20.0)
    >>> [(row.name, row.passed) for row in ramp_requirements(result)][0]
    ('speed ramp: response decays (envelope growth per 10 flutter periods)', True)
    """
    from aeroservo.report.model import requirement

    rows = (*result.segments, *result.switches)
    growth = [r["max_growth"] for r in rows if math.isfinite(r["max_growth"])]
    worst = max(rows, key=lambda r: r["max_growth"] if math.isfinite(r["max_growth"]) else 0)
    where = f"{result.ramp.start_speed_m_s:g}-{result.ramp.end_speed_m_s:g} m/s at " + (
        f"{result.ramp.rate_m_s2:.3g} m/s^2"
    )
    stopped = "" if result.completed else f"march stopped: {result.stop_reason}"
    out = [
        requirement(
            f"speed ramp: response decays (envelope growth per {result.window_periods} "
            "flutter periods)",
            achieved=max(growth) if growth and result.completed else math.nan,
            required=result.growth_factor,
            unit="x",
            sense="<=",
            where=f"{where}; worst: {worst['name']}",
            note=stopped,
        )
    ]
    for key, limit, what in (
        ("peak_aileron_deg", result.limits["deflection_deg"], "deflection"),
        ("peak_rate_deg_s", result.limits["rate_deg_s"], "rate"),
    ):
        top = max(rows, key=lambda r: r[key])
        out.append(
            requirement(
                f"speed ramp: aileron {what} inside its limit",
                achieved=top[key],
                required=0.999 * limit,  # reached within 0.1 %: the actuator clips at it
                unit="deg" if what == "deflection" else "deg/s",
                sense="<=",
                where=f"{where}; peak in {top['name']}",
            )
        )
    return tuple(out)


def speed_ramp_png(result: SpeedRampResult) -> bytes:
    """Speed, aileron and tip twist against time, band edges (red) and schedule speeds
    (grey) marked, as a PNG.

    Examples
    --------
    >>> from aeroservo.coupled.speed_ramp import SpeedRamp
    >>> ramp = SpeedRamp(60.0, 90.0, 10.0, 0.5)
    >>> t = np.linspace(0.0, 4.0, 400)
    >>> hist = {"t_s": t, "speed_m_s": [ramp.speed_m_s(x) for x in t],
    ...         "aileron_deg": np.sin(30 * t), "tip_twist_deg": 0.1 * np.cos(30 * t)}
    >>> result = SpeedRampResult(ramp, 30.0, (75.0,), (), (), (),
    ...     {"deflection_deg": 15.0, "rate_deg_s": 200.0}, True, "completed", hist, 3.0, 20.0)
    >>> speed_ramp_png(result)[:4]
    b'\\x89PNG'
    """
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 6.0), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    h = result.history
    axes[0].plot(h["t_s"], h["speed_m_s"], color="k")
    axes[0].set_ylabel("speed [m/s]")
    axes[1].plot(h["t_s"], h["aileron_deg"], linewidth=0.8)
    for sign in (1, -1):
        axes[1].axhline(sign * result.limits["deflection_deg"], color="r", linestyle="--")
    axes[1].set_ylabel("aileron [deg]")
    axes[2].plot(h["t_s"], h["tip_twist_deg"], linewidth=0.8)
    axes[2].set_ylabel("tip twist [deg]")
    axes[2].set_xlabel("time [s]")
    for speeds, style in ((result.band_edges_m_s, "r-"), (result.schedule_speeds_m_s, "0.6")):
        for v in speeds:
            t = result.ramp.time_at_speed_s(v)
            for ax in axes if t is not None else ():
                ax.axvline(t, color=style[0] if style == "r-" else style, linewidth=0.8)
    verdict = "PASS" if result.passed else "FAIL"
    axes[0].set_title(
        f"speed ramp {result.ramp.start_speed_m_s:g}-{result.ramp.end_speed_m_s:g} m/s at "
        f"{result.ramp.rate_m_s2:.3g} m/s^2 ({verdict}; red: band edges, grey: schedule)"
    )
    for ax in axes:
        ax.grid(True, color="0.88", linewidth=0.6)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()
