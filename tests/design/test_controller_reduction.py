"""Controller-order reduction (``aeroservo.design.reduce.reduce_controller``) and its use by
the LQG workflow (``lqg_points[].controller_hankel_tol`` / ``controller_order``).

References, independent of the reduction code: the balanced-truncation theorem (Enns,
Glover) -- ``sigma_max(K - K_r) <= 2 sum sigma_discarded`` at every frequency -- checked on a
dense grid of the unit circle; the Hankel singular values of the stable part computed
from its two Gramians (scipy's discrete Lyapunov solver) on a block-diagonal compensator
whose stable and unstable parts are known by construction, then hidden by a random
similarity; the unstable eigenvalues, known by construction.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from aeroservo.design.reduce import reduce_controller
from aeroservo.design.spec import load_spec
from aeroservo.errors import CaseError

#: the unstable block: a pair at |z| = 1.08 and a marginal integrator at z = 1
UNSTABLE = np.array([[1.05, 0.25, 0.0], [-0.25, 1.05, 0.0], [0.0, 0.0, 1.0]])


def _compensator(seed=0, n_s=24, n_y=3):
    """``(Ad, Bd, Cd, Dd)`` mixing a stable block (poles of modulus 0.3-0.97) and
    :data:`UNSTABLE` by a random similarity, and the stable block's ``(A, B, C)``."""
    rng = np.random.default_rng(seed)
    As = np.zeros((n_s, n_s))
    for k in range(n_s // 2):
        r, th = rng.uniform(0.3, 0.97), rng.uniform(0.05, 3.0)
        As[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = r * np.array(
            [[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]]
        )
    n_u = UNSTABLE.shape[0]
    Bs, Cs = rng.standard_normal((n_s, n_y)), rng.standard_normal((1, n_s))
    Bu, Cu = rng.standard_normal((n_u, n_y)), rng.standard_normal((1, n_u))
    A = scipy.linalg.block_diag(As, UNSTABLE)
    B, C = np.vstack([Bs, Bu]), np.hstack([Cs, Cu])
    T = rng.standard_normal((n_s + n_u, n_s + n_u)) + 3.0 * np.eye(n_s + n_u)
    Ti = np.linalg.inv(T)
    D = 0.1 * rng.standard_normal((1, n_y))
    return (T @ A @ Ti, T @ B, C @ Ti, D), (As, Bs, Cs)


def _response(ctrl, z):
    A, B, C, D = ctrl
    return C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D


def _hsv_by_gramians(As, Bs, Cs):
    P = scipy.linalg.solve_discrete_lyapunov(As, Bs @ Bs.T)
    Q = scipy.linalg.solve_discrete_lyapunov(As.T, Cs.T @ Cs)
    return np.sort(np.sqrt(np.abs(np.linalg.eigvals(P @ Q))))[::-1]


@pytest.mark.parametrize(
    "tol, scale", [(1e-1, None), (1e-2, None), (1e-3, None), (1e-2, [0.05, 0.5, 50.0])]
)
def test_error_on_a_dense_frequency_grid_is_within_the_bound(tol, scale):
    """With ``input_scale`` the bound is on ``(K - K_r) W``, ``W = diag(scale)`` (here the
    preset's sensor noise rms)."""
    full, _ = _compensator()
    red = reduce_controller(*full, 0.01, hankel_tol=tol, input_scale=scale)
    assert red.n_unstable == 3 and red.order < red.full_order
    W = np.eye(3) if scale is None else np.diag(scale)
    # 8001 points on [1e-3, pi] (not z = 1: the integrator's pole; the poles' angles >= 0.05
    # rad, moduli <= 0.97: the peaks are ~0.03 rad wide, each sampled by ~70 points)
    worst = max(
        np.linalg.svd((_response(full, z) - _response(red.controller, z)) @ W, compute_uv=False)[0]
        for z in np.exp(1j * np.linspace(1e-3, math.pi, 8001))
    )
    # the theorem, with room for the round-off of the two 27-state solves per point
    assert worst <= red.error_bound * (1 + 1e-9) + 1e-10
    assert red.error_bound <= tol * red.hankel_singular_values[0]
    # and the bound means something: the error reaches at least the first discarded value
    # (the Hankel norm of the error is >= sigma_{r+1}; its H-inf norm is larger still), up
    # to the grid's sampling of the peak (5 %)
    first_discarded = red.hankel_singular_values[red.order - red.n_unstable]
    assert worst >= 0.95 * first_discarded


def test_unstable_and_marginal_part_is_kept_exactly():
    full, _ = _compensator(seed=1)
    red = reduce_controller(*full, 0.01, order=6)
    assert (red.order, red.n_unstable) == (6, 3)
    lam = np.linalg.eigvals(red.controller[0])
    expected = np.linalg.eigvals(UNSTABLE)
    kept = lam[np.abs(lam) >= 1.0 - 1e-8]
    assert kept.size == 3
    for e in expected:
        assert np.min(np.abs(kept - e)) <= 1e-10
    # the remaining three: the balanced stable part's, inside the unit circle
    assert np.sum(np.abs(lam) < 1.0 - 1e-8) == 3


@pytest.mark.parametrize("tol", [0.3, 3e-2, 3e-3, 3e-4])
def test_order_is_the_smallest_whose_bound_meets_the_tolerance(tol):
    full, (As, Bs, Cs) = _compensator(seed=2)
    hsv = _hsv_by_gramians(As, Bs, Cs)
    red = reduce_controller(*full, 0.02, hankel_tol=tol)
    # sqrt(eig(P Q)) carries an absolute error ~ eps cond(T)^2 sigma_1 (measured 1e-10 sigma_1
    # on the smallest values, 0.3 % of them), the stable/unstable split of SLICOT its own
    np.testing.assert_allclose(red.hankel_singular_values, hsv, rtol=1e-7, atol=1e-8 * hsv[0])
    bounds = [2.0 * hsv[r:].sum() for r in range(hsv.size + 1)]
    r_s = next(r for r, b in enumerate(bounds) if b <= tol * hsv[0])
    assert r_s > 0 and bounds[r_s - 1] > tol * hsv[0]
    assert red.order == 3 + r_s
    assert red.error_bound == pytest.approx(bounds[r_s], rel=1e-7, abs=1e-7 * hsv[0])
    # the same order given explicitly gives the same compensator (frequency response)
    same = reduce_controller(*full, 0.02, order=red.order)
    z = np.exp(0.7j)
    np.testing.assert_allclose(_response(same.controller, z), _response(red.controller, z))


def test_reduction_errors_name_the_argument():
    full, _ = _compensator()
    A, B, C, D = full
    cases = [
        (dict(), "give exactly one"),
        (dict(hankel_tol=1e-3, order=5), "give exactly one"),
        (dict(hankel_tol=1.5), "hankel_tol = 1.5"),
        (dict(hankel_tol=0.0), "hankel_tol = 0.0"),
        (dict(order=2), "order = 2: the compensator has 3 unstable"),
        (dict(order=99), "order = 99"),
        (dict(order=4.0), "order = 4.0"),
        (dict(order=5, input_scale=[1.0, 0.0, 1.0]), "input_scale = \\[1.0, 0.0, 1.0\\]"),
        (dict(order=5, input_scale=[1.0, 1.0]), "one finite value > 0 per input \\(3\\)"),
    ]
    for kwargs, message in cases:
        with pytest.raises(CaseError, match=message):
            reduce_controller(A, B, C, D, 0.01, **kwargs)
    with pytest.raises(CaseError, match="dt_s = -0.01"):
        reduce_controller(A, B, C, D, -0.01, order=5)
    with pytest.raises(CaseError, match="controller D shape"):
        reduce_controller(A, B, C, np.zeros((1, 2)), 0.01, order=5)
    with pytest.raises(CaseError, match="controller shapes"):
        reduce_controller(A, B[:-1], C, D, 0.01, order=5)


def _spec_text(extra: str) -> str:
    return f"""
name = "t"
structure = "lqg"
sensors = ["bending_acceleration_m_s2", "twist_acceleration_rad_s2"]
sensor_noise_rms = [0.05, 0.5]
[[lqg_points]]
flutter_ratio = 1.28
{extra}
"""


@pytest.mark.parametrize(
    "extra, message",
    [
        ("controller_hankel_tol = 0.0", "lqg_points.0.controller_hankel_tol = 0.0"),
        ("controller_hankel_tol = 1.0", "lqg_points.0.controller_hankel_tol = 1.0"),
        ("controller_order = 0", "lqg_points.0.controller_order = 0"),
        (
            "controller_hankel_tol = 1e-3\ncontroller_order = 8",
            "give controller_hankel_tol or controller_order, not both",
        ),
    ],
)
def test_spec_errors(tmp_path, extra, message):
    path = tmp_path / "spec.toml"
    path.write_text(_spec_text(extra))
    with pytest.raises(CaseError, match=message):
        load_spec(str(path))


def test_spec_accepts_the_reduction_keys(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(_spec_text("controller_hankel_tol = 1e-3"))
    assert load_spec(str(path)).lqg_points[0].controller_hankel_tol == 1e-3


@pytest.mark.slow
def test_workflow_flies_the_reduced_compensator(coarse_case):
    """On the 8 x 2 wing: the preset's flutter-band point alone, designed and certified at
    105 m/s (above this lattice's flutter speed, 75-100 m/s: tests/aeroelastic), with
    ``controller_hankel_tol = 1e-3``; the law flown at that speed and step has the reduced
    order and the frequency response of the point's full discrete LQG compensator reduced
    independently here, and is within the recorded bound of the full one. The open-loop
    flutter point is an input only (it labels the certificates' flutter branch, not checked
    here): round values instead of a sweep keep the test fast."""
    from aeroservo.workflows.design import design_controller

    spec = load_spec("lqg-accelerometers")
    speeds = spec.speeds.model_copy(
        update={
            "speeds_m_s": [105.0],
            "closed_loop_max_flutter_ratio": 0.0,
            "open_loop_flutter_m_s": 90.0,
            "open_loop_flutter_frequency_rad_s": 19.0,
        }
    )
    point = spec.lqg_points[1].model_copy(
        update={"flutter_ratio": None, "speed_m_s": 105.0, "controller_hankel_tol": 1e-3}
    )
    spec = spec.model_copy(
        update={
            "speeds": speeds,
            "lqg_points": [point],
            # absolute noise (the preset's is wing-relative): the check below weighs by it
            "sensor_noise_rms": [0.05, 0.5, 50.0],
            "sensor_noise_ratio": None,
        }
    )
    result = design_controller(coarse_case, spec)
    (red,) = result.reductions
    (cred,) = result.controller_reductions
    full = result.synthesis.controller
    assert cred.full_order == full[0].shape[0] == red.order
    assert cred.order < cred.full_order
    # the workflow weighs the sensors by their noise rms
    mine = reduce_controller(
        *full, red.plant.dt_s, hankel_tol=1e-3, input_scale=spec.sensor_noise_rms
    )
    assert mine.order == cred.order
    dt = red.plant.dt_s
    flown = result.law.for_march(speed_m_s=red.plant.speed_m_s, dt_s=dt).realisation()
    assert flown[0].shape == (cred.order, cred.order)
    for w in np.linspace(0.5, math.pi / dt, 200):
        z = np.exp(1j * w * dt)
        ours, ref = _response(flown, z), _response(mine.controller, z)
        # Tustin(inverse Tustin) = identity up to the round-off of the solves
        np.testing.assert_allclose(ours, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())
        W = np.diag(spec.sensor_noise_rms)
        err = np.linalg.svd((ours - _response(full, z)) @ W, compute_uv=False)[0]
        assert err <= cred.error_bound * (1 + 1e-6) + 1e-12 * np.abs(ref @ W).max()
    rec = result.to_json()["controller_reductions"]
    assert rec[0]["order"] == cred.order and rec[0]["full_order"] == cred.full_order
    assert rec[0]["input_scale"] == list(spec.sensor_noise_rms)
