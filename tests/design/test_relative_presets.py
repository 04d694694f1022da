"""No thesis constants in the design chain (issue 21 item 4): speeds relative to the wing's own
flutter speed, the trim from the case, the search bracketed from the wing's own estimate.

References, independent of the chain: the thesis wing's former absolute speeds (60 m/s, issue
8's 100/125/150 m/s at its 81.2 m/s flutter speed), the case file's lift (thesis 5.3), and the
Patil HALE wing's published strip-theory flutter and divergence speeds (Patil, Hodges & Cesnik
2001: 32.21 m/s at 22.61 rad/s, 37.29 m/s).
"""

from __future__ import annotations

import numpy as np
import pytest

from aeroservo.config import load_case
from aeroservo.design.spec import DEFAULT_ALPHA_DEG, Trim, load_spec, parse_spec
from aeroservo.workflows.envelope import cut_speeds, speed_limit, wing_estimate
from aeroservo.workflows.stages import OpenLoopFlutter, design_speeds

THESIS_FLUTTER_M_S = 81.2  # README / docs/design.md: the demo's open-loop flutter speed


def test_presets_hold_no_absolute_speed_or_lift():
    for name in ("velocity-multipoint", "static-two-sensor"):
        spec = load_spec(name)
        assert spec.speeds.speeds_m_s is None and spec.speeds.min_m_s is None, name
        assert spec.trim.lift_N is None and spec.trim.alpha_deg is None, name
        assert spec.verification_speeds_m_s is None, name


def test_design_speeds_scale_with_the_wing_and_keep_the_thesis_wings():
    spec = load_spec("velocity-multipoint")
    # on the thesis wing: the former absolute 60 m/s and 1.6 x flutter, 8 speeds
    thesis = design_speeds(spec, OpenLoopFlutter(THESIS_FLUTTER_M_S, 19.2)).speeds_m_s
    np.testing.assert_allclose(thesis, np.linspace(60.0, 1.6 * THESIS_FLUTTER_M_S, 8))
    # a wing twice as fast: every speed twice (to the 0.1 m/s rounding of the lowest)
    fast = design_speeds(spec, OpenLoopFlutter(2 * THESIS_FLUTTER_M_S, 19.2)).speeds_m_s
    np.testing.assert_allclose(fast, 2 * thesis, atol=0.1)


def test_verification_speeds_are_the_thesis_wings_at_its_flutter_speed():
    speeds = load_spec("velocity-multipoint").verification_speeds(THESIS_FLUTTER_M_S)
    # issue 8's 100, 125, 150 m/s, to the ratios' two decimals (0.005 x 81.2 = 0.4 m/s)
    np.testing.assert_allclose(speeds, [100.0, 125.0, 150.0], atol=0.41)
    assert parse_spec({"verification_speeds_m_s": [90.0]}).verification_speeds(200.0) == [90.0]


def test_trim_default_comes_from_the_case():
    luton, goland = load_case("luton1991"), load_case("goland")
    # luton1991's case file states thesis 5.3's lift; Goland's states none: a fixed angle
    assert Trim().for_case(luton).lift_N == luton.flight.trim_lift_N == 7819.0
    assert goland.flight.trim_lift_N is None
    assert Trim().for_case(goland).alpha_deg == DEFAULT_ALPHA_DEG == 0.0
    # the spec's trim wins over the case's
    assert Trim(alpha_deg=1.0).for_case(luton).alpha_deg == 1.0
    assert Trim(lift_N=100.0).for_case(goland).lift_N == 100.0
    # a case override reaches the chain
    heavy = load_case("goland", ["flight.trim_lift_N=5000"])
    assert Trim().for_case(heavy).lift_N == 5000.0


def test_divergence_cut_is_said_and_explicit_speeds_are_dropped():
    spec = load_spec("velocity-multipoint")
    limit = speed_limit(spec, 100.0)
    assert limit == pytest.approx(95.0)
    cut = design_speeds(spec, OpenLoopFlutter(THESIS_FLUTTER_M_S, 19.2), limit_m_s=limit)
    assert cut.speeds_m_s[-1] == pytest.approx(95.0) and cut.speeds_m_s[0] == pytest.approx(60.0)
    (sentence,) = cut.cuts
    assert "speeds.max_flutter_ratio" in sentence and "95.0 m/s" in sentence
    kept, said = cut_speeds([80.0, 99.0], limit, "verification speeds", "verification_speeds_m_s")
    assert kept == [80.0] and "99.0" in said and "verification_speeds_m_s" in said
    explicit = parse_spec({"speeds": {"speeds_m_s": [120.0, 130.0]}})
    with pytest.raises(Exception, match=r"design speeds: .*speeds\.speeds_m_s"):
        design_speeds(explicit, OpenLoopFlutter(THESIS_FLUTTER_M_S, 19.2), limit_m_s=limit)


def test_lowest_above_the_divergence_bounded_top_names_the_field():
    spec = parse_spec({"speeds": {"min_flutter_ratio": 1.2}})
    with pytest.raises(Exception, match=r"design speeds: .*speeds\.min_flutter_ratio"):
        design_speeds(spec, OpenLoopFlutter(100.0, 19.2), limit_m_s=110.0)


def test_patil_estimate_matches_the_published_strip_theory():
    # Patil, Hodges & Cesnik (2001), strip theory: flutter 32.21 m/s at 22.61 rad/s, divergence
    # 37.29 m/s; our strip p-k and the quasi-steady divergence within 1.5 % (the published
    # values are to 3 figures and their structural model is the intrinsic beam's)
    est = wing_estimate(load_case("patil-hale"))
    assert est.pk_flutter_speed_m_s == pytest.approx(32.21, rel=0.015)
    assert est.pk_flutter_frequency_rad_s == pytest.approx(22.61, rel=0.015)
    assert est.pk_divergence_speed_m_s == pytest.approx(37.29, rel=0.015)
    # the lattice's divergence: the lifting surface's tip loss lowers the aerodynamic stiffness
    # (it diverges later than strip theory), within 10 %
    assert 1.0 < est.divergence_speed_m_s / est.pk_divergence_speed_m_s < 1.1
