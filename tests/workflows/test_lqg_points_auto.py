"""The LQG operating points chosen from the open-loop models (issue 21 item 4): the band edge
at the open-loop flutter speed and each band's design speed at the band's centre in the
nu-gap (aeroservo.workflows.lqg_points: graph_distance, nu_gap, band_centre,
auto_design_points).

References, independent of the code under test:

(1) two static gains ``tan a``, ``tan b``: their graphs are lines at angles ``a``, ``b`` and
    Vinnicombe's chordal distance is ``|sin(a - b)|`` (the nu-gap of two constants);
(2) Vinnicombe's example of a stable and an unstable lag, ``1/(s + e)`` and ``1/(s - e)``:
    one unstable pole apart, yet close, because the winding number of
    ``1 + G2~ G1`` makes up the difference; the chordal distance peaks at ``omega = 0`` with
    ``2 e / (1 + e^2)``. The bilinear (Tustin) map keeps frequency-response values and the
    unstable-pole count, so their Tustin discretisations have the same nu-gap; a wrong sign
    of the winding number gives 1 instead;
(3) the frequency responses evaluated by python-control (SLICOT TB05AD), not the Schur or
    chain substitution the chain uses, for the nu-gaps of the wing's own design plants.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from aeroservo.design.spec import LQGPoint, load_spec, parse_spec
from aeroservo.errors import CaseError
from aeroservo.lti.frequency import plant_response
from aeroservo.workflows.lqg_points import (
    band_centre,
    graph_distance,
    nu_gap,
    nu_gap_grid,
)
from aeroservo.workflows.stages import OpenLoopFlutter, design_speeds


def test_chordal_distance_of_static_gains_is_the_sine_of_their_angle():
    a, b = np.array([0.1, 0.4, -0.7, 1.2]), np.array([0.3, 0.4, 0.2, -0.3])
    distance, winding = graph_distance(np.tan(a)[:, None], np.tan(b)[:, None])
    assert distance == pytest.approx(np.abs(np.sin(a - b)), abs=1e-12)
    assert winding == pytest.approx(1.0 + np.tan(a) * np.tan(b), rel=1e-12)
    # two outputs: the angle between the lines [g; 1] in C^3, from their inner product
    g1, g2 = np.array([[1.0 + 2.0j, -0.5]]), np.array([[0.3, 2.0 - 1.0j]])
    u, v = np.append(g1[0], 1.0), np.append(g2[0], 1.0)
    cos = abs(np.vdot(v, u)) / (np.linalg.norm(u) * np.linalg.norm(v))
    assert graph_distance(g1, g2)[0][0] == pytest.approx(math.sqrt(1.0 - cos**2), rel=1e-12)


def _tustin_lag(pole_1_s: float, dt_s: float):
    """``1 / (s - pole)`` by Tustin: ``(A, B, C, D, dt)``."""
    A, B, C, D, _ = scipy.signal.cont2discrete(
        tuple(np.array([[x]]) for x in (pole_1_s, 1.0, 1.0, 0.0)), dt_s, method="bilinear"
    )
    return A, B, C, D, dt_s


@pytest.mark.parametrize("eps", [0.1, 0.5])
def test_nu_gap_of_a_stable_and_an_unstable_lag_is_vinnicombes_closed_form(eps):
    dt = 0.01
    stable, unstable = _tustin_lag(-eps, dt), _tustin_lag(eps, dt)
    assert abs(unstable[0][0, 0]) > 1.0 > abs(stable[0][0, 0])
    omega = nu_gap_grid([(eps, 1.0)], math.pi / dt, n_log=4000)
    g1, g2 = (plant_response(*sys)(omega)[:, :, 0] for sys in (stable, unstable))
    expected = 2.0 * eps / (1.0 + eps**2)
    # at omega = 0 on the grid the peak is exact; either order (the nu-gap is symmetric)
    assert nu_gap(g1, g2, 0, 1) == pytest.approx(expected, rel=1e-9)
    assert nu_gap(g2, g1, 1, 0) == pytest.approx(expected, rel=1e-9)
    # with the pole counts swapped the winding number no longer makes up the difference
    assert nu_gap(g1, g2, 1, 0) == 1.0
    # a zero plant and the unstable lag: nothing winds, one unstable pole apart
    assert nu_gap(np.zeros_like(g2), g2, 0, 1) == 1.0


def test_band_centre_is_the_minimax_model_of_a_family_of_known_nu_gaps():
    # static gains tan(theta): the nu-gaps |sin(theta_i - theta_j)| (reference 1); the
    # angles grow fast with speed near the top, as a wing's responses do near flutter
    speeds = np.array([50.0, 60.0, 70.0, 80.0, 90.0, 100.0])
    theta = np.array([0.0, 0.05, 0.12, 0.22, 0.40, 0.70])
    g = np.tan(theta)[:, None]
    gaps = np.array([[nu_gap(g[[i]], g[[j]], 0, 0) for j in range(6)] for i in range(6)])
    assert gaps == pytest.approx(np.abs(np.sin(theta[:, None] - theta[None, :])), abs=1e-12)
    # band [0, 95): angles 0..0.40, the centre the one nearest 0.20: 80 m/s (not the middle
    # speed 70 m/s: the family moves faster at the top)
    assert speeds[band_centre(gaps, speeds, (0.0, 95.0))] == 80.0
    # band [55, inf): angles 0.05..0.70, nearest the middle 0.375: 90 m/s
    assert speeds[band_centre(gaps, speeds, (55.0, math.inf))] == 90.0
    # band [45, 75): 50, 60, 70 m/s at 0, 0.05, 0.12: 60 m/s (its farthest 0.07 away)
    assert speeds[band_centre(gaps, speeds, (45.0, 75.0))] == 60.0
    # two models tie (each is the other's farthest): the one nearest the band's
    # dynamic-pressure centre, sqrt((50^2 + 65^2) / 2) = 58.0 and sqrt((60^2 + 75^2) / 2)
    # = 67.9 m/s (V_lo the band's lowest model, V_hi its edge)
    assert speeds[band_centre(gaps, speeds, (0.0, 65.0))] == 60.0
    assert speeds[band_centre(gaps, speeds, (55.0, 75.0))] == 70.0
    # the last band (no edge): V_hi its highest model, sqrt((90^2 + 100^2) / 2) = 95.1 m/s
    assert speeds[band_centre(gaps, speeds, (85.0, math.inf))] == 100.0
    # largest nu-gaps within NU_GAP_TIE (0.01) of each other, as a band of lightly damped
    # plants above flutter gives (all about 1 apart): 100 m/s is the minimax (0.995 against
    # 0.999), yet the tie goes to the dynamic-pressure centre sqrt((80^2 + 100^2) / 2) = 90.6
    near = gaps.copy()
    near[3, 4], near[3, 5], near[4, 5] = 0.999, 0.99, 0.995
    near[4, 3], near[5, 3], near[5, 4] = 0.999, 0.99, 0.995
    assert speeds[band_centre(near, speeds, (75.0, math.inf))] == 90.0
    near[3, 5] = near[5, 3] = near[4, 5] = near[5, 4] = 0.98  # now 100 m/s by 0.019
    assert speeds[band_centre(near, speeds, (75.0, math.inf))] == 100.0
    with pytest.raises(CaseError, match="no design speed in the band") as info:
        band_centre(gaps, speeds, (200.0, 300.0))
    assert "\n" not in str(info.value)


def test_auto_is_accepted_and_the_edge_is_the_flutter_speed():
    spec = load_spec("lqg-accelerometers")
    low, high = spec.lqg_points
    assert low.auto_speed and high.auto_speed and low.up_to_flutter_ratio == "auto"
    assert low.band_edge(81.23) == 81.2
    with pytest.raises(CaseError, match="'auto'"):
        low.design_speed(81.2)
    # an 'auto' point adds no design speed (it is chosen from them); a fixed one still does
    open_loop = OpenLoopFlutter(100.0, 19.0)
    base = {"structure": "lqg", "sensors": ["twist_rate_rad_s"], "sensor_noise_rms": [0.1]}
    speeds = {"speeds": {"speeds_m_s": [60.0, 90.0, 130.0]}}
    auto = parse_spec(
        {
            **base,
            **speeds,
            "lqg_points": [
                {"flutter_ratio": "auto", "up_to_flutter_ratio": "auto"},
                {"flutter_ratio": 1.2},
            ],
        }
    )
    assert design_speeds(auto, open_loop).added_m_s == (120.0,)
    with pytest.raises(ValueError, match="flutter_ratio"):
        LQGPoint(flutter_ratio="centre")


@pytest.mark.slow  # five coarse linearisations
def test_the_wing_resolves_to_the_centre_of_nu_gaps_python_control_computes(coarse_case):
    """luton1991 (8 x 2): the preset's 'auto' points resolved on the chain's own design
    plants at 5 design speeds; the nu-gaps recomputed from python-control's frequency
    responses (reference 3) name the same centres, and the edge is the flutter speed."""
    import control as ct

    from aeroservo.structure.modal import build_modal_model
    from aeroservo.workflows.lqg_points import (
        _output_scales,  # noqa: PLC2701 (the sensors' natural scales the rule uses)
        _unstable_count,  # noqa: PLC2701
        open_loop_modes,
        resolve_auto_points,
    )
    from aeroservo.workflows.stages import design_plants

    spec = load_spec("lqg-accelerometers")
    spec = spec.model_copy(update={"speeds": spec.speeds.model_copy(update={"count": 5})})
    open_loop = OpenLoopFlutter(77.32, 19.19)  # the 8 x 2 wing's, as the UVLM search finds
    plants = design_plants(coarse_case, spec, design_speeds(spec, open_loop), open_loop)
    resolved, notes = resolve_auto_points(coarse_case, spec, plants, open_loop)
    low, high = resolved.lqg_points
    assert low.up_to_m_s == 77.3 and low.flutter_ratio is None and high.flutter_ratio is None
    record = resolved.model_dump()["lqg_points"]  # what the design record keeps
    assert [(r["speed_m_s"], r["up_to_m_s"]) for r in record] == [
        (low.speed_m_s, 77.3),
        (high.speed_m_s, None),
    ]
    assert len(notes) == 3 and all("'auto'" in n for n in notes)

    speeds = plants.speeds_m_s
    modal = build_modal_model(coarse_case)
    modes = open_loop_modes(modal, speeds, plants.models, open_loop.frequency_rad_s)
    q = plants.models[int(np.argmin(speeds))].operating_point["q_static"]
    scales = np.asarray(_output_scales(modal, modes, spec, q)[0])
    limit = plants.options.max_deflection_rad
    nyquist = min(math.pi / p.dt_s for p in plants.plants)
    poles = []
    for m in plants.models:
        s = np.log(np.asarray(m.eigen()[0], dtype=complex)) / m.dt_s
        poles += [(abs(x), -x.real / abs(x)) for x in s]
    omega = nu_gap_grid(poles, nyquist, n_log=300)
    responses = []
    for p in plants.plants:
        h = ct.frequency_response(p.sensor_plant(), omega).complex  # (p, 1, n_omega)
        responses.append(np.moveaxis(h[:, 0, :], -1, 0) * limit / scales)
    unstable = [_unstable_count(m) for m in plants.models]
    n = len(speeds)
    gaps = np.array(
        [
            [nu_gap(responses[i], responses[j], unstable[i], unstable[j]) for j in range(n)]
            for i in range(n)
        ]
    )
    assert speeds[band_centre(gaps, speeds, (0.0, 77.3))] == low.speed_m_s
    assert speeds[band_centre(gaps, speeds, (77.3, math.inf))] == high.speed_m_s
    # the flutter band's centre is a real minimax (no tie) above the edge
    assert 77.3 < high.speed_m_s < speeds.max()
