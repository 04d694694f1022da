"""Design specifications (TOML), validated with pydantic; presets usable in place of a path.

A spec states the structure, the sensors, the design speeds, the trim, the objective's
scales and the hard requirements (docs/design.md lists every key). Errors are one line
naming the field, the value and what is allowed (:class:`aeroservo.errors.CaseError`).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    model_serializer,
    model_validator,
)

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "DEFAULT_ALPHA_DEG",
    "STRUCTURES",
    "AnyDesignSpec",
    "DesignSpec",
    "FixedOrderSpec",
    "FixedStructureSpec",
    "GustLoadSpec",
    "LQGPoint",
    "LQGSpec",
    "StaticOutputSpec",
    "Speeds",
    "SynthesisObjective",
    "Trim",
    "VelocitySpec",
    "list_spec_presets",
    "load_spec",
    "parse_spec",
    "surface_selection",
]

_PRESETS = Path(__file__).parent / "presets"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Speeds(_Strict):
    """``[speeds]``: the design speeds, relative to the wing's own open-loop flutter speed
    (explicit speeds [m/s] override), and the open-loop point when it is known."""

    #: explicit design speeds [m/s]; or count speeds over a range relative to the flutter speed
    speeds_m_s: list[float] | None = None
    #: lowest design speed as a ratio x the open-loop flutter speed; 0.739 keeps the thesis
    #: wing's 60 m/s (60 / 81.2 m/s), where its 101 rad/s mode is hardest to damp
    min_flutter_ratio: float = Field(0.739, gt=0)
    #: or the lowest design speed given explicitly [m/s] (replaces min_flutter_ratio)
    min_m_s: float | None = Field(None, gt=0)
    max_flutter_ratio: float = Field(1.6, gt=0)
    count: int = Field(8, ge=1, le=15)
    #: known open-loop flutter speed [m/s] and frequency [rad/s]: skips the flutter sweep
    open_loop_flutter_m_s: float | None = Field(None, gt=0)
    open_loop_flutter_frequency_rad_s: float | None = Field(None, gt=0)
    #: the closed-loop flutter search (full-order models) goes up to this x open-loop flutter
    #: speed; 0 skips it
    closed_loop_max_flutter_ratio: float = Field(2.0, ge=0)
    #: every design, verification and closed-loop search speed stays at or below this x the
    #: wing's static divergence speed (the trim of issue 21 item 3 holds to 0.95 x); a cut is
    #: reported
    max_divergence_ratio: float = Field(0.95, gt=0, le=1)

    @model_validator(mode="after")
    def _both(self):
        if (self.open_loop_flutter_m_s is None) != (self.open_loop_flutter_frequency_rad_s is None):
            raise ValueError(
                "give both open_loop_flutter_m_s and open_loop_flutter_frequency_rad_s, or neither"
            )
        return self

    def lowest_m_s(self, flutter_m_s: float) -> float:
        """The lowest design speed of the range [m/s]: ``min_m_s``, else ``min_flutter_ratio``
        x ``flutter_m_s`` rounded to 0.1 m/s.

        Examples
        --------
        >>> from aeroservo.design.spec import Speeds
        >>> Speeds().lowest_m_s(81.2), Speeds(min_m_s=50.0).lowest_m_s(81.2)
        (60.0, 50.0)
        """
        if self.min_m_s is not None:
            return float(self.min_m_s)
        return round(self.min_flutter_ratio * flutter_m_s, 1)


#: The lift the design chain trims to when neither the spec nor the case gives one: none, a
#: fixed root angle of this many degrees (the undeformed, unloaded wing: the condition of the
#: classical linear flutter benchmarks, e.g. Goland's, and the one angle every wing has).
DEFAULT_ALPHA_DEG = 0.0


class Trim(_Strict):
    """The design's trim: a constant lift [N] (the root angle found at each speed) or a
    fixed root angle [deg], at most one; neither: the case's (:meth:`for_case`)."""

    lift_N: float | None = Field(None, gt=0)
    alpha_deg: float | None = None

    @model_validator(mode="after")
    def _one(self):
        if self.lift_N is not None and self.alpha_deg is not None:
            raise ValueError("give exactly one of lift_N and alpha_deg (or neither: the case's)")
        return self

    def for_case(self, case) -> Trim:
        """The trim the chain flies on ``case``: the spec's, else the case's lift requirement
        (``flight.trim_lift_N``), else the fixed angle :data:`DEFAULT_ALPHA_DEG`.

        Examples
        --------
        >>> from aeroservo.config import load_case
        >>> from aeroservo.design.spec import Trim
        >>> Trim().for_case(load_case("luton1991")).lift_N   # its case file's lift
        7819.0
        >>> Trim().for_case(load_case("goland")).alpha_deg   # none in the case: 0 deg
        0.0
        >>> Trim(alpha_deg=2.0).for_case(load_case("luton1991")).alpha_deg
        2.0
        """
        if self.lift_N is not None or self.alpha_deg is not None:
            return self
        lift = getattr(case.flight, "trim_lift_N", None)
        if lift is not None:
            return Trim(lift_N=float(lift))
        return Trim(alpha_deg=DEFAULT_ALPHA_DEG)

    def describe(self) -> str:
        """The trim in words (for notes and reports).

        Examples
        --------
        >>> from aeroservo.design.spec import Trim
        >>> Trim(lift_N=7819.0).describe(), Trim(alpha_deg=0.0).describe()
        ('constant lift 7819 N', 'fixed root angle 0 deg')
        """
        if self.lift_N is not None:
            return f"constant lift {self.lift_N:g} N"
        if self.alpha_deg is not None:
            return f"fixed root angle {self.alpha_deg:g} deg"
        return "the case's trim"

    def first_guess_rad(self) -> float:
        """The root angle the design's first trim starts from when nothing better is known
        [rad]: 2 deg at a constant lift, else the fixed angle (the workflow starts a lift
        trim from the rigid wing's angle, :func:`aeroservo.coupled.trim.trim_guess_rad`).

        Examples
        --------
        >>> from aeroservo.design.spec import Trim
        >>> round(Trim(lift_N=None, alpha_deg=3.0).first_guess_rad(), 6)
        0.05236
        """
        return math.radians(2.0 if self.alpha_deg is None else self.alpha_deg)

    def trim_kwargs(self, alpha_guess_rad: float) -> dict:
        """The trim keywords of ``linearize`` / ``flutter_sweep``: the lift and the guess
        ``alpha_guess_rad`` [rad], or the fixed angle (the guess unused).

        Examples
        --------
        >>> from aeroservo.design.spec import Trim
        >>> Trim(lift_N=7819.0).trim_kwargs(0.03)
        {'trim_lift_N': 7819.0, 'alpha_rad': 0.03}
        >>> Trim().trim_kwargs(0.03)
        Traceback (most recent call last):
        ...
        aeroservo.errors.CaseError: trim: neither lift_N nor alpha_deg; resolve it with
        Trim.for_case(case) first
        """
        if self.lift_N is not None:
            return {"trim_lift_N": self.lift_N, "alpha_rad": alpha_guess_rad}
        if self.alpha_deg is None:
            raise CaseError(
                "trim: neither lift_N nor alpha_deg; resolve it with Trim.for_case(case) first"
            )
        return {"alpha_rad": math.radians(self.alpha_deg)}


