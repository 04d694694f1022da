"""Laws on several surfaces (issue 22 item 3) on toy plants whose answers are known.

References, independent of the multi-input code:

- two decoupled wing sections, each with its own surface, sensor and gust: the two-input
  synthesis's objective is the sum of two single-input objectives in disjoint gains, so its
  optimum is the pair of single-input optima (computed by the one-surface synthesis) with
  zero cross gains; the certificate of the block-diagonal law, broken at each input with the
  other loop closed, is each one-surface loop (the one-surface certificate), and the
  multiloop disk margin of decoupled loops is the smaller of the two SISO disk margins;
- a one-mode wing with two surfaces: each command's column of the two-surface design plant
  is the one-surface design plant of that surface's model, and a law whose flap row is zero
  certifies the aileron's margins of the one-surface certificate (``analyse_loop`` against
  ``analyse_surfaces``: two formulations);
- the synthesis's closed loop (``design.closed_loop_matrices``) against the march's loop
  (``controllers.close_loop``) of a two-surface dynamic compensator: two formulas.
"""

from __future__ import annotations

import dataclasses

import control as ct
import numpy as np
import pytest
import scipy.linalg

from aeroservo.controllers import StateSpaceController, close_loop
from aeroservo.design.certificate import certify
from aeroservo.design.closed_loop import closed_loop_matrices
from aeroservo.design.output_feedback import ControllerStructure, synthesize
from aeroservo.design.plant import DesignPlant, design_plant, torsion_mode_plant
from aeroservo.design.spec import parse_spec, surface_selection
from aeroservo.errors import CaseError

DT = 0.005
TWIST = {"tip_twist_rad": 0.0175}
LIMITS = {"max_deflection_rad": 0.17, "max_rate_rad_s": 1.7}
#: Decay rate of the toy designs [1/s] (the open loops decay at 0.6 and 0.9 1/s).
SIGMA = 0.5


def _second_section() -> DesignPlant:
    """A 30 rad/s torsion mode (zeta 0.03) with its own surface and gust."""
    m = ct.ss(
        [[0.0, 1.0], [-900.0, -1.8]],
        [[0.0, 0.0], [-4.0, 0.7]],
        [[0.0, 1.0], [1.0, 0.0]],
        0.0,
        inputs=["aileron_deflection_rad", "gust_velocity_m_s"],
        outputs=["twist_rate_rad_s", "tip_twist_rad"],
    )
    return design_plant(ct.sample_system(m, DT), ["twist_rate_rad_s"], TWIST, **LIMITS)


def _decoupled(p1: DesignPlant, p2: DesignPlant) -> DesignPlant:
    """The two sections side by side: inputs (u1, u2, w1, w2), sensors (y1, y2)."""
    M1, M2 = p1.matrices(), p2.matrices()
    A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw = (
        scipy.linalg.block_diag(a, b) for a, b in zip(M1, M2, strict=True)
    )
    system = ct.ss(
        A, np.hstack([Bu, Bw]), np.vstack([Cy, Cz]), np.block([[Dyu, Dyw], [Dzu, Dzw]]), DT
    )
    return DesignPlant(
        system,
        ("twist_rate_rad_s", "bending_velocity_m_s"),  # two names for the two sections' rates
        p1.performance + p2.performance,
        np.concatenate([p1.performance_max, p2.performance_max]),
        p1.gust_scale,
        float("nan"),
        A.shape[0],
        controls=("flap_command_rad", "aileron_command_rad"),
    )


@pytest.fixture(scope="module")
def sections():
    p1, p2 = torsion_mode_plant(DT), _second_section()
    return p1, p2, _decoupled(p1, p2)


@pytest.fixture(scope="module")
def designs(sections):
    p1, p2, two = sections
    one = ControllerStructure(("twist_rate_rad_s",), (0.2,))
    s1 = synthesize([p1], one, n_starts=2, seed=0, decay_rate_1_s=SIGMA)
    s2 = synthesize([p2], one, n_starts=2, seed=0, decay_rate_1_s=SIGMA)
    both = ControllerStructure(two.sensors, (0.2, 0.2), n_inputs=2)
    s12 = synthesize([two], both, n_starts=3, seed=0, decay_rate_1_s=SIGMA)
    return s1, s2, s12


