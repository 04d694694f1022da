"""Properties of the generic LTI tools on random systems (hypothesis).

- balanced truncation of a stable discrete system meets its a-priori bound: the H-infinity
  norm of the error on the unit circle is at most ``2 sum`` of the discarded Hankel singular
  values (Enns 1984; Al-Saggaf & Franklin 1987 for discrete time);
- ERA (Juang & Pappa 1985) realises a random minimal discrete system exactly from enough of
  its Markov parameters: the same Markov parameters and the same eigenvalues;
- eigenvalue-branch tracking does not depend on the order in which the eigen-solver returns
  the eigenvalues at each step.

Each draws a seed and sizes; the matrices come from numpy's generator with that seed, so a
failing example is reproducible. Examples are few and derandomised (the whole file takes a
few seconds of CPU).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aeroservo.lti.identification import era, markov_parameters
from aeroservo.lti.reduction import balanced_truncation
from aeroservo.lti.tracking import track_eigenvalues

PROPERTY = settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
#: Frequencies of the unit-circle grid of the H-infinity estimate. A grid value is a lower
#: estimate of the supremum, so checking it against the bound can only miss a violation,
#: never invent one.
N_FREQUENCIES = 1024

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _stable_discrete(rng, n: int, n_inputs: int, n_outputs: int, radius: float) -> ct.StateSpace:
    """Random (A, B, C, D) with spectral radius ``radius`` < 1, sample time 1."""
    M = rng.standard_normal((n, n))
    A = radius * M / np.max(np.abs(np.linalg.eigvals(M)))
    B = rng.standard_normal((n, n_inputs))
    C = rng.standard_normal((n_outputs, n))
    D = rng.standard_normal((n_outputs, n_inputs))
    return ct.ss(A, B, C, D, 1.0)


def _frequency_response(sys: ct.StateSpace, z: np.ndarray) -> np.ndarray:
    """``G(z) = C (zI - A)^-1 B + D`` at each point of ``z``, shape (n_z, p, m)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    pencil = z[:, None, None] * np.eye(A.shape[0]) - A  # (n_z, n, n)
    return C @ np.linalg.solve(pencil, np.broadcast_to(B, (z.size, *B.shape))) + D


def _hinf_on_grid(G: np.ndarray) -> float:
    return float(np.max(np.linalg.svd(G, compute_uv=False)))


@PROPERTY
@given(
    seed=seeds,
    n=st.integers(3, 8),
    n_inputs=st.integers(1, 2),
    n_outputs=st.integers(1, 2),
    radius=st.floats(0.3, 0.95),
    data=st.data(),
)
def test_balanced_truncation_meets_its_a_priori_bound(seed, n, n_inputs, n_outputs, radius, data):
    rng = np.random.default_rng(seed)
    sys = _stable_discrete(rng, n, n_inputs, n_outputs, radius)
    order = data.draw(st.integers(1, n - 1), label="order")
    reduced = balanced_truncation(sys, order=order)
    z = np.exp(1j * np.linspace(0.0, np.pi, N_FREQUENCIES))
    error = _hinf_on_grid(_frequency_response(sys, z) - _frequency_response(reduced.system, z))
    scale = _hinf_on_grid(_frequency_response(sys, z))
    # round-off of the Gramians and the SVD: 1e-9 of the system's gain
    assert error <= reduced.error_bound + 1e-9 * scale
    assert reduced.system.nstates <= order


