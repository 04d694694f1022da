r"""LQR and LQG on a (reduced) design plant, with python-control.

**LQR** (``lqr_design``): the full-state benchmark of what the aileron can do. The cost is
the plant's own Bryson-scaled performance output, ``sum_k ||z_k||^2`` with ``z = C_z x +
D_zu u``, i.e. ``Q = C_z^T C_z``, ``R = D_zu^T D_zu`` and the cross term ``N = C_z^T D_zu``
(the aileron-rate channel couples state and input), solved by ``control.dlqr(A, B, Q, R,
N)`` (SLICOT) and refined by two Newton (Hewer) steps, each a closed-loop Lyapunov solve;
``u = -K x``.

**LQG** (``lqg_design``): the LQR gain on the estimate of a steady Kalman predictor driven
by the real sensors. Process noise is the (scaled, unit-intensity) gust input, ``G = B_w``;
the measurement noise is the gust's feedthrough to the sensors plus independent sensor
noise of the given rms, ``R = D_yw D_yw^T + diag(noise^2)``, correlated with the process
noise through ``S = B_w D_yw^T``. ``control.dlqe`` has no cross term, so the standard
decorrelation is used: ``dlqe(A - S R^-1 C, I, C, Q_g - S R^-1 S^T, R)`` gives ``L_0`` and
the predictor gain is ``L = L_0 + S R^-1`` (the same ``L = (A P C^T + S)(C P C^T + R)^-1``
as the full Riccati equation; tested against ``scipy.linalg.solve_discrete_are(..., s=S)``).

Estimator form: the **predictor** (``control.dlqe`` returns the predictor gain, see
DEPENDENCIES.md), ``xh_{k+1} = A xh_k + B u_k + L (y_k - C xh_k - D u_k)``, ``u_k = -K xh_k``.
It uses ``y_k`` only in the state update, which fits the march's timing (the output is a
pure function of the controller state; the state advances once per accepted step). As a
discrete controller (positive-feedback convention ``u = C_d xc + D_d y``)

.. math:: A_d = A - B K - L (C - D K), \quad B_d = L, \quad C_d = -K, \quad D_d = 0,

and the closed loop's eigenvalues are those of ``A - B K`` and of ``A - L C`` (separation).

A controller designed at one step ``dt`` is carried in continuous time by the inverse
bilinear map (:func:`inverse_tustin`), so the march's Tustin map at that speed gives it back
exactly, and at other speeds the same continuous compensator.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import scipy.linalg
import slycot

from aeroservo.errors import CaseError, SolverError

__all__ = ["LQGResult", "LQRResult", "inverse_tustin", "lqg_design", "lqr_design"]


@dataclasses.dataclass(frozen=True, eq=False)
class LQRResult:
    """``K`` (1, n), Riccati solution ``S`` (n, n), closed-loop eigenvalues ``E``, weights."""

    K: np.ndarray
    S: np.ndarray
    E: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    N: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class LQGResult:
    """The LQG compensator at one step.

    Attributes
    ----------
    lqr : LQRResult
    L : ndarray, shape (n, n_y)
        Predictor gain.
    P : ndarray, shape (n, n)
        Prediction error covariance (Riccati solution).
    controller : tuple
        Discrete ``(A_d, B_d, C_d, D_d)`` (positive-feedback convention).
    dt_s : float
    """

    lqr: LQRResult
    L: np.ndarray
    P: np.ndarray
    controller: tuple
    dt_s: float


def lqr_design(plant, *, control_weight: float = 1.0, region=None) -> LQRResult:
    """Full-state LQR of a design plant (see the module notes).

    Parameters
    ----------
    plant : DesignPlant
        Usually the reduced plant (the full one has ~1100 states: minutes).
    control_weight : float
        Factor ``c`` on the aileron deflection and rate terms of the cost (1: Bryson as
        scaled), > 0: their rows of ``z`` are multiplied by ``sqrt(c)``, so the cost stays a
        sum of squares for any ``c`` (scaling ``R`` alone would make the cost indefinite
        for ``c < 1``: the rate row couples the state and the input).
    region : DampingDisk, optional
        Place every closed-loop pole in this disk (:mod:`aeroservo.design.region`): the
        Riccati equation is solved for ``((A - c I) / r, B / r)`` with the same weights, whose
        stabilising gain puts the eigenvalues of ``A - B K`` inside ``|z - c| < r``
        (prescribed degree of stability; the cost is then that of the mapped system).

    Returns
    -------
    LQRResult

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.lqg import lqr_design
    >>> lqr = lqr_design(plant)
    >>> lqr.K.shape, bool(np.max(np.abs(lqr.E)) < 1.0)   # stabilising
    ((1, 3), True)
    """
    if not control_weight > 0:
        raise CaseError(f"control_weight = {control_weight!r}: must be > 0")
    A, Bu, _, _, _, _, Cz, Dzu, _ = plant.matrices()
    rows = np.ones(Cz.shape[0])
    rows[-2:] = math.sqrt(control_weight)  # the aileron deflection and rate rows
    Cz, Dzu = Cz * rows[:, None], Dzu * rows[:, None]
    Q = Cz.T @ Cz
    R = Dzu.T @ Dzu
    N = Cz.T @ Dzu
    Am, Bm = (A, Bu) if region is None else (region.map(A), Bu / region.radius)
    K, S, E = _riccati(ct.dlqr, "LQR", region, Am, Bm, Q, R, N)
    K, S = np.asarray(K), np.asarray(S)
    for _ in range(_NEWTON_STEPS):
        K, S = _newton_step(Am, Bm, Q, R, N, K)
    E = np.linalg.eigvals(A - Bu @ K)
    return LQRResult(K, S, E, Q, R, N)


def _riccati(solver, what: str, region, *args):
    """``solver(*args)`` (python-control's dlqr/dlqe, SLICOT), its failure a one-line
    :class:`SolverError` (e.g. a disk touching the unit circle at z = 1 leaves the mapped
    plant's slow poles on the stability boundary).

    SLICOT's accuracy warning (``SlycotResultWarning``: "may be inaccurate", eigenvalues of
    the symplectic pencil close to the unit circle, e.g. lightly damped modes the cost or
    the noise hardly sees), which python-control raises as an error, is answered by
    SciPy's Schur solver (``method="scipy"``); the Newton steps that follow every Riccati
    solution here refine either to the same fixed point."""
    try:
        try:
            return solver(*args)
        except slycot.exceptions.SlycotResultWarning:
            return solver(*args, method="scipy")
    except (slycot.exceptions.SlycotArithmeticError, np.linalg.LinAlgError) as exc:
        where = "" if region is None else " in the damping disk (raise its decay rate)"
        first = " ".join(str(exc).split())
        raise SolverError(
            f"the {what} Riccati equation has no stabilising solution{where}: {first}"
        ) from None


#: Newton (Hewer) refinement steps after SLICOT's Riccati solution. On plants whose Riccati
#: solution is singular (delay states the cost does not see) SB02OD's residual was 2e-10
#: relative; each step is a closed-loop Lyapunov solve and converges quadratically.
_NEWTON_STEPS = 2


def _newton_step(A, B, Q, R, N, K):
    """One policy-iteration step: the cost matrix of ``u = -K x``, then the better gain."""
    Acl = A - B @ K
    W = Q - N @ K - K.T @ N.T + K.T @ R @ K
    S = scipy.linalg.solve_discrete_lyapunov(Acl.T, 0.5 * (W + W.T))
    S = 0.5 * (S + S.T)
    K_new = np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A + N.T)
    return K_new, S


def lqg_design(
    plant,
    sensor_noise_rms,
    *,
    control_weight: float = 1.0,
    input_noise_rms: float = 0.0,
    region=None,
    estimator_region="same",
) -> LQGResult:
    """LQG compensator from the plant's sensors (see the module notes).

    Parameters
    ----------
    plant : DesignPlant
    sensor_noise_rms : sequence of float
        Rms of each sensor's noise per sample (sensor units), > 0.
    control_weight : float
        As :func:`lqr_design`.
    input_noise_rms : float
        Fictitious noise at the aileron command [rad per sample], >= 0: loop-transfer
        recovery at the plant input (Doyle-Stein). As it grows the loop broken at the
        actuator approaches the full-state LQR loop, recovering its margins there.
    region : DampingDisk, optional
        Place the regulator's and the estimator's poles (hence, by separation, every
        closed-loop pole of this plant's loop) in the disk: as :func:`lqr_design`, and the
        filter Riccati for ``(A - c I) / r`` with the process noise scaled by ``1 / r``
        (``L = r L_mapped`` puts the eigenvalues of ``A - L C`` inside the disk).
    estimator_region : DampingDisk or None or "same"
        The estimator's own region (None: the plain Kalman predictor); default: ``region``.

    Returns
    -------
    LQGResult

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.lqg import lqg_design
    >>> Ad, Bd, Cd, Dd = lqg_design(plant, [0.01]).controller   # twist-rate noise [rad/s]
    >>> Ad.shape, Bd.shape, Cd.shape
    ((3, 3), (3, 1), (1, 3))
    """
    noise = np.asarray(sensor_noise_rms, dtype=float).ravel()
    if noise.size != plant.n_y or not np.all(noise > 0):
        raise CaseError(
            f"sensor_noise_rms = {noise.tolist()}: one value > 0 per sensor "
            f"({list(plant.sensors)}) is required"
        )
    lqr = lqr_design(plant, control_weight=control_weight, region=region)
    if not (np.isfinite(input_noise_rms) and input_noise_rms >= 0):
        raise CaseError(f"input_noise_rms = {input_noise_rms!r}: must be finite and >= 0")
    A_plant, Bu, Bw, Cy, Dyu, Dyw, *_ = plant.matrices()
    same = isinstance(estimator_region, str) and estimator_region == "same"
    est = region if same else estimator_region
    r = 1.0 if est is None else est.radius
    A = A_plant if est is None else est.map(A_plant)
    Bu = Bu / r  # the mapped system (identity without a region): L below is r L_mapped
    Bw = Bw / r
    # the process noise: the gust, and the fictitious input noise of the recovery, which
    # reaches the sensors through their feedthrough of the command as well
    Bw = np.hstack([Bw, input_noise_rms * Bu])
    Dyw = np.hstack([Dyw, input_noise_rms * Dyu])
    R = Dyw @ Dyw.T + np.diag(noise**2)
    S = Bw @ Dyw.T
    Rinv_S = np.linalg.solve(R, S.T).T  # S R^-1
    Qg = Bw @ Bw.T - Rinv_S @ S.T
    Qg = 0.5 * (Qg + Qg.T)
    n = A.shape[0]
    L0, P, _ = _riccati(ct.dlqe, "Kalman", est, A - Rinv_S @ Cy, np.eye(n), Cy, Qg, R)
    L = np.asarray(L0) + Rinv_S
    # the filter Riccati is the regulator Riccati of (A^T, C^T, Bw Bw^T, R, S): the same
    # Newton refinement (with C P C^T + R conditioned ~1e5 on the accelerometer plants, the
    # transformed SB02OD solution's 1e-12 residual left 1e-7 errors in L)
    Qw = Bw @ Bw.T
    for _ in range(_NEWTON_STEPS):
        Lt, P = _newton_step(A.T, Cy.T, Qw, R, S, L.T)
        L = Lt.T
    L, Bu = r * L, Bu * r
    K = lqr.K
    Ad = A_plant - Bu @ K - L @ (Cy - Dyu @ K)
    controller = (Ad, L, -K, np.zeros((1, plant.n_y)))
    return LQGResult(lqr=lqr, L=L, P=np.asarray(P), controller=controller, dt_s=plant.dt_s)


def inverse_tustin(Ad, Bd, Cd, Dd, dt_s: float):
    """Continuous ``(A_c, B_c, C_c, D_c)`` whose Tustin map at ``dt_s`` is the given one.

    ``A_c = (2/dt) (A_d + I)^-1 (A_d - I)``, ``B_c = (I - a A_c) B_d / dt``,
    ``C_c = C_d (I - a A_c)``, ``D_c = D_d - a C_d B_c``, ``a = dt/2``; needs no eigenvalue
    of ``A_d`` at -1.

    Examples
    --------
    The inverse of :func:`aeroservo.design.closed_loop.tustin`:

    >>> import numpy as np
    >>> from aeroservo.controllers.base import tustin
    >>> from aeroservo.design.lqg import inverse_tustin
    >>> Ac, Bc, Cc, Dc = (np.array([[-3.0]]), np.array([[2.0]]), np.array([[1.5]]),
    ...                   np.array([[0.1]]))
    >>> back = inverse_tustin(*tustin(Ac, Bc, Cc, Dc, 0.005), 0.005)
    >>> all(np.allclose(x, y) for x, y in zip(back, (Ac, Bc, Cc, Dc)))
    True
    """
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (Ad, Bd, Cd, Dd))
    n = Ad.shape[0]
    eye = np.eye(n)
    if np.linalg.cond(Ad + eye) > 1e12:
        raise CaseError("the controller has an eigenvalue at z = -1: no continuous equivalent")
    a = 0.5 * dt_s
    Ac = np.linalg.solve(Ad + eye, Ad - eye) / a
    M = eye - a * Ac
    Bc = M @ Bd / dt_s
    Cc = Cd @ M
    Dc = Dd - a * Cd @ Bc
    return Ac, Bc, Cc, Dc
