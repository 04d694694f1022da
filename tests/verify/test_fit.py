"""The damping fit that uses the linear loop's modes (aeroservo.verify.fit).

References: for a linear response the fit's model is exact, so it must return the
eigenvalue it is compared with — on a synthetic system with known poles, and on the wing's
full-order closed loop marched from the kick (its eigenvalues from a dense
eigen-decomposition). The case where a free pencil fit fails (a mode at 2.8 rad/s with
zeta 0.75, a quarter of a cycle in a 1 s record) is the one checked. The verification no
longer uses this fit (it is seeded from the prediction): its runs are judged by the free
fit (tests/verify/test_free_fit.py), and the overdamped march is the run where the two
part ways.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo.verify.fit import fit_predicted_modes, modal_residues


def _block(s: complex, dt: float) -> np.ndarray:
    """Real 2x2 discrete block of the pole pair s, s*."""
    z = np.exp(s * dt)
    return np.array([[z.real, -z.imag], [z.imag, z.real]])


def test_the_fit_recovers_a_heavily_damped_pole_of_a_linear_response_exactly():
    dt = 0.005
    poles = [complex(-2.09, 2.0), complex(-0.8, 18.0), complex(-9.0, 60.0)]  # zeta 0.72 first
    blocks = [_block(s, dt) for s in poles]
    A = np.zeros((8, 8))
    for i, b in enumerate(blocks):
        A[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = b
    A[6:, 6:] = np.diag([math.exp(-40 * dt), math.exp(-300 * dt)])  # fast real lags
    rng = np.random.default_rng(3)
    T = rng.normal(size=(8, 8)) + 3 * np.eye(8)  # mix the modes into every state
    A = T @ A @ np.linalg.inv(T)
    c, x0 = rng.normal(size=8), rng.normal(size=8)
    n = 200  # 1 s: a third of a cycle of the slow pair
    y = np.empty(n)
    x = x0.copy()
    for k in range(n):
        y[k] = c @ x
        x = A @ x
    z, residues, _ = modal_residues(A, c, x0)
    slow = int(np.argmin(np.abs(np.log(z) / dt - poles[0])))
    fit = fit_predicted_modes(np.arange(n) * dt, y, z, residues, dt, refine=[slow])
    assert fit.linear_pole_1_s == pytest.approx(poles[0], abs=1e-9)
    # exact model: only round-off and the optimiser's tolerance (xtol 1e-12) remain
    assert abs(fit.pole_1_s - fit.linear_pole_1_s) < 1e-6
    assert fit.residual < 1e-9


def test_the_fit_reports_the_mode_that_decides_decay():
    # two pairs of equal amplitude: the lightly damped one (zeta 0.03) is the reported mode
    dt, n = 0.004, 400
    s1, s2 = complex(-0.3, 10.0), complex(-8.0, 25.0)
    t = np.arange(n) * dt
    y = np.exp(s1.real * t) * np.cos(s1.imag * t) + np.exp(s2.real * t) * np.cos(s2.imag * t)
    z = np.exp(np.array([s1, s1.conjugate(), s2, s2.conjugate()]) * dt)
    residues = np.array([0.5, 0.5, 0.5, 0.5], dtype=complex)
    fit = fit_predicted_modes(t, y, z, residues, dt, refine=[0, 2])
    assert fit.pole_1_s == pytest.approx(s1, abs=1e-8)
    assert fit.damping_ratio == pytest.approx(-s1.real / abs(s1), abs=1e-10)


@pytest.fixture(scope="module")
def overdamped(coarse_case):
    """The thesis's (-5, 50) law at 125 m/s on the 2 x 8 lattice: its torsion branch moves to
    2.8 rad/s with zeta 0.75, a quarter of a cycle in a 1 s record."""
    from aeroservo.verify import thesis_velocity_law, verify_controller

    law = thesis_velocity_law(coarse_case, -5.0, 50.0, [125.0])
    result = verify_controller(
        coarse_case,
        law,
        speeds_m_s=[125.0],
        alpha_rad=math.radians(1.2),
        duration_s=1.0,
        open_loop=False,
    )
    return coarse_case, law, result


def _kick_state(loop, case, run):
    """The loop's initial state of the kick (first torsion mode), built from the modal
    model directly."""
    from aeroservo.coupled.march import Disturbance
    from aeroservo.coupled.system import AeroelasticSystem

    system = AeroelasticSystem(case, speed_m_s=run.speed_m_s, alpha_rad=run.alpha_rad)
    n_q = len(system.model.labels)
    dq, _ = Disturbance(tip_twist_rad=math.radians(0.2)).apply(system, np.zeros(n_q), np.zeros(n_q))
    labels = list(loop.state_labels)
    x0 = np.zeros(len(labels))
    for i, lab in enumerate(system.model.labels):
        x0[labels.index(f"q_{lab}")] = dq[i]
    return x0


@pytest.mark.slow
def test_the_fit_of_the_linear_closed_loop_history_recovers_its_eigenvalue(overdamped):
    from aeroservo.controllers import close_loop
    from aeroservo.linear import linearize
    from aeroservo.results import dominant_mode

    case, law, result = overdamped
    (run,) = result.runs
    model = linearize(case, speed_m_s=125.0, alpha_rad=run.alpha_rad)
    loop = close_loop(model.system, law, speed_m_s=125.0)
    c = np.asarray(loop.C)[list(loop.output_labels).index("tip_twist_rad")]
    z, residues, _ = modal_residues(np.asarray(loop.A), c, _kick_state(loop, case, run))
    s = np.log(z.astype(complex)) / run.dt_s
    slow = np.flatnonzero((s.imag > 0.1) & (s.imag < 20))  # the torsion branch, 2.8 rad/s
    twist = run.linear["tip_twist_rad"]
    fit = fit_predicted_modes(run.time_s, twist, z, residues, run.dt_s, refine=slow)
    assert fit.linear_damping_ratio > 0.7  # the overdamped branch
    # an exact model of the linear response: measured below 1e-5; 1e-4 leaves room for
    # the optimiser on the 40-pole basis while 100x below the 0.01 requirement
    assert abs(fit.damping_ratio - fit.linear_damping_ratio) < 1e-4
    # a free pencil fit of the same history is what failed (measured 0.53 against 0.75)
    pencil = dominant_mode(run.time_s, twist, fit_window=0.6)
    assert abs(pencil.damping_ratio - fit.linear_damping_ratio) > 0.05


@pytest.mark.slow
def test_the_march_of_an_overdamped_loop_is_not_passed_on_a_seeded_fit(overdamped):
    """The seeded fit called this run agreement (6.1e-4); the free fit does not."""
    from aeroservo.verify.fit import free_fit

    _, _, result = overdamped
    (run,) = result.runs
    nl, lin = run.nonlinear["tip_twist_rad"], run.linear["tip_twist_rad"]
    # the march leaves the linear history by 9.4 % RMS (measured) in this 1 s record
    assert np.sqrt(np.mean((nl - lin) ** 2)) > 0.03 * np.sqrt(np.mean(nl**2))
    # the same free fit of the linear history finds the loop's eigenvalue (measured 2e-4,
    # order spread 5.7e-4): the record is long enough for the linear response
    linear_fit = free_fit(run.time_s, lin, run.dt_s)
    assert linear_fit.identified, linear_fit.why_not
    assert abs(linear_fit.damping_ratio - run.linear_damping_ratio) < 2e-3
    # the free fit of the march either is not identified (the 8 x 2 lattice with the default
    # shed placement: the damping moves by 0.011 with the order) or identifies a mode away
    # from the linear one (this fixture, the thesis's placement: zeta 0.796 against 0.736,
    # residual 1.6e-5, stable with the order); either way the run is not passed, and the
    # failure names which
    from aeroservo.verify.checks import AGREEMENT_CHECK, FIT_CHECK

    assert run.passed is False
    failed = {c.name for c in run.checks if c.passed is False}
    assert failed & {FIT_CHECK, AGREEMENT_CHECK}, run.reasons
    if run.identified:
        assert abs(run.nonlinear_damping_ratio - run.linear_damping_ratio) > 0.01
    closed = result.eigenvalues[125.0]["closed"]
    zeta = -closed.real / np.abs(closed)
    # the linear value it is reported beside is the loop's eigenvalue paired after the fit
    assert np.min(np.abs(zeta - run.linear_damping_ratio)) < 1e-9
