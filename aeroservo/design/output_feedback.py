r"""Fixed-structure output feedback optimised over several models at once (CasADi + IPOPT).

Structures (:class:`ControllerStructure`)
    - a **static gain row** on a chosen sensor set, ``u = K y`` (the thesis's two-gain law
      is ``K = [g1, g2]`` on ``(bending_velocity_m_s, twist_rate_rad_s)``), optionally
      scheduled in speed, ``K(V) = K_0 + K_1 v + K_2 v^2``, ``v = (V - V_ref)/V_ref``;
    - a **low-order dynamic compensator** ``(A_c, B_c, C_c, D_c)`` with N = 1..4 states,
      defined in continuous time and mapped to every model's step by the Tustin map
      *inside* the CasADi expression (:func:`aeroservo.controllers.base.tustin`), so one
      compensator serves models of different time steps exactly as the march flies it.

Problem, for models ``i = 1..M`` (design plants, reduced), parameters ``theta`` in a box:

.. math::

    \min_{\theta} \; \frac{1}{M} \sum_i \operatorname{tr}(C_{cl,i} P_i C_{cl,i}^T)
        + \lVert D_{cl,i} \rVert_F^2
    \quad\text{s.t.}\quad
    \bar A_i P_i \bar A_i^T - P_i + B_{cl,i} B_{cl,i}^T = 0,\;
    \rho(\bar A_i) < 1,\; \bar A_i = A_{cl,i}(\theta) / \rho_i,\; |\theta| \le 1.

- **Stability with margin.** ``bar A_i`` Schur stable is every closed-loop eigenvalue with
  ``|z| < rho_i = exp(-sigma dt_i)``: a decay rate of at least ``sigma`` [1/s] at every
  model. CasADi has no eigenvalues of nonsymmetric matrices, so the NLP is posed in the
  parameters alone (issue 24): each model's Gramian ``P_i(theta)`` is *solved* inside the
  CasADi graph (the Lyapunov operator's LU, exact first and second derivatives), so the
  Lyapunov equality holds exactly at every iterate, and a guard (:class:`_DecayGuard`:
  exact eigenvalues, ``inf`` outside the decay circle) makes IPOPT's line search cut back
  any trial step that leaves the feasible set. The feasible ``theta`` are those of the
  earlier form over ``(theta, L_i)`` with ``P_i = L_i L_i^T`` (a stable loop's Gramian is
  unique), and the objective is the one it meant without its slack ``eps I``, so the KKT
  points in ``theta`` are the same as that form's would be with ``eps -> 0``; that form
  stopped at IPOPT's iteration limit on half the full preset's starts (restoration phases:
  the Lyapunov rows' scales differ by 1e5 between models and a Newton step in ``L`` near
  the decay circle leaves it), and its slack biased the objective (1.5-7 x at the wing's
  90-130 m/s models). At the end point the decay rate is
  also proved the Lyapunov way: ``P_i`` of the slackened equation (``+ eps I``) positive
  definite, its residual recorded (``constraint_violation``, below 1).
- **Objective.** ``P_i`` is the controllability Gramian of the loop with ``A_cl /
  rho_i``, so the objective is the *shifted* H2 norm squared of the
  gust (unit intensity) to the Bryson-scaled performance (tip twist, aileron deflection,
  aileron rate): an upper bound of the ordinary H2 norm, equal to it as ``sigma -> 0``.
  Control effort is part of it through the scaled aileron channels.
- **Multi-start**: seeded uniform samples of the box, kept when every model's loop meets
  the decay rate (exact eigenvalues of the reduced loops). IPOPT (MUMPS) with box bounds.
- **From any start** (issue 22 item 2): when the samples give fewer than ``n_starts``, the
  stabilisation phase (:func:`aeroservo.design.stabilise.stabilise`: the worst decay
  shortfall over the models minimised through a Kreisselmeier-Steinhauser surrogate with
  exact eigenvalue sensitivities) drives infeasible starts -- the open loop for a static
  structure, then the missed samples in seeded order -- into the decay circle, and IPOPT
  starts from there. Before any of it, a plant mode outside the decay circle that the
  aileron cannot move or the sensors cannot see (PBH) is refused with a one-line error.
- **Damping ratio** (optional, ``damping_ratio``): every complex pole of every reduced loop
  with damping ``>= zeta``, enforced after IPOPT by an exact-eigenvalue search per start
  (:func:`_damping_stage`; why not a Lyapunov form: there); unreachable, the decay-rate
  optimum is returned with ``damping_met = False``.
- Every start's result is re-evaluated with NumPy/SciPy (exact eigenvalues, Lyapunov
  solve); the best feasible one is returned, a start whose IPOPT solve converged before
  one that did not (``solver["chosen"]`` says why).
- **IPOPT's account** (issue 20 item 5): each start records its return status, iteration
  count and constraint violation (the end point's Lyapunov certificate against its slack
  ``eps``: below 1 its Gramian proves the decay rate); ``SynthesisResult.converged``,
  ``.failure`` and ``.requirement_row()`` say whether the returned parameters come from a
  converged solve. A failed solve is reported, never a stop: an end point that misses the
  decay rate gives way to its (feasible) start, and when neither the samples nor the
  stabilisation phase meet the decay rate the least unstable law (the phase's best point)
  is returned flagged ``"no feasible start"``, so the design certifies it and says why --
  unless that law leaves a model unstable: then
  :class:`aeroservo.design.stabilise.NoStabilisingPointError` names the speed that resists
  and every model's spectral radius. :func:`evaluate_objective` is that NumPy
  evaluation, the reference of the grid-search test.
- **Margins** (optional, ``margins = (gain_margin_db, phase_margin_deg)``): the margins are
  not in the NLP (a loop's margin is not smooth in the gains), but the starts end at
  different local optima: each one's two-sided gain margin and phase margin at the actuator
  are evaluated on the reduced loops (:func:`aeroservo.design.certificate.loop_margins`),
  and the best objective among the starts that meet both at every model is returned;
  when none does, the best objective with ``margins_met = False``.
"""

from __future__ import annotations

import dataclasses
import math
import time

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.optimize

from aeroservo.controllers.base import tustin
from aeroservo.design.certificate import (
    frequency_grid,
    input_loops,
    loop_margins,
    loop_response,
    sensor_response,
)
from aeroservo.design.closed_loop import closed_loop_matrices, matrix_ops
from aeroservo.design.region import region_shortfall
from aeroservo.design.stabilise import (
    NoStabilisingPointError,
    Stabilisation,
    decay_shortfalls,
    fixed_modes,
    stabilise,
)
from aeroservo.errors import CaseError, SolverError

__all__ = [
    "ControllerStructure",
    "SynthesisResult",
    "evaluate_objective",
    "synthesize",
]

SCHEDULES = {"none": 1, "linear": 2, "quadratic": 3}
#: Positive-definite slack of the Lyapunov certificate at a start's end point
#: (:meth:`_Problem.constraint_violation`), relative to the largest entry of the model's
#: B_w B_w^T: it makes the right-hand side definite. Not in the objective (on the wing's
#: reduced models it multiplied the 90-130 m/s terms by 1.5-7).
_EPS_REL = 1e-6


