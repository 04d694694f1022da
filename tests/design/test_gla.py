"""Gust-load alleviation's predictions (aeroservo.design.gla) against closed forms.

Each test compares with something the module does not compute: the exact von Kármán
spectrum and its integral, the spectrum of a lag integrated by quadrature, the analytic
response of a lag to a 1-cos gust, SciPy's Lyapunov solver and finite differences.
"""

from __future__ import annotations

import math

import casadi as ca
import control as ct
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from conftest import gust_plant

from aeroservo import signals
from aeroservo.design.closed_loop import closed_loop_matrices
from aeroservo.design.gla import (
    VON_KARMAN_FILTER,
    design_gust_velocity_m_s,
    discrete_lyapunov_symbolic,
    gust_load_constraints,
    gust_load_matrices,
    gust_load_objective,
    one_minus_cosine_peaks,
    predict_gust_loads,
    turbulence_rms,
    von_karman_filter,
    von_karman_spectrum,
)
from aeroservo.design.output_feedback import ControllerStructure
from aeroservo.design.plant import design_plant
from aeroservo.design.spec import GustLoadSpec, parse_spec
from aeroservo.errors import CaseError


def _lag(time_constant_s: float, dt_s: float) -> ct.StateSpace:
    """``y' = (w - y) / T`` sampled with a zero-order hold (the gust held over each step)."""
    T = time_constant_s
    cont = ct.ss(-1.0 / T, 1.0 / T, 1.0, 0.0)
    d = ct.sample_system(cont, dt_s)
    return ct.ss(
        d.A,
        d.B,
        d.C,
        d.D,
        dt_s,
        inputs=[signals.GUST_VELOCITY],
        outputs=[signals.ROOT_BENDING_MOMENT],
    )


def _filter_spectrum(omega, tau):
    """The filter's one-sided spectrum ``|H(i omega)|^2 / pi`` written from its coefficients."""
    k, b1, b2, a1, a2, a3 = VON_KARMAN_FILTER
    x = tau * omega
    num = (1 + (b1 * x) ** 2) * (1 + (b2 * x) ** 2)
    return (
        k * tau / math.pi * num / ((1 + (a1 * x) ** 2) * (1 + (a2 * x) ** 2) * (1 + (a3 * x) ** 2))
    )


def test_von_karman_spectrum_integrates_to_sigma_squared():
    # the exact spectrum's integral is sigma^2 (the 1.339 constant makes it so)
    var = scipy.integrate.quad(
        lambda w: von_karman_spectrum(w, 65.0, 762.0, 2.0), 0.0, np.inf, limit=1000
    )[0]
    assert var == pytest.approx(4.0, rel=1e-4)  # quad's own accuracy on the x^-5/3 tail


def test_filter_matches_von_karman_spectrum_over_the_fitted_band():
    # the fit's measured minimax error: |log Phi_filter/Phi| = 0.1171 after rounding the
    # coefficients to 4 digits (module notes); the filter's own frequency response is used
    L, V = 762.0, 65.0
    tau = L / V
    f = von_karman_filter(L, V)
    omega = np.logspace(-2, 4, 400) / tau
    mag2 = np.abs(np.asarray(f(1j * omega)).ravel()) ** 2
    ratio = mag2 / math.pi / von_karman_spectrum(omega, V, L)
    assert np.max(np.abs(np.log(ratio))) < 0.118


def test_filter_variance_against_the_spectrum_integral():
    # continuous filter: variance by the continuous Lyapunov equation (unit-intensity noise)
    # against the exact spectrum's sigma^2: the fit's measured variance excess is 1.30 %
    L, V, sigma = 762.0, 65.0, 3.0
    f = von_karman_filter(L, V, sigma_m_s=sigma)
    A, B, C = (np.asarray(M) for M in (f.A, f.B, f.C))
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    exact = scipy.integrate.quad(
        lambda w: von_karman_spectrum(w, V, L, sigma), 0.0, np.inf, limit=1000
    )[0]
    assert (C @ P @ C.T).item() / exact == pytest.approx(1.0130, abs=5e-4)
    # discretised at the march's step (4 ms) the noise held over each step changes it by
    # less than 1e-4 (the filter's fastest time constant is 6.8 ms x 1e3 / 1e3 of tau)
    rms = turbulence_rms(
        ct.ss(
            [[0.0]],
            [[1.0]],
            [[0.0]],
            [[1.0]],
            0.004,
            inputs=[signals.GUST_VELOCITY],
            outputs=[signals.TIP_TWIST],
        ),
        [signals.TIP_TWIST],
        speed_m_s=V,
        scale_m=L,
        sigma_m_s=sigma,
    )
    assert rms[signals.TIP_TWIST] ** 2 / ((C @ P @ C.T).item()) == pytest.approx(1.0, abs=1e-4)