def test_decoupled_design_is_block_diagonal_with_the_single_surface_optima(designs):
    s1, s2, s12 = designs
    assert s1.converged and s2.converged and s12.converged
    K = s12.controller(0.0, DT)[3]
    # IPOPT's tolerance (1e-8 on the objective) leaves the gains within ~1e-4 of the
    # optimum (the objective is flat to second order there): 1e-3 relative
    assert K[0, 0] == pytest.approx(s1.controller(0.0, DT)[3][0, 0], rel=1e-3)
    assert K[1, 1] == pytest.approx(s2.controller(0.0, DT)[3][0, 0], rel=1e-3)
    # cross gains: zero at the optimum; 1e-6 of the bound is far below any gain that
    # would move the objective at IPOPT's tolerance
    assert abs(K[0, 1]) <= 1e-6 * 0.2 and abs(K[1, 0]) <= 1e-6 * 0.2
    assert s12.objective == pytest.approx(s1.objective + s2.objective, rel=1e-6)


def test_decoupled_certificate_gives_each_surface_its_single_surface_margins(sections, designs):
    p1, p2, two = sections
    s1, s2, _ = designs
    k1, k2 = s1.controller(0.0, DT)[3][0, 0], s2.controller(0.0, DT)[3][0, 0]
    law = (np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.diag([k1, k2]))
    cert = certify(two, law)
    singles = [certify(p1, s1.controller(0.0, DT)), certify(p2, s2.controller(0.0, DT))]
    assert cert.stable and cert.nyquist_unstable_poles == 0
    assert [m["surface"] for m in cert.input_margins] == ["flap", "aileron"]
    for m, c in zip(cert.input_margins, singles, strict=True):
        # the same loop by two formulations: rounding of the frequency responses
        assert m["gain_margin_high_db"] == pytest.approx(c.gain_margin_high_db, rel=1e-9)
        assert m["gain_margin_low_db"] == c.gain_margin_low_db
        assert m["phase_margin_deg"] == pytest.approx(c.phase_margin_deg, rel=1e-9)
        assert m["disk_margin"] == pytest.approx(c.disk_margin, rel=1e-9)
    for m, c in zip(cert.sensor_margins, singles, strict=True):
        assert m["gain_margin_high_db"] == pytest.approx(c.gain_margin_high_db, rel=1e-9)
    # decoupled: mu of a diagonal M is its largest entry, the margin the smaller SISO one
    smaller = min(c.disk_margin for c in singles)
    assert cert.input_multiloop_disk_margin == pytest.approx(smaller, rel=1e-6)
    assert cert.gain_margin_high_db == pytest.approx(
        min(c.gain_margin_high_db for c in singles), rel=1e-9
    )
    z = np.sort_complex(np.concatenate([c.eigenvalues_z for c in singles]))
    assert np.allclose(np.sort_complex(cert.eigenvalues_z), z, atol=1e-12)
    assert "input_margins" in cert.to_json() and "input_margins" not in singles[0].to_json()


def _two_surface_wing():
    """One torsion mode (20 rad/s) with a flap and an aileron of different authority."""
    A = [[0.0, 1.0], [-400.0, -1.2]]
    B = [[0.0, 0.0, 0.0], [-1.5, -3.0, 0.5]]
    names = dict(
        inputs=["flap_deflection_rad", "aileron_deflection_rad", "gust_velocity_m_s"],
        outputs=["twist_rate_rad_s", "tip_twist_rad", "twist_acceleration_rad_s2"],
    )
    C = [[0.0, 1.0], [1.0, 0.0], A[1]]
    D = np.zeros((3, 3))
    D[2] = B[1]
    return ct.sample_system(ct.ss(A, B, C, D, **names), DT)


def _one_surface(model, surface):
    keep = [list(model.input_labels).index(f"{surface}_deflection_rad"), 2]
    return ct.ss(
        model.A,
        np.asarray(model.B)[:, keep],
        model.C,
        np.asarray(model.D)[:, keep],
        DT,
        inputs=["aileron_deflection_rad", "gust_velocity_m_s"],
        outputs=list(model.output_labels),
    )


