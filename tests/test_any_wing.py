"""Any valid wing: modes, statics, linearisation and p-k either succeed with finite results or
stop with a one-line AeroservoError naming the cause (issue 11, item 5).

Property test (hypothesis): random planforms, section properties, air density and aileron
on or off, drawn within the schema's ranges (the positive quantities from physically
plausible decades), on a coarse lattice (2 x 4 panels, one bending and one torsion mode, a
short frozen wake) and a p-k sweep tracked in 2.5 m/s steps, so that one example costs about
a third of a second. The references are the
invariants every result must satisfy: finite numbers, positive in-vacuo frequencies, the
static equilibrium's residual, and errors that are one line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from aeroservo.aeroelastic.pk import pk_sweep, wing_system
from aeroservo.config import load_case
from aeroservo.coupled.static import solve_static
from aeroservo.coupled.system import AeroelasticSystem
from aeroservo.errors import AeroservoError
from aeroservo.linear.linearize import linearize
from aeroservo.structure import build_modal_model

pytestmark = pytest.mark.slow  # the property test's drawn cases (modes, statics, linearisations)

#: The p-k sweep of every drawn wing [m/s], tracked in steps of PK_STEP_M_S from 0: 60 steps
#: to 150 m/s instead of the default 200 (1/200 of the top speed, 0.75 m/s). The tracking was
#: four fifths of an example's cost. On the 200 draws of the 200-wing test (2026-12-25) both
#: steps gave the same outcome (finite roots, or a one-line SolverError) for 189 of the 191
#: wings that load, the coarse step finishing the other 2 where the fine one stopped, and the
#: same flutter speed to 4e-4 m/s on all 46 that flutter, in a third of the time.
PK_SPEEDS_M_S = np.linspace(5.0, 150.0, 6)
PK_STEP_M_S = 2.5


@st.composite
def wings(draw):
    chord = draw(st.floats(0.3, 3.0))
    mass = draw(st.floats(2.0, 50.0))
    over = [
        f"geometry.semispan_m={draw(st.floats(2.0, 20.0))!r}",
        f"geometry.root_chord_m={chord!r}",
        f"geometry.tip_chord_m={chord * draw(st.floats(0.3, 1.0))!r}",
        f"geometry.elastic_axis_chord_frac={draw(st.floats(0.2, 0.6))!r}",
        f"sections.mass_per_length_kg_m={mass!r}",
        # radius of gyration about the elastic axis 0.15-0.45 chords
        f"sections.inertia_per_length_kg_m={mass * (chord * draw(st.floats(0.15, 0.45))) ** 2!r}",
        f"sections.cg_offset_m={chord * draw(st.floats(-0.2, 0.2))!r}",
        f"sections.bending_stiffness_N_m2={10 ** draw(st.floats(4.0, 7.0))!r}",
        f"sections.torsion_stiffness_N_m2={10 ** draw(st.floats(4.0, 7.0))!r}",
        f"flight.air_density_kg_m3={draw(st.floats(0.1, 1.3))!r}",
        f"aileron.enabled={'true' if draw(st.booleans()) else 'false'}",
        "discretisation.n_chord=2",
        "discretisation.n_span=4",
        "discretisation.wake_length_chords=3",
        "aero.free_wake=false",
        "structure.n_bending_modes=1",
        "structure.n_torsion_modes=1",
        "structure.n_elements=12",
    ]
    return over, draw(st.floats(15.0, 60.0))


@st.composite
def wings_with_controls(draw):
    """:func:`wings` with gravity on or off and the aileron's span and chord drawn."""
    over, speed = draw(wings())
    start = draw(st.floats(0.0, 0.8))
    end = draw(st.floats(start + 0.1, 1.0))
    over += [
        f"flight.gravity={'true' if draw(st.booleans()) else 'false'}",
        f"aileron.span_start_frac={start!r}",
        f"aileron.span_end_frac={end!r}",
        f"aileron.chord_frac={draw(st.floats(0.1, 0.4))!r}",
    ]
    return over, speed