@dataclasses.dataclass(frozen=True)
class ControllerStructure:
    """A fixed controller structure and the box of its parameters.

    Parameters
    ----------
    sensors : tuple of str
        Sensors the controller reads (order of the gain columns).
    gain_bounds : tuple of float
        ``|K_j| <= gain_bounds[j]`` for the static gain (or ``D_c``), SI units of
        aileron rad per sensor unit.
    n_states : int
        0: static gain; 1..4: continuous dynamic compensator.
    schedule : str
        ``"none" | "linear" | "quadratic"`` gain scheduling in speed (static only).
    reference_speed_m_s : float
        ``V_ref`` of the schedule [m/s].
    pole_bound_rad_s : float
        ``|A_c| <= pole_bound_rad_s`` entrywise (dynamic only) [rad/s]; ``B_c`` is bounded
        by ``pole_bound_rad_s * gain_bounds`` and ``C_c`` by 1.
    n_inputs : int
        Control inputs (surfaces) the law commands: the gain ``K`` (or ``D_c``) is
        ``n_inputs x n_y`` (each row bounded by ``gain_bounds``), ``C_c`` is
        ``n_inputs x N``; the parameters are ordered row by row (surface by surface).
    """

    sensors: tuple
    gain_bounds: tuple
    n_states: int = 0
    schedule: str = "none"
    reference_speed_m_s: float = 100.0
    pole_bound_rad_s: float = 200.0
    n_inputs: int = 1

    def __post_init__(self):
        if len(self.gain_bounds) != len(self.sensors):
            raise CaseError(
                f"gain_bounds has {len(self.gain_bounds)} entries; one per sensor "
                f"({len(self.sensors)}) is required"
            )
        if any(not (math.isfinite(b) and b > 0) for b in self.gain_bounds):
            raise CaseError(f"gain_bounds = {list(self.gain_bounds)}: each must be > 0")
        if self.n_states not in range(0, 5):
            raise CaseError(f"n_states = {self.n_states!r}: allowed 0 (static) .. 4")
        if self.schedule not in SCHEDULES:
            raise CaseError(f"schedule = {self.schedule!r}: choose from {list(SCHEDULES)}")
        if self.schedule != "none" and self.n_states > 0:
            raise CaseError("schedule applies to static gains only (n_states = 0)")
        if not (isinstance(self.n_inputs, int) and self.n_inputs >= 1):
            raise CaseError(f"n_inputs = {self.n_inputs!r}: allowed an integer >= 1")

    @property
    def n_y(self) -> int:
        return len(self.sensors)

    @property
    def n_params(self) -> int:
        N, ny, nu = self.n_states, self.n_y, self.n_inputs
        if N == 0:
            return SCHEDULES[self.schedule] * ny * nu
        return N * N + N * ny + nu * N + nu * ny

    def basis(self, speed_m_s: float) -> np.ndarray:
        """The schedule's basis ``(1, v, v^2)[:n_basis]``, ``v = (V - V_ref) / V_ref``.

        Examples
        --------
        >>> from aeroservo.design.output_feedback import ControllerStructure
        >>> ControllerStructure(("twist_rate_rad_s",), (0.5,), schedule="quadratic",
        ...                     reference_speed_m_s=100.0).basis(150.0)
        array([1.  , 0.5 , 0.25])
        """
        v = (speed_m_s - self.reference_speed_m_s) / self.reference_speed_m_s
        return np.array([1.0, v, v * v])[: SCHEDULES[self.schedule]]

    def continuous(self, theta):
        """``(A_c, B_c, C_c, D_c)`` of a dynamic structure from scaled parameters.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.output_feedback import ControllerStructure
        >>> structure = ControllerStructure(("twist_rate_rad_s",), (0.5,), n_states=1)
        >>> Ac, Bc, Cc, Dc = structure.continuous(np.array([-0.1, 0.2, 1.0, 0.4]))
        >>> float(Ac[0, 0]), float(Dc[0, 0])   # scaled by 200 rad/s and by the bound 0.5
        (-20.0, 0.2)
        """
        N, ny = self.n_states, self.n_y
        bounds = np.asarray(self.gain_bounds, dtype=float)
        w = self.pole_bound_rad_s
        i = 0

        def take(k):
            nonlocal i
            out = theta[i : i + k]
            i += k
            return out

        Ac = _reshape(take(N * N), N, N) * w
        Bc = (
            _reshape(take(N * ny), N, ny) * (w * bounds)[None, :]
            if _isnp(theta)
            else (_reshape(take(N * ny), N, ny) @ _diag(w * bounds))
        )
        nu = self.n_inputs
        Cc = _reshape(take(nu * N), nu, N)
        Dd = take(nu * ny)
        Dc = (
            _reshape(Dd, nu, ny) * bounds[None, :]
            if _isnp(theta)
            else (_reshape(Dd, nu, ny) @ _diag(bounds))
        )
        return Ac, Bc, Cc, Dc

    def discrete(self, theta, speed_m_s: float, dt_s: float, phi=None):
        """``(A_d, B_d, C_d, D_d)`` at a model (NumPy or CasADi ``theta``; ``phi`` and
        ``dt_s`` may be CasADi symbols, ``phi`` then replacing the speed basis).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.output_feedback import ControllerStructure
        >>> structure = ControllerStructure(("twist_rate_rad_s",), (0.5,), schedule="linear",
        ...                                 reference_speed_m_s=100.0)
        >>> Dd = structure.discrete(np.array([0.4, 0.2]), 150.0, 0.005)[3]
        >>> float(Dd[0, 0])   # (0.4 + 0.2 x 0.5) x 0.5
        0.25
        """
        if self.n_states == 0:
            if phi is None:
                phi = self.basis(speed_m_s)
            nb, ny, nu = phi.shape[0], self.n_y, self.n_inputs
            bounds = np.asarray(self.gain_bounds, dtype=float)
            if nu > 1:  # rows of theta: (K_11 .. K_1ny, K_21 ..) per basis function
                T = _reshape(theta, nb, nu * ny)
                if _isnp(theta):
                    K = (phi[None, :] @ T).reshape(nu, ny) * bounds[None, :]
                else:
                    row = phi.T @ T if not _isnp(phi) else phi[None, :] @ T
                    K = _reshape(row, nu, ny) @ _diag(bounds)
                return _zeros(theta, 0, 0), _zeros(theta, 0, ny), _zeros(theta, nu, 0), K
            T = _reshape(theta, nb, ny)
            if _isnp(theta):
                K = (phi[None, :] @ T) * bounds[None, :]
            else:
                K = (phi.T @ T if not _isnp(phi) else phi[None, :] @ T) @ _diag(bounds)
            return _zeros(theta, 0, 0), _zeros(theta, 0, ny), _zeros(theta, 1, 0), K
        continuous = self.continuous(theta)
        return tustin(*continuous, dt_s, linalg=matrix_ops(*continuous)[2:])

    def gains_si(self, theta) -> np.ndarray:
        """Static gains: ``(n_basis, n_y)`` schedule coefficients in SI units
        (``(n_basis, n_inputs, n_y)`` with several inputs).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.output_feedback import ControllerStructure
        >>> two = ControllerStructure(("bending_velocity_m_s", "twist_rate_rad_s"), (0.2, 0.5))
        >>> two.gains_si(np.array([1.0, -1.0]))
        array([[ 0.2, -0.5]])
        """
        if self.n_states:
            raise CaseError("gains_si is for static structures (n_states = 0)")
        if self.n_inputs > 1:
            T = np.asarray(theta, dtype=float).reshape(
                SCHEDULES[self.schedule], self.n_inputs, self.n_y
            )
            return T * np.asarray(self.gain_bounds)[None, None, :]
        T = np.asarray(theta, dtype=float).reshape(SCHEDULES[self.schedule], self.n_y)
        return T * np.asarray(self.gain_bounds)[None, :]

    def to_json(self) -> dict:
        """The structure's fields, JSON-compatible.

        Examples
        --------
        >>> from aeroservo.design.output_feedback import ControllerStructure
        >>> ControllerStructure(("twist_rate_rad_s",), (0.5,)).to_json()["gain_bounds"]
        (0.5,)
        """
        return dataclasses.asdict(self)


def _isnp(x) -> bool:
    return isinstance(x, np.ndarray)


def _reshape(v, r, c):
    if _isnp(v):
        return np.asarray(v).reshape(r, c)
    # casadi reshapes column-major; transpose to read row-major like NumPy
    return ca.reshape(v, c, r).T


def _diag(v):
    return ca.diag(ca.DM(v))


def _zeros(like, r, c):
    if _isnp(like):
        return np.zeros((r, c))
    return ca.DM.zeros(r, c)


