r"""Damping identified from a march: the free fit that judges a run, and the seeded fit.

**The free fit** (:func:`free_fit`, then :func:`pair_modes`) is what the verification uses:
the march's free response identified by ERA with the order chosen from the Hankel singular
values, every pole refined at once from the ERA poles, the residual reported and held to
:data:`FIT_RESIDUAL_BOUND`, the reported damping held still when the order grows
(:data:`ORDER_SPREAD_BOUND`). Nothing of the linear model enters it; the prediction is met
only afterwards, to pair each identified mode with a predicted pole for the report. A fit
that misses a bound is *not identified*, and the run is not passed
(:mod:`aeroservo.verify.checks`). docs/verification.md gives the measured numbers.

**The seeded fit** (:func:`fit_predicted_modes`, below) uses the linear closed loop's modes
as the model. It is kept as a consistency tool, not for the verdict: it refines the target
pole only, holds the others at their linear values and returns the linear pole when its
optimiser does not improve, so it cannot disagree about a neighbour (a neighbour shifted
from 12 to 11 rad/s biases a true zeta 0.0250 to 0.0509, unflagged:
tests/verify/test_free_fit.py).

The seeded fit in detail:

A free fit (the matrix pencil of :func:`aeroservo.results.dominant_mode`) of a heavily damped
response is ill-conditioned: a 1.5 s record of a mode at 3 rad/s with zeta 0.34 holds less
than one cycle, and a pencil fit of the *linear* history scatters by ~0.02 about the
eigenvalue (docs/verification.md). The linear prediction already says which modes the
response holds; this fit uses that.

The linear closed loop ``x_{n+1} = A x_n``, ``y_n = c x_n`` from ``x_0`` responds as

.. math::

    y_n = \sum_k r_k \lambda_k^n, \qquad r_k = (c v_k)(w_k^H x_0),

with ``A v_k = \lambda_k v_k`` and ``w_k^H`` the rows of ``V^{-1}``. The modes carrying all
but ``1 - energy_keep`` of the predicted response energy form the model's basis (real
columns ``e^{\sigma t} \cos \omega t``, ``e^{\sigma t} \sin \omega t``, ``s = \ln\lambda / dt``;
one column for a real pole), every amplitude free (linear least squares), and the
aeroelastic poles among them refined by nonlinear least squares (variable projection)
starting from their linear values. For the linear response itself the model is exact up to
the omitted energy, so the fit returns the eigenvalues (``tests/verify/test_fit.py``); for
the march the refined poles are the nonlinear system's, compared pole by pole with the
linear ones they started from — no "nearest eigenvalue" matching.

The reported mode is the least-damped refined pole carrying at least ``min_energy_frac`` of
the fitted response energy (the mode that decides decay); if none does, the most energetic.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from aeroservo.errors import CaseError, SolverError
from aeroservo.lti.tracking import damping_ratio

__all__ = [
    "FIT_RESIDUAL_BOUND",
    "FreeFit",
    "ModalFit",
    "fit_predicted_modes",
    "free_fit",
    "modal_residues",
    "pair_modes",
]

#: Share of the predicted response energy the basis keeps (the rest is the fit's floor: an
#: omitted share e leaves a residual of relative amplitude ~sqrt(e)).
ENERGY_KEEP = 1.0 - 1e-9
#: Most poles (a conjugate pair counts once) in the basis.
MAX_POLES = 40
#: Least share of the predicted response energy (in the window) a pole needs to be the
#: reported mode.
MIN_ENERGY_FRAC = 0.05
#: Least predicted energy share of an aeroelastic pole to be refined (below it the response
#: does not determine the pole; it is held at its linear value).
REFINE_MIN_SHARE = 1e-4


@dataclasses.dataclass(frozen=True)
class ModalFit:
    """The fitted mode beside the linear pole it started from.

    Attributes
    ----------
    pole_1_s, linear_pole_1_s : complex
        Fitted and predicted continuous pole ``s = sigma + i omega`` [1/s] (upper half).
    damping_ratio, linear_damping_ratio : float
        ``-sigma / |s|`` [1].
    frequency_rad_s, linear_frequency_rad_s : float
        ``|omega|`` [rad/s].
    energy_share : float
        Share of the fitted response energy in the reported mode [1].
    poles_1_s, linear_poles_1_s : ndarray of complex, shape (n_refined,)
        All refined poles and their linear starting values [1/s].
    n_basis : int
        Poles in the model (refined and held).
    residual : float
        RMS of the fit residual / RMS of the signal in the window [1].
    """

    pole_1_s: complex
    linear_pole_1_s: complex
    energy_share: float
    poles_1_s: np.ndarray
    linear_poles_1_s: np.ndarray
    n_basis: int
    residual: float

    @property
    def damping_ratio(self) -> float:
        return _zeta(self.pole_1_s)

    @property
    def linear_damping_ratio(self) -> float:
        return _zeta(self.linear_pole_1_s)

    @property
    def frequency_rad_s(self) -> float:
        return float(abs(self.pole_1_s.imag))

    @property
    def linear_frequency_rad_s(self) -> float:
        return float(abs(self.linear_pole_1_s.imag))


def _zeta(s: complex) -> float:
    return float(damping_ratio(s))


def modal_residues(A, c, x0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of a free discrete response ``y_n = c A^n x0 = sum_k r_k z_k^n``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    c : ndarray, shape (n,)
        Output row.
    x0 : ndarray, shape (n,)

    Returns
    -------
    z : ndarray of complex, shape (n,)
        Eigenvalues of ``A``.
    residues : ndarray of complex, shape (n,)
        ``r_k``.
    vectors : ndarray of complex, shape (n, n)
        Right eigenvectors (columns).

    Examples
    --------
    ``y_n = 2 (0.9)^n + (0.5)^n``:

    >>> import numpy as np
    >>> z, r, _ = modal_residues(np.diag([0.9, 0.5]), np.ones(2), np.array([2.0, 1.0]))
    >>> z.real.tolist(), r.real.tolist()
    ([0.9, 0.5], [2.0, 1.0])
    """
    z, vectors = np.linalg.eig(np.asarray(A, dtype=float))
    return z, residues_of(z, vectors, c, x0), vectors


