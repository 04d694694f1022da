"""The uncertainty declaration, its sampling, the structural re-assembly and the Monte Carlo
bookkeeping, each against something independent: scipy's Wilson interval, the Latin
hypercube's strata, the delay's closed-form response, and the full re-linearisation of the
perturbed case where the operating point does not move (there the re-assembly is exact)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import scipy.stats

from aeroservo.config import with_overrides
from aeroservo.errors import AeroservoError, CaseError
from aeroservo.verify.monte_carlo import (
    delayed_realisation,
    requirement_score,
    wilson_interval,
)
from aeroservo.verify.uncertainty import (
    Distribution,
    UncertaintyDeclaration,
    UncertaintyError,
    load_uncertainty,
    perturbed_case,
)


def test_default_declaration_is_the_documented_set():
    p = UncertaintyDeclaration.default().parameters
    assert p["bending_stiffness_factor"].box() == (0.9, 1.1)
    assert p["torsion_stiffness_factor"].box() == (0.9, 1.1)
    assert p["mass_factor"].box() == (0.95, 1.05)
    assert p["actuator_lag_s"].box() == (0.0, 0.020)
    assert p["sensor_delay_steps"].box() == (0.0, 1.0)


def test_toml_round_trip(tmp_path):
    path = tmp_path / "u.toml"
    path.write_text(
        "seed = 7\nsampling = 'random'\n[parameters]\n"
        "mass_factor = { distribution = 'normal', mean = 1.0, sigma = 0.02 }\n"
        "sensor_delay_steps = { distribution = 'uniform', low = 0, high = 2 }\n"
    )
    decl = load_uncertainty(path)
    assert decl.seed == 7 and decl.sampling == "random"
    assert decl.parameters["mass_factor"] == Distribution("normal", mean=1.0, sigma=0.02)
    assert UncertaintyDeclaration.from_dict(decl.to_dict()) == decl


@pytest.mark.parametrize(
    ("data", "names"),
    [
        ({"parameters": {"span_factor": {"distribution": "uniform", "low": 1, "high": 2}}},
         "span_factor"),
        ({"parameters": {"mass_factor": {"distribution": "normal", "mean": 1.0, "sigma": 0.5}}},
         "mass_factor"),
        ({"parameters": {"sensor_delay_steps": {"distribution": "uniform", "low": 0,
                                                "high": 1.5}}}, "sensor_delay_steps"),
        ({"parameters": {"mass_factor": {"distribution": "beta", "low": 1, "high": 2}}},
         "mass_factor.distribution"),
        ({"parameters": {"mass_factor": {"distribution": "uniform", "low": 1.1, "high": 0.9}}},
         "mass_factor"),
        ({"seed": -1, "parameters": {"mass_factor": {"distribution": "uniform", "low": 1,
                                                     "high": 1}}}, "seed"),
        ({"parameters": {}}, "parameters"),
    ],
)  # fmt: skip
def test_invalid_declarations_are_refused_in_one_line(data, names):
    with pytest.raises(UncertaintyError) as info:
        UncertaintyDeclaration.from_dict(data)
    message = str(info.value)
    assert "\n" not in message and names in message
    assert isinstance(info.value, AeroservoError)


def test_latin_hypercube_puts_one_sample_in_each_stratum_and_repeats_from_its_seed():
    decl = UncertaintyDeclaration.default(seed=11)
    n = 40
    u = decl.unit_samples(n)
    for column in u.T:  # the defining property of a Latin hypercube
        assert sorted(np.floor(column * n).astype(int)) == list(range(n))
    np.testing.assert_array_equal(u, decl.unit_samples(n))
    assert not np.array_equal(u, UncertaintyDeclaration.default(seed=12).unit_samples(n))
    delays = [s["sensor_delay_steps"] for s in decl.sample(n)]
    assert set(delays) == {0.0, 1.0} and delays.count(1.0) == n // 2  # equal integer strata


def test_normal_samples_follow_the_inverse_cdf():
    decl = UncertaintyDeclaration({"mass_factor": Distribution("normal", mean=1.0, sigma=0.02)})
    values = np.array([s["mass_factor"] for s in decl.sample(50)])
    cdf = scipy.stats.norm.cdf(values, loc=1.0, scale=0.02)
    assert sorted(np.floor(cdf * 50).astype(int)) == list(range(50))


@pytest.mark.parametrize(("k", "n"), [(0, 20), (7, 20), (20, 20), (187, 200), (1, 3)])
def test_wilson_interval_matches_scipy(k, n):
    expected = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((expected.low, expected.high), abs=1e-12)


def test_delay_registers_multiply_the_response_by_z_to_the_minus_n():
    rng = np.random.default_rng(3)
    K = (0.3 * rng.standard_normal((2, 2)), rng.standard_normal((2, 2)),
         rng.standard_normal((1, 2)), rng.standard_normal((1, 2)))  # fmt: skip
    for n in (1, 2):
        A, B, C, D = delayed_realisation(K, n)
        for z in (np.exp(0.3j), np.exp(2.1j), 1.0):
            base = K[2] @ np.linalg.solve(z * np.eye(2) - K[0], K[1]) + K[3]
            got = C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D
            np.testing.assert_allclose(got, base * z ** (-n), rtol=1e-12, atol=1e-12)


def test_requirement_score_names_each_shortfall():
    from aeroservo.design.spec import Requirements

    values = {"stable": 1.02, "min_damping_ratio": -0.01, "gain_margin_db": 8.0,
              "phase_margin_deg": 50.0}  # fmt: skip
    failures, score = requirement_score(values, Requirements())
    assert failures == ("stable", "min_damping_ratio")
    assert score == pytest.approx((-0.01 - 0.015) / 0.015)


def test_perturbed_case_scales_numbers_and_tables(coarse_case):
    table = {"span_frac": [0.0, 1.0], "value": [12.0, 8.0]}
    case = with_overrides(coarse_case, [f"sections.mass_per_length_kg_m={_toml(table)}"])
    wing = perturbed_case(
        case,
        {"mass_factor": 1.05, "inertia_factor": 0.9, "torsion_stiffness_factor": 1.1,
         "cg_offset_shift_m": 0.02, "air_density_factor": 0.95, "actuator_lag_s": 0.01},
    )  # fmt: skip
    assert wing.sections.mass_per_length_kg_m.value == pytest.approx((12.6, 8.4))
    assert wing.sections.inertia_per_length_kg_m == pytest.approx(15.0 * 1.05 * 0.9)
    assert wing.sections.torsion_stiffness_N_m2 == pytest.approx(0.2493e6 * 1.1)
    assert wing.sections.cg_offset_m == pytest.approx(0.02)
    assert wing.flight.air_density_kg_m3 == pytest.approx(case.flight.air_density_kg_m3 * 0.95)
    with pytest.raises(CaseError, match="inertia about the CG"):
        perturbed_case(case, {"cg_offset_shift_m": 2.0})


def _toml(table):
    return f"{{ span_frac = {table['span_frac']!r}, value = {table['value']!r} }}"


def _linearised(case, **kw):
    from aeroservo.linear import linearize

    t0 = time.perf_counter()
    model = linearize(case, speed_m_s=90.0, **kw)
    return model, time.perf_counter() - t0


def test_reassembly_equals_the_full_relinearisation_where_the_point_does_not_move(coarse_case):
    """Gravity off at zero incidence: the equilibrium is q = 0 for every stiffness and mass,
    so the aerodynamics of the perturbed case are exactly the nominal's and the re-assembled
    model must equal the perturbed case's own linearisation (at the nominal step) to
    round-off. (Its speed-up is measured by benchmarks/monte_carlo.py, not here.)"""
    from aeroservo.linear.perturbed import aero_part, reassemble

    case = with_overrides(coarse_case, ["flight.gravity=false"])
    nominal, _ = _linearised(case, alpha_rad=0.0)
    part = aero_part(nominal)
    same = reassemble(part, case)
    assert (same.state_matrix != nominal.state_matrix).nnz == 0  # bit for bit
    params = {
        "bending_stiffness_factor": 1.1,
        "torsion_stiffness_factor": 0.9,
        "mass_factor": 1.05,
        "cg_offset_shift_m": 0.05,
        "air_density_factor": 1.05,
    }
    wing = perturbed_case(case, params)
    reused = reassemble(part, wing)
    pinned = with_overrides(wing, [f"discretisation.time_step_s={nominal.dt_s!r}"])
    full, _ = _linearised(pinned, alpha_rad=0.0)
    A_full = full.state_matrix.toarray()
    scale = np.max(np.abs(A_full))
    assert np.max(np.abs(reused.state_matrix.toarray() - A_full)) <= 1e-12 * scale
    for a, b in ((reused.system.B, full.system.B), (reused.system.C, full.system.C),
                 (reused.system.D, full.system.D)):  # fmt: skip
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.max(np.abs(b)))


def test_reassembly_refuses_a_change_of_the_aerodynamics(coarse_model_100):
    from aeroservo.linear.perturbed import aero_part, reassemble

    case, model = coarse_model_100
    other = with_overrides(case, ["geometry.semispan_m=9.0"])
    with pytest.raises(CaseError, match=r"geometry\.semispan_m"):
        reassemble(aero_part(model), other)


def test_monte_carlo_needs_speeds_or_a_check(coarse_case):
    from aeroservo.verify import thesis_velocity_law
    from aeroservo.verify.monte_carlo import monte_carlo_clearance

    law = thesis_velocity_law(coarse_case, -5.0, 50.0, [100.0])
    with pytest.raises(CaseError, match="speeds_m_s"):
        monte_carlo_clearance(coarse_case, law, n_samples=2)
    assert math.isfinite(wilson_interval(1, 2)[0])


def test_envelope_scores_its_further_requirements_with_their_sense():
    """An upper bound (``|S|`` peak) scores ``(required - measured) / required``, a lower
    bound ``(measured - required) / required``, a requirement of 0 in absolute units."""
    from aeroservo.verify.envelope import EnvelopeRequirements
    from aeroservo.verify.monte_carlo import requirement_excess

    req = EnvelopeRequirements(min_damping_ratio=0.0, delay_margin_steps=2.0)
    values = {"stable": 0.5, "min_damping_ratio": 0.01, "gain_margin_db": 9.0,
              "phase_margin_deg": 90.0, "sensitivity_peak_db": 9.0,
              "delay_margin_steps": 1.0}  # fmt: skip
    excess = requirement_excess(values, req)
    assert excess["sensitivity_peak_db"] == pytest.approx((6.0 - 9.0) / 6.0)
    assert excess["delay_margin_steps"] == pytest.approx(-0.5)
    assert excess["min_damping_ratio"] == pytest.approx(0.01)
    assert "sensor_gain_margin_db" not in excess  # not measured: not scored
    assert requirement_score(values, req)[1] == pytest.approx(-0.5)


def test_envelope_sample_flies_the_extra_delay_as_a_register_on_the_sensor():
    """The sample's extra step is the loop of a hand-built one-step register controller
    (``x+ = y``, ``u = K x``) on the toy torsion mode, closed by ``close_loop``: the same
    spectral radius (the model does not depend on speed: every point's)."""
    from aeroservo.controllers import StateSpaceController, StaticOutputFeedback, close_loop
    from aeroservo.design.plant import torsion_mode_model
    from aeroservo.verify.envelope import EnvelopeRequirements
    from aeroservo.verify.monte_carlo import certify_envelope_sample

    model = torsion_mode_model()
    k = 0.05
    check = certify_envelope_sample(
        None, StaticOutputFeedback(["twist_rate_rad_s"], [[k]]), lambda v: model,
        v_min_m_s=50.0, v_max_m_s=55.0, extra_delay_steps=1,
        requirements=EnvelopeRequirements(min_damping_ratio=0.0),
    )  # fmt: skip
    register = StateSpaceController([[0.0]], [[1.0]], [[k]], [[0.0]], ["twist_rate_rad_s"],
                                    dt_s=float(model.dt))  # fmt: skip
    loop = close_loop(model, register, speed_m_s=50.0)
    radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A)))))
    assert float(check.values["stable"]) == pytest.approx(radius, rel=1e-12)
    assert check.points_m_s[0] == 50.0 and check.points_m_s[-1] == 55.0