@dataclasses.dataclass(frozen=True, eq=False)
class SynthesisResult:
    """Outcome of :func:`synthesize`.

    Attributes
    ----------
    structure : ControllerStructure
    theta : ndarray, shape (n_params,)
        Best parameters (scaled, in [-1, 1]).
    objective : float
        Mean shifted H2 norm squared over the models at ``theta`` (NumPy evaluation).
    h2_norms : ndarray, shape (n_models,)
        Ordinary H2 norms (sigma = 0) of each loop at ``theta``.
    spectral_radii : ndarray, shape (n_models,)
        Of each reduced loop.
    starts : list of dict
        Per start: ``objective`` (None if infeasible), IPOPT's ``ipopt_status``,
        ``ipopt_iterations`` and ``constraint_violation`` (the Lyapunov certificate's
        residual against its slack at the end point, inf where its Gramian is not positive
        definite: below 1 it proves the decay rate), ``converged`` (a converged status, a
        violation below 1 and the end point kept), ``from_start`` (IPOPT's end point missed
        the decay rate: the start itself was kept), ``damping_stage_evaluations``,
        ``seconds``.
    seconds : float
    damping_met : bool
        False when a ``damping_ratio`` was asked and no start reached it: ``theta`` is then
        the decay-rate optimum (the certificate reports the shortfall).
    margins_met : bool or None
        With ``margins``: whether the returned start meets them on every reduced loop (False:
        no start did, the best objective is returned); None without.
    solver : dict
        IPOPT's account of ``theta``: ``start`` (its index in ``starts``), ``status``,
        ``iterations``, ``constraint_violation``, ``converged``, ``from_start``,
        ``converged_starts`` of ``starts``, and ``chosen`` (why that start: one line).
    """

    structure: ControllerStructure
    theta: np.ndarray
    objective: float
    h2_norms: np.ndarray
    spectral_radii: np.ndarray
    starts: list
    seconds: float
    damping_met: bool = True
    margins_met: bool | None = None
    solver: dict = dataclasses.field(default_factory=dict)

    @property
    def converged(self) -> bool:
        """IPOPT converged at the start the returned parameters come from.

        Examples
        --------
        One IPOPT iteration is not a converged solve:

        >>> from aeroservo.design import output_feedback as of
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> structure = of.ControllerStructure(("twist_rate_rad_s",), (0.2,))
        >>> of.synthesize([torsion_mode_plant()], structure, n_starts=1, max_iter=1).converged
        False
        """
        return bool(self.solver.get("converged", False))

    @property
    def failure(self) -> str | None:
        """One line naming a failed or infeasible solve (None when IPOPT converged).

        Examples
        --------
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> from aeroservo.design.output_feedback import ControllerStructure, synthesize
        >>> best = synthesize([torsion_mode_plant()],
        ...                   ControllerStructure(("twist_rate_rad_s",), (0.2,)), n_starts=1,
        ...                   max_iter=1)
        >>> best.failure  # doctest: +ELLIPSIS
        'synthesis: IPOPT Maximum_Iterations_Exceeded after 1 iterations...'
        """
        if self.converged:
            return None
        s = self.solver
        if not s:
            return "synthesis: no IPOPT record"
        if s.get("fixed_mode"):
            return (
                f"synthesis: {s['fixed_mode']}; the least unstable law decays at "
                f"{s['best_decay_rate_1_s']:.3g} 1/s (worst at {s['worst_speed_m_s']:g} m/s) "
                "and is certified instead"
            )
        if s.get("status") == "no feasible start":
            return (
                f"synthesis: no parameters in the box meet the decay rate "
                f"{s['required_decay_rate_1_s']:g} 1/s at every model ({s['samples']} seeded "
                f"samples, then the stabilisation phase from {len(s.get('stabilisation', []))} "
                f"starts); the least unstable law decays at {s['best_decay_rate_1_s']:.3g} 1/s "
                f"(worst at {s['worst_speed_m_s']:g} m/s) and is certified instead (widen "
                "gain_bounds, lower the decay rate or drop speeds)"
            )
        violation = s.get("constraint_violation")
        how = f"IPOPT {s['status']} after {s['iterations']} iterations" + (
            "" if violation is None else f", constraint violation {violation:.3g} x slack"
        )
        kept = (
            "its end point missed the decay rate, the start itself was kept"
            if s.get("from_start")
            else "its end point was kept"
        )
        return (
            f"synthesis: {how} at start {s['start']} ({s['converged_starts']} of "
            f"{s['starts']} starts converged); {kept}: not an optimum (raise n_starts, "
            "widen gain_bounds or lower the decay rate)"
        )

    def requirement_row(self) -> dict:
        """The synthesis as a requirement row (``name``, ``required``, ``measured``,
        ``passed``, ``shortfall``): measured 1 when IPOPT converged, else 0.

        Examples
        --------
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> from aeroservo.design.output_feedback import ControllerStructure, synthesize
        >>> best = synthesize([torsion_mode_plant()],
        ...                   ControllerStructure(("twist_rate_rad_s",), (0.2,)), n_starts=1)
        >>> row = best.requirement_row()
        >>> row["name"], row["passed"]
        ('synthesis_converged (IPOPT Solve_Succeeded)', True)
        """
        met = self.converged
        return {
            "name": f"synthesis_converged (IPOPT {self.solver.get('status', 'no start')})",
            "required": 1.0,
            "measured": 1.0 if met else 0.0,
            "passed": met,
            "shortfall": None if met else 1.0,
            "reason": self.failure,
            # no feasible start: where the slowest loop was (explain_shortfalls looks there)
            "worst_speed_m_s": self.solver.get("worst_speed_m_s"),
        }

    def controller(self, speed_m_s: float, dt_s: float):
        """The discrete controller ``(A_d, B_d, C_d, D_d)`` at a speed and step.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
        >>> from aeroservo.design.output_feedback import ControllerStructure, synthesize
        >>> best = synthesize([plant], ControllerStructure(("twist_rate_rad_s",), (0.2,)),
        ...                   n_starts=1, seed=0)
        >>> Ad, Bd, Cd, Dd = best.controller(100.0, 0.005)
        >>> Ad.shape, Dd.shape   # a static gain: no states
        ((0, 0), (1, 1))
        """
        return self.structure.discrete(self.theta, speed_m_s, dt_s)


def _worst_margins(plants, structure, theta, responses) -> tuple[float, float]:
    """Worst two-sided gain margin [dB] and phase margin [deg] of the loops at ``theta``."""
    gm, pm = math.inf, math.inf
    for plant, response in zip(plants, responses, strict=True):
        ctrl = structure.discrete(theta, plant.speed_m_s, plant.dt_s)
        omega = frequency_grid(plant.dt_s)
        if structure.n_inputs > 1:  # loop-at-a-time at each surface input
            for j in range(structure.n_inputs):

                def at_input(om, response=response, ctrl=ctrl, j=j):
                    return input_loops(response, ctrl, om)[:, j]

                low, high, phase = loop_margins(at_input(omega), omega, at_input)
                gm, pm = min(gm, -low, high), min(pm, phase)
            continue

        def evaluate(om, response=response, ctrl=ctrl):
            return loop_response(response, ctrl, om)

        low, high, phase = loop_margins(evaluate(omega), omega, evaluate)
        gm, pm = min(gm, -low, high), min(pm, phase)
    return float(gm), float(pm)


#: Weight of the relative margin shortfall in the margin stage's penalised objective
#: ``f (1 + w s)``: 3.6 % short of 45 deg (43.4 deg) multiplies f by 4.6.
_MARGIN_PENALTY = 100.0