class Objective(_Strict):
    """``[objective]`` of every structure: the Bryson scales, the gust, the pole region and
    the plant reduction's tolerance (an LQG spec's; the fixed structures add
    :class:`SynthesisObjective`'s keys)."""

    max_tip_twist_deg: float = Field(1.0, gt=0)
    gust_intensity_m2_s: float = Field(1.0, gt=0)
    decay_rate_1_s: float = Field(0.2, ge=0)
    #: damping ratio every pole of each reduced loop must have (through the damping disk,
    #: aeroservo.design.region); 0: the decay rate alone
    damping_ratio: float = Field(0.0, ge=0, lt=1)
    hankel_tol: float = Field(1e-2, gt=0, lt=1)
    #: optional Bryson scale of the root bending moment in the performance output [N m]
    #: (gust load alleviation: the LQG weighs it beside the tip twist)
    max_root_bending_moment_N_m: float | None = Field(None, gt=0)
    #: the decay rate relative to the wing: this fraction x the open-loop flutter frequency
    #: [rad/s] (aeroservo.workflows.design.resolve_relative_synthesis; a damping ratio of the
    #: flutter branch); give decay_rate_1_s or this, not both
    decay_rate_flutter_ratio: float | None = Field(None, gt=0, lt=1)

    @model_validator(mode="after")
    def _one_decay_rate(self):
        if self.decay_rate_flutter_ratio is not None and "decay_rate_1_s" in self.model_fields_set:
            raise ValueError("give decay_rate_1_s or decay_rate_flutter_ratio, not both")
        return self


class SynthesisObjective(Objective):
    """``[objective]`` of a fixed structure: :class:`Objective`'s keys and the
    multi-start synthesis's (starts, seed, margin allowances)."""

    n_starts: int = Field(10, ge=1, le=100)
    seed: int = 0
    #: fixed-structure synthesis: the margins each reduced loop must have are the
    #: requirements plus these allowances for the reduction's error (the best start meeting
    #: them is kept, else a margin stage; docs/design.md) [dB], [deg]
    gain_margin_allowance_db: float = Field(0.5, ge=0)
    phase_margin_allowance_deg: float = Field(1.0, ge=0)


