"""Design specifications (TOML), validated with pydantic; presets usable in place of a path.

A spec states the structure, the sensors, the design speeds, the trim, the objective's
scales and the hard requirements (docs/design.md lists every key). Errors are one line
naming the field, the value and what is allowed (:class:`aeroservo.errors.CaseError`).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = ["DesignSpec", "LQGPoint", "list_spec_presets", "load_spec"]

_PRESETS = Path(__file__).parent / "presets"
STRUCTURES = ("velocity", "static-output", "fixed-order", "lqr", "lqg")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Speeds(_Strict):
    #: explicit design speeds [m/s]; or a range as a fraction of the open-loop flutter speed
    speeds_m_s: list[float] | None = None
    min_m_s: float = Field(60.0, gt=0)
    max_flutter_ratio: float = Field(1.6, gt=0)
    count: int = Field(8, ge=1, le=15)
    #: known open-loop flutter speed [m/s] and frequency [rad/s]: skips the flutter sweep
    open_loop_flutter_m_s: float | None = Field(None, gt=0)
    open_loop_flutter_frequency_rad_s: float | None = Field(None, gt=0)
    #: the closed-loop flutter search (full-order models) goes up to this x open-loop flutter
    #: speed; 0 skips it
    closed_loop_max_flutter_ratio: float = Field(2.0, ge=0)

    @model_validator(mode="after")
    def _both(self):
        if (self.open_loop_flutter_m_s is None) != (self.open_loop_flutter_frequency_rad_s is None):
            raise ValueError(
                "give both open_loop_flutter_m_s and open_loop_flutter_frequency_rad_s, or neither"
            )
        return self


class Trim(_Strict):
    lift_N: float | None = 7819.0
    alpha_deg: float | None = None

    @model_validator(mode="after")
    def _one(self):
        if (self.lift_N is None) == (self.alpha_deg is None):
            raise ValueError("give exactly one of lift_N and alpha_deg")
        return self


class Objective(_Strict):
    max_tip_twist_deg: float = Field(1.0, gt=0)
    gust_intensity_m2_s: float = Field(1.0, gt=0)
    decay_rate_1_s: float = Field(0.2, ge=0)
    #: damping ratio every pole of each reduced loop must have (through the damping disk,
    #: aeroservo.design.region); 0: the decay rate alone
    damping_ratio: float = Field(0.0, ge=0, lt=1)
    n_starts: int = Field(10, ge=1, le=100)
    seed: int = 0
    hankel_tol: float = Field(1e-2, gt=0, lt=1)
    #: optional Bryson scale of the root bending moment in the performance output [N m]
    #: (gust load alleviation: the LQG weighs it beside the tip twist)
    max_root_bending_moment_N_m: float | None = Field(None, gt=0)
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

    #: design speed: explicit [m/s], or this ratio x the open-loop flutter speed
    speed_m_s: float | None = Field(None, gt=0)
    flutter_ratio: float | None = Field(None, gt=0)
    #: upper edge of the band this compensator flies [m/s], or as a ratio x flutter speed
    up_to_m_s: float | None = Field(None, gt=0)
    up_to_flutter_ratio: float | None = Field(None, gt=0)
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
    #: sample] on each of noise_modes in the Kalman predictor
    weighted_modes: list[int] | None = None
    modal_energy_J: float | list[float] | None = None
    noise_modes: list[int] | None = None
    modal_noise_energy_J: float | list[float] | None = None
    #: controller-order reduction (aeroservo.design.reduce.reduce_controller): the point's
    #: discrete compensator balanced and truncated, its unstable part kept, to the smallest
    #: order whose bound 2 sum sigma_discarded is at most controller_hankel_tol x sigma_1,
    #: or to controller_order states; unset: the full compensator (the reduced plant's order)
    controller_hankel_tol: float | None = Field(None, gt=0, lt=1)
    controller_order: int | None = Field(None, ge=1)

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
            if (modes is None) != (value is None):
                raise ValueError(f"give {modes_name} and {value_name} together, or neither")
            if modes is None:
                continue
            if not modes or len(set(modes)) != len(modes) or min(modes) < 1:
                raise ValueError(f"{modes_name} = {modes}: distinct mode numbers >= 1")
            values = value if isinstance(value, list) else [value]
            if len(values) not in (1, len(modes)):
                raise ValueError(
                    f"{value_name} = {value}: one value, or one per mode ({len(modes)})"
                )
            ok = all(math.isfinite(v) and (v > 0 if positive else v >= 0) for v in values)
            if not ok:
                bound = "> 0" if positive else ">= 0"
                raise ValueError(f"{value_name} = {value}: each must be finite and {bound}")
        return self

    def modal_modes(self) -> list[int]:
        """The modes of the point's modal weighting, ascending (empty: none)."""
        return sorted(set(self.weighted_modes or []) | set(self.noise_modes or []))

    @model_validator(mode="after")
    def _one_speed(self):
        if (self.speed_m_s is None) == (self.flutter_ratio is None):
            raise ValueError("give exactly one of speed_m_s and flutter_ratio")
        if self.up_to_m_s is not None and self.up_to_flutter_ratio is not None:
            raise ValueError("give up_to_m_s or up_to_flutter_ratio, not both")
        return self

    def design_speed(self, flutter_m_s: float) -> float:
        """The point's design speed [m/s] (ratios rounded to 0.1 m/s)."""
        if self.speed_m_s is not None:
            return float(self.speed_m_s)
        return round(self.flutter_ratio * flutter_m_s, 1)

    def band_edge(self, flutter_m_s: float) -> float | None:
        """Upper edge of the point's band [m/s], or None."""
        if self.up_to_m_s is not None:
            return float(self.up_to_m_s)
        if self.up_to_flutter_ratio is not None:
            return round(self.up_to_flutter_ratio * flutter_m_s, 1)
        return None


