r"""The linear model's state matrix as a sparse operator, and its aeroelastic eigenvalues.

The state of the finite-difference model (:mod:`aeroservo.linear.linearize`) is mostly a
shift register: the wake rows r >= 1 copy row r - 1 at each step, the near-wake history
copies the previous coordinates, and (second-order dG/dt) G_(k-2) copies G_(k-1). Only the
rows of the structure, of the shed row, of the bound circulation and of the held load are
dense, so ``A`` is stored as a ``scipy.sparse.csr_array`` (about (n_q + n_edge + n_bound) x
n_states entries instead of n_states^2: at a 16 x 32 lattice with a 10-chord wake 4.9e6
instead of 7.1e7).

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

__all__ = ["ARNOLDI_PASSES", "ShiftInvert", "StateLayout", "structural_modes"]


@dataclasses.dataclass(frozen=True)
class StateLayout:
    """Where each group of states sits in the state vector.

    ``x = [q, qdot, wake rings (row-major, youngest row first), bound rings of the previous
    step, bound rings two steps back (``circulation_rate = "bdf2"`` only), beta_prev (absent
    without an aileron), load_prev, q_hist rows]``. Each group after ``q, qdot`` is an
    attribute holding its slice of ``x`` (set on creation): ``wake``, ``bound``, ``bound2``
    (G_(k-2), a copy of ``bound`` one step on; empty with the backward dG/dt), ``beta_prev``
    (the previous aileron deflection; empty without an aileron), ``load_prev`` and ``q_hist``.
    """

    n_q: int
    n_rows: int
    n_edge: int
    n_bound: int
    n_hist: int = 0
    n_beta: int = 1
    #: Bound circulations two steps back, G_(k-2): n_bound with the second-order dG/dt
    #: (``bdf2``), 0 with the backward difference.
    n_bound2: int = 0

    def __post_init__(self):
        start = self.n_y
        for name, size in (
            ("wake", self.n_wake),
            ("bound", self.n_bound),
            ("bound2", self.n_bound2),
            ("beta_prev", self.n_beta),
            ("load_prev", self.n_q),
            ("q_hist", self.n_hist * self.n_q),
        ):
            object.__setattr__(self, name, slice(start, start + size))
            start += size

    @property
    def n_y(self) -> int:
        """Structural states ``q, qdot``."""
        return 2 * self.n_q

    @property
    def n_wake(self) -> int:
        """Wake ring circulations."""
        return self.n_rows * self.n_edge

    @property
    def n_states(self) -> int:
        """Length of the state vector."""
        return self.q_hist.stop

    def shifted_wake(self) -> np.ndarray:
        """Indices of the wake rows r >= 1 (the states that only copy row r - 1)."""
        return np.arange(self.wake.start + self.n_edge, self.wake.stop)


@dataclasses.dataclass(frozen=True)
class _Chain:
    """A shift register in the state: block 0 copies ``head``, block b copies block b - 1."""

    head: np.ndarray  # (m,) kept states that block 0 copies
    states: np.ndarray  # (R * m,) the chain's states, block after block
    m: int

    @property
    def R(self) -> int:
        return self.states.size // self.m

    def sources(self) -> np.ndarray:
        return np.concatenate([self.head, self.states[: -self.m]])


class ShiftInvert:
    """Solves ``(A - sigma I) x = b`` for a sparse ``A`` whose copy rows are shift registers.

    The wake rows r >= 1 copy row r - 1, the near-wake history copies the previous
    coordinates and G_(k-2) copies G_(k-1) (``bdf2``): each such chain's block of
    ``A - sigma I`` is block lower-bidiagonal
    (``-sigma`` on the diagonal, the identity below it) and is eliminated by a forward
    recurrence; what remains is a dense Schur complement on the other states (structure, shed
    row, bound circulation, beta_prev, held load). If no chain is an exact shift (a model read
    from elsewhere) the solve falls back to a sparse LU of the whole matrix
    (``scipy.sparse.linalg.splu``).

    Parameters
    ----------
    A : scipy.sparse array or ndarray, shape (n, n)
    layout : StateLayout
    """

    def __init__(self, A, layout: StateLayout):
        A = scipy.sparse.csr_array(A)
        n = A.shape[0]
        self.n, self.A = n, A
        chains = []
        ne = layout.n_edge
        if layout.n_rows > 1:
            head = np.arange(layout.wake.start, layout.wake.start + ne)
            chains.append(_Chain(head, layout.shifted_wake(), ne))
        if layout.n_hist:
            hist = np.arange(layout.q_hist.start, layout.q_hist.stop)
            chains.append(_Chain(np.arange(layout.n_q), hist, layout.n_q))
        if layout.n_bound2:
            # G_(k-2) copies G_(k-1): a one-block chain headed by the (dense) bound rows
            head = np.arange(layout.bound.start, layout.bound.stop)
            bound2 = np.arange(layout.bound2.start, layout.bound2.stop)
            chains.append(_Chain(head, bound2, layout.n_bound))
        self.chains = [c for c in chains if self._is_shift(A, c)]
        self.structured = bool(self.chains)
        if not self.structured:
            return
        q_idx = np.concatenate([c.states for c in self.chains])
        p_idx = np.setdiff1d(np.arange(n), q_idx)
        self.p_idx, self.q_idx = p_idx, q_idx
        bounds = np.cumsum([0] + [c.states.size for c in self.chains])
        self.parts = [slice(bounds[i], bounds[i + 1]) for i in range(len(self.chains))]
        self.head_in_p = [np.searchsorted(p_idx, c.head) for c in self.chains]
        Ap = A[p_idx]
        self.App = Ap[:, p_idx].toarray()
        Apq = Ap[:, q_idx].tocsr()
        # only some kept rows read the chains (structure, shed row, bound, held load); the
        # others are skipped in every product. Real: half the memory traffic.
        self.apq_rows = np.flatnonzero(np.diff(Apq.indptr) > 0)
        self.Apq = np.asarray(Apq[self.apq_rows].toarray(), order="C")

    @staticmethod
    def _is_shift(A, chain: _Chain) -> bool:
        rows = A[chain.states]
        rows.sum_duplicates()
        rows.eliminate_zeros()
        if rows.nnz != chain.states.size:
            return False
        return bool(np.array_equal(rows.indices, chain.sources()) and np.all(rows.data == 1.0))

    @staticmethod
    def _solve_shift(b: np.ndarray, sigma: complex, chain: _Chain) -> np.ndarray:
        """x with ``x_{r-1} - sigma x_r = b_r`` (x_{-1} = 0), b of shape (R * m, k)."""
        R, m = chain.R, chain.m
        b = b.reshape(R, m, -1)
        if abs(abs(sigma) - 1.0) < 1e-9:
            # |sigma| = 1: x_r = -sigma^-(r+1) sum_{k<=r} sigma^k b_k, a stable running sum
            up = sigma ** np.arange(R)
            x = -np.cumsum(b * up[:, None, None], axis=0) * (1.0 / (sigma * up))[:, None, None]
        else:
            x = np.empty_like(b, dtype=complex)
            prev = np.zeros_like(b[0], dtype=complex)
            for r in range(R):
                prev = (prev - b[r]) / sigma
                x[r] = prev
        return x.reshape(R * m, -1)

    def _solve_chains(self, bq: np.ndarray, sigma: complex) -> np.ndarray:
        out = np.empty(bq.shape, dtype=complex)
        for chain, part in zip(self.chains, self.parts, strict=True):
            out[part] = self._solve_shift(bq[part], sigma, chain)
        return out

    def _apq(self, v: np.ndarray) -> np.ndarray:
        """``A_pq @ v`` for complex v, shape (n_p, m), with the real ``A_pq`` read once."""
        m = v.shape[1]
        prod = self.Apq @ np.concatenate([v.real, v.imag], axis=1)
        out = np.zeros((self.App.shape[0], m), dtype=complex)
        out[self.apq_rows] = prod[:, :m] + 1j * prod[:, m:]
        return out

    def _schur(self, sigma: complex) -> np.ndarray:
        """``A_pp - sigma I - A_pq N^-1 A_qp``. A_qp feeds each chain's head into its block 0,
        so ``N^-1 A_qp`` is ``-sigma^-(b+1) I`` on block b: a weighted sum of A_pq's column
        blocks (no product with a (R m, m) matrix)."""
        schur = (self.App - sigma * np.eye(self.App.shape[0])).astype(complex)
        for chain, part, head in zip(self.chains, self.parts, self.head_in_p, strict=True):
            weights = -(sigma ** -(np.arange(chain.R) + 1.0))
            blocks = self.Apq[:, part].reshape(self.Apq.shape[0], chain.R, chain.m)
            schur[np.ix_(self.apq_rows, head)] -= np.einsum("prk,r->pk", blocks, weights)
        return schur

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
        lu = scipy.linalg.lu_factor(self._schur(sigma), check_finite=False)
        p_idx, q_idx = self.p_idx, self.q_idx

        def solve(b):
            b = np.asarray(b, dtype=complex).ravel()
            bp, bq = b[p_idx], b[q_idx][:, None]
            xp = scipy.linalg.lu_solve(
                lu, bp - self._apq(self._solve_chains(bq, sigma))[:, 0], check_finite=False
            )
            rhs = bq.copy()
            for chain, part, head in zip(self.chains, self.parts, self.head_in_p, strict=True):
                rhs[part.start : part.start + chain.m, 0] -= xp[head]
            x = np.empty(n, dtype=complex)
            x[p_idx], x[q_idx] = xp, self._solve_chains(rhs, sigma)[:, 0]
            return x

        return scipy.sparse.linalg.LinearOperator((n, n), matvec=solve, dtype=complex)


#: Eigenvalues sought about each shift: (k, ncv) of the first pass, and of the second pass
#: that runs when a branch was assigned the farthest of its shift's first-pass eigenvalues
#: (a wider window could hold a better one). The wanted eigenvalue is the nearest to its
#: shift in every model measured (16 x 32: the next one is 1.8-16x farther), so the first
#: pass settles it; k = 2 halves the shift-invert solves of k = 6 (228 vs 480 at 16 x 32),
#: with the same eigenvalues to 6e-11.
ARNOLDI_PASSES = ((2, 8), (6, 24))


def structural_modes(A, layout: StateLayout, dt_s: float, omegas_rad_s, weights, n_modes=None):
    """The aeroelastic eigenvalues: one branch per structural coordinate.

    Shift-invert Arnoldi about ``exp(i omega dt)`` for each in-vacuo frequency (the
    eigenvalues nearest each shift, :data:`ARNOLDI_PASSES`); the candidates are
    deduplicated, and one is assigned to each generalised coordinate by the Hungarian method
    on the structural participation of the weighted eigenvector.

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
    for k, ncv in ARNOLDI_PASSES:
        z_arr, v_arr, edge = _shift_candidates(solver, A, n_q, dt_s, omegas_rad_s, k, ncv)
        scaled = v_arr * np.asarray(weights)[:, None]
        ys = np.linalg.norm(scaled[: layout.n_y], axis=0)
        part = ys**2 / np.maximum(np.linalg.norm(scaled, axis=0) ** 2, 1e-300)
        qpart = np.abs(scaled[:n_q]) / np.maximum(np.linalg.norm(scaled[:n_q], axis=0), 1e-300)
        rows, cols = scipy.optimize.linear_sum_assignment(-(qpart * part[None, :]))
        chosen = cols[np.argsort(rows)]
        if chosen.size == n_q and not np.any(edge[chosen]):
            break
    z_sel, v_sel, p_sel = z_arr[chosen], v_arr[:, chosen], part[chosen]
    s = np.log(z_sel.astype(complex)) / dt_s
    order = np.argsort(np.abs(s))[:n_modes]
    vecs = v_sel[:, order]
    return z_sel[order], vecs / np.linalg.norm(vecs, axis=0), p_sel[order]


