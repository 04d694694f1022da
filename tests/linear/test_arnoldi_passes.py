"""The two-pass shift-invert search of ``structural_modes`` against a dense eigen-solve.

Reference: ``numpy.linalg.eig`` of the dense state matrix of a small lattice (2 x 6, 4-chord
wake: a few hundred states). The first pass asks ARPACK for 2 eigenvalues per shift; the
old 6-eigenvalue window runs only when a branch got the farther of its shift's two. Each
configuration must return eigenvalues of the dense matrix (to 1e-9, both solvers being
backward stable: measured ~1e-12), and the same branches as the 6-eigenvalue window alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse.linalg

from aeroservo.config import load_case, with_overrides
from aeroservo.linear import state_matrix
from aeroservo.linear.linearize import linearize


@pytest.fixture(scope="module")
def small():
    case = with_overrides(
        load_case("luton1991"),
        [
            "discretisation.n_span=6",
            "discretisation.n_chord=2",
            "discretisation.wake_length_chords=4",
        ],
    )
    m = linearize(case, speed_m_s=90.0, alpha_rad=math.radians(1.5))
    dense = np.linalg.eigvals(np.asarray(m.system.A))
    return m, dense


_EIGS = scipy.sparse.linalg.eigs
_DEFAULT_PASSES = state_matrix.ARNOLDI_PASSES


def _eigen_with(monkeypatch, model, passes):
    calls = []

    def counting(op, **kw):
        calls.append(kw["k"])
        return _EIGS(op, **kw)

    monkeypatch.setattr(state_matrix, "ARNOLDI_PASSES", passes)
    monkeypatch.setattr(state_matrix.scipy.sparse.linalg, "eigs", counting)
    z, _, _ = model.eigen()
    return z, calls


def test_default_passes_find_the_branches_of_the_six_eigenvalue_window(monkeypatch, small):
    model, dense = small
    n_q = model.n_q
    z_old, calls_old = _eigen_with(monkeypatch, model, ((6, 24),))
    z_new, calls_new = _eigen_with(monkeypatch, model, _DEFAULT_PASSES)
    assert calls_old == [6] * n_q
    assert calls_new == [2] * n_q  # the first pass settled every branch here
    for z in (z_old, z_new):
        assert z.size == n_q
        for zi in z:
            assert np.min(np.abs(dense - zi)) < 1e-9 * max(1.0, abs(zi))
    np.testing.assert_allclose(z_new, z_old, rtol=0.0, atol=1e-9)


def test_a_branch_at_the_edge_of_the_window_reruns_the_wide_search(monkeypatch, small):
    """With one eigenvalue per shift every candidate is its window's edge: the second pass runs."""
    model, dense = small
    n_q = model.n_q
    z_old, _ = _eigen_with(monkeypatch, model, ((6, 24),))
    z, calls = _eigen_with(monkeypatch, model, ((1, 4), (6, 24)))
    assert calls == [1] * n_q + [6] * n_q
    np.testing.assert_allclose(z, z_old, rtol=0.0, atol=1e-9)
    for zi in z:
        assert np.min(np.abs(dense - zi)) < 1e-9 * max(1.0, abs(zi))