def residues_of(z, vectors, c, x0) -> np.ndarray:
    """``r_k = (c v_k)(V^{-1} x0)_k`` from a known eigen-decomposition."""
    coeff = np.linalg.solve(np.asarray(vectors), np.asarray(x0, dtype=complex))
    return (np.asarray(c, dtype=complex) @ vectors) * coeff


def _upper(z: np.ndarray) -> np.ndarray:
    return z.imag >= -1e-12 * np.maximum(np.abs(z), 1e-300)


def _columns(t: np.ndarray, s: complex, alternating: bool, dt_s: float) -> list[np.ndarray]:
    envelope = np.exp(s.real * t)
    if alternating:  # z < 0: (-1)^n
        return [envelope * np.cos(math.pi * np.round(t / dt_s))]
    if s.imag > 0:
        return [envelope * np.cos(s.imag * t), envelope * np.sin(s.imag * t)]
    return [envelope]


def _design(t, poles, alternating, dt_s, remainder):
    blocks = [_columns(t, s, a, dt_s) for s, a in zip(poles, alternating, strict=True)]
    extra = [] if remainder is None else [remainder]
    matrix = np.column_stack([np.ones_like(t)] + extra + [col for b in blocks for col in b])
    sizes = [len(b) for b in blocks]
    return matrix, sizes


def _solve(t, y, poles, alternating, dt_s, remainder=None):
    matrix, sizes = _design(t, poles, alternating, dt_s, remainder)
    norms = np.linalg.norm(matrix, axis=0)
    norms[norms == 0] = 1.0
    coef, *_ = np.linalg.lstsq(matrix / norms, y, rcond=1e-13)
    coef = coef / norms
    return matrix, sizes, coef


def _predicted_energies(z, residues, steps: np.ndarray) -> np.ndarray:
    """Energy of each pole's term of the predicted response over the sample indices
    ``steps`` (a conjugate pair's two terms together on the upper member; 0 on the lower)."""
    up = _upper(z)
    pair = np.abs(z.imag) > 1e-12 * np.abs(z)
    factor = np.where(pair, 2.0, 1.0)
    energy = np.zeros(z.size)
    for k in np.flatnonzero(up):
        energy[k] = np.sum(np.abs(factor[k] * residues[k] * z[k] ** steps) ** 2)
    return energy


def _select(energy, energy_keep, max_poles, must):
    """Indices of the poles carrying the predicted response's energy (plus ``must``)."""
    total = float(np.sum(energy))
    if total == 0:
        raise SolverError("the predicted response is zero: no mode to fit")
    order = np.argsort(-energy, kind="stable")
    order = order[energy[order] > 0]
    cumulative = np.cumsum(energy[order]) / total
    n_keep = int(np.searchsorted(cumulative, energy_keep) + 1)
    keep = [int(k) for k in order[: min(n_keep, max_poles)]]
    keep += [int(k) for k in must if int(k) not in keep]
    return np.array(keep, dtype=int)


