"""Dynamic aeroelastic time march (thesis section 4.5, Fig. 4.2) with a controller hook.

Per accepted step i -> i+1:

1. the wake is shed and convected once with the solution at step i (``UVLM.advance``);
2. Hamming's predictor-corrector (``coupled.integrators.Hamming``) evaluates the coupled
   right-hand side at trial states of step i+1, each evaluation solving the vortex lattice on
   the wing deformed to that state with the wake of 1.;
3. the final evaluation at the accepted state gives the recorded loads, and its solution is
   the one the wake is convected with in the next step.

The wake therefore travels through the integrator as a value (``CarriedRhs``), and trial
evaluations never change it. The aileron follows the control law through the actuator; with
an ideal actuator its deflection is an algebraic function of the state and its rate is the
backward difference over the step; with a first- or second-order actuator its states are
integrated with the structure.

The controller (any :class:`aeroservo.controllers.Controller`, bound to the run's speed and
step with ``for_march``) is applied as agreed for the design plant (docs/control.md):
every evaluation of step k reads the sensors at the trial state -- the acceleration and
root-bending-moment sensors read the values of the last accepted step (a one-step delay) --
plus the seeded noise of step k, and commands ``u = C_d x_c,k + D_d y``
(``Controller.output``, pure). The controller state travels in the carried value: step
k+1 uses ``x_c,k+1 = Controller.update(t_k, y_k, x_c,k)`` of the accepted step k, computed
once, so trials, checkpoints and resumed runs see the same states.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import pickle
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from aeroservo import signals
from aeroservo.controllers import (
    Actuator,
    Controller,
    SensorNoise,
    SensorReadings,
    SurfaceActuators,
)
from aeroservo.coupled.integrators import CarriedRhs, Hamming, HammingHistory
from aeroservo.coupled.speed_ramp import RampedLaw, SpeedRamp
from aeroservo.errors import CaseError, DivergenceError, ModelRangeError, SolverError

__all__ = [
    "CHECKPOINT_KIND",
    "HAMMING_OMEGA_DT_LIMIT",
    "Disturbance",
    "MarchResult",
    "MarchSettings",
    "bind_controller",
    "choose_corrector_passes",
    "simulate",
    "surface_actuators",
    "surface_commands",
]

CHECKPOINT_KIND = "aeroservo-march"

#: Stability limit of Hamming's method on an undamped oscillator, omega * dt, for a fixed
#: number of corrector passes: 0.2743 (1 pass) and 0.7826 (2) from the integrator's tests
#: (docs/integrator.md); 1.079 (3) and 1.296 (4) by bisection on y'' = -omega^2 y over 3000
#: steps. The fixed-pass schemes are not monotone in the pass count (5 passes: 1.065, a
#: converged corrector: 1.0865), so the march only chooses among 2, 3 and 4.
HAMMING_OMEGA_DT_LIMIT = {1: 0.2743, 2: 0.7826, 3: 1.079, 4: 1.296}

#: Fraction of the stability limit the highest mode may use when passes are chosen
#: automatically (near the limit the highest mode is barely damped numerically).
_AUTO_MARGIN = 0.95


def choose_corrector_passes(system, requested: int | None) -> int:
    """Corrector passes for a march: ``requested``, or the fewest of 2-4 that are stable.

    Raises CaseError naming the time step when no choice keeps the highest structural mode
    inside Hamming's stability region.
    """
    omega_max = float(np.max(system.model.natural_frequencies_rad_s))
    ratio = omega_max * system.dt_s
    if requested is not None:
        limit = HAMMING_OMEGA_DT_LIMIT.get(requested, 1.0865)
        if ratio < limit:
            return requested
        allowed = f"omega*dt < {limit} with {requested} corrector passes"
    else:
        for passes in (2, 3, 4):
            if ratio < _AUTO_MARGIN * HAMMING_OMEGA_DT_LIMIT[passes]:
                return passes
        allowed = f"omega*dt < {_AUTO_MARGIN * HAMMING_OMEGA_DT_LIMIT[4]:.3f} (4 corrector passes)"
    raise CaseError(
        f"time step {system.dt_s * 1e3:.3f} ms: the structural mode at {omega_max:.1f} rad/s has "
        f"omega*dt = {ratio:.3f}, Hamming needs {allowed}; use discretisation.time_step_rule = "
        f"'auto' (the default: the step then meets this limit), a smaller "
        f"discretisation.time_step_s, or fewer modes (structure.n_bending_modes)"
    )


@dataclass(frozen=True)
class Disturbance:
    """Initial disturbance added to the starting state.

    Attributes
    ----------
    tip_twist_rad : float
        Extra tip twist given through the first torsion mode [rad].
    tip_bending_m : float
        Extra tip deflection given through the first bending mode [m].
    tip_twist_rate_rad_s : float
        Initial tip twist rate through the first torsion mode [rad/s].
    q_offset : tuple of (label, value)
        Offsets of individual generalised coordinates, e.g. (("C2", 1e-3),).
    """

    tip_twist_rad: float = 0.0
    tip_bending_m: float = 0.0
    tip_twist_rate_rad_s: float = 0.0
    q_offset: tuple = ()

    def apply(self, system, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, qdot = q.copy(), qdot.copy()
        nb = system.n_bending
        if self.tip_bending_m:
            q[0] += self.tip_bending_m / system.tip.bending[0, 0]
        if self.tip_twist_rad:
            q[nb] += self.tip_twist_rad / system.tip.torsion[0, 0]
        if self.tip_twist_rate_rad_s:
            qdot[nb] += self.tip_twist_rate_rad_s / system.tip.torsion[0, 0]
        labels = list(system.model.labels)
        for label, value in self.q_offset:
            if label not in labels:
                raise CaseError(f"disturbance coordinate {label!r} is not one of {labels}")
            q[labels.index(label)] += float(value)
        return q, qdot


@dataclass(frozen=True)
class MarchSettings:
    """How to march.

    Attributes
    ----------
    n_steps : int
        Number of steps after the initial state (each one UVLM time step, ``system.dt_s``).
    start : {"static", "rest"}
        ``"static"``: from the static equilibrium, with the wake developed at that shape
        (the wing is held for as many steps as the wake is long, then released with the
        disturbance — thesis 5.3 "started near the static solution"). ``"rest"``: impulsive
        start of the undeformed wing (thesis 2.6.7, Figs. 5.18-5.19).
    disturbance : Disturbance
    controller : Controller or None
        Any law of the controller protocol (``VelocityFeedback``, ``StaticOutputFeedback``,
        ``StateSpaceController``; bound to the run with ``for_march(speed_m_s, dt_s)``).
        An object with only ``command_rad(SensorReadings) -> float`` is flown as a
        memoryless law (prescribed commands in tests).
    actuator : Actuator or SurfaceActuators
        With several control surfaces, a :class:`SurfaceActuators` (one per surface); the
        default ``Actuator()`` then stands for the case's own (``SurfaceActuators.from_case``).
    sensor_noise : SensorNoise or None
        Seeded white noise on the sensors the controller reads (one sample per step).
    corrector_passes : int or None
        Hamming corrector passes per step, fixed. None (default): the fewest of 2, 3 or 4
        that keep the highest structural mode inside the stability region with a 5 % margin
        (see :data:`HAMMING_OMEGA_DT_LIMIT`); the march refuses a step no choice makes stable.
    corrector_tol : float
        Tolerance reported per step (the passes are fixed, so it is informational).
    max_tip_bending_frac : float
        Tip deflection / semi-span beyond which the run stops as outside the model's range.
    max_tip_twist_rad : float
        Tip twist beyond which the run stops [rad].
    checkpoint_every : int or None
    checkpoint_path : str or None
    record_every : int
        Steps between frames sent to a recorder.
    speed_ramp : SpeedRamp or None
        A free-stream speed that varies in time (:mod:`aeroservo.coupled.speed_ramp`): each
        step is solved at ``V(t)`` (and the ramp's angle at that speed) and the controller
        flown at ``V(t)``; its start speed must be the system's. None: the system's speed.
    """

    n_steps: int
    start: str = "static"
    disturbance: Disturbance = field(default_factory=Disturbance)
    controller: Controller | None = None
    actuator: Actuator | SurfaceActuators = field(default_factory=Actuator)
    sensor_noise: SensorNoise | None = None
    corrector_passes: int | None = None
    corrector_tol: float = 1e-6
    max_tip_bending_frac: float = 0.5
    max_tip_twist_rad: float = math.radians(30.0)
    checkpoint_every: int | None = None
    checkpoint_path: str | None = None
    record_every: int = 1
    speed_ramp: SpeedRamp | None = None

    def __post_init__(self):
        if not (isinstance(self.n_steps, int) and self.n_steps >= 1):
            raise CaseError(f"n_steps = {self.n_steps!r}: must be an integer >= 1")
        if self.start not in ("static", "rest"):
            raise CaseError(f"start = {self.start!r}: choose from ['static', 'rest']")
        if self.checkpoint_every is not None and not (
            isinstance(self.checkpoint_every, int) and self.checkpoint_every >= 1
        ):
            raise CaseError(
                f"checkpoint_every = {self.checkpoint_every!r}: must be an integer >= 1"
            )
        if self.checkpoint_every is not None and not self.checkpoint_path:
            raise CaseError("checkpoint_every is set but checkpoint_path is not")


@dataclass(frozen=True)
class AeroStep:
    """What the coupled right-hand side carries between whole steps (a value).

    ``wake`` is the UVLM state the loads at this step were solved with, ``solution`` the
    aerodynamic solution at the accepted state, ``beta_rad`` the aileron deflection at this
    step, ``beta_rate_rad_s`` its rate, ``qddot`` the accelerations and ``rbm_N_m`` the root
    bending moment (for the delayed sensors), ``controller_state`` the controller state of
    this step, ``sensed`` the readings the controller saw and ``command_rad`` its command.
    ``next_wake`` — the wake shed and convected with this solution — and
    ``next_controller_state`` (``law.update`` of this step) are computed once, on first use,
    and reused by every evaluation of the next step.
    """

    wake: object
    solution: object
    beta_rad: float
    qddot: np.ndarray
    uvlm: object = field(repr=False, compare=False)
    initial_wake: object = field(default=None, repr=False, compare=False)
    beta_rate_rad_s: float = 0.0
    rbm_N_m: float = 0.0
    t_s: float = 0.0
    controller_state: np.ndarray | None = None
    sensed: dict | None = None
    command_rad: float = 0.0
    law: object = field(default=None, repr=False, compare=False)

    @functools.cached_property
    def next_wake(self):
        if self.solution is None:
            return self.initial_wake
        return self.uvlm.advance(self.wake, self.solution)

    @functools.cached_property
    def next_controller_state(self):
        if self.law is None:
            return np.zeros(0)
        if self.controller_state is None:  # the seed before the first evaluation
            return self.law.initial_state()
        return self.law.update(self.t_s, self.sensed, self.controller_state)


#: The per-step records of a march, one list each.
_CHANNEL_NAMES = (
    *("t", "q", "qdot", "qddot", "beta_cmd", "beta", "beta_rate"),
    *("CL", "lift", "rbm", "gust", "sensors", "corrector_iterations", "speed", "alpha"),
)


class _Channels:
    """Per-step records (a list per :data:`_CHANNEL_NAMES`), appended only for accepted steps."""

    def __init__(self):
        for name in _CHANNEL_NAMES:
            setattr(self, name, [])


@dataclass(frozen=True)
class MarchResult:
    """Outcome of a march: the dataset and how it ended."""

    dataset: object
    completed: bool
    stop_reason: str
    steps: int
    last_history: object = field(repr=False, default=None)


class _CommandLaw(Controller):
    """A memoryless law given only as ``command_rad(SensorReadings)`` (prescribed commands).

    It reads every sensor signal and has no linear model.
    """

    kind = "custom"
    on_time_s = 0.0

    def __init__(self, law, station_m: float):
        self.law = law
        self.station_m = station_m

    sensors = signals.SENSOR_SIGNALS

    def realisation(self):
        raise CaseError(f"{type(self.law).__name__} has no linear model (a prescribed command)")

    @property
    def n_states(self) -> int:
        return 0

    def output(self, t_s, sensors, state):
        values = {name: sensors[name] for name in signals.SENSOR_SIGNALS}
        command = self.law.command_rad(SensorReadings(t_s=t_s, station_m=self.station_m, **values))
        if np.ndim(command) == 0:
            return float(command)
        return np.asarray(command, dtype=float)  # one command per surface

    def update(self, t_s, sensors, state):
        return state

    def to_dict(self) -> dict:
        return {"kind": self.kind, "law": type(self.law).__name__}

    def describe(self) -> dict:
        return {"kind": self.kind, "law": repr(self.law)}


def bind_controller(controller, system, speed_ramp: SpeedRamp | None = None) -> Controller | None:
    """The controller as the march flies it on ``system`` (its speed and step), or None.

    With a ``speed_ramp``, a :class:`~aeroservo.coupled.speed_ramp.RampedLaw` that flies it
    at the ramp's speed of each step.
    """
    if controller is None:
        return None
    if isinstance(controller, Controller) and speed_ramp is not None:
        return RampedLaw(controller, speed_ramp, system.dt_s)
    if isinstance(controller, Controller):
        return controller.for_march(speed_m_s=system.speed_m_s, dt_s=system.dt_s)
    if callable(getattr(controller, "command_rad", None)):
        return _CommandLaw(controller, system.sensor_station_m)
    raise CaseError(
        f"controller = {type(controller).__name__}: not a controller (aeroservo.controllers."
        "Controller, or an object with command_rad(SensorReadings))"
    )


def surface_actuators(system, actuator):
    """The actuator the march flies on ``system``: one, or one per surface.

    A one-surface :class:`SurfaceActuators` becomes its actuator (the one-surface march);
    with several surfaces the default ``Actuator()`` becomes the case's
    (:meth:`SurfaceActuators.from_case`), another single actuator is refused.
    """
    n_sf = system.planform.n_surfaces
    if isinstance(actuator, SurfaceActuators):
        if actuator.names != system.planform.surface_names:
            raise CaseError(
                f"actuator: surfaces {list(actuator.names)}; allowed: the case's "
                f"{list(system.planform.surface_names)}, in that order"
            )
        return actuator.actuators[0] if n_sf == 1 else actuator
    if n_sf > 1:
        if actuator != Actuator():
            raise CaseError(
                f"actuator: one Actuator for the {n_sf} surfaces "
                f"{list(system.planform.surface_names)}; allowed: a SurfaceActuators"
            )
        return SurfaceActuators.from_case(system.case)
    return actuator


def surface_commands(command, planform):
    """A law's command as the march needs it: a float for one surface, a vector for several.

    A scalar command is accepted for a wing with one surface only.
    """
    n_sf = planform.n_surfaces
    arr = np.asarray(command, dtype=float)
    if n_sf <= 1:
        return float(arr) if arr.ndim == 0 else float(arr.reshape(-1)[0])
    if arr.shape != (n_sf,):
        raise CaseError(
            f"controller command has shape {arr.shape}; allowed: ({n_sf},), one per surface "
            f"{list(planform.surface_names)} (a scalar command only for one surface)"
        )
    return arr


class _Coupled:
    """Builds the carried right-hand side for one system and settings."""

    def __init__(self, system, settings: MarchSettings):
        self.system = system
        self.settings = settings
        self.n_surfaces = system.planform.n_surfaces
        self.actuator = surface_actuators(system, settings.actuator)
        self.ramp = settings.speed_ramp
        if self.ramp is not None and self.ramp.start_speed_m_s != system.speed_m_s:
            raise CaseError(
                f"speed_ramp.start_speed_m_s = {self.ramp.start_speed_m_s!r}: must be the "
                f"system's speed {system.speed_m_s!r} m/s"
            )
        self.uvlm = system.uvlm
        self.law = bind_controller(settings.controller, system, self.ramp)
        commands = getattr(self.law, "outputs", None)
        expected = [f"{name}_command_rad" for name in system.planform.surface_names]
        if commands is not None and list(commands) != expected:
            raise CaseError(
                f"controller outputs = {list(commands)}; allowed: {expected} (one command per "
                "surface, in the case's order)"
            )
        self.noise = settings.sensor_noise
        self.n_q = system.n_q
        self.n_actuator = self.actuator.n_states
        self.reads_rbm = self.law is not None and signals.ROOT_BENDING_MOMENT in self.law.sensors
        #: Values of the position sensors at the undisturbed start (the operating point of
        #: a linear model): the controller reads deviations from them.
        self.reference: dict[str, float] = {}

    def unpack(self, y: np.ndarray):
        n = self.n_q
        q, qdot = y[:n], y[n : 2 * n]
        actuator = y[2 * n : 2 * n + self.n_actuator] if self.n_actuator else None
        return q, qdot, actuator

    def readings(self, t: float, q, qdot, carried: AeroStep) -> dict[str, float]:
        """What the controller reads at a trial state of the step at ``t``."""
        # acceleration and root-moment sensors see the last accepted step (one-step delay)
        values = self.system.sensor_outputs(q, qdot, carried.qddot)
        values[signals.ROOT_BENDING_MOMENT] = carried.rbm_N_m
        for name, value in self.reference.items():
            values[name] -= value
        if self.noise is not None:
            values = self.noise.apply(values, int(round(t / self.system.dt_s)))
        return values

    def uvlm_at(self, t: float):
        """The vortex lattice of the step at ``t``: the system's, or at the ramp's speed."""
        if self.ramp is None:
            return self.system.uvlm
        speed = self.ramp.speed_m_s(t)
        alpha = self.ramp.alpha_at(speed)
        alpha = self.system.alpha_rad if alpha is None else alpha
        if (speed, alpha) != (self.uvlm.speed_m_s, self.uvlm.alpha_rad):
            self.uvlm = self.system.uvlm.at_flight(speed, alpha)
        return self.uvlm

    def evaluate(self, t: float, y: np.ndarray, carried: AeroStep):
        system = self.system
        uvlm = self.uvlm_at(t)
        q, qdot, actuator_state = self.unpack(y)
        wake = carried.next_wake
        x_c = sensed = None
        cmd = 0.0 if self.n_surfaces <= 1 else np.zeros(self.n_surfaces)
        if self.law is not None:
            x_c = carried.next_controller_state
            sensed = self.readings(t, q, qdot, carried)
            cmd = surface_commands(self.law.output(t, sensed, x_c), system.planform)
        parts = []
        if self.n_surfaces > 1:
            previous = np.broadcast_to(np.asarray(carried.beta_rad, dtype=float), cmd.shape)
            state = actuator_state if self.n_actuator else np.zeros(0)
            beta, betadot, dot = self.actuator.deflections(state, cmd, previous, system.dt_s)
            parts.append(dot)
        elif self.n_actuator:
            beta = float(actuator_state[0])
            actuator_dot = self.actuator.state_derivative(actuator_state, cmd)
            betadot = float(actuator_dot[0])
            parts.append(actuator_dot)
        else:
            beta = self.actuator.ideal_deflection(cmd, carried.beta_rad, system.dt_s)
            betadot = (beta - carried.beta_rad) / system.dt_s
        kin = system.kinematics(q, qdot, beta, betadot)
        solution = uvlm.solve(wake, kin, t)
        qddot = system.accelerations(q, qdot, solution)
        ydot = np.concatenate([qdot, qddot, *parts])
        rbm = system.root_bending_moment_N_m(q, qddot, solution) if self.reads_rbm else 0.0
        out = AeroStep(
            wake=wake,
            solution=solution,
            beta_rad=beta,
            qddot=qddot,
            uvlm=uvlm,
            beta_rate_rad_s=betadot,
            rbm_N_m=rbm,
            t_s=t,
            controller_state=x_c,
            sensed=sensed,
            command_rad=cmd,
            law=self.law,
        )
        return ydot, out


def _initial_state(system, settings: MarchSettings, progress: Callable | None, coupled=None):
    """Initial y and the wake to start with (and the sensor reference on ``coupled``)."""
    from aeroservo.coupled.static import solve_static

    n = system.n_q
    q = np.zeros(n)
    qdot = np.zeros(n)
    wake = system.uvlm.initial_state()
    if settings.start == "static":
        q = solve_static(system).q
        kin = system.kinematics(q, qdot)
        # Hold the wing at its static shape until the whole truncated wake has developed.
        n_hold = int(getattr(system.uvlm, "max_wake_rows", 0) or 0)
        for k in range(n_hold):
            solution = system.uvlm.solve(wake, kin, -(n_hold - k) * system.dt_s)
            wake = system.uvlm.advance(wake, solution)
        if coupled is not None and coupled.law is not None and coupled.law.kind != "custom":
            # the equilibrium's sensor values: the controller reads deviations from them
            # (a command_rad-only law keeps the absolute readings it always had)
            values = system.sensor_outputs(q, qdot, np.zeros(n))
            coupled.reference = {name: values[name] for name in (signals.BENDING, signals.TWIST)}
            if coupled.reads_rbm:
                solution = system.uvlm.solve(wake, kin, 0.0)
                rbm = system.root_bending_moment_N_m(q, np.zeros(n), solution)
                coupled.reference[signals.ROOT_BENDING_MOMENT] = rbm
    q, qdot = settings.disturbance.apply(system, q, qdot)
    n_act = surface_actuators(system, settings.actuator).n_states
    y0 = np.concatenate([q, qdot, np.zeros(n_act)])
    return y0, wake


def _record(system, ch: _Channels, coupled: _Coupled, state, report) -> None:
    carried: AeroStep = state.carried
    q, qdot, _ = coupled.unpack(state.y)
    qddot = state.ydot[system.n_q : 2 * system.n_q]
    ch.t.append(state.t)
    ch.q.append(q.copy())
    ch.qdot.append(qdot.copy())
    ch.qddot.append(qddot.copy())
    ch.beta.append(carried.beta_rad)
    ch.beta_rate.append(carried.beta_rate_rad_s)
    ch.beta_cmd.append(carried.command_rad)
    ch.CL.append(float(carried.solution.CL))
    ch.lift.append(system.total_lift_N(carried.solution))
    ch.rbm.append(system.root_bending_moment_N_m(q, qddot, carried.solution))
    gust = system.gust
    ch.gust.append(
        float(gust.vertical_velocity_m_s(np.zeros(1), state.t)[0]) if gust is not None else 0.0
    )
    ch.sensors.append(system.sensor_outputs(q, qdot, qddot))
    ch.corrector_iterations.append(report.corrector_iterations)
    ch.speed.append(carried.uvlm.speed_m_s)
    ch.alpha.append(carried.uvlm.alpha_rad)


#: The march's signals whose description says more than the vocabulary's
#: (:data:`aeroservo.signals.DESCRIPTIONS`): how the march computes them.
_MARCH_DESCRIPTIONS = {
    signals.ACTUATOR_RATE: "aileron (surface) rate: the backward difference over the step "
    "(ideal actuator) or the actuator state's derivative",
    signals.ROOT_BENDING_MOMENT: "root bending moment by force summation (aero - weight - inertia)",
    signals.GUST_VELOCITY: "vertical gust velocity at the root leading edge",
}


def _dataset(
    system, ch: _Channels, settings: MarchSettings, completed: bool, stop_reason: str, passes: int
):
    from aeroservo.config import case_to_toml
    from aeroservo.results import build_run_dataset

    span = system.case.geometry.semispan_m
    q = np.array(ch.q).reshape(len(ch.t), system.n_q)
    qdot = np.array(ch.qdot).reshape(len(ch.t), system.n_q)
    tip_b = q[:, : system.n_bending] @ system.tip.bending[0]
    tip_t = q[:, system.n_bending :] @ system.tip.torsion[0]
    sens = {k: np.array([s[k] for s in ch.sensors]) for k in (ch.sensors[0] if ch.sensors else {})}
    beta_cmd, beta, beta_rate = (np.array(v) for v in (ch.beta_cmd, ch.beta, ch.beta_rate))
    names = system.planform.surface_names
    main = names.index("aileron") if "aileron" in names else 0
    channels = {}
    if beta.ndim == 2:  # several surfaces: a channel each; the aileron's (or the first's) too
        for k, name in enumerate(names):
            for suffix, values, what in (
                ("command_rad", beta_cmd, "command"),
                ("deflection_rad", beta, "deflection (trailing edge down)"),
                ("rate_rad_s", beta_rate, "rate"),
            ):
                unit = "rad/s" if suffix.endswith("_s") else "rad"
                channels[f"{name}_{suffix}"] = (values[:, k], unit, f"surface {name!r} {what}")
        beta_cmd, beta, beta_rate = beta_cmd[:, main], beta[:, main], beta_rate[:, main]
    histories = {
        signals.TIP_TWIST: tip_t,
        signals.AILERON_COMMAND: beta_cmd,
        signals.AILERON_DEFLECTION: beta,
        signals.ACTUATOR_RATE: beta_rate,
        signals.CL: np.array(ch.CL),
        signals.LIFT: np.array(ch.lift),
        signals.ROOT_BENDING_MOMENT: np.array(ch.rbm),
        signals.GUST_VELOCITY: np.array(ch.gust),
    }
    channels["tip_bending_pct"] = (
        100.0 * tip_b / span,
        "%",
        "tip deflection as a percentage of the semi-span",
    )
    for key, values in histories.items():
        description = _MARCH_DESCRIPTIONS.get(key, signals.DESCRIPTIONS[key])
        channels[key] = (values, signals.UNITS[key], description)
    channels["corrector_iterations"] = (
        np.array(ch.corrector_iterations),
        "1",
        "Hamming corrector passes",
    )
    for key in (*signals.VELOCITY_SENSORS, *signals.ACCELERATION_SENSORS):
        if key in sens:
            channels[key] = (
                sens[key],
                signals.UNITS[key],
                f"{signals.DESCRIPTIONS[key]} ({system.sensor_station_m:g} m)",
            )
    law = bind_controller(settings.controller, system, settings.speed_ramp)
    if settings.speed_ramp is not None:  # only then: fixed-speed datasets stay as they were
        channels["speed_m_s"] = (np.array(ch.speed), "m/s", "free-stream speed (the ramp's)")
        channels["alpha_rad"] = (np.array(ch.alpha), "rad", "angle of attack (the ramp's)")
    attrs = {
        "speed_m_s": system.speed_m_s,
        "alpha_rad": system.alpha_rad,
        "dt_s": system.dt_s,
        "time_step_rule": system.time_step.rule,
        "time_step_reason": system.time_step.reason,
        "start": settings.start,
        "corrector_passes": passes,
        "curvature": system.model.curvature,
        "control": "none" if law is None else law.kind,
        "controller": "none" if law is None else json.dumps(law.describe()),
        "actuator_time_constant_s": getattr(settings.actuator, "time_constant_s", 0.0),
        "actuator": json.dumps(settings.actuator.describe()),
        "sensor_noise": (
            "none"
            if settings.sensor_noise is None
            else json.dumps(settings.sensor_noise.describe())
        ),
        "gust": repr(system.gust.describe())
        if system.gust is not None and hasattr(system.gust, "describe")
        else "none",
        "sensor_station_m": system.sensor_station_m,
    }
    if settings.speed_ramp is not None:
        attrs["speed_ramp"] = json.dumps(settings.speed_ramp.describe())
    return build_run_dataset(
        np.array(ch.t),
        q,
        qdot,
        list(system.model.labels),
        channels,
        case_to_toml(system.case),
        attrs,
        completed=completed,
        stop_reason=stop_reason,
    )


def _check_limits(system, settings: MarchSettings, state, step: int) -> None:
    q = state.y[: system.n_q]
    if not np.all(np.isfinite(state.y)):
        raise DivergenceError(f"step {step}: the state became NaN/inf", step=step, cause="nan")
    frac = system.tip_bending_m(q) / system.case.geometry.semispan_m
    if abs(frac) > settings.max_tip_bending_frac:
        what = f"tip deflection {100 * frac:.1f} % of the semi-span"
        allowed = f"{100 * settings.max_tip_bending_frac:.0f} %"
        raise _beyond_range(step, state, what, allowed, "deflection")
    twist = system.tip_twist_rad(q)
    if abs(twist) > settings.max_tip_twist_rad:
        what = f"tip twist {math.degrees(twist):.1f} deg"
        allowed = f"{math.degrees(settings.max_tip_twist_rad):.0f} deg"
        raise _beyond_range(step, state, what, allowed, "twist")


def _beyond_range(step: int, state, what: str, allowed: str, quantity: str) -> ModelRangeError:
    """The error of a step whose ``what`` exceeds the model's range ``allowed``."""
    return ModelRangeError(
        f"step {step} (t = {state.t:.4f} s): {what} exceeds the model's range ({allowed})",
        step=step,
        cause=f"{quantity} beyond validity",
    )


def _save_checkpoint(
    path: str, system, settings, history, ch: _Channels, step: int, reference=None
) -> None:
    from aeroservo.results import save_checkpoint

    # The history holds frozen dataclasses of arrays (states, wake); the uvlm reference in
    # each AeroStep is dropped and re-attached on resume.
    blob = pickle.dumps(_with_uvlm(history, None), protocol=pickle.HIGHEST_PROTOCOL)
    arrays = {"history_pickle": np.frombuffer(blob, dtype=np.uint8)}
    meta = {
        "kind": CHECKPOINT_KIND,
        "step": step,
        "n_steps": settings.n_steps,
        "speed_m_s": system.speed_m_s,
        "alpha_rad": system.alpha_rad,
        "channels": pickle.dumps(ch, protocol=pickle.HIGHEST_PROTOCOL).hex(),
        "sensor_reference": dict(reference or {}),
    }
    save_checkpoint(path, arrays, meta)


def _with_uvlm(history: HammingHistory, uvlm, law=None) -> HammingHistory:
    """The history with every carried AeroStep re-built around ``uvlm`` and the controller
    ``law`` (None to pickle); ``uvlm`` may be a function of the step's time (a speed ramp).

    The cached ``next_wake`` and ``next_controller_state`` are dropped with the rebuild; they
    are recomputed on first use and are pure functions of the step's values, so a resumed
    run is bit-identical.
    """

    def rebuilt(step):
        if not isinstance(step, AeroStep):
            return step
        model = uvlm(step.t_s) if callable(uvlm) else uvlm
        return dataclasses.replace(step, uvlm=model, law=law)

    states = tuple(dataclasses.replace(s, carried=rebuilt(s.carried)) for s in history.states)
    return dataclasses.replace(history, states=states)


def _checkpoint_reference(path: str) -> dict[str, float]:
    from aeroservo.results import load_checkpoint

    _, meta = load_checkpoint(path)
    return {str(k): float(v) for k, v in meta.get("sensor_reference", {}).items()}


def load_march_checkpoint(path: str, system, law=None, uvlm_at=None):
    """Read a march checkpoint: (history, channels, step); ``law``: the bound controller,
    ``uvlm_at``: the vortex lattice of a step's time (a speed ramp; default the system's)."""
    from aeroservo.results import load_checkpoint

    arrays, meta = load_checkpoint(path)
    if meta.get("kind") != CHECKPOINT_KIND:
        raise CaseError(
            f"checkpoint {path!r} is not a march checkpoint (kind {meta.get('kind')!r})"
        )
    if not (
        math.isclose(meta["speed_m_s"], system.speed_m_s)
        and math.isclose(meta["alpha_rad"], system.alpha_rad)
    ):
        raise CaseError(
            f"checkpoint {path!r} was written at {meta['speed_m_s']} m/s, "
            f"alpha {meta['alpha_rad']} rad; "
            f"this run is at {system.speed_m_s} m/s, alpha {system.alpha_rad} rad"
        )
    history = pickle.loads(arrays["history_pickle"].tobytes())  # noqa: S301 - our own file format
    channels = pickle.loads(bytes.fromhex(meta["channels"]))  # noqa: S301
    for name in _CHANNEL_NAMES:  # a checkpoint written before a channel was added
        if not hasattr(channels, name):
            setattr(channels, name, [])
    model = system.uvlm if uvlm_at is None else uvlm_at
    return _with_uvlm(history, model, law), channels, int(meta["step"])


def simulate(
    system,
    settings: MarchSettings,
    *,
    progress: Callable[[int, int], None] | None = None,
    recorder=None,
    resume: bool = False,
) -> MarchResult:
    """March the coupled system in time.

    Parameters
    ----------
    system : AeroelasticSystem
    settings : MarchSettings
    progress : callable, optional
        ``progress(step, n_steps)`` after every accepted step.
    recorder : RunRecorder, optional
        Receives the deformed surface, the wake and scalars every ``record_every`` steps.
    resume : bool
        Continue from ``settings.checkpoint_path`` if it exists.

    Returns
    -------
    MarchResult
        Always returned, also when the run stops early (``completed`` False, the reason in
        ``stop_reason``, every step before the stop kept).

    Examples
    --------
    >>> import math, aeroservo as asv
    >>> case = asv.load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> system = asv.AeroelasticSystem(case, speed_m_s=75.0, alpha_rad=math.radians(2.4))
    >>> kick = asv.Disturbance(tip_twist_rad=math.radians(0.5))
    >>> result = asv.simulate(system, asv.MarchSettings(n_steps=200, disturbance=kick))
    ... # doctest: +SKIP
    >>> result.completed, asv.march_summary(result).damping_ratio  # doctest: +SKIP
    """
    import os

    passes = choose_corrector_passes(system, settings.corrector_passes)
    coupled = _Coupled(system, settings)
    integrator = Hamming(
        system.dt_s,
        max_corrector_iterations=passes,
        min_corrector_iterations=passes,
        corrector_tol=settings.corrector_tol,
    )
    rhs = CarriedRhs(coupled.evaluate)
    ch = _Channels()
    completed, stop_reason = True, "completed"
    history = None
    step = 0
    try:
        if resume and settings.checkpoint_path and os.path.exists(settings.checkpoint_path):
            history, ch, step = load_march_checkpoint(
                settings.checkpoint_path, system, coupled.law, coupled.uvlm_at
            )
            coupled.reference = _checkpoint_reference(settings.checkpoint_path)
        else:
            y0, wake0 = _initial_state(system, settings, progress, coupled)
            seed = AeroStep(
                wake=None,
                solution=None,
                beta_rad=0.0,
                qddot=np.zeros(system.n_q),
                uvlm=system.uvlm,
                initial_wake=wake0,
                law=coupled.law,
                rbm_N_m=coupled.reference.get(signals.ROOT_BENDING_MOMENT, 0.0),
            )
            history = integrator.start(0.0, y0, rhs, carried=seed)
            for k, state in enumerate(history.states):
                _check_limits(system, settings, state, k)
                _record(system, ch, coupled, state, history.report)
                _send(recorder, system, settings, k, state)
            step = len(history.states) - 1
            if progress:
                progress(min(step, settings.n_steps), settings.n_steps)
        while step < settings.n_steps:
            history = integrator.step(history, rhs)
            step += 1
            state = history.current
            _check_limits(system, settings, state, step)
            _record(system, ch, coupled, state, history.report)
            _send(recorder, system, settings, step, state)
            if settings.checkpoint_every and step % settings.checkpoint_every == 0:
                _save_checkpoint(
                    settings.checkpoint_path, system, settings, history, ch, step, coupled.reference
                )
            if progress:
                progress(step, settings.n_steps)
    except DivergenceError as exc:
        completed = False
        stop_reason = str(exc)
    except SolverError as exc:
        # the corrector or the start iteration failed: the motion left what the time step
        # resolves (a huge gain, a violent instability); keep the steps before it
        completed = False
        stop_reason = f"step {step + 1}: {exc}"
    if not ch.t:
        raise DivergenceError(f"the run stopped before its first step: {stop_reason}", step=0)
    # trim to n_steps + 1 samples (the start produces 4 states)
    n_keep = min(len(ch.t), settings.n_steps + 1)
    for name in _CHANNEL_NAMES:
        setattr(ch, name, getattr(ch, name)[:n_keep])
    dataset = _dataset(system, ch, settings, completed, stop_reason, passes)
    return MarchResult(dataset, completed, stop_reason, n_keep - 1, last_history=history)


def _send(recorder, system, settings: MarchSettings, step: int, state) -> None:
    if recorder is None or step % max(settings.record_every, 1):
        return
    carried: AeroStep = state.carried
    q = state.y[: system.n_q]
    corners, wake_corners, wake_gamma, mask = _frame_geometry(system, q, carried)
    scalars = {
        "tip_bending_pct": 100.0 * system.tip_bending_m(q) / system.case.geometry.semispan_m,
        "tip_twist_deg": math.degrees(system.tip_twist_rad(q)),
        "aileron_deg": math.degrees(float(np.asarray(carried.beta_rad).reshape(-1)[0])),
        "CL": float(carried.solution.CL),
    }
    recorder.log_step(
        step,
        state.t,
        surface_corners=corners,
        wake_corners=wake_corners,
        wake_circulation=wake_gamma,
        scalars=scalars,
        aileron_mask=mask,
    )


def _frame_geometry(system, q, carried: AeroStep):
    """Panel corners (n_chord+1, n_span+1, 3), wake corners and circulation, aileron mask.

    The wake drawn is the shed lattice from its first free row on (the ring between the
    trailing edge and that row is omitted), so corners and circulations have matching rows.
    """
    from aeroservo.aero.lattice import section_points

    pf = system.planform
    qb, qt = system.split(q)
    st = system.stations
    n_st = pf.n_span + 1
    zeros = np.zeros(n_st)
    if pf.n_surfaces > 1:
        beta = np.asarray(carried.beta_rad) @ pf.surface_station_weights
    else:
        beta = np.where(pf.aileron_stations, carried.beta_rad, 0.0)
    pts, _ = section_points(
        pf,
        np.asarray(pf.chord_fractions),
        np.arange(n_st),
        st.deflection(qb),
        st.twist(qt),
        zeros,
        zeros,
        beta,
        zeros,
        pf.station_hinge_fractions() if pf.n_surfaces > 1 else None,
    )
    corners = np.transpose(np.asarray(pts), (1, 0, 2))
    mask = np.zeros((pf.n_chord, pf.n_span), dtype=bool)
    if pf.n_surfaces > 1:  # each surface's panels aft of its own hinge
        for k, row in enumerate(pf.surface_hinge_rows):
            mask[row:, :] |= np.asarray(pf.surface_strips[k], dtype=bool)[None, :]
    else:
        mask[pf.hinge_row :, :] = np.asarray(pf.aileron_strips, dtype=bool)[None, :]
    wake = carried.wake
    wake_corners = wake_gamma = None
    if wake is not None and wake.n_rows >= 2:
        wake_corners = wake.points_m
        wake_gamma = wake.circulation[1:]
    return corners, wake_corners, wake_gamma, mask
