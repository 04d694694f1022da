r"""The aileron actuator between the controller's command and the surface.

Three models, all with the same symmetric deflection and rate limits:

* ideal (the thesis's): the surface takes the saturated command at once, limited to
  ``max_rate * dt`` per step from the previous accepted deflection;
* first-order lag ``tau beta' = sat(u) - beta``;
* second order ``beta'' = omega^2 (sat(u) - beta) - 2 zeta omega beta'``.

The march integrates the lag states with the structure (Hamming, the command evaluated at
every trial state). :meth:`Actuator.linear_model` is the discrete model of the same dynamics
from ``aileron_command_rad`` to ``aileron_deflection_rad`` (limits inactive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = ["ACTUATOR_HOLDS", "Actuator", "SurfaceActuators"]

#: Discretisations :meth:`Actuator.linear_model` offers (``control.sample_system`` methods).
ACTUATOR_HOLDS = ("foh", "zoh")


@dataclass(frozen=True)
class Actuator:
    """Aileron actuator: ideal, first-order lag or second order, with deflection and rate limits.

    Notes
    -----
    First-order lag: ``beta_dot = clip((sat(cmd) - beta) / tau, -rate, rate)``, held at zero
    when the surface sits on a deflection stop and is pushed further.

    Second order, states ``(beta, r)``: ``r' = omega^2 (sat(cmd) - beta) - 2 zeta omega r``,
    held at zero while ``|r|`` is at the rate limit and pushed further;
    ``beta' = clip(r, -rate, rate)``, zero on a deflection stop when pushed further.
    """

    #: First-order lag time constant [s]; 0 (and no natural frequency) means an ideal
    #: actuator, as in the thesis.
    time_constant_s: float = 0.0
    #: Deflection limit, symmetric [rad].
    max_deflection_rad: float = math.radians(15.0)
    #: Rate limit, symmetric [rad/s].
    max_rate_rad_s: float = math.radians(200.0)
    #: Second-order actuator: natural frequency [rad/s] (> 0 selects it; then
    #: ``time_constant_s`` must be 0).
    natural_frequency_rad_s: float = 0.0
    #: Second-order actuator: damping ratio (> 0).
    damping_ratio: float = 0.7

    def __post_init__(self):
        if not (math.isfinite(self.time_constant_s) and self.time_constant_s >= 0.0):
            raise CaseError(f"actuator.time_constant_s = {self.time_constant_s!r}: must be >= 0")
        for name in ("max_deflection_rad", "max_rate_rad_s"):
            value = getattr(self, name)
            if not (value > 0.0):  # also rejects NaN
                raise CaseError(f"actuator.{name} = {value!r}: must be > 0")
        w = self.natural_frequency_rad_s
        if not (math.isfinite(w) and w >= 0.0):
            raise CaseError(f"actuator.natural_frequency_rad_s = {w!r}: must be >= 0 [rad/s]")
        if w > 0.0 and self.time_constant_s > 0.0:
            raise CaseError(
                f"actuator: time_constant_s = {self.time_constant_s!r} and "
                f"natural_frequency_rad_s = {w!r}; give one (first or second order), not both"
            )
        if not (math.isfinite(self.damping_ratio) and self.damping_ratio > 0.0):
            raise CaseError(f"actuator.damping_ratio = {self.damping_ratio!r}: must be > 0")

    # -- kind ---------------------------------------------------------------------------

    @property
    def order(self) -> int:
        """0 ideal, 1 first-order lag, 2 second order."""
        if self.natural_frequency_rad_s > 0.0:
            return 2
        return 1 if self.time_constant_s > 0.0 else 0

    @property
    def is_ideal(self) -> bool:
        return self.order == 0

    @property
    def n_states(self) -> int:
        """States the march integrates with the structure (0, 1 or 2)."""
        return self.order

    @property
    def state_names(self) -> tuple[str, ...]:
        return (signals.ACTUATOR_DEFLECTION, signals.ACTUATOR_RATE)[: self.order]

    def describe(self) -> dict:
        out = {
            "order": self.order,
            "max_deflection_rad": self.max_deflection_rad,
            "max_rate_rad_s": self.max_rate_rad_s,
        }
        if self.order == 1:
            out["time_constant_s"] = self.time_constant_s
        if self.order == 2:
            out["natural_frequency_rad_s"] = self.natural_frequency_rad_s
            out["damping_ratio"] = self.damping_ratio
        return out

    # -- the nonlinear model the march integrates ----------------------------------------

    def saturate(self, command_rad: float) -> float:
        """Clip a command to the deflection limit [rad]."""
        return min(max(command_rad, -self.max_deflection_rad), self.max_deflection_rad)

    def ideal_deflection(self, command_rad: float, previous_rad: float, dt_s: float) -> float:
        """Deflection of an ideal actuator one step of ``dt_s`` after ``previous_rad`` [rad]."""
        target = self.saturate(command_rad)
        step = self.max_rate_rad_s * dt_s
        return min(max(target, previous_rad - step), previous_rad + step)

    def _on_stop(self, beta_rad: float, rate: float) -> bool:
        at_upper = beta_rad >= self.max_deflection_rad and rate > 0.0
        at_lower = beta_rad <= -self.max_deflection_rad and rate < 0.0
        return at_upper or at_lower

    def rate(self, beta_rad: float, command_rad: float) -> float:
        """Surface rate of the first-order lag [rad/s] (not for the ideal actuator)."""
        if self.order != 1:
            raise ValueError("rate() is defined for a first-order actuator only")
        rate = (self.saturate(command_rad) - beta_rad) / self.time_constant_s
        rate = min(max(rate, -self.max_rate_rad_s), self.max_rate_rad_s)
        return 0.0 if self._on_stop(beta_rad, rate) else rate

    def state_derivative(self, states: np.ndarray, command_rad: float) -> np.ndarray:
        """Derivative of the actuator states for the march, shape (n_states,).

        ``states[0]`` is the deflection [rad], ``states[1]`` (second order) the rate state
        [rad/s]; ``derivative[0]`` is the surface rate the lattice sees [rad/s].
        """
        if self.order == 1:
            return np.array([self.rate(float(states[0]), command_rad)])
        if self.order != 2:
            raise ValueError("state_derivative() is for first- and second-order actuators")
        beta, r = float(states[0]), float(states[1])
        w, z, limit = self.natural_frequency_rad_s, self.damping_ratio, self.max_rate_rad_s
        accel = w * w * (self.saturate(command_rad) - beta) - 2.0 * z * w * r
        if (r >= limit and accel > 0.0) or (r <= -limit and accel < 0.0):
            accel = 0.0
        rate = min(max(r, -limit), limit)
        return np.array([0.0 if self._on_stop(beta, rate) else rate, accel])

    # -- linear model --------------------------------------------------------------------

    def continuous_model(self) -> ct.StateSpace:
        """``aileron_command_rad -> aileron_deflection_rad`` in continuous time (no limits)."""
        names = dict(inputs=[signals.AILERON_COMMAND], outputs=[signals.AILERON_DEFLECTION])
        if self.order == 0:
            return ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]], **names)
        if self.order == 1:
            tau = self.time_constant_s
            A, B, C = [[-1.0 / tau]], [[1.0 / tau]], [[1.0]]
        else:
            w, z = self.natural_frequency_rad_s, self.damping_ratio
            A, B, C = [[0.0, 1.0], [-w * w, -2.0 * z * w]], [[0.0], [w * w]], [[1.0, 0.0]]
        return ct.ss(A, B, C, [[0.0]], states=list(self.state_names), name="actuator", **names)

    def linear_model(self, dt_s: float, hold: str = "foh") -> ct.StateSpace:
        """Discrete actuator model at the step ``dt_s`` [s], limits inactive.

        Parameters
        ----------
        dt_s : float
            Sample time [s] (the march's step).
        hold : {"foh", "zoh"}
            How the command varies between samples. ``"foh"`` (default, what the march
            does): the command is re-evaluated at every trial state and the lag integrated
            with the structure, so the command between steps is the line through ``u_k`` and
            ``u_{k+1}`` (first-order hold; a direct term ``D != 0`` remains, the algebraic
            loop is solved by the closed loop). ``"zoh"``: the command of step k is held over
            the step, ``beta_{k+1} = a beta_k + (1 - a) u_k``, ``a = exp(-dt/tau)`` for the
            lag (a sampled-data controller's hold; one step of delay as tau -> 0; the root
            locus's ``--actuator-tau-s`` model).

        Returns
        -------
        control.StateSpace
            Input ``aileron_command_rad``, output ``aileron_deflection_rad``, states
            :attr:`state_names`, sample time ``dt_s``; the ideal actuator is the gain 1.
            With ``"foh"`` the states are the deflection (and rate) shifted by the direct
            term (``beta_k = C xi_k + D u_k``), as ``scipy.signal.cont2discrete`` forms them.
        """
        if hold not in ACTUATOR_HOLDS:
            raise CaseError(f"hold = {hold!r}: choose from {list(ACTUATOR_HOLDS)}")
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise CaseError(f"dt_s = {dt_s!r}: a sample time must be > 0 [s]")
        model = self.continuous_model()
        if self.order == 0:
            A, B, C, D = model.A, model.B, model.C, model.D
        else:
            sampled = ct.sample_system(model, dt_s, method=hold)
            A, B, C, D = sampled.A, sampled.B, sampled.C, sampled.D
        return ct.ss(
            A,
            B,
            C,
            D,
            dt_s,
            inputs=[signals.AILERON_COMMAND],
            outputs=[signals.AILERON_DEFLECTION],
            states=list(self.state_names),
            name="actuator",
        )


@dataclass(frozen=True)
class SurfaceActuators:
    """One :class:`Actuator` per control surface (a wing with several surfaces).

    The march integrates the dynamic actuators' states (in surface order, each its
    :attr:`Actuator.n_states`) with the structure; an ideal surface takes its saturated,
    rate-limited command at once. Deflection and rate limits act per surface.

    Parameters
    ----------
    names : tuple of str
        Surface names, in the planform's order.
    actuators : tuple of Actuator
        The actuator of each surface.

    Examples
    --------
    >>> bank = SurfaceActuators(("flap", "aileron"), (Actuator(), Actuator(time_constant_s=0.01)))
    >>> bank.n_states
    1
    >>> beta, rate, _ = bank.deflections(np.array([0.0]), np.array([1.0, 0.0]),
    ...                                  np.zeros(2), 1e-3)
    >>> round(float(beta[0]), 6)  # the ideal flap: rate-limited to 200 deg/s over 1 ms
    0.003491
    """

    names: tuple
    actuators: tuple

    def __post_init__(self):
        if len(self.names) != len(self.actuators) or not self.names:
            raise CaseError(
                f"actuators: {len(self.actuators)} given for the surfaces {list(self.names)}; "
                "allowed: one per surface"
            )

    @classmethod
    def from_case(cls, case) -> SurfaceActuators:
        """The actuators of a case's surfaces (``[[control_surfaces]]`` fields, or the aileron's).

        Parameters
        ----------
        case : WingCase

        Returns
        -------
        SurfaceActuators
        """
        return cls(
            tuple(sf.name for sf in case.surfaces),
            tuple(
                Actuator(
                    time_constant_s=sf.actuator_time_constant_s,
                    max_deflection_rad=sf.max_deflection_rad,
                    max_rate_rad_s=sf.max_rate_rad_s,
                    natural_frequency_rad_s=sf.actuator_natural_frequency_rad_s,
                    damping_ratio=sf.actuator_damping_ratio,
                )
                for sf in case.surfaces
            ),
        )

    @property
    def n_surfaces(self) -> int:
        return len(self.actuators)

    @property
    def n_states(self) -> int:
        """States the march integrates (the dynamic actuators', in surface order)."""
        return sum(a.n_states for a in self.actuators)

    def describe(self) -> dict:
        return {name: a.describe() for name, a in zip(self.names, self.actuators, strict=True)}

    def deflections(self, states, commands_rad, previous_rad, dt_s: float):
        """Deflections, rates and the state derivative at a trial state of the march.

        Parameters
        ----------
        states : ndarray, shape (n_states,)
            The dynamic actuators' states.
        commands_rad : ndarray, shape (n_surfaces,)
            The commands [rad].
        previous_rad : ndarray, shape (n_surfaces,)
            The deflections of the last accepted step (for the ideal surfaces) [rad].
        dt_s : float
            The step [s].

        Returns
        -------
        beta_rad, betadot_rad_s : ndarray, shape (n_surfaces,)
        state_derivative : ndarray, shape (n_states,)
        """
        beta = np.empty(self.n_surfaces)
        rate = np.empty(self.n_surfaces)
        parts = []
        at = 0
        for k, act in enumerate(self.actuators):
            cmd = float(commands_rad[k])
            if act.n_states:
                own = np.asarray(states[at : at + act.n_states], dtype=float)
                at += act.n_states
                dot = act.state_derivative(own, cmd)
                beta[k], rate[k] = float(own[0]), float(dot[0])
                parts.append(dot)
            else:
                beta[k] = act.ideal_deflection(cmd, float(previous_rad[k]), dt_s)
                rate[k] = (beta[k] - float(previous_rad[k])) / dt_s
        return beta, rate, (np.concatenate(parts) if parts else np.zeros(0))
