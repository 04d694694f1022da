r"""Stabilisation from any start: the phase before the constrained synthesis.

The multi-model synthesis (:mod:`aeroservo.design.output_feedback`) needs a start that
meets the decay rate at every model, because its Lyapunov equality has no solution
otherwise. Seeded box samples find one only where the stabilising set is a large part of
the box; a second-order compensator on accelerations over a wide speed range (issue 22)
has none among 2000. Fixed-structure tools (HIFOO, systune) therefore first *minimise the
spectral abscissa* from any start and optimise the objective from the first stable point.
This module is that first phase, in the discrete time of the design plants.

Shortfall
    For model ``i`` (step ``dt_i``) and each closed-loop eigenvalue ``z_ik`` the decay
    shortfall ``g_ik = sigma + ln|z_ik| / dt_i`` [1/s]; the loop meets the decay rate
    ``sigma`` exactly when ``max_k g_ik < 0`` (``|z| < rho_i = exp(-sigma dt_i)``). The
    unit 1/s makes models of different steps comparable (a spectral radius is not).

Surrogate (Kreisselmeier-Steinhauser)
    ``F_p(theta) = m + (1/p) ln sum_ik exp(p (g_ik - m))``, ``m = max g``: smooth where the
    eigenvalues are simple, ``m <= F_p <= m + ln(N) / p`` (``N`` eigenvalues in all). Its
    gradient is the softmax-weighted sum of the eigenvalue sensitivities
    ``dz = (v^H dA u) / (v^H u)`` (``u``, ``v`` right and left eigenvectors), exact: the
    derivative in the discrete controller's entries in closed form from the loop's
    structure (:func:`aeroservo.design.closed_loop.closed_loop_matrices`; O(m^2) per
    eigenvalue), chained with the Jacobian of the Tustin-mapped controller in the
    parameters from CasADi. (Checked against central differences of ``F_p`` on the issue's
    8 luton1991 models: 5e-10 relative; a dense ``dA`` per parameter cost 7 x more.)

Phase
    L-BFGS-B on ``F_p`` in the box ``|theta| <= 1``, with a continuation in ``p``: the
    smoothing width ``tau = ln(N) / p`` starts at the worst shortfall and is divided by 4
    each round (rounds end early once every model meets the decay rate with a margin,
    :data:`MARGIN_FRACTION`). The best point seen (lowest ``max g``) is kept, so a round
    can only improve it. Nonsmooth points (the minimax of several models, coalescing
    eigenvalues) are approached by the shrinking width, as gradient sampling would.

Cheap checks first (:func:`fixed_modes`)
    An eigenvalue of the plant that the aileron cannot excite or the sensors cannot see
    (the PBH rank test) is an eigenvalue of every closed loop, static or dynamic: if one
    lies outside the decay circle, no controller of any structure meets the decay rate,
    and the synthesis says so before it samples or builds its NLP.

When no point of the box is found stabilising, :class:`NoStabilisingPointError` names the
design speed that resists and the spectral radius of every model at the best point found.
"""

from __future__ import annotations

import dataclasses
import math
import time

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.optimize

from aeroservo.design.closed_loop import closed_loop_matrices
from aeroservo.errors import SolverError

__all__ = [
    "FixedMode",
    "NoStabilisingPointError",
    "Stabilisation",
    "decay_shortfalls",
    "fixed_modes",
    "stabilise",
]

#: The phase stops once every model decays at ``sigma + margin``, the margin this fraction
#: of ``sigma`` (at least :data:`MARGIN_FLOOR_1_S`): a start strictly inside the decay
#: circle keeps the synthesis's first Gramian finite (it grows like ``1 / (2 margin dt)``:
#: 2500 at 0.08 1/s and a 2.5 ms step).
MARGIN_FRACTION = 0.1
#: Smallest margin [1/s] (with ``sigma = 0``: a loop that decays, not a marginal one).
MARGIN_FLOOR_1_S = 0.01
#: PBH test: a mode is fixed when the smallest singular value of ``[A - zI, B]`` (or of
#: ``[A - zI; C]``) is below this fraction of the plant's norm. Round-off in a reduced
#: plant's balanced realisation is ~1e-14 relative; a mode 1e-8 controllable needs gains
#: 1e8 x the plant's natural scale to move, beyond any box.
PBH_RTOL = 1e-8
#: Continuation rounds of the smoothing width (divided by 4 each: 4^-8 ~ 1.5e-5 of the
#: starting shortfall), and L-BFGS-B iterations per round.
_ROUNDS = 8
_ITERATIONS = 200


class NoStabilisingPointError(SolverError):
    """No parameters in the box were found that make every design model's loop stable."""


