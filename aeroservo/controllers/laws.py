"""Output-feedback laws for the aileron and the actuator between command and surface.

The thesis's law (eq. 5.1) feeds back the bending velocity and the twist rate at one span
station (0.95 L by default):

    beta(t) = G1 * vdot(t, 0.95 L) + G2 * phidot(t, 0.95 L)

with beta positive trailing-edge down. The thesis does not state the units of G1 and G2.
We carry the gains in SI (G1 in rad/(m/s), G2 in rad/(rad/s) = s) and offer the thesis's
non-dimensional convention (rates made dimensionless with the bound-panel chord L_c and the
freestream speed V_c, thesis section 2.6.2), in which

    beta = G1* (vdot / V_c) + G2* (phidot L_c / V_c)      [rad]

so that G1 = G1*/V_c and G2 = G2* L_c / V_c in SI (see docs/control.md).

Beside it: :class:`StaticOutputFeedback` (any gain row on any sensor set, optionally
scheduled linearly in speed) and :class:`StateSpaceController` (a dynamic compensator in
continuous time, discretised with Tustin at the march's step, or discrete with its own
sample time). All follow the protocol of :class:`aeroservo.controllers.base.Controller`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aeroservo import signals
from aeroservo.config.checks import finite_number
from aeroservo.controllers.base import Controller, check_sensors, finite_matrix, tustin
from aeroservo.errors import CaseError

__all__ = [
    "GAIN_CONVENTIONS",
    "OnSurface",
    "SensorReadings",
    "StateSpaceController",
    "StaticOutputFeedback",
    "VelocityFeedback",
]

#: Gain conventions accepted by :meth:`VelocityFeedback.from_convention`.
GAIN_CONVENTIONS = ("si", "thesis", "thesis-deg")


@dataclass(frozen=True)
class SensorReadings:
    """What the sensors at one span station read at one instant.

    Attributes are in body axes (z up, twist nose-up positive): ``bending_velocity_m_s``
    [m/s], ``twist_rate_rad_s`` [rad/s], ``bending_acceleration_m_s2`` [m/s^2],
    ``twist_acceleration_rad_s2`` [rad/s^2], ``bending_m`` [m], ``twist_rad`` [rad] at
    ``station_m`` [m], at time ``t_s`` [s].
    """

    t_s: float
    station_m: float
    bending_m: float
    twist_rad: float
    bending_velocity_m_s: float
    twist_rate_rad_s: float
    bending_acceleration_m_s2: float = 0.0
    twist_acceleration_rad_s2: float = 0.0


@dataclass(frozen=True)
class VelocityFeedback(Controller):
    """Thesis eq. 5.1, ``beta = g1 vdot + g2 phidot``, switched on at ``on_time_s``.

    Parameters
    ----------
    g1_rad_per_m_s : float
        Gain on the bending velocity [rad/(m/s)]; negative for a trailing-edge surface.
    g2_s : float
        Gain on the twist rate [rad/(rad/s) = s]; positive for a trailing-edge surface.
    on_time_s : float
        Time at which the loop is closed [s]; the command is zero before.
    """

    g1_rad_per_m_s: float
    g2_s: float
    on_time_s: float = 0.0

    kind = "velocity"

    def __post_init__(self):
        for name in ("g1_rad_per_m_s", "g2_s", "on_time_s"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise CaseError(f"control.{name} = {value!r}: must be a finite number")

    @classmethod
    def from_convention(
        cls,
        g1: float,
        g2: float,
        convention: str,
        *,
        speed_m_s: float,
        panel_chord_m: float,
        on_time_s: float = 0.0,
    ) -> VelocityFeedback:
        """Build the law from gains given in ``convention``.

        ``"si"``: g1 in rad/(m/s), g2 in s. ``"thesis"``: non-dimensional gains of thesis
        eq. 5.1 with rates scaled by the freestream speed and the bound-panel chord, beta in
        radians. ``"thesis-deg"``: the same with beta in degrees.
        """
        if convention not in GAIN_CONVENTIONS:
            raise CaseError(
                f"gain convention {convention!r} is not known; choose from {list(GAIN_CONVENTIONS)}"
            )
        if not (speed_m_s > 0 and panel_chord_m > 0):
            raise CaseError(
                f"speed_m_s = {speed_m_s!r}, panel_chord_m = {panel_chord_m!r}: both must be > 0"
            )
        if convention == "si":
            return cls(g1, g2, on_time_s)
        scale = 1.0 if convention == "thesis" else math.pi / 180.0
        return cls(scale * g1 / speed_m_s, scale * g2 * panel_chord_m / speed_m_s, on_time_s)

    def command_rad(self, sensors: SensorReadings) -> float:
        """Aileron command [rad] for the sensor readings."""
        if sensors.t_s < self.on_time_s:
            return 0.0
        return (
            self.g1_rad_per_m_s * sensors.bending_velocity_m_s
            + self.g2_s * sensors.twist_rate_rad_s
        )

    @property
    def sensors(self) -> tuple[str, ...]:
        return signals.VELOCITY_SENSORS

    def realisation(self):
        empty = np.zeros((0, 0))
        return (
            empty,
            np.zeros((0, 2)),
            np.zeros((1, 0)),
            np.array([[self.g1_rad_per_m_s, self.g2_s]]),
        )

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "sensors": list(self.sensors),
            "output": signals.AILERON_COMMAND,
            "gains": [[self.g1_rad_per_m_s, self.g2_s]],
            "on_time_s": self.on_time_s,
        }

    def describe(self) -> dict:
        return {
            "kind": self.kind,
            "law": "thesis eq. 5.1, beta = g1 vdot + g2 phidot",
            "g1_rad_per_m_s": self.g1_rad_per_m_s,
            "g2_s": self.g2_s,
            "sensors": list(self.sensors),
            "on_time_s": self.on_time_s,
        }


@dataclass(frozen=True, eq=False)
class StaticOutputFeedback(Controller):
    """``u = K y``: one gain row on any set of sensors, optionally scheduled in speed.

    Parameters
    ----------
    sensors : sequence of str
        Signal names (:mod:`aeroservo.signals`), SI.
    gains : array_like, shape (1, n_sensors) or (n_sensors,)
        Gains [rad per sensor unit] (positive feedback: ``u = +K y``).
    on_time_s : float
        Time the loop closes [s].
    schedule_speeds_m_s : array_like, shape (n_points,), optional
        Speeds of a gain schedule [m/s], strictly increasing; with it the law flown at a
        speed (:meth:`at_speed`) has gains linear in speed between the points, held constant
        beyond the first and the last.
    schedule_gains : array_like, shape (n_points, n_sensors), optional
        Gain rows at those speeds.
    """

    sensors: tuple[str, ...]
    gains: np.ndarray
    on_time_s: float = 0.0
    schedule_speeds_m_s: np.ndarray | None = None
    schedule_gains: np.ndarray | None = None

    kind = "static"

    def __post_init__(self):
        names = check_sensors(self.sensors)
        object.__setattr__(self, "sensors", names)
        m = len(names)
        object.__setattr__(self, "gains", finite_matrix(self.gains, "gains", (1, m)))
        object.__setattr__(self, "on_time_s", finite_number(self.on_time_s, "on_time_s"))
        if (self.schedule_speeds_m_s is None) != (self.schedule_gains is None):
            raise CaseError("gain_schedule needs both speeds_m_s and gains")
        if self.schedule_speeds_m_s is not None:
            speeds = np.array(self.schedule_speeds_m_s, dtype=float).ravel()
            if speeds.size < 1 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
                raise CaseError(
                    f"gain_schedule.speeds_m_s = {speeds.tolist()}: must be finite speeds > 0"
                )
            if np.any(np.diff(speeds) <= 0):
                raise CaseError(
                    f"gain_schedule.speeds_m_s = {speeds.tolist()}: must increase strictly"
                )
            speeds.setflags(write=False)
            table = finite_matrix(self.schedule_gains, "gain_schedule.gains", (speeds.size, m))
            object.__setattr__(self, "schedule_speeds_m_s", speeds)
            object.__setattr__(self, "schedule_gains", table)

    @property
    def scheduled(self) -> bool:
        return self.schedule_speeds_m_s is not None

    def at_speed(self, speed_m_s: float) -> StaticOutputFeedback:
        """The unscheduled law at ``speed_m_s`` [m/s] (gains linear in speed)."""
        if not self.scheduled:
            return self
        speed = finite_number(speed_m_s, "speed_m_s")
        row = [
            np.interp(speed, self.schedule_speeds_m_s, self.schedule_gains[:, j])
            for j in range(len(self.sensors))
        ]
        return StaticOutputFeedback(self.sensors, [row], self.on_time_s)

    def for_march(self, *, speed_m_s: float, dt_s: float) -> StaticOutputFeedback:
        return self.at_speed(speed_m_s)

    def realisation(self):
        if self.scheduled:
            raise CaseError(
                "a gain-scheduled controller is flown at one speed: call at_speed(speed_m_s) "
                "or for_march(speed_m_s=..., dt_s=...) first"
            )
        m = len(self.sensors)
        return np.zeros((0, 0)), np.zeros((0, m)), np.zeros((1, 0)), self.gains

    def to_dict(self) -> dict:
        out = {
            "kind": self.kind,
            "sensors": list(self.sensors),
            "output": signals.AILERON_COMMAND,
            "gains": self.gains.tolist(),
            "on_time_s": self.on_time_s,
        }
        if self.scheduled:
            out["gain_schedule"] = {
                "speeds_m_s": self.schedule_speeds_m_s.tolist(),
                "gains": self.schedule_gains.tolist(),
            }
        return out

    def describe(self) -> dict:
        out = self.to_dict()
        out.pop("output")
        return out


@dataclass(frozen=True, eq=False)
class StateSpaceController(Controller):
    """A dynamic compensator ``x' = A x + B y, u = C x + D y`` (a command, or one per surface).

    Parameters
    ----------
    A, B, C, D : array_like
        Shapes (n, n), (n, m), (p, n), (p, m); ``m = len(sensors)``, ``p`` 1 or
        ``len(outputs)``; SI (``u`` in rad).
    sensors : sequence of str
        Signal names the inputs are.
    dt_s : float
        0: continuous time (discretised with Tustin at the march's step of each speed);
        > 0: discrete with this sample time [s], which must equal the march's step.
    states : sequence of str, optional
        Names of the controller states.
    on_time_s : float
        Time the loop closes [s].
    outputs : sequence of str, optional
        The commands of a law driving several surfaces, one per surface in the case's order
        (``<surface>_command_rad``); the march then flies the command vector. None: the one
        command ``aileron_command_rad``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    sensors: tuple[str, ...]
    dt_s: float = 0.0
    states: tuple[str, ...] | None = None
    on_time_s: float = 0.0
    outputs: tuple[str, ...] | None = None

    kind = "statespace"

    def __post_init__(self):
        names = check_sensors(self.sensors)
        object.__setattr__(self, "sensors", names)
        m = len(names)
        A = np.array(self.A, dtype=float) if np.size(self.A) else np.zeros((0, 0))
        n = A.shape[0] if A.ndim == 2 else -1
        if A.ndim != 2 or A.shape[1] != n:
            raise CaseError(f"statespace.A has shape {A.shape}; must be square (n, n)")
        object.__setattr__(self, "A", finite_matrix(A, "statespace.A", (n, n)))
        object.__setattr__(self, "B", finite_matrix(self.B, "statespace.B", (n, m)))
        p = 1 if self.outputs is None else len(self.outputs)
        if self.outputs is not None:
            outputs = tuple(str(name) for name in self.outputs)
            if (
                not outputs
                or len(set(outputs)) != p
                or not all(name.endswith("_command_rad") for name in outputs)
            ):
                raise CaseError(
                    f"statespace outputs = {list(outputs)!r}: allowed: distinct "
                    "'<surface>_command_rad' names, one per surface"
                )
            object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "C", finite_matrix(self.C, "statespace.C", (p, n)))
        object.__setattr__(self, "D", finite_matrix(self.D, "statespace.D", (p, m)))
        dt = finite_number(self.dt_s, "statespace.dt_s")
        if dt < 0:
            raise CaseError(f"statespace.dt_s = {dt!r}: must be 0 (continuous) or > 0 [s]")
        object.__setattr__(self, "dt_s", dt)
        states = tuple(f"x{i}" for i in range(n)) if self.states is None else tuple(self.states)
        if len(states) != n:
            raise CaseError(f"statespace.states has {len(states)} names; A has {n} states")
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "on_time_s", finite_number(self.on_time_s, "on_time_s"))

    @property
    def continuous(self) -> bool:
        return self.dt_s == 0.0

    @property
    def sample_time_s(self) -> float | None:
        return None if self.continuous else self.dt_s

    def discretise(self, dt_s: float) -> StateSpaceController:
        """Tustin (bilinear, no prewarping) at ``dt_s`` [s] (see :func:`~.base.tustin`)."""
        if not self.continuous:
            self.check_sample_time(dt_s)
            return self
        dt = finite_number(dt_s, "dt_s")
        if dt <= 0:
            raise CaseError(f"dt_s = {dt!r}: a sample time must be > 0 [s]")
        Ad, Bd, Cd, Dd = tustin(self.A, self.B, self.C, self.D, dt)
        return StateSpaceController(
            Ad,
            Bd,
            Cd,
            Dd,
            self.sensors,
            dt,
            self.states,
            on_time_s=self.on_time_s,
            outputs=self.outputs,
        )

    def for_march(self, *, speed_m_s: float, dt_s: float) -> StateSpaceController:
        if not self.continuous:
            self.check_sample_time(dt_s, speed_m_s)
            return self
        return self.discretise(dt_s)

    def realisation(self):
        if self.continuous:
            raise CaseError(
                "a continuous-time controller is flown discretised: call "
                "for_march(speed_m_s=..., dt_s=...) or discretise(dt_s) first"
            )
        return self.A, self.B, self.C, self.D

    def linear_model(self, dt_s: float):
        """Discrete model at ``dt_s`` (Tustin of a continuous controller), see the base."""
        return Controller.linear_model(self.discretise(dt_s), dt_s)

    def to_dict(self) -> dict:
        out = {
            "kind": self.kind,
            "sensors": list(self.sensors),
            "output": signals.AILERON_COMMAND,
        }
        if self.outputs is not None:  # several surfaces: the commands, in surface order
            out = {"kind": self.kind, "sensors": list(self.sensors), "outputs": list(self.outputs)}
        return {
            **out,
            "statespace": {
                "A": self.A.tolist(),
                "B": self.B.tolist(),
                "C": self.C.tolist(),
                "D": self.D.tolist(),
                "dt_s": self.dt_s,
                "states": list(self.states),
            },
            "on_time_s": self.on_time_s,
        }

    def describe(self) -> dict:
        out = self.to_dict()
        out.pop("output", None)
        return out