def fit_predicted_modes(
    time_s,
    signal,
    z,
    residues,
    dt_s: float,
    *,
    refine,
    fit_window: float = 1.0,
    energy_keep: float = ENERGY_KEEP,
    max_poles: int = MAX_POLES,
    min_energy_frac: float = MIN_ENERGY_FRAC,
    refine_min_share: float = REFINE_MIN_SHARE,
    refine_all: bool = False,
    select: str = "least-damped",
) -> ModalFit:
    """Fit a sampled response with the predicted modes, refining the ``refine`` poles.

    Parameters
    ----------
    time_s : array_like, shape (n_steps,)
        Sample times, spaced ``dt_s`` [s]; ``t = 0`` is the state the residues start from.
    signal : array_like, shape (n_steps,)
        The response (deviation from the equilibrium; any unit).
    z : array_like of complex, shape (n,)
        Discrete eigenvalues of the linear loop [1].
    residues : array_like of complex, shape (n,)
        Its predicted modal residues in this signal (:func:`modal_residues`).
    dt_s : float
        Sample time of ``z`` [s].
    refine : array_like of int
        Indices into ``z`` of the poles to refine (the aeroelastic ones, upper half-plane).
    fit_window : float
        Fraction of the record, its end, that is fitted (1: all of it).
    energy_keep, max_poles, min_energy_frac : float, int, float
        Basis selection and the reported mode's least energy share (module constants).
    refine_min_share : float
        Least predicted energy share of a ``refine`` pole to be a candidate.
    refine_all : bool
        Refine every candidate, not only the reported one.
    select : {"least-damped", "dominant"}
        The reported mode: the least-damped candidate carrying ``min_energy_frac`` of the
        predicted energy, or the candidate carrying the most.

    Returns
    -------
    ModalFit

    Raises
    ------
    CaseError
        Bad shapes or window; SolverError for a zero signal or prediction.

    Examples
    --------
    A damped oscillation predicted at ``s = -0.5 + 6i`` (zeta 0.0830) and "measured" at
    ``s = -0.6 + 6.1i`` (zeta 0.0979): the fit refines the predicted pole to the measured one.

    >>> import numpy as np
    >>> dt = 0.01
    >>> zd = np.exp(complex(-0.5, 6.0) * dt)
    >>> A = np.array([[zd.real, -zd.imag], [zd.imag, zd.real]])
    >>> z, r, _ = modal_residues(A, np.array([1.0, 0.0]), np.array([1.0, 0.0]))
    >>> t = dt * np.arange(300)
    >>> y = np.exp(-0.6 * t) * np.cos(6.1 * t)
    >>> fit = fit_predicted_modes(t, y, z, r, dt, refine=np.flatnonzero(z.imag > 0))
    >>> round(fit.damping_ratio, 4), round(fit.linear_damping_ratio, 4)
    (0.0979, 0.083)
    >>> round(fit.frequency_rad_s, 3)
    6.1
    """
    from scipy.optimize import least_squares

    t_all = np.asarray(time_s, dtype=float)
    y_all = np.asarray(signal, dtype=float)
    z = np.asarray(z, dtype=complex)
    residues = np.asarray(residues, dtype=complex)
    if t_all.ndim != 1 or y_all.shape != t_all.shape or t_all.size < 8:
        raise CaseError(f"time_s {t_all.shape} and signal {y_all.shape}: need 1-D, >= 8 samples")
    if z.shape != residues.shape:
        raise CaseError(f"z {z.shape} and residues {residues.shape} must match")
    if not (0 < fit_window <= 1):
        raise CaseError(f"fit_window = {fit_window!r}: must be in (0, 1]")
    if select not in ("least-damped", "dominant"):
        raise CaseError(f"select = {select!r}: choose 'least-damped' or 'dominant'")
    start = int(np.floor((1.0 - fit_window) * (t_all.size - 1)))
    t, y = t_all[start:] - t_all[0], y_all[start:]
    scale = float(np.sqrt(np.mean(y**2)))
    if scale == 0:
        raise SolverError("the signal is zero in the fit window: no mode to fit")
    energy = _predicted_energies(z, residues, np.arange(start, t_all.size))
    share = energy / max(float(np.sum(energy)), 1e-300)
    candidates = [int(k) for k in np.atleast_1d(refine) if share[int(k)] >= refine_min_share]
    if not candidates:
        raise SolverError(
            f"no aeroelastic pole carries {refine_min_share:g} of the predicted response"
        )
    strong = [k for k in candidates if share[k] >= min_energy_frac]
    if strong and select == "least-damped":  # the mode that decides decay
        target = min(strong, key=lambda k: _zeta(np.log(z[k]) / dt_s))
    else:  # "dominant": the largest share of the predicted response
        target = max(candidates, key=lambda k: share[k])
    # only the target is refined (the others held at their linear values, amplitudes free):
    # exact for a linear response, and a short record of a heavily damped mode then fixes
    # two parameters instead of a degenerate set of nearly collinear decays
    refine = candidates if refine_all else [target]
    keep = _select(energy, energy_keep, max_poles, refine)
    s_all = np.log(z[keep]) / dt_s
    alternating = [bool(abs(zk.imag) <= 1e-12 * abs(zk) and zk.real < 0) for zk in z[keep]]
    s_all = np.where(np.array(alternating), s_all.real + 0j, s_all)
    s_all.imag[np.abs(s_all.imag) < 1e-9 / dt_s] = 0.0
    pos = [list(keep).index(k) for k in refine]
    # the predicted response of the modes outside the basis, one column with a free
    # coefficient: with it the model holds the linear response exactly
    steps = np.arange(start, t_all.size)
    rest = np.real(z[None, :] ** steps[:, None] @ residues)  # 0**0 = 1: exact at n = 0
    for k in keep:
        factor = 2.0 if abs(z[k].imag) > 1e-12 * abs(z[k]) else 1.0
        rest -= np.real(factor * residues[k] * z[k] ** steps)
    rest = rest / scale if np.max(np.abs(rest)) > 1e-12 * scale else None
    oscillating = [s_all[p].imag > 0 and not alternating[p] for p in pos]

    def poles_of(params):
        poles = s_all.copy()
        i = 0
        for p, osc in zip(pos, oscillating, strict=True):
            poles[p] = complex(params[i], params[i + 1] if osc else 0.0)
            i += 2 if osc else 1
        return poles

    def residual(params):
        matrix, sizes, coef = _solve(t, y / scale, poles_of(params), alternating, dt_s, rest)
        return matrix @ coef - y / scale

    x0 = []
    for p, osc in zip(pos, oscillating, strict=True):
        x0 += [s_all[p].real, s_all[p].imag] if osc else [s_all[p].real]
    span = max(float(t[-1]), dt_s)
    result = least_squares(
        residual, x0, x_scale=[1.0 / span] * len(x0), method="lm", xtol=1e-12, ftol=1e-12
    )
    params = result.x if np.sum(result.fun**2) <= np.sum(residual(x0) ** 2) else np.array(x0)
    poles = poles_of(params)
    fitted = np.array([poles[p] for p in pos])
    linear = np.array([s_all[p] for p in pos])
    shares = share[np.array(refine)]
    best = refine.index(target)
    rms = float(np.sqrt(np.mean(residual(params) ** 2)))
    return ModalFit(
        pole_1_s=complex(fitted[best]),
        linear_pole_1_s=complex(linear[best]),
        energy_share=float(shares[best]),
        poles_1_s=fitted,
        linear_poles_1_s=linear,
        n_basis=int(keep.size),
        residual=rms,
    )


