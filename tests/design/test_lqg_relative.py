"""The LQG preset written relative to the wing (issue 21 item 4): modal energies and noise as
fractions of the wing's energy scale, the root-bending-moment Bryson scale and the sensor
noise as fractions of the wing's load and each sensor's natural scale
(aeroservo.workflows.lqg_points.resolve_wing_relative).

References, independent of the code under test:

(1) the uniform cantilever's closed forms: first torsion ``omega = (pi / 2L) sqrt(GJ / I)``
    with kinetic energy ``pi^2 GJ theta^2 / (16 L)`` at the amplitude that twists the tip by
    ``theta``; first bending ``omega = 1.8751^2 sqrt(EI / (m L^4))``; under a uniform load
    ``p`` the root moment ``p L^2 / 2`` and the deflection
    ``p y^2 (6 L^2 - 4 L y + y^2) / (24 EI)``;
(2) the trimmed static equilibrium solved here by the static solver and trim
    (aeroservo.coupled), not read from the linear model's operating point as the chain does;
(3) the values the preset set by hand before (luton1991, demo size: 1 J, 0.01 J, 10000 N m,
    0.05 m/s^2, 0.5 rad/s^2, 50 N m), which its ratios must give back to 1e-3.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from aeroservo.config import load_case
from aeroservo.config.loader import with_overrides
from aeroservo.design.spec import LQGPoint, load_spec, parse_spec
from aeroservo.structure.modal import build_modal_model
from aeroservo.workflows.lqg_points import (
    OpenLoopModes,
    open_loop_modes,
    resolve_wing_relative,
    sensor_scales,
    wing_load,
)
from aeroservo.workflows.stages import _linear_model  # noqa: PLC2701 (the chain's own models)

THETA = math.radians(1.0)
#: the first root of cos x cosh x = -1 (the clamped-free beam)
BETA1_L = 1.8751040687
#: the preset's amounts on luton1991 before they were written relative to the wing
HAND = {"energy": 1.0, "noise": 0.01, "rbm": 10000.0, "sensors": [0.05, 0.5, 50.0]}
#: Goland's coarse lattice (tests/design/test_presets_on_wings.py) and its flutter point
GOLAND_COARSE = (
    "discretisation.n_span=8",
    "discretisation.n_chord=4",
    "discretisation.wake_length_chords=4",
    "structure.n_torsion_modes=2",
    "structure.n_bending_modes=3",
)


def _resolved(case, flutter_m_s, flutter_rad_s, guess_rad):
    """The preset resolved on ``case`` from the chain's own linear models at its two points."""
    spec = load_spec("lqg-accelerometers")
    # at the points the hand values were set at (0.8 and 1.28 x V_f, the edge 1.0 x; the
    # preset's are "auto", chosen from the models: tests/workflows/test_lqg_points_auto.py)
    hand = [{"flutter_ratio": 0.8, "up_to_flutter_ratio": 1.0}, {"flutter_ratio": 1.28}]
    points = [p.model_copy(update=u) for p, u in zip(spec.lqg_points, hand, strict=True)]
    spec = spec.model_copy(update={"lqg_points": points})
    speeds = np.array([p.design_speed(flutter_m_s) for p in spec.lqg_points])
    models = [_linear_model(case, spec, v, guess_rad) for v in speeds]
    modes = open_loop_modes(build_modal_model(case), speeds, models, flutter_rad_s)
    resolved, notes = resolve_wing_relative(case, spec, speeds, models, flutter_m_s, modes)
    return spec, resolved, modes, notes


def _independent_trim(case, speed_m_s, lift_n):
    from aeroservo.coupled.runs import _trimmed_alpha  # noqa: PLC2701
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem

    alpha = _trimmed_alpha(case, speed_m_s, lift_n, None)
    return solve_static(AeroelasticSystem(case, speed_m_s=speed_m_s, alpha_rad=alpha)).q


def test_each_amount_takes_one_form_and_the_preset_states_the_relative_ones():
    spec = load_spec("lqg-accelerometers")
    assert spec.sensor_noise_rms is None and spec.sensor_noise_ratio is not None
    for p in spec.lqg_points:
        assert p.modal_energy_J == "auto" and p.modal_energy_ratio is not None
    assert spec.lqg_points[0].max_root_bending_moment_N_m is None
    base = {"structure": "lqg", "sensors": ["twist_rate_rad_s"]}
    with pytest.raises(ValueError, match="sensor_noise_rms or sensor_noise_ratio"):
        parse_spec({**base, "sensor_noise_rms": [0.1], "sensor_noise_ratio": [0.1]})
    with pytest.raises(ValueError, match="sensor_noise_rms or sensor_noise_ratio"):
        parse_spec(base)
    parse_spec({**base, "sensor_noise_ratio": [0.1]})
    for absolute, ratio in (
        ("modal_energy_J", "modal_energy_ratio"),
        ("modal_noise_energy_J", "modal_noise_energy_ratio"),
        ("max_root_bending_moment_N_m", "root_bending_moment_ratio"),
    ):
        with pytest.raises(ValueError, match=f"give {absolute} or {ratio}, not both"):
            LQGPoint(flutter_ratio=0.8, **{absolute: 1.0, ratio: 0.5})
    with pytest.raises(ValueError, match="weighted_modes names no mode"):
        LQGPoint(flutter_ratio=0.8, weighted_modes=[], modal_energy_ratio=0.2)