class LQGPoint(_Strict):
    """One LQG design point of a speed-banded LQG (``[[lqg_points]]``).

    The point's compensator flies the band of speeds from the previous point's edge up to
    this point's ``up_to_m_s`` / ``up_to_flutter_ratio`` (the last point: no edge). Unset
    weights fall back to the spec's (``[objective]``, ``lqg_input_noise_rms``,
    ``control_weight``).
    """

    #: design speed: explicit [m/s], or this ratio x the open-loop flutter speed, or "auto":
    #: the design speed of the point's band whose open-loop model is nearest, in the nu-gap,
    #: to the band's other models (aeroservo.workflows.lqg_points.auto_design_points)
    speed_m_s: float | None = Field(None, gt=0)
    flutter_ratio: Annotated[float, Field(gt=0)] | Literal["auto"] | None = None
    #: upper edge of the band this compensator flies [m/s], or as a ratio x flutter speed,
    #: or "auto": the open-loop flutter speed, where the flutter branch's damping crosses
    #: zero (the same as 1.0; aeroservo.workflows.lqg_points.auto_design_points)
    up_to_m_s: float | None = Field(None, gt=0)
    up_to_flutter_ratio: Annotated[float, Field(gt=0)] | Literal["auto"] | None = None
    input_noise_rms: float | None = Field(None, ge=0)
    control_weight: float | None = Field(None, gt=0)
    max_tip_twist_deg: float | None = Field(None, gt=0)
    max_root_bending_moment_N_m: float | None = Field(None, gt=0)
    #: Dryden gust filter of this scale length [m] in the design plant (None: white gust)
    gust_length_m: float | None = Field(None, gt=0)
    gust_rms_m_s: float = Field(1.0, gt=0)
    hankel_tol: float | None = Field(None, gt=0, lt=1)
    #: pole region of the point's regulator and estimator (aeroservo.design.region): every
    #: pole of its reduced loop decays at this rate [1/s] with this damping ratio or more;
    #: unset: the spec's [objective] values (a damping ratio of 0 designs without a region)
    decay_rate_1_s: float | None = Field(None, ge=0)
    damping_ratio: float | None = Field(None, ge=0, lt=1)
    #: modal weighting of this point's LQG (aeroservo.design.plant.ModalWeighting; modes by
    #: in-vacuo number, 1 = the lowest frequency): the kinetic energy of each of
    #: weighted_modes in the regulator's cost with the Bryson scale modal_energy_J [J] (one
    #: value, or one per mode), and fictitious modal noise of modal_noise_energy_J [J per
    #: sample] on each of noise_modes in the Kalman predictor. "auto" (the default): chosen
    #: from the open-loop models at the design speeds of the point's band and scaled to the
    #: wing (aeroservo.workflows.lqg_points, module notes); [] (or None): no modes
    weighted_modes: list[int] | Literal["auto"] | None = "auto"
    modal_energy_J: float | list[float] | Literal["auto"] | None = "auto"
    noise_modes: list[int] | Literal["auto"] | None = "auto"
    modal_noise_energy_J: float | list[float] | Literal["auto"] | None = "auto"
    #: controller-order reduction (aeroservo.design.reduce.reduce_controller): the point's
    #: discrete compensator balanced and truncated, its unstable part kept, to the smallest
    #: order whose bound 2 sum sigma_discarded is at most controller_hankel_tol x sigma_1,
    #: or to controller_order states; unset: the full compensator (the reduced plant's order)
    controller_hankel_tol: float | None = Field(None, gt=0, lt=1)
    controller_order: int | None = Field(None, ge=1)
    #: the wing-relative forms (aeroservo.workflows.lqg_points.resolve_wing_relative; give
    #: one of each pair): modal_energy_J and modal_noise_energy_J as fractions of the wing's
    #: energy scale (the flutter mode's kinetic energy at the tip-twist Bryson amplitude),
    #: max_root_bending_moment_N_m as a fraction of the trimmed static root bending moment
    #: at the point's design speed
    modal_energy_ratio: float | None = Field(None, gt=0)
    modal_noise_energy_ratio: float | None = Field(None, ge=0)
    root_bending_moment_ratio: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _relative(self):
        for absolute, ratio, modes in (
            ("modal_energy_J", "modal_energy_ratio", "weighted_modes"),
            ("modal_noise_energy_J", "modal_noise_energy_ratio", "noise_modes"),
            ("max_root_bending_moment_N_m", "root_bending_moment_ratio", None),
        ):
            if getattr(self, ratio) is None:
                continue
            if getattr(self, absolute) not in (None, "auto"):
                raise ValueError(f"give {absolute} or {ratio}, not both")
            if modes is not None and not getattr(self, modes):
                raise ValueError(
                    f"{ratio} = {getattr(self, ratio)}: {modes} names no mode to give it to"
                )
        return self

    @model_validator(mode="after")
    def _controller_reduction(self):
        if self.controller_hankel_tol is not None and self.controller_order is not None:
            raise ValueError("give controller_hankel_tol or controller_order, not both")
        return self

    @model_validator(mode="after")
    def _modal(self):
        for modes_name, value_name, positive in (
            ("weighted_modes", "modal_energy_J", True),
            ("noise_modes", "modal_noise_energy_J", False),
        ):
            modes, value = getattr(self, modes_name), getattr(self, value_name)
            if not modes and value not in (None, "auto"):
                raise ValueError(
                    f"{value_name} = {value}: {modes_name} names no mode to give it to"
                )
            if modes and value is None:
                raise ValueError(f"{value_name} = None: give a value or 'auto' with {modes_name}")
            if modes and modes != "auto" and (len(set(modes)) != len(modes) or min(modes) < 1):
                raise ValueError(f"{modes_name} = {modes}: distinct mode numbers >= 1")
            if value in (None, "auto"):
                continue
            values = value if isinstance(value, list) else [value]
            n_modes = 1 if modes == "auto" else len(modes)
            if len(values) not in (1, n_modes):
                each = (
                    "one value (the modes are 'auto')"
                    if modes == "auto"
                    else (f"one value, or one per mode ({n_modes})")
                )
                raise ValueError(f"{value_name} = {value}: {each}")
            ok = all(math.isfinite(v) and (v > 0 if positive else v >= 0) for v in values)
            if not ok:
                bound = "> 0" if positive else ">= 0"
                raise ValueError(f"{value_name} = {value}: each must be finite and {bound}")
        return self

    def is_auto(self, name: str) -> bool:
        """Whether the modal field ``name`` is chosen from the open-loop model ("auto").

        Examples
        --------
        >>> from aeroservo.design.spec import LQGPoint
        >>> point = LQGPoint(speed_m_s=80.0, weighted_modes=[4], modal_energy_J="auto")
        >>> point.is_auto("weighted_modes"), point.is_auto("modal_energy_J")
        (False, True)
        """
        return getattr(self, name) == "auto"

    def modal_modes(self) -> list[int]:
        """The explicitly listed modes of the point's modal weighting, ascending (empty:
        none; "auto" lists are chosen later, from the open-loop model).

        Examples
        --------
        >>> from aeroservo.design.spec import LQGPoint
        >>> LQGPoint(speed_m_s=80.0, weighted_modes=[5, 4], modal_energy_J=1.0,
        ...          noise_modes=[2, 4], modal_noise_energy_J=0.01).modal_modes()
        [2, 4, 5]
        >>> LQGPoint(speed_m_s=80.0, noise_modes=[]).modal_modes()   # weighted_modes "auto"
        []
        """
        listed = [m for m in (self.weighted_modes, self.noise_modes) if isinstance(m, list)]
        return sorted(set().union(*listed))

    @model_validator(mode="after")
    def _one_speed(self):
        if (self.speed_m_s is None) == (self.flutter_ratio is None):
            raise ValueError("give exactly one of speed_m_s and flutter_ratio")
        if self.up_to_m_s is not None and self.up_to_flutter_ratio is not None:
            raise ValueError("give up_to_m_s or up_to_flutter_ratio, not both")
        return self

    @property
    def auto_speed(self) -> bool:
        """Whether the design speed is chosen from the open-loop models (``flutter_ratio =
        "auto"``; :func:`aeroservo.workflows.lqg_points.auto_design_points`).

        Examples
        --------
        >>> from aeroservo.design.spec import LQGPoint
        >>> LQGPoint(flutter_ratio="auto").auto_speed, LQGPoint(flutter_ratio=0.8).auto_speed
        (True, False)
        """
        return self.flutter_ratio == "auto"

    def design_speed(self, flutter_m_s: float) -> float:
        """The point's design speed [m/s] (ratios rounded to 0.1 m/s).

        Examples
        --------
        >>> from aeroservo.design.spec import LQGPoint
        >>> LQGPoint(flutter_ratio=1.28).design_speed(92.37)
        118.2
        """
        if self.speed_m_s is not None:
            return float(self.speed_m_s)
        if self.auto_speed:
            raise CaseError(
                "lqg_points: flutter_ratio = 'auto' has no speed until the open-loop models "
                "choose it (aeroservo.workflows.lqg_points.auto_design_points)"
            )
        return round(self.flutter_ratio * flutter_m_s, 1)

    def band_edge(self, flutter_m_s: float) -> float | None:
        """Upper edge of the point's band [m/s], or None.

        Examples
        --------
        >>> from aeroservo.design.spec import LQGPoint
        >>> LQGPoint(flutter_ratio=0.8, up_to_flutter_ratio=1.0).band_edge(92.37)
        92.4
        >>> LQGPoint(flutter_ratio=1.28).band_edge(92.37) is None
        True
        >>> LQGPoint(flutter_ratio="auto", up_to_flutter_ratio="auto").band_edge(92.37)
        92.4
        """
        if self.up_to_m_s is not None:
            return float(self.up_to_m_s)
        if self.up_to_flutter_ratio == "auto":
            return round(flutter_m_s, 1)
        if self.up_to_flutter_ratio is not None:
            return round(self.up_to_flutter_ratio * flutter_m_s, 1)
        return None