@dataclasses.dataclass(frozen=True)
class FixedMode:
    """A plant eigenvalue that no output feedback moves.

    Attributes
    ----------
    speed_m_s : float
        The model's speed [m/s].
    z : complex
        The eigenvalue (discrete).
    decay_rate_1_s : float
        ``-ln|z| / dt`` [1/s] (negative: it grows).
    uncontrollable, unobservable : bool
        Which PBH test it fails.
    """

    speed_m_s: float
    z: complex
    decay_rate_1_s: float
    uncontrollable: bool
    unobservable: bool


@dataclasses.dataclass(frozen=True, eq=False)
class Stabilisation:
    """Outcome of :func:`stabilise`.

    Attributes
    ----------
    theta : ndarray, shape (n_params,)
        Best point found (lowest worst shortfall), scaled, in ``[-1, 1]``.
    theta0 : ndarray, shape (n_params,)
        Where it started.
    shortfalls_1_s : ndarray, shape (n_models,)
        ``sigma + ln(rho_i) / dt_i`` at ``theta`` [1/s] (negative: met).
    spectral_radii : ndarray, shape (n_models,)
        Of each loop at ``theta``.
    start_shortfall_1_s : float
        The worst shortfall at ``theta0`` [1/s].
    evaluations : int
        Eigen-decompositions of the set of models.
    seconds : float
    """

    theta: np.ndarray
    theta0: np.ndarray
    shortfalls_1_s: np.ndarray
    spectral_radii: np.ndarray
    start_shortfall_1_s: float
    evaluations: int
    seconds: float

    @property
    def met(self) -> bool:
        """Every model meets the decay rate at ``theta`` (strictly).

        Examples
        --------
        Stable (radii below 1) but one model 0.2 1/s short of the decay rate:

        >>> import numpy as np
        >>> from aeroservo.design.stabilise import Stabilisation
        >>> found = Stabilisation(np.zeros(1), np.zeros(1), np.array([-0.1, 0.2]),
        ...                       np.array([0.99, 0.999]), 0.2, 1, 0.0)
        >>> found.met, found.stable
        (False, True)
        """
        return bool(np.max(self.shortfalls_1_s) < 0.0)

    @property
    def stable(self) -> bool:
        """Every model's loop is stable at ``theta`` (spectral radius below 1; example:
        :attr:`met`)."""
        return bool(np.max(self.spectral_radii) < 1.0)

    def to_json(self) -> dict:
        """The record of the phase (JSON-compatible).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.stabilise import Stabilisation
        >>> record = Stabilisation(np.zeros(1), np.ones(1), np.array([-0.1]),
        ...                        np.array([0.99]), 0.3, 12, 0.5).to_json()
        >>> record["met"], record["worst_shortfall_1_s"], record["evaluations"]
        (True, -0.1, 12)
        """
        return {
            "theta0": self.theta0.tolist(),
            "theta": self.theta.tolist(),
            "met": self.met,
            "start_shortfall_1_s": float(self.start_shortfall_1_s),
            "worst_shortfall_1_s": float(np.max(self.shortfalls_1_s)),
            "spectral_radii": self.spectral_radii.tolist(),
            "evaluations": int(self.evaluations),
            "seconds": float(self.seconds),
        }


def _closed_loop(plant, structure, theta):
    ctrl = structure.discrete(theta, plant.speed_m_s, plant.dt_s)
    return closed_loop_matrices(plant.matrices(), *ctrl)[0]


def decay_shortfalls(plants, structure, theta, decay_rate_1_s: float = 0.0) -> np.ndarray:
    """Each model's decay shortfall ``sigma + ln(rho_i) / dt_i`` at ``theta`` [1/s].

    Parameters
    ----------
    plants, structure, theta, decay_rate_1_s
        As :func:`aeroservo.design.output_feedback.evaluate_objective`'s.

    Returns
    -------
    ndarray, shape (n_models,)
        Negative where the loop meets the decay rate; ``sigma`` minus the loop's slowest
        decay rate.

    Examples
    --------
    No feedback on the toy torsion mode (20 rad/s, zeta 0.03: decays at 0.6 1/s):

    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> from aeroservo.design.output_feedback import ControllerStructure
    >>> from aeroservo.design.stabilise import decay_shortfalls
    >>> structure = ControllerStructure(("twist_rate_rad_s",), (0.2,))
    >>> gap = decay_shortfalls([torsion_mode_plant()], structure, np.zeros(1), 1.0)
    >>> round(float(gap[0]), 6)   # 1.0 - 0.6
    0.4
    """
    theta = np.asarray(theta, dtype=float)
    out = []
    for plant in plants:
        radius = float(np.max(np.abs(np.linalg.eigvals(_closed_loop(plant, structure, theta)))))
        out.append(decay_rate_1_s + math.log(max(radius, 1e-300)) / plant.dt_s)
    return np.array(out)


