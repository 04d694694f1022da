"""The fixed-structure presets written relative to the wing (issue 21 item 4): gain bounds as
fractions of each sensor's natural gain, the decay rate as a fraction of the open-loop flutter
frequency (aeroservo.workflows.design.resolve_relative_synthesis,
aeroservo.workflows.lqg_points.natural_gains).

References, independent of the code under test:

(1) the bounds and decay rates the presets set by hand before, on the thesis wing (demo size:
    open-loop flutter 81.2 m/s at 19.20 rad/s, README and docs/design.md):
    velocity-multipoint |g1| <= 0.2 rad/(m/s), |g2| <= 0.5 s, 0.6 1/s; static-two-sensor
    0.5 s, 0.01 s^2 and the spec's default 0.2 1/s. The ratios must give them back to 1e-3;
(2) the natural gain's formula computed here: the aileron limit (the case file's) over the
    sensor's natural scale, the tip-twist limit times the flutter frequency (to the sensor's
    order) for a twist sensor, the static deflection at 0.95 L times the first bending
    frequency for the bending velocity; the deflection from an independent trim (luton1991,
    the static solver and trim of aeroservo.coupled) or from the uniform beam's closed form
    under its 1 g weight (Goland: no gravity, trimmed at alpha 0, so no load of its own).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from aeroservo.config import load_case
from aeroservo.design.spec import load_spec, parse_spec
from aeroservo.structure.modal import build_modal_model
from aeroservo.workflows.design import resolve_relative_synthesis

THETA = math.radians(1.0)
#: the first root of cos x cosh x = -1 (the clamped-free beam)
BETA1_L = 1.8751040687
#: the thesis wing's open-loop flutter point at demo size (README, docs/design.md)
LUTON_FLUTTER = (81.2, 19.20)
#: Goland's open-loop flutter frequency [rad/s] (docs/own-wing.md: ~69-70 rad/s; any value
#: checks the scaling)
GOLAND_FLUTTER_RAD_S = 69.2


def test_each_amount_takes_one_form():
    base = {"structure": "static-output", "sensors": ["twist_rate_rad_s"]}
    with pytest.raises(ValueError, match="gain_bounds or gain_bound_ratios, not both"):
        parse_spec({**base, "gain_bounds": [0.5], "gain_bound_ratios": [0.5]})
    with pytest.raises(ValueError, match="one finite ratio > 0 per sensor"):
        parse_spec({**base, "gain_bound_ratios": [0.5, 0.5]})
    with pytest.raises(ValueError, match="one finite ratio > 0 per sensor"):
        parse_spec({**base, "gain_bound_ratios": [0.0]})
    with pytest.raises(ValueError, match="decay_rate_1_s or decay_rate_flutter_ratio"):
        parse_spec(
            {
                **base,
                "gain_bounds": [0.5],
                "objective": {"decay_rate_1_s": 0.6, "decay_rate_flutter_ratio": 0.03},
            }
        )
    # the presets state the relative forms only
    for name in ("velocity-multipoint", "static-two-sensor"):
        spec = load_spec(name)
        assert spec.gain_bound_ratios is not None, name
        assert "gain_bounds" not in spec.model_fields_set, name
        assert spec.objective.decay_rate_flutter_ratio is not None, name
        assert "decay_rate_1_s" not in spec.objective.model_fields_set, name
    # absolute values stay as given, and nothing is looked at
    spec = parse_spec({**base, "gain_bounds": [0.3]})
    assert resolve_relative_synthesis(None, spec, math.nan, None) == (spec, [])


def test_unknown_flutter_frequency_names_the_fields():
    spec = parse_spec({"objective": {"decay_rate_flutter_ratio": 0.03}})
    with pytest.raises(Exception, match="speeds.open_loop_flutter_frequency_rad_s"):
        resolve_relative_synthesis(None, spec, None, None)


@pytest.mark.slow
def test_luton1991_resolves_to_the_hand_set_values():
    """The demo's wing: the trim at the design speed nearest flutter (velocity-multipoint's
    8 speeds 60-129.9 m/s: 79.98 m/s) solved here; each bound the ratio times the formula,
    and the hand-set value back to 1e-3."""
    from aeroservo.coupled.runs import _trimmed_alpha  # noqa: PLC2701
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem

    case = load_case("luton1991")
    flutter_m_s, omega_f = LUTON_FLUTTER
    speeds = np.linspace(60.0, 1.6 * flutter_m_s, 8)
    v = float(speeds[np.argmin(np.abs(speeds - flutter_m_s))])
    alpha = _trimmed_alpha(case, v, case.flight.trim_lift_N, None)
    q = solve_static(AeroelasticSystem(case, speed_m_s=v, alpha_rad=alpha)).q
    modal = build_modal_model(case)
    sec, length = case.sections, case.geometry.semispan_m
    nb = modal.n_bending
    w_s = abs(float(modal.bending_shapes(np.array([0.95 * length]))[0] @ q[:nb]))
    w_b = BETA1_L**2 * math.sqrt(
        sec.bending_stiffness_N_m2 / (sec.mass_per_length_kg_m * length**4)
    )
    limit = math.radians(case.aileron.max_deflection_deg)
    natural = {
        "bending_velocity_m_s": limit / (w_s * w_b),
        "twist_rate_rad_s": limit / (THETA * omega_f),
        "twist_acceleration_rad_s2": limit / (THETA * omega_f**2),
    }
    hand = {"velocity-multipoint": ([0.2, 0.5], 0.6), "static-two-sensor": ([0.5, 0.01], 0.2)}
    for name, (bounds, decay) in hand.items():
        spec = load_spec(name)
        resolved, notes = resolve_relative_synthesis(case, spec, omega_f, q)
        want = [r * natural[s] for r, s in zip(spec.gain_bound_ratios, spec.sensors, strict=True)]
        # the model's cantilever shapes are the uniform wing's exact ones (1e-6, the
        # sensor-scale test of tests/design/test_lqg_relative.py)
        np.testing.assert_allclose(resolved.gain_bounds, want, rtol=1e-6)
        np.testing.assert_allclose(resolved.gain_bounds, bounds, rtol=1e-3)
        assert resolved.objective.decay_rate_1_s == pytest.approx(decay, rel=1e-3)
        assert resolved.gain_bound_ratios is None
        assert resolved.objective.decay_rate_flutter_ratio is None
        assert len(notes) == 2 and "gain bounds" in notes[1]


def test_goland_resolves_to_its_own_scales():
    """Goland (no gravity, trimmed at alpha 0: no load of its own, so the bending scale is its
    weight carried at 1 g, the uniform beam's deflection); its own aileron limit and flutter
    frequency. The bending frequency of its CG-coupled modes is solved here (eigh)."""
    case = load_case("goland")
    modal = build_modal_model(case)
    spec = load_spec("velocity-multipoint")
    resolved, _ = resolve_relative_synthesis(case, spec, GOLAND_FLUTTER_RAD_S, np.zeros(modal.n_q))
    sec, length = case.sections, case.geometry.semispan_m
    p = sec.mass_per_length_kg_m * case.flight.gravity_m_s2
    y = 0.95 * length
    w_s = p * y**2 * (6 * length**2 - 4 * length * y + y**2) / (24 * sec.bending_stiffness_N_m2)
    w2, vectors = scipy.linalg.eigh(modal.stiffness_matrix, modal.mass_matrix)
    nb = modal.n_bending
    share = np.einsum("ik,ik->k", vectors[:nb], (modal.mass_matrix @ vectors)[:nb])
    w_b = float(np.sqrt(w2)[np.argmax(share > 0.5)])
    limit = math.radians(case.aileron.max_deflection_deg)
    want = [
        spec.gain_bound_ratios[0] * limit / (w_s * w_b),
        spec.gain_bound_ratios[1] * limit / (THETA * GOLAND_FLUTTER_RAD_S),
    ]
    # the deflection of 4 cantilever functions against the exact beam: the truncation at
    # 0.95 L is of order 1e-4 (tests/design/test_lqg_relative.py); eigh: 1e-9
    np.testing.assert_allclose(resolved.gain_bounds, want, rtol=5e-4)
    assert resolved.objective.decay_rate_1_s == pytest.approx(
        spec.objective.decay_rate_flutter_ratio * GOLAND_FLUTTER_RAD_S, rel=1e-12
    )
