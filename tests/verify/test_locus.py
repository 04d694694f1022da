"""Root locus of the designed loop (aeroservo.verify.locus) on the full-order wing model.

Reference: for a static law on the velocity sensors (no sensor delay, ideal actuator) the
closed loop is ``A + B (I - K D)^{-1} K C`` on the aileron channel, built independently of
``controllers.close_loop`` by ``lti.closed_loop_matrix``; every eigenvalue of the locus must
be an eigenvalue of that matrix at its scale, scale 0 must give the plant's own aeroelastic
eigenvalues, and the branches must be continuous in the scale.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo import signals
from aeroservo.verify import designed_loop_locus, thesis_velocity_law

SCALES = np.round(np.linspace(0.0, 1.5, 16), 12)


def _locus_at_100(case, model, law):
    return designed_loop_locus(
        model,
        law,
        speed_m_s=100.0,
        scales=SCALES,
        circulation_scale=math.pi * 100.0 * case.geometry.root_chord_m,
    )


@pytest.fixture(scope="module")
def locus(coarse_model_100):
    case, model = coarse_model_100
    law = thesis_velocity_law(case, -5.0, 50.0, [100.0])
    return case, model, law, _locus_at_100(case, model, law)


@pytest.mark.slow
def test_the_locus_holds_the_eigenvalues_of_the_independently_closed_loop(locus):
    import control as ct

    from aeroservo.lti import closed_loop_matrix

    case, model, law, rl = locus
    sys = model.system
    dt = float(sys.dt)
    i_beta = list(sys.input_labels).index(signals.AILERON_DEFLECTION)
    rows = [list(sys.output_labels).index(s) for s in law.sensors]
    channel = ct.ss(sys.A, sys.B[:, [i_beta]], sys.C[rows], sys.D[np.ix_(rows, [i_beta])], dt)
    K = law.at_speed(100.0).gains
    assert rl.eigenvalues.shape == (SCALES.size, model.n_q)
    for i in (0, 5, 10, 15):
        ref = np.linalg.eigvals(closed_loop_matrix(channel, SCALES[i] * K))
        z = np.exp(rl.eigenvalues[i] * dt)
        gap = np.min(np.abs(z[:, None] - ref[None, :]), axis=1)
        # dense eigenvalues of two assemblies of one matrix: round-off (|z| <= 1)
        assert np.max(gap) < 1e-8, (SCALES[i], gap)
    # scale 0: the plant's own aeroelastic poles (the open loop)
    z_open = np.linalg.eigvals(np.asarray(sys.A)).astype(complex)
    open_s = np.log(z_open[z_open != 0]) / dt
    for s in rl.eigenvalues[0]:
        assert np.min(np.abs(open_s - s)) < 1e-6 * max(abs(s), 1.0)


def test_the_branches_are_continuous_in_the_scale(locus):
    _, _, _, rl = locus
    s = rl.eigenvalues
    oscillatory = np.abs(s[0].imag) > 1.0
    step = np.abs(np.diff(s[:, oscillatory], axis=0))
    # a 0.1 gain step moves each oscillatory branch by far less than its frequency (measured
    # at most ~3 % here); a mis-assigned branch would jump by the gap between modes (> 40 %)
    assert np.all(step < 0.2 * np.abs(s[0, oscillatory])), step.max(axis=0)
    # the thesis law stabilises the torsion branch at 100 m/s (open-loop flutter ~92 m/s)
    assert np.max(s[0].real) > 0 and np.max(s[SCALES == 1.0].real) < 0


def test_newton_continued_branches_equal_the_dense_ones(locus, monkeypatch):
    """The large-loop path (each branch followed by Newton on S(z) from the previous scale)
    forced on the coarse loop gives the dense locus, branch for branch: both are eigenvalues
    of the same matrices (1e-8 in z: round-off of two solvers, |z| <= 1), and Newton must
    follow the same mode the dense assignment picked."""
    from aeroservo.verify import locus as locus_module

    case, model, law, dense = locus
    monkeypatch.setattr(locus_module, "CONTINUE_MIN_STATES", 0)
    calls = []
    eig = np.linalg.eig
    monkeypatch.setattr(np.linalg, "eig", lambda a: calls.append(1) or eig(a))
    newton = _locus_at_100(case, model, law)
    dt = float(model.system.dt)
    gap = np.abs(np.exp(newton.eigenvalues * dt) - np.exp(dense.eigenvalues * dt))
    assert np.max(gap) < 1e-8, gap.max(axis=0)
    assert len(calls) < SCALES.size // 2  # Newton carried most scales (dense: every one)