def test_two_surface_plant_holds_each_surface_plant_and_its_own_limits():
    wing = _two_surface_wing()
    limits = {"max_deflection_rad": (0.2, 0.1), "max_rate_rad_s": (2.0, 1.0)}
    plant = design_plant(wing, ["twist_rate_rad_s"], TWIST, **limits)
    assert plant.controls == ("flap_command_rad", "aileron_command_rad")
    assert plant.performance[1:] == (
        "flap_deflection_rad",
        "flap_rate_rad_s",
        "aileron_deflection_rad",
        "aileron_rate_rad_s",
    )
    assert plant.performance_max[1:].tolist() == [0.2, 2.0, 0.1, 1.0]
    w = np.array([0.5, 20.0, 300.0])
    for k, surface in enumerate(("flap", "aileron")):
        one = design_plant(
            _one_surface(wing, surface),
            ["twist_rate_rad_s"],
            TWIST,
            max_deflection_rad=limits["max_deflection_rad"][k],
            max_rate_rad_s=limits["max_rate_rad_s"][k],
        )
        # command k to the sensor and the tip twist: the one-surface plant's column
        G2 = plant.system[[0, 1], k](np.exp(1j * w * DT))
        G1 = one.system[[0, 1], 0](np.exp(1j * w * DT))
        assert np.allclose(G2, G1, rtol=1e-12, atol=1e-14)
        # its own deflection and rate rows (scaled by its own limits)
        rows = [2 + 2 * k, 3 + 2 * k]  # after the sensor and the tip twist
        G2 = plant.system[rows, k](np.exp(1j * w * DT))
        G1 = one.system[[2, 3], 0](np.exp(1j * w * DT))
        assert np.allclose(G2, G1, rtol=1e-12, atol=1e-14)


def test_a_zero_flap_row_certifies_the_ailerons_single_surface_margins():
    wing = _two_surface_wing()
    plant = design_plant(wing, ["twist_rate_rad_s"], TWIST, **LIMITS)
    one = design_plant(_one_surface(wing, "aileron"), ["twist_rate_rad_s"], TWIST, **LIMITS)
    gain = 0.05
    empty = (np.zeros((0, 0)), np.zeros((0, 1)))
    two = certify(plant, (*empty, np.zeros((2, 0)), np.array([[0.0], [gain]])))
    single = certify(one, (*empty, np.zeros((1, 0)), np.array([[gain]])))
    aileron = two.input_margins[1]
    assert aileron["gain_margin_high_db"] == pytest.approx(single.gain_margin_high_db, rel=1e-9)
    assert aileron["disk_margin"] == pytest.approx(single.disk_margin, rel=1e-9)
    assert two.phase_margin_deg == pytest.approx(single.phase_margin_deg, rel=1e-9)
    # the flap's loop is open (its command is zero): no gain reaches it
    assert two.input_margins[0]["gain_margin_high_db"] == np.inf


def test_synthesis_loop_is_the_marchs_loop_for_a_two_surface_compensator():
    wing = _two_surface_wing()
    plant = design_plant(wing, ["twist_rate_rad_s", "twist_acceleration_rad_s2"], TWIST, **LIMITS)
    structure = ControllerStructure(plant.sensors, (0.2, 0.01), n_states=1, n_inputs=2)
    theta = np.random.default_rng(3).uniform(-0.5, 0.5, structure.n_params)
    Ac, Bc, Cc, Dc = structure.continuous(theta)
    assert Cc.shape == (2, 1) and Dc.shape == (2, 2)
    law = StateSpaceController(
        A=Ac, B=Bc, C=Cc, D=Dc, sensors=plant.sensors, outputs=plant.controls, dt_s=0.0
    )
    march = close_loop(wing, law, speed_m_s=80.0)
    design = closed_loop_matrices(plant.matrices(), *structure.discrete(theta, 80.0, DT))[0]
    # the design loop holds one previous-deflection state per surface (eigenvalue 0) that
    # the march's loop does not
    z_march = np.sort_complex(np.linalg.eigvals(np.asarray(march.A)))
    z_design = np.linalg.eigvals(design)
    z_design = np.sort_complex(z_design[np.abs(z_design) > 1e-12])
    assert np.allclose(z_design, z_march, atol=1e-12)


