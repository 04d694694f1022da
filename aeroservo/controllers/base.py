r"""The controller protocol: what every law the march can fly provides.

A controller reads named sensor signals (:mod:`aeroservo.signals`) and commands the aileron
(``aileron_command_rad``). As flown, every controller is one discrete linear system

.. math::

    u_k = C_d x_{c,k} + D_d y_k, \qquad x_{c,k+1} = A_d x_{c,k} + B_d y_k

with ``y_k`` the sensor vector in the order of :attr:`Controller.sensors` (SI) and
``x_{c,k}`` the controller state (an array, a value: nothing is mutated). The march calls
:meth:`Controller.output` at every right-hand-side evaluation (trial states included; it is
pure) and :meth:`Controller.update` once per accepted step, so predictor-corrector trials,
checkpoints and resumed runs see exactly the same controller states.

A controller defined in continuous time, or scheduled in speed, is first *bound* to one
speed and the march's step with :meth:`Controller.for_march` (continuous: Tustin at the
step; discrete: its sample time must equal the step). :meth:`Controller.linear_model` gives
the same ``(A_d, B_d, C_d, D_d)`` as a ``control.StateSpace``, which is how
:func:`aeroservo.controllers.loop.close_loop` builds the linear closed loop.
"""

from __future__ import annotations

import abc
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import control as ct
import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "DELAYED_SENSORS",
    "SAMPLE_TIME_RTOL",
    "Controller",
    "SensorNoise",
    "check_sensors",
    "finite_matrix",
    "tustin",
]

#: Sensors that read the last accepted step of the march (their value at a trial state would
#: need the loads of that very state): a one-step delay, which
#: :func:`aeroservo.controllers.loop.close_loop` models with one delay state per channel.
DELAYED_SENSORS = (*signals.ACCELERATION_SENSORS, signals.ROOT_BENDING_MOMENT)

#: Relative tolerance on "the controller's sample time equals the march's step" (the step is
#: computed as time_step_panel_chords * panel_chord / V: round-off only).
SAMPLE_TIME_RTOL = 1e-9


def check_sensors(sensors, field: str = "sensors") -> tuple[str, ...]:
    """Canonical sensor names, or a one-line CaseError naming the unknown one.

    Parameters
    ----------
    sensors : sequence of str
        Signal names; older names (``sensor_twist_rate_rad_s``) are mapped by
        :func:`aeroservo.signals.canonical`.
    """
    if isinstance(sensors, str) or not hasattr(sensors, "__iter__"):
        raise CaseError(f"{field} = {sensors!r}: must be a list of signal names")
    names = tuple(signals.canonical(str(s)) for s in sensors)
    allowed = (*signals.SENSOR_SIGNALS, signals.ROOT_BENDING_MOMENT)
    for name in names:
        if name not in allowed:
            raise CaseError(
                f"{field}: {name!r} is not a sensor signal; choose from {list(allowed)}"
            )
    if len(set(names)) != len(names):
        raise CaseError(f"{field} = {list(names)}: a sensor appears twice")
    if not names:
        raise CaseError(f"{field} is empty: a controller reads at least one sensor")
    return names


def tustin(A, B, C, D, dt_s, *, linalg=None):
    r"""Bilinear (Tustin) discretisation without prewarping: the package's one.

    .. math::

        A_d = (I - aA)^{-1}(I + aA),\; B_d = (I - aA)^{-1} B\,dt,\;
        C_d = C (I - aA)^{-1},\; D_d = D + a C (I - aA)^{-1} B, \quad a = dt/2

    (the map of ``control.sample_system(sys, dt, "tustin")``). The march flies a continuous
    controller with it, and the design's synthesis maps its continuous controller with it
    inside the optimisation (CasADi matrices, ``linalg``), so the loop optimised, certified
    and flown is one formula.

    Parameters
    ----------
    A : array_like or symbolic matrix, shape (n, n)
    B : array_like or symbolic matrix, shape (n, m)
    C : array_like or symbolic matrix, shape (p, n)
    D : array_like or symbolic matrix, shape (p, m)
    dt_s : float or symbol
        Sample time [s], > 0.
    linalg : (eye, solve), optional
        The identity ``eye(n)`` and the solve ``solve(M, X) = M^{-1} X`` of the matrices'
        kind (CasADi: ``(casadi.DM.eye, casadi.solve)``; see
        :func:`aeroservo.design.closed_loop.matrix_ops`), used as given. Default: NumPy floats,
        with a one-line CaseError when ``I - (dt/2) A`` is singular.

    Returns
    -------
    (A_d, B_d, C_d, D_d) : matrices of the same shapes and kind

    Examples
    --------
    >>> import numpy as np
    >>> Ad, Bd, Cd, Dd = tustin([[-1.0]], [[1.0]], [[1.0]], [[0.0]], dt_s=0.1)
    >>> print(np.round([Ad[0, 0], Bd[0, 0], Cd[0, 0], Dd[0, 0]], 6))
    [0.904762 0.095238 0.952381 0.047619]
    """
    if linalg is not None:
        eye, solve = linalg
    else:
        A, B, C, D = (np.asarray(M, dtype=float) for M in (A, B, C, D))
        if A.shape[0] == 0:  # a static gain: nothing to map
            return A, B * dt_s, C, D + 0.5 * dt_s * (C @ B)
        eye, solve = np.eye, np.linalg.solve
        if np.linalg.cond(eye(A.shape[0]) - 0.5 * dt_s * A) > 1e12:
            raise CaseError(
                f"Tustin at dt = {dt_s:g} s: I - (dt/2) A is singular (a controller pole at "
                f"s = 2/dt = {2.0 / dt_s:g} 1/s); choose another step or controller"
            )
    n = A.shape[0]
    a = 0.5 * dt_s
    M = eye(n) - a * A
    MB = solve(M, B)
    # C M^{-1} = (M^{-T} C^T)^T
    return solve(M, eye(n) + a * A), MB * dt_s, solve(M.T, C.T).T, D + a * (C @ MB)