def test_lag_rms_in_turbulence_against_its_spectrum_integral():
    # RMS of y' = (w - y)/T by the discrete Lyapunov solve against the quadrature of the
    # lag's output spectrum Phi_filter(omega) / (1 + omega^2 T^2); the zero-order hold of the
    # noise at dt = 1e-4 s moves the variance by ~1e-7 (measured at dt = 1e-3: 1.2e-5)
    T, V, L, dt = 0.05, 50.0, 100.0, 1e-4
    exact = scipy.integrate.quad(
        lambda w: _filter_spectrum(w, L / V) / (1.0 + (w * T) ** 2),
        0.0,
        np.inf,
        limit=2000,
        epsabs=0.0,
        epsrel=1e-12,
    )[0]
    rms = turbulence_rms(_lag(T, dt), [signals.ROOT_BENDING_MOMENT], speed_m_s=V, scale_m=L)
    assert rms[signals.ROOT_BENDING_MOMENT] ** 2 == pytest.approx(exact, rel=1e-5)


def _lag_one_minus_cosine(t, T, U, omega):
    """Analytic response of ``y' = (w - y)/T`` from rest to ``w = U/2 (1 - cos omega t)``."""
    wt = omega * T
    step = 1.0 - np.exp(-t / T)
    harmonic = (np.cos(omega * t) + wt * np.sin(omega * t) - np.exp(-t / T)) / (1.0 + wt**2)
    return 0.5 * U * (step - harmonic)


@pytest.mark.parametrize("gradient_m", [9.0, 40.0, 107.0])
def test_one_minus_cosine_on_a_lag_against_its_analytic_response(gradient_m):
    # the peak lies inside the gust (the lag decays once w = 0); the gust held over each
    # step delays the response by dt/2 (the peak's value unchanged to O(dt^2)) and the
    # samples miss the peak's instant by at most dt/2: a relative error ~ (omega dt)^2 / 8,
    # below 1e-6 at dt = 1e-4 s (omega = pi V / H <= 21 rad/s)
    T, V, U, dt = 0.05, 60.0, 12.0, 1e-4
    omega = math.pi * V / gradient_m
    t = np.linspace(0.0, 2.0 * gradient_m / V, 200001)
    exact = float(np.max(np.abs(_lag_one_minus_cosine(t, T, U, omega))))
    peak = one_minus_cosine_peaks(
        _lag(T, dt),
        [signals.ROOT_BENDING_MOMENT],
        speed_m_s=V,
        gradient_m=gradient_m,
        gust_velocity_m_s=U,
        settle_s=0.1,
    )
    assert peak[signals.ROOT_BENDING_MOMENT] == pytest.approx(exact, rel=1e-5)


def test_design_gust_velocity_follows_cs25_341a5():
    assert design_gust_velocity_m_s(107.0, 17.07) == pytest.approx(17.07)
    assert design_gust_velocity_m_s(9.0, 10.0) == pytest.approx(10.0 * (9 / 107) ** (1 / 6))
    with pytest.raises(CaseError, match="gradient_m = 120.0"):
        design_gust_velocity_m_s(120.0, 17.07)


def test_discrete_lyapunov_symbolic_equals_scipy_to_round_off():
    rng = np.random.default_rng(4)
    A = rng.normal(size=(6, 6))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    Q = rng.normal(size=(6, 2))
    Q = Q @ Q.T
    a = ca.MX.sym("a", 6, 6)
    f = ca.Function("P", [a], [discrete_lyapunov_symbolic(a, ca.DM(Q))])
    P = np.array(f(A))
    assert (
        np.max(np.abs(P - scipy.linalg.solve_discrete_lyapunov(A, Q)))
        < 1e-12 * np.max(np.abs(P)) * 100
    )


def _terms(plant, structure, theta):
    mats = gust_load_matrices(plant)
    loop = closed_loop_matrices(mats, *structure.discrete(theta, plant.speed_m_s, plant.dt_s))
    return gust_load_objective(loop, plant), gust_load_constraints(loop, plant).g


