"""The free identification of a march (aeroservo.verify.fit.free_fit): every mode free.

References, none of them the fit's own earlier output: responses built from known poles
(closed forms, exact to round-off), the same responses with seeded white noise of a known
RMS (a correct model leaves the noise itself as the residual), the eigenvalues of the
wing's full-order linear closed loop (a dense eigen-decomposition of ``close_loop(...).A``)
for that loop's own marched response, and the linear prediction of a nonlinear march where
the two are known to agree (tests/verify/test_verify.py: 6e-4 with the seeded fit).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aeroservo.verify.checks import FIT_CHECK, run_checks
from aeroservo.verify.fit import (
    FIT_RESIDUAL_BOUND,
    fit_predicted_modes,
    free_fit,
    pair_modes,
)
from aeroservo.verify.results import failed_run

DT_S = 0.005
TIME_S = DT_S * np.arange(300)  # 1.5 s, the verification's kick record


def _pole(zeta: float, omega_n: float) -> complex:
    return complex(-zeta * omega_n, omega_n * math.sqrt(1 - zeta**2))


#: The true target (zeta 0.0250) and its neighbour, 1 rad/s above it; the prediction puts
#: the neighbour at 12 rad/s (a shifted neighbour: the old fit's failure).
TARGET, NEIGHBOUR, PREDICTED_NEIGHBOUR = _pole(0.025, 10.0), _pole(0.03, 11.0), _pole(0.03, 12.0)


def _two_modes(t=TIME_S):
    return np.exp(TARGET.real * t) * np.cos(TARGET.imag * t) + 0.8 * np.exp(
        NEIGHBOUR.real * t
    ) * np.cos(NEIGHBOUR.imag * t + 0.5)


def test_a_shifted_neighbour_biases_the_seeded_fit_but_not_the_free_one():
    y = _two_modes()
    # the old fit: target refined, neighbour held at its predicted 12 rad/s
    z = np.exp(np.array([TARGET, TARGET.conjugate(), PREDICTED_NEIGHBOUR]) * DT_S)
    z = np.append(z, np.conj(z[2]))
    residues = np.array([0.5, 0.5, 0.4 * np.exp(0.5j), 0.4 * np.exp(-0.5j)])
    seeded = fit_predicted_modes(TIME_S, y, z, residues, DT_S, refine=[0, 2])
    assert abs(seeded.damping_ratio - 0.025) > 0.01  # measured 0.0509: the failure
    fit = free_fit(TIME_S, y, DT_S)
    assert fit.identified and fit.order == 4
    # an exact model of a noise-free two-mode response: round-off only (measured 3e-16)
    assert fit.damping_ratio == pytest.approx(0.025, abs=1e-8)
    assert fit.frequency_rad_s == pytest.approx(TARGET.imag, rel=1e-8)
    assert fit.residual < 1e-10
    # pairing comes after: the neighbour is found where it is, not where it was predicted
    modes = pair_modes(fit, [TARGET, PREDICTED_NEIGHBOUR])
    neighbour = [m for m in modes if m["frequency_rad_s"] > 10.5]
    assert len(neighbour) == 1
    assert neighbour[0]["frequency_rad_s"] == pytest.approx(NEIGHBOUR.imag, rel=1e-8)
    assert neighbour[0]["linear_frequency_rad_s"] == pytest.approx(PREDICTED_NEIGHBOUR.imag)


def _noisy(relative_rms: float, seed: int) -> np.ndarray:
    y = _two_modes()
    rng = np.random.default_rng(seed)
    return y + relative_rms * float(np.sqrt(np.mean(y**2))) * rng.normal(size=y.size)


def _target_zeta(fit) -> float:
    near = [p for p in fit.poles_1_s if abs(p.imag - TARGET.imag) < 0.3]
    assert near, f"no pole near {TARGET.imag} rad/s in {fit.poles_1_s}"
    return -near[0].real / abs(near[0])


@pytest.mark.parametrize("seed", range(10))
def test_noise_above_the_bound_is_not_identified_and_the_run_does_not_pass(seed):
    fit = free_fit(TIME_S, _noisy(0.03, seed), DT_S)  # 3 % RMS noise: 3x the 1 % bound
    # a model that leaves the noise: residual ~0.03 (measured 0.027..0.038 over 10 seeds)
    assert fit.residual > FIT_RESIDUAL_BOUND
    assert not fit.identified
    run = dataclasses.replace(
        failed_run("kick_100mps_closed", 100.0, ""),
        completed=True,
        checks=(),
        nonlinear_damping_ratio=fit.damping_ratio,
        linear_damping_ratio=0.025,
        fit_residual=fit.residual,
        identified=fit.identified,
        fit_note=fit.why_not,
    )
    checks = run_checks(run, require_decay=True, tol=0.01, limits=(0.26, 3.5))
    by_name = {c.name: c for c in checks}
    assert by_name[FIT_CHECK].passed is False
    assert "not identified" in by_name[FIT_CHECK].reason
    assert dataclasses.replace(run, checks=checks).passed is False


def test_noise_below_the_bound_is_identified_near_the_true_damping():
    errors = []
    for seed in range(10):
        fit = free_fit(TIME_S, _noisy(0.002, seed), DT_S)
        assert fit.identified, (seed, fit.why_not)
        assert fit.residual == pytest.approx(0.002, rel=0.2)  # the noise itself
        errors.append(abs(_target_zeta(fit) - 0.025))
    # 0.2 % noise on 1.5 s of two modes 1 rad/s apart: measured up to 3.6e-3 over these
    # seeds; 5e-3 is half the 0.01 agreement the verification requires
    assert max(errors) < 5e-3


def test_a_mixed_random_system_gives_its_eigenvalues():
    # three pairs (one at zeta 0.72: a third of a cycle in 1 s) and two real lags, mixed into
    # every state: the free response y_n = c A^n x0 holds all of them
    dt = DT_S
    poles = [complex(-2.09, 2.0), complex(-0.8, 18.0), complex(-9.0, 60.0)]
    A = np.zeros((8, 8))
    for i, s in enumerate(poles):
        zd = np.exp(s * dt)
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[zd.real, -zd.imag], [zd.imag, zd.real]]
    A[6:, 6:] = np.diag([math.exp(-40 * dt), math.exp(-300 * dt)])
    rng = np.random.default_rng(3)
    T = rng.normal(size=(8, 8)) + 3 * np.eye(8)
    A = T @ A @ np.linalg.inv(T)
    c, x = rng.normal(size=8), rng.normal(size=8)
    y = np.empty(200)
    for k in range(y.size):
        y[k], x = c @ x, A @ x
    fit = free_fit(dt * np.arange(y.size), y, dt)
    assert fit.identified and fit.order == 8
    expected = sorted(poles + [complex(-40.0, 0.0), complex(-300.0, 0.0)], key=abs)
    # exact model: round-off of an order-8 ERA and refinement (measured 1e-9)
    np.testing.assert_allclose(fit.poles_1_s, expected, atol=1e-6)


def _kick_state(loop, case, speed_m_s: float) -> np.ndarray:
    """The loop state of the verification's 0.2 deg tip-twist kick (modal offsets only)."""
    from aeroservo.coupled.march import Disturbance
    from aeroservo.coupled.system import AeroelasticSystem

    system = AeroelasticSystem(case, speed_m_s=speed_m_s, alpha_rad=math.radians(1.2))
    n_q = len(system.model.labels)
    dq, _ = Disturbance(tip_twist_rad=math.radians(0.2)).apply(system, np.zeros(n_q), np.zeros(n_q))
    labels = list(loop.state_labels)
    x0 = np.zeros(len(labels))
    for i, lab in enumerate(system.model.labels):
        x0[labels.index(f"q_{lab}")] = dq[i]
    return x0