def fixed_modes(plants, decay_rate_1_s: float = 0.0, rtol: float = PBH_RTOL) -> list:
    """Plant eigenvalues outside the decay circle that no output feedback can move.

    An eigenvalue ``z`` of ``A`` with ``[A - zI, B_u]`` or ``[A - zI; C_y]`` rank
    deficient (Popov-Belevitch-Hautus) is an eigenvalue of the closed loop with any
    controller from the sensors to the aileron, static or dynamic.

    Parameters
    ----------
    plants : sequence of DesignPlant
    decay_rate_1_s : float
        Only eigenvalues with ``|z| >= exp(-sigma dt)`` are tested [1/s].
    rtol : float
        Rank tolerance relative to the norm of ``[A, B_u]`` (``[A; C_y]``).

    Returns
    -------
    list of FixedMode

    Examples
    --------
    A plant whose second (unstable) state the aileron does not reach:

    >>> import numpy as np, control as ct
    >>> from aeroservo.design.plant import DesignPlant
    >>> from aeroservo.design.stabilise import fixed_modes
    >>> system = ct.ss(np.diag([0.5, 1.01]), [[1.0, 0.1], [0.0, 0.1]], np.eye(3, 2),
    ...                np.zeros((3, 2)), 0.01)
    >>> plant = DesignPlant(system, ("x1",), ("x2", "u"), np.ones(2), 1.0, 80.0, 2)
    >>> [(m.speed_m_s, round(m.z.real, 6), m.uncontrollable) for m in fixed_modes([plant])]
    [(80.0, 1.01, True)]
    """
    found = []
    for plant in plants:
        A, Bu, _, Cy, *_ = plant.matrices()
        rho = math.exp(-decay_rate_1_s * plant.dt_s)
        n = A.shape[0]
        scale_b = np.linalg.norm(np.hstack([A, Bu]), 2)
        scale_c = np.linalg.norm(np.vstack([A, Cy]), 2)
        for z in np.linalg.eigvals(A):
            if abs(z) < rho:
                continue
            shifted = A - z * np.eye(n)
            sb = scipy.linalg.svdvals(np.hstack([shifted, Bu]))[-1]
            sc = scipy.linalg.svdvals(np.vstack([shifted, Cy]))[-1]
            unctrl, unobs = bool(sb <= rtol * scale_b), bool(sc <= rtol * scale_c)
            if (unctrl or unobs) and z.imag >= 0:
                rate = -math.log(max(abs(z), 1e-300)) / plant.dt_s
                found.append(FixedMode(float(plant.speed_m_s), complex(z), rate, unctrl, unobs))
    return found


def _controller_jacobian(structure):
    """CasADi: ``(theta, dt, phi) -> (q, dq / dtheta)``, ``q`` the discrete controller's
    entries ``vec(A_d), vec(B_d), vec(C_d), vec(D_d)`` (column-major, CasADi's order)."""
    theta = ca.SX.sym("theta", structure.n_params)
    dt = ca.SX.sym("dt")
    nb = structure.basis(structure.reference_speed_m_s).size if structure.n_states == 0 else 1
    phi = ca.SX.sym("phi", nb)
    q = ca.vertcat(*(ca.vec(ca.SX(M)) for M in structure.discrete(theta, 0.0, dt, phi=phi)))
    return ca.Function("controller", [theta, dt, phi], [q, ca.jacobian(q, theta)])


def _column_major(block):
    """``(K, r, c)`` -> ``(K, r c)`` in column-major order of each ``(r, c)`` block."""
    return block.transpose(0, 2, 1).reshape(block.shape[0], -1)