def test_absolute_values_are_left_as_given():
    spec = load_spec("lqg-accelerometers")
    points = [
        p.model_copy(update={"modal_energy_ratio": None, "modal_noise_energy_ratio": None})
        for p in spec.lqg_points
    ]
    points[0] = points[0].model_copy(update={"root_bending_moment_ratio": None})
    spec = spec.model_copy(
        update={
            "lqg_points": points,
            "sensor_noise_rms": [1.0, 2.0, 3.0],
            "sensor_noise_ratio": None,
        }
    )
    # no ratio: nothing to resolve, the models are not even looked at
    assert resolve_wing_relative(None, spec, [], [], 80.0, None) == (spec, [])


def test_sensor_scales_are_the_limit_motions_of_their_modes():
    case = load_case("luton1991")
    modal = build_modal_model(case)
    omega = np.asarray(modal.natural_frequencies_rad_s)
    modes = OpenLoopModes(
        np.array([65.0]),
        np.array([4e-3]),
        np.zeros((1, omega.size)),
        np.zeros(1),
        omega,
        2,
        np.asarray(modal.tip_twist(modal.mode_vectors.T)),
    )
    sec, length = case.sections, case.geometry.semispan_m
    w_f = (
        math.pi / (2 * length) * math.sqrt(sec.torsion_stiffness_N_m2 / sec.inertia_per_length_kg_m)
    )
    w_b = BETA1_L**2 * math.sqrt(
        sec.bending_stiffness_N_m2 / (sec.mass_per_length_kg_m * length**4)
    )
    q = np.zeros(modal.n_q)
    q[0] = 0.3  # the first bending function: deflection psi_1(0.95 L) x 0.3
    y = 0.95 * length
    deflection = float(modal.bending_shapes(np.array([y]))[0, 0]) * 0.3
    names = [
        "twist_rad",
        "twist_rate_rad_s",
        "twist_acceleration_rad_s2",
        "bending_m",
        "bending_velocity_m_s",
        "bending_acceleration_m_s2",
    ]
    got = sensor_scales(modal, modes, names, q, 0.01)
    want = [0.01, 0.01 * w_f, 0.01 * w_f**2, deflection, deflection * w_b, deflection * w_b**2]
    # closed-form frequencies against the 7-mode FE-quadrature model: 1e-6 (the assumed modes
    # are the exact cantilever shapes of the uniform wing)
    np.testing.assert_allclose(got, want, rtol=1e-6)