def _margin_stage(plants, structure, theta, sigma, zeta, margins, responses):
    """Nelder-Mead on the objective times ``1 + w x`` the relative margin shortfall, from the
    best start (decay rate and damping as in :func:`_damping_stage`: infinite where missed).
    Returns ``(theta, objective, evaluations)``, ``theta`` None when the end point still
    misses a margin."""

    def shortfall(th):
        gm, pm = _worst_margins(plants, structure, th, responses)
        # relative shortfalls (a zero requirement can only be met: its term is 0)
        pairs = zip(margins, (gm, pm), strict=True)
        return sum(max(0.0, req - got) / max(req, 1e-9) for req, got in pairs)

    def f(th):
        if np.max(np.abs(th)) > 1.0:
            return math.inf
        value = evaluate_objective(plants, structure, th, sigma, zeta)
        return value * (1.0 + _MARGIN_PENALTY * shortfall(th)) if math.isfinite(value) else value

    f0 = f(theta)
    res = scipy.optimize.minimize(
        lambda th: min(f(th), 1e300),
        theta,
        method="Nelder-Mead",
        options={"xatol": 1e-6, "fatol": 1e-9 * f0, "maxfev": 100 * structure.n_params},
    )
    th = np.clip(np.asarray(res.x, dtype=float), -1.0, 1.0)
    if not (math.isfinite(f(th)) and shortfall(th) == 0.0):
        return None, math.inf, int(res.nfev)
    return th, evaluate_objective(plants, structure, th, sigma, zeta), int(res.nfev)


def _check_margins(margins) -> None:
    if margins is not None and not (
        len(margins) == 2 and all(isinstance(m, (int, float)) and math.isfinite(m) for m in margins)
    ):
        raise CaseError(f"margins = {margins!r}: must be (gain_margin_db, phase_margin_deg)")


def _select_with_margins(plants, structure, records, margins, sigma, zeta):
    """``(theta, objective, met)`` of the best start meeting ``margins`` (each start's
    reduced-loop margins recorded); when none does, the margin stage from the best start;
    ``(None, inf, False)`` when that misses them too."""
    responses = [sensor_response(p) for p in plants]
    best, best_f, best_rank, first, first_rank = None, math.inf, None, None, None
    for rec in records:
        rank = _rank(rec, rec["objective"])
        if rank is None:
            continue
        theta = np.asarray(rec["theta"], dtype=float)
        gm, pm = _worst_margins(plants, structure, theta, responses)
        rec["gain_margin_db"], rec["phase_margin_deg"] = gm, pm
        if first_rank is None or rank[1:] < first_rank:  # the margin stage's start
            first, first_rank = theta, rank[1:]
        met = gm >= margins[0] and pm >= margins[1] and not rank[0]
        if met and (best_rank is None or rank < best_rank):
            best, best_f, best_rank = theta, rec["objective"], rank
    if best is None and first is not None:
        best, best_f, evaluations = _margin_stage(
            plants, structure, first, sigma, zeta, margins, responses
        )
        records.append({"margin_stage_evaluations": evaluations, "objective": None})
        if best is not None:
            records[-1].update(objective=best_f, theta=best.tolist())
    return best, best_f, best is not None


def _loop(plant, structure, theta):
    ctrl = structure.discrete(theta, plant.speed_m_s, plant.dt_s)
    return closed_loop_matrices(plant.matrices(), *ctrl)


def evaluate_objective(
    plants, structure: ControllerStructure, theta, decay_rate_1_s=0.0, damping_ratio=0.0
):
    """The synthesis objective evaluated with NumPy/SciPy (``inf`` where infeasible).

    Parameters
    ----------
    plants : sequence of DesignPlant
    structure : ControllerStructure
    theta : array_like, shape (n_params,)
        Scaled parameters.
    decay_rate_1_s : float
        Required decay rate ``sigma`` [1/s].
    damping_ratio : float
        Required damping ratio of every complex pole, 0: none (exact eigenvalues,
        :func:`aeroservo.design.region.region_shortfall`).

    Returns
    -------
    float
        Mean over models of ``tr(C P C^T) + ||D||_F^2`` with ``P`` the Gramian of
        ``A_cl / rho`` (without the ``epsilon`` slack); ``inf`` when some model's loop has
        ``|z| >= rho = exp(-sigma dt)`` or, with ``damping_ratio``, a complex pole of lower
        damping.

    Examples
    --------
    No feedback on the toy wing: the H2 norm of its Bryson-scaled outputs (finite: the
    open loop is stable); a decay rate the open loop lacks makes it infinite.

    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.output_feedback import ControllerStructure, evaluate_objective
    >>> structure = ControllerStructure(("twist_rate_rad_s",), (0.2,))
    >>> bool(np.isfinite(evaluate_objective([plant], structure, np.zeros(1))))
    True
    >>> evaluate_objective([plant], structure, np.zeros(1), decay_rate_1_s=5.0)
    inf
    """
    theta = np.asarray(theta, dtype=float)
    total = 0.0
    for plant in plants:
        A, B, C, D = _loop(plant, structure, theta)
        rho = math.exp(-decay_rate_1_s * plant.dt_s)
        z = np.linalg.eigvals(A)
        if np.max(np.abs(z)) >= rho:
            return math.inf
        if damping_ratio > 0 and region_shortfall(z, plant.dt_s, 0.0, damping_ratio) >= 0:
            return math.inf
        P = scipy.linalg.solve_discrete_lyapunov(A / rho, B @ B.T)
        total += float(np.trace(C @ P @ C.T) + np.sum(D * D))
    return total / len(plants)


def _h2_and_radius(plants, structure, theta):
    h2, radii = [], []
    for plant in plants:
        A, B, C, D = _loop(plant, structure, theta)
        r = float(np.max(np.abs(np.linalg.eigvals(A))))
        radii.append(r)
        if r >= 1:
            h2.append(math.inf)
            continue
        P = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T)
        h2.append(math.sqrt(max(float(np.trace(C @ P @ C.T) + np.sum(D * D)), 0.0)))
    return np.array(h2), np.array(radii)


def _feasible(plants, structure, theta, sigma, zeta=0.0) -> bool:
    for plant in plants:
        z = np.linalg.eigvals(_loop(plant, structure, theta)[0])
        if np.max(np.abs(z)) >= math.exp(-sigma * plant.dt_s):
            return False
        if zeta > 0 and region_shortfall(z, plant.dt_s, 0.0, zeta) >= 0:
            return False
    return True


def _damping_stage(plants, structure, candidates, sigma, zeta):
    """The damping requirement by an exact-eigenvalue search: Nelder-Mead on
    :func:`evaluate_objective` (infinite where a complex pole has less damping, or outside
    the box) from the best candidate that meets it. Returns ``(theta, objective,
    evaluations)``; ``(first candidate, inf, 0)`` when no candidate meets it.

    Why not a Lyapunov constraint in the NLP as for the decay rate: one for the damping disk
    (:mod:`aeroservo.design.region`) was tried, and IPOPT hit its iteration limit on every
    start (luton1991, 60 and 129 m/s, zeta 0.016) -- the disk's Gramian reaches 1e7 near
    the slow real poles and the equality became too ill-conditioned; and the disk is
    conservative away from its tangency (zeta 0.025 needed at 226 rad/s for 0.016), which
    bought damping with phase margin (demo: PM 40 deg). The exact region has neither."""

    def f(th):
        if np.max(np.abs(th)) > 1.0:
            return math.inf
        return evaluate_objective(plants, structure, th, sigma, zeta)

    values = [f(th) for th in candidates]
    k = int(np.argmin(values))
    if not math.isfinite(values[k]):
        return candidates[0], math.inf, 0
    res = scipy.optimize.minimize(
        lambda th: min(f(th), 1e300),
        candidates[k],
        method="Nelder-Mead",
        options={"xatol": 1e-7, "fatol": 1e-9 * values[k], "maxfev": 200 * structure.n_params},
    )
    th = np.asarray(res.x, dtype=float)
    value = f(th)
    if not value <= values[k]:
        return candidates[k], values[k], int(res.nfev)
    return th, value, int(res.nfev)


