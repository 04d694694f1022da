"""The envelope certificate per Monte Carlo sample on the 8 x 2 lattice (issue 20 item 3):
a built-to-fail sample whose law is stable at both design speeds but flies the open loop
between them is found unstable between two grid speeds, the instability confirmed by dense
eigenvalues of the perturbed case's own linearisation closed by the march's loop (no
certificate, no re-assembly); the sample is scored against the requirements it is given,
not ``Requirements()``'s defaults."""

from __future__ import annotations

import numpy as np
import pytest

from aeroservo.config import with_overrides
from aeroservo.controllers import SpeedBands, StaticOutputFeedback
from aeroservo.verify.uncertainty import Distribution, UncertaintyDeclaration, perturbed_case

pytestmark = pytest.mark.slow

SENSORS = ["bending_velocity_m_s", "twist_rate_rad_s"]
#: the demo velocity law's gains near 100 m/s (they stabilise the coarse wing there)
ON = StaticOutputFeedback(SENSORS, [[0.0066, 0.082]])
OFF = StaticOutputFeedback(SENSORS, [[0.0, 0.0]])
DESIGN_M_S = (70.0, 100.0)


@pytest.fixture(scope="module")
def untrimmed(coarse_case):
    """Gravity off at zero incidence: the equilibrium does not move with the structure, so
    the re-assembly is exact and the perturbed case's own linearisation is the reference."""
    return with_overrides(coarse_case, ["flight.gravity=false"])


@pytest.fixture(scope="module")
def failing_run(untrimmed):
    """One sample: GJ 0.95 (a degenerate box), the open loop flown between 75 and 95 m/s."""
    from aeroservo.verify.envelope import EnvelopeRequirements
    from aeroservo.verify.monte_carlo import monte_carlo_clearance

    declaration = UncertaintyDeclaration(
        {"torsion_stiffness_factor": Distribution("uniform", low=0.95, high=0.95)}, seed=3
    )
    law = SpeedBands((ON, OFF, ON), (75.0, 95.0))
    required = EnvelopeRequirements(min_damping_ratio=0.0, gain_margin_db=0.5,
                                    phase_margin_deg=5.0, delay_margin_steps=0.0,
                                    sensitivity_peak_db=60.0)  # fmt: skip
    result = monte_carlo_clearance(
        untrimmed,
        law,
        declaration,
        n_samples=1,
        speeds_m_s=DESIGN_M_S,
        envelope_m_s=(65.0, 105.0),
        linearize_kwargs={"alpha_rad": 0.0},
        requirements=required,
        worst_case_starts=0,
    )
    return result, law


def _radius(case, law, v, dt_s):
    """Spectral radius of the closed loop at ``v``: the perturbed case linearised at the
    nominal step, the band's law closed by ``close_loop``, ``numpy.linalg.eigvals``."""
    from aeroservo.controllers import close_loop
    from aeroservo.linear import linearize

    pinned = with_overrides(case, [f"discretisation.time_step_s={dt_s!r}"])
    model = linearize(pinned, speed_m_s=v, alpha_rad=0.0)
    loop = close_loop(model.system, law, speed_m_s=v)
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A)))))


def test_envelope_sample_finds_the_instability_between_grid_speeds(failing_run, untrimmed):
    from aeroservo.coupled.system import time_step_for_case

    result, law = failing_run
    (sample,) = result.samples
    assert sample["passed"] is False
    assert sample["failures"][0].startswith("stability (absolute flutter speed")
    v_f = float(sample["values"]["absolute_flutter_speed_m_s"])
    assert 75.0 < v_f < 95.0  # inside the open-loop band, between the design speeds
    assert float(sample["values"]["robust_flutter_speed_m_s"]) <= v_f
    assert float(sample["values"]["stable"]) >= 1.0
    # the requirements given are the ones scored (Requirements() would ask 6 dB / 45 deg)
    assert result.requirements.gain_margin_db == 0.5
    assert result.to_json()["requirements"]["phase_margin_deg"] == 5.0
    # independently: the design speeds are stable, and the bisected speed (tolerance
    # 0.2 m/s) brackets the first eigenvalue outside the unit circle of the sample's wing
    wing = perturbed_case(untrimmed, sample["parameters"])
    # each speed at the nominal model's step there (the re-assembly keeps it)
    for v in DESIGN_M_S:
        assert _radius(wing, law, v, time_step_for_case(untrimmed, v).dt_s) < 1.0
    below, above = v_f - 0.3, v_f + 0.3
    assert _radius(wing, law, below, time_step_for_case(untrimmed, below).dt_s) < 1.0
    assert _radius(wing, law, above, time_step_for_case(untrimmed, above).dt_s) > 1.0