def test_control_surface_names_one_a_list_or_all():
    names = ["flap", "aileron"]
    assert surface_selection("all", names) == ("flap", "aileron")
    assert surface_selection(["aileron", "flap"], names) == ("flap", "aileron")
    assert surface_selection("flap", names) is None and surface_selection(None, names) is None
    with pytest.raises(CaseError, match=r"control_surface = \['spoiler'\]"):
        surface_selection(["spoiler"], names)
    with pytest.raises(CaseError, match="control_surface"):
        parse_spec({"structure": "static-output", "control_surface": []})
    spec = parse_spec({"structure": "static-output", "control_surface": ["flap", "aileron"]})
    assert spec.control_surface == ["flap", "aileron"]


@pytest.mark.parametrize("n_states", [0, 1])
def test_a_two_surface_law_warm_starts_from_its_own_record(n_states):
    from aeroservo.workflows.design import warm_record, warm_theta

    structure = ControllerStructure(
        ("bending_velocity_m_s", "twist_rate_rad_s"), (0.2, 0.5), n_states=n_states, n_inputs=2
    )
    theta = np.random.default_rng(1).uniform(-1.0, 1.0, structure.n_params)
    record = warm_record(structure, theta, [70.0, 110.0])
    assert record["n_inputs"] == 2
    assert np.allclose(warm_theta(record, structure, [70.0, 110.0]), theta, atol=1e-12)
    # a one-surface record does not start a two-surface law (nor the other way round)
    assert warm_theta(record, dataclasses.replace(structure, n_inputs=1), [70.0]) is None


def test_the_workflow_reads_control_surface_as_one_surface_or_several():
    from aeroservo.config import load_case
    from aeroservo.workflows.stages import commanded_surfaces, plant_options, selected_surface

    one, two = load_case("luton1991"), load_case("luton1991-two-surface")
    law = {"structure": "static-output"}
    for chosen, case, several, single in (
        ("all", two, ("flap", "aileron"), None),
        (["aileron"], two, None, "aileron"),
        ("flap", two, None, "flap"),
        ("all", one, None, "aileron"),  # one surface: the single-input design of before
        (None, one, None, None),
    ):
        spec = parse_spec({**law, "control_surface": chosen})
        assert commanded_surfaces(case, spec) == several
        assert selected_surface(case, spec) == single
    options = plant_options(two, parse_spec({**law, "control_surface": "all"}))
    assert options.actuator().names == ("flap", "aileron")
    assert plant_options(one, parse_spec({**law, "control_surface": "all"})).surfaces is None
    with pytest.raises(CaseError, match=r"^control_surface: the wing has the surfaces"):
        commanded_surfaces(two, parse_spec(law))
    with pytest.raises(CaseError, match="lqg"):
        lqg = {"structure": "lqg", "sensors": ["twist_rate_rad_s"], "sensor_noise_rms": [0.01]}
        commanded_surfaces(two, parse_spec({**lqg, "control_surface": "all"}))


def test_a_two_surface_compensator_improves_on_the_static_gain_matrix_it_starts_from(
    sections, designs
):
    # a static gain matrix is the compensator with B_c = C_c = 0: started there, the
    # fixed-order synthesis (n_u x n_y D_c, n_u x N C_c) can only lower the objective
    _, _, two = sections
    static = designs[2]
    structure = ControllerStructure(two.sensors, (0.2, 0.2), n_states=1, n_inputs=2)
    start = np.concatenate([[-0.05], np.zeros(2), np.zeros(2), static.theta])
    best = synthesize(
        [two], structure, n_starts=1, seed=0, decay_rate_1_s=SIGMA, initial_theta=start
    )
    assert best.converged
    assert best.objective <= static.objective * (1.0 + 1e-9)
    Ad, Bd, Cd, Dd = best.controller(0.0, DT)
    assert Cd.shape == (2, 1) and Dd.shape == (2, 2)
    assert certify(two, (Ad, Bd, Cd, Dd)).stable