def _model_function(structure, n, n_w, n_z):
    """One CasADi (MX) function for every model of order ``n``: the objective term
    ``tr(C P C^T) + ||D||_F^2`` from ``theta`` and the model's data, the Gramian ``P`` of
    ``A_cl / rho`` solved inside the graph (:func:`aeroservo.design.gla.
    discrete_lyapunov_symbolic`: one LU of the Lyapunov operator, whose derivatives CasADi
    knows, so IPOPT gets the exact gradient and Hessian).

    The models enter as *parameters*, so CasADi differentiates this graph once and reuses
    the derivatives for every model (building the derivatives of eight separate graphs took
    3-6 minutes on the loaded machine); :data:`_MODEL_FUNCTIONS` keeps it for every later
    synthesis of the same structure and sizes."""
    key = (structure, n, n_w, n_z)
    if key in _MODEL_FUNCTIONS:
        return _MODEL_FUNCTIONS[key]
    from aeroservo.design.gla import discrete_lyapunov_symbolic

    ny, nu = structure.n_y, structure.n_inputs
    theta = ca.MX.sym("theta", structure.n_params)
    shapes = [
        (n, n),
        (n, nu),
        (n, n_w),
        (ny, n),
        (ny, nu),
        (ny, n_w),
        (n_z, n),
        (n_z, nu),
        (n_z, n_w),
    ]
    mats = [ca.MX.sym(f"m{i}", *shape) for i, shape in enumerate(shapes)]
    rho, dt = ca.MX.sym("rho"), ca.MX.sym("dt")
    nb = SCHEDULES[structure.schedule] if structure.n_states == 0 else 1
    phi = ca.MX.sym("phi", nb)
    ctrl = structure.discrete(theta, 0.0, dt, phi=phi)
    A, B, C, D = closed_loop_matrices(mats, *ctrl)
    P = discrete_lyapunov_symbolic(A / rho, B @ B.T)
    f = ca.trace(C @ P @ C.T) + ca.sumsqr(D)
    fn = ca.Function("model", [theta, *mats, rho, dt, phi], [f])
    _MODEL_FUNCTIONS.clear()  # one structure at a time: a design keeps re-using it
    _MODEL_FUNCTIONS[key] = fn
    return fn


#: The model function of the last structure and sizes (:func:`_model_function`).
_MODEL_FUNCTIONS: dict = {}


def _pad(plant, n):
    """The plant's matrices with ``n - order`` decoupled states (A = 0, B = 0, C = 0): the
    transfer matrices are unchanged, the padded Gramian block is zero."""
    mats = list(plant.matrices())
    k = mats[0].shape[0]
    if k == n:
        return mats
    A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw = mats
    A2 = np.zeros((n, n))
    A2[:k, :k] = A

    def rows(M):
        out = np.zeros((n, M.shape[1]))
        out[:k] = M
        return out

    def cols(M):
        out = np.zeros((M.shape[0], n))
        out[:, :k] = M
        return out

    return [A2, rows(Bu), rows(Bw), cols(Cy), Dyu, Dyw, cols(Cz), Dzu, Dzw]


class _DecayGuard(ca.Callback):
    """``0`` where every model's loop meets the decay rate on exact eigenvalues, ``inf``
    elsewhere (zero derivatives): added to the objective, it makes IPOPT's line search cut
    back any trial step that leaves the feasible set (an evaluation error), so every
    iterate IPOPT accepts is a stable loop and its Gramian the objective's."""

    def __init__(self, plants, structure, sigma):
        ca.Callback.__init__(self)
        self.plants, self.structure, self.sigma = list(plants), structure, sigma
        self.construct("decay_guard", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.structure.n_params, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def eval(self, arg):
        theta = np.asarray(arg[0], dtype=float).ravel()
        met = _feasible(self.plants, self.structure, theta, self.sigma)
        return [0.0 if met else math.inf]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        x, out = ca.MX.sym("x", self.structure.n_params), ca.MX.sym("out", 1)
        return ca.Function(
            name, [x, out], [ca.MX.zeros(1, self.structure.n_params)], inames, onames, opts
        )


def _build_nlp(plants, structure, sigma, gust=None):
    """The NLP in the parameters alone: the mean of one shared model function per model
    (see :func:`_model_function`; each model's Gramian solved inside it, so the Lyapunov
    equality holds exactly at every iterate) plus the decay-rate guard
    (:class:`_DecayGuard`); with ``gust = (GustLoadSpec, gust-band plants)`` the gust-load
    objective added and its constraints as the NLP's ``g``
    (:func:`aeroservo.design.gla.gust_load_terms`). Returns ``(nlp, sizes, eps, n_pad,
    lbg, ubg, guard)``: ``sizes`` the loops' orders, ``eps`` the slack of the Lyapunov
    certificate of each model (:meth:`_Problem.constraint_violation`)."""
    n = max(p.system.nstates for p in plants)
    n_w = plants[0].matrices()[2].shape[1]
    n_z = plants[0].n_z
    fn = _model_function(structure, n, n_w, n_z)
    theta = ca.MX.sym("theta", structure.n_params)
    objective, sizes, eps = 0, [], []
    for plant in plants:
        mats = _pad(plant, n)
        rho = math.exp(-sigma * plant.dt_s)
        Bw = mats[2]
        eps.append(_EPS_REL * max(float(np.max(np.abs(Bw @ Bw.T))), 1e-12))
        phi = structure.basis(plant.speed_m_s) if structure.n_states == 0 else np.ones(1)
        objective = objective + fn(theta, *[ca.DM(M) for M in mats], rho, plant.dt_s, phi)
        sizes.append(plant.system.nstates + structure.n_states)
    guard = _DecayGuard(plants, structure, sigma)
    nlp = {"x": theta, "f": objective / len(plants) + guard(theta)}
    lbg = ubg = np.zeros(0)
    if gust is not None:
        from aeroservo.design.gla import gust_load_terms

        terms = gust_load_terms(gust[1], structure, theta, gust[0])
        nlp = {"x": theta, "f": nlp["f"] + terms.objective, "g": terms.g}
        lbg, ubg = np.asarray(terms.lower), np.asarray(terms.upper)
    return nlp, sizes, eps, n, lbg, ubg, guard


#: IPOPT's return statuses of a converged solve (``Solved_To_Acceptable_Level``: within
#: its ``acceptable_*`` tolerances, which the constraint check below then judges).
_CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _ipopt(nlp, max_iter):
    return ca.nlpsol(
        "synth",
        "ipopt",
        nlp,
        {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            # a trial step out of the feasible set is an evaluation error IPOPT cuts back
            # (the guard's inf), not a warning worth printing
            "show_eval_warnings": False,
            "ipopt.max_iter": int(max_iter),
            "ipopt.tol": 1e-8,
        },
    )


@dataclasses.dataclass(frozen=True, eq=False)
class _Problem:
    """What every start of one synthesis shares (the NLP's layout and the models)."""

    plants: list
    structure: ControllerStructure
    sigma: float
    zeta: float
    sizes: list
    eps: list
    n_pad: int
    lbg: np.ndarray | float = 0.0
    ubg: np.ndarray | float = 0.0
    #: ``(GustLoadSpec, gust-band plants)`` or None (see :func:`_build_nlp`)
    gust: tuple | None = None
    #: the NLP's decay-rate guard (a CasADi callback: kept alive with the solver)
    guard: object = None

    def bounds(self):
        n_th = self.structure.n_params
        return -np.ones(n_th), np.ones(n_th)

    def constraint_violation(self, theta) -> float:
        """The Lyapunov certificate of the decay rate at ``theta``: ``P_i`` solved with the
        slack, ``bar A_i P_i bar A_i^T - P_i + B_i B_i^T + eps_i I = 0`` (SciPy), and its
        residual ``R_i`` against the slack, ``max_i n_i max|R_i| / eps_i``; ``inf`` where a
        ``P_i`` is not positive definite. Below 1, ``B B^T + eps I + R`` is positive
        definite (``||R||_2 <= n max|R_ij|``), so ``P_i > 0`` proves the decay rate by
        Lyapunov's theorem, independently of the eigenvalues the guard reads."""
        worst = 0.0
        for plant, e in zip(self.plants, self.eps, strict=True):
            A, B, _, _ = _loop(plant, self.structure, theta)
            Abar = A / math.exp(-self.sigma * plant.dt_s)
            Q = B @ B.T + e * np.eye(A.shape[0])
            P = scipy.linalg.solve_discrete_lyapunov(Abar, Q)
            P = 0.5 * (P + P.T)
            try:
                np.linalg.cholesky(P)
            except np.linalg.LinAlgError:
                return math.inf
            R = Abar @ P @ Abar.T - P + Q
            worst = max(worst, A.shape[0] * float(np.max(np.abs(R))) / e)
        return worst


def _run_start(solver, problem: _Problem, th0):
    """One IPOPT start and what is kept of it: ``(record, theta, objective, decay_theta,
    decay_objective)``. When IPOPT's end point misses the decay rate (a failed solve), the
    start itself (feasible by construction) stands in for it, so a failed solve is
    reported, never the reason a design stops."""
    plants, structure, sigma, zeta = problem.plants, problem.structure, problem.sigma, problem.zeta
    ts = time.perf_counter()
    lbx, ubx = problem.bounds()
    x0 = np.clip(np.asarray(th0, dtype=float), lbx, ubx)
    if problem.gust is None:
        sol = solver(x0=x0, lbx=lbx, ubx=ubx)
    else:
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=problem.lbg, ubg=problem.ubg)
    stats = solver.stats()
    status = str(stats.get("return_status", ""))
    th = np.clip(np.asarray(sol["x"]).ravel()[: structure.n_params], -1, 1)
    f = evaluate_objective(plants, structure, th, sigma)
    from_start = not math.isfinite(f)
    if from_start:
        th, f = np.asarray(th0, dtype=float), evaluate_objective(plants, structure, th0, sigma)
    violation = problem.constraint_violation(th)
    decay_th, decay_f = th, f
    polished = None
    converged = status in _CONVERGED and violation < 1.0 and not from_start
    if zeta > 0 and not (converged and _feasible(plants, structure, th, sigma, zeta)):
        # (a converged KKT point already inside the damping region is a local optimum of
        # the damping-constrained problem too: the region's constraint is not active)
        th, f, polished = _damping_stage(plants, structure, (th, th0), sigma, zeta)
    gust = _gust_record(problem.gust, structure, th) if math.isfinite(f) else {}
    f = f + gust.get("gust_objective", 0.0)
    record = {
        "theta0": np.asarray(th0).tolist(),
        "theta": th.tolist(),
        "objective": f if math.isfinite(f) else None,
        "ipopt_status": status,
        "ipopt_iterations": int(stats.get("iter_count", -1)),
        "constraint_violation": violation,
        "converged": converged,
        "from_start": from_start,
        "decay_theta": decay_th.tolist(),
        "damping_stage_evaluations": polished,
        "seconds": time.perf_counter() - ts,
        **gust,
    }
    return record, th, f, decay_th, decay_f