def test_symbolic_objective_and_constraints_equal_numeric_and_gradient_matches_fd(toy):
    # at random parameters of a static two-gain law (kept where the loop is stable): the MX
    # value against the NumPy path (SciPy's Lyapunov solver) to round-off, and the CasADi
    # gradient against central differences of the NumPy path (step 1e-6 of the unit box:
    # truncation ~1e-12, round-off ~1e-10 relative)
    plant = gust_plant(toy)
    structure = ControllerStructure(plant.sensors, (0.05, 0.05))
    theta = ca.MX.sym("theta", structure.n_params)
    f_sym, g_sym = _terms(plant, structure, theta)
    fn = ca.Function("gla", [theta], [f_sym, g_sym, ca.jacobian(f_sym, theta)])
    rng = np.random.default_rng(1)
    checked = 0
    for th in rng.uniform(-1.0, 1.0, (8, structure.n_params)):
        A = closed_loop_matrices(plant.matrices(), *structure.discrete(th, 60.0, plant.dt_s))[0]
        if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
            continue
        f, g, grad = (np.array(x, dtype=float).ravel() for x in fn(th))
        f_num, g_num = _terms(plant, structure, th)
        assert f[0] == pytest.approx(float(f_num), rel=1e-9)
        np.testing.assert_allclose(g, g_num, rtol=1e-9, atol=1e-14)
        h = 1e-6
        fd = [
            (
                float(_terms(plant, structure, th + h * e)[0])
                - float(_terms(plant, structure, th - h * e)[0])
            )
            / (2 * h)
            for e in np.eye(structure.n_params)
        ]
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8 * abs(f[0]))
        checked += 1
    assert checked >= 3


def test_gust_terms_refuse_a_plant_without_the_root_bending_moment(toy):
    plant = design_plant(
        toy(60.0),
        [signals.TWIST_RATE],
        {signals.TIP_TWIST: 0.0175},
        max_deflection_rad=0.26,
        max_rate_rad_s=3.5,
        speed_m_s=60.0,
    )
    with pytest.raises(CaseError, match="lacks \\['root_bending_moment_N_m'\\]"):
        gust_load_matrices(plant)


def test_prediction_of_no_feedback_is_the_open_loop(toy):
    # a zero gain: the closed loop's loads are the open loop's, so the reductions are 0 and
    # the twist ratio 1 (the two paths run the loops through the same code, but the open
    # loop here is the bare wing model, the closed one close_loop's assembly)
    from aeroservo.controllers import StaticOutputFeedback, close_loop

    wing = toy(60.0)
    loop = close_loop(wing, StaticOutputFeedback([signals.TWIST_RATE], [[0.0]]), speed_m_s=60.0)
    p = predict_gust_loads(
        loop,
        wing,
        speed_m_s=60.0,
        surface_limits={"aileron": (0.26, 3.5)},
        spec=GustLoadSpec(gradients_m=[9.0, 30.0]),
    )
    for r in p.gust_rows:
        assert r["peak_rbm_reduction"] == pytest.approx(0.0, abs=1e-12)
        assert r["max_deflection_deg"]["aileron"] == 0.0
    assert p.turbulence["tip_twist_rms_ratio"] == pytest.approx(1.0, abs=1e-12)
    assert not p.passed and "RMS root bending moment reduction" in p.failures[0]
    assert p.to_json()["gust"][0]["gradient_m"] == 9.0


def test_spec_without_gust_loads_dumps_as_before():
    # the work folder's key hashes the spec's JSON: an unset [gust_loads] must not enter it
    assert "gust_loads" not in parse_spec({}).model_dump_json()
    spec = parse_spec({"gust_loads": {"rms_rbm_reduction": 0.3}})
    assert spec.gust_loads.rms_rbm_reduction == 0.3
    with pytest.raises(CaseError, match="gust_loads"):
        parse_spec({"gust_loads": {"gradients_m": [200.0]}})


