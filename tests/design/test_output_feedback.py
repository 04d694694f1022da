"""Multi-model fixed-structure synthesis against a dense grid search and exact eigenvalues.

References: the same objective evaluated independently with NumPy/SciPy (exact eigenvalues,
``scipy.linalg.solve_discrete_lyapunov``) on a dense grid of the two gains; the Tustin map of
python-control (``control.sample_system(..., "tustin")``); the stable gain range of the
closed loop from a direct eigenvalue scan.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo import signals
from aeroservo.controllers.base import tustin
from aeroservo.design.certificate import certify
from aeroservo.design.closed_loop import closed_loop_matrices, matrix_ops
from aeroservo.design.output_feedback import (
    ControllerStructure,
    evaluate_objective,
    synthesize,
)
from aeroservo.design.plant import design_plant

SENSORS = (signals.BENDING_VELOCITY, signals.TWIST_RATE)


def plants_at(toy, speeds, sensors=SENSORS):
    return [
        design_plant(
            toy(v),
            sensors,
            {signals.TIP_TWIST: math.radians(1.0)},
            max_deflection_rad=math.radians(15.0),
            max_rate_rad_s=math.radians(200.0),
            speed_m_s=v,
        )
        for v in speeds
    ]


@pytest.mark.slow
def test_two_gain_optimum_beats_the_best_point_of_a_dense_grid(toy):
    """Across the open-loop flutter speed (90 m/s): the IPOPT optimum is at least as good
    as the best point of an 81 x 81 grid of the same objective, within 1 %."""
    plants = plants_at(toy, (60.0, 90.0, 120.0))
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    sigma = 0.1
    result = synthesize(plants, structure, decay_rate_1_s=sigma, n_starts=3, seed=1)
    grid = np.linspace(-1.0, 1.0, 81)
    best = min(evaluate_objective(plants, structure, [a, b], sigma) for a in grid for b in grid)
    assert math.isfinite(best)
    assert result.objective <= 1.01 * best
    # the result meets the decay-rate constraint on the exact eigenvalues
    for plant, radius in zip(plants, result.spectral_radii, strict=True):
        assert radius < math.exp(-sigma * plant.dt_s)


@pytest.mark.slow
def test_damping_requirement_optimum_beats_the_grid_and_meets_zeta_on_exact_poles(toy):
    """With ``damping_ratio`` the optimum lies in every model's damping disk: each complex
    pole of each loop has zeta >= 0.022 and decays at >= 0.2 1/s (exact eigenvalues), while
    the decay-only optimum does not (zeta 0.021 at 60 m/s: the requirement binds); and it is
    at least as good as the best feasible point of an 81 x 81 grid of the same objective
    (within 1 %, as the test above)."""
    plants = plants_at(toy, (60.0, 90.0, 120.0))
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    sigma, zeta = 0.2, 0.022

    def worst(theta):
        zs, decay = [], []
        for p in plants:
            A = closed_loop_matrices(p.matrices(), *structure.discrete(theta, p.speed_m_s, p.dt_s))[
                0
            ]
            z = np.linalg.eigvals(A)
            s = np.log(z[np.abs(z) > 1e-12].astype(complex)) / p.dt_s
            decay.append(np.min(-s.real))
            zs.append(np.min(-s.real[s.imag > 1e-6] / np.abs(s[s.imag > 1e-6])))
        return min(zs), min(decay)

    plain = synthesize(plants, structure, decay_rate_1_s=sigma, n_starts=3, seed=1)
    assert worst(plain.theta)[0] < zeta
    result = synthesize(
        plants, structure, decay_rate_1_s=sigma, damping_ratio=zeta, n_starts=3, seed=1
    )
    z_min, decay_min = worst(result.theta)
    assert z_min >= zeta and decay_min >= sigma
    grid = np.linspace(-1.0, 1.0, 81)
    best = min(
        evaluate_objective(plants, structure, [a, b], sigma, zeta) for a in grid for b in grid
    )
    assert math.isfinite(best)
    assert result.objective <= 1.01 * best


def test_unreachable_damping_returns_the_decay_rate_optimum_flagged(toy):
    """zeta 0.05 is out of reach on the toy (no point of an 81 x 81 grid meets it): the
    result is the decay-rate optimum, flagged, not an error (the certificate reports it)."""
    plants = plants_at(toy, (60.0, 90.0, 120.0))
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    grid = np.linspace(-1.0, 1.0, 81)
    assert all(
        not math.isfinite(evaluate_objective(plants, structure, [a, b], 0.2, 0.05))
        for a in grid[::4]
        for b in grid[::4]
    )
    plain = synthesize(plants, structure, decay_rate_1_s=0.2, n_starts=2, seed=1)
    result = synthesize(
        plants, structure, decay_rate_1_s=0.2, damping_ratio=0.05, n_starts=2, seed=1
    )
    assert plain.damping_met and not result.damping_met
    # same starts, same IPOPT runs: the same decay-rate optimum (IPOPT tolerance 1e-8)
    assert result.objective == pytest.approx(plain.objective, rel=1e-6)


def test_tustin_inside_the_synthesis_equals_python_control():
    rng = np.random.default_rng(3)
    Ac = -np.diag([5.0, 40.0]) + rng.standard_normal((2, 2))
    Bc, Cc, Dc = (
        rng.standard_normal((2, 2)),
        rng.standard_normal((1, 2)),
        rng.standard_normal((1, 2)),
    )
    dt = 0.0025
    ours = tustin(Ac, Bc, Cc, Dc, dt)
    ref = ct.sample_system(ct.ss(Ac, Bc, Cc, Dc), dt, method="tustin")
    # same realisation (python-control 0.10.2 uses these formulas): round-off only
    for a, b in zip(ours, (ref.A, ref.B, ref.C, ref.D), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
    # the synthesis' CasADi path: the same function and formula on CasADi matrices
    import casadi as ca

    mats = [ca.DM(M) for M in (Ac, Bc, Cc, Dc)]
    symbolic = tustin(*mats, dt, linalg=matrix_ops(*mats)[2:])
    for a, b in zip(symbolic, ours, strict=True):
        np.testing.assert_allclose(np.array(a), b, rtol=1e-12, atol=1e-14)


def test_first_order_compensator_optimised_over_models_of_different_steps(toy):
    """One continuous compensator, Tustin-discretised at each model's step inside the
    optimisation, stabilises every model; the objective is no worse than the static law's
    optimum (a static gain is a compensator with C_c = 0)."""
    plants = plants_at(toy, (60.0, 120.0))
    static = synthesize(plants, ControllerStructure(SENSORS, (0.2, 0.5)), n_starts=2, seed=0)
    dyn_structure = ControllerStructure(SENSORS, (0.2, 0.5), n_states=1, pole_bound_rad_s=100.0)
    # start the compensator from the static optimum (A_c = -0.5 * 100, B_c = C_c = 0)
    theta0 = np.concatenate([[-0.5], [0.0, 0.0], [0.0], static.theta])
    dyn = synthesize(plants, dyn_structure, n_starts=1, seed=0, initial_theta=theta0)
    assert dyn.objective <= static.objective * (1 + 1e-6)
    assert np.all(dyn.spectral_radii < 1.0)


def test_gain_margin_equals_the_stable_gain_range_of_an_eigenvalue_scan(toy):
    """Above the flutter speed the open loop is unstable: the two-sided gain margin from the
    Nyquist crossings equals the range of gain scales k for which the eigenvalues of the
    loop with k K stay inside the unit circle (scanned directly)."""
    plant = plants_at(toy, (120.0,))[0]
    K = np.array([[-0.05, 0.2]])
    controller = (np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), K)
    cert = certify(plant, controller)
    assert cert.stable and cert.gain_margin_low_db > -math.inf
    from aeroservo.design.closed_loop import closed_loop_matrices

    def radius(k):
        A = closed_loop_matrices(
            plant.matrices(), controller[0], controller[1], controller[2], k * K
        )[0]
        return np.max(np.abs(np.linalg.eigvals(A)))

    scales = np.logspace(-3, 4, 6001)
    stable = np.array([radius(k) < 1 for k in scales])
    i1 = np.searchsorted(scales, 1.0)
    lo = i1
    while lo > 0 and stable[lo - 1]:
        lo -= 1
    hi = i1
    while hi < scales.size - 1 and stable[hi + 1]:
        hi += 1
    # grid spacing of the scan: 0.27 %; the Nyquist crossings are interpolated on a 0.7 %
    # grid refined by nested grids at each crossing: agree within 2 % in gain (0.17 dB)
    assert 20 * math.log10(scales[lo]) == pytest.approx(cert.gain_margin_low_db, abs=0.17)
    assert 20 * math.log10(scales[hi]) == pytest.approx(cert.gain_margin_high_db, abs=0.17)


def _worst_phase_margin(plants, structure, theta) -> float:
    """Smallest phase margin at the actuator over the models: python-control's frequency
    response of the discrete loop ``L = -K G`` on a dense grid (2e5 points to Nyquist),
    every ``|L| = 1`` crossing interpolated linearly. (``control.stability_margins`` itself
    falls back to an interpolated FRD on these loops and was 1-5 deg off the dense values.)"""
    from aeroservo.design.certificate import loop_at_actuator

    worst = math.inf
    for p in plants:
        loop = loop_at_actuator(p, structure.discrete(theta, p.speed_m_s, p.dt_s))
        w = np.linspace(1e-3, math.pi / p.dt_s, 200_000)
        L = np.asarray(loop(np.exp(1j * w * p.dt_s))).ravel()
        m = np.abs(L) - 1.0
        for i in np.flatnonzero(np.sign(m[:-1]) * np.sign(m[1:]) < 0):
            Lc = L[i] + m[i] / (m[i] - m[i + 1]) * (L[i + 1] - L[i])
            pm = abs((math.degrees(math.atan2(Lc.imag, Lc.real)) + 360.0) % 360.0 - 180.0)
            worst = min(worst, pm)
    return worst


@pytest.mark.slow
def test_margin_requirement_is_met_on_the_loops_or_flagged(toy):
    """A phase margin 1 deg above the unconstrained optimum's worst one binds (every start
    ends at 74.14 deg, 120 m/s): the margin stage meets it on every model (a dense grid of
    python-control's loop response, an independent computation; measured 75.14 deg) at an
    objective no better than the unconstrained one (38.36 against 38.16); an unreachable
    89 deg is flagged and leaves the unconstrained optimum. (3 deg more was out of reach of
    the stage on this toy: flagged too.)"""
    plants = plants_at(toy, (60.0, 90.0, 120.0))
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    plain = synthesize(plants, structure, decay_rate_1_s=0.1, n_starts=3, seed=1)
    pm_plain = _worst_phase_margin(plants, structure, plain.theta)
    assert math.isfinite(pm_plain)
    required = pm_plain + 1.0
    result = synthesize(
        plants, structure, decay_rate_1_s=0.1, n_starts=3, seed=1, margins=(0.0, required)
    )
    assert result.margins_met is True and plain.margins_met is None
    # the synthesis's margins (the certificate's nested-grid crossings) and the dense grid
    # agree to the grid's resolution (measured 0.06 deg at 120 m/s); 0.1 deg allowed
    assert _worst_phase_margin(plants, structure, result.theta) >= required - 0.1
    assert result.objective >= plain.objective * (1.0 - 1e-9)
    flagged = synthesize(
        plants, structure, decay_rate_1_s=0.1, n_starts=3, seed=1, margins=(0.0, 89.0)
    )
    assert flagged.margins_met is False
    assert flagged.objective == pytest.approx(plain.objective, rel=1e-9)
    from aeroservo.errors import CaseError

    with pytest.raises(CaseError, match="margins"):
        synthesize(plants, structure, n_starts=1, margins=(6.0,))


# --------------------------------------------------------------------------- IPOPT's account
def test_ipopt_status_iterations_and_violation_are_carried(toy):
    """Issue 20 item 5: each start records IPOPT's status, iterations and the Lyapunov
    residual against its slack; an iteration limit of 1 is a named failure, not a silent
    optimum (the limit itself is the independent reference of the iteration count)."""
    plants = plants_at(toy, [60.0, 100.0])
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    good = synthesize(plants, structure, decay_rate_1_s=0.1, n_starts=2, seed=1)
    # the returned start converged (the Gramian proves the decay rate: violation < 1); the
    # other start of this seed stops at the iteration limit and is recorded as such
    assert good.converged and good.failure is None
    assert good.solver["status"] == "Solve_Succeeded"
    assert 1 <= good.solver["iterations"] < 200
    assert good.solver["constraint_violation"] < 1.0
    for start in good.starts:
        converged = start["ipopt_status"] == "Solve_Succeeded" and start["constraint_violation"] < 1
        assert start["converged"] == converged
        assert start["ipopt_iterations"] <= 200
    assert good.solver["converged_starts"] == sum(s["converged"] for s in good.starts) >= 1
    assert good.requirement_row()["passed"]

    cut = synthesize(plants, structure, decay_rate_1_s=0.1, n_starts=2, seed=1, max_iter=1)
    assert not cut.converged
    assert [s["ipopt_iterations"] for s in cut.starts] == [1, 1]
    assert {s["ipopt_status"] for s in cut.starts} == {"Maximum_Iterations_Exceeded"}
    assert "Maximum_Iterations_Exceeded" in cut.failure
    row = cut.requirement_row()
    assert not row["passed"] and row["reason"] == cut.failure
    # what is returned still meets the decay rate on exact eigenvalues
    for plant, radius in zip(plants, cut.spectral_radii, strict=True):
        assert radius < math.exp(-0.1 * plant.dt_s)


def test_unreachable_decay_rate_returns_the_least_unstable_law_flagged(toy):
    """No gain of the box gives every loop 40 1/s of decay (the toy's bending mode has
    0.25 1/s open loop and the aileron barely reaches it): the synthesis returns the law of
    fastest worst decay, flagged, instead of stopping the design."""
    plants = plants_at(toy, [60.0, 100.0])
    structure = ControllerStructure(SENSORS, (0.2, 0.5))
    result = synthesize(plants, structure, decay_rate_1_s=40.0, n_starts=1, max_samples=50)
    assert result.solver["status"] == "no feasible start"
    assert not result.converged and "decay rate 40 1/s" in result.failure
    assert not result.requirement_row()["passed"]
    # the reported decay is the exact eigenvalues' at the returned gains
    rates = []
    for plant in plants:
        K = structure.discrete(result.theta, plant.speed_m_s, plant.dt_s)
        z = np.linalg.eigvals(closed_loop_matrices(plant.matrices(), *K)[0])
        rates.append(-math.log(np.max(np.abs(z))) / plant.dt_s)
    assert result.solver["best_decay_rate_1_s"] == pytest.approx(min(rates), rel=1e-9)
    # and it is no worse than no feedback at all (theta = 0 is among the samples)
    open_rates = [
        -math.log(np.max(np.abs(np.linalg.eigvals(p.matrices()[0])))) / p.dt_s for p in plants
    ]
    assert min(rates) >= min(open_rates) - 1e-12