# --------------------------------------------------------------------------------------
# The free identification: every mode free, the linear prediction used only to pair
# --------------------------------------------------------------------------------------

#: Largest relative RMS residual of a free fit that counts as identified [1]. The coarse
#: wing's marches at a 0.2 deg kick are fitted to 1.4e-5..2.6e-5 (docs/verification.md);
#: white noise of relative RMS eps leaves a residual ~eps, so 1 % noise is the limit.
FIT_RESIDUAL_BOUND = 0.01
#: Largest model order (states; a pair counts two) the singular values may choose.
FREE_MAX_ORDER = 24
#: Share of ``sum sigma_i^2`` the discarded Hankel singular values may hold (a residual of
#: ~1e-4 of the RMS: well below :data:`FIT_RESIDUAL_BOUND`, so truncation never decides it).
ORDER_FLOOR = 1e-10
#: Largest change of the reported damping ratio when the order grows by 2 and 4 [1]: half
#: the 0.01 agreement required of it (:data:`aeroservo.verify.checks.DAMPING_TOLERANCE`).
ORDER_SPREAD_BOUND = 0.005
#: A singular value belongs to the signal when it exceeds this many times the median of the
#: lower half of the spectrum (white noise: the largest singular value of an n x n Gaussian
#: Hankel-like matrix is ~2 sigma sqrt(n), the lower half's median ~0.5 sigma sqrt(n)).
NOISE_FACTOR = 8.0
#: Most iterations of the refinement (each one numerical Jacobian; ERA's poles are close).
REFINE_MAX_NFEV = 30
#: Largest ``|s_identified - s_predicted| / |s_predicted|`` of a pair (beyond it the
#: identified mode has no predicted partner).
PAIR_MAX_DISTANCE = 0.3