def test_surface_rows_of_a_two_surface_loop_against_a_plain_simulation():
    # a law on two surfaces (verify.surfaces.surface_closed_loop names each one's deflection):
    # each surface's peak deflection and backward-difference rate in a 1-cos gust against
    # control.forced_response of the same loop and numpy's diff of its deflection
    from aeroservo.controllers import StateSpaceController
    from aeroservo.verify.surfaces import surface_closed_loop

    A = np.array([[0.99, 0.05], [-0.4, 0.98]])
    B = np.array([[0.0, 0.0, 0.01], [0.02, 0.03, 0.1]])
    C = np.array([[0.0, 1.0], [1.0, 0.0], [300.0, 20.0]])
    names = [signals.TWIST_RATE, signals.TIP_TWIST, signals.ROOT_BENDING_MOMENT]
    inputs = ["flap_deflection_rad", "aileron_deflection_rad", signals.GUST_VELOCITY]
    plant = ct.ss(A, B, C, np.zeros((3, 3)), 0.01, inputs=inputs, outputs=names)
    law = StateSpaceController(
        np.zeros((0, 0)),
        np.zeros((0, 1)),
        np.zeros((2, 0)),
        [[-0.3], [-0.5]],
        [signals.TWIST_RATE],
        outputs=("flap_command_rad", "aileron_command_rad"),
    )
    loop = surface_closed_loop(plant, law, speed_m_s=50.0)
    V, H, U = 50.0, 20.0, 3.0
    peak = one_minus_cosine_peaks(
        loop,
        [signals.ROOT_BENDING_MOMENT],
        speed_m_s=V,
        gradient_m=H,
        gust_velocity_m_s=U,
        settle_s=4.0,
        surfaces=["flap", "aileron"],
    )
    n = int(math.ceil((2 * H / V + 4.0) / 0.01))
    s = V * 0.01 * np.arange(n)
    w = np.where(s <= 2 * H, 0.5 * U * (1 - np.cos(np.pi * s / H)), 0.0)
    resp = ct.forced_response(loop[:, signals.GUST_VELOCITY], T=0.01 * np.arange(n), U=w)
    out = list(loop.output_labels)
    for name in ("flap", "aileron"):
        beta = resp.outputs[out.index(f"{name}_deflection_rad")]
        rate = np.diff(beta, prepend=0.0) / 0.01
        assert peak[f"{name}_deflection_rad"] == pytest.approx(np.max(np.abs(beta)), rel=1e-12)
        assert peak[f"{name}_rate_rad_s"] == pytest.approx(np.max(np.abs(rate)), rel=1e-12)
    rbm = resp.outputs[out.index(signals.ROOT_BENDING_MOMENT)]
    assert peak[signals.ROOT_BENDING_MOMENT] == pytest.approx(np.max(np.abs(rbm)), rel=1e-12)


def test_ipopt_with_the_gust_terms_beats_a_constrained_grid(toy):
    # the gust terms as an NLP over two models (a static two-gain law on the toy wing at 50
    # and 70 m/s): IPOPT's optimum is feasible by the NumPy path and no worse than the best
    # feasible point of an 11 x 11 grid of the box (NumPy path); the tip-twist limit binds
    # (the optimum without it violates it), so the constraint rows are exercised
    from aeroservo.design.gla import gust_load_terms

    plants = [gust_plant(toy, v) for v in (50.0, 70.0)]
    structure = ControllerStructure(plants[0].sensors, (0.05, 0.05))
    theta = ca.MX.sym("theta", 2)

    def solve(spec):
        t = gust_load_terms(plants, structure, theta, spec)
        nlp = {"x": theta, "f": t.objective, "g": t.g}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
        s = ca.nlpsol("gla", "ipopt", nlp, opts)
        r = s(x0=[0.0, 0.0], lbx=-1.0, ubx=1.0, lbg=t.lower, ubg=t.upper)
        assert s.stats()["return_status"] == "Solve_Succeeded"
        return np.array(r["x"]).ravel()

    spec = GustLoadSpec(
        rms_rbm_reduction=0.0, tip_twist_rms_rise=0.03, turbulence_intensity_m_s=5.0
    )
    x = solve(spec)
    at_x = gust_load_terms(plants, structure, x, spec)
    assert np.all(at_x.g <= at_x.upper + 1e-9)
    best = math.inf
    for th in (
        np.array(np.meshgrid(np.linspace(-1, 1, 11), np.linspace(-1, 1, 11))).reshape(2, -1).T
    ):
        loops = [
            closed_loop_matrices(p.matrices(), *structure.discrete(th, p.speed_m_s, p.dt_s))
            for p in plants
        ]
        if any(np.max(np.abs(np.linalg.eigvals(lp[0]))) >= 1.0 for lp in loops):
            continue
        t = gust_load_terms(plants, structure, th, spec)
        if np.all(t.g <= t.upper):
            best = min(best, float(t.objective))
    assert float(at_x.objective) <= best * (1.0 + 1e-9)
    free = solve(spec.model_copy(update={"tip_twist_rms_rise": 10.0}))
    at_free = gust_load_terms(plants, structure, free, spec)
    assert np.any(at_free.g > at_free.upper)