class Requirements(_Strict):
    """``[requirements]``: what the certificate of every design point (and of every point of
    the envelope, ``aeroservo verify --envelope``) must meet; each unmet one is a named
    failure.

    Examples
    --------
    >>> from aeroservo.design.spec import Requirements
    >>> r = Requirements()
    >>> r.disk_margin_db, r.delay_margin_steps, r.sensitivity_peak_db
    (None, 1.0, 6.0)
    >>> Requirements(delay_margin_steps=-1.0)
    Traceback (most recent call last):
    ...
    pydantic_core._pydantic_core.ValidationError: 1 validation error for Requirements
    ...
    """

    #: damping ratio of the closed-loop flutter branch (the mode that flutters open loop)
    flutter_branch_min_damping_ratio: float = 0.03
    #: damping ratio of every closed-loop aeroelastic mode
    min_damping_ratio: float = 0.015
    #: loop-at-a-time gain margin, at the actuator and at each sensor [dB]
    gain_margin_db: float = Field(6.0, ge=0)
    #: loop-at-a-time phase margin, at the actuator and at each sensor [deg]
    phase_margin_deg: float = Field(45.0, ge=0, le=180)
    #: multiloop disk margin at the sensors: the gain margin [dB] of the balanced disk that
    #: every sensor channel may move through at once, independently (mu with diagonal complex
    #: perturbations: aeroservo.lti.multiloop; 6 dB is the disk alpha = 2/3, with +-36.9 deg
    #: of simultaneous phase). None (the default): computed and reported, not required -- the
    #: demo's laws, designed without it, reach 3.3 dB (velocity) and 0.9 dB (LQG, its upper
    #: band) on the 8 x 2 lattice (docs/verification.md, "Margins")
    disk_margin_db: float | None = Field(None, ge=0)
    #: delay margin at the actuator, in controller steps (one step of extra loop delay)
    delay_margin_steps: float = Field(1.0, ge=0)
    #: largest peak of the sensitivity |S| = |1/(1 + L)| at the actuator [dB]
    sensitivity_peak_db: float = Field(6.0, gt=0)
    #: closed-loop flutter speed (full-order models) / open-loop flutter speed
    closed_loop_flutter_ratio: float = Field(1.5, ge=0)


