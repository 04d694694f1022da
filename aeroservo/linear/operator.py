r"""The linear model's state matrix as a sparse operator, and its aeroelastic eigenvalues.

The state of the finite-difference model (:mod:`aeroservo.linear.linearize`) is mostly a
shift register: the wake rows r >= 1 copy row r - 1 at each step, and the near-wake history
copies the previous coordinates. Only the rows of the structure, of the shed row, of the
bound circulation and of the held load are dense, so ``A`` is stored as a
``scipy.sparse.csr_array`` (about (n_q + n_edge + n_bound) x n_states entries instead of
n_states^2: at a 16 x 32 lattice with a 10-chord wake 4.9e6 instead of 7.1e7).

The aeroelastic eigenvalues are found by shift-invert Arnoldi (ARPACK through
``scipy.sparse.linalg.eigs``) about ``exp(i omega dt)`` for each in-vacuo frequency ``omega``.
Each Arnoldi step solves ``(A - sigma I) x = b``; the shift rows are eliminated by a forward
recurrence and the rest is a dense Schur complement of the ~n_bound other states
(:class:`ShiftInvert`), so a solve costs one pass over the dense rows of ``A``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

__all__ = ["ShiftInvert", "StateLayout", "structural_modes"]


@dataclasses.dataclass(frozen=True)
class StateLayout:
    """Where each group of states sits in the state vector.

    ``x = [q, qdot, wake rings (row-major, youngest row first), bound rings of the previous
    step, beta_prev (absent without an aileron), load_prev, q_hist rows]``.
    """

    n_q: int
    n_rows: int
    n_edge: int
    n_bound: int
    n_hist: int = 0
    n_beta: int = 1

    @property
    def n_y(self) -> int:
        """Structural states ``q, qdot``."""
        return 2 * self.n_q

    @property
    def n_wake(self) -> int:
        """Wake ring circulations."""
        return self.n_rows * self.n_edge

    @property
    def wake(self) -> slice:
        return slice(self.n_y, self.n_y + self.n_wake)

    @property
    def bound(self) -> slice:
        s = self.n_y + self.n_wake
        return slice(s, s + self.n_bound)

    @property
    def beta_prev(self) -> slice:
        """The previous aileron deflection (empty slice for a wing without an aileron)."""
        s = self.bound.stop
        return slice(s, s + self.n_beta)

    @property
    def load_prev(self) -> slice:
        s = self.beta_prev.stop
        return slice(s, s + self.n_q)

    @property
    def q_hist(self) -> slice:
        s = self.load_prev.stop
        return slice(s, s + self.n_hist * self.n_q)

    @property
    def n_states(self) -> int:
        return self.q_hist.stop

    def shifted_wake(self) -> np.ndarray:
        """Indices of the wake rows r >= 1 (the states that only copy row r - 1)."""
        return np.arange(self.wake.start + self.n_edge, self.wake.stop)


class ShiftInvert:
    """Solves ``(A - sigma I) x = b`` for a sparse ``A`` whose wake rows r >= 1 are a shift.

    The shifted rows' block of ``A - sigma I`` is block lower-bidiagonal (``-sigma`` on the
    diagonal, the identity below it), so it is eliminated by a forward recurrence; what remains
    is a dense Schur complement on the other states (structure, shed row, bound circulation,
    held load, history). If the rows are not an exact shift (a model read from elsewhere) the
    solve falls back to a sparse LU of the whole matrix (``scipy.sparse.linalg.splu``).

    Parameters
    ----------
    A : scipy.sparse array or ndarray, shape (n, n)
    layout : StateLayout
    """

    def __init__(self, A, layout: StateLayout):
        A = scipy.sparse.csr_array(A)
        n = A.shape[0]
        ne = layout.n_edge
        q_idx = layout.shifted_wake()
        self.n, self.ne, self.A = n, ne, A
        self.n_shift_rows = layout.n_rows - 1
        self.structured = self.n_shift_rows > 0 and self._is_shift(A, q_idx, ne)
        if not self.structured:
            return
        p_idx = np.setdiff1d(np.arange(n), q_idx)
        Ap = A[p_idx]
        self.p_idx, self.q_idx = p_idx, q_idx
        self.App = Ap[:, p_idx].toarray()
        self.Apq = np.asarray(Ap[:, q_idx].toarray(), order="C")  # real: half the traffic
        # wake row 1 copies row 0, which is among the kept states
        self.row0_in_p = np.searchsorted(p_idx, np.arange(layout.wake.start, q_idx[0]))

    @staticmethod
    def _is_shift(A, q_idx, ne) -> bool:
        rows = A[q_idx]
        rows.sum_duplicates()
        rows.eliminate_zeros()
        if rows.nnz != q_idx.size:
            return False
        cols = rows.indices
        return bool(np.array_equal(cols, q_idx - ne) and np.all(rows.data == 1.0))

    def _solve_shift(self, b: np.ndarray, sigma: complex) -> np.ndarray:
        """x with ``x_{r-1} - sigma x_r = b_r`` (x_{-1} = 0), b of shape (R * ne, m)."""
        R, ne = self.n_shift_rows, self.ne
        b = b.reshape(R, ne, -1)
        if abs(abs(sigma) - 1.0) < 1e-9:
            # |sigma| = 1: x_r = -sigma^-(r+1) sum_{k<=r} sigma^k b_k, a stable running sum
            k = np.arange(R)
            up = sigma**k
            x = -np.cumsum(b * up[:, None, None], axis=0) * (1.0 / (sigma * up))[:, None, None]
        else:
            x = np.empty_like(b, dtype=complex)
            prev = np.zeros_like(b[0], dtype=complex)
            for r in range(R):
                prev = (prev - b[r]) / sigma
                x[r] = prev
        return x.reshape(R * ne, -1)

    def _apq(self, v: np.ndarray) -> np.ndarray:
        """``A_pq @ v`` for complex v, with the real ``A_pq`` read once."""
        m = v.shape[1]
        out = self.Apq @ np.concatenate([v.real, v.imag], axis=1)
        return out[:, :m] + 1j * out[:, m:]

    def operator(self, sigma: complex) -> scipy.sparse.linalg.LinearOperator:
        """``(A - sigma I)^-1`` as a LinearOperator (for ARPACK's shift-invert mode)."""
        n = self.n
        if not self.structured:
            eye = scipy.sparse.identity(n, dtype=complex, format="csc")
            lu = scipy.sparse.linalg.splu((self.A.astype(complex) - sigma * eye).tocsc())
            return scipy.sparse.linalg.LinearOperator(
                (n, n),
                matvec=lambda b: lu.solve(np.asarray(b, dtype=complex).ravel()),
                dtype=complex,
            )
        ne = self.ne
        aqp = np.zeros((self.n_shift_rows * ne, ne), dtype=complex)
        aqp[:ne] = np.eye(ne)  # wake row 1 reads row 0
        schur = self.App - sigma * np.eye(self.App.shape[0])
        schur = schur.astype(complex)
        schur[:, self.row0_in_p] -= self._apq(self._solve_shift(aqp, sigma))
        lu = scipy.linalg.lu_factor(schur, check_finite=False)
        p_idx, q_idx, row0 = self.p_idx, self.q_idx, self.row0_in_p

        def solve(b):
            b = np.asarray(b, dtype=complex).ravel()
            bp, bq = b[p_idx], b[q_idx]
            ninv_bq = self._solve_shift(bq[:, None], sigma)
            xp = scipy.linalg.lu_solve(lu, bp - self._apq(ninv_bq)[:, 0], check_finite=False)
            rhs = bq.copy()
            rhs[:ne] -= xp[row0]
            xq = self._solve_shift(rhs[:, None], sigma)[:, 0]
            x = np.empty(n, dtype=complex)
            x[p_idx], x[q_idx] = xp, xq
            return x

        return scipy.sparse.linalg.LinearOperator((n, n), matvec=solve, dtype=complex)


def structural_modes(A, layout: StateLayout, dt_s: float, omegas_rad_s, weights, n_modes=None):
    """The aeroelastic eigenvalues: one branch per structural coordinate.

    Shift-invert Arnoldi (6 eigenvalues) about ``exp(i omega dt)`` for each in-vacuo
    frequency; the candidates are deduplicated, and one is assigned to each generalised
    coordinate by the Hungarian method on the structural participation of the weighted
    eigenvector.

    Parameters
    ----------
    A : scipy.sparse array or ndarray, shape (n_states, n_states)
    layout : StateLayout
    dt_s : float
        Sample time [s].
    omegas_rad_s : array_like, shape (n_q,)
        In-vacuo natural frequencies (the shifts) [rad/s].
    weights : ndarray, shape (n_states,)
        State weights making the structural and circulation parts comparable.
    n_modes : int, optional
        Number of modes returned (default n_q).

    Returns
    -------
    z : ndarray, shape (n_modes,), complex
        Discrete eigenvalues, sorted by |ln z / dt|.
    vectors : ndarray, shape (n_states, n_modes), complex
        Unit eigenvectors.
    participation : ndarray, shape (n_modes,)
        Structural share of the weighted eigenvector [0, 1].
    """
    n_q = layout.n_q
    n_modes = n_q if n_modes is None else int(n_modes)
    solver = ShiftInvert(A, layout)
    cand_z: list[complex] = []
    cand_v: list[np.ndarray] = []
    for j, omega in enumerate(np.asarray(omegas_rad_s, dtype=float)):
        sigma = complex(np.exp(1j * omega * dt_s))
        # start from the in-vacuo mode (q_j = 1, qdot_j = i omega): the wanted eigenvector
        # is close to it, which shortens the Arnoldi iteration (the converged eigenvalues
        # are those nearest the shift whatever the start)
        v0 = np.zeros(A.shape[0], dtype=complex)
        v0[j % n_q] = 1.0
        v0[n_q + j % n_q] = 1j * omega
        v0 += 1e-3 * np.linalg.norm(v0) * _start_noise(A.shape[0])
        vals, vecs = scipy.sparse.linalg.eigs(
            solver.operator(sigma), k=6, which="LM", tol=1e-12, ncv=24, maxiter=5000, v0=v0
        )
        for nu, v in zip(vals, vecs.T, strict=True):
            cand_z.append(sigma + 1.0 / nu)
            cand_v.append(v)
    z_arr = np.array(cand_z)
    v_arr = np.array(cand_v).T
    keep: list[int] = []
    for i, z in enumerate(z_arr):
        if z.imag < -1e-12:
            continue
        if any(abs(z - z_arr[j]) < 1e-9 * max(1.0, abs(z)) for j in keep):
            continue
        keep.append(i)
    z_arr, v_arr = z_arr[keep], v_arr[:, keep]
    scaled = v_arr * np.asarray(weights)[:, None]
    ys = np.linalg.norm(scaled[: layout.n_y], axis=0)
    part = ys**2 / np.maximum(np.linalg.norm(scaled, axis=0) ** 2, 1e-300)
    qpart = np.abs(scaled[:n_q]) / np.maximum(np.linalg.norm(scaled[:n_q], axis=0), 1e-300)
    rows, cols = scipy.optimize.linear_sum_assignment(-(qpart * part[None, :]))
    chosen = cols[np.argsort(rows)]
    z_sel, v_sel, p_sel = z_arr[chosen], v_arr[:, chosen], part[chosen]
    s = np.log(z_sel.astype(complex)) / dt_s
    order = np.argsort(np.abs(s))[:n_modes]
    vecs = v_sel[:, order]
    return z_sel[order], vecs / np.linalg.norm(vecs, axis=0), p_sel[order]


def _start_noise(n: int) -> np.ndarray:
    """A fixed pseudo-random vector (reproducible starts that excite every state)."""
    rng = np.random.default_rng(12)
    return rng.standard_normal(n) + 1j * rng.standard_normal(n)


def state_weights(layout: StateLayout, op: dict) -> np.ndarray:
    """Weights making structural and circulation states comparable (for the participation).

    q in tip chords (bending) or tip radians (torsion); circulations as the equivalent
    incidence ``G / (pi V c)``; the copies (held load, history) do not count.
    """
    w = np.ones(layout.n_states)
    tip = np.abs(np.asarray(op["tip_shapes"], dtype=float))
    chord = float(op["root_chord_m"])
    w[: layout.n_q] = np.maximum(tip, 1e-3) / np.where(
        np.arange(layout.n_q) < op["n_bending"], chord, 1.0
    )
    w[layout.n_y :] = 1.0 / (math.pi * float(op["speed_m_s"]) * chord)
    w[layout.beta_prev] = 1.0
    w[layout.load_prev] = 0.0
    w[layout.q_hist] = 0.0
    return w