@dataclasses.dataclass(frozen=True)
class FreeFit:
    """The modes identified from a free response with every pole free (:func:`free_fit`).

    Attributes
    ----------
    poles_1_s : ndarray of complex, shape (n_modes,)
        Identified continuous poles ``s`` [1/s], one per real pole and per conjugate pair
        (the member with ``Im s > 0``), sorted by modulus.
    energy_shares : ndarray, shape (n_modes,)
        Energy of each pole's fitted term over the signal's energy in the window [1] (terms
        that cancel each other can exceed 1).
    order : int
        Model order (states) chosen from the Hankel singular values.
    singular_values : ndarray
        Of the free response's Hankel matrix, decreasing (normalised to the largest).
    residual : float
        RMS of ``fit - signal`` over the RMS of the signal in the window [1].
    residual_bound : float
        The bound the residual is held to [1].
    reported : int
        Index of the reported mode: the least-damped oscillatory pole carrying at least
        ``min_energy_frac`` of the fitted energy, else the most energetic pole.
    refined : bool
        The variable-projection refinement (started from the ERA poles) lowered the residual
        and was kept.
    order_spread, order_spread_bound : float
        Largest change of the reported mode's damping ratio when the fit is repeated at
        order + 2 and + 4 (the nearest pole there), and its bound [1].
    """

    poles_1_s: np.ndarray
    energy_shares: np.ndarray
    order: int
    singular_values: np.ndarray
    residual: float
    residual_bound: float
    reported: int
    refined: bool
    order_spread: float = 0.0
    order_spread_bound: float = math.inf

    @property
    def identified(self) -> bool:
        """The fit meets its residual bound and the reported mode its order-spread bound."""
        return bool(
            self.residual <= self.residual_bound and self.order_spread <= self.order_spread_bound
        )

    @property
    def why_not(self) -> str:
        """Why the fit is not identified ("" when it is)."""
        if self.residual > self.residual_bound:
            return f"fit residual {self.residual:.2e} > {self.residual_bound:g}"
        if self.order_spread > self.order_spread_bound:
            return (
                f"the damping ratio moves by {self.order_spread:.4f} with the model order "
                f"(> {self.order_spread_bound:g})"
            )
        return ""

    @property
    def pole_1_s(self) -> complex:
        return complex(self.poles_1_s[self.reported])

    @property
    def damping_ratio(self) -> float:
        return _zeta(self.pole_1_s)

    @property
    def frequency_rad_s(self) -> float:
        return float(abs(self.pole_1_s.imag))


def _free_columns(t, poles, dt_s):
    blocks = [_columns(t, s, bool(s.imag == math.pi / dt_s), dt_s) for s in poles]
    return np.column_stack([c for b in blocks for c in b]), [len(b) for b in blocks]


def _free_solve(t, y, poles, dt_s):
    """Amplitudes by linear least squares for fixed poles: (residual vector, terms)."""
    matrix, sizes = _free_columns(t, poles, dt_s)
    norms = np.linalg.norm(matrix, axis=0)
    norms[norms == 0] = 1.0
    coef, *_ = np.linalg.lstsq(matrix / norms, y, rcond=1e-13)
    coef = coef / norms
    terms, i = [], 0
    for size in sizes:
        terms.append(matrix[:, i : i + size] @ coef[i : i + size])
        i += size
    return matrix @ coef - y, terms


