"""Lattice convergence of the flutter speed: sweeps on refined lattices and Richardson.

:func:`flutter_convergence` runs the UVLM flutter sweep (:func:`flutter_sweep`) of one case on
2-3 lattices, each refined from the previous one by a constant ratio (chordwise, and
spanwise with ``refine_span``). The time step follows the lattice through the case's own rule
(one panel chord of travel where the aerodynamics limits it, docs/coupled.md), so a level
refines the step too. From the flutter speeds ``V_1, V_2, V_3`` (coarse to fine) it reports
the observed order ``p = ln((V_1 - V_2) / (V_2 - V_3)) / ln r`` and the Richardson value
``V_3 + (V_3 - V_2) / (r^p - 1)`` with the estimated error of the finest level
``|V_ext - V_3|``; with two levels the order is assumed (first, the lattice's order
measured in docs/aerodynamics.md).

On the finer levels only a bracket around the previous level's flutter speed is swept
(``bracket_frac`` either side) and bisected; where the bracket does not contain a crossing
the full speed list is swept.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from aeroservo.errors import CaseError

__all__ = ["ConvergenceLevel", "ConvergenceResult", "flutter_convergence", "richardson"]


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
    """Flutter speeds on refined lattices, the observed order and the extrapolated value.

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
        Richardson-extrapolated flutter speed [m/s].
    error_estimate_m_s : float or None
        Estimated error of the finest level, ``|V_ext - V_finest|`` [m/s].
    note : str
        Why the order was assumed, or why no extrapolation was possible ("" otherwise).
    """

    levels: tuple
    ratio: float
    observed_order: float | None
    assumed_order: float | None
    extrapolated_speed_m_s: float | None
    error_estimate_m_s: float | None
    note: str = ""

    def to_json(self) -> dict:
        return {
            "levels": [lv.to_json() for lv in self.levels],
            "ratio": self.ratio,
            "observed_order": self.observed_order,
            "assumed_order": self.assumed_order,
            "extrapolated_flutter_speed_m_s": self.extrapolated_speed_m_s,
            "error_estimate_m_s": self.error_estimate_m_s,
            "note": self.note,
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
    bracket_frac: float = 0.08,
    speed_tol_m_s: float = 0.05,
    progress=None,
    **linearize_kwargs,
) -> ConvergenceResult:
    """UVLM flutter speed on successively refined lattices, observed order, Richardson value.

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
        Order used with two levels [-].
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
    from aeroservo.aeroelastic.flutter import flutter_sweep
    from aeroservo.config import load_case, with_overrides

    if isinstance(case, str):
        case = load_case(case)
    if n_levels not in (2, 3):
        raise CaseError(f"n_levels = {n_levels!r}: must be 2 or 3")
    if isinstance(ratio, bool) or not (isinstance(ratio, int) and ratio >= 2):
        raise CaseError(f"ratio = {ratio!r}: must be an integer >= 2")
    if not (0.0 < bracket_frac < 0.5):
        raise CaseError(f"bracket_frac = {bracket_frac!r}: must be in (0, 0.5)")
    nc0, ns0 = (
        (case.discretisation.n_chord, case.discretisation.n_span) if coarsest is None else coarsest
    )
    speeds = np.asarray(speeds_m_s, dtype=float).ravel()
    levels: list[ConvergenceLevel] = []
    prev_speed = None
    for k in range(n_levels):
        nc = nc0 * ratio**k
        ns = ns0 * ratio**k if refine_span else ns0
        level_case = with_overrides(
            case, [f"discretisation.n_chord={nc}", f"discretisation.n_span={ns}"]
        )
        t0 = time.perf_counter()
        result = None
        if prev_speed is not None:
            bracket = [prev_speed * (1.0 - bracket_frac), prev_speed * (1.0 + bracket_frac)]
            result = flutter_sweep(
                level_case,
                bracket,
                alpha_rad=alpha_rad,
                trim_lift_N=trim_lift_N,
                speed_tol_m_s=speed_tol_m_s,
                **linearize_kwargs,
            )
            if result.flutter_speed_m_s is None:
                result = None
        if result is None:
            result = flutter_sweep(
                level_case,
                speeds,
                alpha_rad=alpha_rad,
                trim_lift_N=trim_lift_N,
                speed_tol_m_s=speed_tol_m_s,
                **linearize_kwargs,
            )
        vf = result.flutter_speed_m_s
        dt = None
        if vf is not None:
            from aeroservo.coupled.system import time_step_for_case

            dt = time_step_for_case(level_case, vf).dt_s
        level = ConvergenceLevel(
            n_chord=nc,
            n_span=ns,
            flutter_speed_m_s=vf,
            flutter_frequency_rad_s=result.flutter_frequency_rad_s,
            divergence_speed_m_s=result.divergence_speed_m_s,
            dt_s_at_flutter=dt,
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
            )
        prev_speed = vf
    observed, order, extrapolated, note = richardson(
        [lv.flutter_speed_m_s for lv in levels], ratio, assumed_order
    )
    return ConvergenceResult(
        levels=tuple(levels),
        ratio=float(ratio),
        observed_order=observed,
        assumed_order=None if observed is not None else order,
        extrapolated_speed_m_s=extrapolated,
        error_estimate_m_s=abs(extrapolated - levels[-1].flutter_speed_m_s),
        note=note,
    )
