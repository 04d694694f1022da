"""Closed-form free-vibration modes of a uniform cantilever (thesis Appendix, errata applied).

Shapes are functions of the span fraction ``xi = y / L`` and dimensionless, normalised so
that ``int_0^1 psi(xi)^2 dxi = 1`` (the thesis normalises over x in [0, L], which only moves a
factor ``1/sqrt(L)`` into the shape; ours keeps the generalised coordinates physical: bending
coordinates in metres, torsion coordinates in radians).

Bending (thesis A.36 with the corrected A.37)::

    psi_n(xi) = cosh(a xi) - cos(a xi) - K_n (sinh(a xi) - sin(a xi)),
    K_n = (cosh a + cos a) / (sinh a + sin a),   cosh a cos a + 1 = 0   (A.33)

For large ``a`` both ``cosh(a xi) - K_n sinh(a xi)`` and ``cosh a - cos a`` lose every digit to
cancellation (mode 4 at the tip already loses about five), so the shape is evaluated in the
equivalent form, free of large terms::

    psi_n(xi) = P e^{a (xi - 1)} + R e^{-a xi} - cos(a xi) + K_n sin(a xi),
    D = 1 - e^{-2a} + 2 e^{-a} sin a,
    P = (sin a - cos a - e^{-a}) / D   (= e^{a} (1 - K_n) / 2),
    R = (1 + K_n) / 2,   K_n = (1 + e^{-2a} + 2 e^{-a} cos a) / D.

Torsion (thesis A.20/A.21): ``chi_n(xi) = sqrt(2) sin(g_n xi)`` with ``g_n = (2n - 1) pi / 2``.

Frequencies: ``omega_bn = a_n^2 sqrt(EI / (m L^4))`` (A.35) and
``omega_tn = g_n / L sqrt(GJ / I_alpha)`` (A.21).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from aeroservo.config.checks import integer_in_range

__all__ = [
    "bending_roots",
    "torsion_wavenumbers",
    "bending_shape_xi",
    "torsion_shape_xi",
    "uniform_bending_frequencies_rad_s",
    "uniform_torsion_frequencies_rad_s",
    "gauss_legendre_span",
]

#: Most analytic modes of one family a call may ask for.
_MAX_MODES = 60


@lru_cache(maxsize=8)
def _bending_roots_cached(n_modes: int) -> tuple[float, ...]:
    # cosh a cos a + 1 = 0  <=>  cos a + 1/cosh a = 0; the n-th root lies in [(n-1) pi, n pi]
    # where the left side changes sign (cos = +-1 there and 1/cosh < 1).
    def f(a: float) -> float:
        return math.cos(a) + 1.0 / math.cosh(a) if a < 700.0 else math.cos(a)

    return tuple(
        brentq(
            f, (n - 1) * math.pi, n * math.pi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200
        )
        for n in range(1, n_modes + 1)
    )


def bending_roots(n_modes: int) -> np.ndarray:
    """Roots ``a_n`` of ``cosh a cos a + 1 = 0`` (thesis A.33), shape (n_modes,) [-]."""
    return np.array(_bending_roots_cached(integer_in_range(n_modes, "n_modes", 1, _MAX_MODES)))


def torsion_wavenumbers(n_modes: int) -> np.ndarray:
    """``g_n = (2n - 1) pi / 2`` of the clamped-free torsion modes (A.15), shape (n_modes,) [-]."""
    n = np.arange(1, integer_in_range(n_modes, "n_modes", 1, _MAX_MODES) + 1)
    return (2 * n - 1) * np.pi / 2.0


def bending_shape_xi(xi: np.ndarray, roots: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Cantilever bending shapes or their xi-derivatives, evaluated stably.

    Parameters
    ----------
    xi : array_like, shape (n_xi,)
        Span fractions ``y / L`` [-].
    roots : array_like, shape (n_modes,)
        Roots ``a_n`` from :func:`bending_roots` [-].
    derivative : int
        Order of the derivative with respect to ``xi``, 0 to 4.

    Returns
    -------
    ndarray, shape (n_xi, n_modes)
        ``d^k psi_n / d xi^k`` [-].
    """
    k, xi, a = _grid(xi, roots, derivative)
    em = np.exp(-a)
    denom = 1.0 - em * em + 2.0 * em * np.sin(a)
    gain = (1.0 + em * em + 2.0 * em * np.cos(a)) / denom  # K_n, corrected A.37
    grow = (np.sin(a) - np.cos(a) - em) / denom  # e^a (1 - K_n) / 2
    decay = 0.5 * (1.0 + gain)
    phase = a * xi + k * np.pi / 2.0  # d^k/dt^k cos t = cos(t + k pi/2), same for sin
    return a**k * (
        grow * np.exp(a * (xi - 1.0))
        + decay * (-1.0) ** k * np.exp(-a * xi)
        - np.cos(phase)
        + gain * np.sin(phase)
    )