def finite_matrix(value, field: str, shape: tuple[int, int]) -> np.ndarray:
    """A read-only float matrix of ``shape``, or a one-line CaseError naming ``field``."""
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise CaseError(f"{field} = {value!r}: must be a matrix of numbers") from None
    if M.size == 0 and 0 in shape:
        M = M.reshape(shape)
    if M.ndim == 1 and shape[0] == 1 and M.size == shape[1]:
        M = M.reshape(shape)
    if M.shape != shape:
        raise CaseError(f"{field} has shape {M.shape}; expected {shape}")
    if not np.all(np.isfinite(M)):
        raise CaseError(f"{field} contains NaN or inf; all entries must be finite")
    M.setflags(write=False)
    return M


class Controller(abc.ABC):
    """One interface for every law the march can fly.

    Subclasses are frozen dataclasses with the fields ``on_time_s`` (the loop is closed
    from this time on; before it the command is zero and the state does not move) and
    define :attr:`sensors`, :meth:`realisation` (discrete matrices as flown), :meth:`to_dict`
    and, where the law depends on the speed or the step, :meth:`for_march`. A controller
    file's dict is read back by :func:`aeroservo.controllers.files.controller_from_dict`
    (any kind; the inverse of :meth:`to_dict`).
    """

    #: The ``kind`` of the controller file.
    kind: ClassVar[str] = ""
    # Every implementation has the attributes ``sensors`` (tuple of canonical signal names
    # read, the order of ``y``, SI) and ``on_time_s`` [s]; they are dataclass fields or
    # properties of the subclass (not declared here: an inherited property would become
    # the dataclass field's default).

    @abc.abstractmethod
    def realisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A_d, B_d, C_d, D_d)`` as flown: shapes (n, n), (n, m), (1, n), (1, m).

        Raises CaseError for a controller that must be bound first (continuous time, or a
        speed schedule): call :meth:`for_march`.
        """

    @property
    def sample_time_s(self) -> float | None:
        """Own sample time [s] of a discrete controller; None if it works at any step."""
        return None

    @abc.abstractmethod
    def to_dict(self) -> dict:
        """The controller part of the controller file (JSON-serialisable, SI)."""

    # -- binding ------------------------------------------------------------------------

    def for_march(self, *, speed_m_s: float, dt_s: float) -> Controller:
        """The controller as flown at ``speed_m_s`` [m/s] with the step ``dt_s`` [s]."""
        self.check_sample_time(dt_s, speed_m_s)
        return self

    def check_sample_time(self, dt_s: float, speed_m_s: float | None = None) -> None:
        """One-line CaseError if a discrete controller's sample time is not ``dt_s`` [s]."""
        own = self.sample_time_s
        if own is None:
            return
        if not math.isclose(own, dt_s, rel_tol=SAMPLE_TIME_RTOL, abs_tol=0.0):
            at = f" at {speed_m_s:g} m/s" if speed_m_s is not None else ""
            raise CaseError(
                f"controller dt_s = {own:.9g} s differs from the march's step {dt_s:.9g} s{at}; "
                "a discrete controller must have the march's step (or give it in continuous "
                "time, dt_s = 0, to be discretised with Tustin at each speed)"
            )

    # -- the discrete law ---------------------------------------------------------------

    @functools.cached_property
    def _matrices(self):
        return self.realisation()

    @property
    def n_states(self) -> int:
        """Number of controller states (0 for a static gain)."""
        return int(self._matrices[0].shape[0])

    def initial_state(self) -> np.ndarray:
        """Controller state at the start of a run, shape (n_states,) (zeros)."""
        state = np.zeros(self.n_states)
        state.setflags(write=False)
        return state

    def reset(self) -> np.ndarray:
        """The state a fresh run starts from (controllers are immutable: nothing to clear)."""
        return self.initial_state()

    def sensor_vector(self, sensors: Mapping[str, float]) -> np.ndarray:
        """``y`` in the order of :attr:`sensors`, shape (m,), from a mapping of readings."""
        try:
            return np.array([float(sensors[name]) for name in self.sensors])
        except KeyError as exc:
            raise CaseError(
                f"sensor {exc.args[0]!r} is not among the readings {sorted(sensors)}"
            ) from None

    def output(self, t_s: float, sensors: Mapping[str, float], state: np.ndarray):
        """Aileron command ``C_d x_c + D_d y`` [rad] (pure; zero before ``on_time_s``).

        A float; with several outputs (a law driving several surfaces) one per surface.

        Parameters
        ----------
        t_s : float
            Time [s].
        sensors : mapping of str to float
            Readings by signal name (SI).
        state : ndarray, shape (n_states,)
            Controller state of this step.
        """
        _, _, C, D = self._matrices
        if D.shape[0] > 1:  # a law driving several surfaces: one command each
            if t_s < self.on_time_s:
                return np.zeros(D.shape[0])
            y = self.sensor_vector(sensors)
            return D @ y + (C @ state if C.shape[1] else 0.0)
        if t_s < self.on_time_s:
            return 0.0
        y = self.sensor_vector(sensors)
        return float(D[0] @ y + (C[0] @ state if C.shape[1] else 0.0))

    def update(self, t_s: float, sensors: Mapping[str, float], state: np.ndarray) -> np.ndarray:
        """Next controller state ``A_d x_c + B_d y``, shape (n_states,) (a new array).

        Called once per accepted step with that step's readings; before ``on_time_s`` the
        state stays where it is.
        """
        if self.n_states == 0 or t_s < self.on_time_s:
            return state
        A, B, _, _ = self._matrices
        new = A @ state + B @ self.sensor_vector(sensors)
        new.setflags(write=False)
        return new

    def linear_model(self, dt_s: float) -> ct.StateSpace:
        """The discrete controller exactly as the march applies it at the step ``dt_s`` [s].

        Returns
        -------
        control.StateSpace
            Inputs :attr:`sensors`, output ``aileron_command_rad``, sample time ``dt_s``
            (``on_time_s`` is not part of it: the loop is closed).
        """
        self.check_sample_time(dt_s)
        A, B, C, D = self._matrices
        n = A.shape[0]
        return ct.ss(
            A,
            B,
            C,
            D,
            dt_s,
            inputs=list(self.sensors),
            outputs=[signals.AILERON_COMMAND],
            states=[f"controller_x{i}" for i in range(n)],
            name=f"{self.kind}_controller",
        )

    def describe(self) -> dict:
        """What the march writes into the dataset attributes (JSON-serialisable)."""
        out = {"kind": self.kind, "sensors": list(self.sensors), "on_time_s": self.on_time_s}
        out.update(self.to_dict())
        return out


