"""The rational Krylov pre-reduction of large plants against the dense balanced truncation.

The reference is SLICOT's dense ``AB09MD`` on the full plant (the path every plant below
``PREREDUCE_MIN_STATES`` takes): the projected route must give the same order, the same
Hankel singular values to within what the projection's error allows, the same unstable
poles, and a reduced model inside its stated error bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo import signals
from aeroservo.design import reduce as reduce_module
from aeroservo.design.plant import design_plant
from aeroservo.design.reduce import reduce_plant
from aeroservo.lti.frequency import ChainResponse, SchurResponse


def _sigma_max(G):
    return np.linalg.norm(G, ord=2, axis=(1, 2))


@pytest.mark.slow
def test_projected_reduction_agrees_with_the_dense_one_on_a_fluttering_uvlm_plant(
    coarse_model_100, monkeypatch
):
    _, model = coarse_model_100  # 8 x 2 lattice at 100 m/s: above its flutter speed
    plant = design_plant(
        model.system,
        [signals.BENDING_VELOCITY, signals.TWIST_RATE],
        {signals.TIP_TWIST: 0.0175},
        max_deflection_rad=math.radians(15.0),
        max_rate_rad_s=math.radians(200.0),
        speed_m_s=100.0,
    )
    dense = reduce_plant(plant, hankel_tol=1e-2)
    assert dense.prereduction is None  # below PREREDUCE_MIN_STATES: the dense path
    monkeypatch.setattr(reduce_module, "PREREDUCE_MIN_STATES", 0)
    projected = reduce_plant(plant, hankel_tol=1e-2)
    pre = projected.prereduction
    assert pre is not None and pre["relative_error"] <= reduce_module.PREREDUCE_TOL
    assert pre["order"] < plant.system.nstates

    # the same unstable part (the fluttering pair), counted two independent ways
    assert projected.n_unstable == dense.n_unstable >= 2
    full_unstable = np.linalg.eigvals(np.asarray(plant.system.A))
    full_unstable = full_unstable[np.abs(full_unstable) >= 1.0]
    kept = np.linalg.eigvals(np.asarray(projected.plant.system.A))
    for lam in full_unstable:  # kept exactly: verified eigenpairs of the full plant
        assert np.min(np.abs(kept - lam)) <= 1e-8 * abs(lam)

    # Hankel singular values move by at most the Hankel-norm distance, itself at most the
    # H-infinity distance (Weyl / AAK); that distance is measured on a 4001-point grid, so
    # allow ten times it for what falls between the grid's points
    slack = 10.0 * pre["relative_error"] * pre["peak_gain"]
    k = min(dense.hankel_singular_values.size, projected.hankel_singular_values.size, 40)
    diff = np.abs(dense.hankel_singular_values[:k] - projected.hankel_singular_values[:k])
    assert np.all(diff <= slack + 1e-9 * dense.hankel_singular_values[0])
    assert projected.order == dense.order

    # the reduced model inside its bound, on a grid five times finer than the projection's
    sys = plant.system
    dt = float(sys.dt)
    omega = np.concatenate([[0.0], np.geomspace(1e-5 * math.pi / dt, math.pi / dt, 20000)])
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    G = ChainResponse(A, B, C, D, dt)(omega)
    red = projected.plant.system
    Gr = SchurResponse(red.A, red.B, red.C, red.D, dt)(omega)
    assert _sigma_max(G - Gr).max() <= projected.error_bound + slack