def _one_line(err: AeroservoError, stage: str) -> None:
    event(f"{stage}: {type(err).__name__}")
    message = str(err)
    assert message and "\n" not in message, message


@settings(
    max_examples=15,
    deadline=60_000,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(wings())
def test_random_wings_run_or_fail_in_one_line(drawn):
    _chain(*drawn)


@pytest.mark.slow
@settings(
    max_examples=200,
    deadline=120_000,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(wings_with_controls())
def test_200_random_wings_with_gravity_and_aileron_drawn(drawn):
    # issue 21 item 6: at least 200 drawn cases through modes, statics, one linearisation
    # and a p-k sweep, gravity on or off, the aileron's span and chord drawn
    _chain(*drawn)


def _chain(overrides, speed):
    """Modes, p-k, statics and one linearisation of a drawn wing (see the module notes)."""
    try:
        case = load_case("luton1991", overrides)
    except AeroservoError as err:  # e.g. a core radius too large for a small chord
        _one_line(err, "case")
        return
    model = build_modal_model(case)
    omega = np.asarray(model.natural_frequencies_rad_s)
    assert np.all(np.isfinite(omega)) and np.all(omega > 0.0)

    try:
        pk = pk_sweep(wing_system(model, case), PK_SPEEDS_M_S, max_step_m_s=PK_STEP_M_S)
        assert np.all(np.isfinite(pk.frequencies_rad_s))
        assert np.all(np.isfinite(pk.damping_ratio))
    except AeroservoError as err:
        _one_line(err, "p-k")

    alpha = math.radians(1.0)
    try:
        system = AeroelasticSystem(case, speed_m_s=speed, alpha_rad=alpha)
        assert math.isfinite(system.dt_s) and system.dt_s > 0.0
        static = solve_static(system)
    except AeroservoError as err:  # static divergence, a too-large deflection: one line
        _one_line(err, "static")
        return
    assert np.all(np.isfinite(static.q)) and math.isfinite(static.lift_N)
    # the equilibrium balances: residual small against the aerodynamic force scale
    scale = max(abs(static.lift_N), 1.0)
    assert static.residual_N < 1e-6 * scale * max(case.geometry.semispan_m, 1.0)

    try:
        lin = linearize(case, speed_m_s=speed, alpha_rad=alpha, static_solution=static)
    except AeroservoError as err:  # e.g. a wing without an aileron (until it linearises)
        _one_line(err, "linearize")
        return
    event("linearized")
    assert np.all(np.isfinite(np.asarray(lin.system.A)))
    for mode in lin.aeroelastic_modes():
        assert math.isfinite(mode["frequency_rad_s"]) and math.isfinite(mode["damping_ratio"])


def test_wing_without_aileron_marches():
    # aileron.enabled = false: the march has no control surface and must still run; the
    # lift of the developed equilibrium is the steady lattice's (same wing, same angle)
    from aeroservo.coupled.march import Disturbance, MarchSettings, simulate

    case = load_case(
        "luton1991",
        [
            "aileron.enabled=false",
            "discretisation.n_span=4",
            "structure.n_bending_modes=1",
            "structure.n_torsion_modes=1",
            "discretisation.wake_length_chords=3",
        ],
    )
    system = AeroelasticSystem(case, speed_m_s=20.0, alpha_rad=math.radians(3.0))
    static = solve_static(system)
    result = simulate(
        system,
        MarchSettings(n_steps=20, disturbance=Disturbance(tip_twist_rad=1e-3)),
    )
    assert result.completed
    lift = result.dataset["lift_N"].values
    assert np.all(np.isfinite(lift))
    # once the wake is truncated (a straight tail, no starting vortex) and 20 steps after a
    # 1 mrad kick, the lift is that of the steady equilibrium to a few %
    assert lift[-1] == pytest.approx(static.lift_N, rel=0.05)
    assert np.all(result.dataset["aileron_deflection_rad"].values == 0.0)
