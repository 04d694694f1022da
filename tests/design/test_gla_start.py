"""The several-surface synthesis's extra first start (GLA22b item 3): the one-surface optimum
on the aileron, embedded with zero gains on the other surfaces.

References, independent of the slicing and embedding code: the one-surface design plant
built from the one-surface wing model itself (``design_plant`` on the aileron's column, as
test_mimo.py builds it), on which the embedded law must have the same H2 objective and the
same closed-loop spectral radius as the one-surface law (a zero flap row leaves the flap's
actuator at rest: its states are uncontrollable and add nothing to the gust's response).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_mimo import LIMITS, TWIST, _one_surface, _two_surface_wing

from aeroservo.design.output_feedback import ControllerStructure, evaluate_objective
from aeroservo.design.plant import design_plant
from aeroservo.workflows.stages import _embed_theta, _one_surface_plant

SENSORS = ["twist_rate_rad_s", "twist_acceleration_rad_s2"]


@pytest.mark.parametrize("n_states", [0, 1])
def test_the_embedded_aileron_law_is_the_one_surface_law(n_states):
    wing = _two_surface_wing()
    two = design_plant(wing, SENSORS, TWIST, **LIMITS)
    one = design_plant(_one_surface(wing, "aileron"), SENSORS, TWIST, **LIMITS)
    sliced = _one_surface_plant(two, 1)
    assert sliced.controls == ("aileron_command_rad",)
    s1 = ControllerStructure(tuple(SENSORS), (0.05, 0.002), n_states=n_states)
    s2 = ControllerStructure(tuple(SENSORS), (0.05, 0.002), n_states=n_states, n_inputs=2)
    theta1 = np.random.default_rng(3).uniform(-0.3, 0.3, s1.n_params)
    if n_states:
        theta1[0] = -0.05  # a stable compensator pole (-10 rad/s)
    theta2 = _embed_theta(theta1, s2, 1)
    assert theta2.size == s2.n_params
    # the flap's row of the embedded law is zero, the aileron's is the one-surface law's
    if n_states:
        Ac1, Bc1, Cc1, Dc1 = s1.continuous(theta1)
        Ac2, Bc2, Cc2, Dc2 = s2.continuous(theta2)
        np.testing.assert_array_equal(Ac2, Ac1)
        np.testing.assert_array_equal(Bc2, Bc1)
        np.testing.assert_array_equal(Cc2, np.vstack([0 * Cc1, Cc1]))
        np.testing.assert_array_equal(Dc2, np.vstack([0 * Dc1, Dc1]))
    else:
        K = s2.gains_si(theta2)[0]
        np.testing.assert_array_equal(K[0], 0.0)
        np.testing.assert_array_equal(K[1], s1.gains_si(theta1)[0])
    sigma = 0.1
    reference = evaluate_objective([one], s1, theta1, sigma)
    assert np.isfinite(reference) and reference > 0
    assert evaluate_objective([sliced], s1, theta1, sigma) == pytest.approx(reference, rel=1e-9)
    assert evaluate_objective([two], s2, theta2, sigma) == pytest.approx(reference, rel=1e-9)