def _rank(record, objective):
    """A start's place in the choice (lower first; None: infeasible, never chosen): a start
    meeting the gust-load constraints before one missing them, then a start whose IPOPT
    solve converged (a certified KKT point of the decay-rate problem) before one that did
    not, then the objective."""
    if objective is None or not math.isfinite(objective):
        return None
    return (not record.get("gust_constraints_met", True), not record["converged"], objective)


#: Slack of the gust-load constraints when a start's end point is judged (relative to each
#: limit, and absolute for zero limits): IPOPT's own constraint tolerance is 1e-8.
_GUST_SLACK = 1e-6


def _gust_record(gust, structure, theta) -> dict:
    """The gust-load objective at ``theta`` and whether its constraints hold (a start's
    record; nothing without gust terms)."""
    if gust is None:
        return {}
    from aeroservo.design.gla import gust_load_terms

    terms = gust_load_terms(gust[1], structure, np.asarray(theta, dtype=float), gust[0])
    g = np.asarray(terms.g, dtype=float).ravel()
    met = bool(np.all(g <= terms.upper + _GUST_SLACK * np.maximum(np.abs(terms.upper), 1.0)))
    return {"gust_objective": float(terms.objective), "gust_constraints_met": met}


@dataclasses.dataclass(frozen=True, eq=False)
class _StartTask:
    """One IPOPT start on a worker: the synthesis's data (``key`` names it) and the start."""

    key: str
    plants: list
    structure: ControllerStructure
    sigma: float
    zeta: float
    max_iter: int
    theta0: np.ndarray
    index: int = 0
    gust: tuple | None = None


#: The NLP and solver of the synthesis a worker process last ran a start of, by key: built
#: once per worker and synthesis (building is the same for every start), never shared
#: between syntheses.
_WORKER_SOLVER: dict = {}


def _start_on_worker(task: _StartTask):
    """:func:`_run_start` of one start in a worker process (its NLP built there, once)."""
    if task.key not in _WORKER_SOLVER:
        nlp, sizes, eps, n_pad, lbg, ubg, guard = _build_nlp(
            task.plants, task.structure, task.sigma, task.gust
        )
        problem = _Problem(
            task.plants,
            task.structure,
            task.sigma,
            task.zeta,
            sizes,
            eps,
            n_pad,
            lbg,
            ubg,
            task.gust,
            guard,
        )
        _WORKER_SOLVER.clear()
        _WORKER_SOLVER[task.key] = (_ipopt(nlp, task.max_iter), problem)
    solver, problem = _WORKER_SOLVER[task.key]
    return task.index, _run_start(solver, problem, task.theta0)


def _kept_start(kept, i, th0):
    """Start ``i``'s result from ``kept`` when it was run from this very ``th0``, else None."""
    result = None if kept is None else kept.get(i)
    if result is None or not np.array_equal(np.asarray(result[0]["theta0"]), np.asarray(th0)):
        return None
    return result


def _run_starts(
    plants, structure, sigma, zeta, max_iter, starts_theta, executor, kept=None, gust=None
):
    """Every start's :func:`_run_start` result, in the starts' order: serially here with one
    solver, or one task per start on ``executor`` (an open session with ``map``). ``kept``
    (a mapping, e.g. a work folder's): start ``i``'s result is taken from it when it ran
    from the same parameters, and each new one is put there as it arrives."""
    results = [_kept_start(kept, i, th0) for i, th0 in enumerate(starts_theta)]
    todo = [i for i, r in enumerate(results) if r is None]
    if not todo:
        return results

    def take(i, result):
        results[i] = result
        if kept is not None:
            kept[i] = result

    if executor is None or getattr(executor, "serial", False):
        nlp, sizes, eps, n_pad, lbg, ubg, guard = _build_nlp(plants, structure, sigma, gust)
        solver = _ipopt(nlp, max_iter)
        problem = _Problem(plants, structure, sigma, zeta, sizes, eps, n_pad, lbg, ubg, gust, guard)
        for i in todo:
            take(i, _run_start(solver, problem, starts_theta[i]))
        return results
    import uuid

    key = uuid.uuid4().hex
    tasks = [
        _StartTask(key, list(plants), structure, sigma, zeta, max_iter, starts_theta[i], i, gust)
        for i in todo
    ]
    executor.map(_start_on_worker, tasks, on_result=lambda pair: take(*pair))
    return results


def _solver_summary(records, theta, stabilisations=(), margins_met=None, damping_met=True):
    """IPOPT's account of the returned parameters: the start they came from (its status,
    iterations, constraint violation), how many starts converged, and why that start was
    chosen (``chosen``)."""
    ipopt = [r for r in records if "ipopt_status" in r]
    source = None
    for k, rec in enumerate(ipopt):
        kept = (rec["theta"], rec["decay_theta"])
        if theta is not None and any(np.array_equal(np.asarray(t), theta) for t in kept):
            source = k
    moved = source is None and theta is not None
    if moved:
        # a margin stage moved the best start: it began from the best-ranked start
        ranked = [(_rank(r, r["objective"]), k) for k, r in enumerate(ipopt)]
        ranked = [(rank[1:], k) for rank, k in ranked if rank is not None]
        source = min(ranked)[1] if ranked else None
    rec = ipopt[source] if source is not None else {}
    return {
        "start": source,
        "status": rec.get("ipopt_status", "no start"),
        "iterations": rec.get("ipopt_iterations"),
        "constraint_violation": rec.get("constraint_violation"),
        "converged": bool(rec.get("converged", False)),
        "from_start": bool(rec.get("from_start", False)),
        "converged_starts": sum(bool(r["converged"]) for r in ipopt),
        "starts": len(ipopt),
        "chosen": _why_chosen(ipopt, rec, moved, margins_met, damping_met),
        **({"stabilisation": [r.to_json() for r in stabilisations]} if stabilisations else {}),
    }


