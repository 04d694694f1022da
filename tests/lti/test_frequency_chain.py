"""ChainResponse's assembly of ``S(z)`` (the copy chains' coupling grouped by the depths at
which it is nonzero) against a dense evaluation of ``C (zI - A)^-1 B + D``.

Reference: ``numpy.linalg.solve`` of the whole ``zI - A`` at every frequency and the
eigenvalues of ``A`` for the characteristic phase, independent of the elimination of the
copies and of the grouping. Tolerances: both solves are backward stable and ``zI - A`` is
well conditioned here (no eigenvalue within 0.005 of the unit circle), so 1e-9 of the
response's largest entry bounds round-off with a wide margin (~1e-14 seen).
"""

from __future__ import annotations

import math

import numpy as np

from aeroservo.lti.frequency import ChainResponse

DT = 0.005


def _sparse_wake(rng, n_kept=14, n_heads=9, depth=20):
    """Kept states (two damped oscillators and ``n_heads`` heads) and a shift
    register of ``depth`` copies behind each head; each (kept row, head) pair couples to its
    register at a random subset of depths (some at every depth, some at one, some at a few,
    some at none), so the coupling has many more sparsity patterns than groups."""
    n = n_kept + n_heads * depth
    A = np.zeros((n, n))
    A[:n_kept, :n_kept] = 0.1 * rng.standard_normal((n_kept, n_kept)) / math.sqrt(n_kept)
    for k, (w, zeta) in enumerate(((20.0, 0.1), (60.0, 0.05))):
        p = np.exp(complex(-zeta * w, w * math.sqrt(1 - zeta**2)) * DT)
        A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[p.real, -p.imag], [p.imag, p.real]]
    heads = n_kept - n_heads + np.arange(n_heads)
    for h, head in enumerate(heads):
        chain = n_kept + h * depth + np.arange(depth)
        A[chain[0], head] = 1.0
        A[chain[1:], chain[:-1]] = 1.0
        for row in range(n_kept):
            kind = rng.integers(4)
            if kind == 0:
                continue
            at = {1: np.arange(depth), 2: rng.integers(depth, size=1)}.get(
                int(kind), rng.choice(depth, size=int(rng.integers(2, 6)), replace=False)
            )
            A[row, chain[at]] = 0.01 * rng.standard_normal(at.size)
    B = np.zeros((n, 2))
    B[:n_kept] = rng.standard_normal((n_kept, 2))
    C = rng.standard_normal((3, n))
    return A, B, C, rng.standard_normal((3, 2))


def _dense(A, B, C, D, omega):
    z = np.exp(1j * np.asarray(omega) * DT)
    eye = np.eye(A.shape[0])
    return np.array([C @ np.linalg.solve(zf * eye - A, B) + D for zf in z])


def test_grouped_coupling_equals_the_dense_solve_batched_and_single():
    rng = np.random.default_rng(24)
    A, B, C, D = _sparse_wake(rng)
    assert np.min(np.abs(np.abs(np.linalg.eigvals(A)) - 1.0)) > 0.005  # none on the circle
    coupled = A[:14, 14:].reshape(14, 9, 20) != 0.0  # (row, head, depth)
    patterns = {row.tobytes() for row in coupled.reshape(-1, 20) if row.any()}
    assert len(patterns) > 8  # more than the groups kept apart: the shared group is used
    r = ChainResponse(A, B, C, D, DT)
    assert r.n_kept == 14 and r.n_copies == 9 * 20
    omega = np.concatenate([[0.0], np.linspace(0.3, math.pi / DT, 97)])  # 3 blocks of 32 + 2
    ref = _dense(A, B, C, D, omega)
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(r(omega), ref, rtol=0, atol=1e-9 * scale)
    singles = np.array([r(np.array([w]))[0] for w in omega[::8]])  # one-frequency path
    np.testing.assert_allclose(singles, ref[::8], rtol=0, atol=1e-9 * scale)
    G, phase = r.evaluate(omega)  # with the characteristic phase: the LU path
    np.testing.assert_allclose(G, ref, rtol=0, atol=1e-9 * scale)
    lam = np.linalg.eigvals(A)
    z = np.exp(1j * omega * DT)
    expected = np.angle(np.prod(1.0 - lam[None, :] / z[:, None], axis=1))
    np.testing.assert_allclose(np.angle(np.exp(1j * (phase - expected))), 0.0, atol=1e-9)
