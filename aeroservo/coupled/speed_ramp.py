"""A free-stream speed that varies in time: the march's speed ramp.

The march of :mod:`aeroservo.coupled.march` flies one speed unless its settings carry a
:class:`SpeedRamp`: the speed then holds ``start_speed_m_s`` until ``start_s``, changes at
``rate_m_s2`` to ``end_speed_m_s`` and holds that. Each step is solved with the vortex lattice
at that step's speed (:meth:`aeroservo.aero.uvlm.UVLM.at_flight`: the free stream, the
loads' dynamic pressure and the wake's convection, so a shed row is ``V(t) dt`` long) and,
when the ramp carries an angle schedule, at that speed's angle of attack (a level-flight
ramp: the trim angle falls as the dynamic pressure rises).

The controller is re-evaluated at ``V(t)`` (:class:`RampedLaw`): the law flown at a step is
``controller.for_march(speed_m_s=V(t), dt_s=dt)``, the same interpolation and band switch as
a march at that fixed speed. Within a band the compensator's state carries on (a scheduled
law's gains move under it); when ``V`` crosses a band edge between two steps, the incoming
band's compensator starts from its initial (zero) state -- the band switch of
:class:`aeroservo.controllers.SpeedBands` has no bumpless transfer, and the transient it
causes is what the ramp measures.

A gust frozen in the air is met at the distance flown, ``int V dt``, not at ``V_0 t``
(:class:`RampGust`).

With ``rate_m_s2 = 0`` the speed is ``start_speed_m_s`` throughout and the march is the
fixed-speed march, bit for bit (the models at that speed are the system's own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aeroservo.controllers import Controller, SpeedBands
from aeroservo.errors import CaseError

__all__ = ["RampGust", "RampedLaw", "SpeedRamp"]


def _speed(name: str, value) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise CaseError(f"speed_ramp.{name} = {value!r}: must be a finite speed > 0 [m/s]")
    return v


@dataclass(frozen=True)
class SpeedRamp:
    """The free-stream speed of a march as a function of time (see the module notes).

    Parameters
    ----------
    start_speed_m_s : float
        Speed before ``start_s`` (the system's own speed) [m/s].
    end_speed_m_s : float
        Speed the ramp ends at [m/s] (above or below the start).
    rate_m_s2 : float
        Magnitude of the acceleration, >= 0 [m/s^2]; 0: the speed is frozen at the start.
    start_s : float
        Time the ramp begins [s] (>= 0).
    alpha_speeds_m_s, alpha_rad : tuple of float
        An angle-of-attack schedule: the angle at these speeds (strictly increasing) [rad],
        interpolated linearly in ``1 / V^2`` (the trim angle of a rigid wing at fixed lift is
        linear in it), held beyond the ends. Empty: the system's angle throughout.
    """

    start_speed_m_s: float
    end_speed_m_s: float
    rate_m_s2: float
    start_s: float = 0.0
    alpha_speeds_m_s: tuple = ()
    alpha_rad: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "start_speed_m_s", _speed("start_speed_m_s", self.start_speed_m_s))
        object.__setattr__(self, "end_speed_m_s", _speed("end_speed_m_s", self.end_speed_m_s))
        rate, start = float(self.rate_m_s2), float(self.start_s)
        if not (math.isfinite(rate) and rate >= 0):
            raise CaseError(f"speed_ramp.rate_m_s2 = {self.rate_m_s2!r}: must be finite and >= 0")
        if not (math.isfinite(start) and start >= 0):
            raise CaseError(f"speed_ramp.start_s = {self.start_s!r}: must be finite and >= 0 [s]")
        object.__setattr__(self, "rate_m_s2", rate)
        object.__setattr__(self, "start_s", start)
        speeds = tuple(float(v) for v in self.alpha_speeds_m_s)
        alphas = tuple(float(a) for a in self.alpha_rad)
        rising = all(b > a for a, b in zip(speeds, speeds[1:], strict=False))
        if len(speeds) != len(alphas) or not rising:
            raise CaseError(
                f"speed_ramp.alpha_speeds_m_s = {list(speeds)}: one angle per speed, the "
                "speeds strictly increasing"
            )
        if not all(math.isfinite(a) and abs(a) < 0.5 * math.pi for a in alphas):
            raise CaseError(f"speed_ramp.alpha_rad = {list(alphas)}: must be finite, |a| < pi/2")
        object.__setattr__(self, "alpha_speeds_m_s", speeds)
        object.__setattr__(self, "alpha_rad", alphas)

    @property
    def direction(self) -> float:
        """+1 for a rising speed, -1 for a falling one, 0 when frozen."""
        if self.rate_m_s2 == 0.0 or self.end_speed_m_s == self.start_speed_m_s:
            return 0.0
        return 1.0 if self.end_speed_m_s > self.start_speed_m_s else -1.0

    @property
    def end_s(self) -> float:
        """Time the ramp reaches ``end_speed_m_s`` [s] (``start_s`` when frozen)."""
        if self.direction == 0.0:
            return self.start_s
        return self.start_s + abs(self.end_speed_m_s - self.start_speed_m_s) / self.rate_m_s2

    def speed_m_s(self, t_s: float) -> float:
        """Free-stream speed at ``t_s`` [m/s]."""
        if self.direction == 0.0 or t_s <= self.start_s:
            return self.start_speed_m_s
        if t_s >= self.end_s:
            return self.end_speed_m_s
        return self.start_speed_m_s + self.direction * self.rate_m_s2 * (t_s - self.start_s)

    def time_at_speed_s(self, speed_m_s: float) -> float | None:
        """When the ramp passes ``speed_m_s`` [s]; None if it never does (or is frozen)."""
        lo, hi = sorted((self.start_speed_m_s, self.end_speed_m_s))
        if self.direction == 0.0 or not lo <= speed_m_s <= hi:
            return None
        return self.start_s + abs(speed_m_s - self.start_speed_m_s) / self.rate_m_s2

    def excess_distance_m(self, t_s: float) -> float:
        """``int_0^t (V - V_start) dt``: how much farther than at the start speed [m]."""
        if self.direction == 0.0 or t_s <= self.start_s:
            return 0.0
        ramp = min(t_s, self.end_s) - self.start_s
        out = 0.5 * self.direction * self.rate_m_s2 * ramp**2
        if t_s > self.end_s:
            out += (self.end_speed_m_s - self.start_speed_m_s) * (t_s - self.end_s)
        return out

    def alpha_at(self, speed_m_s: float) -> float | None:
        """Angle of attack at ``speed_m_s`` from the schedule [rad]; None without one."""
        if not self.alpha_speeds_m_s:
            return None
        if len(self.alpha_speeds_m_s) == 1:
            return self.alpha_rad[0]
        x = 1.0 / np.asarray(self.alpha_speeds_m_s) ** 2  # decreasing
        return float(np.interp(1.0 / speed_m_s**2, x[::-1], np.asarray(self.alpha_rad)[::-1]))

    def describe(self) -> dict:
        """The ramp as a JSON-serialisable dict (SI)."""
        return {
            "start_speed_m_s": self.start_speed_m_s,
            "end_speed_m_s": self.end_speed_m_s,
            "rate_m_s2": self.rate_m_s2,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "alpha_speeds_m_s": list(self.alpha_speeds_m_s),
            "alpha_rad": list(self.alpha_rad),
        }


@dataclass(frozen=True)
class RampGust:
    """A gust frozen in the air met by a wing whose speed follows a ramp.

    The field ``gust`` (any :class:`aeroservo.aero.gusts.GustField`, built at the ramp's
    start speed) is evaluated at the time the wing would have needed at the start speed to
    fly the same distance: ``t + excess_distance(t) / V_start``.
    """

    gust: object
    ramp: SpeedRamp

    def __post_init__(self):
        speed = getattr(self.gust, "speed_m_s", None)
        if speed is not None and not math.isclose(speed, self.ramp.start_speed_m_s):
            raise CaseError(
                f"gust.speed_m_s = {speed!r}: a ramp's gust is convected at the ramp's start "
                f"speed {self.ramp.start_speed_m_s!r} m/s"
            )

    def vertical_velocity_m_s(self, x_m, t_s: float) -> np.ndarray:
        """Vertical gust velocity at ``x_m`` [m] and ``t_s`` [s] (see the class) [m/s]."""
        extra = self.ramp.excess_distance_m(float(t_s))
        return self.gust.vertical_velocity_m_s(x_m, t_s + extra / self.ramp.start_speed_m_s)

    def describe(self) -> dict:
        out = dict(self.gust.describe()) if hasattr(self.gust, "describe") else {}
        out["speed_ramp"] = 1
        return out


class RampedLaw(Controller):
    """A controller flown at the ramp's speed of each step (see the module notes).

    Parameters
    ----------
    controller : Controller
        The law as designed (scheduled, banded or fixed).
    ramp : SpeedRamp
    dt_s : float
        The march's step [s].
    """

    def __init__(self, controller: Controller, ramp: SpeedRamp, dt_s: float):
        self.controller = controller
        self.ramp = ramp
        self.dt_s = float(dt_s)
        self.kind = controller.kind
        self.sensors = tuple(controller.sensors)
        self.on_time_s = float(getattr(controller, "on_time_s", 0.0))
        self.bound_speed_m_s = math.nan
        self.bound = self.law_at(0.0)
        self.outputs = getattr(self.bound, "outputs", None)

    def band(self, speed_m_s: float) -> int:
        """Index of the band flown at ``speed_m_s`` (0 for a law with no bands)."""
        if isinstance(self.controller, SpeedBands):
            return self.controller.band_index(speed_m_s)
        return 0

    def law_at(self, t_s: float) -> Controller:
        """The law flown at ``t_s``: ``for_march`` at the ramp's speed (the last one kept)."""
        speed = self.ramp.speed_m_s(t_s)
        if speed != self.bound_speed_m_s:
            self.bound = self.controller.for_march(speed_m_s=speed, dt_s=self.dt_s)
            self.bound_speed_m_s = speed
        return self.bound

    def realisation(self):
        return self.law_at(0.0).realisation()

    @property
    def n_states(self) -> int:
        return self.law_at(0.0).n_states

    def initial_state(self) -> np.ndarray:
        return self.law_at(0.0).initial_state()

    def output(self, t_s, sensors, state):
        return self.law_at(t_s).output(t_s, sensors, state)

    def update(self, t_s, sensors, state):
        """Next state; the incoming band's initial state across a band edge."""
        new = self.law_at(t_s).update(t_s, sensors, state)
        t_next = t_s + self.dt_s
        if self.band(self.ramp.speed_m_s(t_next)) != self.band(self.ramp.speed_m_s(t_s)):
            return self.law_at(t_next).initial_state()
        return new

    def to_dict(self) -> dict:
        return self.controller.to_dict()

    def describe(self) -> dict:
        out = dict(self.controller.describe())
        out["speed_ramp"] = self.ramp.describe()
        return out