class Requirements(_Strict):
    flutter_branch_min_damping_ratio: float = 0.03
    min_damping_ratio: float = 0.015
    gain_margin_db: float = 6.0
    phase_margin_deg: float = 45.0
    #: closed-loop flutter speed (full-order models) / open-loop flutter speed
    closed_loop_flutter_ratio: float = Field(1.5, ge=0)


class DesignSpec(_Strict):
    name: str = "design"
    structure: Literal["velocity", "static-output", "fixed-order", "lqr", "lqg"] = "velocity"
    order: int = Field(0, ge=0, le=4)
    sensors: list[str] = list(signals.VELOCITY_SENSORS)
    gain_bounds: list[float] = [0.2, 0.5]
    schedule: Literal["none", "linear", "quadratic"] = "none"
    speeds: Speeds = Speeds()
    trim: Trim = Trim()
    objective: Objective = Objective()
    requirements: Requirements = Requirements()
    verification_speeds_m_s: list[float] = [100.0, 125.0, 150.0]
    #: LQG: sensor noise rms per sensor (sensor units) and the design speed: explicit [m/s],
    #: or this ratio x the open-loop flutter speed (added to the design speeds, so the LQG's
    #: own point is certified too; default: the design speed nearest 0.8 x the flutter speed)
    sensor_noise_rms: list[float] | None = None
    lqg_speed_m_s: float | None = Field(None, gt=0)
    lqg_flutter_ratio: float | None = Field(None, gt=0)
    #: LQG loop-transfer recovery at the actuator input: fictitious command noise [rad]
    lqg_input_noise_rms: float = Field(0.0, ge=0)
    control_weight: float = Field(1.0, gt=0)
    #: a speed-banded LQG: one compensator per point, each flying its band of speeds
    lqg_points: list[LQGPoint] | None = None

    @model_validator(mode="after")
    def _consistent(self):
        allowed = (*signals.SENSOR_SIGNALS, signals.ROOT_BENDING_MOMENT)
        for s in self.sensors:
            if s not in allowed:
                raise ValueError(f"sensor {s!r} is not one of {list(allowed)}")
        if self.structure in ("velocity", "static-output", "fixed-order") and len(
            self.gain_bounds
        ) != len(self.sensors):
            raise ValueError("gain_bounds needs one bound per sensor")
        if self.structure == "velocity" and tuple(self.sensors) != signals.VELOCITY_SENSORS:
            raise ValueError(f"structure 'velocity' feeds back {list(signals.VELOCITY_SENSORS)}")
        if self.structure == "lqg" and (
            self.sensor_noise_rms is None or len(self.sensor_noise_rms) != len(self.sensors)
        ):
            raise ValueError("structure 'lqg' needs sensor_noise_rms, one value per sensor")
        if self.lqg_speed_m_s is not None and self.lqg_flutter_ratio is not None:
            raise ValueError("give lqg_speed_m_s or lqg_flutter_ratio, not both")
        if self.lqg_points is not None:
            if self.structure != "lqg":
                raise ValueError("lqg_points needs structure = 'lqg'")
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
        if self.structure == "fixed-order" and self.order == 0:
            raise ValueError("structure 'fixed-order' needs order 1..4")
        return self


def list_spec_presets() -> list[str]:
    return sorted(p.stem for p in _PRESETS.glob("*.toml"))


def _describe(error: ValidationError) -> str:
    e = error.errors()[0]
    field = ".".join(str(x) for x in e["loc"]) or "spec"
    value = e.get("input")
    short = repr(value) if not isinstance(value, dict) else "{...}"
    return f"{field} = {short[:60]}: {e['msg']}"


def load_spec(spec: str | Path) -> DesignSpec:
    """A spec from a preset name (``velocity-multipoint``, ...) or a TOML path."""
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
    try:
        return DesignSpec(**data)
    except ValidationError as exc:
        raise CaseError(f"spec {path.name}: {_describe(exc)}") from None
