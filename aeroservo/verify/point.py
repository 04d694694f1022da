"""The operating point of a verification speed: equilibrium, linear model, loops, modes.

:func:`operating_point` finds the static equilibrium (at a fixed angle, or trimmed to a lift
by :func:`trim_at_speed`), linearises about it (:func:`aeroservo.linear.linearize`), closes
the loop (``close_loop(model, controller, actuator)``) and eigen-decomposes both loops
(:func:`loop_modes`, aeroelastic members by structural share). Every run at that speed
(:mod:`aeroservo.verify.task`) starts from it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from aeroservo import signals

__all__ = [
    "DEAD_BEAT_MODULUS",
    "LoopModes",
    "OperatingPoint",
    "equilibrium_model",
    "loop_modes",
    "operating_point",
    "trim_at_speed",
]


#: Discrete eigenvalues of smaller modulus are dead-beat (a factor 1e9 per step: no mode a fit
#: or a damping requirement can see).
DEAD_BEAT_MODULUS = 1e-9


@dataclasses.dataclass(frozen=True, eq=False)
class LoopModes:
    """Dense eigen-decomposition of a full-order loop and its aeroelastic members."""

    z: np.ndarray  # (n,) discrete eigenvalues
    vectors: np.ndarray  # (n, n) right eigenvectors
    aeroelastic: np.ndarray  # (n,) bool, upper half-plane members
    dt_s: float

    @property
    def s(self) -> np.ndarray:
        """Aeroelastic eigenvalues s [1/s], sorted by modulus."""
        s = np.log(self.z[self.aeroelastic].astype(complex)) / self.dt_s
        return s[np.argsort(np.abs(s))]


def loop_modes(loop, n_q: int, circulation_scale: float) -> LoopModes:
    """Eigen-decomposition of a full-order (closed-loop) wing model; aeroelastic members by
    structural share (:func:`aeroservo.aeroelastic.velocity_locus.structural_mode_mask`).

    Examples
    --------
    A one-mode discrete loop with the pole ``s = -0.5 + 6i`` [1/s]:

    >>> import control as ct
    >>> import numpy as np
    >>> dt = 0.01
    >>> zd = np.exp(complex(-0.5, 6.0) * dt)
    >>> A = np.array([[zd.real, -zd.imag], [zd.imag, zd.real]])
    >>> B, D = np.zeros((2, 1)), np.zeros((2, 1))
    >>> loop = ct.ss(A, B, np.eye(2), D, dt, states=["q_b1", "qdot_b1"])
    >>> modes = loop_modes(loop, 1, 1.0)
    >>> np.round(modes.s, 6).tolist()
    [(-0.5+6j)]

    A one-step delayed copy of the coordinate (a dead-beat root ``z = 0`` with the full
    structural share) is not taken for the mode:

    >>> A3 = np.zeros((3, 3))
    >>> A3[:2, :2], A3[2, 0] = A, 1.0
    >>> loop3 = ct.ss(A3, np.zeros((3, 1)), np.eye(3), np.zeros((3, 1)), dt,
    ...               states=["q_b1", "qdot_b1", "q_b1_delayed"])
    >>> np.round(loop_modes(loop3, 1, 1.0).s, 6).tolist()
    [(-0.5+6j)]
    """
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask

    values, vectors = np.linalg.eig(np.asarray(loop.A))
    # dead-beat roots (|z| ~ 0: a delay line's copies, s = -inf) are no aeroelastic mode, but
    # a copy of a coordinate has its full structural share: rank only the others
    live = np.flatnonzero(np.abs(values) > DEAD_BEAT_MODULUS)
    chosen = structural_mode_mask(
        values[live], vectors[:, live], loop.state_labels, n_q, circulation_scale
    )
    mask = np.zeros(values.size, dtype=bool)
    mask[live[chosen]] = True
    return LoopModes(values.astype(complex), vectors, mask, float(loop.dt))


def trim_at_speed(case, speed_m_s: float, lift_N: float):
    """Trim to ``lift_N`` at one speed from a start that depends on the speed only.

    The rigid-wing estimate :func:`aeroservo.coupled.trim.trim_guess_rad` (the trim
    guess's one home, as the flutter sweep's) is corrected by one static solve
    (``alpha L / L(alpha)``: the elastic wing's wash-in lowers the angle) and the secant
    trim (:func:`aeroservo.coupled.trim.trim_alpha`, first step +0.5 deg) starts 0.25 deg
    below it, so its two first angles bracket the solution without leaving the model's
    range at high speed. Every task at this speed, in any process, gets the same trim.

    Returns
    -------
    alpha_rad : float
    StaticSolution

    Examples
    --------
    On a coarse lattice (static solves, seconds):

    >>> import math
    >>> from aeroservo.config import load_case
    >>> case = load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> alpha_rad, static = trim_at_speed(case, 100.0, 2000.0)
    >>> round(static.lift_N, 3), round(math.degrees(alpha_rad), 2)
    (2000.0, 0.3)
    """
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.coupled.trim import trim_alpha, trim_guess_rad
    from aeroservo.errors import ModelRangeError

    def make(alpha):
        return AeroelasticSystem(case, speed_m_s=float(speed_m_s), alpha_rad=alpha)

    guess = trim_guess_rad(case, speed_m_s, lift_N)
    estimate = guess
    for _ in range(4):
        try:
            lift = solve_static(make(guess)).lift_N
        except ModelRangeError:
            guess *= 0.5
            continue
        if lift > 0:
            estimate = guess * float(lift_N) / lift
        break
    return trim_alpha(make, float(lift_N), alpha0_rad=estimate - math.radians(0.25))


def equilibrium_model(case, speed_m_s: float, alpha_rad, trim_lift_N):
    """The static equilibrium at one speed and the full-order linear model about it.

    Parameters
    ----------
    case : WingCase
    speed_m_s : float
        Speed [m/s].
    alpha_rad : float or None
        Fixed root angle [rad] (used when ``trim_lift_N`` is None).
    trim_lift_N : float or None
        Trim to this lift (:func:`trim_at_speed`) [N].

    Returns
    -------
    alpha_rad : float
        The root angle (fixed or trimmed) [rad].
    static : StaticSolution
    model : LinearModel
        :func:`aeroservo.linear.linearize` about ``static`` (one march step per sample).

    Examples
    --------
    A linearisation (seconds to minutes); every run of ``tests/verify/test_verify.py`` and
    every locus of ``tests/verify/test_locus.py`` starts from one:

    >>> from aeroservo.config import load_case
    >>> case = load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> alpha, static, model = equilibrium_model(case, 100.0, 0.02, None)  # doctest: +SKIP
    >>> alpha, static.converged  # doctest: +SKIP
    (0.02, True)
    """
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.linear.linearize import linearize

    if trim_lift_N is not None:
        alpha, static = trim_at_speed(case, speed_m_s, float(trim_lift_N))
    else:
        alpha = float(alpha_rad)
        static = solve_static(AeroelasticSystem(case, speed_m_s=speed_m_s, alpha_rad=alpha))
    model = linearize(case, speed_m_s=speed_m_s, alpha_rad=alpha, static_solution=static)
    return alpha, static, model


@dataclasses.dataclass
class OperatingPoint:
    """One verification speed's equilibrium, linear model, loops and their modes.

    Attributes
    ----------
    speed_m_s, alpha_rad : float
        Speed [m/s] and root angle (fixed or trimmed) [rad].
    static : StaticSolution
        The static equilibrium.
    model : LinearModel
        The full-order frozen-wake linear model about it.
    open_loop, closed_loop : StateSpace
        ``model.system`` and ``close_loop(model.system, controller, actuator)``.
    open_modes, closed_modes : LoopModes
    statics : dict of str -> float
        The equilibrium's value of each :data:`~aeroservo.verify.results.HISTORY_SIGNALS`
        signal (the reference of the runs' deviations).
    """

    speed_m_s: float
    alpha_rad: float
    static: object
    model: object
    open_loop: object
    closed_loop: object
    open_modes: LoopModes
    closed_modes: LoopModes
    statics: dict

    @property
    def s_open(self) -> np.ndarray:
        """Open-loop aeroelastic eigenvalues s [1/s]."""
        return self.open_modes.s

    @property
    def s_closed(self) -> np.ndarray:
        """Closed-loop aeroelastic eigenvalues s [1/s]."""
        return self.closed_modes.s


def operating_point(case, speed, alpha_rad, trim_lift_N, controller, actuator) -> OperatingPoint:
    """The operating point of ``controller`` at ``speed`` [m/s].

    Parameters
    ----------
    case, speed, alpha_rad, trim_lift_N
        As :func:`equilibrium_model` (``speed`` [m/s] is its ``speed_m_s``).
    controller : Controller
    actuator : Actuator

    Returns
    -------
    OperatingPoint

    Examples
    --------
    A linearisation and two eigen-decompositions of full-order loops (seconds to minutes);
    every run of ``tests/verify/test_verify.py`` starts from one:

    >>> import math
    >>> from aeroservo.config import load_case
    >>> from aeroservo.controllers import Actuator
    >>> from aeroservo.verify import thesis_velocity_law
    >>> case = load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> law = thesis_velocity_law(case, -1.0, 10.0, [100.0])
    >>> actuator = Actuator(max_deflection_rad=0.17, max_rate_rad_s=1.0)
    >>> point = operating_point(  # doctest: +SKIP
    ...     case, 100.0, math.radians(1.2), None, law, actuator
    ... )
    >>> bool(point.s_closed[0].real < 0)  # doctest: +SKIP
    True
    """
    from aeroservo.aeroelastic.velocity_locus import circulation_scale_m2_s
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.verify.surfaces import surface_closed_loop

    alpha, static, model = equilibrium_model(case, speed, alpha_rad, trim_lift_N)
    system = AeroelasticSystem(case, speed_m_s=speed, alpha_rad=alpha)
    closed = surface_closed_loop(model.system, controller, speed_m_s=speed, actuator=actuator)
    scale = circulation_scale_m2_s(case, speed)
    open_modes = loop_modes(model.system, model.n_q, scale)
    closed_modes = loop_modes(closed, model.n_q, scale)
    statics = {
        signals.TIP_TWIST: float(static.tip_twist_rad),
        signals.TIP_BENDING: float(static.tip_bending_m),
        signals.ROOT_BENDING_MOMENT: system.root_bending_moment_N_m(
            static.q, np.zeros_like(static.q), static.aero
        ),
        signals.AILERON_DEFLECTION: 0.0,
    }
    return OperatingPoint(
        speed, alpha, static, model, model.system, closed, open_modes, closed_modes, statics
    )