#: Five gust gradients spanning CS 25.341(a)'s 9 to 107 m, evenly in log H [m] (the same as
#: aeroservo.verify.ladder.CS25_GRADIENTS_M, which the design layer may not import).
GUST_GRADIENTS_M = (9.0, 16.7, 31.0, 57.6, 107.0)


class GustLoadSpec(_Strict):
    """``[gust_loads]``: gust-load alleviation as a design objective with constraints
    (aeroservo.design.gla; docs/design.md, "Gust-load alleviation").

    The objective is the RMS root bending moment in von Karman turbulence (CS 25.341(b))
    relative to the open loop's, at the design models of the gust band (speeds up to
    ``up_to_flutter_ratio`` x the open-loop flutter speed); the constraints bound the tip
    twist's RMS rise and each surface's deflection and rate at the design intensities, and
    ask the reductions of the RMS and of the peak root bending moment in the CS 25.341(a)
    1-cos gusts (the peak one checked on the linear loops, not in the NLP: a peak is not
    smooth in the gains).

    Examples
    --------
    >>> from aeroservo.design.spec import GustLoadSpec, parse_spec
    >>> spec = parse_spec({"gust_loads": {"turbulence_scale_m": 500.0}})
    >>> spec.gust_loads.turbulence_scale_m, spec.gust_loads.rms_rbm_reduction
    (500.0, 0.25)
    >>> GustLoadSpec(gradients_m=[5.0])
    Traceback (most recent call last):
    ...
    pydantic_core._pydantic_core.ValidationError: 1 validation error for GustLoadSpec
    ...
    """

    #: von Karman scale length L [m] (CS 25.341(b)(2): 762 m, 2500 ft)
    turbulence_scale_m: float = Field(762.0, gt=0)
    #: design turbulence intensity U_sigma [m/s TAS] (CS 25.341(b)(3): 27.43 m/s at sea
    #: level, the flight profile factor 1): a surface's design deflection and rate are
    #: U_sigma x their RMS per unit RMS gust (the A_bar of CS 25.341(b))
    turbulence_intensity_m_s: float = Field(27.43, gt=0)
    #: reference gust velocity U_ref of the 1-cos gusts, U_ds = U_ref (H / 107 m)^(1/6)
    #: [m/s TAS, the flight profile factor included] (CS 25.341(a)(5): 17.07 m/s EAS at sea
    #: level)
    reference_gust_velocity_m_s: float = Field(17.07, gt=0)
    #: 1-cos gust gradients H [m], 9 to 107 m
    gradients_m: list[float] = list(GUST_GRADIENTS_M)
    #: weight of the RMS root bending moment ratio (closed / open loop, squared) in the
    #: synthesis objective, beside its H2 term; 0: constraints only
    rms_rbm_weight: float = Field(1.0, ge=0)
    #: required reduction of the RMS root bending moment in turbulence, 1 - closed / open
    rms_rbm_reduction: float = Field(0.25, ge=0, lt=1)
    #: required reduction of the peak root bending moment at the worst 1-cos gradient
    peak_rbm_reduction: float = Field(0.15, ge=0, lt=1)
    #: allowed rise of the RMS tip twist in turbulence, closed / open loop - 1
    tip_twist_rms_rise: float = Field(0.10, ge=0)
    #: each surface's deflection and rate (turbulence at surface_gust_fraction x U_sigma,
    #: 1-cos at surface_gust_fraction x U_ds) at most this fraction of its limits
    surface_limit_fraction: float = Field(1.0, gt=0, le=1)
    #: the gust intensity the surface-limit checks and constraints are judged at, as a
    #: fraction of the design intensities U_sigma and U_ds (1: the CS 25.341 limit-load
    #: gusts themselves; a wing whose linear range ends below them states the fraction its
    #: verification flies, docs/design.md "Which intensity the surface limits use"); the
    #: saturation at the full design intensity is reported beside the rows
    surface_gust_fraction: float = Field(1.0, gt=0, le=1)
    #: the gust band: design models at speeds up to this x the open-loop flutter speed
    up_to_flutter_ratio: float = Field(1.0, gt=0)

    @model_validator(mode="after")
    def _gradients(self):
        h = self.gradients_m
        if not h or not all(math.isfinite(x) and 9.0 <= x <= 107.0 for x in h):
            raise ValueError(f"gradients_m = {h}: one or more CS 25.341(a) gradients, 9 to 107 m")
        return self


def _check_sensors(sensors) -> None:
    allowed = (*signals.SENSOR_SIGNALS, signals.ROOT_BENDING_MOMENT)
    for s in sensors:
        if s not in allowed:
            raise ValueError(f"sensor {s!r} is not one of {list(allowed)}")


def _check_control_surface(chosen) -> None:
    if isinstance(chosen, list) and (
        not chosen or len(set(chosen)) != len(chosen) or "all" in chosen
    ):
        raise ValueError(
            f"control_surface = {chosen!r}: allowed one name, a list of distinct surface "
            "names, or 'all'"
        )


