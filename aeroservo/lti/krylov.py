r"""Rational Krylov pre-reduction of a large discrete model whose state is mostly shift registers.

A UVLM model at a short time step has thousands of states, nearly all of them wake rows
that copy their neighbour each step (:func:`aeroservo.lti.frequency.copy_chains`: on the
Goland wing at 124 m/s, 5718 states of which 5605 are copies and 113 kept). A dense
balanced truncation of it (SLICOT ``AB09MD``: a real Schur form and two Lyapunov solves,
``O(n^3)``) took more than 20 CPU minutes for that one model. The copy chains make the
resolvent cheap instead: with ``S(z)`` the kept states' ``n_p x n_p`` matrix (the copies
eliminated exactly),

.. math::  (zI - A)^{-1} B = \begin{bmatrix} S(z)^{-1} B_p \\
           z^{-d_i} \, [S(z)^{-1} B_p]_{h(i)} \end{bmatrix},

one small LU per frequency. :func:`chain_krylov_prereduction` projects the model onto the
span of these columns at points ``z_k = exp(j omega_k dt)`` on the unit circle
(orthonormal basis ``V``, ``A_r = V^T A V``): a one-sided projection interpolates the
transfer function at every point, ``G_r(z_k) = G(z_k)``. The points are chosen greedily: a
first geometric set from the Nyquist frequency down, then, round after round, the local
maxima of the error on a dense test grid (4001 frequencies, the full model's response
exact there, :class:`~aeroservo.lti.frequency.ChainResponse`), until the largest error is
below ``tol`` times the model's peak gain (the H-infinity norm on the grid).

A one-sided projection does not preserve stability: the projected matrix may carry
eigenvalues outside the unit circle that the model does not have (measured on Goland: seven
such, up to ``|z| = 6.7``, with residues too small to show in the response). Each
eigenvalue of ``A_r`` on or outside the circle is therefore tested as an eigenpair of the
full model, ``||A V y - lambda V y|| <= 1e-6 |lambda| ||V y||``; those that fail are removed
by an ordered real Schur form and a block-diagonalising Sylvester solve (modal truncation of
the spurious block only), and the error is measured again after the removal. The kept
unstable count is checked against the full model's own, counted by the argument principle
on the unit circle (:meth:`ChainResponse.characteristic_phase`, unwrapped on a fine grid).
Any failure (no convergence, a count that disagrees, too few copies) returns ``None``: the
caller then reduces the full model densely, as before.

What this is and is not: the pre-reduced model matches the full one to the *measured* error
on the test grid (not an a-priori bound: a narrow resonance between grid points could be
missed, though every eigenvalue of the projection near the circle is an interpolation
neighbour of a grid point); the design chain certifies every law on the full-order models
anyway (:mod:`aeroservo.design.certificate`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg
import scipy.sparse

from aeroservo.lti.frequency import CHAIN_SHARE, ChainResponse, SchurResponse, copy_chains

__all__ = ["KrylovPrereduction", "chain_krylov_prereduction"]

#: frequencies of the dense test grid on which the error is measured (geometric from
#: 1e-5 x the Nyquist frequency, plus zero)
TEST_GRID_POINTS = 4001
#: first round's interpolation points (geometric, plus zero)
FIRST_POINTS = 40
#: new points per round (the error's largest local maxima)
POINTS_PER_ROUND = 20
#: rounds before giving up (returns None)
MAX_ROUNDS = 15
#: relative eigen-residual below which an eigenpair of the projection is one of the model's
EIGENPAIR_TOL = 1e-6
#: frequencies on which the full model's unstable count is wound (argument principle)
WINDING_POINTS = 40001


@dataclasses.dataclass(frozen=True)
class KrylovPrereduction:
    """A projected model and what was measured of it.

    Attributes
    ----------
    A, B, C, D : ndarray
        The pre-reduced model, shapes (r, r), (r, m), (p, r), (p, m).
    order : int
        ``r``.
    relative_error : float
        ``max_k sigma_max(G(z_k) - G_r(z_k)) / max_k sigma_max(G(z_k))`` on the test grid.
    peak_gain : float
        ``max_k sigma_max(G(z_k))`` on the test grid (the model's units).
    n_unstable : int
        Eigenvalues on or outside the unit circle, verified eigenpairs of the model, equal
        to the model's own count by the argument principle.
    spurious_removed : int
        Eigenvalues of the projection outside the circle that were not the model's, removed.
    rounds : int
        Greedy rounds taken.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    order: int
    relative_error: float
    peak_gain: float
    n_unstable: int
    spurious_removed: int
    rounds: int

    def to_json(self) -> dict:
        """The measurements, JSON-compatible."""
        return {
            "order": self.order,
            "relative_error": self.relative_error,
            "peak_gain": self.peak_gain,
            "n_unstable": self.n_unstable,
            "spurious_removed": self.spurious_removed,
            "rounds": self.rounds,
        }


class _ChainResolvent:
    """``(zI - A)^{-1} B`` of every state by the copy chains' elimination."""

    def __init__(self, A, B):
        n = A.shape[0]
        copies, heads, depths = copy_chains(A, B)
        others = np.setdiff1d(np.arange(n), np.concatenate([copies, heads]))
        self.kept = np.concatenate([np.unique(heads), others])
        position = np.full(n, -1)
        position[self.kept] = np.arange(self.kept.size)
        self.copies, self.depths = copies, depths.astype(float)
        self.head_position = position[heads]
        self.App = A[np.ix_(self.kept, self.kept)]
        self.Apc = A[np.ix_(self.kept, copies)]
        self.Bp = B[self.kept].astype(complex)
        n_p = self.kept.size
        self._E = scipy.sparse.csr_matrix(
            (np.ones(copies.size), (self.head_position, np.arange(copies.size))),
            shape=(n_p, copies.size),
        )
        self.n, self.m = n, B.shape[1]

    def __call__(self, z: complex) -> np.ndarray:
        w = z ** (-self.depths)
        S = z * np.eye(self.kept.size) - self.App - (self._E @ (self.Apc * w).T).T
        Xp = np.linalg.solve(S, self.Bp)
        X = np.zeros((self.n, self.m), complex)
        X[self.kept] = Xp
        X[self.copies] = w[:, None] * Xp[self.head_position]
        return X


def _basis(resolvent, dt: float, omegas, previous: np.ndarray, nyquist: float) -> np.ndarray:
    cols = [previous]
    for om in omegas:
        X = resolvent(complex(np.exp(1j * om * dt)))
        cols.append(X.real)
        if 0.0 < om < 0.999 * nyquist:
            cols.append(X.imag)
    K = np.hstack(cols)
    K = K / (np.linalg.norm(K, axis=0) + 1e-300)
    U, sv, _ = np.linalg.svd(K, full_matrices=False)
    return U[:, sv > 1e-12 * sv[0]]


def _sigma_max(G) -> np.ndarray:
    return np.linalg.norm(G, ord=2, axis=(1, 2))


def _remove_spurious(A_sparse, V, Ar, Br, Cr):
    """Drop the projection's eigenvalues outside the circle that are not the model's."""
    lam, Y = np.linalg.eig(Ar)
    spurious = []
    genuine = 0
    for i in np.flatnonzero(np.abs(lam) >= 1.0):
        v = V @ Y[:, i]
        scale = np.linalg.norm(v) * max(1.0, abs(lam[i]))
        if np.linalg.norm(A_sparse @ v - lam[i] * v) <= EIGENPAIR_TOL * scale:
            genuine += 1
        else:
            spurious.append(lam[i])
    if not spurious:
        return Ar, Br, Cr, genuine, 0
    bad = np.asarray(spurious)

    def keep(re, im=0.0):
        z = complex(re, im)
        return bool(np.all(np.abs(bad - z) > 1e-9 * (1.0 + np.abs(bad))))

    T, Z, k = scipy.linalg.schur(Ar, output="real", sort=keep)
    X = scipy.linalg.solve_sylvester(T[:k, :k], -T[k:, k:], -T[:k, k:])
    Bz, Cz = Z.T @ Br, Cr @ Z
    return T[:k, :k], Bz[:k] - X @ Bz[k:], Cz[:, :k], genuine, Ar.shape[0] - k


def _winding_count(response: ChainResponse, nyquist: float) -> int:
    phase = np.unwrap(response.characteristic_phase(np.linspace(0.0, nyquist, WINDING_POINTS)))
    return int(round(-(phase[-1] - phase[0]) / math.pi))


def chain_krylov_prereduction(A, B, C, D, dt_s: float, tol: float = 1e-5):
    """Project a shift-register-dominated discrete model onto a rational Krylov space.

    See the module notes for the method, its checks and its limits.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (p, n)
    D : ndarray, shape (p, m)
    dt_s : float
        Sample time [s].
    tol : float
        Largest allowed error on the test grid relative to the peak gain.

    Returns
    -------
    KrylovPrereduction or None
        None when fewer than :data:`~aeroservo.lti.frequency.CHAIN_SHARE` of the states are
        copies, when the rounds do not reach ``tol``, or when the unstable counts disagree.

    Examples
    --------
    A first-order head fed back through a 100-step delay line (101 states, 100 copies), then
    the same with a head pole of 0.8, which makes the loop unstable (one root outside):

    >>> import numpy as np
    >>> from aeroservo.lti.krylov import chain_krylov_prereduction
    >>> n = 101
    >>> A = np.zeros((n, n)); A[np.arange(1, n), np.arange(n - 1)] = 1.0   # the copies
    >>> A[0, 0] = 0.3; A[0, 1:] = 0.1 * 0.8 ** np.arange(n - 1)       # the head's row
    >>> B = np.zeros((n, 1)); B[0, 0] = 1.0
    >>> C = np.zeros((1, n)); C[0, 0] = 1.0
    >>> red = chain_krylov_prereduction(A, B, C, np.zeros((1, 1)), 0.01)
    >>> red.order < n, red.relative_error <= 1e-5, red.n_unstable
    (True, True, 0)
    >>> A[0, 0] = 0.8
    >>> chain_krylov_prereduction(A, B, C, np.zeros((1, 1)), 0.01).n_unstable
    1
    """
    A = np.asarray(A, dtype=float)
    B, C, D = (np.asarray(M, dtype=float) for M in (B, C, D))
    n = A.shape[0]
    if n == 0 or copy_chains(A, B)[0].size < CHAIN_SHARE * n:
        return None
    nyquist = math.pi / dt_s
    grid = np.concatenate([[0.0], np.geomspace(1e-5 * nyquist, nyquist, TEST_GRID_POINTS - 1)])
    full = ChainResponse(A, B, C, D, dt_s)
    G = full(grid)
    peak = float(_sigma_max(G).max())
    if not peak > 0.0:
        return None
    A_sparse = scipy.sparse.csr_matrix(A)
    resolvent = _ChainResolvent(A, B)
    points = np.concatenate([[0.0], np.geomspace(1e-4 * nyquist, nyquist, FIRST_POINTS - 1)])
    V = np.zeros((n, 0))
    rounds = 0
    while rounds < MAX_ROUNDS:
        rounds += 1
        V = _basis(resolvent, dt_s, points, V, nyquist)
        Ar, Br, Cr = V.T @ (A_sparse @ V), V.T @ B, C @ V
        err = _sigma_max(G - SchurResponse(Ar, Br, Cr, D, dt_s)(grid)) / peak
        if err.max() <= tol:
            break
        inner = np.flatnonzero((err[1:-1] >= err[:-2]) & (err[1:-1] >= err[2:])) + 1
        worst = inner[np.argsort(err[inner])[::-1][:POINTS_PER_ROUND]]
        points = grid[worst] if worst.size else grid[[int(np.argmax(err))]]
    if err.max() > tol:
        return None
    Ar, Br, Cr, n_unstable, removed = _remove_spurious(A_sparse, V, Ar, Br, Cr)
    err = _sigma_max(G - SchurResponse(Ar, Br, Cr, D, dt_s)(grid)) / peak
    if err.max() > tol or n_unstable != _winding_count(full, nyquist):
        return None
    return KrylovPrereduction(
        A=Ar,
        B=Br,
        C=Cr,
        D=D,
        order=int(Ar.shape[0]),
        relative_error=float(err.max()),
        peak_gain=peak,
        n_unstable=n_unstable,
        spurious_removed=int(removed),
        rounds=rounds,
    )