#: Controller classes by the file's ``kind``.
CONTROLLER_KINDS = {
    "velocity": VelocityFeedback,
    "static": StaticOutputFeedback,
    "statespace": StateSpaceController,
}


@dataclass(frozen=True, eq=False)
class OnSurface(Controller):
    """A one-command law flown on a wing with several surfaces: its command drives
    ``surface``, every other surface held at zero (``outputs``: one command per surface).

    The loop of a law designed on one selected surface of a ``[[control_surfaces]]`` wing
    (``LinearModel.for_surface``: the others' columns dropped, their deflections zero),
    closed on the wing's full model (:func:`aeroservo.controllers.close_loop`, which closes
    every surface input): the same loop, with each held surface's own states.

    Parameters
    ----------
    law : Controller
        A law with one command.
    surface : str
        The surface it drives.
    surfaces : tuple of str
        The wing's surfaces, in the model's order.

    Examples
    --------
    >>> law = OnSurface(VelocityFeedback(-0.02, 0.3), "aileron", ("flap", "aileron"))
    >>> law.outputs
    ('flap_command_rad', 'aileron_command_rad')
    >>> law.realisation()[3].tolist()
    [[0.0, 0.0], [-0.02, 0.3]]
    """

    law: Controller
    surface: str
    surfaces: tuple[str, ...]

    kind = "on-surface"

    def __post_init__(self):
        object.__setattr__(self, "surfaces", tuple(str(s) for s in self.surfaces))
        if self.surface not in self.surfaces:
            raise CaseError(
                f"surface = {self.surface!r}: allowed one of the surfaces {list(self.surfaces)}"
            )

    @property
    def sensors(self) -> tuple[str, ...]:
        return tuple(self.law.sensors)

    @property
    def on_time_s(self) -> float:
        return float(self.law.on_time_s)

    @property
    def outputs(self) -> tuple[str, ...]:
        return tuple(f"{name}_command_rad" for name in self.surfaces)

    @property
    def sample_time_s(self) -> float | None:
        return self.law.sample_time_s

    def for_march(self, *, speed_m_s: float, dt_s: float) -> OnSurface:
        return OnSurface(
            self.law.for_march(speed_m_s=speed_m_s, dt_s=dt_s), self.surface, self.surfaces
        )

    def realisation(self):
        A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in self.law.realisation())
        n, m, k = A.shape[0] if A.size else 0, len(self.sensors), self.surfaces.index(self.surface)
        Cs, Ds = np.zeros((len(self.surfaces), n)), np.zeros((len(self.surfaces), m))
        Cs[k], Ds[k] = C.reshape(1, n), D.reshape(1, m)
        return A.reshape(n, n), B.reshape(n, m), Cs, Ds

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "surface": self.surface,
            "surfaces": list(self.surfaces),
            "law": self.law.to_dict(),
        }
