"""Linear models of a wing with several control surfaces: one input column per surface.

References: (1) superposition — the linear model of the two-surface wing
(``luton1991-two-surface``) against two single-surface cases of the same geometry (the flap
alone, the aileron alone): their span edges (0.25, 0.625, 0.75 L) lie on the uniform 8-strip
grid and both hinges on the same chordwise line, so the three cases have the same lattice and
the same operating point; each input column, the state matrix and the outputs must agree
with the single-surface model's (up to round-off of the geometry's assembly: 1e-12 relative,
the finite-difference columns amplifying 1e-16 perturbations by 1 / step = 1e4). (2) The
``[aileron]`` section and a one-entry ``[[control_surfaces]]`` list naming it are the same
wing: bit for bit the same model.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from aeroservo.config import load_case
from aeroservo.controllers import VelocityFeedback, close_loop
from aeroservo.design.plant import design_plant
from aeroservo.design.spec import parse_spec
from aeroservo.errors import CaseError
from aeroservo.linear import linearize

#: The lattice, wake and modes: tests/conftest.py's ``surface_overrides`` (SURFACES_COARSE).
FLAP_ONLY = "control_surfaces=[{name='flap', span_start_frac=0.25, span_end_frac=0.625}]"
AILERON_LIST = "control_surfaces=[{name='aileron', span_start_frac=0.75, span_end_frac=1.0}]"
POINT = {"speed_m_s": 90.0, "alpha_rad": math.radians(1.5)}


@pytest.fixture(scope="module")
def models(surface_overrides):
    two = linearize(load_case("luton1991-two-surface", surface_overrides), **POINT)
    flap = linearize(load_case("luton1991-two-surface", [*surface_overrides, FLAP_ONLY]), **POINT)
    aileron = linearize(load_case("luton1991", surface_overrides), **POINT)
    _MODELS["two"] = two
    return two.system, flap.system, aileron.system


_MODELS: dict = {}


def _rows(system, reference, surface):
    """Indices in ``system`` of ``reference``'s states (beta_prev renamed per surface)."""
    labels = list(system.state_labels)
    rename = {"beta_prev_rad": f"beta_prev_{surface}_rad"}
    return [labels.index(rename.get(lab, lab)) for lab in reference.state_labels]


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


def test_each_input_column_is_its_single_surface_model(models):
    two, flap, aileron = models
    assert list(two.input_labels) == [
        "flap_deflection_rad",
        "aileron_deflection_rad",
        "gust_velocity_m_s",
    ]
    assert list(flap.input_labels) == ["flap_deflection_rad", "gust_velocity_m_s"]
    for k, (single, name) in enumerate(((flap, "flap"), (aileron, "aileron"))):
        i = _rows(two, single, name)
        assert _rel(two.A[np.ix_(i, i)], single.A) <= 1e-12
        assert _rel(two.B[i, k], single.B[:, 0]) <= 1e-12
        assert _rel(two.D[:, k], single.D[:, 0]) <= 1e-12
        assert _rel(two.B[i, 2], single.B[:, 1]) <= 1e-12  # the gust
        assert _rel(two.C[:, i], single.C) <= 1e-12
    # the flap and the aileron do act differently (the test is not vacuous)
    assert _rel(two.D[:, 0], two.D[:, 1]) > 0.1


def test_a_one_surface_list_is_the_aileron_section_bit_for_bit(models, surface_overrides):
    _, _, aileron = models
    listed = linearize(
        load_case("luton1991", [*surface_overrides, "aileron.enabled=false", AILERON_LIST]), **POINT
    )
    s = listed.system
    for name in ("A", "B", "C", "D"):
        assert np.array_equal(getattr(s, name), getattr(aileron, name)), name
    assert list(s.input_labels) == list(aileron.input_labels)
    assert list(s.state_labels) == list(aileron.state_labels)