def test_the_linear_closed_loops_own_response_gives_its_eigenvalue(coarse_model_100):
    from aeroservo.controllers import close_loop
    from aeroservo.verify import thesis_velocity_law

    case, model = coarse_model_100
    law = thesis_velocity_law(case, -1.0, 10.0, [100.0])
    loop = close_loop(model.system, law, speed_m_s=100.0)
    A = np.asarray(loop.A)
    c = np.asarray(loop.C)[list(loop.output_labels).index("tip_twist_rad")]
    x = _kick_state(loop, case, 100.0)
    dt = float(loop.dt)
    y = np.empty(int(round(1.0 / dt)))  # the 1 s record of the verification tests
    for k in range(y.size):
        y[k], x = c @ x, A @ x
    fit = free_fit(dt * np.arange(y.size), y, dt)
    assert fit.identified, fit.why_not
    eig = np.log(np.linalg.eigvals(A).astype(complex)) / dt
    nearest = eig[np.argmin(np.abs(eig - fit.pole_1_s))]
    # the torsion (flutter) branch the law damps: ~17 rad/s, zeta ~0.15
    assert 10 < nearest.imag < 25 and 0.1 < -nearest.real / abs(nearest) < 0.2
    # the loop's dense eigenvalue, not a prediction handed to the fit: measured 5e-6 in zeta
    # (order ~14 of a 100+-state loop); 1e-4 is 100x below the 0.01 requirement
    assert fit.damping_ratio == pytest.approx(-nearest.real / abs(nearest), abs=1e-4)
    assert fit.frequency_rad_s == pytest.approx(nearest.imag, rel=1e-4)


