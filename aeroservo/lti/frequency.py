r"""Frequency responses of large discrete systems from one complex Schur form.

``G(z) = C (zI - A)^{-1} B + D`` on the unit circle ``z = exp(j omega dt)``. The complex
Schur form ``A = Z T Z^H`` (``T`` upper triangular, ``Z`` unitary; backward stable and valid
for defective matrices such as a wake's shift register, unlike an eigenvector basis) is
computed once; each frequency is then a back substitution with the triangular matrix shifted
by ``z`` on its diagonal,

.. math::  G(z) = (C Z) (zI - T)^{-1} (Z^H B) + D,

``O(n^2)`` per frequency instead of the ``O(n^3)`` of a dense solve. python-control computes
the same with SLICOT TB05AD, but passes (and copies) the whole ``A`` on every frequency:
about 10 ms per frequency at ``n = 1100`` against ~0.5 ms here. The kernel substitutes
column-wise (the Fortran-ordered ``T`` is streamed once per block of frequencies) and runs
the blocks in parallel (numba).

The disk margin of a SISO loop (skew 0, the balanced sensitivity ``S - 1/2``) from the same
frequency response: :func:`disk_margins_from_response` (tested equal to
``control.disk_margins`` on state-space loops).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.linalg

from aeroservo.errors import ArgumentError

__all__ = [
    "KERNELS",
    "ChainResponse",
    "SchurResponse",
    "copy_chains",
    "disk_margins_from_response",
    "plant_response",
]

#: Frequencies substituted together (one pass over ``T`` per block).
_BLOCK = 8
_zgetrf, _zgetrs = scipy.linalg.lapack.get_lapack_funcs(("getrf", "getrs"), dtype=complex)


@numba.njit(parallel=True, cache=True)
def _shifted_back_substitution(T, Bt, Ct, z):  # pragma: no cover - compiled
    """``Ct (z_f I - T)^{-1} Bt`` for every ``z_f``; shapes (n,n) F-order, (n,m), (p,n), (nf,)."""
    n = T.shape[0]
    m = Bt.shape[1]
    p = Ct.shape[0]
    nf = z.size
    out = np.zeros((nf, p, m), dtype=np.complex128)
    n_blocks = (nf + _BLOCK - 1) // _BLOCK
    for blk in numba.prange(n_blocks):
        f0 = blk * _BLOCK
        f1 = min(nf, f0 + _BLOCK)
        nb = f1 - f0
        for col in range(m):
            x = np.empty((n, nb), dtype=np.complex128)
            for i in range(n):
                for f in range(nb):
                    x[i, f] = Bt[i, col]
            # (zI - T) x = b, upper triangular: x_j = b_j / (z - T_jj), then
            # b_i -= (-T_ij) x_j for i < j (column j of T is contiguous in F order)
            for j in range(n - 1, -1, -1):
                for f in range(nb):
                    x[j, f] = x[j, f] / (z[f0 + f] - T[j, j])
                for i in range(j):
                    t = T[i, j]
                    if t != 0.0:
                        for f in range(nb):
                            x[i, f] += t * x[j, f]
            for r in range(p):
                for f in range(nb):
                    acc = 0.0j
                    for i in range(n):
                        acc += Ct[r, i] * x[i, f]
                    out[f0 + f, r, col] = acc
    return out


_C2 = numba.complex128[:, ::1]
#: The cached kernel and the argument types :class:`SchurResponse` calls it with (one
#: signature): ``aeroservo compile`` compiles it ahead (:func:`aeroservo.kernels.compile_kernels`).
KERNELS = {
    "shifted_back_substitution": (
        _shifted_back_substitution,
        ((numba.complex128[::1, :], _C2, _C2, numba.complex128[::1]),),
    ),
}


def _checked(A, B, C, D, dt_s: float):
    """``A, B, C, D`` as float arrays of consistent shapes; a sample time > 0 and finite
    entries required."""
    D = np.atleast_2d(np.asarray(D, dtype=float))
    A = np.asarray(A, dtype=float)
    n = A.shape[0] if A.size else 0
    A = A.reshape(n, n)
    B = np.asarray(B, dtype=float).reshape(n, D.shape[1])
    C = np.asarray(C, dtype=float).reshape(D.shape[0], n)
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ArgumentError(f"dt_s = {dt_s}: a discrete system needs a sample time > 0 s")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))):
        raise ArgumentError("A, B, C must be finite")
    return A, B, C, D


class SchurResponse:
    """Frequency response of a discrete system, many frequencies from one Schur form.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    C : ndarray, shape (p, n)
    D : ndarray, shape (p, m)
    dt_s : float
        Sample time [s] (> 0).

    Examples
    --------
    >>> import numpy as np
    >>> r = SchurResponse(np.array([[0.5]]), np.array([[1.0]]), np.array([[1.0]]),
    ...                   np.array([[0.0]]), 0.1)
    >>> complex(r(np.array([0.0]))[0, 0, 0])  # 1 / (1 - 0.5)
    (2+0j)
    """

    def __init__(self, A, B, C, D, dt_s: float):
        A, B, C, D = _checked(A, B, C, D, dt_s)
        n = A.shape[0]
        self.dt_s = float(dt_s)
        self.D = D
        if n:
            # real Schur then its complex form: half the time of a complex Schur of A
            T, Z = scipy.linalg.rsf2csf(*scipy.linalg.schur(A, output="real"))
            self._T = np.asfortranarray(T)
            self._Bt = np.ascontiguousarray(Z.conj().T @ B)
            self._Ct = np.ascontiguousarray(C @ Z)
        else:
            self._T = None

    @property
    def schur_eigenvalues(self) -> np.ndarray:
        """The eigenvalues of ``A`` (the diagonal of ``T``), shape (n,)."""
        return np.zeros(0, complex) if self._T is None else np.diag(self._T).copy()

    @property
    def n_states(self) -> int:
        return 0 if self._T is None else int(self._T.shape[0])

    @property
    def n_kept(self) -> int:
        """Order of ``S(z) = zI - T`` (all states; see :meth:`characteristic_phase`)."""
        return self.n_states

    def __call__(self, omega_rad_s) -> np.ndarray:
        """``G(exp(j omega dt))``, shape (n_omega, p, m), complex."""
        om = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        if self._T is None:
            return np.broadcast_to(self.D.astype(complex), (om.size, *self.D.shape)).copy()
        z = np.exp(1j * om * self.dt_s)
        return _shifted_back_substitution(self._T, self._Bt, self._Ct, z) + self.D

    def evaluate(self, omega_rad_s, with_phase: bool = True):
        """``(G(exp(j omega dt)) (n_omega, p, m), arg det(zI - A) (n_omega,))``; the phase
        is None unless ``with_phase``."""
        G = self(omega_rad_s)
        return G, (self.characteristic_phase(omega_rad_s) if with_phase else None)

    def characteristic_phase(self, omega_rad_s) -> np.ndarray:
        """``arg (det(zI - A) / z^n) = sum_i arg(1 - lambda_i / z)`` at ``z = exp(j omega dt)``
        [rad] (modulo 2 pi), shape (n_omega,). An eigenvalue inside the unit circle adds a
        term that never winds (``Re(1 - lambda/z) > 0``), one outside winds once clockwise:
        over ``omega`` from 0 to the Nyquist frequency the phase changes by ``-pi`` times
        the eigenvalues outside the circle."""
        om = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        lam = self.schur_eigenvalues
        z = np.exp(1j * om * self.dt_s)
        return np.sum(np.angle(1.0 - lam[None, :] / z[:, None]), axis=1) if lam.size else 0 * om


def copy_chains(A, B=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shift-register ("copy") states of ``x+ = A x + B u`` and the kept state each
    copies, ``depth`` steps back.

    A copy state's row of ``A`` holds a single 1 (``x_i+ = x_src``) and its row of ``B`` is
    zero; following ``src`` from a copy state reaches a kept state (its head) after
    ``depth`` steps, so ``x_i = z^-depth x_head`` in the frequency domain. Copies in a
    cycle (no kept head) count as kept.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m), optional

    Returns
    -------
    copies, heads, depths : ndarray of int, shape (n_copies,)

    Examples
    --------
    A state and its two delayed copies: ``x1+ = x0``, ``x2+ = x1``.

    >>> import numpy as np
    >>> from aeroservo.lti.frequency import copy_chains
    >>> A = np.array([[0.5, 0.0, 0.2], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    >>> [c.tolist() for c in copy_chains(A)]
    [[1, 2], [0, 0], [1, 2]]
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    nz = A != 0.0
    rows = np.flatnonzero(nz.sum(axis=1) == 1)
    src = np.argmax(nz[rows], axis=1) if rows.size else rows
    ok = A[rows, src] == 1.0
    if B is not None:
        ok &= ~np.any(np.asarray(B, dtype=float).reshape(n, -1)[rows] != 0.0, axis=1)
    rows, src = rows[ok], src[ok]
    is_copy = np.zeros(n, dtype=bool)
    is_copy[rows] = True
    source = np.full(n, -1)
    source[rows] = src
    head, depth = np.arange(n), np.zeros(n, dtype=int)
    resolved = ~is_copy
    for _ in range(n + 1):
        todo = np.flatnonzero(~resolved)
        ready = todo[resolved[source[todo]]]
        if ready.size == 0:
            break
        head[ready], depth[ready] = head[source[ready]], depth[source[ready]] + 1
        resolved[ready] = True
    copies = np.flatnonzero(is_copy & resolved)  # a cycle never resolves: kept
    return copies, head[copies], depth[copies]


class ChainResponse:
    r"""Frequency response of a discrete system whose state is mostly shift registers.

    The copy rows (:func:`copy_chains`: ``x_i = z^-d_i x_h(i)``) are eliminated exactly;
    with ``p`` the kept states,

    .. math::  S(z) = zI - A_{pp} - \sum_i z^{-d_i} A_{p,i} e_{h(i)}^T, \qquad
               G(z) = C_{\mathrm{eff}}(z) S(z)^{-1} B_p + D,

    one LU of the ``n_p x n_p`` matrix ``S(z)`` per frequency and no factorisation of the
    whole ``A`` (the UVLM models: 1167 states, 114 kept). ``det(zI - A) = z^{n_copies}
    det S(z)`` gives the characteristic phase (the open-loop pole count by the argument
    principle). Same interface as :class:`SchurResponse`.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.5, 0.0, 0.2], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    >>> B, C, D = np.array([[1.0], [0.0], [0.0]]), np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 1))
    >>> g = ChainResponse(A, B, C, D, 0.1)(np.array([0.0]))[0, 0, 0]  # 1 / (1 - 0.5 - 0.2)
    >>> round(float(g.real), 12)
    3.333333333333
    """

    #: frequencies solved together (memory: block x n_p^2 complex; 32 keeps a block of the
    #: UVLM models' S(z), 3 MB, in cache: 0.42 ms per frequency against 0.61 at 128)
    block = 32

    def __init__(self, A, B, C, D, dt_s: float):
        A, B, C, D = _checked(A, B, C, D, dt_s)
        n = A.shape[0]
        copies, heads, depths = copy_chains(A, B)
        others = np.setdiff1d(np.arange(n), np.concatenate([copies, heads]))
        kept = np.concatenate([np.unique(heads), others])  # heads first: S's coupled columns
        position = np.full(n, -1)
        position[kept] = np.arange(kept.size)
        self.dt_s, self.D, self.n_states = float(dt_s), D, n
        self.n_copies = copies.size
        # the eigenvector of A from a null vector of S(z) (:meth:`eigenpair`): the kept
        # states' places, and each copy's head (its place among the kept) and depth
        self._kept = kept
        self._copies, self._copy_heads, self._copy_depths = copies, position[heads], depths
        self._App = A[np.ix_(kept, kept)]
        self._Bp = B[kept]
        self._Cp = C[:, kept]
        # what does not depend on z, built once: -A_pp and C_p as complex, B_p as complex
        self._S0 = -self._App.astype(complex)
        self._Bp_c = self._Bp.astype(complex)
        self._Cp_c = self._Cp.astype(complex)
        # S(z) - (zI - A_pp) = -sum_d z^-d M_d, M_d nonzero in the head columns only: the
        # entries (kept row, head) grouped by the depths at which they are nonzero, each group
        # one dense (entries, its depths) matrix, so a block of frequencies costs one product
        # per group with the powers z^-d (real and imaginary parts together), the zeros of
        # the wake's influence skipped (:func:`_coupling_groups`); C_eff likewise
        self._heads, h_index = np.unique(heads, return_inverse=True)
        self._depths = np.unique(depths)
        d_index = np.searchsorted(self._depths, depths)
        n_p, n_h, n_d = kept.size, self._heads.size, self._depths.size
        M = np.zeros((n_p, n_h, n_d))
        Cm = np.zeros((D.shape[0], n_h, n_d))
        np.add.at(M, (slice(None), h_index, d_index), A[np.ix_(kept, copies)])
        np.add.at(Cm, (slice(None), h_index, d_index), C[:, copies])
        # each group's entries as flat positions in S (n_p x n_p: row p, head column h)
        self._M_groups = [
            ((q // n_h) * n_p + q % n_h, cols, blk)
            for q, cols, blk in _coupling_groups(M.reshape(n_p * n_h, n_d))
        ]
        self._Cm = Cm.reshape(D.shape[0] * n_h, n_d)

    def _matrices(self, z):
        """``S(z)`` (nf, n_p, n_p) and ``C_eff(z)`` (nf, p, n_p) at the points ``z``."""
        n_p, n_h, nf = self._App.shape[0], self._heads.size, z.size
        S = np.broadcast_to(self._S0, (nf, n_p, n_p)).copy()
        S[:, np.arange(n_p), np.arange(n_p)] += z[:, None]
        Ceff = np.broadcast_to(self._Cp_c, (nf, *self._Cp.shape)).copy()
        if n_h:
            w = z[None, :] ** (-self._depths[:, None].astype(float))  # (n_depths, nf)
            w2 = np.concatenate([w.real, w.imag], axis=1)  # (n_depths, 2 nf)
            flat = S.reshape(nf, n_p * n_p)  # a view: each entry is in one group only
            for at, cols, block in self._M_groups:
                prod = (block @ w2[cols]).T
                flat[:, at] -= prod[:nf] + 1j * prod[nf:]
            prod = self._Cm @ w2
            out = (prod[:, :nf] + 1j * prod[:, nf:]).reshape(-1, n_h, nf)
            Ceff[:, :, :n_h] += np.moveaxis(out, -1, 0)
        return S, Ceff

    def _solve(self, z, with_phase: bool):
        """``(G (nf, p, m), arg det S (nf,) or None)`` at the points ``z`` (one block): one LU
        per frequency (LAPACK getrf/getrs of ``S^T``; its pivots and diagonal give
        ``det S = det S^T``)."""
        S, Ceff = self._matrices(z)
        Bp = self._Bp_c
        if not with_phase and z.size > 1:
            X = np.linalg.solve(S, np.broadcast_to(Bp, (z.size, *Bp.shape)))
            return Ceff @ X + self.D, None
        X = np.empty((z.size, *Bp.shape), dtype=complex)
        phase = np.empty(z.size) if with_phase else None
        swaps = np.arange(S.shape[1])  # scipy returns getrf's pivots 0-based
        for f in range(z.size):
            # S[f] is C-ordered: its transpose is Fortran-ordered (no copy); solve with it
            lu, piv, info = _zgetrf(S[f].T, overwrite_a=True)
            X[f] = _zgetrs(lu, piv, Bp, trans=1)[0]
            if with_phase:
                phase[f] = np.sum(np.angle(np.diag(lu))) + math.pi * np.count_nonzero(piv != swaps)
        return Ceff @ X + self.D, phase

    @property
    def n_kept(self) -> int:
        """Order of ``S(z)`` (the states that are not copies)."""
        return int(self._App.shape[0])

    def characteristic_matrices(self, z: complex) -> tuple[np.ndarray, np.ndarray]:
        """``S(z)`` and ``dS/dz = I + sum_d d z^(-d-1) M_d`` at one point ``z`` (n_p, n_p)."""
        z = complex(z)
        S = self._matrices(np.array([z]))[0][0]
        dS = np.eye(self.n_kept, dtype=complex)
        if self._heads.size:
            d = self._depths.astype(float)
            w = -d * z ** (-d - 1.0)  # d/dz of z^-d
            flat = dS.reshape(-1)
            for at, cols, block in self._M_groups:
                flat[at] -= block @ w[cols]
        return S, dS

    def full_vector(self, x_kept, z: complex) -> np.ndarray:
        """The state vector of ``x`` on the kept states at ``z``: each copy ``z^-d`` times its
        head (an eigenvector of ``A`` from a null vector of ``S(z)``), shape (n_states,)."""
        x = np.asarray(x_kept, dtype=complex)
        v = np.zeros(self.n_states, dtype=complex)
        v[self._kept] = x
        v[self._copies] = complex(z) ** (-self._copy_depths.astype(float)) * x[self._copy_heads]
        return v

    def eigenpair(self, z0: complex, v0, *, max_iterations: int = 30, rtol: float = 1e-13):
        """The eigenpair of ``A`` next to ``(z0, v0)``: Newton's method on the bordered
        system ``S(z) x = 0, u^H x = 1`` (``u`` the kept part of ``v0``; quadratic near a
        simple eigenvalue, Ruhe's nonlinear inverse iteration), one LU of the ``n_p``-order
        ``S(z)`` per step, no factorisation of ``A``.

        Parameters
        ----------
        z0 : complex
            Start, nonzero.
        v0 : ndarray, shape (n_states,)
            Start vector (e.g. a neighbouring system's eigenvector).
        max_iterations : int
        rtol : float
            Stop when a step moves ``z`` less than this relative.

        Returns
        -------
        (complex, ndarray (n_states,)) or None
            The eigenvalue and its unit eigenvector; None when Newton did not converge.

        Examples
        --------
        >>> import numpy as np
        >>> A = np.array([[0.5, 0.0, 0.2], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        >>> r = ChainResponse(A, np.zeros((3, 1)), np.zeros((1, 3)), np.zeros((1, 1)), 0.1)
        >>> z, v = r.eigenpair(0.8, np.ones(3))
        >>> bool(np.linalg.norm(A @ v - z * v) < 1e-12), round(abs(z), 6)
        (True, 0.807058)
        """
        x = np.asarray(v0, dtype=complex)[self._kept].copy()
        z = complex(z0)
        if not (np.linalg.norm(x) > 0 and z != 0 and np.isfinite(z)):
            return None
        u = x / np.vdot(x, x)
        for _ in range(max_iterations):
            S, dS = self.characteristic_matrices(z)
            try:
                y = np.linalg.solve(S, dS @ x)
            except np.linalg.LinAlgError:  # z is an eigenvalue to working precision
                break
            g = np.vdot(u, y)
            if not (np.isfinite(g) and g != 0):
                return None
            step = -1.0 / g
            z, x = z + step, y / g
            if not np.isfinite(z) or z == 0:
                return None
            if abs(step) <= rtol * abs(z):
                break
        else:
            return None
        v = self.full_vector(x, z)
        return z, v / np.linalg.norm(v)

    def evaluate(self, omega_rad_s, with_phase: bool = True):
        """``(G(exp(j omega dt)) (n_omega, p, m), characteristic phase (n_omega,))``; the
        phase (:meth:`characteristic_phase`) is None unless ``with_phase``."""
        om = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        z = np.exp(1j * om * self.dt_s)
        G = np.empty((om.size, *self.D.shape), dtype=complex)
        phase = np.empty(om.size) if with_phase else None
        for start in range(0, om.size, self.block):
            part = slice(start, start + self.block)
            G[part], ph = self._solve(z[part], with_phase)
            if with_phase:
                phase[part] = ph
        if with_phase:  # det(zI - A) / z^n = det S(z) / z^n_kept
            phase = np.angle(np.exp(1j * (phase - self.n_kept * om * self.dt_s)))
        return G, phase

    def __call__(self, omega_rad_s) -> np.ndarray:
        """``G(exp(j omega dt))``, shape (n_omega, p, m), complex."""
        return self.evaluate(omega_rad_s, with_phase=False)[0]

    def characteristic_phase(self, omega_rad_s) -> np.ndarray:
        """``arg (det(zI - A) / z^n)`` at ``z = exp(j omega dt)`` [rad] (modulo 2 pi),
        (n_omega,), from ``det(zI - A) = z^n_copies det S(z)`` (as
        :meth:`SchurResponse.characteristic_phase`: it changes by ``-pi`` times the
        eigenvalues outside the unit circle from omega = 0 to Nyquist)."""
        return self.evaluate(omega_rad_s)[1]


#: Coupling groups kept apart at most (:func:`_coupling_groups`); the rest share one.
_MAX_GROUPS = 8


def _coupling_groups(M):
    """``[(rows, depth columns, block)]``: the nonzero rows of ``M`` (n_rows, n_depths)
    grouped by the set of depths at which they are nonzero, ``block = M[rows][:, columns]``,
    so ``M @ w`` is the union of ``block @ w[columns]`` (exactly: only zero terms dropped).
    The :data:`_MAX_GROUPS` - 1 largest patterns get a group each, the others one group on
    the union of their depths."""
    nz = M != 0.0
    rows = np.flatnonzero(nz.any(axis=1))
    if rows.size == 0:
        return []
    keys: dict[bytes, int] = {}  # a row's pattern, packed to bytes -> its number
    inverse = np.array([keys.setdefault(k.tobytes(), len(keys)) for k in np.packbits(nz[rows], 1)])
    patterns = np.zeros((len(keys), M.shape[1]), dtype=bool)
    patterns[inverse] = nz[rows]
    sizes = np.bincount(inverse, minlength=patterns.shape[0]) * patterns.sum(axis=1)
    order = np.argsort(-sizes, kind="stable")
    own, rest = order[: _MAX_GROUPS - 1], order[_MAX_GROUPS - 1 :]
    sets = [(np.isin(inverse, [k]), patterns[k]) for k in own]
    if rest.size:
        sets.append((np.isin(inverse, rest), patterns[rest].any(axis=0)))
    groups = []
    for members, depths in sets:
        r, c = rows[members], np.flatnonzero(depths)
        groups.append((r, c, np.asfortranarray(M[np.ix_(r, c)])))  # F: 1.5 x faster @
    return groups


#: Shift-register share of the states above which :func:`plant_response` eliminates the
#: chains instead of factorising ``A`` (a UVLM model: 91 %; a reduced model: none).
CHAIN_SHARE = 0.5


def plant_response(A, B, C, D, dt_s: float):
    """The cheaper exact frequency response of ``(A, B, C, D)``: :class:`ChainResponse`
    when at least :data:`CHAIN_SHARE` of the states are copies, else :class:`SchurResponse`.

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.lti.frequency import plant_response
    >>> type(plant_response(np.array([[0.5]]), [[1.0]], [[1.0]], [[0.0]], 0.1)).__name__
    'SchurResponse'
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0] if A.size else 0
    B = np.asarray(B, dtype=float).reshape(n, -1) if n else B
    if n and copy_chains(A.reshape(n, n), B)[0].size >= CHAIN_SHARE * n:
        return ChainResponse(A, B, C, D, dt_s)
    return SchurResponse(A, B, C, D, dt_s)


def disk_margins_from_response(L_jw) -> tuple[float, float, float]:
    """Balanced (skew 0) disk margin of a SISO loop from its frequency response.

    ``alpha(omega) = 1 / |S - 1/2|`` with ``S = 1 / (1 + L)``; the disk ``[gamma_min,
    gamma_max] = [(1 - alpha/2)/(1 + alpha/2), (1 + alpha/2)/(1 - alpha/2)]`` gives the gain
    margin ``20 log10 gamma_max`` (inf when ``alpha >= 2``) and the phase margin
    ``arccos(2 / (gamma_min + gamma_max))`` (90 deg when ``alpha >= 2``).

    Parameters
    ----------
    L_jw : ndarray, shape (n_omega,), complex
        The loop's frequency response (negative-feedback convention ``1 + L``).

    Returns
    -------
    disk_margin, gain_margin_db, phase_margin_deg : float
        Worst (smallest) over the frequencies.
    """
    L = np.asarray(L_jw, dtype=complex).reshape(-1)
    if L.size == 0:
        return math.inf, math.inf, math.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = 1.0 / np.abs(1.0 / (1.0 + L) - 0.5)
    a = float(np.min(alpha))
    if a >= 2.0:
        return a, math.inf, 90.0
    g_min, g_max = (1 - a / 2) / (1 + a / 2), (1 + a / 2) / (1 - a / 2)
    pm = math.degrees(math.acos(min(1.0, 2.0 / (g_min + g_max))))
    return a, 20 * math.log10(g_max), pm