def _upper_poles(z: np.ndarray, dt_s: float) -> np.ndarray:
    """One continuous pole per real eigenvalue and per pair (``z < 0``: at ``pi / dt``)."""
    z = z[np.abs(z) > 1e-300]
    s = np.log(z.astype(complex)) / dt_s
    real = np.abs(z.imag) <= 1e-10 * np.abs(z)
    s = np.where(real & (z.real > 0), s.real + 0j, s)
    s = np.where(real & (z.real < 0), complex(0, 1) * math.pi / dt_s + s.real, s)
    keep = real | (z.imag > 0)
    return s[keep]


def _pack(poles, dt_s):
    osc = [bool(0 < p.imag < math.pi / dt_s) for p in poles]
    x = []
    for p, o in zip(poles, osc, strict=True):
        x += [p.real, p.imag] if o else [p.real]
    return np.array(x), osc


def _unpack(x, poles, osc):
    out, i = poles.copy(), 0
    for k, o in enumerate(osc):
        out[k] = complex(x[i], x[i + 1] if o else poles[k].imag)
        i += 2 if o else 1
    return out


def free_order(singular_values, max_order: int) -> int:
    """Model order from a free response's Hankel singular values.

    The smallest ``n`` whose discarded singular values hold at most :data:`ORDER_FLOOR` of
    ``sum sigma_i^2`` (a deterministic response, modelled to ~1e-5 of its RMS); when that
    floor is not reached within ``max_order`` (noise spreads over every singular value),
    the singular values above :data:`NOISE_FACTOR` times the median of the spectrum's lower
    half (the noise floor), at most ``max_order``. Either way the noise is not modelled: a
    noisy record keeps a residual of the noise's size, which the residual bound sees.

    Examples
    --------
    Two strong pairs above a flat floor of noise:

    >>> free_order([1.0, 0.9, 0.5, 0.4, 1e-3, 9e-4, 8e-4, 7e-4, 6e-4], 8)
    4
    """
    sv = np.asarray(singular_values, dtype=float)
    discarded = 1.0 - np.cumsum(sv**2) / np.sum(sv**2)
    order = int(np.searchsorted(-discarded, -ORDER_FLOOR) + 1)
    if order <= max_order:
        return order
    floor = float(np.median(sv[sv.size // 2 :]))  # the noise's share of the spectrum
    above = int(np.count_nonzero(sv > NOISE_FACTOR * floor))
    return int(min(max(above, 1), max_order))


def free_fit(
    time_s,
    signal,
    dt_s: float,
    *,
    residual_bound: float = FIT_RESIDUAL_BOUND,
    max_order: int = FREE_MAX_ORDER,
    fit_window: float = 1.0,
    min_energy_frac: float = MIN_ENERGY_FRAC,
    refine: bool = True,
    order: int | None = None,
    spread_bound: float = ORDER_SPREAD_BOUND,
) -> FreeFit:
    r"""Identify the modes of a free response with every pole free (ERA, then refinement).

    The response in the window (its end ``fit_window`` of the record) is identified by the
    eigensystem realisation of its Hankel matrix
    (:func:`aeroservo.lti.identification.free_response_modes`), the order chosen from its
    singular values (:func:`free_order`). The amplitudes follow by linear least squares,
    and every pole is refined at once by variable projection from the ERA poles (kept only
    if it lowers the residual). The fit is repeated at order + 2 and + 4: the reported
    mode's damping ratio must not move by more than ``spread_bound`` (a heavily damped
    mode in a short record is otherwise traded against its neighbours at no cost in
    residual). Nothing of a linear model enters: :func:`pair_modes` meets the prediction
    afterwards.

    Parameters
    ----------
    time_s : array_like, shape (n_steps,)
        Sample times, spaced ``dt_s`` [s].
    signal : array_like, shape (n_steps,)
        The free response (deviation from the equilibrium; any unit).
    dt_s : float
        Sample time [s].
    residual_bound : float
        Largest relative RMS residual that counts as identified [1].
    max_order : int
        Largest model order (states).
    fit_window : float
        Fraction of the record, its end, that is fitted (1: all of it).
    min_energy_frac : float
        Least share of the fitted energy of the reported mode.
    refine : bool
        Refine the ERA poles by nonlinear least squares.
    order : int, optional
        Model order (states); by default chosen by :func:`free_order`.
    spread_bound : float
        Largest change of the reported damping ratio with the order [1].

    Returns
    -------
    FreeFit
        ``identified`` is False when the residual exceeds ``residual_bound`` or the reported
        damping ratio moves with the order by more than ``spread_bound``.

    Raises
    ------
    CaseError
        Bad shapes, window, bound or order; SolverError for a zero signal.

    Examples
    --------
    Two modes of a free response, ``s = -0.25 + 10i`` (zeta 0.0250) and
    ``s = -0.6 + 12i``, identified with no model given:

    >>> import numpy as np
    >>> dt = 0.005
    >>> t = dt * np.arange(400)
    >>> y = np.exp(-0.25 * t) * np.cos(10 * t) + 0.8 * np.exp(-0.6 * t) * np.sin(12 * t)
    >>> fit = free_fit(t, y, dt)
    >>> fit.identified, fit.order, round(fit.damping_ratio, 4), round(fit.frequency_rad_s, 3)
    (True, 4, 0.025, 10.0)
    """
    from aeroservo.lti.identification import free_response_modes

    t_all = np.asarray(time_s, dtype=float)
    y_all = np.asarray(signal, dtype=float)
    if t_all.ndim != 1 or y_all.shape != t_all.shape or t_all.size < 8:
        raise CaseError(f"time_s {t_all.shape} and signal {y_all.shape}: need 1-D, >= 8 samples")
    if not (0 < fit_window <= 1):
        raise CaseError(f"fit_window = {fit_window!r}: must be in (0, 1]")
    if not (0 < residual_bound < 1):
        raise CaseError(f"residual_bound = {residual_bound!r}: must be in (0, 1)")
    if not (isinstance(max_order, int) and max_order >= 1):
        raise CaseError(f"max_order = {max_order!r}: must be an integer >= 1")
    start = int(np.floor((1.0 - fit_window) * (t_all.size - 1)))
    t, y = t_all[start:] - t_all[start], y_all[start:]
    scale = float(np.sqrt(np.mean(y**2)))
    if scale == 0 or not np.all(np.isfinite(y)):
        raise SolverError("the signal is zero or not finite in the fit window: nothing to fit")
    y = y / scale
    sv = free_response_modes(y, dt_s, order=1).singular_values
    rank = int(np.count_nonzero(sv > 1e-13 * sv[0]))
    if order is None:
        order = free_order(sv, max(1, min(max_order, rank)))
    elif not (isinstance(order, int) and 1 <= order <= rank):
        raise CaseError(f"order = {order!r}: must be an integer in 1..{rank} (the Hankel rank)")
    poles, res, terms, refined = _identify(t, y, dt_s, order, refine)
    # energy of each term over the signal's (cancelling terms of an ill-conditioned pair
    # then show as shares above 1 instead of hiding the mode that carries the response)
    shares = np.array([float(np.sum(term**2)) for term in terms]) / float(np.sum(y**2))
    reported = _reported(poles, shares, min_energy_frac)
    # an order at the Hankel rank models the response exactly: no neighbour to ask
    neighbours = [n for n in (order + 2, order + 4) if n <= rank]
    spread = 0.0
    for n in neighbours:  # the reported mode must stay put when the order changes
        other, *_ = _identify(t, y, dt_s, n, refine)
        osc = other[other.imag > 0] if np.any(other.imag > 0) else other
        near = osc[np.argmin(np.abs(osc - poles[reported]))]
        spread = max(spread, abs(_zeta(near) - _zeta(poles[reported])))
    return FreeFit(
        poles_1_s=poles,
        energy_shares=shares,
        order=int(order),
        singular_values=sv / sv[0],
        residual=float(np.sqrt(np.mean(res**2))),
        residual_bound=float(residual_bound),
        reported=int(reported),
        refined=refined,
        order_spread=float(spread),
        order_spread_bound=float(spread_bound),
    )


def _reported(poles, shares, min_energy_frac) -> int:
    """The least-damped oscillatory pole carrying ``min_energy_frac``, else the largest."""
    strong = [k for k in range(poles.size) if shares[k] >= min_energy_frac and poles[k].imag > 0]
    if strong:
        return min(strong, key=lambda k: _zeta(poles[k]))
    return int(np.argmax(shares))


def _identify(t, y, dt_s, order, refine):
    """ERA poles of the given order, refined by variable projection: poles (sorted by
    modulus), residual vector, the terms, whether the refinement was kept."""
    from scipy.optimize import least_squares

    from aeroservo.lti.identification import free_response_modes

    era = free_response_modes(y, dt_s, order=int(order))
    poles = _upper_poles(era.eigenvalues, dt_s)
    res, _ = _free_solve(t, y, poles, dt_s)
    refined = False
    if refine and poles.size:
        x0, osc = _pack(poles, dt_s)
        span = max(float(t[-1]), dt_s)

        def fun(x):
            trial = _unpack(x, poles, osc)
            if np.any(trial.real * span > 300.0):  # growth beyond any record: no fit
                return np.full_like(y, 1e3)
            return _free_solve(t, y, trial, dt_s)[0]

        try:
            with np.errstate(all="ignore"):
                sol = least_squares(
                    fun,
                    x0,
                    x_scale=1.0 / span,
                    method="lm",
                    xtol=1e-10,
                    ftol=1e-12,
                    max_nfev=REFINE_MAX_NFEV,
                )
            if np.all(np.isfinite(sol.x)) and np.sum(sol.fun**2) < np.sum(res**2):
                poles, refined = _unpack(sol.x, poles, osc), True
        except (ValueError, np.linalg.LinAlgError):  # a degenerate start: keep the ERA poles
            pass
    poles = poles[np.argsort(np.abs(poles), kind="stable")]
    res, terms = _free_solve(t, y, poles, dt_s)
    return poles, res, terms, refined


def pair_modes(
    fit: FreeFit,
    predicted_1_s,
    *,
    min_energy_frac: float = MIN_ENERGY_FRAC,
    max_distance: float = PAIR_MAX_DISTANCE,
) -> list[dict]:
    """Pair the identified oscillatory modes with predicted poles, after the fit.

    Each identified oscillatory pole carrying at least ``min_energy_frac`` of the fitted
    energy is paired one to one with a predicted pole (the assignment minimising the sum of
    ``|s_id - s_pred| / |s_pred|``); a pair farther apart than ``max_distance`` is no pair
    (``linear_damping_ratio`` None: a mode the prediction does not have).

    Parameters
    ----------
    fit : FreeFit
    predicted_1_s : array_like of complex
        Predicted continuous poles [1/s] (upper half-plane; e.g. the loop's aeroelastic ones).
    min_energy_frac, max_distance : float

    Returns
    -------
    list of dict
        The reported mode first, then the others by energy; keys ``select`` ("reported" or
        "other"), ``nonlinear_damping_ratio``, ``frequency_rad_s``, ``energy_share``,
        ``linear_damping_ratio``, ``linear_frequency_rad_s``, ``pair_distance`` (the last
        three None when unpaired).

    Examples
    --------
    >>> import numpy as np
    >>> dt = 0.005
    >>> t = dt * np.arange(400)
    >>> fit = free_fit(t, np.exp(-0.25 * t) * np.cos(10 * t), dt)
    >>> (m,) = pair_modes(fit, [complex(-0.3, 10.1), complex(-2.0, 40.0)])
    >>> round(m["nonlinear_damping_ratio"], 4), round(m["linear_damping_ratio"], 4)
    (0.025, 0.0297)
    """
    from scipy.optimize import linear_sum_assignment

    pred = np.atleast_1d(np.asarray(predicted_1_s, dtype=complex))
    pred = np.where(pred.imag < 0, pred.conj(), pred)
    ids = [
        k
        for k in range(fit.poles_1_s.size)
        if fit.energy_shares[k] >= min_energy_frac and fit.poles_1_s[k].imag > 0
    ]
    if fit.reported not in ids:
        ids.insert(0, fit.reported)
    ids.sort(key=lambda k: (k != fit.reported, -fit.energy_shares[k]))
    partner: dict = {}
    if pred.size and ids:
        s_id = fit.poles_1_s[ids]
        cost = np.abs(s_id[:, None] - pred[None, :]) / np.maximum(np.abs(pred)[None, :], 1e-300)
        rows, cols = linear_sum_assignment(cost)
        partner = {int(r): int(c) for r, c in zip(rows, cols, strict=True)}
    out = []
    for i, k in enumerate(ids):
        s = complex(fit.poles_1_s[k])
        row = {
            "select": "reported" if k == fit.reported else "other",
            "nonlinear_damping_ratio": _zeta(s),
            "frequency_rad_s": float(abs(s.imag)),
            "energy_share": float(fit.energy_shares[k]),
            "linear_damping_ratio": None,
            "linear_frequency_rad_s": None,
            "pair_distance": None,
        }
        if i in partner:
            p = complex(pred[partner[i]])
            dist = float(abs(s - p) / max(abs(p), 1e-300))
            if dist <= max_distance:
                row.update(
                    linear_damping_ratio=_zeta(p),
                    linear_frequency_rad_s=float(abs(p.imag)),
                    pair_distance=dist,
                )
        out.append(row)
    return out
