r"""System identification: ERA, OKID, free-response modes and modal parameters.

These identify a discrete state-space model ``x_{k+1} = A x_k + B u_k``,
``y_k = C x_k + D u_k`` (sample time ``dt``) from sampled responses, so that pulse, chirp or
released-initial-condition runs of the nonlinear simulator can be turned into linear models
and their eigenvalues compared with those of a finite-difference linearisation.

Markov parameters
-----------------
Here the Markov parameters are the plain discrete pulse response, ``Y_0 = D``,
``Y_k = C A^{k-1} B`` -- the output at step ``k`` after a unit value of the input at step 0
only. (python-control's discrete ``impulse_response`` divides by ``dt``, because it models a
unit-area impulse; multiply its output by ``dt`` before passing it to :func:`era`.)

Eigensystem realisation algorithm (ERA)
---------------------------------------
With the block Hankel matrices ``H_0[i, j] = Y_{1+i+j}`` and ``H_1[i, j] = Y_{2+i+j}``
(``n_rows`` block rows of ``p`` rows, ``n_cols`` block columns of ``m`` columns) and the
truncated SVD ``H_0 ~ U_n S_n V_n^T``,

.. math::

    A = S_n^{-1/2} U_n^T H_1 V_n S_n^{-1/2}, \quad
    B = S_n^{1/2} V_n^T E_m, \quad C = E_p^T U_n S_n^{1/2}, \quad D = Y_0 .

The order ``n`` is read off the singular values of ``H_0``: by default at the largest
logarithmic gap ``sigma_n / sigma_{n+1}`` (noise gives a flat floor below the signal), or as
the smallest order that holds a given fraction of ``sum sigma_i^2``.

Observer/Kalman identification (OKID)
-------------------------------------
A general input (chirp, random, doublet) excites the system over a response that is longer
than the data. OKID fits instead the Markov parameters of an observer
``x_{k+1} = (A + G C) x_k + (B + G D) u_k - G y_k``, which can be made dead-beat, so that

.. math::

    y_k = D u_k + \sum_{i=1}^{q} \bar Y_i \, v_{k-i}, \qquad
    v_k = \begin{bmatrix} u_k \\ y_k \end{bmatrix}, \quad
    \bar Y_i = [\bar Y_i^{(1)}, \bar Y_i^{(2)}]
             = [C \bar A^{i-1} (B + G D), \; -C \bar A^{i-1} G],

is solved by linear least squares over the samples ``k >= q``. The system Markov parameters
follow from ``Y_k = Ybar_k^{(1)} + Ybar_k^{(2)} D + sum_{i=1}^{k-1} Ybar_i^{(2)} Y_{k-i}``
(with ``Ybar_k = 0`` for ``k > q``), and ERA gives the model. With ``q p >= n`` the fit is
exact on noise-free data; with noise, a larger ``q`` lets the observer approach the Kalman
filter, whose residual is white.

Free responses
--------------
A released initial condition gives ``y_k = C A^k x_0``: the same Hankel machinery with ``x_0``
as the only "input column" identifies ``A`` and ``C`` (and ``x_0``), hence the eigenvalues.

References
----------
.. [1] J.-N. Juang, R. S. Pappa, "An eigensystem realization algorithm for modal parameter
   identification and model reduction", J. Guidance 8(5), 620-627, 1985.
.. [2] J.-N. Juang, M. Phan, L. G. Horta, R. W. Longman, "Identification of
   observer/Kalman filter Markov parameters: theory and experiments", J. Guidance 16(2),
   320-329, 1993.
.. [3] J.-N. Juang, *Applied System Identification*, Prentice Hall, 1994, ch. 5-6.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np

from aeroservo.errors import CaseError
from aeroservo.lti.tracking import damping_ratio, discrete_to_continuous

__all__ = [
    "IdentificationResult",
    "Mode",
    "ORDER_METHODS",
    "choose_order",
    "era",
    "free_response_modes",
    "markov_from_io",
    "markov_parameters",
    "modal_parameters",
    "okid_era",
]

#: Order-selection rules of :func:`choose_order` (also those of the wing's identification,
#: :class:`aeroservo.linear.simid.SimIdSettings`).
ORDER_METHODS = ("threshold", "gap", "energy")
#: Block rows of the Hankel matrix by default at most this many: beyond ~200 block rows the
#: SVD cost grows (O(rows * cols * min)) with no gain for models of tens of states.
_MAX_BLOCK_ROWS = 200
#: Singular values below this fraction of sigma_1 are treated as exact zeros in the gap rule
#: (round-off level of a double-precision SVD).
_SVD_FLOOR = 1e-14


@dataclasses.dataclass(frozen=True)
class IdentificationResult:
    """An identified discrete model with its Hankel singular values."""

    #: Identified model with sample time ``dt`` (for :func:`free_response_modes`, ``B`` is the
    #: identified initial state ``x_0`` and ``D = 0``).
    system: ct.StateSpace
    #: Singular values of the block Hankel matrix ``H_0``, decreasing, shape (n_sv,).
    singular_values: np.ndarray
    #: Chosen model order.
    order: int
    #: Markov parameters used (``Y_0 = D``, ``Y_k = C A^{k-1} B``), shape
    #: (n_markov, n_outputs, n_inputs).
    markov: np.ndarray

    @property
    def eigenvalues(self) -> np.ndarray:
        """Discrete eigenvalues of the identified ``A``, shape (order,), complex [-]."""
        return np.linalg.eigvals(self.system.A)

    @property
    def modes(self) -> list[Mode]:
        """Frequencies and damping ratios of the identified model (see :func:`modal_parameters`)."""
        return modal_parameters(self.system)


@dataclasses.dataclass(frozen=True)
class Mode:
    """Natural frequency and damping ratio of one eigenvalue (or conjugate pair).

    Attributes
    ----------
    frequency_rad_s, damping_ratio : float
        ``|s|`` [rad/s] and :func:`aeroservo.lti.tracking.damping_ratio` of ``s`` [-].
    eigenvalue : complex
        The continuous eigenvalue ``s`` (``ln(z) / dt`` for discrete models), ``Im s >= 0``
        [1/s].
    """

    frequency_rad_s: float
    damping_ratio: float
    eigenvalue: complex

    def __iter__(self):
        # Unpacks as (frequency_rad_s, damping_ratio).
        yield self.frequency_rad_s
        yield self.damping_ratio


def _check_dt(dt_s) -> float:
    if isinstance(dt_s, bool) or not (
        isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s > 0
    ):
        raise CaseError(f"dt = {dt_s!r} is not allowed; give a finite sample time > 0 s")
    return float(dt_s)


def markov_parameters(sys: ct.StateSpace, n_markov: int) -> np.ndarray:
    """Markov parameters ``D, CB, CAB, ...`` of a discrete system (unscaled pulse response).

    Parameters
    ----------
    sys : control.StateSpace
        Discrete system.
    n_markov : int
        Number of parameters, >= 1.

    Returns
    -------
    ndarray, shape (n_markov, n_outputs, n_inputs)
        ``Y_0 = D``, ``Y_k = C A^{k-1} B``.
    """
    if not isinstance(sys, ct.StateSpace):
        raise CaseError(f"sys is a {type(sys).__name__}; a control.StateSpace is required")
    if not (isinstance(n_markov, int | np.integer) and n_markov >= 1):
        raise CaseError(f"n_markov = {n_markov!r} is not allowed; give an integer >= 1")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    out = np.empty((n_markov, C.shape[0], B.shape[1]))
    out[0] = D
    AkB = B.copy()
    for k in range(1, n_markov):
        out[k] = C @ AkB
        AkB = A @ AkB
    return out


def choose_order(
    singular_values,
    method: str = "gap",
    *,
    energy_fraction: float = 0.999,
    max_order=None,
    sv_tol: float | None = None,
) -> int:
    """Model order from the singular values of a Hankel matrix.

    Parameters
    ----------
    singular_values : array_like, shape (n_sv,)
        Decreasing singular values.
    method : {"threshold", "gap", "energy"}
        ``"threshold"``: the number of singular values above ``sv_tol * sigma_1``;
        ``"gap"``: the ``n`` with the largest ratio ``sigma_n / sigma_{n+1}``;
        ``"energy"``: the smallest ``n`` with ``sum_{i<=n} sigma_i^2 >= energy_fraction *
        sum sigma_i^2``.
    energy_fraction : float
        Fraction for ``"energy"``, in (0, 1].
    max_order : int, optional
        Largest order considered (default: all but the last singular value).
    sv_tol : float, optional
        Relative threshold of ``"threshold"``, in (0, 1) (required by that rule).

    Returns
    -------
    int
        The chosen order, >= 1.
    """
    sv = np.asarray(singular_values, dtype=float).ravel()
    if sv.size < 2 or sv[0] <= 0:
        raise CaseError(
            f"singular_values has {sv.size} values (largest {sv[:1]}); at least 2, the "
            "largest > 0, are required"
        )
    limit = sv.size - 1 if max_order is None else int(max_order)
    if not (1 <= limit <= sv.size - 1):
        raise CaseError(
            f"max_order = {max_order!r} is not allowed; give an integer in 1..{sv.size - 1}"
        )
    if method == "threshold":
        if sv_tol is None or not (0.0 < sv_tol < 1.0):
            raise CaseError(f"sv_tol = {sv_tol!r} is not allowed; give a value in (0, 1)")
        return int(max(1, min(np.count_nonzero(sv > sv_tol * sv[0]), limit)))
    if method == "gap":
        floored = np.maximum(sv, _SVD_FLOOR * sv[0])
        ratios = floored[:limit] / floored[1 : limit + 1]
        return int(np.argmax(ratios)) + 1
    if method == "energy":
        if not (0.0 < energy_fraction <= 1.0):
            raise CaseError(
                f"energy_fraction = {energy_fraction!r} is not allowed; give a value in (0, 1]"
            )
        cumulative = np.cumsum(sv**2) / np.sum(sv**2)
        return int(min(np.searchsorted(cumulative, energy_fraction * (1 - 1e-15)) + 1, limit))
    raise CaseError(f"method = {method!r} is not known; choose from {ORDER_METHODS}")


def _finite_array(values, name: str, axes: tuple[str, ...]) -> np.ndarray:
    """``values`` as a finite float array with the named ``axes``; a 1-D sequence is one
    channel (trailing axes of length 1). A one-line CaseError names ``name`` otherwise."""
    Y = np.asarray(values, dtype=float)
    if Y.ndim == 1:
        Y = Y.reshape(Y.shape + (1,) * (len(axes) - 1))
    if Y.ndim != len(axes):
        raise CaseError(f"{name} has shape {Y.shape}; ({', '.join(axes)}) is required")
    if not np.all(np.isfinite(Y)):
        raise CaseError(f"{name} contains non-finite values; all must be finite")
    return Y


def _block_hankel(sequence: np.ndarray, n_rows: int, n_cols: int, shift: int) -> np.ndarray:
    """Block Hankel matrix ``H[i, j] = sequence[shift + i + j]`` of blocks (p, m)."""
    _, p, m = sequence.shape
    idx = shift + np.arange(n_rows)[:, None] + np.arange(n_cols)[None, :]  # (n_rows, n_cols)
    blocks = sequence[idx]  # (n_rows, n_cols, p, m)
    return blocks.transpose(0, 2, 1, 3).reshape(n_rows * p, n_cols * m)


def _hankel_sizes(n_available: int, n_rows, n_cols) -> tuple[int, int]:
    """Block rows and columns that fit ``n_available`` terms (H_1 needs one more)."""
    if n_available < 3:
        raise CaseError(f"only {n_available} response samples; at least 3 are required")
    if n_rows is None and n_cols is None:
        n_rows = min((n_available - 1) // 2, _MAX_BLOCK_ROWS)
        n_cols = min(n_available - n_rows, _MAX_BLOCK_ROWS)
    elif n_rows is None:
        n_rows = min(n_available - int(n_cols), _MAX_BLOCK_ROWS)
    elif n_cols is None:
        n_cols = min(n_available - int(n_rows), _MAX_BLOCK_ROWS)
    n_rows, n_cols = int(n_rows), int(n_cols)
    if n_rows < 1 or n_cols < 1 or n_rows + n_cols > n_available:
        raise CaseError(
            f"n_rows = {n_rows}, n_cols = {n_cols} need n_rows + n_cols <= {n_available} "
            "(the response samples available after Y_0) and both >= 1"
        )
    return n_rows, n_cols


def _realise(sequence, dt_s, order, order_method, energy_fraction, max_order, n_rows, n_cols):
    """ERA on ``sequence[k] ~ C A^k B``: returns A, B, C, singular values, order."""
    n_rows, n_cols = _hankel_sizes(sequence.shape[0], n_rows, n_cols)
    H0 = _block_hankel(sequence, n_rows, n_cols, 0)
    H1 = _block_hankel(sequence, n_rows, n_cols, 1)
    U, sv, Vt = np.linalg.svd(H0, full_matrices=False)
    if sv[0] <= 0:
        raise CaseError("the response is identically zero; nothing to identify")
    if order is None:
        order = choose_order(sv, order_method, energy_fraction=energy_fraction, max_order=max_order)
    elif not (isinstance(order, int | np.integer) and 1 <= order <= sv.size):
        raise CaseError(f"order = {order!r} is not allowed; give an integer in 1..{sv.size}")
    order = int(order)
    if sv[order - 1] <= _SVD_FLOOR * sv[0]:
        raise CaseError(
            f"order = {order} exceeds the rank of the Hankel matrix "
            f"({int(np.count_nonzero(sv > _SVD_FLOOR * sv[0]))}); choose a smaller order"
        )
    p, m = sequence.shape[1], sequence.shape[2]
    root = np.sqrt(sv[:order])
    Un = U[:, :order] / root  # U_n S^{-1/2}
    Vn = Vt[:order].T / root  # V_n S^{-1/2}
    A = Un.T @ H1 @ Vn
    B = (root[:, None] * Vt[:order])[:, :m]
    C = (U[:, :order] * root)[:p]
    return A, B, C, sv, order


def era(
    markov,
    order: int | None = None,
    dt: float = 1.0,
    *,
    order_method: str = "gap",
    energy_fraction: float = 0.999,
    max_order: int | None = None,
    n_rows: int | None = None,
    n_cols: int | None = None,
) -> IdentificationResult:
    """Eigensystem realisation of a discrete model from its Markov parameters.

    Parameters
    ----------
    markov : array_like, shape (n_markov, n_outputs, n_inputs)
        ``Y_0 = D``, ``Y_k = C A^{k-1} B`` (plain pulse response, not divided by ``dt``);
        a 1-D array is a SISO sequence.
    order : int, optional
        Model order; chosen from the Hankel singular values when ``None``.
    dt : float
        Sample time of the data [s].
    order_method : {"gap", "energy"}
        Rule of :func:`choose_order` when ``order`` is ``None``.
    energy_fraction : float
        Fraction for the ``"energy"`` rule.
    max_order : int, optional
        Largest order the rule may choose.
    n_rows, n_cols : int, optional
        Block rows and columns of the Hankel matrix (``n_rows + n_cols <= n_markov - 1``);
        default about half the data each, at most 200.

    Returns
    -------
    IdentificationResult
        The model (``dt`` as given), the singular values and the order.
    """
    dt = _check_dt(dt)
    Y = _finite_array(markov, "markov", ("n_markov", "n_outputs", "n_inputs"))
    A, B, C, sv, order = _realise(
        Y[1:], dt, order, order_method, energy_fraction, max_order, n_rows, n_cols
    )
    system = ct.ss(A, B, C, Y[0], dt, name="era")
    return IdentificationResult(system=system, singular_values=sv, order=order, markov=Y)


def _check_io(u, y) -> tuple[np.ndarray, np.ndarray]:
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.ndim == 1:
        u = u[:, None]
    if y.ndim == 1:
        y = y[:, None]
    if u.ndim != 2 or y.ndim != 2 or u.shape[0] != y.shape[0]:
        raise CaseError(
            f"u has shape {u.shape} and y {y.shape}; time-first (n_steps, n_inputs) and "
            "(n_steps, n_outputs) with the same n_steps are required"
        )
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise CaseError("u and y must be finite")
    return u, y


def markov_from_io(
    u,
    y,
    n_markov: int,
    observer_order: int,
    *,
    from_rest: bool = False,
    rcond: float | None = None,
) -> np.ndarray:
    """System Markov parameters from input-output data by OKID (observer least squares).

    Parameters
    ----------
    u : array_like, shape (n_steps, n_inputs)
        Input samples (time first; deviations from the operating point).
    y : array_like, shape (n_steps, n_outputs)
        Output samples (deviations from the operating point).
    n_markov : int
        Number of system Markov parameters returned (``Y_0 .. Y_{n_markov-1}``), >= 2.
    observer_order : int
        Number ``q`` of observer Markov parameters fitted; ``q * n_outputs`` must be at least
        the system order for an exact fit, larger for noisy data.
    from_rest : bool
        The system was at rest before the first sample (then samples before ``q`` are used
        too, with zero history); otherwise they only supply history.
    rcond : float, optional
        Relative cut-off of the singular values of the least-squares problem, whose columns
        are first scaled to unit RMS (truncated-SVD regularisation). ``None`` keeps all but
        round-off. Give about ``1e-3`` when the input does not excite the whole band up to
        the Nyquist frequency (a chirp ending well below ``1 / (2 dt)``): the lagged inputs
        are then nearly collinear and noise is otherwise amplified without bound.

    Returns
    -------
    ndarray, shape (n_markov, n_outputs, n_inputs)
        ``Y_0 = D``, ``Y_k = C A^{k-1} B``.

    Notes
    -----
    Without ``rcond`` the fit needs a persistently exciting input (white noise, or a chirp
    sweeping close to the Nyquist frequency). Output noise biases the observer fit
    (errors in the variables) less as ``q`` grows.
    """
    u, y = _check_io(u, y)
    n_steps, m = u.shape
    p = y.shape[1]
    if not (isinstance(observer_order, int | np.integer) and observer_order >= 1):
        raise CaseError(f"observer_order = {observer_order!r} is not allowed; give an integer >= 1")
    if not (isinstance(n_markov, int | np.integer) and n_markov >= 2):
        raise CaseError(f"n_markov = {n_markov!r} is not allowed; give an integer >= 2")
    q = int(observer_order)
    n_unknown = m + q * (m + p)
    first = 0 if from_rest else q
    n_equations = n_steps - first
    if n_equations < n_unknown:
        raise CaseError(
            f"observer_order = {q} needs at least {n_unknown + first} samples for "
            f"{n_unknown} unknowns; got {n_steps}: lower observer_order or give more data"
        )
    v = np.hstack([u, y])  # (n_steps, m + p)
    if from_rest:
        v = np.vstack([np.zeros((q, m + p)), v])
        u_now = u
        offset = q
    else:
        u_now = u[q:]
        offset = 0
    # Regressor row for step k: [u_k, v_{k-1}, ..., v_{k-q}].
    k = np.arange(first, n_steps) + offset
    lags = k[:, None] - np.arange(1, q + 1)[None, :]  # (n_equations, q)
    regressors = np.hstack([u_now, v[lags].reshape(n_equations, q * (m + p))])
    targets = y[first:]
    if rcond is not None and not (isinstance(rcond, int | float) and 0.0 < rcond < 1.0):
        raise CaseError(f"rcond = {rcond!r} is not allowed; give a value in (0, 1) or None")
    # Unit-RMS columns make the relative cut-off meaningful for inputs and outputs of any scale.
    column_scale = np.sqrt(np.mean(regressors**2, axis=0))
    column_scale[column_scale == 0] = 1.0
    solution, *_ = np.linalg.lstsq(regressors / column_scale, targets, rcond=rcond)
    solution = solution / column_scale[:, None]  # (n_unknown, p)
    D = solution[:m].T  # (p, m)
    observer = solution[m:].reshape(q, m + p, p).transpose(0, 2, 1)  # (q, p, m + p)
    Ybar1 = observer[:, :, :m]
    Ybar2 = observer[:, :, m:]
    Y = np.zeros((n_markov, p, m))
    Y[0] = D
    for kk in range(1, n_markov):
        term = Ybar1[kk - 1] + Ybar2[kk - 1] @ D if kk <= q else np.zeros((p, m))
        n_lag = min(kk - 1, q)
        if n_lag:
            # sum_{i=1}^{n_lag} Ybar2_i Y_{kk-i}
            # (n_lag <= kk - 1, so the slice stops at Y_1 and never wraps around.)
            history = Y[kk - 1 : kk - 1 - n_lag : -1]
            term = term + np.einsum("ipr,irm->pm", Ybar2[:n_lag], history)
        Y[kk] = term
    return Y


def okid_era(
    u,
    y,
    dt: float,
    order: int | None = None,
    *,
    observer_order: int | None = None,
    n_markov: int | None = None,
    from_rest: bool = False,
    rcond: float | None = None,
    order_method: str = "gap",
    max_order: int | None = None,
) -> IdentificationResult:
    """Identify a discrete model from arbitrary input-output data (OKID, then ERA).

    Parameters
    ----------
    u : array_like, shape (n_steps, n_inputs)
        Input samples (deviations from the operating point).
    y : array_like, shape (n_steps, n_outputs)
        Output samples (deviations from the operating point).
    dt : float
        Sample time [s].
    order : int, optional
        Model order; chosen from the Hankel singular values when ``None``.
    observer_order : int, optional
        OKID observer order ``q``; default ``min(40, n_steps // (8 (m + p)))``, enough for
        models up to ``q p`` states while keeping the least-squares problem 8 times
        over-determined.
    n_markov : int, optional
        Markov parameters recovered for ERA; default ``min(4 q + 1, n_steps // 2)``: beyond
        ``q`` they come from a recursion that slowly accumulates the fit's errors.
    from_rest : bool
        The system was at rest before the first sample (see :func:`markov_from_io`).
    rcond : float, optional
        Regularisation of the observer fit (see :func:`markov_from_io`).
    order_method : {"gap", "energy"}
        Order rule when ``order`` is ``None``.
    max_order : int, optional
        Largest order the rule may choose; default ``q p / 2``. The recovered Markov
        sequence has exact rank ``<= q p`` (the observer's order), a spurious gap that the
        rule must not see, and OKID wants ``q p`` well above the true order anyway.

    Returns
    -------
    IdentificationResult
        The identified model and the singular values of its Hankel matrix.
    """
    dt = _check_dt(dt)
    u_arr, y_arr = _check_io(u, y)
    n_steps, m = u_arr.shape
    p = y_arr.shape[1]
    if observer_order is None:
        observer_order = max(1, min(40, n_steps // (8 * (m + p))))
    if n_markov is None:
        n_markov = max(3, min(4 * observer_order + 1, n_steps // 2))
    markov = markov_from_io(
        u_arr, y_arr, n_markov, observer_order, from_rest=from_rest, rcond=rcond
    )
    if order is None and max_order is None:
        n_rows, n_cols = _hankel_sizes(n_markov - 1, None, None)
        max_order = max(1, min(observer_order * p // 2, min(n_rows * p, n_cols * m) - 1))
    return era(markov, order, dt, order_method=order_method, max_order=max_order)


def free_response_modes(
    y,
    dt: float,
    order: int | None = None,
    *,
    order_method: str = "gap",
    max_order: int | None = None,
    n_rows: int | None = None,
    n_cols: int | None = None,
) -> IdentificationResult:
    """Identify eigenvalues from a free (initial-condition) response ``y_k = C A^k x_0``.

    The free response is the pulse response of the system ``(A, B = x_0, C)`` one step
    late (``y_k = Y_{k+1}``), so the realisation of :func:`era` identifies ``A`` and ``C``.

    Parameters
    ----------
    y : array_like, shape (n_steps, n_outputs)
        Free response samples, deviations from the equilibrium (a remaining constant offset
        shows up as a mode at ``z = 1``).
    dt : float
        Sample time [s].
    order : int, optional
        Model order; chosen from the Hankel singular values when ``None``.
    order_method : {"gap", "energy"}
        Order rule when ``order`` is ``None``.
    max_order : int, optional
        Largest order the rule may choose.
    n_rows, n_cols : int, optional
        Block rows and columns of the Hankel matrix (``n_rows + n_cols <= n_steps``).

    Returns
    -------
    IdentificationResult
        A model with the identified ``A`` and ``C``, ``B = x_0`` (the identified initial
        state, one "input") and ``D = 0``; ``markov`` holds ``[0, y_0, y_1, ...]``.

    Notes
    -----
    Only modes excited by ``x_0`` and seen by ``C`` are identified; release the response
    from a state that excites all modes of interest.
    """
    dt = _check_dt(dt)
    Y = _finite_array(y, "y", ("n_steps", "n_outputs"))
    sequence = Y[:, :, None]
    A, B, C, sv, order = _realise(
        sequence, dt, order, order_method, 0.999, max_order, n_rows, n_cols
    )
    system = ct.ss(A, B, C, np.zeros((C.shape[0], 1)), dt, name="free_response")
    markov = np.concatenate([np.zeros((1, Y.shape[1], 1)), sequence])
    return IdentificationResult(system=system, singular_values=sv, order=order, markov=markov)


def modal_parameters(sys: ct.StateSpace) -> list[Mode]:
    """Natural frequencies and damping ratios of a system's eigenvalues.

    Parameters
    ----------
    sys : control.StateSpace
        Discrete (eigenvalues mapped by ``s = ln(z) / dt``) or continuous system.

    Returns
    -------
    list of Mode
        One entry per real eigenvalue and per conjugate pair (the member with ``Im s > 0``),
        sorted by frequency; each unpacks as ``(frequency_rad_s, damping_ratio)``.
        A discrete real eigenvalue ``z < 0`` maps to a mode at the Nyquist frequency
        ``pi / dt``.
    """
    if not isinstance(sys, ct.StateSpace):
        raise CaseError(f"sys is a {type(sys).__name__}; a control.StateSpace is required")
    eigenvalues = np.linalg.eigvals(np.asarray(sys.A, dtype=float))
    if ct.isdtime(sys, strict=True):
        if sys.dt is True:
            raise CaseError("sys has an unspecified sample time (dt = True); give a numeric dt")
        s = discrete_to_continuous(eigenvalues, float(sys.dt))
        # A real negative z is its own conjugate: keep one copy at +pi/dt.
        negative_real = (eigenvalues.imag == 0) & (eigenvalues.real < 0)
        s = np.where(negative_real, s.real + 1j * np.pi / float(sys.dt), s)
    else:
        s = eigenvalues.astype(complex)
    keep = s.imag >= 0
    s = s[keep]
    frequency = np.abs(s)
    zeta = damping_ratio(s)
    order = np.argsort(frequency, kind="stable")
    return [Mode(float(frequency[i]), float(zeta[i]), complex(s[i])) for i in order]