def surface_selection(chosen, names) -> tuple[str, ...] | None:
    """The surfaces a spec's ``control_surface`` commands on a wing with surfaces ``names``.

    Parameters
    ----------
    chosen : str, list of str or None
        The spec's ``control_surface``.
    names : sequence of str
        The case's surface names, in the case's order.

    Returns
    -------
    tuple of str or None
        None for the single-input design (``chosen`` None, one name, or a list or ``"all"``
        that resolves to one surface); else the commanded surfaces in the case's order
        (``"all"``: every surface).

    Examples
    --------
    >>> from aeroservo.design.spec import surface_selection
    >>> surface_selection("all", ["flap", "aileron"])
    ('flap', 'aileron')
    >>> surface_selection(["aileron", "flap"], ["flap", "aileron"])
    ('flap', 'aileron')
    >>> surface_selection("aileron", ["flap", "aileron"]) is None
    True
    >>> surface_selection("all", ["aileron"]) is None   # one surface: the single-input path
    True
    """
    names = [str(n) for n in names]
    if chosen is None or (isinstance(chosen, str) and chosen != "all"):
        return None
    wanted = names if chosen == "all" else list(chosen)
    unknown = [n for n in wanted if n not in names]
    if unknown:
        raise CaseError(f"control_surface = {chosen!r}: {unknown} not surfaces; allowed: {names}")
    picked = tuple(n for n in names if n in wanted)
    return picked if len(picked) > 1 else None  # one surface: the single-input design


class DesignSpec(_Strict):
    """What every design spec states, whatever its structure (the common base).

    A spec is one of the per-structure models :class:`VelocitySpec`,
    :class:`StaticOutputSpec`, :class:`FixedOrderSpec`, :class:`LQGSpec` (the union
    :data:`AnyDesignSpec`, told apart by ``structure``); :func:`parse_spec` and
    :func:`load_spec` return the right one, and each accepts only its structure's keys.
    ``isinstance(spec, DesignSpec)`` holds for all of them.

    Examples
    --------
    >>> from aeroservo.design.spec import DesignSpec, LQGSpec, parse_spec
    >>> spec = parse_spec({"structure": "lqg", "sensors": ["twist_rate_rad_s"],
    ...                    "sensor_noise_rms": [0.01]})
    >>> isinstance(spec, LQGSpec), isinstance(spec, DesignSpec)
    (True, True)
    >>> DesignSpec()
    Traceback (most recent call last):
    ...
    pydantic_core._pydantic_core.ValidationError: 1 validation error for DesignSpec
    ...
    """

    name: str = "design"
    sensors: list[str] = list(signals.VELOCITY_SENSORS)
    speeds: Speeds = Speeds()
    trim: Trim = Trim()
    objective: Objective = Objective()
    requirements: Requirements = Requirements()
    # --- several control surfaces (SURF22, MIMO22) ---
    #: the surfaces the law drives on a wing with several (names in the case's
    #: [[control_surfaces]]): one name (the single-input design, that surface's column named
    #: aileron_deflection_rad), a list of names (one command per surface, in the case's
    #: order), or "all"; None: the wing's only surface
    control_surface: str | list[str] | None = None
    #: verification speeds as ratios x the open-loop flutter speed (1.23, 1.54, 1.85: issue
    #: 8's 100, 125, 150 m/s on the thesis wing's 81.2 m/s), or explicit speeds [m/s]
    verification_flutter_ratios: list[float] = [1.23, 1.54, 1.85]
    verification_speeds_m_s: list[float] | None = None
    #: gust-load alleviation's objective and constraints (GLA22; aeroservo.design.gla);
    #: None: no gust-load terms
    gust_loads: GustLoadSpec | None = None

    @model_validator(mode="after")
    def _sensors_known(self):
        if type(self) is DesignSpec:
            raise ValueError(
                "DesignSpec is the common base: build a VelocitySpec, StaticOutputSpec, "
                "FixedOrderSpec or LQGSpec (or parse_spec / load_spec)"
            )
        _check_sensors(self.sensors)
        _check_control_surface(self.control_surface)
        ratios = self.verification_flutter_ratios
        if not ratios or min(ratios) <= 0:
            raise ValueError(f"verification_flutter_ratios = {ratios}: one or more ratios > 0")
        speeds = self.verification_speeds_m_s
        if speeds is not None and (not speeds or min(speeds) <= 0):
            raise ValueError(f"verification_speeds_m_s = {speeds}: one or more speeds > 0 [m/s]")
        return self

    def verification_speeds(self, flutter_m_s: float) -> list[float]:
        """The verification speeds [m/s]: ``verification_speeds_m_s``, else the ratios x
        ``flutter_m_s`` rounded to 0.1 m/s.

        Examples
        --------
        >>> from aeroservo.design.spec import parse_spec
        >>> parse_spec({}).verification_speeds(81.2)
        [99.9, 125.0, 150.2]
        >>> parse_spec({"verification_speeds_m_s": [90.0]}).verification_speeds(81.2)
        [90.0]
        """
        if self.verification_speeds_m_s is not None:
            return [float(v) for v in self.verification_speeds_m_s]
        return [round(r * flutter_m_s, 1) for r in self.verification_flutter_ratios]

    @model_serializer(mode="wrap")
    def _without_unset_gust_loads(self, handler):
        # a spec without [gust_loads] dumps as before the field existed: the work folder's
        # key (aeroservo.workflows.store) and the design records stay the same
        data = handler(self)
        if isinstance(data, dict) and self.gust_loads is None:
            data.pop("gust_loads", None)
        return data