def torsion_shape_xi(xi: np.ndarray, wavenumbers: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Clamped-free torsion shapes ``sqrt(2) sin(g_n xi)`` or their xi-derivatives.

    Parameters
    ----------
    xi, derivative
        As in :func:`bending_shape_xi`.
    wavenumbers : array_like, shape (n_modes,)
        ``g_n`` from :func:`torsion_wavenumbers` [-].

    Returns
    -------
    ndarray, shape (n_xi, n_modes)
        ``d^k chi_n / d xi^k`` [-].
    """
    k, xi, g = _grid(xi, wavenumbers, derivative)
    return math.sqrt(2.0) * g**k * np.sin(g * xi + k * np.pi / 2.0)


def _grid(xi, per_mode, derivative: int) -> tuple[int, np.ndarray, np.ndarray]:
    """The checked derivative order, ``xi`` as a column and the per-mode values as a row."""
    k = integer_in_range(derivative, "derivative", 0, 4)
    column = np.atleast_1d(np.asarray(xi, dtype=float))[:, None]
    return k, column, np.asarray(per_mode, dtype=float)[None, :]


def uniform_bending_frequencies_rad_s(
    n_modes: int, bending_stiffness_N_m2: float, mass_per_length_kg_m: float, semispan_m: float
) -> np.ndarray:
    """Bending frequencies of a uniform cantilever (thesis A.35), shape (n_modes,) [rad/s]."""
    return bending_roots(n_modes) ** 2 * math.sqrt(
        bending_stiffness_N_m2 / (mass_per_length_kg_m * semispan_m**4)
    )


def uniform_torsion_frequencies_rad_s(
    n_modes: int, torsion_stiffness_N_m2: float, inertia_per_length_kg_m: float, semispan_m: float
) -> np.ndarray:
    """Torsion frequencies of a uniform cantilever (thesis A.21), shape (n_modes,) [rad/s]."""
    return (
        torsion_wavenumbers(n_modes)
        / semispan_m
        * math.sqrt(torsion_stiffness_N_m2 / inertia_per_length_kg_m)
    )


def gauss_legendre_span(
    breakpoints: np.ndarray, semispan_m: float, n_sub: int, n_gauss: int
) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss-Legendre rule on [0, L], exact across property breakpoints.

    The span is split at ``breakpoints`` (where tabulated properties have kinks) and each piece
    further into sub-intervals no longer than ``1 / n_sub`` of the span.

    Parameters
    ----------
    breakpoints : array_like, shape (n_break,)
        Sorted span fractions including 0 and 1 [-].
    semispan_m : float
        Semi-span L [m].
    n_sub : int
        Minimum number of sub-intervals over the span.
    n_gauss : int
        Gauss points per sub-intervals.

    Returns
    -------
    y_m : ndarray, shape (n_nodes,)
        Quadrature nodes [m].
    weight_m : ndarray, shape (n_nodes,)
        Quadrature weights [m].
    """
    edges = [0.0]
    points = np.asarray(breakpoints, dtype=float)
    for lo, hi in zip(points[:-1], points[1:], strict=True):
        pieces = max(1, math.ceil((hi - lo) * n_sub - 1e-9))
        edges.extend(np.linspace(lo, hi, pieces + 1)[1:])
    edges_arr = np.asarray(edges) * semispan_m
    t, w = np.polynomial.legendre.leggauss(n_gauss)
    lo, hi = edges_arr[:-1, None], edges_arr[1:, None]
    y = 0.5 * (lo + hi) + 0.5 * (hi - lo) * t[None, :]
    weight = 0.5 * (hi - lo) * w[None, :]
    return y.ravel(), weight.ravel()
