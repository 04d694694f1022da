r"""The multiloop disk margin: every channel of a loop perturbed at once, independently.

A loop broken at ``p`` points at once (the sensors: ``L_o = -G K``, p x p, the
negative-feedback convention ``I + L_o``) keeps its nominally stable closed loop stable for
every diagonal complex perturbation of the balanced (skew 0) disk form

.. math::  L_o \to L_o (I + \Delta/2)(I - \Delta/2)^{-1},
           \quad \Delta = \mathrm{diag}(\delta_1, \ldots, \delta_p),\ |\delta_i| < \alpha,

exactly while ``alpha < alpha_max = 1 / max_omega mu_Delta(M(omega))`` with
``M = S_o - I/2 = (S_o - T_o)/2``, ``S_o = (I + L_o)^{-1}``, ``T_o = I - S_o`` (Blight,
Dailey and Gangsaas, 1994; Seiler, Packard and Gahinet, "An introduction to disk margins",
IEEE Control Systems 40(5), 2020, eq. 13: the loop's ``det(I + L_o (I + Delta/2)(I -
Delta/2)^{-1}) = det(I - Delta/2)^{-1} det(I + L_o) det(I - M Delta)`` vanishes exactly when
``det(I - M Delta)`` does). For ``p = 1`` it is the SISO disk margin ``1 / |S - 1/2|``.

``mu_Delta`` (complex scalar blocks) is bounded above by the D-scaled singular value
``inf_D sigma_max(D M D^-1)`` over positive diagonal ``D`` -- equal to ``mu`` for ``p <= 3``
(Doyle, 1982; Packard and Doyle, "The complex structured singular value", Automatica 29,
1993, section 9) -- and below by ``max_Q rho(Q M)`` over diagonal unitary ``Q`` (equal to
``mu``; a maximisation that may stop at a local maximum). Any ``D`` gives a valid upper
bound, so the margin ``1 / mu_upper`` is guaranteed (conservative) whatever the optimiser
did; the lower bound is a perturbation of size ``1 / mu_lower`` that does destabilise the
loop, so the true margin lies between the two, and their gap says how exact the number is.

A loop with one input broken at its ``p`` outputs (the certificate's single actuator:
``L_o = -G K`` is rank one) has ``mu`` in closed form at every frequency, for any ``p``
(:func:`rank_one_mu`: a quadratic in ``alpha^2``); that exact ``mu`` is swept over frequency
(vectorised) and the D-scaled bound and the lower bound are evaluated at its worst frequency
(for ``p <= 3`` all three agree to rounding; ``p >= 2`` has ``mu >= 1/2``, the eigenvalue
``1/2`` of ``M`` on the outputs the loop does not see, so such a margin never exceeds 2).

The scaling: ``p = 2`` in closed form (``det(D M D^-1) = det M`` and ``||D M D^-1||_F^2 =
|m11|^2 + |m22|^2 + d^2 |m12|^2 + |m21|^2 / d^2``; ``sigma_max^2 = (F^2 + sqrt(F^4 - 4 |det
M|^2)) / 2`` increases with ``F^2``, so ``d^2 = |m21| / |m12|``); ``p >= 3`` by BFGS on ``log d``
(``log sigma_max(e^X M e^-X)`` is convex in the diagonal ``X``: Sezginer and Overton, 1990;
its gradient where ``sigma_max`` is simple is ``|u_i|^2 - |v_i|^2``, the singular vectors'
moduli), started from the Osborne (Frobenius-balancing) scaling and restarted until it no
longer improves (BFGS copes with the kink where the largest singular value is double: Lewis
and Overton, 2013). Over frequency (a loop that is not rank one): the bound at every grid
point (for ``p >= 3`` the Osborne bound screens the points; a point is optimised only while
its screening bound exceeds the best optimised value, so the grid's maximum is that of the
optimised bound), then a bounded Brent search between the neighbours of each of the three
largest grid maxima, like the SISO disk margin of :mod:`aeroservo.design.certificate`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.optimize

__all__ = [
    "MultiloopDiskMargin",
    "balanced_sensitivity",
    "disk_numbers",
    "input_disk_margin",
    "multiloop_disk_margin",
    "mu_lower_bound",
    "mu_upper_bound",
    "rank_one_mu",
]

#: Frequency tolerance of the search at a maximum of ``mu``, relative to ``|omega| + 1e-2
#: rad/s`` (``sqrt(eps)``, as the SISO disk margin's search).
_XTOL = 1.4901161193847656e-08
_XTOL_FLOOR_RAD_S = 1e-2


def disk_numbers(alpha: float) -> tuple[float, float]:
    """Gain and phase margins [dB, deg] of a balanced disk of size ``alpha``.

    The disk ``[g_min, g_max] = [(1 - alpha/2)/(1 + alpha/2), (1 + alpha/2)/(1 - alpha/2)]``:
    ``20 log10 g_max`` (inf for ``alpha >= 2``) and ``arccos(2 / (g_min + g_max))`` (90 deg
    for ``alpha >= 2``).

    Examples
    --------
    >>> from aeroservo.lti.multiloop import disk_numbers
    >>> gm, pm = disk_numbers(2.0 / 3.0)   # g_max = 2: 6.02 dB, 36.9 deg
    >>> round(gm, 3), round(pm, 2)
    (6.021, 36.87)
    """
    if alpha >= 2.0:
        return math.inf, 90.0
    g_min, g_max = (1 - alpha / 2) / (1 + alpha / 2), (1 + alpha / 2) / (1 - alpha / 2)
    return 20 * math.log10(g_max), math.degrees(math.acos(min(1.0, 2.0 / (g_min + g_max))))


def balanced_sensitivity(L_o) -> np.ndarray:
    """``M = (I + L_o)^-1 - I/2 = (S_o - T_o)/2`` at each frequency.

    Parameters
    ----------
    L_o : array_like, shape (n, p, p) or (p, p), complex
        The loop broken at ``p`` points (negative-feedback convention ``I + L_o``).

    Returns
    -------
    ndarray, shape like ``L_o``

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.lti.multiloop import balanced_sensitivity
    >>> balanced_sensitivity(np.array([[1.0]]))   # S = 1/2: M = 0
    array([[0.+0.j]])
    """
    L = np.asarray(L_o, dtype=complex)
    eye = np.eye(L.shape[-1])
    return np.linalg.solve(eye + L, np.broadcast_to(eye, L.shape)) - 0.5 * eye


def _sigma(N) -> np.ndarray:
    return np.linalg.svd(N, compute_uv=False)[..., 0]


def _two_by_two(M) -> tuple[np.ndarray, np.ndarray]:
    """The optimal D-scaled bound of 2x2 matrices (closed form) and ``d = D_22 / D_11``."""
    a = np.abs(M)
    f2 = a[..., 0, 0] ** 2 + a[..., 1, 1] ** 2 + 2 * a[..., 0, 1] * a[..., 1, 0]
    det = np.abs(M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0])
    mu = np.sqrt(0.5 * (f2 + np.sqrt(np.maximum(f2 * f2 - 4 * det * det, 0.0))))
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.sqrt(a[..., 0, 1] / a[..., 1, 0])
    return mu, np.clip(np.nan_to_num(d, nan=1.0, posinf=1e150), 1e-150, 1e150)


def _osborne(M, sweeps: int = 20) -> np.ndarray:
    """``log d`` (n, p) balancing the off-diagonal row and column norms of each ``M``
    (Osborne's iteration: the Frobenius-optimal diagonal scaling)."""
    a2 = np.abs(M) ** 2
    p = M.shape[-1]
    idx = np.arange(p)
    a2[..., idx, idx] = 0.0
    x = np.zeros(M.shape[:-1])
    tiny = 1e-300
    for _ in range(sweeps):
        for i in range(p):
            w = np.exp(2 * (x - x[..., i : i + 1]))  # e^{2 (x_j - x_i)}
            row = np.sum(a2[..., i, :] / w, axis=-1)  # sum_j |m_ij|^2 e^{2(x_i - x_j)}
            col = np.sum(a2[..., :, i] * w, axis=-1)  # sum_j |m_ji|^2 e^{2(x_j - x_i)}
            ok = (row > tiny) & (col > tiny)
            ratio = np.where(ok, col, 1.0) / np.where(ok, row, 1.0)
            x[..., i] += 0.25 * np.log(ratio)
    return x - x[..., :1]


def _scaled(M, x) -> np.ndarray:
    return np.exp(x)[..., :, None] * M * np.exp(-x)[..., None, :]


def _screen(M) -> np.ndarray:
    """A guaranteed upper bound of ``mu`` at each frequency, cheap (vectorised): the exact
    D-scaled bound for ``p <= 2``, the Osborne-scaled singular value otherwise."""
    p = M.shape[-1]
    if p == 1:
        return np.abs(M[..., 0, 0])
    if p == 2:
        return _two_by_two(M)[0]
    return np.minimum(_sigma(M), _sigma(_scaled(M, _osborne(M))))


def mu_upper_bound(M) -> tuple[float, np.ndarray]:
    """The D-scaled upper bound of the structured singular value, diagonal complex ``Delta``.

    ``inf_D sigma_max(D M D^-1)`` over positive diagonal ``D`` (see the module notes):
    closed form for ``p = 2``, BFGS on ``log d`` from the Osborne scaling (restarted until
    it does not improve) for ``p >= 3``. Every ``D`` gives a valid bound, so the value
    returned is never below ``mu``; it equals ``mu`` for ``p <= 3`` up to the optimiser's
    tolerance (the lower bound of :func:`mu_lower_bound` agrees to 1e-8 relative or better
    on the tests' random 3 x 3 matrices).

    Parameters
    ----------
    M : array_like, shape (p, p), complex

    Returns
    -------
    mu_upper : float
    scaling : ndarray, shape (p,)
        The diagonal of ``D`` (``D_11 = 1``).

    Examples
    --------
    A rank-one ``M = u v^H`` has ``mu = sum_i |u_i v_i|`` (here 3 + 4 + 9 = 16), below its
    singular value ``|u| |v| = 17.5``:

    >>> import numpy as np
    >>> from aeroservo.lti.multiloop import mu_upper_bound
    >>> u, v = np.array([1.0, 2.0, 3.0]), np.array([3.0, 2.0, 3.0])
    >>> mu, d = mu_upper_bound(np.outer(u, v))
    >>> round(mu, 9), round(float(np.linalg.norm(u) * np.linalg.norm(v)), 1)
    (16.0, 17.5)
    """
    M = np.asarray(M, dtype=complex)
    p = M.shape[0]
    if p == 1:
        return float(abs(M[0, 0])), np.ones(1)
    if p == 2:
        mu, d = _two_by_two(M)
        return float(mu), np.array([1.0, float(d)])
    x0 = _osborne(M[None])[0]

    def f(y):
        U, sv, Vh = np.linalg.svd(_scaled(M, np.concatenate([[0.0], y])))
        grad = np.abs(U[:, 0]) ** 2 - np.abs(Vh[0]) ** 2  # d log sigma / d x_i
        return math.log(max(float(sv[0]), 1e-300)), grad[1:]

    best_y, best_f = x0[1:], f(x0[1:])[0]
    for _ in range(5):
        res = scipy.optimize.minimize(
            f, best_y, jac=True, method="BFGS", options={"gtol": 1e-12, "maxiter": 400}
        )
        improved = best_f - res.fun > 1e-13
        if res.fun < best_f:
            best_y, best_f = res.x, float(res.fun)
        if not improved:
            break
    return math.exp(best_f), np.exp(np.concatenate([[0.0], best_y]))


def mu_lower_bound(M, *, grid: int = 16) -> tuple[float, np.ndarray]:
    """A lower bound of ``mu`` (diagonal complex ``Delta``): ``max_Q rho(Q M)``.

    Over diagonal unitary ``Q = diag(e^{j theta})`` (``theta_1 = 0``: a common phase does
    not change ``rho``): the best of a ``grid^(p-1)`` lattice of phases (256 random ones for
    ``p > 3``), polished by Nelder-Mead. The matrix ``Delta = Q / lambda`` (``lambda`` the
    eigenvalue of largest modulus of ``M Q``, ``|delta_i| = 1 / rho``) makes ``I - M Delta``
    singular, so ``mu >= rho`` whatever the search found.

    Parameters
    ----------
    M : array_like, shape (p, p), complex
    grid : int
        Phases per channel of the starting lattice.

    Returns
    -------
    mu_lower : float
    delta : ndarray, shape (p,), complex
        The destabilising perturbation's diagonal.

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.lti.multiloop import mu_lower_bound
    >>> u, v = np.array([1.0, 2.0j]), np.array([3.0, 1.0])
    >>> M = np.outer(u, v)
    >>> mu, delta = mu_lower_bound(M)   # rank one: sum |u_i v_i| = 5
    >>> round(mu, 9), round(float(abs(np.linalg.det(np.eye(2) - M @ np.diag(delta)))), 9)
    (5.0, 0.0)
    """
    M = np.asarray(M, dtype=complex)
    p = M.shape[0]
    if p == 1:
        m = complex(M[0, 0])
        return abs(m), np.array([1.0 / m if m != 0 else 0.0])
    if p <= 3:
        axes = np.meshgrid(*([np.linspace(0, 2 * math.pi, grid, endpoint=False)] * (p - 1)))
        thetas = np.stack([a.ravel() for a in axes], axis=1)
    else:
        thetas = np.random.default_rng(0).uniform(0, 2 * math.pi, (256, p - 1))

    def rho(t):
        q = np.exp(1j * np.concatenate([np.zeros((*t.shape[:-1], 1)), t], axis=-1))
        return np.max(np.abs(np.linalg.eigvals(M * q[..., None, :])), axis=-1)

    start = thetas[int(np.argmax(rho(thetas)))]
    res = scipy.optimize.minimize(
        lambda t: -float(rho(t)),
        start,
        method="Nelder-Mead",
        options={"xatol": 1e-10, "fatol": 1e-14},
    )
    theta = res.x if -res.fun >= rho(start) else start
    q = np.exp(1j * np.concatenate([[0.0], theta]))
    w = np.linalg.eigvals(M * q[None, :])
    lam = w[int(np.argmax(np.abs(w)))]
    return float(abs(lam)), q / lam if lam != 0 else np.zeros(p, complex)


def rank_one_mu(L_o):
    """The exact ``mu`` of ``M = S_o - I/2`` for a rank-one loop ``L_o = a b^T`` (one input
    broken at the outputs, or one output at the inputs), any ``p``; None when ``L_o`` is not
    rank one.

    With ``w_i = a_i b_i / (1 + b^T a) = L_ii / (1 + tr L)``, ``I - M Delta`` is singular
    exactly when ``1 + sum_i w_i f(delta_i) = 0``, ``f(delta) = delta / (1 - delta/2)``.
    For ``|delta| <= alpha < 2``, ``f`` maps the disk onto the disk of centre ``2 alpha^2 /
    (4 - alpha^2)`` and radius ``4 alpha / (4 - alpha^2)``, and a sum of scaled disks is the
    disk of the summed centres and radii; so the loop is destabilised first at the smallest
    ``beta = alpha^2`` with ``|4 + beta m| = 4 sqrt(beta) s`` (``m = 2T - 1``, ``T = sum w_i``,
    ``s = sum |w_i|``): the smallest root of ``|m|^2 beta^2 + (8 Re m - 16 s^2) beta + 16``,
    in ``(0, 4]`` for ``p >= 2`` (at ``beta = 4`` the quadratic is ``64 (|T|^2 - s^2) <= 0``).
    For ``p = 1`` it is ``|S - 1/2|``.

    Parameters
    ----------
    L_o : array_like, shape (n, p, p), complex

    Returns
    -------
    ndarray, shape (n,), or None

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.lti.multiloop import mu_upper_bound, rank_one_mu
    >>> L = np.outer([1.0, 2.0j, -0.5], [0.3, 0.1, 1.0 + 1.0j])[None]
    >>> mu = rank_one_mu(L)[0]
    >>> M = np.linalg.inv(np.eye(3) + L[0]) - np.eye(3) / 2
    >>> bool(abs(mu - mu_upper_bound(M)[0]) < 1e-9 * mu)   # p = 3: the D-scaled bound is exact
    True
    """
    L = np.asarray(L_o, dtype=complex)
    p = L.shape[-1]
    if p == 1:
        return np.abs(balanced_sensitivity(L)[..., 0, 0])
    sv = np.linalg.svd(L, compute_uv=False)
    if np.any(sv[..., 1] > 1e-10 * np.maximum(sv[..., 0], 1e-300)):
        return None
    diag = np.diagonal(L, axis1=-2, axis2=-1)
    one_plus = 1.0 + np.sum(diag, axis=-1)
    T = np.sum(diag, axis=-1) / one_plus
    s = np.sum(np.abs(diag), axis=-1) / np.abs(one_plus)
    m = 2.0 * T - 1.0
    a, b = np.abs(m) ** 2, 8.0 * m.real - 16.0 * s * s
    beta = 32.0 / (-b + np.sqrt(np.maximum(b * b - 64.0 * a, 0.0)))  # 2c / (-b + sqrt(disc))
    return 1.0 / np.sqrt(np.minimum(beta, 4.0))


@dataclasses.dataclass(frozen=True)
class MultiloopDiskMargin:
    """The multiloop balanced disk margin of a loop broken at ``p`` points at once.

    Attributes
    ----------
    disk_margin : float
        ``alpha`` guaranteed: ``1 / max_omega mu`` from an upper bound of ``mu`` at every
        frequency (every diagonal ``Delta`` with ``|delta_i| < alpha`` keeps the loop stable):
        the exact :func:`rank_one_mu` for a rank-one loop, else the D-scaled bound.
    disk_margin_upper : float
        ``1 / mu_lower`` at the worst frequency: a diagonal perturbation of that size
        destabilises the loop (the true margin lies in ``[disk_margin, disk_margin_upper]``).
    disk_margin_d_scaled : float
        ``1 / mu_upper_bound`` at the worst frequency (equal to ``disk_margin`` for ``p <= 3``).
    gain_margin_db, phase_margin_deg : float
        Of ``disk_margin`` (:func:`disk_numbers`): simultaneous, independent gain or phase
        changes in every channel.
    frequency_rad_s : float
        Where the margin is smallest.
    scaling : tuple of float
        The D scaling there (``D_11 = 1``).
    n_channels : int
    method : str
        ``"rank-one"`` (the exact closed form over frequency) or ``"d-scaled"``.
    """

    disk_margin: float
    disk_margin_upper: float
    disk_margin_d_scaled: float
    gain_margin_db: float
    phase_margin_deg: float
    frequency_rad_s: float
    scaling: tuple
    n_channels: int
    method: str

    def to_json(self) -> dict:
        """JSON-compatible numbers (infinities as strings).

        Examples
        --------
        >>> from aeroservo.lti.multiloop import MultiloopDiskMargin
        >>> m = MultiloopDiskMargin(0.5, 0.5, 0.5, 4.4, 28.1, 10.0, (1.0, 2.0), 2, "rank-one")
        >>> m.to_json()["scaling"], m.to_json()["method"]
        ([1.0, 2.0], 'rank-one')
        """

        def num(x):
            x = float(x)
            return x if math.isfinite(x) else (None if math.isnan(x) else str(x))

        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = (
                [float(x) for x in v]
                if f.name == "scaling"
                else (v if isinstance(v, (int, str)) else num(v))
            )
        return out


def _grid_upper(M) -> np.ndarray:
    """The optimised upper bound at every point where it can hold the grid's maximum
    (screening bound above the best optimised value); the screening bound elsewhere."""
    bound = _screen(M)
    if M.shape[-1] <= 2:
        return bound
    best = -math.inf
    for i in np.argsort(-bound, kind="stable"):
        if bound[i] <= best:
            break
        bound[i] = min(bound[i], mu_upper_bound(M[i])[0])
        best = max(best, bound[i])
    return bound


def _sweep(L):
    """``(mu on the grid, mu at one loop matrix, method)``."""
    exact = rank_one_mu(L)
    if exact is not None:
        return exact, lambda Lw: float(rank_one_mu(Lw[None])[0]), "rank-one"
    return (
        _grid_upper(balanced_sensitivity(L)),
        lambda Lw: mu_upper_bound(balanced_sensitivity(Lw))[0],
        "d-scaled",
    )


def multiloop_disk_margin(L_o, omega, evaluate=None, *, n_best: int = 3) -> MultiloopDiskMargin:
    """The guaranteed multiloop balanced disk margin (see the module notes).

    Parameters
    ----------
    L_o : array_like, shape (n, p, p), complex
        The loop broken at ``p`` points at once on the grid ``omega`` (negative-feedback
        convention ``I + L_o``); the closed loop must be nominally stable (the caller checks).
    omega : array_like, shape (n,)
        Increasing frequencies [rad/s] (for a discrete loop: 0 to the Nyquist frequency).
    evaluate : callable, optional
        ``evaluate(omega (k,)) -> L_o (k, p, p)``: the margin is refined between the grid
        neighbours of the ``n_best`` largest grid maxima of ``mu`` (bounded Brent search to
        ``sqrt(eps)`` relative in omega); without it, the grid's value.

    Returns
    -------
    MultiloopDiskMargin

    Examples
    --------
    Two decoupled loops ``L = diag(0.5, 2)`` (constant): ``M = diag(1/1.5 - 1/2, 1/3 - 1/2)``,
    so ``mu = 1/6`` and ``alpha = 6`` -- each loop's own SISO disk margin, the smaller one:

    >>> import numpy as np
    >>> from aeroservo.lti.multiloop import multiloop_disk_margin
    >>> L = np.broadcast_to(np.diag([0.5, 2.0]).astype(complex), (4, 2, 2))
    >>> m = multiloop_disk_margin(L, np.arange(4.0))
    >>> round(m.disk_margin, 12), round(m.disk_margin_upper, 12), m.gain_margin_db, m.method
    (6.0, 6.0, inf, 'd-scaled')
    """
    L = np.asarray(L_o, dtype=complex)
    om = np.asarray(omega, dtype=float)
    mu, at, method = _sweep(L)
    k = int(np.argmax(mu))
    worst_mu, worst_w, worst_L = float(mu[k]), float(om[k]), L[k]
    if evaluate is not None and om.size >= 3:
        inner = np.flatnonzero((mu[1:-1] >= mu[:-2]) & (mu[1:-1] >= mu[2:])) + 1
        for i in inner[np.argsort(-mu[inner], kind="stable")][:n_best]:
            mid = float(om[i])
            res = scipy.optimize.minimize_scalar(
                lambda w: -at(evaluate(np.array([w]))[0]),
                bounds=(float(om[i - 1]), float(om[i + 1])),
                method="bounded",
                options={"xatol": _XTOL * (abs(mid) + _XTOL_FLOOR_RAD_S)},
            )
            if -res.fun > worst_mu:
                worst_mu, worst_w = float(-res.fun), float(res.x)
                worst_L = evaluate(np.array([worst_w]))[0]
    M = balanced_sensitivity(worst_L)
    mu_d, scaling = mu_upper_bound(M)
    mu_low = min(mu_lower_bound(M)[0], worst_mu)
    alpha = 1.0 / worst_mu if worst_mu > 0 else math.inf
    gm, pm = disk_numbers(alpha)
    return MultiloopDiskMargin(
        disk_margin=alpha,
        disk_margin_upper=1.0 / mu_low if mu_low > 0 else math.inf,
        disk_margin_d_scaled=1.0 / mu_d if mu_d > 0 else math.inf,
        gain_margin_db=gm,
        phase_margin_deg=pm,
        frequency_rad_s=worst_w,
        scaling=tuple(float(s) for s in scaling),
        n_channels=int(L.shape[-1]),
        method=method,
    )


def input_disk_margin(G, K, omega, evaluate=None, *, n_best: int = 3) -> MultiloopDiskMargin:
    """The multiloop disk margin with the loop broken at every input at once.

    The perturbation sits at the plant's inputs, ``u -> (I + Delta/2)(I - Delta/2)^{-1} u``
    with ``Delta`` diagonal, one independent complex ``delta_i`` per input: the loop seen
    there is ``L_i = -K G`` (n_u x n_u, negative-feedback convention ``I + L_i``), and the
    margin is :func:`multiloop_disk_margin` of it (the same ``mu`` bounds, the same search).
    For one input it is the SISO disk margin at the actuator.

    Parameters
    ----------
    G : array_like, shape (n, p, m), complex
        The plant's inputs-to-sensors response on the grid ``omega``.
    K : array_like, shape (n, m, p), complex
        The controller's sensors-to-inputs response (positive feedback, ``u = K y``).
    omega : array_like, shape (n,)
        Increasing frequencies [rad/s].
    evaluate : callable, optional
        ``evaluate(omega (k,)) -> (G (k, p, m), K (k, m, p))`` for the refinement.

    Returns
    -------
    MultiloopDiskMargin

    Examples
    --------
    Two decoupled channels with constant loops 0.5 and 2: each input's own disk margin,
    the smaller one (``alpha = 6``), as at the sensors.

    >>> import numpy as np
    >>> from aeroservo.lti.multiloop import input_disk_margin
    >>> G = np.broadcast_to(np.eye(2, dtype=complex), (4, 2, 2))
    >>> K = np.broadcast_to(-np.diag([0.5, 2.0]).astype(complex), (4, 2, 2))
    >>> round(input_disk_margin(G, K, np.arange(4.0)).disk_margin, 12)
    6.0
    """
    G, K = np.asarray(G, dtype=complex), np.asarray(K, dtype=complex)

    def at_inputs(x):
        g, k = evaluate(x)
        return -np.asarray(k, dtype=complex) @ np.asarray(g, dtype=complex)

    return multiloop_disk_margin(
        -K @ G, omega, None if evaluate is None else at_inputs, n_best=n_best
    )