class FixedStructureSpec(DesignSpec):
    """A law of fixed structure, optimised over every design speed at once (the base of
    :class:`StaticOutputSpec`, :class:`VelocitySpec` and :class:`FixedOrderSpec`).

    Examples
    --------
    >>> from aeroservo.design.spec import FixedStructureSpec, parse_spec
    >>> isinstance(parse_spec({"structure": "fixed-order", "order": 1}), FixedStructureSpec)
    True
    """

    objective: SynthesisObjective = SynthesisObjective()
    #: |K_j| <= gain_bounds[j], one per sensor, SI (aileron rad per sensor unit)
    gain_bounds: list[float] = [0.2, 0.5]
    #: or the bounds relative to the wing: fractions of each sensor's natural gain, the
    #: aileron's deflection limit over the sensor's natural scale
    #: (aeroservo.workflows.lqg_points.natural_gains); give gain_bounds or this, not both
    gain_bound_ratios: list[float] | None = None

    @model_validator(mode="after")
    def _one_bound_per_sensor(self):
        if self.gain_bound_ratios is not None:
            ratios = self.gain_bound_ratios
            if "gain_bounds" in self.model_fields_set:
                raise ValueError("give gain_bounds or gain_bound_ratios, not both")
            if len(ratios) != len(self.sensors) or not all(
                math.isfinite(r) and r > 0 for r in ratios
            ):
                raise ValueError(f"gain_bound_ratios = {ratios}: one finite ratio > 0 per sensor")
            return self
        if len(self.gain_bounds) != len(self.sensors):
            raise ValueError("gain_bounds needs one bound per sensor")
        return self


class StaticOutputSpec(FixedStructureSpec):
    """A static gain row on any sensor set, optionally scheduled in speed.

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> spec = parse_spec({"structure": "static-output", "sensors": ["twist_rate_rad_s"],
    ...                    "gain_bounds": [0.5], "schedule": "linear"})
    >>> type(spec).__name__, spec.schedule
    ('StaticOutputSpec', 'linear')
    """

    structure: Literal["static-output"] = "static-output"
    schedule: Literal["none", "linear", "quadratic"] = "none"


class VelocitySpec(StaticOutputSpec):
    """The thesis's two gains on (bending velocity, twist rate) at 0.95 L (eq. 5.1).

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> parse_spec({}).sensors   # no structure key: the velocity structure
    ['bending_velocity_m_s', 'twist_rate_rad_s']
    """

    structure: Literal["velocity"] = "velocity"

    @model_validator(mode="after")
    def _velocity_sensors(self):
        if tuple(self.sensors) != signals.VELOCITY_SENSORS:
            raise ValueError(f"structure 'velocity' feeds back {list(signals.VELOCITY_SENSORS)}")
        return self


class FixedOrderSpec(FixedStructureSpec):
    """A continuous compensator of ``order`` 1..4 states, Tustin-mapped at every speed.

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> parse_spec({"structure": "fixed-order", "order": 2}).order
    2
    """

    structure: Literal["fixed-order"] = "fixed-order"
    order: int = Field(0, ge=0, le=4)

    @model_validator(mode="after")
    def _has_order(self):
        if self.order == 0:
            raise ValueError("structure 'fixed-order' needs order 1..4")
        return self


class LQGSpec(DesignSpec):
    """An LQG compensator per design point on its reduced plant, flown in continuous time.

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> spec = parse_spec({"structure": "lqg", "sensors": ["twist_rate_rad_s"],
    ...                    "sensor_noise_rms": [0.01],
    ...                    "lqg_points": [{"flutter_ratio": 0.8, "up_to_flutter_ratio": 1.0},
    ...                                   {"flutter_ratio": 1.28}]})
    >>> [p.design_speed(100.0) for p in spec.design_points()]
    [80.0, 128.0]
    """

    structure: Literal["lqg"] = "lqg"
    #: sensor noise rms per sensor (sensor units) and the design speed: explicit [m/s],
    #: or this ratio x the open-loop flutter speed (added to the design speeds, so the LQG's
    #: own point is certified too; default: the design speed nearest 0.8 x the flutter speed)
    sensor_noise_rms: list[float] | None = None
    #: or the sensor noise as fractions of each sensor's natural scale
    #: (aeroservo.workflows.lqg_points.sensor_scales); give one of the two
    sensor_noise_ratio: list[float] | None = None
    lqg_speed_m_s: float | None = Field(None, gt=0)
    lqg_flutter_ratio: float | None = Field(None, gt=0)
    #: LQG loop-transfer recovery at the actuator input: fictitious command noise [rad]
    lqg_input_noise_rms: float = Field(0.0, ge=0)
    control_weight: float = Field(1.0, gt=0)
    #: a speed-banded LQG: one compensator per point, each flying its band of speeds
    lqg_points: list[LQGPoint] | None = None

    @model_validator(mode="after")
    def _consistent(self):
        given = [n for n in ("sensor_noise_rms", "sensor_noise_ratio") if getattr(self, n)]
        noise = getattr(self, given[0]) if len(given) == 1 else None
        if noise is None or len(noise) != len(self.sensors):
            raise ValueError(
                "structure 'lqg' needs sensor_noise_rms or sensor_noise_ratio (one of the "
                "two), one value per sensor"
            )
        if self.lqg_speed_m_s is not None and self.lqg_flutter_ratio is not None:
            raise ValueError("give lqg_speed_m_s or lqg_flutter_ratio, not both")
        if self.lqg_points is None:
            return self
        if not self.lqg_points:
            raise ValueError("lqg_points is empty: give at least one point")
        if self.lqg_speed_m_s is not None or self.lqg_flutter_ratio is not None:
            raise ValueError("give lqg_points or lqg_speed_m_s / lqg_flutter_ratio, not both")
        for i, point in enumerate(self.lqg_points):
            last = i == len(self.lqg_points) - 1
            has_edge = point.up_to_m_s is not None or point.up_to_flutter_ratio is not None
            if has_edge == last:
                raise ValueError(
                    f"lqg_points[{i}]: every point but the last needs up_to_m_s or "
                    "up_to_flutter_ratio (its band's upper edge); the last has none"
                )
        return self

    def design_points(self) -> list:
        """The LQG design points (:class:`LQGPoint`), lowest band first.

        A single-point spec (``lqg_speed_m_s`` / ``lqg_flutter_ratio``) as one point, and
        ``[None]`` for the default point (the design speed nearest 0.8 x the open-loop
        flutter speed).

        Examples
        --------
        >>> from aeroservo.design.spec import parse_spec
        >>> spec = parse_spec({"structure": "lqg", "sensors": ["twist_rate_rad_s"],
        ...                    "sensor_noise_rms": [0.01], "lqg_speed_m_s": 120.0})
        >>> [p.speed_m_s for p in spec.design_points()]
        [120.0]
        >>> parse_spec({"structure": "lqg", "sensors": ["twist_rate_rad_s"],
        ...             "sensor_noise_rms": [0.01]}).design_points()
        [None]
        """
        if self.lqg_points:
            return list(self.lqg_points)
        if self.lqg_speed_m_s is not None:
            return [LQGPoint(speed_m_s=self.lqg_speed_m_s)]
        if self.lqg_flutter_ratio is not None:
            return [LQGPoint(flutter_ratio=self.lqg_flutter_ratio)]
        return [None]