def _eigen_sensitivities(plant, ctrl, A_cl):
    """Eigenvalues ``z`` of ``A_cl`` and ``dz / dq``, ``(K, n_q)``, exact.

    First-order perturbation, ``dz_k = w_k^H dA v_k / (w_k^H v_k)``, with ``dA`` from the
    loop's structure (:func:`aeroservo.design.closed_loop.closed_loop_matrices`):
    ``A_cl = [[A, 0], [B_d C_y, A_d]] + [[B_u], [B_d D_yu]] E [D_d C_y, C_d]``,
    ``E = 1 / (1 - D_d D_yu)``; with ``w = (w_x, w_c)``, ``v = (v_x, v_c)``,
    ``a = C_y v_x``, ``beta = D_d a + C_d v_c``, ``alpha = w_x^H B_u + w_c^H B_d D_yu``:
    ``w^H A_cl v = ... + w_c^H B_d a + w_c^H A_d v_c + alpha E beta``, whose derivatives in
    the controller's entries are the closed forms below. O(m^2) per eigenvalue beside the
    eigen-decomposition, where a dense ``dA`` per parameter costs O(m^3)."""
    A, Bu, _, Cy, Dyu, *_ = plant.matrices()
    Ad, Bd, Cd, Dd = (np.asarray(M, dtype=float) for M in ctrl)
    n = A.shape[0]
    z, vl, vr = scipy.linalg.eig(A_cl, left=True, right=True)
    wx, wc, vx, vc = vl[:n].conj(), vl[n:].conj(), vr[:n], vr[n:]
    if Dd.shape[0] > 1:
        dq = _surface_sensitivities(Bu, Cy, Dyu, (Bd, Cd, Dd), (wx, wc, vx, vc))
        scale = np.einsum("ak,ak->k", vl.conj(), vr)
        return z, dq / scale[:, None]
    E = 1.0 / (1.0 - float((Dd @ Dyu)[0, 0]))
    a = Cy @ vx  # (ny, K)
    beta = (Dd @ a + Cd @ vc).ravel()
    alpha = (Bu.T @ wx + (Bd @ Dyu).T @ wc).ravel()
    d_ad = wc.T[:, :, None] * vc.T[:, None, :]
    d_bd = wc.T[:, :, None] * (a + E * Dyu * beta[None, :]).T[:, None, :]
    d_cd = (alpha * E)[:, None, None] * vc.T[:, None, :]
    d_dd = (alpha * E)[:, None, None] * (a + E * Dyu * beta[None, :]).T[:, None, :]
    dq = np.hstack([_column_major(b) for b in (d_ad, d_bd, d_cd, d_dd)])
    scale = np.einsum("ak,ak->k", vl.conj(), vr)
    return z, dq / scale[:, None]


def _surface_sensitivities(Bu, Cy, Dyu, ctrl, vectors):
    """:func:`_eigen_sensitivities`' ``w^H dA v`` for ``n_u`` inputs (unscaled), with
    ``E = (I - D_d D_yu)^{-1}``, ``b = D_d a + C_d v_c``, ``alpha = w_x^H B_u + w_c^H B_d
    D_yu`` (rows) and ``c = a + D_yu E b``: ``d/dA_d = w_c v_c^T``, ``d/dB_d = w_c c^T``,
    ``d/dC_d = (alpha E)^T v_c^T``, ``d/dD_d = (alpha E)^T c^T`` (``dE = E dD_d D_yu E``)."""
    Bd, Cd, Dd = ctrl
    wx, wc, vx, vc = vectors
    E = np.linalg.inv(np.eye(Dd.shape[0]) - Dd @ Dyu)
    a = Cy @ vx  # (ny, K)
    c = a + Dyu @ (E @ (Dd @ a + Cd @ vc))
    alpha_e = (Bu.T @ wx + (Bd @ Dyu).T @ wc).T @ E  # (K, nu)
    d_ad = wc.T[:, :, None] * vc.T[:, None, :]
    d_bd = wc.T[:, :, None] * c.T[:, None, :]
    d_cd = alpha_e[:, :, None] * vc.T[:, None, :]
    d_dd = alpha_e[:, :, None] * c.T[:, None, :]
    return np.hstack([_column_major(b) for b in (d_ad, d_bd, d_cd, d_dd)])


class _Models:
    """The models' closed-loop eigenvalues and their sensitivities at a point."""

    def __init__(self, plants, structure, decay_rate_1_s):
        self.plants, self.structure, self.sigma = list(plants), structure, float(decay_rate_1_s)
        self.controller = _controller_jacobian(structure)
        self.evaluations = 0

    def _phi(self, plant):
        if self.structure.n_states:
            return np.ones(1)
        return self.structure.basis(plant.speed_m_s)

    def shortfalls(self, theta, gradient: bool):
        """Per model: ``g`` (every eigenvalue's shortfall [1/s]) and, with ``gradient``,
        ``dg / dtheta`` (rows per eigenvalue)."""
        self.evaluations += 1
        theta = np.asarray(theta, dtype=float)
        out = []
        for plant in self.plants:
            ctrl = self.structure.discrete(theta, plant.speed_m_s, plant.dt_s)
            A_cl = closed_loop_matrices(plant.matrices(), *ctrl)[0]
            if not gradient:
                out.append((self._g(np.linalg.eigvals(A_cl), plant.dt_s), None))
                continue
            z, dz_dq = _eigen_sensitivities(plant, ctrl, A_cl)
            dq = np.asarray(self.controller(theta, plant.dt_s, self._phi(plant))[1])
            dz = dz_dq @ dq
            mod2 = np.maximum(np.abs(z) ** 2, 1e-300)
            dg = np.real(np.conj(z)[:, None] * dz) / mod2[:, None] / plant.dt_s
            out.append((self._g(z, plant.dt_s), dg))
        return out

    def _g(self, z, dt):
        return self.sigma + np.log(np.maximum(np.abs(z), 1e-300)) / dt