def _minimal_discrete(rng, n_pairs: int, n_real: int, n_inputs: int, n_outputs: int):
    """A random system with well-separated eigenvalues (pairs at distinct angles, reals of
    distinct magnitude), all with 0.4 <= |z| <= 0.9, in a random well-conditioned basis."""
    blocks = []
    angles = rng.permutation(np.linspace(0.3, 2.8, 8))[:n_pairs]
    for angle in angles:
        r = rng.uniform(0.5, 0.9)
        c, s = r * np.cos(angle), r * np.sin(angle)
        blocks.append(np.array([[c, -s], [s, c]]))
    magnitudes = rng.permutation(np.linspace(0.4, 0.85, 6))[:n_real]
    blocks += [np.array([[m * rng.choice([-1.0, 1.0])]]) for m in magnitudes]
    n = sum(b.shape[0] for b in blocks)
    J = np.zeros((n, n))
    i = 0
    for b in blocks:
        k = b.shape[0]
        J[i : i + k, i : i + k] = b
        i += k
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    A = Q @ J @ Q.T
    B = rng.standard_normal((n, n_inputs))
    C = rng.standard_normal((n_outputs, n))
    D = rng.standard_normal((n_outputs, n_inputs))
    return ct.ss(A, B, C, D, 1.0)


@PROPERTY
@given(
    seed=seeds,
    n_pairs=st.integers(0, 2),
    n_real=st.integers(1, 2),
    n_inputs=st.integers(1, 2),
    n_outputs=st.integers(1, 2),
)
def test_era_recovers_a_random_discrete_system(seed, n_pairs, n_real, n_inputs, n_outputs):
    rng = np.random.default_rng(seed)
    sys = _minimal_discrete(rng, n_pairs, n_real, n_inputs, n_outputs)
    n = sys.nstates
    markov = markov_parameters(sys, 60)
    result = era(markov, order=n, dt=1.0)
    # The same Markov parameters (beyond those used too: the realisation is exact)...
    recovered = markov_parameters(result.system, 80)
    reference = markov_parameters(sys, 80)
    np.testing.assert_allclose(recovered, reference, atol=1e-8 * np.max(np.abs(reference)))
    # ... and the same eigenvalues, paired by distance (they are >= 0.05 apart).
    true = np.linalg.eigvals(np.asarray(sys.A))
    found = result.eigenvalues
    assert found.size == n
    for z in true:
        assert np.min(np.abs(found - z)) < 1e-6


def _family(rng, n: int, n_values: int):
    """Eigen-decompositions of ``A(p) = A0 + p A1`` on a grid of p in [0, 1].

    Complex matrices: a real family has conjugate pairs, and where two real eigenvalues
    meet and split into a pair, continuing into either member is equally right (a true tie
    that the order of the eigenvalues may break either way)."""
    A0 = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
    A1 = 0.3 * (rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n)))
    grid = np.linspace(0.0, 1.0, n_values)
    return grid, [np.linalg.eig(A0 + p * A1) for p in grid]


@PROPERTY
@given(seed=seeds, n=st.integers(2, 7), n_values=st.integers(3, 8), data=st.data())
def test_branch_tracking_is_invariant_to_the_order_of_the_eigenvalues(seed, n, n_values, data):
    rng = np.random.default_rng(seed)
    grid, items = _family(rng, n, n_values)
    permuted = []
    for values, vectors in items:
        order = np.array(data.draw(st.permutations(range(n)), label="permutation"))
        permuted.append((values[order], vectors[:, order]))
    reference = track_eigenvalues(items, grid)
    shuffled = track_eigenvalues(permuted, grid)
    # branches are numbered in the order of the first step's eigenvalues: pair them there
    first = shuffled.eigenvalues[0]
    for b in range(reference.n_branches):
        match = int(np.argmin(np.abs(first - reference.eigenvalues[0, b])))
        np.testing.assert_array_equal(shuffled.eigenvalues[:, match], reference.eigenvalues[:, b])


@pytest.mark.parametrize("n", [3])
def test_property_helpers_make_what_they_say(n):
    rng = np.random.default_rng(0)
    sys = _stable_discrete(rng, n, 1, 1, 0.9)
    assert np.max(np.abs(np.linalg.eigvals(np.asarray(sys.A)))) == pytest.approx(0.9)
    minimal = _minimal_discrete(rng, 1, 1, 1, 1)
    assert minimal.nstates == 3
