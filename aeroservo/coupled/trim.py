"""Trim to a target lift from anywhere: the one home of the trim guess and the trim's safeguards.

:func:`trim_alpha` finds the root angle at which the static aeroelastic equilibrium carries a
lift. Below divergence the lift of the elastic wing is nearly affine and increasing in the
angle, so a secant iteration from two probes converges in a few static solves; that is the
path every trim takes while its static solves succeed. When a probe has no equilibrium
inside the model's range (a tip deflection beyond ``max_tip_bending_frac``: the rigid
wing's angle overshoots badly on a soft wing at high speed), the trim does not give up:

* the first probe is brought towards zero angle (halving) until an equilibrium exists;
* a secant step whose equilibrium does not exist is halved back towards the last accepted
  angle, and each retry starts its static Newton from the nearest accepted equilibrium
  (continuation inside the trim, not in the caller);
* once the target is bracketed, a step outside the bracket is replaced by the bracket's
  regula-falsi point (Illinois), so the iteration cannot leave it.

Beyond the static divergence speed no equilibrium exists at any angle: the trim raises a
:class:`~aeroservo.errors.DivergenceError` that names the divergence speed
(:func:`divergence_speed_m_s`, the linear divergence of the undeformed wing).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from aeroservo.coupled.static import StaticSolution, aeroelastic_stiffness, solve_static
from aeroservo.errors import CaseError, DivergenceError, SolverError

__all__ = [
    "TRIM_FIRST_STEP_RAD",
    "divergence_speed_m_s",
    "helmbold_lift_slope",
    "trim_alpha",
    "trim_guess_rad",
]

#: The second probe of the trim lies this far above the first (the secant's first step).
TRIM_FIRST_STEP_RAD = math.radians(0.5)
#: Halvings of a step (towards the last accepted angle) whose equilibrium does not exist.
_MAX_HALVINGS = 12


def helmbold_lift_slope(aspect_ratio: float) -> float:
    """Lift-curve slope ``2 pi A / (2 + sqrt(A^2 + 4))`` of a straight wing [1/rad].

    Helmbold's lifting-line estimate (H. B. Helmbold, 1942), within a few per cent of
    lifting-surface theory for unswept wings of any aspect ratio ``A``.

    Examples
    --------
    >>> round(helmbold_lift_slope(20.0), 3)
    5.686
    """
    return 2.0 * math.pi * aspect_ratio / (2.0 + math.sqrt(aspect_ratio**2 + 4.0))


def trim_guess_rad(case, speed_m_s: float, lift_N: float) -> float:
    """Starting angle of the trim at one speed: the rigid wing's angle for ``lift_N``.

    ``alpha = L / (q S a)``, ``q = rho V^2 / 2``, ``S`` the modelled planform
    (:attr:`Geometry.area_m2`), ``a`` Helmbold's lift slope
    (:func:`helmbold_lift_slope`) of the aspect ratio with the root image
    (``2 s / c_mean`` for ``root = "symmetry"``, ``s / c_mean`` for an isolated wing) [rad].

    A function of the speed alone, not of the previous speed's trim, so every speed of a
    sweep is the same computation serially and on a cluster. The elastic wing twists
    nose-up under load and needs less than this at high speed; :func:`trim_alpha` converges
    from it (and from much worse starts).

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> round(math.degrees(trim_guess_rad(load_case("luton1991"), 140.0, 7819.0)), 3)
    0.76
    """
    geo = case.geometry
    ratio = geo.semispan_aspect_ratio * (2.0 if geo.root == "symmetry" else 1.0)
    q = 0.5 * case.flight.air_density_kg_m3 * speed_m_s**2
    return float(lift_N / (q * geo.area_m2 * helmbold_lift_slope(ratio)))


def divergence_speed_m_s(system) -> float | None:
    """Linear static divergence speed of the undeformed wing of ``system``'s case [m/s].

    The steady lattice's aerodynamic stiffness at the undeformed wing scales with the dynamic
    pressure, ``K_ae(V) = K - (V / V_ref)^2 A`` with ``A = K - K_ae(V_ref)`` from one central
    difference at the system's own speed ``V_ref`` (:func:`aeroservo.coupled.static.
    aeroelastic_stiffness`); divergence is the smallest ``V`` at which ``K_ae`` is singular:
    ``V_ref sqrt(mu)``, ``mu`` the smallest positive real eigenvalue of ``K x = mu A x``.

    Returns
    -------
    float or None
        None when no real positive eigenvalue exists (the wing never diverges).
    """
    q0 = np.zeros(system.n_q)
    stiffness = system.model.stiffness_matrix
    aero = stiffness - aeroelastic_stiffness(system, q0)
    mu = scipy.linalg.eigvals(stiffness, aero)
    finite = mu[np.isfinite(mu)]
    real = finite[np.abs(finite.imag) <= 1e-9 * np.maximum(np.abs(finite), 1.0)].real
    positive = real[real > 0.0]
    if positive.size == 0:
        return None
    return float(system.speed_m_s * math.sqrt(positive.min()))


class _Probes:
    """The accepted (angle, equilibrium) pairs of one trim and the static solves behind them."""

    def __init__(self, make_system, target_lift_N: float, static_kwargs: dict):
        self.make_system = make_system
        self.target = target_lift_N
        self.kwargs = static_kwargs
        self.accepted: list[tuple[float, StaticSolution]] = []
        self.failures: list[tuple[float, str]] = []
        self.last_system = None

    def solve(self, alpha: float, warm: bool) -> StaticSolution | None:
        """The equilibrium at ``alpha``, or None where none exists inside the model's range."""
        kwargs = dict(self.kwargs)
        if warm and self.accepted and "q0" not in kwargs:
            nearest = min(self.accepted, key=lambda item: abs(item[0] - alpha))
            kwargs["q0"] = nearest[1].q
        system = self.make_system(alpha)
        self.last_system = system
        try:
            solution = solve_static(system, **kwargs)
        except (DivergenceError, SolverError) as exc:
            self.failures.append((alpha, (str(exc).splitlines() or [type(exc).__name__])[0]))
            return None
        self.accepted.append((alpha, solution))
        return solution

    def residual(self, solution: StaticSolution) -> float:
        return solution.lift_N - self.target

    def bracket(self) -> tuple[float, float] | None:
        """(angle below, angle above) the target among the accepted probes, if both exist."""
        below = [a for a, s in self.accepted if self.residual(s) < 0.0]
        above = [a for a, s in self.accepted if self.residual(s) > 0.0]
        if not below or not above:
            return None
        return max(below), min(above)


def _first_probe(probes: _Probes, alpha0_rad: float) -> tuple[float, StaticSolution]:
    """The first accepted probe: ``alpha0_rad``, else halved towards zero angle."""
    alpha = alpha0_rad
    for attempt in range(_MAX_HALVINGS + 1):
        solution = probes.solve(alpha, warm=attempt > 0)
        if solution is not None:
            return alpha, solution
        alpha = 0.5 * alpha
    return alpha, None


def _safe_step(probes: _Probes, a_from: float, a_to: float) -> tuple[float, StaticSolution]:
    """Solve at ``a_to``, halving the step back towards ``a_from`` while no equilibrium exists."""
    alpha = a_to
    for attempt in range(_MAX_HALVINGS + 1):
        solution = probes.solve(alpha, warm=attempt > 0)
        if solution is not None:
            return alpha, solution
        alpha = a_from + 0.5 * (alpha - a_from)
    return alpha, None


def _no_trim(probes: _Probes, target_lift_N: float, speed_m_s: float | None) -> Exception:
    """The error of a trim that found no angle: divergence (with its speed) or out of range."""
    system = probes.last_system
    v_div = None
    if system is not None:
        try:
            v_div = divergence_speed_m_s(system)
        except Exception:  # noqa: BLE001 - the estimate is a diagnosis, never a new failure
            v_div = None
    where = f" at {speed_m_s:g} m/s" if speed_m_s is not None else ""
    if v_div is not None and speed_m_s is not None and speed_m_s >= v_div:
        return DivergenceError(
            f"trim to {target_lift_N:g} N{where}: beyond the static divergence speed "
            f"{v_div:.1f} m/s of this wing (no equilibrium at any angle); trim below it, "
            f"e.g. at {0.95 * v_div:.1f} m/s",
            cause="static divergence",
        )
    reached = [s.lift_N for _, s in probes.accepted]
    best = f"; the largest lift inside the model's range was {max(reached):g} N" if reached else ""
    last = probes.failures[-1][1] if probes.failures else "no convergence"
    return SolverError(
        f"trim to {target_lift_N:g} N{where}: no equilibrium carries this lift inside the "
        f"model's range{best} ({last}); lower trim_lift_N or the speed"
    )


def trim_alpha(
    make_system,
    target_lift_N: float,
    *,
    alpha0_rad: float = math.radians(2.0),
    tol_N: float | None = None,
    max_iterations: int = 20,
    **static_kwargs,
) -> tuple[float, StaticSolution]:
    """Angle of attack at which the static equilibrium carries ``target_lift_N``.

    Parameters
    ----------
    make_system : callable
        ``make_system(alpha_rad) -> AeroelasticSystem`` at the wanted speed.
    target_lift_N : float
        Lift of the modelled wing [N] (for a symmetry-root case: of the half wing).
    alpha0_rad : float
        First probe [rad]; the second is :data:`TRIM_FIRST_STEP_RAD` above it. Any start
        works (see the module notes); :func:`trim_guess_rad` is a good one.
    tol_N : float, optional
        Lift tolerance [N]; default 1e-6 of the target (or 1e-6 N).
    max_iterations : int
        Secant iterations after the two probes.
    **static_kwargs
        Passed to :func:`aeroservo.coupled.static.solve_static` (``method``, ...;
        ``deflection_rad`` trims with the control surfaces held deflected, one per surface).

    Returns
    -------
    alpha_rad, StaticSolution

    Raises
    ------
    DivergenceError
        Beyond the static divergence speed (the message gives it); ``cause`` is
        ``"static divergence"``.
    SolverError
        No angle carries the lift inside the model's range, or no convergence.
    """
    if not math.isfinite(target_lift_N):
        raise CaseError(f"target lift = {target_lift_N!r} N: must be finite")
    tol_N = tol_N if tol_N is not None else max(1e-6 * abs(target_lift_N), 1e-6)
    probes = _Probes(make_system, target_lift_N, static_kwargs)
    a0, s0 = _first_probe(probes, float(alpha0_rad))
    if s0 is None:
        raise _no_trim(probes, target_lift_N, _speed_of(probes))
    a1, s1 = _safe_step(probes, a0, a0 + TRIM_FIRST_STEP_RAD)
    if s1 is None:
        raise _no_trim(probes, target_lift_N, _speed_of(probes))
    side = 0  # Illinois: which end of the bracket was kept last (-1 below, +1 above)
    for _ in range(max_iterations):
        f0, f1 = probes.residual(s0), probes.residual(s1)
        if abs(f1) <= tol_N:
            return a1, s1
        if f1 == f0:
            break
        a2 = a1 - f1 * (a1 - a0) / (f1 - f0)
        bracket = probes.bracket()
        if bracket is not None and not (min(bracket) < a2 < max(bracket)):
            a2, side = _illinois(probes, bracket, side)
        a0, s0 = a1, s1
        a1, s1 = _safe_step(probes, a0, a2)
        if s1 is None:
            raise _no_trim(probes, target_lift_N, _speed_of(probes))
    if abs(probes.residual(s1)) <= tol_N:
        return a1, s1
    raise SolverError(
        f"trim did not reach the target lift {target_lift_N:g} N (last {s1.lift_N:g} N at "
        f"alpha = {math.degrees(a1):.4f} deg)"
    )


def _illinois(probes: _Probes, bracket: tuple[float, float], side: int) -> tuple[float, int]:
    """Regula-falsi point of the bracket; the end kept twice in a row has its residual halved."""
    lo, hi = bracket
    f_lo = probes.residual(next(s for a, s in probes.accepted if a == lo))
    f_hi = probes.residual(next(s for a, s in probes.accepted if a == hi))
    if side < 0:
        f_lo *= 0.5
    elif side > 0:
        f_hi *= 0.5
    a = lo - f_lo * (hi - lo) / (f_hi - f_lo)
    if not (min(lo, hi) < a < max(lo, hi)):
        a = 0.5 * (lo + hi)
    return a, (1 if abs(a - lo) > abs(a - hi) else -1)


def _speed_of(probes: _Probes) -> float | None:
    system = probes.last_system
    return None if system is None else float(system.speed_m_s)