def _why_chosen(ipopt, rec, moved, margins_met, damping_met) -> str:
    """One line: why the returned start was chosen among ``ipopt`` (the starts' records)."""
    if not rec:
        return "no start"
    feasible = [r for r in ipopt if r["objective"] is not None]
    converged = [r for r in feasible if r["converged"]]
    pool = (
        f"the {len(converged)} converged of {len(feasible)} feasible starts"
        if rec["converged"]
        else f"the {len(feasible)} feasible starts (none converged)"
    )
    if not damping_met:
        return "no start reaches the damping ratio: the lowest decay-rate-only objective"
    if moved:
        return f"the margin stage from the best of {pool} (no start met the margins)"
    if margins_met:
        return f"the lowest objective among {pool} meeting the margins"
    if margins_met is False:
        return f"no start meets the margins: the lowest objective among {pool}"
    return f"the lowest objective among {pool}"


def _draw_starts(plants, structure, sigma, zeta, n_starts, seed, initial_theta, max_samples):
    """IPOPT's starts: ``initial_theta`` if feasible, then seeded samples of the box
    meeting the decay rate (and the damping ratio where the box has such points). Returns
    ``(starts, samples drawn, the first samples that miss the decay rate)``."""
    starts = []
    if initial_theta is not None:
        th = np.clip(np.asarray(initial_theta, dtype=float).ravel(), -1, 1)
        if th.size != structure.n_params:
            raise CaseError(
                f"initial_theta has {th.size} entries; {structure.n_params} are required"
            )
        if _feasible(plants, structure, th, sigma):
            starts.append(th)
    drawn, decay_only, missed = 0, [], []
    for th in _box_samples(structure, seed, max_samples):
        if len(starts) >= n_starts:
            break
        drawn += 1
        if _feasible(plants, structure, th, sigma, zeta):
            starts.append(th)
        elif zeta > 0 and _feasible(plants, structure, th, sigma):
            decay_only.append(th)
        elif len(missed) < n_starts + _EXTRA_ATTEMPTS:
            missed.append(th)
    # too few starts meeting the damping ratio: fill up with starts meeting the decay rate
    return starts + decay_only[: n_starts - len(starts)], drawn, missed