@pytest.mark.slow
def test_a_march_where_linear_and_nonlinear_agree_is_identified_and_passes(coarse_case):
    from aeroservo.verify import thesis_velocity_law, verify_controller

    law = thesis_velocity_law(coarse_case, -1.0, 10.0, [100.0])
    result = verify_controller(
        coarse_case,
        law,
        speeds_m_s=[100.0],
        alpha_rad=math.radians(1.2),
        duration_s=1.0,
        open_loop=False,
    )
    (run,) = result.runs
    assert run.identified, run.fit_note
    # the nonlinear march at a 0.2 deg kick is the linear loop up to ~1 % (measured fit
    # residual 2.6e-5): far inside the bound
    assert run.fit_residual < 0.1 * FIT_RESIDUAL_BOUND
    closed = result.eigenvalues[100.0]["closed"]
    zeta = -closed.real / np.abs(closed)
    assert np.min(np.abs(zeta - run.linear_damping_ratio)) < 1e-12  # paired with an eigenvalue
    # measured 4.9e-5 (the seeded fit gave 4e-5); 2e-3 as in tests/verify/test_verify.py
    assert abs(run.nonlinear_damping_ratio - run.linear_damping_ratio) < 2e-3
    assert run.passed, run.reasons


def test_a_mode_the_prediction_does_not_have_fails_the_agreement():
    # the prediction holds the target only: the identified neighbour (carrying ~58 % of the
    # response's energy) has no partner once the target is paired, and the run fails
    from aeroservo.verify.checks import AGREEMENT_CHECK

    fit = free_fit(TIME_S, _two_modes(), DT_S)
    modes = pair_modes(fit, [TARGET, _pole(0.02, 40.0)])
    unpaired = [m for m in modes if m["linear_damping_ratio"] is None]
    assert [round(m["frequency_rad_s"], 6) for m in unpaired] == [round(NEIGHBOUR.imag, 6)]
    reported = modes[0]
    run = dataclasses.replace(
        failed_run("kick_100mps_closed", 100.0, ""),
        completed=True,
        checks=(),
        nonlinear_damping_ratio=reported["nonlinear_damping_ratio"],
        linear_damping_ratio=reported["linear_damping_ratio"],
        fitted_modes=tuple(modes),
        fit_residual=fit.residual,
        identified=fit.identified,
    )
    checks = {c.name: c for c in run_checks(run, require_decay=True, tol=0.01, limits=(1, 9))}
    assert checks[FIT_CHECK].passed is True
    assert checks[AGREEMENT_CHECK].passed is False
    assert "no predicted pole" in checks[AGREEMENT_CHECK].reason