@dataclass(frozen=True)
class SensorNoise:
    """White measurement noise on the controller's sensors, seeded.

    One sample per accepted step: the noise of step ``k`` is drawn from
    ``numpy.random.default_rng([seed, k])``, so every trial evaluation of a step sees the same
    sample, and a resumed run the same sequence.

    Parameters
    ----------
    std : mapping of str to float
        Standard deviation per sensor, in the sensor's unit (``signals.UNITS``); sensors not
        named are noise-free.
    seed : int
        Seed (>= 0).
    """

    std: Mapping[str, float]
    seed: int = 0

    def __post_init__(self):
        if not isinstance(self.std, Mapping):
            raise CaseError(f"sensor_noise.std = {self.std!r}: must map sensor names to numbers")
        names = check_sensors(list(self.std), "sensor_noise.std")
        values = {}
        for raw, name in zip(self.std, names, strict=True):
            sigma = float(self.std[raw])
            if not (math.isfinite(sigma) and sigma >= 0.0):
                raise CaseError(f"sensor_noise.std[{name!r}] = {sigma!r}: must be >= 0")
            values[name] = sigma
        object.__setattr__(self, "std", dict(sorted(values.items())))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise CaseError(f"sensor_noise.seed = {self.seed!r}: must be an integer >= 0")

    def sample(self, step_index: int) -> dict[str, float]:
        """The noise of step ``step_index`` by sensor name."""
        draw = np.random.default_rng([self.seed, int(step_index)]).standard_normal(len(self.std))
        return {name: float(s * e) for (name, s), e in zip(self.std.items(), draw, strict=True)}

    def apply(self, readings: Mapping[str, float], step_index: int) -> dict[str, float]:
        """Readings plus the noise of step ``step_index`` (a new dict)."""
        noisy = dict(readings)
        for name, value in self.sample(step_index).items():
            if name in noisy:
                noisy[name] = noisy[name] + value
        return noisy

    def describe(self) -> dict[str, Any]:
        return {"std": dict(self.std), "seed": self.seed}