def _shift_candidates(solver, A, n_q, dt_s, omegas_rad_s, k, ncv):
    """The k eigenvalues nearest each shift, deduplicated: z, eigenvectors, and whether each
    is the farthest of its shift's k (of every shift that found it)."""
    cand_z: list[complex] = []
    cand_v: list[np.ndarray] = []
    cand_edge: list[bool] = []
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
            solver.operator(sigma), k=k, which="LM", tol=1e-12, ncv=ncv, maxiter=5000, v0=v0
        )
        far = np.argmin(np.abs(vals))  # |nu| = 1 / |z - sigma|: the smallest is the farthest
        for i, (nu, v) in enumerate(zip(vals, vecs.T, strict=True)):
            cand_z.append(sigma + 1.0 / nu)
            cand_v.append(v)
            cand_edge.append(i == far)
    z_arr = np.array(cand_z)
    edge = np.array(cand_edge)
    keep: list[int] = []
    for i, z in enumerate(z_arr):
        if z.imag < -1e-12:
            continue
        same = [j for j in keep if abs(z - z_arr[j]) < 1e-9 * max(1.0, abs(z))]
        if same:  # found again: an edge only if it was the farthest of every shift
            edge[same[0]] &= edge[i]
            continue
        keep.append(i)
    return z_arr[keep], np.array(cand_v).T[:, keep], edge[keep]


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
    w[layout.bound2] = 0.0  # G_(k-2), a copy of the bound block one step on
    w[layout.load_prev] = 0.0
    w[layout.q_hist] = 0.0
    return w
