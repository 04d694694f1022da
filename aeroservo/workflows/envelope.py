"""What the wing itself says before any UVLM model: its flutter and divergence estimates and
the envelope they allow (SI units).

The design chain reads no speed of the thesis wing: :func:`wing_estimate` (seconds) gives the
strip-theory p-k flutter point (:func:`aeroservo.aeroelastic.pk.wing_pk`) swept up to the
strip-theory divergence speed, and the linear static divergence speed of the steady lattice
(:func:`aeroservo.coupled.trim.divergence_speed_m_s`). The open-loop UVLM flutter search
brackets from the p-k point (:func:`aeroservo.workflows.stages.open_loop_flutter`); every
design, verification and closed-loop speed stays at or below ``speeds.max_divergence_ratio``
x the divergence speed (:func:`speed_limit`), and a speed cut is said (:func:`cut_speeds`).
The checks that cost seconds (:func:`check_feasible`) run before the stages that cost
minutes; every error names the stage, the speeds and the field to change.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from aeroservo.errors import CaseError, SolverError

__all__ = [
    "PK_SPEEDS",
    "WingEstimate",
    "check_feasible",
    "cut_speeds",
    "speed_limit",
    "verification_defaults",
    "wing_estimate",
]

#: Speeds of the p-k estimate: this many, evenly from 5 % to 99 % of the strip-theory
#: divergence speed (the flutter that matters lies below divergence), the roots tracked in
#: steps of at most 1/40 of that range (finer, then none, if a root is lost). Without
#: divergence (elastic axis ahead of the aerodynamic centre) up to the speed at which the
#: highest retained mode's reduced frequency ``omega b / V`` falls to 0.05, below any flutter
#: reduced frequency of a wing (Bisplinghoff, Ashley & Halfman 1955, ch. 9: 0.1..1).
#: Measured (2 s to 3 s each): luton1991 75.8 m/s, Goland 146.7 m/s, Patil HALE 32.5 m/s.
PK_SPEEDS = 16
_PK_STEPS = (40, 100)


@dataclasses.dataclass(frozen=True)
class WingEstimate:
    """The wing's own speeds, estimated in seconds (stage 0 of the design).

    Attributes
    ----------
    pk_flutter_speed_m_s, pk_flutter_frequency_rad_s : float or None
        Strip-theory p-k flutter point below the p-k divergence speed [m/s], [rad/s]; None
        when none was found there.
    pk_divergence_speed_m_s : float or None
        Strip-theory (quasi-steady) divergence speed [m/s].
    divergence_speed_m_s : float or None
        Linear static divergence speed of the steady lattice at the undeformed wing [m/s]
        (the one the envelope is bounded by); None: the wing never diverges.
    seconds : float
        Wall time [s].
    """

    pk_flutter_speed_m_s: float | None
    pk_flutter_frequency_rad_s: float | None
    pk_divergence_speed_m_s: float | None
    divergence_speed_m_s: float | None
    seconds: float = 0.0

    def describe(self) -> str:
        """One line for the notes.

        Examples
        --------
        >>> from aeroservo.workflows.envelope import WingEstimate
        >>> WingEstimate(75.8, 19.3, 183.5, 196.0).describe()
        'wing estimate: p-k flutter 75.8 m/s at 19.3 rad/s, p-k divergence 183.5 m/s,
        lattice divergence 196.0 m/s'
        """

        def f(v, unit):
            return "none" if v is None else f"{v:.1f} {unit}"

        flutter = (
            "none below divergence"
            if self.pk_flutter_speed_m_s is None
            else f"{self.pk_flutter_speed_m_s:.1f} m/s at {self.pk_flutter_frequency_rad_s:.1f} "
            "rad/s"
        )
        return (
            f"wing estimate: p-k flutter {flutter}, p-k divergence "
            f"{f(self.pk_divergence_speed_m_s, 'm/s')}, lattice divergence "
            f"{f(self.divergence_speed_m_s, 'm/s')}"
        )


def _pk_top_m_s(model, case, pk_divergence_m_s: float | None) -> float:
    if pk_divergence_m_s is not None:
        return 0.99 * pk_divergence_m_s
    geo = case.geometry
    semichord = 0.25 * (geo.root_chord_m + geo.tip_chord_m)
    return float(np.max(model.natural_frequencies_rad_s)) * semichord / 0.05


def wing_estimate(case, *, flutter: bool = True) -> WingEstimate:
    """The wing's flutter and divergence estimates (seconds; see the module notes).

    Parameters
    ----------
    case : WingCase
    flutter : bool
        Also the p-k flutter sweep (False: the divergence speeds only, well under a second,
        when the flutter point is known).

    Returns
    -------
    WingEstimate

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.workflows.envelope import wing_estimate
    >>> est = wing_estimate(load_case("luton1991", ["discretisation.n_span=8",
    ...                                             "discretisation.n_chord=2"]))
    >>> round(est.pk_flutter_speed_m_s, 1), round(est.divergence_speed_m_s)   # thesis p-k 75.8
    (75.8, 200)
    """
    from aeroservo.aeroelastic.pk import divergence_speed, pk_sweep, wing_system
    from aeroservo.coupled import AeroelasticSystem
    from aeroservo.coupled.trim import divergence_speed_m_s
    from aeroservo.structure import build_modal_model

    t0 = time.perf_counter()
    model = build_modal_model(case)
    system = wing_system(model, case)
    v_div_pk = divergence_speed(system)
    top = _pk_top_m_s(model, case, v_div_pk)
    pk = None
    for steps in _PK_STEPS if flutter else ():
        try:
            pk = pk_sweep(
                system,
                np.linspace(0.05 * top, top, PK_SPEEDS),
                speed_tol_m_s=0.1,
                max_step_m_s=top / steps,
            )
            break
        except SolverError:  # a root lost at low speed: track finer, then go without
            continue
    # the lattice's divergence from one steady aerodynamic stiffness (linear in q, exact for
    # any reference speed): referenced at half the p-k estimate, or at the p-k sweep's top
    v_ref = 0.5 * (v_div_pk if v_div_pk is not None else top)
    lattice = AeroelasticSystem(case, speed_m_s=float(v_ref), alpha_rad=0.0)
    v_div = divergence_speed_m_s(lattice)
    return WingEstimate(
        None if pk is None else pk.flutter_speed_m_s,
        None if pk is None else pk.flutter_frequency_rad_s,
        v_div_pk,
        v_div,
        time.perf_counter() - t0,
    )


def speed_limit(spec, divergence_m_s: float | None) -> float | None:
    """The highest speed the chain flies [m/s]: ``speeds.max_divergence_ratio`` x the
    divergence speed (rounded down to 0.1 m/s), or None (no divergence).

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> from aeroservo.workflows.envelope import speed_limit
    >>> speed_limit(parse_spec({}), 39.81), speed_limit(parse_spec({}), None)
    (37.8, None)
    """
    if divergence_m_s is None:
        return None
    return math.floor(10.0 * spec.speeds.max_divergence_ratio * divergence_m_s) / 10.0


def cut_speeds(speeds, limit_m_s: float | None, what: str, field: str):
    """The speeds at or below ``limit_m_s`` and the sentence saying what was cut (or None).

    Parameters
    ----------
    speeds : sequence of float
        Requested speeds [m/s].
    limit_m_s : float or None
        The envelope's limit [m/s] (None: no cut).
    what, field : str
        What the speeds are and the spec field that asked for them (for the sentence).

    Returns
    -------
    kept : list of float
    sentence : str or None

    Examples
    --------
    >>> from aeroservo.workflows.envelope import cut_speeds
    >>> cut_speeds([100.0, 125.0, 150.0], 130.0, "verification speeds",
    ...            "verification_flutter_ratios")
    ([100.0, 125.0], 'verification speeds: 150.0 m/s dropped, above the divergence-bounded
    limit 130.0 m/s (verification_flutter_ratios)')
    """
    speeds = [float(v) for v in speeds]
    if limit_m_s is None:
        return speeds, None
    kept = [v for v in speeds if v <= limit_m_s + 1e-9]
    dropped = [v for v in speeds if v > limit_m_s + 1e-9]
    if not dropped:
        return kept, None
    listed = ", ".join(f"{v:.1f}" for v in dropped)
    return kept, (
        f"{what}: {listed} m/s dropped, above the divergence-bounded limit {limit_m_s:.1f} m/s "
        f"({field})"
    )


def check_feasible(case, spec, estimate: WingEstimate, *, flutter_m_s=None) -> None:
    """The checks that cost seconds, before any stage that costs minutes: the aileron is
    there, the explicit speeds and the lowest design speed lie below the divergence-bounded
    limit (the latter from ``flutter_m_s``, else from the p-k flutter estimate with 10 % of
    room for the UVLM's).

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
    estimate : WingEstimate
    flutter_m_s : float, optional
        The open-loop flutter speed when known [m/s].

    Raises
    ------
    CaseError
        Naming the stage, the speeds and the case or spec field to change.

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.design.spec import parse_spec
    >>> from aeroservo.workflows.envelope import WingEstimate, check_feasible
    >>> est = WingEstimate(32.5, 22.4, 37.2, 39.8)
    >>> check_feasible(load_case("patil-hale"), parse_spec({"speeds": {"min_m_s": 40.0}}), est)
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: feasibility: the lowest design speed 40.0 m/s (speeds.min_m_s)
    is above the divergence-bounded limit 37.8 m/s (0.95 x divergence 39.8 m/s;
    speeds.max_divergence_ratio): lower it below 37.8 m/s
    """
    aileron = case.aileron
    if not case.surfaces:  # [[control_surfaces]] wings: the lattice checked their spans
        raise CaseError("feasibility: aileron.enabled = false: a design needs the aileron")
    if aileron.enabled and not aileron.span_end_frac > aileron.span_start_frac:
        raise CaseError(
            f"feasibility: aileron.span_start_frac = {aileron.span_start_frac}, span_end_frac "
            f"= {aileron.span_end_frac}: the aileron has no span (need end > start)"
        )
    limit = speed_limit(spec, estimate.divergence_speed_m_s)
    if limit is None:
        return
    where = (
        f"the divergence-bounded limit {limit:.1f} m/s ({spec.speeds.max_divergence_ratio:g} x "
        f"divergence {estimate.divergence_speed_m_s:.1f} m/s; speeds.max_divergence_ratio)"
    )
    if spec.speeds.speeds_m_s and min(spec.speeds.speeds_m_s) > limit:
        raise CaseError(
            f"feasibility: every design speed {sorted(spec.speeds.speeds_m_s)} m/s "
            f"(speeds.speeds_m_s) is above {where}"
        )
    if spec.speeds.speeds_m_s:
        return
    if spec.speeds.min_m_s is not None:
        lowest, field = float(spec.speeds.min_m_s), "speeds.min_m_s"
    elif flutter_m_s is not None:
        lowest = spec.speeds.lowest_m_s(flutter_m_s)
        field = "speeds.min_flutter_ratio"
    elif estimate.pk_flutter_speed_m_s is not None:
        lowest = round(0.9 * spec.speeds.min_flutter_ratio * estimate.pk_flutter_speed_m_s, 1)
        field = "speeds.min_flutter_ratio, from 0.9 x the p-k flutter estimate"
    else:
        return
    if lowest >= limit:
        raise CaseError(
            f"feasibility: the lowest design speed {lowest:.1f} m/s ({field}) is above {where}: "
            f"lower it below {limit:.1f} m/s"
        )


def verification_defaults(record: dict) -> dict:
    """What a verification of a designed controller flies when the user gives nothing: the
    design's verification speeds (relative to the wing's flutter speed, divergence-bounded),
    its trim and its closed-loop flutter speed, read from the controller file's ``design``
    record (:meth:`aeroservo.workflows.design.DesignResult.file_record`).

    Parameters
    ----------
    record : dict
        The ``design`` entry of a controller file (``{}`` for a file without one).

    Returns
    -------
    dict
        Any of ``speeds_m_s`` (list), ``trim_lift_N`` or ``alpha_deg``,
        ``require_decay_m_s``; a key is missing where the record does not say.

    Examples
    --------
    >>> from aeroservo.workflows.envelope import verification_defaults
    >>> record = {"spec": {"trim": {"lift_N": None, "alpha_deg": 0.0}},
    ...           "results": {"verification_speeds_m_s": [205.3, 257.0],
    ...                       "closed_loop_flutter_speed_m_s": 240.0}}
    >>> verification_defaults(record)
    {'speeds_m_s': [205.3, 257.0], 'alpha_deg': 0.0, 'require_decay_m_s': 240.0}
    >>> verification_defaults({})
    {}
    """
    out: dict = {}
    results = record.get("results") or {}
    speeds = results.get("verification_speeds_m_s")
    if speeds:
        out["speeds_m_s"] = [float(v) for v in speeds]
    trim = (record.get("spec") or {}).get("trim") or {}
    if trim.get("lift_N") is not None:
        out["trim_lift_N"] = float(trim["lift_N"])
    elif trim.get("alpha_deg") is not None:
        out["alpha_deg"] = float(trim["alpha_deg"])
    if results.get("closed_loop_flutter_speed_m_s") is not None:
        out["require_decay_m_s"] = float(results["closed_loop_flutter_speed_m_s"])
    return out
