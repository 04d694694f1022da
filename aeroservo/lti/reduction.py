r"""Model reduction of state-space models: balanced truncation and modal truncation.

Both work on :class:`control.StateSpace` objects, discrete (``dt > 0`` or ``dt = True``) or
continuous (``dt = 0``), and return a reduced system with the same sample time and the same
input and output labels.

Balanced truncation
-------------------
For a stable system the controllability and observability Gramians solve

.. math::

    \text{discrete:}\quad P = A P A^T + B B^T, \quad Q = A^T Q A + C^T C; \qquad
    \text{continuous:}\quad A P + P A^T + B B^T = 0, \quad A^T Q + Q A + C^T C = 0,

and the Hankel singular values are ``sigma_i = sqrt(lambda_i(P Q))``, sorted decreasingly.
Truncating a balanced realisation to ``r`` states gives a stable reduced model whose error
obeys, for both discrete and continuous time,

.. math::

    \lVert G - G_r \rVert_\infty \le 2 \sum_{i > r} \sigma_i ,

(Enns 1984; Glover 1984; Al-Saggaf & Franklin 1987 for discrete time) and is never below
``sigma_{r+1}``. The computation is SLICOT's square-root method (``AB09AD``, or ``AB09MD`` for
unstable systems), called through slycot with the right ``dico``: python-control 0.10.2's
``balred`` hard-codes ``dico='C'`` and returns a wrong, continuous model for a discrete one.

A system with unstable (or marginal) eigenvalues -- an aeroelastic model above its flutter
speed -- has no finite Gramians. It is split (``AB09MD``: ordered real Schur form, then a
block-diagonalising Sylvester solve) into an unstable part, kept exactly, and a stable part,
which is balanced and truncated; the bound then applies to the stable part alone, which is all
that is changed. The boundary is ``|z| = 1`` (discrete) or ``Re s = 0`` (continuous), itself
counted as unstable.

Modal truncation
----------------
The state matrix is brought to an ordered real Schur form ``A = Z T Z^T`` with the kept
eigenvalues leading, and the off-diagonal block is removed by solving the Sylvester equation
``T_11 X - X T_22 = -T_12``, so that the kept (1) and discarded (2) parts decouple exactly:
``G = G_1 + G_2``. Truncation keeps ``G_1``; with DC matching the discarded part is
residualised, i.e. replaced by its static gain, ``D_r = D + C_2 (I - A_2)^{-1} B_2`` in
discrete time (the z-domain steady state ``x_2 = A_2 x_2 + B_2 u``) or
``D_r = D - C_2 A_2^{-1} B_2`` in continuous time, so that ``G_r(1) = G(1)`` (``G_r(0) =
G(0)``).

References
----------
.. [1] D. F. Enns, "Model reduction with balanced realizations: an error bound and a
   frequency weighted generalization", Proc. 23rd IEEE CDC, 1984.
.. [2] K. Glover, "All optimal Hankel-norm approximations of linear multivariable systems
   and their L-infinity error bounds", Int. J. Control 39(6), 1115-1193, 1984.
.. [3] U. M. Al-Saggaf, G. F. Franklin, "An error bound for a discrete reduced order model
   of a linear multivariable system", IEEE Trans. Autom. Control 32(9), 815-819, 1987.
.. [4] A. Varga, "Balancing-free square-root algorithm for computing singular perturbation
   approximations", Proc. 30th IEEE CDC, 1991 (SLICOT AB09AD/AB09MD).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable

import control as ct
import numpy as np
import scipy.linalg
import slycot

from aeroservo.errors import CaseError, SolverError

__all__ = [
    "ReductionResult",
    "balanced_truncation",
    "hankel_singular_values",
    "is_discrete",
    "modal_truncation",
]

#: Relative gap below which two sort keys of modal truncation count as equal (a tie is kept
#: whole): eigenvalues computed by different LAPACK paths agree to ~1e-14 relative.
_TIE_RTOL = 1e-10


@dataclasses.dataclass(frozen=True)
class ReductionResult:
    """A reduced model and what is known about its error."""

    #: The reduced model: same sample time and input/output labels as the original.
    system: ct.StateSpace
    #: ``"balanced"`` or ``"modal"``.
    method: str
    #: Hankel singular values of the stable part of the original system, decreasing, shape
    #: (n_stable,) (balanced truncation; empty for modal truncation).
    hankel_singular_values: np.ndarray
    #: A-priori bound on the H-infinity norm of the error, ``2 sum of the discarded sigma_i``
    #: (balanced truncation); NaN for modal truncation, which has none.
    error_bound: float
    #: Number of unstable (or marginal) eigenvalues kept exactly.
    n_unstable: int
    #: Eigenvalues removed, complex (modal truncation; empty for balanced truncation, whose
    #: reduced eigenvalues are not a subset of the original ones).
    discarded_eigenvalues: np.ndarray

    @property
    def order(self) -> int:
        """Number of states of the reduced model."""
        return self.system.nstates


def is_discrete(sys: ct.StateSpace) -> bool:
    """Whether a python-control system is discrete (``dt`` > 0 or ``True``)."""
    return bool(ct.isdtime(sys, strict=True))


def _check_statespace(sys, name: str = "sys") -> ct.StateSpace:
    if not isinstance(sys, ct.StateSpace):
        raise CaseError(
            f"{name} is a {type(sys).__name__}; a control.StateSpace is required "
            "(convert with control.ss)"
        )
    if sys.nstates == 0:
        raise CaseError(f"{name} has 0 states; a system with at least one state is required")
    for label, M in (("A", sys.A), ("B", sys.B), ("C", sys.C), ("D", sys.D)):
        if not np.all(np.isfinite(M)):
            raise CaseError(f"{name}.{label} contains non-finite entries; all must be finite")
    return sys


def _unstable_mask(eigenvalues: np.ndarray, discrete: bool) -> np.ndarray:
    return np.abs(eigenvalues) >= 1.0 if discrete else eigenvalues.real >= 0.0


def _rebuild(sys: ct.StateSpace, A, B, C, D, suffix: str) -> ct.StateSpace:
    n = np.shape(A)[0]
    return ct.ss(
        A,
        B,
        C,
        D,
        sys.dt,
        inputs=list(sys.input_labels),
        outputs=list(sys.output_labels),
        states=[f"xr[{i}]" for i in range(n)],
        name=f"{sys.name}_{suffix}",
    )


def hankel_singular_values(sys: ct.StateSpace) -> np.ndarray:
    """Hankel singular values of a stable system from its Gramians.

    Parameters
    ----------
    sys : control.StateSpace
        Stable discrete or continuous system.

    Returns
    -------
    ndarray, shape (n_states,)
        ``sqrt(lambda_i(P Q))`` sorted decreasingly (units of the system gain).

    Notes
    -----
    Solves the two Lyapunov equations with SciPy (Bartels-Stewart); python-control's
    ``hsvd`` refuses discrete systems.
    """
    sys = _check_statespace(sys)
    discrete = is_discrete(sys)
    A, B, C = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C))
    eigenvalues = np.linalg.eigvals(A)
    if np.any(_unstable_mask(eigenvalues, discrete)):
        raise CaseError(
            "sys has unstable or marginal eigenvalues; Hankel singular values need a stable "
            "system (use balanced_truncation, which splits off the unstable part)"
        )
    if discrete:
        P = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T)
        Q = scipy.linalg.solve_discrete_lyapunov(A.T, C.T @ C)
    else:
        P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
        Q = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    values = np.linalg.eigvals(P @ Q).real
    return np.sort(np.sqrt(np.clip(values, 0.0, None)))[::-1]


def _slycot_reduce(dico, equil, A, B, C, nr, tol, split: bool):
    """One call of AB09AD (stable) or AB09MD (stable/unstable split)."""
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    args = [np.array(M, dtype=float, order="F") for M in (A, B, C)]
    with warnings.catch_warnings():
        # Slycot warns when nr exceeds the minimal order and lowers it; we report the order.
        warnings.simplefilter("ignore", slycot.exceptions.SlycotResultWarning)
        try:
            if split:
                alpha = 1.0 if dico == "D" else 0.0
                nr_out, Ar, Br, Cr, ns, hsv = slycot.ab09md(
                    dico, "B", equil, n, m, p, *args, alpha=alpha, nr=nr, tol=tol
                )
            else:
                nr_out, Ar, Br, Cr, hsv = slycot.ab09ad(
                    dico, "B", equil, n, m, p, *args, nr=nr, tol=tol
                )
                ns = n
        except slycot.exceptions.SlycotArithmeticError as exc:
            raise SolverError(f"SLICOT balanced truncation failed: {exc}") from None
    nr_out = int(nr_out)
    return nr_out, Ar[:nr_out, :nr_out], Br[:nr_out, :], Cr[:, :nr_out], int(ns), hsv[:ns]


def balanced_truncation(
    sys: ct.StateSpace,
    order: int | None = None,
    hankel_tol: float | None = None,
    *,
    equilibrate: bool = False,
) -> ReductionResult:
    """Balanced truncation of a discrete or continuous system, unstable part kept exactly.

    Parameters
    ----------
    sys : control.StateSpace
        System to reduce; ``dt`` decides discrete (SLICOT ``dico='D'``) or continuous.
    order : int, optional
        Number of states of the reduced model, including the unstable ones,
        ``n_unstable <= order <= n_states``. It is lowered to the order of a minimal
        realisation if larger (the reduction is then exact).
    hankel_tol : float, optional
        Instead of ``order``: keep the stable states whose Hankel singular value exceeds
        ``hankel_tol * sigma_1`` (relative to the Hankel norm), ``0 < hankel_tol < 1``.
        Without either argument a minimal realisation is returned (SLICOT's default
        threshold ``n eps sigma_1``).
    equilibrate : bool
        Scale (A, B, C) before reducing (SLICOT ``equil='S'``); helps badly scaled models.

    Returns
    -------
    ReductionResult
        Reduced system, Hankel singular values of the stable part, the bound
        ``2 sum_{i > r_s} sigma_i`` and the number of unstable states kept.

    Examples
    --------
    >>> import control as ct, aeroservo as asv
    >>> sys = ct.ss([[0.9, 0.0], [0.0, 0.1]], [[1.0], [0.1]], [[1.0, 0.1]], [[0.0]], 1.0)
    >>> reduced = asv.balanced_truncation(sys, order=1)  # drop the weak fast mode
    >>> reduced.order, reduced.hankel_singular_values.round(4).tolist()
    (1, [5.2655, 0.0078])
    >>> round(reduced.error_bound, 4)  # 2 x the discarded Hankel value bounds the H-inf error
    0.0156
    """
    sys = _check_statespace(sys)
    n = sys.nstates
    if order is not None and hankel_tol is not None:
        raise CaseError("give order or hankel_tol, not both")
    discrete = is_discrete(sys)
    dico = "D" if discrete else "C"
    equil = "S" if equilibrate else "N"
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    n_unstable = int(np.count_nonzero(_unstable_mask(np.linalg.eigvals(A), discrete)))
    split = n_unstable > 0
    if n_unstable == n:
        return ReductionResult(
            system=_rebuild(sys, A, B, C, D, "bt"),
            method="balanced",
            hankel_singular_values=np.empty(0),
            error_bound=0.0,
            n_unstable=n_unstable,
            discarded_eigenvalues=np.empty(0, dtype=complex),
        )
    if order is not None:
        if not (isinstance(order, int | np.integer) and n_unstable <= order <= n):
            raise CaseError(
                f"order = {order!r} is not allowed; give an integer in {n_unstable}..{n} "
                f"({n_unstable} unstable states are kept exactly)"
            )
        order = int(order)
    if hankel_tol is not None and not (
        isinstance(hankel_tol, int | float) and 0.0 < hankel_tol < 1.0
    ):
        raise CaseError(f"hankel_tol = {hankel_tol!r} is not allowed; give a value in (0, 1)")

    # First pass: minimal realisation, giving the Hankel singular values and the minimal order.
    n_min, Ar, Br, Cr, ns, hsv = _slycot_reduce(dico, equil, A, B, C, None, 0.0, split)
    if order is None and hankel_tol is None:
        target = n_min
    elif order is not None:
        target = min(order, n_min)
    else:
        target = min(n_unstable + int(np.count_nonzero(hsv > hankel_tol * hsv[0])), n_min)
    if target != n_min:
        target, Ar, Br, Cr, ns, hsv = _slycot_reduce(dico, equil, A, B, C, target, 0.0, split)
    n_stable_kept = target - n_unstable
    bound = 2.0 * float(np.sum(hsv[n_stable_kept:]))
    return ReductionResult(
        system=_rebuild(sys, Ar, Br, Cr, D, "bt"),
        method="balanced",
        hankel_singular_values=np.asarray(hsv, dtype=float),
        error_bound=bound,
        n_unstable=n_unstable,
        discarded_eigenvalues=np.empty(0, dtype=complex),
    )


def _keep_mask(eigenvalues: np.ndarray, keep, discrete: bool) -> np.ndarray:
    n = eigenvalues.size
    if callable(keep):
        mask = np.asarray(keep(eigenvalues), dtype=bool)
        if mask.shape != (n,):
            raise CaseError(
                f"keep returned shape {mask.shape}; a boolean mask of shape ({n},) is required"
            )
        # A real model needs conjugate pairs kept or dropped together.
        partner = np.argmin(np.abs(eigenvalues[:, None] - eigenvalues.conj()[None, :]), axis=1)
        if np.any(mask != mask[partner]):
            raise CaseError("keep selects one member of a complex-conjugate pair; select both")
        return mask
    if not (isinstance(keep, int | np.integer) and 1 <= keep <= n):
        raise CaseError(
            f"keep = {keep!r} is not allowed; give a count in 1..{n} or a predicate on eigenvalues"
        )
    # Least stable first: largest |z| (discrete) or largest Re s (continuous).
    key = np.abs(eigenvalues) if discrete else eigenvalues.real
    order = np.argsort(-key, kind="stable")
    sorted_key = key[order]
    if keep == n:
        return np.ones(n, dtype=bool)
    threshold_high, threshold_low = sorted_key[keep - 1], sorted_key[keep]
    scale = max(abs(threshold_high), abs(threshold_low), 1e-300)
    if threshold_high - threshold_low <= _TIE_RTOL * scale:
        # A tie at the cut (a conjugate pair or a repeated eigenvalue): keep it whole.
        return key >= threshold_low - _TIE_RTOL * scale
    return key > 0.5 * (threshold_high + threshold_low)


def modal_truncation(
    sys: ct.StateSpace,
    keep: int | Callable[[np.ndarray], np.ndarray],
    *,
    match_dc: bool = False,
) -> ReductionResult:
    """Keep selected eigenvalues of a system through a decoupled real Schur (modal) form.

    Parameters
    ----------
    sys : control.StateSpace
        System to reduce, discrete or continuous, stable or not.
    keep : int or callable
        An integer ``k``: keep the ``k`` least stable eigenvalues (largest ``|z|`` for a
        discrete system, largest ``Re s`` for a continuous one; a conjugate pair or tie
        split by the count is kept whole, so the order may be ``k + 1``). A callable:
        ``keep(eigenvalues (n,) complex) -> bool mask (n,)``, closed under conjugation.
    match_dc : bool
        Residualise the discarded part so that the static gain is unchanged
        (``G_r(1) = G(1)`` discrete, ``G_r(0) = G(0)`` continuous).

    Returns
    -------
    ReductionResult
        The reduced system (retained states in real Schur form) and the discarded eigenvalues.

    Notes
    -----
    The decoupling Sylvester equation is ill-conditioned when kept and discarded eigenvalues
    nearly coincide; choose the cut where the spectrum has a gap.
    """
    sys = _check_statespace(sys)
    discrete = is_discrete(sys)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    eigenvalues = np.linalg.eigvals(A)
    mask = _keep_mask(eigenvalues, keep, discrete)
    n_keep = int(np.count_nonzero(mask))
    n_unstable = int(np.count_nonzero(_unstable_mask(eigenvalues[mask], discrete)))
    if n_keep == 0:
        raise CaseError("keep selects no eigenvalue; keep at least one")

    def result(matrices, discarded) -> ReductionResult:
        return ReductionResult(
            system=_rebuild(sys, *matrices, "modal"),
            method="modal",
            hankel_singular_values=np.empty(0),
            error_bound=math.nan,
            n_unstable=n_unstable,
            discarded_eigenvalues=discarded,
        )

    if n_keep == A.shape[0]:
        return result((A, B, C, D), np.empty(0, dtype=complex))

    def select(re, im):
        return bool(mask[np.argmin(np.abs(eigenvalues - complex(re, im)))])

    T, Z, sdim = scipy.linalg.schur(A, output="real", sort=select)
    if sdim != n_keep:
        raise SolverError(
            f"ordered Schur form kept {sdim} eigenvalues instead of {n_keep}; the selected and "
            "discarded eigenvalues are too close to separate"
        )
    k = n_keep
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    # T11 X - X T22 = -T12 decouples the kept block (scipy: A X + X B = Q).
    X = scipy.linalg.solve_sylvester(T11, -T22, -T12)
    if not np.all(np.isfinite(X)):
        raise SolverError("the kept and discarded eigenvalues could not be decoupled")
    Bw, Cw = Z.T @ B, C @ Z
    B1 = Bw[:k] - X @ Bw[k:]
    C1 = Cw[:, :k]
    D_r = D.copy()
    if match_dc:
        B2 = Bw[k:]
        C2 = Cw[:, :k] @ X + Cw[:, k:]
        n2 = T22.shape[0]
        static = np.eye(n2) - T22 if discrete else -T22
        if np.linalg.cond(static) > 1e12:
            boundary = "z = 1" if discrete else "s = 0"
            raise CaseError(
                f"match_dc = True needs the discarded eigenvalues away from {boundary}; "
                "keep those modes or use match_dc = False"
            )
        D_r = D + C2 @ np.linalg.solve(static, B2)
    return result((T11, B1, C1, D_r), np.linalg.eigvals(T22))
