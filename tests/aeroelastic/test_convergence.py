"""Lattice convergence of the flutter speed (issue 11, item 4).

References: Richardson extrapolation of a sequence with a known limit and order (closed
form), and the flutter speed's own convergence on refined lattices of a coarse thesis wing.
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroservo.aeroelastic.convergence import flutter_convergence, richardson
from aeroservo.config import load_case
from aeroservo.errors import CaseError


def test_richardson_recovers_a_known_limit_and_order():
    # f(h) = 3 + 2 h^1.5 at h = 1, 1/2, 1/4: order 1.5 and the limit 3, exactly
    values = [3.0 + 2.0 * h**1.5 for h in (1.0, 0.5, 0.25)]
    observed, order, extrapolated, note = richardson(values, 2.0)
    assert observed == pytest.approx(1.5, rel=1e-12)
    assert extrapolated == pytest.approx(3.0, rel=1e-12)
    assert note == ""
    # two levels: the assumed order is used (first order, f = 1 + h: exact)
    observed, order, extrapolated, note = richardson([2.0, 1.5], 2.0, assumed_order=1.0)
    assert observed is None and order == 1.0 and extrapolated == pytest.approx(1.0)
    # not monotone: the order is assumed and said so
    observed, _, _, note = richardson([1.0, 2.0, 1.5], 2.0)
    assert observed is None and "monoton" in note
    with pytest.raises(CaseError):
        richardson([1.0], 2.0)


@pytest.mark.slow
def test_flutter_convergence_levels_match_direct_sweeps():
    # Thesis wing, 8 strips, modes B1, B2, C1, fixed 0 deg, chordwise 2 then 4 panels (the
    # step follows: one panel chord of travel). The finer level sweeps only a bracket around
    # the coarser level's flutter speed; it must find what a full sweep of that lattice finds
    # (to the bisection tolerances). Measured with the sheet near wake (the default): 78.29
    # and 79.30 m/s (the 2-panel lattice is 0.75/0.25 c, the hinge on a line: not of the
    # uniform family of 4/8/16, docs/flutter.md); with the point near wake 96.54 and 91.63.
    from aeroservo.aeroelastic.flutter import flutter_sweep
    from aeroservo.config import with_overrides

    case = load_case(
        "luton1991",
        [
            "discretisation.n_span=8",
            "discretisation.n_chord=2",
            "aero.shed_placement=step_fraction",
            "structure.n_bending_modes=2",
            "structure.n_torsion_modes=1",
        ],
    )
    speeds = [70.0, 90.0, 110.0]
    result = flutter_convergence(case, speeds, alpha_rad=0.0, n_levels=2)
    assert [lv.n_chord for lv in result.levels] == [2, 4]
    direct = flutter_sweep(
        with_overrides(case, ["discretisation.n_chord=4"]),
        speeds,
        alpha_rad=0.0,
        speed_tol_m_s=0.05,
    )
    fine = result.levels[1]
    assert fine.flutter_speed_m_s == pytest.approx(direct.flutter_speed_m_s, abs=0.1)
    assert fine.flutter_frequency_rad_s == pytest.approx(direct.flutter_frequency_rad_s, rel=1e-3)
    # the two lattices differ by about 1 m/s (not the 5 m/s of the point near wake)
    assert abs(result.levels[0].flutter_speed_m_s - fine.flutter_speed_m_s) < 2.0
    # two levels: first order assumed, extrapolated beyond the finest level
    assert result.observed_order is None and result.assumed_order == 1.0
    v1, v2 = result.levels[0].flutter_speed_m_s, fine.flutter_speed_m_s
    assert result.extrapolated_speed_m_s == pytest.approx(2.0 * v2 - v1)
    assert result.error_estimate_m_s == pytest.approx(abs(v2 - v1))


@pytest.mark.slow
def test_flutter_speed_converges_fast_with_the_sheet_near_wake():
    # Issue 11's Richardson bullet on a coarse thesis wing: 8 strips, modes B1, B2, C1, fixed
    # 0 deg, no aileron (so the 2-panel level is uniform too: one family 2/4/8), the step one
    # panel chord of travel at each level. Measured with the sheet near wake (the default):
    # 74.69, 79.30, 80.27 m/s, observed order 2.24, Richardson 80.53 m/s (error estimate
    # 0.26 m/s); 4/8/16 with the aileron (docs/flutter.md): 79.30, 80.27, 80.36 m/s, order
    # 3.5, Richardson 80.37. The 4-panel lattice (the preset's) is 1.5 % below the
    # extrapolated value: the 1 % is not met; 8 panels are within 0.32 %. With the
    # point near wake the same wing's 4/8/16 flutter speeds were 91.63, 86.47, ~83.5 m/s
    # (order ~0.8, 4 panels ~15 % high).
    case = load_case(
        "luton1991",
        [
            "discretisation.n_span=8",
            "discretisation.n_chord=2",
            "aileron.enabled=false",
            "structure.n_bending_modes=2",
            "structure.n_torsion_modes=1",
        ],
    )
    result = flutter_convergence(case, [70.0, 80.0, 90.0], alpha_rad=0.0, n_levels=3)
    speeds = [lv.flutter_speed_m_s for lv in result.levels]
    assert result.note == "" and result.observed_order > 1.5
    v_ext = result.extrapolated_speed_m_s
    assert abs(speeds[1] / v_ext - 1.0) < 0.02  # the preset's 4 panels
    assert abs(speeds[2] / v_ext - 1.0) < 0.005
    assert result.error_estimate_m_s < 0.5


def test_backward_rate_adds_a_first_order_term_that_bdf2_removes():
    # The coarse wing of the test above under both dGamma/dt formulas (the linear model
    # carries G_(k-2) under bdf2). Measured 2026-12-20: bdf2 72.93, 78.20, 79.68 m/s at
    # 2/4/8 panels (order 1.83, Richardson 80.26 +- 0.58); backward 74.69, 79.30, 80.27.
    # The backward rate lags half a step, an O(dt) error with dt = panel chord / V, so the
    # difference backward - bdf2 is first order in the panel size (ratio 2 per halving; 1.60
    # then 1.87 measured, the higher-order remainder fading): the finest ratio is asserted
    # within +-0.4 of 2. Without that term the bdf2 sequence is second order (1.5-2.5). Fitting
    # the backward levels with both known orders (V* + a h + b h^2 through three levels)
    # must give the bdf2 limit within the bdf2 error estimate (measured 80.35 vs 80.26).
    base = [
        "discretisation.n_span=8",
        "discretisation.n_chord=2",
        "aileron.enabled=false",
        "structure.n_bending_modes=2",
        "structure.n_torsion_modes=1",
    ]
    results = {
        rate: flutter_convergence(
            load_case("luton1991", [*base, f"aero.circulation_rate={rate}"]),
            [70.0, 80.0, 90.0],
            alpha_rad=0.0,
            n_levels=3,
        )
        for rate in ("backward", "bdf2")
    }
    speeds = {
        rate: np.array([lv.flutter_speed_m_s for lv in r.levels]) for rate, r in results.items()
    }
    bdf2 = results["bdf2"]
    assert bdf2.note == "" and 1.5 < bdf2.observed_order < 2.5
    lag = speeds["backward"] - speeds["bdf2"]
    assert np.all(lag > 0.0)
    assert lag[1] / lag[2] == pytest.approx(2.0, abs=0.4)
    h = np.array([1.0, 0.5, 0.25])
    v_limit = np.linalg.solve(np.column_stack([np.ones(3), h, h**2]), speeds["backward"])[0]
    assert abs(v_limit - bdf2.extrapolated_speed_m_s) < bdf2.error_estimate_m_s