def test_one_command_laws_refuse_two_surfaces_unless_one_is_selected(models):
    two, _, aileron = models
    law = VelocityFeedback(g1_rad_per_m_s=0.2, g2_s=0.2)
    with pytest.raises(CaseError, match=r"^control_surface: the model has 2 surface inputs"):
        close_loop(two, law, speed_m_s=90.0)
    # the design plant keeps one command per surface (MIMO22; tests/design/test_mimo*.py)
    plant = design_plant(
        two,
        ["twist_rate_rad_s"],
        {"tip_twist_rad": 0.0175},
        max_deflection_rad=0.26,
        max_rate_rad_s=3.5,
    )
    assert plant.controls == ("flap_command_rad", "aileron_command_rad")
    # selecting the aileron: the flap held at zero, the loop of the aileron-only wing
    selected = _MODELS["two"].for_surface("aileron").system
    assert list(selected.input_labels) == ["aileron_deflection_rad", "gust_velocity_m_s"]
    i = _rows(two, aileron, "aileron")
    loop_two = close_loop(selected, law, speed_m_s=90.0)
    loop_one = close_loop(aileron, law, speed_m_s=90.0)
    n = loop_one.nstates
    j = [*i, *range(two.nstates, loop_two.nstates)]  # the loop's own states follow the plant's
    assert loop_two.nstates == n + 1  # the flap's held beta_prev
    assert _rel(np.asarray(loop_two.A)[np.ix_(j, j)], loop_one.A) <= 1e-12
    with pytest.raises(CaseError, match="control_surface = 'spoiler' is not a surface"):
        _MODELS["two"].for_surface("spoiler")
    assert parse_spec({"structure": "velocity", "control_surface": "aileron"}).control_surface == (
        "aileron"
    )


@pytest.mark.slow
def test_static_deflection_of_each_surface_matches_the_models_steady_gain(surface_overrides):
    # independent: the static aeroelastic equilibrium (Newton on the steady UVLM) with each
    # surface deflected by +-1 mrad, against the linear model's steady-state gain
    # C (I - A)^-1 B + D of that surface's column. They differ by the wake: the model's is
    # frozen and truncated at 4 chords (this file's short wake), the steady solve's its own;
    # measured at 60 m/s: 0.01-1.6 %; 3 % allowed
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem

    # 60 m/s: well below flutter, where the truncated wake's share of the steady gain is small
    point = {**POINT, "speed_m_s": 60.0}
    case = load_case("luton1991-two-surface", surface_overrides)
    two = linearize(case, **point).system
    A, B, C, D = (np.asarray(M) for M in (two.A, two.B, two.C, two.D))
    gain = C @ np.linalg.solve(np.eye(A.shape[0]) - A, B) + D
    outputs = list(two.output_labels)
    system = AeroelasticSystem(case, **point)
    h = 1.0e-3
    for k in range(2):
        d = np.zeros(2)
        d[k] = h
        up, down = (solve_static(system, deflection_rad=s * d) for s in (1.0, -1.0))
        for name in ("tip_twist_rad", "tip_bending_m", "CL"):
            static = (getattr(up, name) - getattr(down, name)) / (2.0 * h)
            assert static == pytest.approx(gain[outputs.index(name), k], rel=0.03), (k, name)


@pytest.mark.slow
def test_identification_pulses_each_surface_as_its_single_surface_wing(surface_overrides):
    # a pulse on the two-surface wing's aileron (the flap held) against the aileron-only
    # wing's pulse: the same lattice (module notes), so the same march to round-off; the
    # flap's pulse is a second, named input
    from aeroservo.linear import SimIdSettings, identify_from_simulator

    outputs = ("tip_twist_rad", "root_bending_moment_N_m")
    point = {**POINT, "speed_m_s": 60.0}
    both = SimIdSettings(
        duration_s=0.12, excitations=("flap_pulse", "aileron_pulse"), outputs=outputs
    )
    two = identify_from_simulator(
        load_case("luton1991-two-surface", surface_overrides), settings=both, **point
    )
    assert list(two.system.input_labels) == ["flap_deflection_rad", "aileron_deflection_rad"]
    one = identify_from_simulator(
        load_case("luton1991", surface_overrides),
        settings=dataclasses.replace(both, excitations=("aileron_pulse",)),
        **point,
    )
    assert list(one.system.input_labels) == ["aileron_deflection_rad"]
    ref = one.responses[:, :, 0]
    assert np.abs(two.responses[:, :, 1] - ref).max() <= 1e-10 * np.abs(ref).max()
    assert _rel(two.responses[:, :, 0], ref) > 0.1  # the flap's own response differs
    with pytest.raises(CaseError, match="names no surface"):
        identify_from_simulator(
            load_case("luton1991-two-surface", surface_overrides),
            settings=dataclasses.replace(both, excitations=("spoiler_pulse",)),
            **point,
        )
