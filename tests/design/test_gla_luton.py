"""The gust-load prediction on luton1991 (8 x 2 lattice) against a long linear time series.

The Lyapunov RMS of the root bending moment and tip twist, open loop and under the thesis's
velocity law, against the sample RMS of the same discrete loop driven by the same filter from
seeded white noise: an independent estimate whose own scatter is measured from the record
(batch means), so the tolerance is statistical, not tuned.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from aeroservo import signals
from aeroservo.design.gla import turbulence_rms, von_karman_filter

pytestmark = pytest.mark.slow

SPEED_M_S = 65.0
#: A short scale length keeps the record's correlation time near the wing's own (tau = L / V
#: = 0.3 s), so 40 batches of 30 s are nearly independent; the Lyapunov path does not
#: depend on L in any other way than the filter's coefficients scale with tau.
SCALE_M = 20.0
N_BATCHES, BATCH_S = 40, 30.0


@pytest.fixture(scope="module")
def loops(coarse_case):
    from aeroservo.controllers import close_loop
    from aeroservo.linear import linearize
    from aeroservo.verify.laws import thesis_velocity_law

    model = linearize(coarse_case, speed_m_s=SPEED_M_S, alpha_rad=math.radians(2.0))
    law = thesis_velocity_law(coarse_case, -1.0, 10.0, [SPEED_M_S])
    closed = close_loop(model.system, law, speed_m_s=SPEED_M_S)
    return {"open": model.system, "velocity law": closed}


def _modal(loop, names):
    """The loop's gust channel in its eigenbasis: eigenvalues, input and output weights."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (loop.A, loop.B, loop.C, loop.D))
    g = list(loop.input_labels).index(signals.GUST_VELOCITY)
    rows = [list(loop.output_labels).index(n) for n in names]
    lam, V = np.linalg.eig(A)
    return lam, np.linalg.solve(V, B[:, g]), C[rows] @ V, D[rows, g], (A, B[:, g], C[rows])


def _march(lam, bm, cm, dm, w):
    """``y`` of the loop driven by ``w``, one first-order recursion per eigenvalue
    (``x_{k+1} = lam x_k + b w_k``: ``scipy.signal.lfilter``), summed."""
    y = dm[:, None] * w[None, :]
    for j in range(lam.size):
        x = scipy.signal.lfilter([0.0, 1.0], [1.0, -lam[j]], bm[j] * w)
        y += (cm[:, j : j + 1] * x[None, :]).real
    return y


def _sample_rms(loop, names, seed):
    """Sample RMS and its relative standard error (batch means) of the loop driven by the
    filter from seeded white noise (a record of N_BATCHES x BATCH_S after a warm-up)."""
    dt = float(loop.dt)
    f = von_karman_filter(SCALE_M, SPEED_M_S, dt)
    num, den = scipy.signal.ss2tf(*(np.asarray(M, dtype=float) for M in (f.A, f.B, f.C, f.D)))
    n_batch = int(round(BATCH_S / dt))
    warm = int(round(10.0 / dt))  # the loop forgets its zero start (slowest decay ~1 1/s)
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, 1.0 / math.sqrt(dt), warm + N_BATCHES * n_batch)
    w = scipy.signal.lfilter(num[0], den, noise)
    lam, bm, cm, dm, (A, b, c) = _modal(loop, names)
    y = _march(lam, bm, cm, dm, w)
    # the eigenbasis recursion against plain stepping of (A, b, c) over the first 400 steps,
    # per output: the eigenvectors' conditioning costs up to 1.3e-5 relative (measured), far below
    # the record's statistical scatter of a few %
    x, ref = np.zeros(A.shape[0]), np.empty((400, len(names)))
    for k in range(400):
        ref[k] = c @ x + dm * w[k]
        x = A @ x + b * w[k]
    assert np.all(np.max(np.abs(y[:, :400].T - ref), axis=0) < 1e-4 * np.max(np.abs(ref), axis=0))
    batches = (y[:, warm:].T ** 2).reshape(N_BATCHES, n_batch, len(names)).mean(axis=1)
    var = batches.mean(axis=0)
    se_var = batches.std(axis=0, ddof=1) / math.sqrt(N_BATCHES)
    return np.sqrt(var), 0.5 * se_var / var  # RMS and its relative standard error


@pytest.mark.parametrize("which", ["open", "velocity law"])
def test_lyapunov_rms_matches_a_long_filtered_noise_record(loops, which):
    loop = loops[which]
    names = [signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST]
    predicted = turbulence_rms(loop, names, speed_m_s=SPEED_M_S, scale_m=SCALE_M)
    sample, rel_se = _sample_rms(loop, names, seed=11)
    # the record must resolve the RMS to a few % for the comparison to mean something
    assert np.all(rel_se < 0.04), rel_se
    for j, name in enumerate(names):
        # 4 standard errors of 20 batch means (Student's t with 39 degrees of freedom beyond
        # 4 has a two-sided probability of about 8e-4; the seed is fixed, so it is one draw)
        assert predicted[name] == pytest.approx(sample[j], rel=4.0 * rel_se[j]), (which, name)
