"""Lattice convergence of the flutter speed: sweeps on refined lattices and extrapolation.

:func:`flutter_convergence` runs the UVLM flutter sweep (:func:`flutter_sweep`) of one case on
2-3 lattices, each refined from the previous one by a constant ratio (chordwise, and
spanwise with ``refine_span``). The time step follows the lattice through the case's own rule
(one panel chord of travel where the aerodynamics limits it, docs/coupled.md), so a level
refines the step too. From the flutter speeds ``V_1, V_2, V_3`` (coarse to fine) it reports
two extrapolations (docs/flutter.md, *Lattice convergence*):

- the **one-order fit** (Richardson with the observed order): the observed order
  ``p = ln((V_1 - V_2) / (V_2 - V_3)) / ln r`` and ``V_3 + (V_3 - V_2) / (r^p - 1)`` with the
  estimated error of the finest level ``|V_ext - V_3|``; with two levels the order is assumed
  (first);
- the **known-order extrapolation**: the ``n_levels - 1`` leading error terms of known orders
  ``p_1 < p_2`` eliminated one after the other (:func:`known_order_extrapolation`; exact for
  ``V* + a h^p_1 + b h^p_2``). By default the orders follow the case's dGamma/dt formula
  (:data:`KNOWN_ORDERS`): the backward rate lags half a step, an O(dt) = O(h) term since the
  step follows the lattice, beside the lattice's O(h^2); ``bdf2`` removes the lag.

Issue 11's bar (the case's lattice within :data:`BAR_REL` of the converged value) is judged
against the known-order value: with two terms of different order in the levels, one fitted
power folds them into an apparent order that is not asymptotic (3.5 on the thesis wing, whose
one-order limit is 0.17 m/s above the known-order one and above bdf2's own limit).

On the finer levels only a bracket around the previous level's flutter speed is swept
(``bracket_frac`` either side) and bisected; where the bracket does not contain a crossing
the full speed list is swept.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time

import numpy as np

from aeroservo.errors import CaseError

__all__ = [
    "BAR_REL",
    "KNOWN_ORDERS",
    "ConvergenceLevel",
    "ConvergenceResult",
    "convergence_from_levels",
    "flutter_convergence",
    "known_order_extrapolation",
    "richardson",
]

#: Orders of the flutter speed's leading lattice-error terms by ``aero.circulation_rate``
#: (the step follows the lattice, so O(dt) is O(h)). backward: its half-step lag, O(dt), and
#: the lattice's O(h^2) (measured, docs/flutter.md: backward - bdf2 halves per doubling,
#: ratios 1.86, 1.98; bdf2 alone order 1.99 on 4/8/16 x 16). bdf2: the lag is gone; O(h^2)
#: and the next power.
KNOWN_ORDERS: dict[str, tuple[float, float]] = {"backward": (1.0, 2.0), "bdf2": (2.0, 3.0)}

#: Issue 11, "Done when": the default lattice's flutter speed within 1 % of the converged one.
BAR_REL = 0.01

_ORDER_WORDS = {
    "backward": "known: the backward dGamma/dt's half-step lag (O(dt), the step following "
    "the lattice) and the lattice's O(h^2)",
    "bdf2": "known: bdf2 leaves no lag; the lattice's O(h^2) and the next power",
}


@dataclasses.dataclass(frozen=True)
class ConvergenceLevel:
    """One lattice of a convergence study.

    Attributes
    ----------
    n_chord, n_span : int
        Bound panels chordwise and spanwise.
    flutter_speed_m_s, flutter_frequency_rad_s : float or None
        Flutter boundary on this lattice (None: no flutter in the speeds swept).
    divergence_speed_m_s : float or None
    dt_s_at_flutter : float or None
        Time step of the linear models at the flutter speed [s].
    seconds : float
        Wall time of this level's sweep [s].
    """

    n_chord: int
    n_span: int
    flutter_speed_m_s: float | None
    flutter_frequency_rad_s: float | None
    divergence_speed_m_s: float | None
    dt_s_at_flutter: float | None
    seconds: float

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class ConvergenceResult:
    """Flutter speeds on refined lattices and their two extrapolations.

    Attributes
    ----------
    levels : tuple of ConvergenceLevel
        Coarse to fine.
    ratio : float
        Refinement ratio between levels [-].
    observed_order : float or None
        Observed order of convergence (three levels), or None [-].
    assumed_order : float or None
        The order used for two levels (or where the observed one is not usable) [-].
    extrapolated_speed_m_s : float or None
        One-order (Richardson) extrapolated flutter speed [m/s].
    error_estimate_m_s : float or None
        Estimated error of the finest level, ``|V_ext - V_finest|`` [m/s].
    note : str
        Why the order was assumed, or why no extrapolation was possible ("" otherwise).
    known_orders : tuple of float or None
        The orders eliminated by the known-order extrapolation (``n_levels - 1`` of them) [-].
    orders_source : str
        Where they come from: ``"backward"``/``"bdf2"`` (the case's dGamma/dt,
        :data:`KNOWN_ORDERS`) or ``"given"``.
    known_order_speed_m_s : float or None
        Known-order extrapolated flutter speed (:func:`known_order_extrapolation`) [m/s].
    known_order_error_m_s : float or None
        Its estimated error: the larger of the change when the coarsest level is dropped
        (:func:`known_order_extrapolation`) and the difference to the one-order value [m/s].
    coarsest_error_rel, coarsest_error_one_order_rel : float or None
        The coarsest (the case's own) lattice's flutter speed relative to the known-order and
        to the one-order value, ``V_1 / V_ext - 1`` [-].
    bar_reference : {"known_orders"} or None
        The value issue 11's bar (:data:`BAR_REL`) is judged against.
    meets_bar : bool or None
        ``|coarsest_error_rel| <= BAR_REL``.
    """

    levels: tuple
    ratio: float
    observed_order: float | None
    assumed_order: float | None
    extrapolated_speed_m_s: float | None
    error_estimate_m_s: float | None
    note: str = ""
    known_orders: tuple | None = None
    orders_source: str = ""
    known_order_speed_m_s: float | None = None
    known_order_error_m_s: float | None = None
    coarsest_error_rel: float | None = None
    coarsest_error_one_order_rel: float | None = None
    bar_reference: str | None = None
    meets_bar: bool | None = None

    @property
    def bar_reason(self) -> str:
        """Why the bar is judged against :attr:`bar_reference` (one sentence)."""
        if self.bar_reference is None:
            return ""
        orders = ", ".join(f"{p:g}" for p in self.known_orders)
        if len(self.known_orders) == 1:
            return f"two levels: only the leading known order ({orders}) can be eliminated"
        return (
            f"orders {orders} {_ORDER_WORDS.get(self.orders_source, 'given')}; one fitted "
            "power folds two terms of different order into an apparent order that is not "
            "asymptotic, which biases its limit"
        )

    def to_json(self) -> dict:
        return {
            "levels": [lv.to_json() for lv in self.levels],
            "ratio": self.ratio,
            "observed_order": self.observed_order,
            "assumed_order": self.assumed_order,
            "extrapolated_flutter_speed_m_s": self.extrapolated_speed_m_s,
            "error_estimate_m_s": self.error_estimate_m_s,
            "note": self.note,
            "known_orders": None if self.known_orders is None else list(self.known_orders),
            "orders_source": self.orders_source,
            "known_order_flutter_speed_m_s": self.known_order_speed_m_s,
            "known_order_error_estimate_m_s": self.known_order_error_m_s,
            "coarsest_error_rel": self.coarsest_error_rel,
            "coarsest_error_one_order_rel": self.coarsest_error_one_order_rel,
            "bar": {
                "rel": BAR_REL,
                "reference": self.bar_reference,
                "meets": self.meets_bar,
                "reason": self.bar_reason,
            },
        }


def richardson(
    values, ratio: float, assumed_order: float = 1.0
) -> tuple[float | None, float, float, str]:
    """Observed order and Richardson extrapolation of 2 or 3 values on refined levels.

    Parameters
    ----------
    values : sequence of float, length 2 or 3
        Coarse to fine.
    ratio : float
        Refinement ratio (> 1).
    assumed_order : float
        Order used with two values, or when three values do not converge monotonically.

    Returns
    -------
    observed_order : float or None
    order_used : float
    extrapolated : float
    note : str
    """
    v = [float(x) for x in values]
    if len(v) not in (2, 3) or not all(math.isfinite(x) for x in v):
        raise CaseError(f"richardson: need 2 or 3 finite values, got {values!r}")
    observed, note = None, ""
    order = assumed_order
    if len(v) == 3:
        d1, d2 = v[0] - v[1], v[1] - v[2]
        if d2 != 0.0 and d1 / d2 > 1.0:  # monotone and shrinking
            observed = math.log(d1 / d2) / math.log(ratio)
            order = observed
        else:
            note = (
                f"the three values do not converge monotonically (differences {d1:.4g}, "
                f"{d2:.4g}); order {assumed_order:g} assumed on the two finest"
            )
    else:
        note = f"two levels: order {assumed_order:g} assumed"
    extrapolated = v[-1] + (v[-1] - v[-2]) / (ratio**order - 1.0)
    return observed, order, extrapolated, note


def _eliminate(values: list[float], ratio: float, orders) -> float:
    for p in orders:
        g = ratio**p
        values = [(g * fine - coarse) / (g - 1.0) for coarse, fine in itertools.pairwise(values)]
    return values[-1]


def known_order_extrapolation(values, ratio: float, orders) -> tuple[float, float]:
    """Limit of values on refined levels with error terms of known orders, and its error.

    Parameters
    ----------
    values : sequence of float, length n >= 2
        Coarse to fine, level k at the mesh size ``h_1 / ratio**k``.
    ratio : float
        Refinement ratio (> 1).
    orders : sequence of float, length n - 1
        The orders of the leading error terms, increasing (> 0).

    Returns
    -------
    extrapolated : float
        The limit with the ``n - 1`` terms eliminated [units of values].
    error_estimate : float
        The change of the limit when the coarsest level is dropped (the finer ``n - 1``
        levels with the first ``n - 2`` orders; with two levels the finest value itself).

    Notes
    -----
    For ``V(h) = V* + a h^p_1 + b h^p_2`` each elimination

    .. math:: V^{(j)}_i = \\frac{r^{p_j} V^{(j-1)}_{i+1} - V^{(j-1)}_i}{r^{p_j} - 1}

    removes one term and leaves the others of the same form, so three levels give ``V*``
    exactly. A remainder ``c h^q`` of higher order is left as ``O(h_n^q)``; the error
    estimate is the size of the last elimination's correction, of the order of the
    eliminated term ``b h^p_2`` at the finest level (for p = 1, 2, ratio 2 and a remainder
    ``c h^3`` it is 7/4 of the actual error).
    """
    v = [float(x) for x in values]
    p = [float(x) for x in orders]
    if len(v) < 2 or not all(math.isfinite(x) for x in v):
        raise CaseError(f"known_order_extrapolation: need >= 2 finite values, got {values!r}")
    if not (math.isfinite(ratio) and ratio > 1.0):
        raise CaseError(f"ratio = {ratio!r}: must be > 1")
    if len(p) != len(v) - 1:
        raise CaseError(f"orders = {orders!r}: need {len(v) - 1} for {len(v)} values")
    if not all(math.isfinite(x) and x > 0.0 for x in p) or any(
        b <= a for a, b in itertools.pairwise(p)
    ):
        raise CaseError(f"orders = {orders!r}: must be finite, > 0 and increasing")
    extrapolated = _eliminate(v, ratio, p)
    dropped = _eliminate(v[1:], ratio, p[:-1])
    return extrapolated, abs(extrapolated - dropped)


def _orders_for(case, n_levels: int, known_orders) -> tuple[tuple, str]:
    if known_orders is None:
        from aeroservo.aero import AeroOptions

        rate = AeroOptions.from_case(case).circulation_rate  # absent resolves by placement
        return KNOWN_ORDERS[rate][: n_levels - 1], rate
    orders = tuple(float(p) for p in known_orders)
    if len(orders) < n_levels - 1:
        raise CaseError(
            f"known_orders = {known_orders!r}: need {n_levels - 1} orders for {n_levels} levels"
        )
    return orders[: n_levels - 1], "given"


def convergence_from_levels(
    levels,
    ratio: float,
    *,
    known_orders,
    orders_source: str = "given",
    assumed_order: float = 1.0,
) -> ConvergenceResult:
    """Both extrapolations and the bar of flutter speeds already computed on refined levels.

    Parameters
    ----------
    levels : sequence of ConvergenceLevel, length 2 or 3
        Coarse to fine, each with a flutter speed.
    ratio : float
        Refinement ratio (> 1).
    known_orders : sequence of float, length len(levels) - 1
        Orders of the known-order extrapolation [-].
    orders_source : str
        ``"backward"``, ``"bdf2"`` or ``"given"`` (for the report's wording).
    assumed_order : float
        The one-order fit's order with two levels [-].

    Returns
    -------
    ConvergenceResult
    """
    levels = tuple(levels)
    speeds = [lv.flutter_speed_m_s for lv in levels]
    if any(v is None for v in speeds):
        raise CaseError("convergence_from_levels: every level needs a flutter speed")
    observed, order, extrapolated, note = richardson(speeds, ratio, assumed_order)
    orders = tuple(float(p) for p in known_orders)
    v_known, dropped_change = known_order_extrapolation(speeds, ratio, orders)
    coarsest_error = speeds[0] / v_known - 1.0
    return ConvergenceResult(
        levels=levels,
        ratio=float(ratio),
        observed_order=observed,
        assumed_order=None if observed is not None else order,
        extrapolated_speed_m_s=extrapolated,
        error_estimate_m_s=abs(extrapolated - speeds[-1]),
        note=note,
        known_orders=orders,
        orders_source=orders_source,
        known_order_speed_m_s=v_known,
        known_order_error_m_s=max(dropped_change, abs(v_known - extrapolated)),
        coarsest_error_rel=coarsest_error,
        coarsest_error_one_order_rel=speeds[0] / extrapolated - 1.0,
        bar_reference="known_orders",
        meets_bar=bool(abs(coarsest_error) <= BAR_REL),
    )


def _sweep_level(level_case, speeds, prev_speed, bracket_frac, sweep_kwargs):
    """One level's flutter sweep: a bracket around ``prev_speed`` first, else every speed."""
    from aeroservo.aeroelastic.flutter import flutter_sweep

    if prev_speed is not None:
        bracket = [prev_speed * (1.0 - bracket_frac), prev_speed * (1.0 + bracket_frac)]
        result = flutter_sweep(level_case, bracket, **sweep_kwargs)
        if result.flutter_speed_m_s is not None:
            return result
    return flutter_sweep(level_case, speeds, **sweep_kwargs)


def flutter_convergence(
    case,
    speeds_m_s,
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    n_levels: int = 3,
    ratio: int = 2,
    coarsest: tuple[int, int] | None = None,
    refine_span: bool = False,
    assumed_order: float = 1.0,
    known_orders=None,
    bracket_frac: float = 0.08,
    speed_tol_m_s: float = 0.05,
    progress=None,
    **linearize_kwargs,
) -> ConvergenceResult:
    """UVLM flutter speed on successively refined lattices, observed order, extrapolations.

    Parameters
    ----------
    case : WingCase or str
    speeds_m_s : array_like, shape (n_speeds,)
        Speeds swept on the coarsest level (and where a bracket fails) [m/s].
    alpha_rad, trim_lift_N : float, optional
        As :func:`aeroservo.aeroelastic.flutter.flutter_sweep` [rad, N].
    n_levels : {2, 3}
        Number of lattices.
    ratio : int
        Refinement ratio of the chordwise (and, with ``refine_span``, spanwise) panels.
    coarsest : (n_chord, n_span), optional
        The coarsest lattice; default the case's own lattice.
    refine_span : bool
        Refine the spanwise panels with the chordwise ones.
    assumed_order : float
        Order of the one-order fit with two levels [-].
    known_orders : sequence of float, optional
        Orders of the known-order extrapolation, increasing (the first ``n_levels - 1`` are
        used); default :data:`KNOWN_ORDERS` of the case's ``aero.circulation_rate`` [-].
    bracket_frac : float
        Half-width of the speed bracket swept on the finer levels, as a fraction of the
        previous level's flutter speed [-].
    speed_tol_m_s : float
        Bisection tolerance of each level's flutter speed [m/s].
    progress : callable, optional
        ``progress(level_index, n_levels, ConvergenceLevel)`` after each level.
    **linearize_kwargs
        Passed to the sweeps.

    Returns
    -------
    ConvergenceResult
    """
    from aeroservo.config import load_case, with_overrides
    from aeroservo.coupled.system import time_step_for_case

    if isinstance(case, str):
        case = load_case(case)
    if n_levels not in (2, 3):
        raise CaseError(f"n_levels = {n_levels!r}: must be 2 or 3")
    if isinstance(ratio, bool) or not (isinstance(ratio, int) and ratio >= 2):
        raise CaseError(f"ratio = {ratio!r}: must be an integer >= 2")
    if not (0.0 < bracket_frac < 0.5):
        raise CaseError(f"bracket_frac = {bracket_frac!r}: must be in (0, 0.5)")
    orders, source = _orders_for(case, n_levels, known_orders)
    known_order_extrapolation([1.0] * n_levels, float(ratio), orders)  # validates the orders
    nc0, ns0 = (
        (case.discretisation.n_chord, case.discretisation.n_span) if coarsest is None else coarsest
    )
    speeds = np.asarray(speeds_m_s, dtype=float).ravel()
    sweep_kwargs = dict(alpha_rad=alpha_rad, trim_lift_N=trim_lift_N, speed_tol_m_s=speed_tol_m_s)
    sweep_kwargs.update(linearize_kwargs)
    levels: list[ConvergenceLevel] = []
    prev_speed = None
    for k in range(n_levels):
        nc = nc0 * ratio**k
        ns = ns0 * ratio**k if refine_span else ns0
        level_case = with_overrides(
            case, [f"discretisation.n_chord={nc}", f"discretisation.n_span={ns}"]
        )
        t0 = time.perf_counter()
        result = _sweep_level(level_case, speeds, prev_speed, bracket_frac, sweep_kwargs)
        vf = result.flutter_speed_m_s
        level = ConvergenceLevel(
            n_chord=nc,
            n_span=ns,
            flutter_speed_m_s=vf,
            flutter_frequency_rad_s=result.flutter_frequency_rad_s,
            divergence_speed_m_s=result.divergence_speed_m_s,
            dt_s_at_flutter=None if vf is None else time_step_for_case(level_case, vf).dt_s,
            seconds=time.perf_counter() - t0,
        )
        levels.append(level)
        if progress is not None:
            progress(k, n_levels, level)
        if vf is None:
            return ConvergenceResult(
                tuple(levels),
                float(ratio),
                None,
                None,
                None,
                None,
                note=f"no flutter found on the {nc} x {ns} lattice in the speeds swept",
                known_orders=orders,
                orders_source=source,
            )
        prev_speed = vf
    return convergence_from_levels(
        levels, ratio, known_orders=orders, orders_source=source, assumed_order=assumed_order
    )
