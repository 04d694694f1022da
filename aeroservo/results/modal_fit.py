r"""Dominant mode of a response history by the matrix-pencil method (Hua & Sarkar 1990).

Used to read growth rate, frequency and damping off time-marched responses (flutter
boundaries, closed-loop verification) and to compare them with linear-model eigenvalues.

Model fitted in the window, with ``t`` measured from the window start:

.. math::

    x(t) \approx c + \sum_k \mathrm{Re}\left(a_k e^{s_k t}\right), \qquad
    s_k = \sigma_k + i \omega_k

The dominant mode is the oscillatory component (a conjugate pair, or the Nyquist-rate
alternation ``z < 0``) carrying the most energy ``sum_n x_k(t_n)^2``; if no oscillatory
component carries at least ``oscillatory_energy_frac`` of the energy, the dominant real
(non-oscillatory) one is reported with frequency 0.  Positive ``growth_rate_1_s`` means an
unstable (growing) mode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from aeroservo.errors import CaseError, SolverError
from aeroservo.lti.tracking import damping_ratio

__all__ = ["ModeFit", "dominant_mode", "FIT_METHODS"]

#: Supported identification methods.
FIT_METHODS = ("pencil",)
#: Pencil parameter cap: L = min(n/3, this) keeps the Hankel SVD fast for long records while
#: staying in the noise-robust range L ~ n/3..n/2 for records up to 1200 samples.
_MAX_PENCIL = 400
_MIN_SAMPLES = 12


@dataclass(frozen=True)
class ModeFit:
    """The dominant mode of a signal."""

    #: Real part ``sigma`` of the continuous pole; > 0 grows (unstable) [1/s].
    growth_rate_1_s: float
    #: Damped frequency ``|omega|`` >= 0; 0 for a non-oscillatory mode [rad/s].
    frequency_rad_s: float
    #: ``-sigma / |s|`` (positive for a decaying mode; +-1 for a real pole) [-].
    damping_ratio: float
    #: Amplitude of the mode at ``t_ref_s`` (units of the signal).
    amplitude: float
    #: Phase at ``t_ref_s``: the mode is ``amplitude e^{sigma t} cos(omega t + phase)``
    #: [rad].
    phase_rad: float
    #: RMS of the fit residual over the RMS of the mean-removed signal in the window [-].
    residual: float
    #: Number of pencil poles (signal-space dimension chosen from the singular values).
    model_order: int
    #: Start of the fit window, the time origin of ``amplitude`` and ``phase_rad`` [s].
    t_ref_s: float
    #: All fitted continuous poles ``s_k``, complex, shape (model_order,) [1/s].
    poles_1_s: np.ndarray
    #: Whether the nonlinear least-squares refinement was applied and accepted.
    refined: bool

    @property
    def frequency_hz(self) -> float:
        """Damped frequency [Hz]."""
        return self.frequency_rad_s / (2 * np.pi)

    @property
    def unstable(self) -> bool:
        """True when the mode grows."""
        return self.growth_rate_1_s > 0


def _select_window(time_s: np.ndarray, fit_window) -> np.ndarray:
    if fit_window is None:
        return np.ones(time_s.size, dtype=bool)
    if isinstance(fit_window, (int, float, np.floating, np.integer)) and not isinstance(
        fit_window, bool
    ):
        fraction = float(fit_window)
        if not 0.0 < fraction <= 1.0:
            raise CaseError(
                f"fit_window = {fit_window!r}; a fraction must be in (0, 1] (the last part "
                "of the record) or a (t0_s, t1_s) pair"
            )
        t_start = time_s[-1] - fraction * (time_s[-1] - time_s[0])
        return time_s >= t_start - 1e-12 * max(1.0, abs(t_start))
    try:
        t0, t1 = (float(v) for v in fit_window)
    except (TypeError, ValueError):
        raise CaseError(
            f"fit_window = {fit_window!r}; must be None, a fraction in (0, 1] or (t0_s, t1_s)"
        ) from None
    if not t0 < t1:
        raise CaseError(f"fit_window = {fit_window!r}; need t0_s < t1_s")
    return (time_s >= t0) & (time_s <= t1)


def _pencil_poles(x: np.ndarray, dt: float, sv_tol: float, model_order: int | None):
    n = x.size
    pencil = max(2, min(n // 3, _MAX_PENCIL))
    hankel = np.lib.stride_tricks.sliding_window_view(x, pencil + 1)  # (n - L, L + 1)
    _, singular, vh = np.linalg.svd(hankel, full_matrices=False)
    if model_order is None:
        order = int(np.count_nonzero(singular > sv_tol * singular[0]))
    else:
        order = int(model_order)
    order = max(1, min(order, pencil - 1))
    v = vh[:order].T  # (L + 1, M): signal subspace
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    # keep one of each conjugate pair (Im z >= 0); the real signal fixes the partner
    z = z[z.imag >= -1e-12 * np.abs(z)]
    s = np.log(z.astype(complex)) / dt
    return s, z, order


def _basis(t: np.ndarray, poles: Sequence[complex], z_negative: Sequence[bool]) -> list:
    """Real basis columns per component (two for oscillatory poles, one for real poles)."""
    columns = []
    for s, negative in zip(poles, z_negative, strict=True):
        envelope = np.exp(s.real * t)
        if s.imag > 0 and not negative:
            columns.append([envelope * np.cos(s.imag * t), envelope * np.sin(s.imag * t)])
        elif negative:  # z < 0: alternation at the Nyquist rate, cos(pi n) = (-1)^n
            columns.append([envelope * np.cos(s.imag * t)])
        else:
            columns.append([envelope])
    return columns


def _solve(t, x, poles, z_negative):
    blocks = _basis(t, poles, z_negative)
    design = np.column_stack([np.ones_like(t)] + [col for block in blocks for col in block])
    coefficients, *_ = np.linalg.lstsq(design, x, rcond=None)
    fit = design @ coefficients
    # split coefficients back per component
    split, k = [], 1
    for block in blocks:
        split.append(coefficients[k : k + len(block)])
        k += len(block)
    return coefficients[0], split, blocks, fit


def dominant_mode(
    time_s: np.ndarray,
    signal: np.ndarray,
    fit_window: tuple[float, float] | float | None = None,
    method: str = "pencil",
    *,
    refine: bool = True,
    sv_tol: float = 1e-2,
    model_order: int | None = None,
    oscillatory_energy_frac: float = 0.05,
    neutral_tol: float = 0.05,
) -> ModeFit:
    """Growth rate, frequency and damping of the dominant mode of a sampled signal.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Uniformly spaced sample times [s].
    signal : array_like, shape (n,)
        Samples (any unit; ``amplitude`` comes back in the same unit).
    fit_window : (t0_s, t1_s) or float or None
        Samples with ``t0_s <= t <= t1_s``; or a fraction in (0, 1] meaning the last part of
        the record (e.g. 0.5: the second half, past the start-up transient); None: all.
    method : {"pencil"}
        Identification method (the matrix pencil of Hua & Sarkar).
    refine : bool
        Refine the dominant pole by nonlinear least squares on a damped-sinusoid model
        (variable projection; other components' poles held, all amplitudes re-solved).
    sv_tol : float
        Model order = number of Hankel singular values above ``sv_tol`` times the largest;
        the noise floor sits at about ``noise_rms / signal_rms * 2/sqrt(L)``.
    model_order : int, optional
        Fix the number of poles instead.
    oscillatory_energy_frac : float
        Least share of the fitted energy an oscillatory component needs to be preferred to
        a larger non-oscillatory one.
    neutral_tol : float
        A real pole with ``|s| * T_window < neutral_tol`` (the signal changes by less than
        this fraction over the window) is the offset left after removing the mean, not a mode.

    Returns
    -------
    ModeFit

    Raises
    ------
    CaseError
        For bad arguments (shapes, non-uniform time, too short a window, unknown method).
    SolverError
        If the signal is constant in the window.

    References
    ----------
    Y. Hua and T. K. Sarkar, "Matrix pencil method for estimating parameters of
    exponentially damped/undamped sinusoids in noise", IEEE Trans. ASSP 38 (1990) 814-824.
    """
    if method not in FIT_METHODS:
        raise CaseError(f"method = {method!r}; choose from {list(FIT_METHODS)}")
    time_s = np.asarray(time_s, dtype=float)
    signal = np.asarray(signal, dtype=float)
    if time_s.ndim != 1 or signal.shape != time_s.shape:
        raise CaseError(
            f"time_s {time_s.shape} and signal {signal.shape} must be 1-D of the same length"
        )
    if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(signal))):
        raise CaseError("time_s or signal contains NaN or inf; fit a finite record")
    if time_s.size < _MIN_SAMPLES:
        raise CaseError(f"the record has {time_s.size} samples; need at least {_MIN_SAMPLES}")
    steps = np.diff(time_s)
    dt = float(np.mean(steps))
    # uniform sampling is what the pencil's shift structure assumes; 1e-6 relative admits
    # times accumulated as t += dt in double precision over 1e6 steps
    if not dt > 0 or np.max(np.abs(steps - dt)) > 1e-6 * dt:
        raise CaseError("time_s must be strictly increasing with a uniform step (1e-6 rel.)")
    for name, value in (
        ("sv_tol", sv_tol),
        ("neutral_tol", neutral_tol),
        ("oscillatory_energy_frac", oscillatory_energy_frac),
    ):
        if not (np.isfinite(value) and 0 < value < 1):
            raise CaseError(f"{name} = {value!r}; must be in (0, 1)")
    if model_order is not None and (
        isinstance(model_order, bool)
        or not isinstance(model_order, (int, np.integer))
        or model_order < 1
    ):
        raise CaseError(f"model_order = {model_order!r}; must be an integer >= 1 or None")

    mask = _select_window(time_s, fit_window)
    if np.count_nonzero(mask) < _MIN_SAMPLES:
        raise CaseError(
            f"fit_window = {fit_window!r} keeps {np.count_nonzero(mask)} samples; "
            f"need at least {_MIN_SAMPLES}"
        )
    t_ref = float(time_s[mask][0])
    t = time_s[mask] - t_ref
    x = signal[mask]
    x0 = x - np.mean(x)
    scale = np.sqrt(np.mean(x0**2))
    if scale == 0.0 or scale <= 1e-14 * np.max(np.abs(x)):
        raise SolverError("the signal is constant in the fit window; there is no mode to fit")
    window_s = float(t[-1])

    poles, z, order = _pencil_poles(x0 / scale, dt, sv_tol, model_order)
    z_real = np.abs(z.imag) <= 1e-12 * np.abs(z)
    z_negative = [bool(real and zk.real < 0) for zk, real in zip(z, z_real, strict=True)]
    neutral = z_real & (z.real > 0) & (np.abs(poles.real) * window_s < neutral_tol)
    keep = ~neutral
    poles = poles[keep]
    z_negative = [neg for neg, k in zip(z_negative, keep, strict=True) if k]
    if poles.size == 0:
        raise SolverError(
            "no mode found in the fit window: the signal is an offset plus noise "
            f"(every pole changes it by less than neutral_tol = {neutral_tol} over the window)"
        )
    poles = poles.astype(complex)
    poles.imag[np.array(z_negative)] = np.pi / dt
    poles.imag[np.abs(poles.imag) < 1e-12 / dt] = 0.0

    _, split, blocks, _ = _solve(t, x, list(poles), z_negative)
    energies = np.array(
        [
            np.sum((np.column_stack(block) @ coeffs) ** 2)
            for block, coeffs in zip(blocks, split, strict=True)
        ]
    )
    oscillatory = np.array([s.imag > 0 for s in poles])
    total = np.sum(energies)
    strong_oscillatory = oscillatory & (energies >= oscillatory_energy_frac * total)
    candidates = np.flatnonzero(strong_oscillatory if np.any(strong_oscillatory) else ~oscillatory)
    if candidates.size == 0:
        candidates = np.arange(poles.size)
    k_dom = int(candidates[np.argmax(energies[candidates])])

    refined = False
    if refine:
        refined_pole = _refine(t, x, poles, z_negative, k_dom, window_s)
        if refined_pole is not None:
            poles = poles.copy()
            poles[k_dom] = refined_pole
            refined = True

    _, split, blocks, fit = _solve(t, x, list(poles), z_negative)
    s_dom = poles[k_dom]
    coeffs = split[k_dom]
    if len(coeffs) == 2:
        amplitude = float(np.hypot(coeffs[0], coeffs[1]))
        phase = float(np.arctan2(-coeffs[1], coeffs[0]))
    else:
        amplitude = float(abs(coeffs[0]))
        phase = 0.0 if coeffs[0] >= 0 else float(np.pi)
    residual = float(np.sqrt(np.mean((x - fit) ** 2)) / scale)
    damping = float(damping_ratio(s_dom))
    return ModeFit(
        growth_rate_1_s=float(s_dom.real),
        frequency_rad_s=float(s_dom.imag),
        damping_ratio=damping,
        amplitude=amplitude,
        phase_rad=phase,
        residual=residual,
        model_order=order,
        t_ref_s=t_ref,
        poles_1_s=poles,
        refined=refined,
    )


def _refine(t, x, poles, z_negative, k_dom, window_s):
    """Variable-projection least squares on the dominant pole; None if it does not help."""
    s0 = poles[k_dom]
    oscillating = s0.imag > 0 and not z_negative[k_dom]

    def residual(params):
        trial = poles.copy()
        trial[k_dom] = complex(params[0], params[1] if oscillating else 0.0)
        return x - _solve(t, x, list(trial), z_negative)[3]

    start = [s0.real, s0.imag] if oscillating else [s0.real]
    r0 = residual(start)
    # scale: one unit of growth rate or frequency changes the model by O(1) over 1/T
    result = least_squares(
        residual, start, x_scale=[1.0 / window_s] * len(start), method="lm", xtol=1e-12, ftol=1e-12
    )
    if not result.success or np.sum(result.fun**2) > np.sum(r0**2):
        return None
    if oscillating and result.x[1] <= 0:
        return None
    return complex(result.x[0], result.x[1] if oscillating else 0.0)
