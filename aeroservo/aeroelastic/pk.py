"""Strip-theory p-k flutter analysis with Theodorsen's function: a quick independent estimate.

The structure is ``M q'' + D q' + K q = F_aero``. For harmonic motion ``q = q_bar e^{i omega t}``
strip theory gives ``F_aero = A(omega, U) q_bar`` with a complex matrix ``A`` (Theodorsen's
section loads, :func:`aeroservo.aero.theory.section_load_coefficients`, integrated over the
span against the mode shapes). The p-k method (Hassig 1971) writes ``A = A_R + i A_I`` and
replaces ``i A_I`` by ``(A_I / omega) p``, which is exact on the imaginary axis:

.. math::

    \\left[M p^2 + \\left(D - \\frac{A_I(\\omega, U)}{\\omega}\\right) p
          + K - A_R(\\omega, U)\\right] \\bar q = 0 ,

and iterates ``omega = Im p`` for each root until it is consistent. The damping of a root is
reported as the damping ratio ``zeta = -Re p / |p|`` (positive: decaying); at ``zeta = 0`` the
motion is harmonic, so the flutter point of the p-k method equals Theodorsen's exact one.

Roots are tracked from zero airspeed (where only apparent mass acts) in small speed steps,
each started from the previous converged root. Static divergence is found directly from the
quasi-steady (``omega = 0``) loads, ``det(K - U^2 A_0) = 0``, which is where a real root
of the p-k problem crosses zero.

References
----------
.. [1] H. J. Hassig, "An approximate true damping solution of the flutter equation by
   determinant iteration", J. Aircraft 8(11), 885-889, 1971.
.. [2] D. H. Hodges, G. A. Pierce, *Introduction to Structural Dynamics and
   Aeroelasticity*, 2nd ed., Cambridge University Press, 2011, §5.5 (typical section).
.. [3] T. Theodorsen, NACA Report 496, 1935.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
import scipy.linalg

from aeroservo.aero.theory import section_load_coefficients
from aeroservo.errors import CaseError, SolverError
from aeroservo.lti import tracking

__all__ = [
    "FlutterPoint",
    "PKResult",
    "PKSystem",
    "divergence_speed",
    "flutter_point",
    "pk_sweep",
    "refine_flutter_point",
    "typical_section_pk",
    "typical_section_system",
    "wing_pk",
    "wing_system",
]

#: Lowest reduced frequency used in the aerodynamic matrices: real (aperiodic) roots have
#: Im p = 0, where A_I / omega grows like ln k; at k = 1e-4 it is finite and the quasi-steady
#: loads are reproduced to O(k ln k) ~ 1e-3.
_K_FLOOR = 1e-4

#: Fixed-point tolerance on omega (relative to the root's magnitude) and iteration cap.
_OMEGA_RTOL = 1e-10
_MAX_ITERATIONS = 200


@dataclasses.dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class PKSystem:
    """Structural matrices and harmonic aerodynamic matrix of a p-k problem.

    Parameters
    ----------
    mass_matrix, damping_matrix, stiffness_matrix : ndarray, shape (n_q, n_q)
        Generalised structural matrices [SI].
    aero_matrix : callable ``(omega_rad_s, speed_m_s) -> ndarray, shape (n_q, n_q), complex``
        ``A`` with ``F_aero = A q_bar`` for ``q = q_bar e^{i omega t}`` [SI].
    reference_semichord_m : float
        Semichord used for the reported reduced frequencies ``k = omega b / U`` [m].
    labels : tuple of str
        Names of the generalised coordinates.
    """

    mass_matrix: np.ndarray
    damping_matrix: np.ndarray
    stiffness_matrix: np.ndarray
    aero_matrix: Callable[[float, float], np.ndarray]
    reference_semichord_m: float
    labels: tuple[str, ...]

    @property
    def n_q(self) -> int:
        """Number of generalised coordinates."""
        return self.mass_matrix.shape[0]


@dataclasses.dataclass(frozen=True)
class FlutterPoint:
    """A zero-damping crossing of one root (``zeta`` from positive to negative)."""

    #: Flutter speed [m/s].
    speed_m_s: float
    #: Frequency of the neutral oscillation [rad/s].
    frequency_rad_s: float
    #: Index of the root (column of :attr:`PKResult.frequencies_rad_s`).
    root: int
    #: ``omega b_ref / U`` at the flutter point [-].
    reduced_frequency: float


@dataclasses.dataclass(frozen=True, eq=False)  # holds arrays: identity equality
class PKResult:
    """Roots of the p-k problem along a speed sweep.

    Attributes
    ----------
    speeds_m_s : ndarray, shape (n_speeds,)
        Airspeeds [m/s].
    eigenvalues : ndarray of complex, shape (n_speeds, n_roots)
        Converged roots ``p`` (upper half plane), tracked in columns [1/s].
    frequencies_rad_s : ndarray, shape (n_speeds, n_roots)
        ``Im p`` [rad/s].
    damping_ratio : ndarray, shape (n_speeds, n_roots)
        ``zeta = -Re p / |p|``; positive means decaying [-].
    reduced_frequencies : ndarray, shape (n_speeds, n_roots)
        ``Im p b_ref / U`` (``inf`` at zero speed) [-].
    root_labels : tuple of str, length n_roots
        For each root, its zero-speed frequency and the dominant coordinate.
    flutter : FlutterPoint or None
        The lowest-speed zero-damping crossing, refined by bisection; ``None`` if no root
        becomes unstable within the sweep.
    divergence_speed_m_s : float or None
        Lowest static divergence speed (any, also beyond the sweep), or ``None`` [m/s].
    """

    speeds_m_s: np.ndarray
    eigenvalues: np.ndarray
    frequencies_rad_s: np.ndarray
    damping_ratio: np.ndarray
    reduced_frequencies: np.ndarray
    root_labels: tuple[str, ...]
    flutter: FlutterPoint | None
    divergence_speed_m_s: float | None

    @property
    def flutter_speed_m_s(self) -> float | None:
        """Flutter speed, or ``None`` [m/s]."""
        return None if self.flutter is None else self.flutter.speed_m_s

    @property
    def flutter_frequency_rad_s(self) -> float | None:
        """Flutter frequency, or ``None`` [rad/s]."""
        return None if self.flutter is None else self.flutter.frequency_rad_s


def _readonly(array) -> np.ndarray:
    out = np.array(array)
    out.flags.writeable = False
    return out


def _state_eigenvalues(system: PKSystem, omega: float, speed: float) -> np.ndarray:
    """Eigenvalues of the p-k pencil with the aerodynamics frozen at ``omega``."""
    n = system.n_q
    aero = system.aero_matrix(omega, speed)
    damping = system.damping_matrix - aero.imag / omega
    stiffness = system.stiffness_matrix - aero.real
    mass_inv = np.linalg.inv(system.mass_matrix)
    state = np.zeros((2 * n, 2 * n))
    state[:n, n:] = np.eye(n)
    state[n:, :n] = -mass_inv @ stiffness
    state[n:, n:] = -mass_inv @ damping
    return np.linalg.eigvals(state)


def _converge_root(system: PKSystem, speed: float, guess: complex, others=()) -> complex:
    """Fixed-point iteration ``omega <- Im p`` for the root nearest ``guess``.

    Candidates closer to another branch's guess (``others``) than to this one's are skipped,
    so that a branch whose own fixed point disappears (a pair turning into two real roots)
    does not land on a neighbour. Once a branch reaches the real axis it stays a real root,
    evaluated with the quasi-steady floor frequency.
    """
    omega_floor = _K_FLOOR * speed / system.reference_semichord_m if speed > 0 else 1e-12
    others = np.asarray(others, dtype=complex).ravel()
    p = complex(guess.real, max(guess.imag, 0.0))
    for _ in range(_MAX_ITERATIONS):
        omega = max(p.imag, omega_floor)
        roots = _state_eigenvalues(system, omega, speed)
        roots = roots[roots.imag >= -1e-12 * max(1.0, abs(p))]
        if p.imag <= omega_floor:
            real_roots = roots[np.abs(roots.imag) <= 1e-12 * np.maximum(1.0, np.abs(roots))]
            roots = real_roots if real_roots.size else roots
        if others.size:
            own = np.abs(roots - guess) <= np.min(np.abs(roots[:, None] - others[None, :]), axis=1)
            if np.any(own):
                roots = roots[own]
        p_new = complex(roots[np.argmin(np.abs(roots - p))])
        scale = max(abs(p_new), omega_floor)
        if abs(p_new - p) <= _OMEGA_RTOL * scale:
            return p_new
        p = p_new
    raise SolverError(
        f"p-k iteration did not converge at speed {speed:.6g} m/s near p = {p:.6g}"
        f" after {_MAX_ITERATIONS} iterations"
    )


def _zero_speed_roots(system: PKSystem) -> np.ndarray:
    """Roots at U = 0 (apparent mass only), one per coordinate, ascending frequency."""
    squared = scipy.linalg.eigh(system.stiffness_matrix, system.mass_matrix, eigvals_only=True)
    omega_struct = np.sqrt(np.clip(squared, 0.0, None))
    roots = []
    for w in omega_struct:
        roots.append(_converge_root(system, 0.0, complex(0.0, max(w, 1e-9))))
    return np.array(roots)


def _tracking_speeds(speeds: np.ndarray, max_step: float) -> np.ndarray:
    grid = [0.0]
    for target in speeds:
        if target <= grid[-1]:
            continue
        n_sub = max(1, int(np.ceil((target - grid[-1]) / max_step)))
        grid.extend(np.linspace(grid[-1], target, n_sub + 1)[1:])
    return np.array(grid)


def divergence_speed(system: PKSystem) -> float | None:
    """Lowest static divergence speed from the quasi-steady loads.

    With ``A(0, U) = U^2 A_0`` (only ``alpha``-terms survive at ``omega = 0``), divergence is
    the smallest ``U`` with ``det(K - U^2 A_0) = 0``: the generalised eigenvalue problem
    ``K x = lambda A_0 x``, ``lambda = U^2 > 0``.

    Parameters
    ----------
    system : PKSystem

    Returns
    -------
    float or None
        Divergence speed [m/s], ``None`` if no positive real eigenvalue exists.
    """
    reference_speed = 1.0
    a0 = np.real(system.aero_matrix(0.0, reference_speed)) / reference_speed**2
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = scipy.linalg.eigvals(system.stiffness_matrix, a0)
    lam = lam[np.isfinite(lam)]
    lam = lam[(np.abs(lam.imag) <= 1e-9 * np.abs(lam)) & (lam.real > 0)].real
    return float(np.sqrt(lam.min())) if lam.size else None


def _bisect_crossing(system, root, speed_lo, p_lo, speed_hi, p_hi, tol):
    """Bisection on the sign of ``zeta`` of one root between two bracketing speeds."""
    zeta_lo = tracking.damping_ratio(np.array([p_lo]))[0]
    zeta_hi = tracking.damping_ratio(np.array([p_hi]))[0]
    while speed_hi - speed_lo > tol:
        speed_mid = 0.5 * (speed_lo + speed_hi)
        frac = (speed_mid - speed_lo) / (speed_hi - speed_lo)
        p_mid = _converge_root(system, speed_mid, p_lo + frac * (p_hi - p_lo))
        zeta_mid = tracking.damping_ratio(np.array([p_mid]))[0]
        if zeta_mid > 0.0:
            speed_lo, p_lo, zeta_lo = speed_mid, p_mid, zeta_mid
        else:
            speed_hi, p_hi, zeta_hi = speed_mid, p_mid, zeta_mid
    # Final linear interpolation of zeta inside the last bracket.
    w = zeta_lo / (zeta_lo - zeta_hi) if zeta_lo != zeta_hi else 0.5
    speed = speed_lo + w * (speed_hi - speed_lo)
    frequency = p_lo.imag + w * (p_hi.imag - p_lo.imag)
    return FlutterPoint(
        speed_m_s=float(speed),
        frequency_rad_s=float(frequency),
        root=int(root),
        reduced_frequency=float(frequency * system.reference_semichord_m / speed),
    )


def _check_speeds(speeds_m_s) -> np.ndarray:
    speeds = np.asarray(speeds_m_s, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2:
        raise CaseError(
            f"speeds_m_s has shape {speeds.shape}; expected (n_speeds,) with n_speeds >= 2"
        )
    if not np.all(np.isfinite(speeds)) or np.any(speeds < 0.0) or np.any(np.diff(speeds) <= 0.0):
        raise CaseError(
            f"speeds_m_s={speeds_m_s!r} is not allowed; "
            "must be finite, >= 0 and strictly increasing"
        )
    return speeds


def pk_sweep(
    system: PKSystem,
    speeds_m_s: Sequence[float] | np.ndarray,
    *,
    max_step_m_s: float | None = None,
    speed_tol_m_s: float = 0.1,
) -> PKResult:
    """Track the p-k roots over a speed sweep and locate flutter and divergence.

    Parameters
    ----------
    system : PKSystem
        Structural and aerodynamic matrices.
    speeds_m_s : array_like, shape (n_speeds,)
        Airspeeds, strictly increasing, >= 0 [m/s].
    max_step_m_s : float, optional
        Largest speed step used to track roots between zero and the requested speeds
        (default: 1/200 of the highest speed) [m/s].
    speed_tol_m_s : float
        Width of the final bisection bracket of the flutter speed [m/s].

    Returns
    -------
    PKResult
    """
    speeds = _check_speeds(speeds_m_s)
    if max_step_m_s is None:
        max_step_m_s = speeds[-1] / 200.0
    if not np.isfinite(max_step_m_s) or max_step_m_s <= 0:
        raise CaseError(f"max_step_m_s={max_step_m_s!r} is not allowed; must be > 0")
    if not np.isfinite(speed_tol_m_s) or speed_tol_m_s <= 0:
        raise CaseError(f"speed_tol_m_s={speed_tol_m_s!r} is not allowed; must be > 0")

    grid = _tracking_speeds(speeds, max_step_m_s)
    roots = _zero_speed_roots(system)
    history = [roots]
    for speed in grid[1:]:
        guesses = roots
        if len(history) >= 2:
            # Linear extrapolation in speed keeps neighbouring roots from swapping.
            guesses = 2.0 * history[-1] - history[-2]
        roots = np.array(
            [_converge_root(system, speed, g, np.delete(guesses, r)) for r, g in enumerate(guesses)]
        )
        history.append(roots)
    history = np.array(history)  # (n_grid, n_roots)

    zeta_grid = tracking.damping_ratio(history)
    flutter = None
    crossings = []
    for r in range(history.shape[1]):
        oscillatory = history[:, r].imag > 1e-9 * np.maximum(np.abs(history[:, r]), 1e-300)
        unstable = (zeta_grid[:-1, r] > 0) & (zeta_grid[1:, r] <= 0) & oscillatory[1:]
        hits = np.nonzero(unstable)[0]
        if hits.size:
            i = hits[0]
            crossings.append((grid[i], r, i))
    if crossings:
        _, r, i = min(crossings)
        flutter = _bisect_crossing(
            system, r, grid[i], history[i, r], grid[i + 1], history[i + 1, r], speed_tol_m_s
        )

    index = np.searchsorted(grid, speeds)
    eig = history[index]
    moving = speeds[:, None] > 0
    safe_speeds = np.where(moving, speeds[:, None], 1.0)
    reduced = np.where(moving, eig.imag * system.reference_semichord_m / safe_speeds, np.inf)
    labels = tuple(
        f"{history[0, r].imag:.4g} rad/s at U=0, "
        f"{system.labels[int(np.argmax(np.abs(_root_vector(system, history[0, r]))))]}"
        for r in range(history.shape[1])
    )
    return PKResult(
        speeds_m_s=_readonly(speeds),
        eigenvalues=_readonly(eig),
        frequencies_rad_s=_readonly(eig.imag),
        damping_ratio=_readonly(tracking.damping_ratio(eig)),
        reduced_frequencies=_readonly(reduced),
        root_labels=labels,
        flutter=flutter,
        divergence_speed_m_s=divergence_speed(system),
    )


def _root_vector(system: PKSystem, p: complex) -> np.ndarray:
    """Mode shape of a zero-speed root, scaled by sqrt(diag M) so coordinates compare."""
    omega = max(p.imag, 1e-12)
    aero = system.aero_matrix(omega, 0.0)
    matrix = system.stiffness_matrix - aero.real - omega**2 * system.mass_matrix
    _, _, vh = np.linalg.svd(matrix)
    return vh[-1].conj() * np.sqrt(np.diag(system.mass_matrix))


def flutter_point(
    system: PKSystem,
    speeds_m_s: Sequence[float] | np.ndarray,
    *,
    speed_tol_m_s: float = 0.1,
    max_step_m_s: float | None = None,
) -> FlutterPoint | None:
    """Flutter speed and frequency by root tracking and bisection on the damping sign.

    Parameters
    ----------
    system : PKSystem
    speeds_m_s : array_like, shape (n_speeds,)
        Sweep to search, strictly increasing [m/s].
    speed_tol_m_s : float
        Final bracket width [m/s] (0.1 m/s default).
    max_step_m_s : float, optional
        Tracking step (see :func:`pk_sweep`) [m/s].

    Returns
    -------
    FlutterPoint or None
        ``None`` if no root loses its damping in the sweep.
    """
    return pk_sweep(
        system, speeds_m_s, max_step_m_s=max_step_m_s, speed_tol_m_s=speed_tol_m_s
    ).flutter


def refine_flutter_point(
    system: PKSystem,
    point: FlutterPoint,
    *,
    search_rel: float = 0.05,
    speed_tol_m_s: float = 1.0e-6,
) -> FlutterPoint:
    """The crossing of the root through ``point`` on a (slightly) changed system.

    Follows the root that is neutral at ``point`` (``p = i omega``) locally, without
    tracking from zero speed: its damping ``Re p`` is found at speeds within
    ``(1 +- search_rel) point.speed_m_s`` and its zero by Brent's method. For perturbation
    studies of one system (:mod:`aeroservo.aeroelastic.sensitivity`), whose other roots may
    behave badly far from the flutter point.

    Parameters
    ----------
    system : PKSystem
    point : FlutterPoint
        A crossing of a nearby system (its ``root`` index is kept).
    search_rel : float
        Half-width of the speed bracket, relative [-].
    speed_tol_m_s : float
        Brent's tolerance on the speed [m/s].

    Returns
    -------
    FlutterPoint
    """
    import scipy.optimize

    guess = complex(0.0, point.frequency_rad_s)
    lo, hi = (1.0 - search_rel) * point.speed_m_s, (1.0 + search_rel) * point.speed_m_s

    def growth(speed):
        return _converge_root(system, speed, guess).real

    g_lo, g_hi = growth(lo), growth(hi)
    if not (g_lo < 0.0 < g_hi):
        raise SolverError(
            f"refine_flutter_point: the root at {point.frequency_rad_s:.4g} rad/s does not "
            f"cross between {lo:.5g} and {hi:.5g} m/s (growth {g_lo:.3g}, {g_hi:.3g} 1/s)"
        )
    speed = scipy.optimize.brentq(growth, lo, hi, xtol=speed_tol_m_s)
    omega = _converge_root(system, speed, guess).imag
    return FlutterPoint(
        speed_m_s=float(speed),
        frequency_rad_s=float(omega),
        root=point.root,
        reduced_frequency=float(omega * system.reference_semichord_m / speed),
    )


# -- typical section --------------------------------------------------------------------------


def typical_section_system(
    a: float, x_theta: float, mu: float, r2: float, sigma: float
) -> PKSystem:
    """Two-degree-of-freedom typical section in units with ``b = 1 m``, ``omega_theta = 1 rad/s``.

    Coordinates ``q = [h, theta]`` (plunge up [m], pitch nose-up [rad]) about the elastic
    axis at ``x = a b``; the centre of mass is ``x_theta b`` aft of it. With ``rho = 1`` and
    ``m = mu pi rho b^2``: ``S = m x_theta b``, ``I = m r^2 b^2``, ``k_h = m sigma^2
    omega_theta^2``, ``k_theta = I omega_theta^2``. In these units a speed in m/s is
    ``U / (b omega_theta)`` and a frequency in rad/s is ``omega / omega_theta``.

    Parameters
    ----------
    a : float
        Elastic-axis position aft of mid-chord in semichords, in (-1, 1) [-].
    x_theta : float
        Centre-of-mass offset aft of the elastic axis in semichords [-].
    mu : float
        Mass ratio ``m / (pi rho b^2)`` (> 0) [-].
    r2 : float
        Squared radius of gyration about the elastic axis over ``b^2`` (> x_theta^2) [-].
    sigma : float
        Frequency ratio ``omega_h / omega_theta`` (>= 0) [-].

    Returns
    -------
    PKSystem
    """
    for name, value in {"a": a, "x_theta": x_theta, "mu": mu, "r2": r2, "sigma": sigma}.items():
        if not np.isfinite(value):
            raise CaseError(f"{name}={value!r} is not allowed; must be finite")
    if not -1.0 < a < 1.0:
        raise CaseError(f"a={a!r} is not allowed; the elastic axis must lie on the chord, |a| < 1")
    if mu <= 0.0:
        raise CaseError(f"mu={mu!r} is not allowed; mass ratio must be > 0")
    if r2 <= x_theta**2:
        raise CaseError(
            f"r2={r2!r} is not allowed; must exceed x_theta^2 = {x_theta**2:.6g}"
            " (positive-definite mass matrix)"
        )
    if sigma < 0.0:
        raise CaseError(f"sigma={sigma!r} is not allowed; frequency ratio must be >= 0")
    rho, b, omega_theta = 1.0, 1.0, 1.0
    m = mu * np.pi * rho * b**2
    s_theta = m * x_theta * b
    inertia = m * r2 * b**2
    # Centre of mass aft of the axis moves down under nose-up pitch: z_cg = h - x_theta b theta.
    mass = np.array([[m, -s_theta], [-s_theta, inertia]])
    stiffness = np.diag([m * (sigma * omega_theta) ** 2, inertia * omega_theta**2])

    def aero_matrix(omega: float, speed: float) -> np.ndarray:
        l_h, l_a, m_h, m_a = section_load_coefficients(omega, speed, b, rho, a)
        return np.array([[l_h, l_a], [m_h, m_a]], dtype=complex)

    return PKSystem(
        mass_matrix=_readonly(mass),
        damping_matrix=_readonly(np.zeros((2, 2))),
        stiffness_matrix=_readonly(stiffness),
        aero_matrix=aero_matrix,
        reference_semichord_m=b,
        labels=("h", "theta"),
    )


def typical_section_pk(
    a: float,
    x_theta: float,
    mu: float,
    r2: float,
    sigma: float,
    speeds_reduced: Sequence[float] | np.ndarray,
    *,
    speed_tol: float = 1e-5,
) -> PKResult:
    """p-k sweep of the typical section in reduced units.

    Parameters
    ----------
    a, x_theta, mu, r2, sigma : float
        See :func:`typical_section_system`.
    speeds_reduced : array_like, shape (n_speeds,)
        Reduced speeds ``U / (b omega_theta)``, strictly increasing [-].
    speed_tol : float
        Bisection bracket of the reduced flutter speed [-].

    Returns
    -------
    PKResult
        With ``speeds_m_s`` = ``U / (b omega_theta)``, ``frequencies_rad_s`` =
        ``omega / omega_theta`` and the flutter point in the same reduced units.
    """
    system = typical_section_system(a, x_theta, mu, r2, sigma)
    return pk_sweep(system, speeds_reduced, speed_tol_m_s=speed_tol)


# -- wing by strip theory ---------------------------------------------------------------------


def wing_system(model, case, n_gauss: int = 40, coefficient_scale=None) -> PKSystem:
    """Strip-theory p-k system of a cantilevered wing on its modal basis.

    At Gauss-Legendre stations ``y_k`` over the semi-span, the section loads of Theodorsen's
    theory with the local semichord ``b = c(y)/2`` and axis ``a = 2 x_ea/c - 1`` (elastic axis
    at ``elastic_axis_chord_frac`` of the local chord) are projected on the modes:

    .. math::

        A_{B_i B_j} = \\int L_h \\psi_i \\psi_j\\,dy,\\;
        A_{B_i C_j} = \\int L_\\alpha \\psi_i \\chi_j\\,dy,\\;
        A_{C_i B_j} = \\int M_h \\chi_i \\psi_j\\,dy,\\;
        A_{C_i C_j} = \\int M_\\alpha \\chi_i \\chi_j\\,dy .

    Parameters
    ----------
    model : aeroservo.structure.ModalModel
        Modal model (``mass_matrix``, ``damping_matrix``, ``stiffness_matrix``,
        ``bending_shapes``, ``torsion_shapes``, ``semispan_m``).
    case : aeroservo.config.WingCase
        Case giving the planform and the air density.
    n_gauss : int
        Number of Gauss-Legendre stations over the semi-span (>= 4).
    coefficient_scale : sequence of 4 complex, optional
        Factors on the section coefficients ``(L_h, L_alpha, M_h, M_alpha)`` at every station
        (default 1): a relative error ``eps`` of one of them is the factor ``1 + eps``
        (:func:`aeroservo.aeroelastic.sensitivity.flutter_sensitivity`).

    Returns
    -------
    PKSystem
    """
    scale = np.ones(4, dtype=complex)
    if coefficient_scale is not None:
        scale = np.asarray(coefficient_scale, dtype=complex)
        if scale.shape != (4,) or not np.all(np.isfinite(scale)):
            raise CaseError(
                f"coefficient_scale={coefficient_scale!r} must be 4 finite (complex) factors "
                "on (L_h, L_alpha, M_h, M_alpha)"
            )
    if isinstance(n_gauss, bool) or not isinstance(n_gauss, int | np.integer) or n_gauss < 4:
        raise CaseError(f"n_gauss={n_gauss!r} is not allowed; must be an integer >= 4")
    geometry = case.geometry
    semispan = float(model.semispan_m)
    if not np.isclose(semispan, geometry.semispan_m):
        raise CaseError(
            f"model.semispan_m={semispan!r} differs from case.geometry.semispan_m="
            f"{geometry.semispan_m!r}; build the model from this case"
        )
    nodes, weights = np.polynomial.legendre.leggauss(int(n_gauss))
    y = 0.5 * semispan * (nodes + 1.0)
    w = 0.5 * semispan * weights
    semichord = 0.5 * np.asarray(geometry.chord_m(y), dtype=float)
    axis_a = np.full_like(y, 2.0 * geometry.elastic_axis_chord_frac - 1.0)
    rho = float(case.flight.air_density_kg_m3)
    psi = model.bending_shapes(y)
    chi = model.torsion_shapes(y)
    n_b = psi.shape[1]

    def aero_matrix(omega: float, speed: float) -> np.ndarray:
        l_h, l_a, m_h, m_a = (
            c * f
            for c, f in zip(
                section_load_coefficients(omega, speed, semichord, rho, axis_a), scale, strict=True
            )
        )
        a_bb = psi.T @ ((w * l_h)[:, None] * psi)
        a_bc = psi.T @ ((w * l_a)[:, None] * chi)
        a_cb = chi.T @ ((w * m_h)[:, None] * psi)
        a_cc = chi.T @ ((w * m_a)[:, None] * chi)
        return np.block([[a_bb, a_bc], [a_cb, a_cc]])

    mass = np.asarray(model.mass_matrix, dtype=float)
    if mass.shape[0] != n_b + chi.shape[1]:
        raise CaseError(f"model has {mass.shape[0]} coordinates but {n_b + chi.shape[1]} shapes")
    return PKSystem(
        mass_matrix=_readonly(mass),
        damping_matrix=_readonly(model.damping_matrix),
        stiffness_matrix=_readonly(model.stiffness_matrix),
        aero_matrix=aero_matrix,
        reference_semichord_m=float(0.5 * geometry.mean_chord_m),
        labels=tuple(model.labels),
    )


def wing_pk(
    model,
    case,
    speeds_m_s: Sequence[float] | np.ndarray,
    *,
    n_gauss: int = 40,
    speed_tol_m_s: float = 0.1,
    max_step_m_s: float | None = None,
) -> PKResult:
    """Strip-theory p-k sweep of a wing; flutter refined by bisection to ``speed_tol_m_s``.

    :func:`wing_system` (the modal model's shapes with Theodorsen's strip loads at
    ``n_gauss`` stations) swept by :func:`pk_sweep`.

    Parameters
    ----------
    model : aeroservo.structure.ModalModel
        The wing's modal model (:func:`aeroservo.structure.build_modal_model`).
    case : aeroservo.config.WingCase
        Gives the strips' planform and the air density.
    speeds_m_s : array_like, shape (n_speeds,)
        Airspeeds, strictly increasing, >= 0 [m/s].
    n_gauss : int
        Gauss-Legendre stations over the semi-span.
    speed_tol_m_s : float
        Flutter-speed bracket [m/s].
    max_step_m_s : float, optional
        Root-tracking step [m/s].

    Returns
    -------
    PKResult
        The roots along the sweep; the flutter point bisected to ``speed_tol_m_s``.

    Examples
    --------
    >>> import numpy as np, aeroservo as asv
    >>> case = asv.load_case("luton1991")
    >>> pk = asv.wing_pk(asv.build_modal_model(case), case, np.arange(60.0, 91.0, 5.0))
    >>> round(pk.flutter_speed_m_s, 1), round(pk.flutter_frequency_rad_s, 1)
    (75.8, 19.3)
    """
    system = wing_system(model, case, n_gauss=n_gauss)
    return pk_sweep(system, speeds_m_s, max_step_m_s=max_step_m_s, speed_tol_m_s=speed_tol_m_s)