#: A design spec: one of the per-structure models, told apart by its ``structure`` key.
AnyDesignSpec = Annotated[
    VelocitySpec | StaticOutputSpec | FixedOrderSpec | LQGSpec,
    Field(discriminator="structure"),
]
_ADAPTER = TypeAdapter(AnyDesignSpec)
#: The structures a spec can have (its ``structure`` key).
STRUCTURES = ("velocity", "static-output", "fixed-order", "lqg")
#: Refused with a reason: a full-state law cannot be flown from sensors.
_NOT_A_SPEC = {
    "lqr": "a full-state law cannot be flown from sensors; it is the benchmark "
    "aeroservo.design.lqr_design (use 'lqg' for a sensor-based design)",
}


def list_spec_presets() -> list[str]:
    """The names of the built-in spec presets (``load_spec`` takes them in place of a path).

    Examples
    --------
    >>> from aeroservo.design.spec import list_spec_presets
    >>> list_spec_presets()
    ['gla-two-surface', 'lqg-accelerometers', 'static-two-sensor', 'velocity-multipoint']
    """
    return sorted(p.stem for p in _PRESETS.glob("*.toml"))


def _describe(error: ValidationError) -> str:
    e = error.errors()[0]
    loc = list(e["loc"])
    if loc and loc[0] in STRUCTURES:
        loc = loc[1:]  # the union's tag: the structure is the spec's, not a field
    field = ".".join(str(x) for x in loc) or "spec"
    value = e.get("input")
    short = repr(value) if not isinstance(value, dict) else "{...}"
    return f"{field} = {short[:60]}: {e['msg']}"


def parse_spec(data: Mapping, source: str = "spec") -> DesignSpec:
    """The per-structure spec model of a mapping (a TOML table's contents).

    Parameters
    ----------
    data : mapping
        The spec's keys; without ``structure`` the ``velocity`` structure.
    source : str
        What to call the spec in an error (a file name).

    Returns
    -------
    VelocitySpec, StaticOutputSpec, FixedOrderSpec or LQGSpec

    Raises
    ------
    CaseError
        One line naming the field, the value and what is allowed.

    Examples
    --------
    >>> from aeroservo.design.spec import parse_spec
    >>> type(parse_spec({"structure": "fixed-order", "order": 1})).__name__
    'FixedOrderSpec'
    >>> parse_spec({"structure": "lqr"})
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: spec: structure = 'lqr': a full-state law cannot be flown ...
    >>> parse_spec({"structure": "lqg", "gain_bounds": [1.0, 1.0], "sensor_noise_rms": [1, 1]})
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: spec: gain_bounds = [1.0, 1.0]: Extra inputs are not permitted
    """
    data = {"structure": "velocity", **data}
    reason = _NOT_A_SPEC.get(data["structure"])
    if reason is not None:
        raise CaseError(f"{source}: structure = {data['structure']!r}: {reason}")
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as exc:
        raise CaseError(f"{source}: {_describe(exc)}") from None


def load_spec(spec: str | Path) -> DesignSpec:
    """A spec from a preset name (``velocity-multipoint``, ...) or a TOML path.

    Parameters
    ----------
    spec : str or path-like
        A name of :func:`list_spec_presets` or the path of a TOML file.

    Returns
    -------
    VelocitySpec, StaticOutputSpec, FixedOrderSpec or LQGSpec
        The model of the spec's ``structure`` (:func:`parse_spec`).

    Examples
    --------
    >>> from aeroservo.design.spec import load_spec
    >>> spec = load_spec("velocity-multipoint")
    >>> type(spec).__name__, spec.schedule, spec.speeds.count
    ('VelocitySpec', 'linear', 8)
    """
    text = str(spec)
    path = _PRESETS / f"{text}.toml"
    if not path.is_file():
        path = Path(text)
        if not path.is_file():
            raise CaseError(
                f"spec = {text!r}: neither a preset ({list_spec_presets()}) nor an existing file"
            )
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"spec {str(path)!r}: invalid TOML ({exc})") from None
    return parse_spec(data, source=f"spec {path.name}")
