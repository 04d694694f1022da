"""The aeroelastic-mode selector by structural share, on eigenvectors built by hand.

Reference: the share formula ``|v_q|^2 / (|v_q|^2 + |v_circ / (pi V c)|^2)`` evaluated by hand
for each synthetic eigenvector."""

from __future__ import annotations

import numpy as np

from aeroservo.aeroelastic.velocity_locus import structural_mode_mask


def test_min_share_adds_structural_modes_pushed_out_of_the_n_largest():
    labels = ["q_0", "q_1", "qdot_0", "qdot_1", "wake_r0_e0", "bound_j0_i0"]
    scale = 10.0
    # four upper-half-plane eigenvalues, shares (by hand): 0.8, 0.5, 2e-3, 1e-6
    q_amp = np.array([0.8, 0.5, 2e-3, 1e-6]) ** 0.5
    c_amp = (1 - q_amp**2) ** 0.5 * scale  # circulation part so that the shares are exact
    V = np.zeros((6, 4), dtype=complex)
    V[0], V[4] = q_amp, c_amp
    z = np.exp(1j * np.array([0.1, 0.2, 0.3, 0.4]))
    top2 = structural_mode_mask(z, V, labels, 2, scale)
    assert top2.tolist() == [True, True, False, False]
    both = structural_mode_mask(z, V, labels, 2, scale, min_share=1e-3)
    # the 2e-3 mode is added, the 1e-6 (aerodynamic) one is not
    assert both.tolist() == [True, True, True, False]


def test_a_vector_only_in_the_history_copies_is_not_a_mode():
    """A pure delay (z = 0) whose vector lives in the march's history copies ``q_hist*`` alone
    has share 1 by the formula, but moves no generalised coordinate: never chosen (Goland's
    closed loops have thousands; they once filled all n_q places of the closed-loop search)."""
    labels = ["q_0", "qdot_0", "q_hist1_0", "q_hist2_0", "wake_r0_e0"]
    scale = 10.0
    V = np.zeros((5, 3), dtype=complex)
    V[2, 0] = 1.0  # z = 0: the first history copy only
    V[3, 1] = 1.0  # z = 0: the second
    V[0, 2], V[2, 2], V[4, 2] = 0.1, 0.1, 0.99 * scale  # a mode: share 0.02 / 1.0001 by hand
    z = np.array([0.0, 0.0, np.exp(0.3j)])
    assert structural_mode_mask(z, V, labels, 1, scale).tolist() == [False, False, True]
    assert structural_mode_mask(z, V, labels, 3, scale).tolist() == [False, False, True]
