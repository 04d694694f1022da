"""Static aeroelastic equilibrium (thesis section 4.3, Fig. 4.1); the trim is in coupled.trim.

At equilibrium the rates vanish and

    f_int(q) = K q + f_curv(q) = Q_aero(q) + Q_g ,

with Q_aero from the steady vortex lattice on the wing deformed to q. Two iterations:

* ``"fixed-point"`` — the thesis's: q_{k+1} = K^{-1} (Q_aero(q_k) + Q_g - f_curv(q_k)).
  It contracts with a ratio close to q_dyn / q_divergence, so it slows down near divergence
  and fails beyond it; the ratio is monitored and a divergent case is reported, not looped on.
* ``"newton"`` (default) — Newton's method on the residual with the aeroelastic stiffness
  K_ae = d f_int/dq - d Q_aero/dq from central differences of the steady solve; a
  non-positive eigenvalue of K_ae's symmetric part along the solution path means static
  divergence, reported as such.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aeroservo.errors import CaseError, DivergenceError, ModelRangeError, SolverError

__all__ = [
    "STATIC_METHODS",
    "StaticSolution",
    "aeroelastic_stiffness",
    "coordinate_fd_steps",
    "solve_static",
]

STATIC_METHODS = ("newton", "fixed-point")

#: Step of the central differences for the aerodynamic stiffness, as a tip motion: 1e-4 of
#: the semi-span in bending and 1e-4 rad in twist. The steady VLM is smooth in the geometry,
#: so truncation error ~ step^2 (1e-8 relative) is far below the Newton tolerance, while
#: round-off ~ eps/step (1e-12) is negligible.
_FD_TIP_STEP = 1.0e-4


@dataclass(frozen=True)
class StaticSolution:
    """A static aeroelastic equilibrium.

    Attributes
    ----------
    q : ndarray, shape (n_q,)
        Generalised coordinates [m, rad].
    converged : bool
    iterations : int
    residual_N : float
        Norm of the generalised force residual at ``q`` [N].
    CL, tip_bending_m, tip_twist_rad, lift_N : float
    aero : AeroSolution
        The steady aerodynamic solution at ``q``.
    corrections : tuple of float
        Norm of each iteration's change of q (for convergence plots).
    """

    q: np.ndarray
    converged: bool
    iterations: int
    residual_N: float
    CL: float
    tip_bending_m: float
    tip_twist_rad: float
    lift_N: float
    aero: object = field(repr=False)
    corrections: tuple = ()
    method: str = "newton"

    def tip_bending_pct(self, semispan_m: float) -> float:
        return 100.0 * self.tip_bending_m / semispan_m


#: Newton step halvings tried when a step would leave the model's deflection range.
_MAX_STEP_HALVINGS = 4


def _steady(system, q: np.ndarray, deflection_rad=0.0):
    zeros = np.zeros_like(q)
    return system.uvlm.solve_steady(system.kinematics(q, zeros, deflection_rad))


def _check_validity(system, q: np.ndarray, iteration: int, max_tip_bending_frac: float) -> None:
    if not np.all(np.isfinite(q)):
        raise DivergenceError(
            f"static iteration {iteration}: the generalised coordinates became NaN/inf",
            step=iteration,
            cause="nan",
        )
    tip = system.tip_bending_m(q) / system.case.geometry.semispan_m
    if abs(tip) > max_tip_bending_frac:
        raise ModelRangeError(
            f"static iteration {iteration}: tip bending {100 * tip:.1f} % of the semi-span "
            f"exceeds the model's range ({100 * max_tip_bending_frac:.0f} %): static "
            f"divergence or load too large",
            step=iteration,
            cause="deflection beyond validity",
        )


def _finish(system, q, aero, converged, iterations, corrections, method) -> StaticSolution:
    residual = system.static_residual(q, aero)
    return StaticSolution(
        q=q,
        converged=converged,
        iterations=iterations,
        residual_N=float(np.linalg.norm(residual)),
        CL=float(aero.CL),
        tip_bending_m=system.tip_bending_m(q),
        tip_twist_rad=system.tip_twist_rad(q),
        lift_N=system.total_lift_N(aero),
        aero=aero,
        corrections=tuple(corrections),
        method=method,
    )


def coordinate_fd_steps(system, tip_step: float = _FD_TIP_STEP) -> np.ndarray:
    """Central-difference step of each generalised coordinate, shape (n_q,) [m or rad].

    Scaled so that each coordinate moves the tip by ``tip_step`` of the semi-span in
    bending, or ``tip_step`` rad in twist.
    """
    tip_b = np.abs(system.tip.bending[0])
    tip_t = np.abs(system.tip.torsion[0])
    span = system.case.geometry.semispan_m
    steps_b = tip_step * span / np.maximum(tip_b, 1e-3)
    steps_t = tip_step / np.maximum(tip_t, 1e-3)
    return np.concatenate([steps_b, steps_t])


def aeroelastic_stiffness(system, q: np.ndarray, deflection_rad=0.0) -> np.ndarray:
    """d(f_int - Q_aero - Q_g)/dq at q by central differences, shape (n_q, n_q) [N/m, N].

    ``deflection_rad``: the control-surface deflections held (a float, or one per surface).
    """
    n = q.size
    jac = np.empty((n, n))
    steps = coordinate_fd_steps(system)
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = steps[j]
        r_plus = -system.static_residual(q + dq, _steady(system, q + dq, deflection_rad))
        r_minus = -system.static_residual(q - dq, _steady(system, q - dq, deflection_rad))
        jac[:, j] = (r_plus - r_minus) / (2.0 * steps[j])
    return jac


def solve_static(
    system,
    *,
    method: str = "newton",
    tol: float = 1e-9,
    max_iterations: int = 100,
    q0: np.ndarray | None = None,
    max_tip_bending_frac: float = 0.5,
    deflection_rad=0.0,
) -> StaticSolution:
    """Static aeroelastic equilibrium of ``system`` (an :class:`AeroelasticSystem`).

    Parameters
    ----------
    method : {"newton", "fixed-point"}
    tol : float
        Convergence when the change of q is below ``tol`` times (|q| + tip scale), with the
        tip scale 1e-3 of the semi-span [-].
    max_iterations : int
    q0 : ndarray, shape (n_q,), optional
        Starting point; the undeformed wing by default (thesis Fig. 4.1).
    max_tip_bending_frac : float
        Tip deflection (fraction of the semi-span) beyond which the iteration is declared
        divergent.
    deflection_rad : float or array_like, shape (n_surfaces,)
        Control-surface deflections held (trailing edge down) [rad]; one per surface.

    Raises
    ------
    DivergenceError
        Static divergence (or a deflection beyond the model's range).
    SolverError
        No convergence within ``max_iterations`` although no divergence was detected.
    """
    if method not in STATIC_METHODS:
        raise CaseError(
            f"static method {method!r} is not known; choose from {list(STATIC_METHODS)}"
        )
    if not (tol > 0 and max_iterations >= 1):
        raise CaseError(
            f"tol = {tol!r}, max_iterations = {max_iterations!r}: need tol > 0, max_iterations >= 1"
        )
    n = system.n_q
    q = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
    if q.shape != (n,):
        raise CaseError(f"q0 has shape {q.shape}; expected ({n},)")
    scale = 1e-3 * system.case.geometry.semispan_m
    model = system.model
    stiffness = model.stiffness_matrix
    corrections: list[float] = []
    aero = _steady(system, q, deflection_rad)

    if method == "fixed-point":
        ratios: list[float] = []
        for k in range(1, max_iterations + 1):
            curvature = model.internal_force(q) - stiffness @ q
            rhs = system.generalised_aero_force(q, aero) + system.gravity_force - curvature
            q_new = np.linalg.solve(stiffness, rhs)
            change = float(np.linalg.norm(q_new - q))
            corrections.append(change)
            q = q_new
            _check_validity(system, q, k, max_tip_bending_frac)
            aero = _steady(system, q, deflection_rad)
            if change <= tol * (np.linalg.norm(q) + scale):
                return _finish(system, q, aero, True, k, corrections, method)
            if len(corrections) >= 2 and corrections[-2] > 0:
                ratios.append(change / corrections[-2])
                # three growing corrections in a row: the iteration is not a contraction,
                # i.e. the aerodynamic stiffness exceeds the structural one (divergence).
                if len(ratios) >= 3 and min(ratios[-3:]) >= 1.0:
                    raise DivergenceError(
                        f"static iteration {k}: corrections grow (ratio {ratios[-1]:.3f} >= 1): "
                        f"static aeroelastic divergence at {system.speed_m_s:g} m/s",
                        step=k,
                        cause="static divergence",
                    )
        raise SolverError(
            f"static fixed-point iteration did not converge in {max_iterations} iterations "
            f"(last correction {corrections[-1]:.3e}); try method='newton'"
        )

    jac = None
    limit_m = max_tip_bending_frac * system.case.geometry.semispan_m
    for k in range(1, max_iterations + 1):
        residual = system.static_residual(q, aero)
        # The linear structure keeps its first Jacobian (chord method) while that contracts
        # fast; the aerodynamics depend on the deformed geometry, and near divergence that
        # nonlinearity is amplified, so a slow or growing correction refreshes it.
        slow = len(corrections) >= 2 and corrections[-1] > 0.25 * corrections[-2]
        if jac is None or model.curvature == "nonlinear" or slow:
            jac = aeroelastic_stiffness(system, q, deflection_rad)
            sym_eig = np.linalg.eigvalsh(0.5 * (jac + jac.T) / np.diag(stiffness).max())
            if sym_eig.min() <= 0.0 and np.linalg.eigvals(jac).real.min() <= 0.0:
                raise DivergenceError(
                    f"static iteration {k}: the aeroelastic stiffness has a non-positive "
                    f"eigenvalue at {system.speed_m_s:g} m/s: static aeroelastic divergence",
                    step=k,
                    cause="static divergence",
                )
        dq = np.linalg.solve(jac, residual)
        # A full step from far away (the undeformed wing) may overshoot the model's range
        # although the equilibrium lies inside it: halve the step a few times before
        # declaring the deflection out of range.
        for _ in range(_MAX_STEP_HALVINGS):
            if abs(system.tip_bending_m(q + dq)) <= limit_m:
                break
            dq = 0.5 * dq
        q = q + dq
        change = float(np.linalg.norm(dq))
        corrections.append(change)
        _check_validity(system, q, k, max_tip_bending_frac)
        aero = _steady(system, q, deflection_rad)
        if change <= tol * (np.linalg.norm(q) + scale):
            return _finish(system, q, aero, True, k, corrections, method)
    raise SolverError(
        f"static Newton iteration did not converge in {max_iterations} iterations "
        f"(last correction {corrections[-1]:.3e})"
    )
