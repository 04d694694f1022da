"""IPOPT's starts converge, to a stationary point of the true objective, whatever the
state coordinates; a converged start is chosen before a non-converged one (issue 24).

References, independent of the NLP: the objective evaluated with NumPy/SciPy
(:func:`evaluate_objective`: exact eigenvalues, ``scipy.linalg.solve_discrete_lyapunov``)
differentiated by central differences (a local minimum of the box's interior has a zero
gradient and a positive semidefinite Hessian); the invariance of an H2 norm under a change
of state coordinates (``x -> T x`` leaves every transfer function, hence the objective and
its optimum, unchanged); the selection rule itself on starts whose records are given.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo import signals
from aeroservo.design.output_feedback import (
    ControllerStructure,
    evaluate_objective,
    synthesize,
)
from aeroservo.design.plant import design_plant

SENSORS = (signals.BENDING_VELOCITY, signals.TWIST_RATE)
SPEEDS = (60.0, 90.0, 120.0)  # across the toy's open-loop flutter speed (90 m/s)
SIGMA = 0.1


def _plant(system, speed):
    return design_plant(
        system,
        SENSORS,
        {signals.TIP_TWIST: math.radians(1.0)},
        max_deflection_rad=math.radians(15.0),
        max_rate_rad_s=math.radians(200.0),
        speed_m_s=speed,
    )


def _scaled(system, scale):
    """The same system in the coordinates ``x' = T x``, ``T = diag(scale)``."""
    T = np.diag(scale)
    return ct.similarity_transform(system, T)


def _gradient(plants, structure, theta, h=1e-6):
    out = np.zeros(theta.size)
    for k in range(theta.size):
        e = np.zeros(theta.size)
        e[k] = h
        up = evaluate_objective(plants, structure, theta + e, SIGMA)
        down = evaluate_objective(plants, structure, theta - e, SIGMA)
        out[k] = (up - down) / (2 * h)
    return out


def test_every_start_converges_to_a_stationary_point_of_the_objective(toy):
    """Three models across the flutter speed, a gain scheduled in speed (4 parameters):
    every start converges in a few tens of iterations, and the returned point has a zero
    central-difference gradient of the NumPy objective (1e-5 of its size at the first start:
    the differences' own error is ~1e-8) and a positive semidefinite Hessian."""
    plants = [_plant(toy(v), v) for v in SPEEDS]
    structure = ControllerStructure(SENSORS, (0.2, 0.5), schedule="linear")
    result = synthesize(plants, structure, decay_rate_1_s=SIGMA, n_starts=3, seed=1)
    assert result.converged and result.solver["converged_starts"] == 3
    for start in result.starts:
        assert start["ipopt_status"] == "Solve_Succeeded"
        assert start["ipopt_iterations"] < 60
        assert start["constraint_violation"] < 1.0
    theta = np.asarray(result.theta)
    assert np.max(np.abs(theta)) < 1.0  # interior: the KKT point is a zero gradient
    g0 = _gradient(plants, structure, np.asarray(result.starts[0]["theta0"]))
    g = _gradient(plants, structure, theta)
    assert np.linalg.norm(g) <= 1e-5 * np.linalg.norm(g0)
    h = 1e-4
    H = np.array(
        [
            (
                _gradient(plants, structure, theta + h * e)
                - _gradient(plants, structure, theta - h * e)
            )
            / (2 * h)
            for e in np.eye(theta.size)
        ]
    )
    assert np.min(np.linalg.eigvalsh(0.5 * (H + H.T))) >= -1e-6 * np.max(np.abs(H))
    # the returned objective is the NumPy objective at the returned point (no slack bias)
    assert result.objective == pytest.approx(
        evaluate_objective(plants, structure, theta, SIGMA), rel=1e-12
    )


def test_the_optimum_does_not_depend_on_the_state_coordinates(toy):
    """The same models with one state scaled by 1e3 and another by 1e-2 (the wing's reduced
    models have gust inputs 1e5 times larger on one state than another): the same optimum,
    to IPOPT's tolerance."""
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    plain = [_plant(toy(v), v) for v in SPEEDS]
    scaled = [_plant(_scaled(toy(v), [1.0, 1e3, 1.0, 1e-2]), v) for v in SPEEDS]
    a = synthesize(plain, structure, decay_rate_1_s=SIGMA, n_starts=1, seed=3)
    b = synthesize(scaled, structure, decay_rate_1_s=SIGMA, n_starts=1, seed=3)
    assert a.converged and b.converged
    assert b.objective == pytest.approx(a.objective, rel=1e-7)
    np.testing.assert_allclose(b.theta, a.theta, atol=1e-5)


def _starts_with(kept, index, objective):
    """``kept`` with start ``index`` marked as not converged, its objective ``objective``."""
    record, th, f, decay_th, decay_f = kept[index]
    record = {
        **record,
        "converged": False,
        "ipopt_status": "Maximum_Iterations_Exceeded",
        "objective": objective,
        "theta": np.asarray(record["theta0"]).tolist(),
        "decay_theta": np.asarray(record["theta0"]).tolist(),
    }
    th0 = np.asarray(record["theta0"])
    return {**kept, index: (record, th0, objective, th0, objective)}


@pytest.mark.parametrize("margins", [None, (0.0, 0.0)])
def test_a_converged_start_is_chosen_before_a_lower_non_converged_one(toy, margins):
    """Two starts, the first given a lower objective but IPOPT's iteration limit: the
    converged second start is returned (with and without the margin selection, whose
    margins of 0 every start meets), and the record says why."""
    plants = [_plant(toy(v), v) for v in (60.0, 100.0)]
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    kept = {}
    first = synthesize(
        plants, structure, decay_rate_1_s=SIGMA, n_starts=2, seed=1, kept_starts=kept
    )
    assert sorted(kept) == [0, 1] and first.solver["converged_starts"] == 2
    lower = 0.5 * min(kept[i][2] for i in kept)
    rigged = _starts_with(kept, 0, lower)
    result = synthesize(
        plants,
        structure,
        decay_rate_1_s=SIGMA,
        n_starts=2,
        seed=1,
        kept_starts=rigged,
        margins=margins,
    )
    assert result.solver["start"] == 1 and result.converged
    np.testing.assert_array_equal(result.theta, np.asarray(rigged[1][0]["theta"]))
    assert "converged" in result.solver["chosen"]
    assert result.solver["converged_starts"] == 1