def _box_samples(structure, seed, count):
    """The seeded samples of the box, at all scales: uniform direction, log-uniform size."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-1, 1, structure.n_params) * 10 ** rng.uniform(-2, 0)


def _check_fixed_modes(plants, sigma) -> str:
    """The cheap check before any sampling: a plant mode outside the decay circle that the
    aileron cannot move or the sensors cannot see (:func:`aeroservo.design.stabilise.fixed_modes`)
    is in every closed loop, so no parameters of any structure meet the decay rate. A growing
    one: :class:`NoStabilisingPointError`; a decaying one: the reason (the design then
    certifies the least unstable law and says it), else ``""``."""
    modes = fixed_modes(plants, sigma)
    if not modes:
        return ""
    m = min(modes, key=lambda mode: mode.decay_rate_1_s)
    why = "uncontrollable from the aileron" if m.uncontrollable else "unobservable from the sensors"
    dt = next(p.dt_s for p in plants if p.speed_m_s == m.speed_m_s)
    s = complex(np.log(m.z) / dt)
    where = f"at {m.speed_m_s:g} m/s the plant's mode {s:.4g} 1/s is {why} (PBH test)"
    if m.decay_rate_1_s <= 0:
        raise NoStabilisingPointError(
            f"synthesis: {where}: it grows and no controller moves it; drop that speed or "
            "add a sensor (or surface) that reaches it"
        )
    return (
        f"decay_rate_1_s = {sigma:g}: {where}, so no controller moves it; allowed: below "
        f"its decay rate {m.decay_rate_1_s:.4g} 1/s"
    )


#: Stabilisation attempts beyond the starts still missing (each from the next infeasible
#: sample): on the issue-22 case (order 2 on accelerations, 8 models) 4 of 5 samples
#: reached the decay rate, so a few spare attempts fill the starts.
_EXTRA_ATTEMPTS = 2


def _stabilised_starts(plants, structure, sigma, starts, initial_theta, missed, n_starts):
    """Fill the starts up to ``n_starts`` by the stabilisation phase
    (:func:`aeroservo.design.stabilise.stabilise`): from ``initial_theta`` if it missed,
    the open loop (static structures; for a dynamic one ``theta = 0`` puts the
    compensator's poles at z = 1 with no coupling, a saddle of the spectral radius), then
    the infeasible samples in their seeded order; at most the missing starts plus
    :data:`_EXTRA_ATTEMPTS`. Returns ``(starts, stabilisations)``."""
    candidates = []
    if initial_theta is not None and not starts:
        candidates.append(np.clip(np.asarray(initial_theta, dtype=float).ravel(), -1, 1))
    if structure.n_states == 0:
        candidates.append(np.zeros(structure.n_params))
    candidates += list(missed)
    found, done = list(starts), []
    budget = n_starts - len(starts) + _EXTRA_ATTEMPTS
    for th in candidates[:budget]:
        if len(found) >= n_starts:
            break
        result = stabilise(plants, structure, th, sigma)
        done.append(result)
        if result.met and _feasible(plants, structure, result.theta, sigma):
            found.append(result.theta)
    return found, done


def _no_stabilising_point(plants, structure, sigma, best: Stabilisation, attempts, drawn):
    """The error when the best point found leaves some model unstable: the speed that
    resists and every model's spectral radius there."""
    worst = int(np.argmax(best.shortfalls_1_s - sigma))
    radii = ", ".join(
        f"{p.speed_m_s:g} m/s {r:.5f}" for p, r in zip(plants, best.spectral_radii, strict=True)
    )
    return NoStabilisingPointError(
        f"synthesis: no parameters in the box stabilise every design model ({drawn} seeded "
        f"samples, then the stabilisation phase from {attempts} starts): "
        f"{plants[worst].speed_m_s:g} m/s resists, spectral radius "
        f"{best.spectral_radii[worst]:.5f} at the best point found (per model: {radii}); "
        f"widen gain_bounds (now {list(structure.gain_bounds)}), add sensors or drop that speed"
    )


def _infeasible_result(
    plants, structure, sigma, drawn, stabilisations, t0, fixed_mode: str = ""
) -> SynthesisResult:
    """No start meets the decay rate: the best point of the stabilisation phase (lowest
    worst shortfall, no worse than the open loop), flagged, when it stabilises every model;
    else :class:`NoStabilisingPointError`. ``fixed_mode``: the plant mode that makes the
    decay rate unreachable (:func:`_check_fixed_modes`); the phase then runs from the open
    loop only."""
    if fixed_mode and not stabilisations:
        zero = np.zeros(structure.n_params)
        stabilisations = [stabilise(plants, structure, zero, sigma)]
    best = min(stabilisations, key=lambda r: float(np.max(r.shortfalls_1_s)), default=None)
    zero = np.zeros(structure.n_params)
    if best is None or np.max(decay_shortfalls(plants, structure, zero, sigma)) < np.max(
        best.shortfalls_1_s
    ):
        best = stabilise(plants, structure, zero, sigma, rounds=0)
    if not best.stable:
        raise _no_stabilising_point(plants, structure, sigma, best, len(stabilisations), drawn)
    theta = best.theta
    h2, radii = _h2_and_radius(plants, structure, theta)
    worst = int(np.argmax(best.shortfalls_1_s))
    return SynthesisResult(
        structure=structure,
        theta=theta,
        objective=math.inf,
        h2_norms=h2,
        spectral_radii=radii,
        starts=[],
        seconds=time.perf_counter() - t0,
        damping_met=False,
        solver={
            "start": None,
            "status": "no feasible start",
            "iterations": 0,
            "constraint_violation": None,
            "converged": False,
            "from_start": False,
            "converged_starts": 0,
            "starts": 0,
            "samples": drawn,
            "required_decay_rate_1_s": sigma,
            "best_decay_rate_1_s": float(sigma - np.max(best.shortfalls_1_s)),
            "worst_speed_m_s": float(plants[worst].speed_m_s),
            "stabilisation": [r.to_json() for r in stabilisations],
            **({"fixed_mode": fixed_mode} if fixed_mode else {}),
        },
    )


def synthesize(
    plants,
    structure: ControllerStructure,
    *,
    decay_rate_1_s: float = 0.0,
    damping_ratio: float = 0.0,
    n_starts: int = 5,
    seed: int = 0,
    initial_theta=None,
    max_iter: int = 200,
    max_samples: int = 2000,
    margins: tuple[float, float] | None = None,
    executor=None,
    kept_starts=None,
    gust_loads=None,
) -> SynthesisResult:
    """Optimise a fixed structure over several design plants (see the module notes).

    Parameters
    ----------
    plants : sequence of DesignPlant
        Reduced design plants (any time steps; each knows its speed).
    structure : ControllerStructure
    decay_rate_1_s : float
        Required decay rate of every closed-loop eigenvalue at every model [1/s], >= 0.
    damping_ratio : float
        Required damping ratio of every closed-loop eigenvalue at every model, in [0, 1):
        enforced on exact eigenvalues: after IPOPT (decay rate), each start is carried into
        the region by an exact-eigenvalue search (:func:`_damping_stage`). Starts are drawn
        meeting it where the box has such points, otherwise meeting the decay rate only.
    n_starts : int
        Number of IPOPT starts (seeded samples of the box meeting the decay rate).
    seed : int
        Seed of the start sampling.
    initial_theta : array_like, optional
        Extra first start (scaled parameters), used if it meets the decay rate.
    max_iter : int
        IPOPT iteration limit per start.
    max_samples : int
        Box samples drawn at most in search of feasible starts.
    margins : (float, float), optional
        ``(gain_margin_db, phase_margin_deg)`` every reduced loop should have: the best start
        meeting them is returned (see the module notes; the certificate judges the
        full-order loops).
    executor : optional
        None: the starts one after another in this process. An open executor session
        (anything with ``map(fn, tasks)`` returning results in task order, e.g.
        ``aeroservo.sweeps.ExecutorOptions(workers=2).session()``'s): one task per start,
        each worker building the NLP once; IPOPT (MUMPS, one thread) is deterministic, so
        the result is the serial one bit for bit (tests/workflows/test_parallel_design.py).
    kept_starts : mapping, optional
        ``{start index: result}`` of starts already run (a design's work folder): a start
        found there with the same initial parameters is not run again; each new start's
        result is stored there as it arrives (``kept_starts[i] = result``), so an
        interrupted synthesis loses only the starts still running.
    gust_loads : (GustLoadSpec, sequence of DesignPlant), optional
        Gust-load alleviation (issue 22): the spec's ``[gust_loads]`` and the gust band's
        design plants (each weighing the root bending moment and the tip twist). The mean
        gust-load objective over the band (:func:`aeroservo.design.gla.gust_load_terms`:
        RMS root bending moment in von Karman turbulence against the open loop) is added to
        the H2 objective and its constraints (tip-twist RMS rise, each surface's RMS
        deflection and rate at the design intensity) go into the NLP; a start's record
        carries ``gust_objective`` and ``gust_constraints_met``, and a start that misses the
        constraints is returned only when no start meets them (its record says so).

    Returns
    -------
    SynthesisResult

    Examples
    --------
    One twist-rate gain on the toy wing: the optimum beats no feedback (the objective of
    theta = 0, :func:`evaluate_objective`).

    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.output_feedback import (ControllerStructure,
    ...     evaluate_objective, synthesize)
    >>> structure = ControllerStructure(("twist_rate_rad_s",), (0.2,))
    >>> best = synthesize([plant], structure, n_starts=1, seed=0)
    >>> bool(best.objective < evaluate_objective([plant], structure, np.zeros(1)))
    True
    """
    if not plants:
        raise CaseError("plants is empty; give at least one design plant")
    for p in plants:
        if tuple(p.sensors) != tuple(structure.sensors):
            raise CaseError(
                f"plant sensors {list(p.sensors)} differ from the structure's "
                f"{list(structure.sensors)}"
            )
    if not (math.isfinite(decay_rate_1_s) and decay_rate_1_s >= 0):
        raise CaseError(f"decay_rate_1_s = {decay_rate_1_s!r}: must be >= 0 [1/s]")
    if not (math.isfinite(damping_ratio) and 0 <= damping_ratio < 1):
        raise CaseError(f"damping_ratio = {damping_ratio!r}: must be in [0, 1)")
    if not (isinstance(n_starts, int) and n_starts >= 1):
        raise CaseError(f"n_starts = {n_starts!r}: must be an integer >= 1")
    _check_margins(margins)
    t0 = time.perf_counter()
    sigma = float(decay_rate_1_s)
    zeta = float(damping_ratio)
    fixed = _check_fixed_modes(plants, sigma)
    if fixed:  # no parameters meet the decay rate: the least unstable law, flagged with why
        return _infeasible_result(plants, structure, sigma, 0, [], t0, fixed_mode=fixed)
    starts_theta, drawn, missed = _draw_starts(
        plants, structure, sigma, zeta, n_starts, seed, initial_theta, max_samples
    )
    stabilisations = []
    if len(starts_theta) < n_starts:
        starts_theta, stabilisations = _stabilised_starts(
            plants, structure, sigma, starts_theta, initial_theta, missed, n_starts
        )
        stabilised = [r.theta for r in stabilisations]
    if not starts_theta:
        # nothing meets the decay rate: the least unstable law is returned, flagged, so the
        # design certifies it and says why; none that stabilises every model: an error
        return _infeasible_result(plants, structure, sigma, drawn, stabilisations, t0)
    runs = _run_starts(
        plants, structure, sigma, zeta, max_iter, starts_theta, executor, kept_starts, gust_loads
    )
    records, best, best_f, fallback, fallback_f = [], None, math.inf, None, math.inf
    best_rank = None
    for th0, (record, th, f, decay_th, decay_f) in zip(starts_theta, runs, strict=True):
        if stabilisations:
            record["stabilised"] = any(th0 is t for t in stabilised)
        records.append(record)
        if decay_f < fallback_f:  # the decay-rate optimum, if no start reaches the damping
            fallback, fallback_f = decay_th, decay_f
        rank = _rank(record, f)
        if rank is not None and (best_rank is None or rank < best_rank):
            best, best_f, best_rank = th, f, rank
    damping_met = True
    if best is None and zeta > 0 and fallback is not None:
        # the damping ratio is out of reach of this structure: the decay-rate optimum is
        # returned and the certificate reports the shortfall (not an error)
        best, best_f, damping_met = fallback, fallback_f, False
    if best is None:
        raise SolverError(
            "no start ended at parameters meeting the decay rate at every model "
            f"(statuses: {sorted({r['ipopt_status'] for r in records})})"
        )
    margins_met = None
    if margins is not None and damping_met:
        chosen, chosen_f, margins_met = _select_with_margins(
            plants, structure, records, margins, sigma, zeta
        )
        if margins_met:
            best, best_f = chosen, chosen_f
    h2, radii = _h2_and_radius(plants, structure, best)
    return SynthesisResult(
        structure=structure,
        theta=best,
        objective=best_f,
        h2_norms=h2,
        spectral_radii=radii,
        starts=records,
        seconds=time.perf_counter() - t0,
        damping_met=damping_met,
        margins_met=margins_met,
        solver=_solver_summary(records, best, stabilisations, margins_met, damping_met),
    )