def _ks(parts, width):
    """``(F, dF, worst)`` of the Kreisselmeier-Steinhauser function of width ``width``."""
    g = np.concatenate([p[0] for p in parts])
    worst = float(np.max(g))
    p = math.log(g.size) / width
    w = np.exp(p * (g - worst))
    total = float(np.sum(w))
    value = worst + math.log(total) / p
    if parts[0][1] is None:
        return value, None, worst
    dg = np.vstack([q[1] for q in parts])
    return value, (w / total) @ dg, worst


class _Found(Exception):
    """Raised inside the line search once a point meets the target."""


def stabilise(
    plants,
    structure,
    theta0,
    decay_rate_1_s: float = 0.0,
    *,
    margin_1_s: float | None = None,
    rounds: int = _ROUNDS,
) -> Stabilisation:
    """Drive a start to a point where every model's loop meets the decay rate.

    Parameters
    ----------
    plants : sequence of DesignPlant
        The (reduced) design plants.
    structure : ControllerStructure
    theta0 : array_like, shape (n_params,)
        Any start (scaled parameters; clipped to the box).
    decay_rate_1_s : float
        Required decay rate ``sigma`` of every closed-loop eigenvalue [1/s].
    margin_1_s : float, optional
        Stop once every model decays at ``sigma + margin`` [1/s]; default
        ``max(MARGIN_FRACTION sigma, MARGIN_FLOOR_1_S)``.
    rounds : int
        Continuation rounds of the smoothing width at most.

    Returns
    -------
    Stabilisation
        The best point found (``.met`` says whether it meets the decay rate).

    Examples
    --------
    The toy torsion mode decays at 0.6 1/s open loop; 0.8 1/s needs twist-rate feedback
    (positive ``u = K y`` with the aileron's negative moment: ``K > 0``):

    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> from aeroservo.design.output_feedback import ControllerStructure
    >>> from aeroservo.design.stabilise import stabilise
    >>> structure = ControllerStructure(("twist_rate_rad_s",), (0.2,))
    >>> found = stabilise([torsion_mode_plant()], structure, np.zeros(1), 0.8)
    >>> found.met, bool(found.theta[0] > 0), round(found.start_shortfall_1_s, 6)
    (True, True, 0.2)
    """
    t0 = time.perf_counter()
    sigma = float(decay_rate_1_s)
    margin = max(MARGIN_FRACTION * sigma, MARGIN_FLOOR_1_S) if margin_1_s is None else margin_1_s
    models = _Models(plants, structure, sigma)
    start = np.clip(np.asarray(theta0, dtype=float).ravel(), -1.0, 1.0)
    best = {"theta": start, "worst": _ks(models.shortfalls(start, False), 1.0)[2]}
    first = best["worst"]

    def objective(theta, width):
        value, grad, worst = _ks(models.shortfalls(theta, True), width)
        if worst < best["worst"]:
            best.update(theta=np.array(theta, dtype=float), worst=worst)
        if worst <= -margin:
            raise _Found
        return value, grad

    width = max(abs(first), margin)
    bounds = [(-1.0, 1.0)] * structure.n_params
    for _ in range(rounds if first > -margin else 0):
        try:
            scipy.optimize.minimize(
                objective,
                best["theta"],
                args=(width,),
                jac=True,
                method="L-BFGS-B",
                bounds=bounds,
                options={"maxiter": _ITERATIONS},
            )
        except _Found:
            break
        width /= 4.0
    theta = best["theta"]
    radii = np.array(
        [np.max(np.abs(np.linalg.eigvals(_closed_loop(p, structure, theta)))) for p in plants]
    )
    steps = np.array([p.dt_s for p in plants])
    return Stabilisation(
        theta=theta,
        theta0=start,
        shortfalls_1_s=sigma + np.log(np.maximum(radii, 1e-300)) / steps,
        spectral_radii=radii,
        start_shortfall_1_s=float(first),
        evaluations=models.evaluations,
        seconds=time.perf_counter() - t0,
    )