def test_luton1991_resolves_to_the_hand_set_values():
    """The demo's wing (81.2 m/s, 19.20 rad/s open-loop flutter, constant lift 7819 N): each
    resolved amount is the ratio times the scale computed here from the closed forms and an
    independent trim, and equals the value set by hand before to 1e-3."""
    case = load_case("luton1991")
    spec, resolved, modes, notes = _resolved(case, 81.2, 19.20, math.radians(2.0))
    assert modes.flutter_mode == 2  # the first torsion mode
    assert any("wing-relative" in n for n in notes) and any("sensor noise" in n for n in notes)
    sec, length = case.sections, case.geometry.semispan_m
    energy = math.pi**2 * sec.torsion_stiffness_N_m2 * THETA**2 / (16 * length)
    modal = build_modal_model(case)
    q = _independent_trim(case, 65.0, 7819.0)
    ei0 = float(case.section_property("bending_stiffness_N_m2", np.array([0.0]))[0])
    rbm = abs(
        ei0 * float(modal.bending_shapes(np.array([0.0]), derivative=2)[0] @ q[: modal.n_bending])
    )
    w_s = float(modal.bending_shapes(np.array([0.95 * length]))[0] @ q[: modal.n_bending])
    w_b = BETA1_L**2 * math.sqrt(
        sec.bending_stiffness_N_m2 / (sec.mass_per_length_kg_m * length**4)
    )
    w_f = (
        math.pi / (2 * length) * math.sqrt(sec.torsion_stiffness_N_m2 / sec.inertia_per_length_kg_m)
    )
    scales = [abs(w_s) * w_b**2, THETA * w_f**2, rbm]
    gust, flutter = spec.lqg_points
    r_gust, r_flutter = resolved.lqg_points
    # closed forms vs the model: 1e-6; the independent trim vs the linear model's: both to
    # the static solver's 1e-9, the moment then to ~1e-7
    tol = 1e-5
    assert r_gust.modal_energy_J == pytest.approx(gust.modal_energy_ratio * energy, rel=tol)
    assert r_flutter.modal_energy_J == pytest.approx(flutter.modal_energy_ratio * energy, rel=tol)
    assert r_flutter.modal_noise_energy_J == pytest.approx(
        flutter.modal_noise_energy_ratio * energy, rel=tol
    )
    assert r_gust.max_root_bending_moment_N_m == pytest.approx(
        gust.root_bending_moment_ratio * rbm, rel=tol
    )
    want = [r * s for r, s in zip(spec.sensor_noise_ratio, scales, strict=True)]
    np.testing.assert_allclose(resolved.sensor_noise_rms, want, rtol=tol)
    # and the hand-set values back, to 1e-3 (the ratios are stated to 5 digits)
    assert r_gust.modal_energy_J == pytest.approx(HAND["energy"], rel=1e-3)
    assert r_flutter.modal_energy_J == pytest.approx(HAND["energy"], rel=1e-3)
    assert r_flutter.modal_noise_energy_J == pytest.approx(HAND["noise"], rel=1e-3)
    assert r_gust.max_root_bending_moment_N_m == pytest.approx(HAND["rbm"], rel=1e-3)
    np.testing.assert_allclose(resolved.sensor_noise_rms, HAND["sensors"], rtol=1e-3)
    # the modes and the gust band's noise stay the rule's
    assert r_gust.weighted_modes == "auto" and r_gust.modal_noise_energy_J == "auto"
    assert resolved.sensor_noise_ratio is None and r_gust.root_bending_moment_ratio is None


def test_goland_resolves_to_its_own_scales():
    """Goland on the coarse lattice (flutter 166.3 m/s, 69.2 rad/s): trimmed at alpha 0
    without gravity it carries no load, so the load scale is its weight carried at 1 g
    (uniform: root moment m g L^2 / 2, deflection of the uniform load); the energy scale its
    own flutter mode's (the bending-torsion coupled modes of its CG offset, solved here)."""
    case = with_overrides(load_case("goland"), GOLAND_COARSE)
    spec, resolved, modes, notes = _resolved(case, 166.3, 69.2, 0.0)
    modal = build_modal_model(case)
    sec, length = case.sections, case.geometry.semispan_m
    g = case.flight.gravity_m_s2
    p = sec.mass_per_length_kg_m * g
    rbm = p * length**2 / 2
    y = 0.95 * length
    w_s = p * y**2 * (6 * length**2 - 4 * length * y + y**2) / (24 * sec.bending_stiffness_N_m2)
    w2, vectors = scipy.linalg.eigh(modal.stiffness_matrix, modal.mass_matrix)
    omega = np.sqrt(w2)
    twist = np.abs(modal.tip_twist(vectors.T))
    nb = modal.n_bending
    bending_share = np.einsum("ik,ik->k", vectors[:nb], (modal.mass_matrix @ vectors)[:nb])
    w_b = omega[np.argmax(bending_share > 0.5)]
    w_f = omega[modes.flutter_mode - 1]
    energy = 0.5 * (w_f * THETA / twist.max()) ** 2
    assert modes.flutter_mode == 2  # the first torsion mode (bending-coupled)
    assert any("weight" in n for n in notes)
    gust, flutter = spec.lqg_points
    r_gust, r_flutter = resolved.lqg_points
    # quadrature of a linear integrand: exact; eigh against the model's own: 1e-9
    assert r_gust.modal_energy_J == pytest.approx(gust.modal_energy_ratio * energy, rel=1e-9)
    assert r_flutter.modal_noise_energy_J == pytest.approx(
        flutter.modal_noise_energy_ratio * energy, rel=1e-9
    )
    assert r_gust.max_root_bending_moment_N_m == pytest.approx(
        gust.root_bending_moment_ratio * rbm, rel=1e-9
    )
    # the deflection from 3 cantilever functions against the exact beam: the uniform load's
    # modal coefficients fall as (beta_1 / beta_n)^4 / n-ish (the second 5e-3 of the first),
    # what the truncation leaves at 0.95 L is of order 1e-4: 5e-4
    scales = [w_s * w_b**2, THETA * w_f**2, rbm]
    want = [r * s for r, s in zip(spec.sensor_noise_ratio, scales, strict=True)]
    np.testing.assert_allclose(resolved.sensor_noise_rms, want, rtol=5e-4)
    # and the load the chain used is the weight's, not the (nil) trim's
    load = wing_load(modal, np.zeros(modal.n_q))
    assert load.source == "weight" and load.root_bending_moment_N_m == pytest.approx(rbm, rel=1e-9)
