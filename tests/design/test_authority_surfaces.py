"""Quasi-static authority over several surfaces (design.authority.surface_authority).

References: (1) closed forms on synthetic gain matrices whose null space is known (two
surfaces: the twist row (t1, t2) has the null direction (t2, -t1)); (2) SciPy's HiGHS linear
programme on the same constraints, an independent solver of the vertex enumeration;
(3) a long held simulation of a dynamic two-surface wing model under the reported steady
combination (the steady state of the recursion, not the gain formula); (4) the one-surface
analysis (QuasiStaticAuthority) bit for bit on a one-surface model; (5) the two-surface
preset's answer against the two single-surface wings' linearisations (superposition: the
flap-only and the aileron-only case have the two-surface wing's lattice).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import scipy.optimize

from aeroservo import signals
from aeroservo.design.authority import (
    STATIC_GAINS_KEY,
    StaticGains,
    case_authority,
    keep_static_gains,
    quasi_static_authority,
    surface_authority,
)
from aeroservo.errors import CaseError

OUTPUTS = (signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST, signals.CL)


def _gains(rbm, twist, gust=(4000.0, 0.002), cl=None):
    names = [f"s{k}_deflection_rad" for k in range(len(rbm))]
    cl = np.zeros(len(rbm) + 1) + 0.1 if cl is None else np.asarray(cl)
    gain = np.vstack([[*rbm, gust[0]], [*twist, gust[1]], cl])
    return StaticGains((*names, signals.GUST_VELOCITY), OUTPUTS, gain)


def _limits(m, deg=15.0, rate_deg_s=200.0):
    return {f"s{k}": (math.radians(deg), math.radians(rate_deg_s)) for k in range(m)}


def _lp(auth, lo, hi):
    """max r = -(a_M . d) / g_M over lo <= a_theta . d <= hi and the box (HiGHS)."""
    b = auth.deflection_bounds_rad_per_m_s
    res = scipy.optimize.linprog(
        auth.rbm_per_rad / auth.rbm_per_gust,  # minimise -r
        A_ub=np.vstack([auth.twist_per_rad, -auth.twist_per_rad]),
        b_ub=[hi, -lo],
        bounds=list(zip(-b, b, strict=True)),
        method="highs",
    )
    assert res.status == 0
    return min(1.0, -res.fun)


def test_two_surfaces_closed_form_null_space_and_cut():
    # flap: +6e4 N m, -0.01 rad per rad; aileron: +4e4 N m, -0.05 rad per rad
    auth = surface_authority(
        _gains([6e4, 4e4], [-0.01, -0.05]), 80.0, _limits(2), design_gust_m_s=17.07
    )
    n = auth.twist_null_space[:, 0]
    assert abs(n @ [-0.01, -0.05]) <= 1e-15
    assert abs(abs(n @ np.array([-0.05, 0.01])) / math.hypot(0.05, 0.01) - 1.0) <= 1e-12
    # closed form: d = t (5, -1); |t| <= b / 5 (the flap binds); cut = 2.6e5 |t| / 4000
    b = math.radians(15.0) / 17.07
    rate_b = math.radians(200.0) / (math.pi * 80.0 / (2 * 107.0) * 17.07)
    assert auth.deflection_bounds_rad_per_m_s == pytest.approx([b, b], rel=1e-15)
    assert rate_b > b  # the deflection limit binds, not the rate
    cut = auth.twist_neutral
    assert cut.reduction == pytest.approx(2.6e5 * (b / 5) / 4000.0, rel=1e-12)
    assert cut.deflection_per_gust_rad_per_m_s == pytest.approx([-b, b / 5], rel=1e-12)
    assert cut.twist_ratio == pytest.approx(1.0, abs=1e-12)
    assert cut.limited_by == ("s0 deflection",)
    # the rate binds when the gust is short and fast: 2 H / (pi V) below delta_max / rate_max
    fast = surface_authority(
        _gains([6e4, 4e4], [-0.01, -0.05]),
        80.0,
        _limits(2, rate_deg_s=10.0),
        design_gust_m_s=17.07,
    )
    assert fast.twist_neutral.limited_by == ("s0 rate",)
    assert fast.twist_neutral.reduction == pytest.approx(
        2.6e5 * (math.radians(10.0) / (math.pi * 80.0 / 214.0 * 17.07) / 5) / 4000.0, rel=1e-12
    )


@pytest.mark.parametrize("m", [2, 3, 4])
@pytest.mark.parametrize("seed", range(5))
def test_cuts_equal_an_independent_linear_programme(m, seed):
    rng = np.random.default_rng(100 * m + seed)
    auth = surface_authority(
        _gains(rng.normal(0, 5e4, m), rng.normal(0, 0.03, m), gust=(4000.0, 0.002)),
        70.0,
        {f"s{k}": (math.radians(rng.uniform(5, 20)), 3.0) for k in range(m)},
        design_gust_m_s=rng.uniform(5, 20),
    )
    neutral, rise = auth.twist_neutral, auth.no_twist_rise
    assert neutral.reduction == pytest.approx(_lp(auth, 0.0, 0.0), abs=1e-9)
    assert rise.reduction == pytest.approx(_lp(auth, -0.004, 0.0), abs=1e-9)
    assert rise.reduction >= neutral.reduction - 1e-12
    b = auth.deflection_bounds_rad_per_m_s
    for cut in (neutral, rise):
        d = cut.deflection_per_gust_rad_per_m_s
        assert np.all(np.abs(d) <= b * (1 + 1e-12))
        r = -(auth.rbm_per_rad @ d) / auth.rbm_per_gust
        assert r == pytest.approx(cut.reduction, abs=1e-12)
    twist = auth.twist_per_gust + auth.twist_per_rad @ neutral.deflection_per_gust_rad_per_m_s
    assert twist == pytest.approx(auth.twist_per_gust, rel=1e-9)
    assert rise.twist_ratio <= 1.0 + 1e-9


def test_the_cut_scales_with_one_over_the_gust():
    """The bounds are delta_max / U: a cut r holds up to full_cut_gust / r (checked by
    recomputing at other design gusts)."""
    gains = _gains([6e4, 4e4], [-0.01, -0.05])
    cut = surface_authority(gains, 80.0, _limits(2), design_gust_m_s=17.07).twist_neutral
    for u in (2.0, 5.0, 17.07, 40.0):
        again = surface_authority(gains, 80.0, _limits(2), design_gust_m_s=u).twist_neutral
        assert again.reduction == pytest.approx(min(1.0, cut.full_cut_gust_m_s / u), rel=1e-12)
    assert cut.gust_for_cut_m_s(cut.reduction) == pytest.approx(17.07, rel=1e-12)


def test_one_surface_is_the_old_analysis_bit_for_bit(toy):
    sys = toy(80.0)
    old = quasi_static_authority(sys, 80.0)
    auth = surface_authority(sys, 80.0, {"aileron": (0.26, 3.5)}, design_gust_m_s=10.0)
    assert auth.surfaces == ("aileron",)
    assert auth.single("aileron") == old  # every field equal, bit for bit
    assert auth.twist_null_space.shape == (1, 0)
    assert auth.twist_neutral.reduction == 0.0
    # limits out of reach (a tiny gust): the no-rise cut is the old closed form
    free = surface_authority(sys, 80.0, {"aileron": (0.26, 3.5)}, design_gust_m_s=1e-12)
    assert free.no_twist_rise.reduction == pytest.approx(
        old.max_reduction_without_twist_rise, abs=1e-12
    )


def _two_surface_wing(speed_m_s: float) -> ct.StateSpace:
    """A bending-torsion oscillator (tests/design/conftest.py's toy wing) with two surfaces:
    inboard, the flap moves bending 3x as much as the aileron and twists the tip a quarter
    as much (per rad); zero-order hold at ``dt = 0.25 / V``."""
    V = float(speed_m_s)
    wh, wa = 5.0, 20.0
    K = np.array([[wh**2, -0.02 * V], [0.0, wa**2]])
    Dm = np.array([[2 * 0.05 * wh, 0.0], [0.004 * V, 2 * 0.03 * wa]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -Dm]])
    q = V**2 / 100
    B = np.array(
        [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.012 * q, 0.004 * q, 5e-4 * V],  # flap, aileron, gust
            [-0.0075 * q, -0.03 * q, 2e-4 * V],
        ]
    )
    C = np.array([[2000.0, 0, 0, 0], [0, 1.0, 0, 0], [0.5, 0.2, 0, 0]])
    sysd = ct.sample_system(ct.ss(A, B, C, np.zeros((3, 3))), 0.25 / V, method="zoh")
    return ct.ss(
        sysd.A,
        sysd.B,
        sysd.C,
        sysd.D,
        0.25 / V,
        inputs=["flap_deflection_rad", "aileron_deflection_rad", signals.GUST_VELOCITY],
        outputs=list(OUTPUTS),
    )


def _held(sys, flap, aileron, gust, n=40_000):
    """RBM, tip twist and CL after ``n`` steps of constant inputs (the slowest mode decays
    at 0.25 1/s: 40 000 steps of 3.1 ms leave e^-31 of the transient)."""
    T = np.arange(n) * sys.dt
    U = np.vstack([np.full(n, flap), np.full(n, aileron), np.full(n, gust)])
    return ct.forced_response(sys, T, U).outputs[:, -1]


def test_the_combination_held_in_a_steady_gust_cuts_the_moment_with_no_twist():
    sys = _two_surface_wing(80.0)
    limits = {"flap": (math.radians(10.0), 3.5), "aileron": (math.radians(10.0), 3.5)}
    auth = surface_authority(sys, 80.0, limits, design_gust_m_s=17.07)
    cut = auth.twist_neutral
    assert 0.05 < cut.reduction < 1.0  # limited: the test is not the trivial full cut
    m0, t0, c0 = _held(sys, 0.0, 0.0, 1.0)
    m1, t1, c1 = _held(sys, *cut.deflection_per_gust_rad_per_m_s, 1.0)
    assert m1 / m0 == pytest.approx(1.0 - cut.reduction, rel=1e-5)
    assert t1 / t0 == pytest.approx(1.0, rel=1e-5)
    assert c1 / c0 == pytest.approx(cut.lift_ratio, rel=1e-5)
    # each surface alone raises the twist for this cut (why two are needed)
    for name in auth.surfaces:
        assert auth.single(name).max_reduction_without_twist_rise < cut.reduction


def test_a_model_without_surfaces_or_limits_is_a_one_line_error():
    gains = _gains([6e4, 4e4], [-0.01, -0.05])
    with pytest.raises(CaseError, match=r"^quasi-static authority: surfaces \['s0', 's1'\]"):
        surface_authority(gains, 80.0, {"s0": (0.26, 3.5)}, design_gust_m_s=17.07)
    bare = StaticGains(gains.inputs, gains.outputs[:1], gains.gain[:1])
    with pytest.raises(CaseError, match="no signal 'tip_twist_rad'"):
        surface_authority(bare, 80.0, _limits(2), design_gust_m_s=17.07)


# ------------------------------------------------------- the two-surface preset (superposition)
FLAP_ONLY = "control_surfaces=[{name='flap', span_start_frac=0.25, span_end_frac=0.625}]"
POINT = {"speed_m_s": 60.0, "alpha_rad": math.radians(3.0)}


def test_two_surface_preset_answer_is_the_superposition_of_the_single_surface_wings(
    surface_overrides,
):
    from aeroservo.aero.gusts import design_gust_velocity_m_s
    from aeroservo.config import load_case
    from aeroservo.linear import linearize

    case = load_case("luton1991-two-surface", surface_overrides)
    two = linearize(case, **POINT)
    flap = linearize(load_case("luton1991-two-surface", [*surface_overrides, FLAP_ONLY]), **POINT)
    aileron = linearize(load_case("luton1991", surface_overrides), **POINT)
    gust = design_gust_velocity_m_s(107.0, case.flight.air_density_kg_m3)
    # the design workflow's path: the gains kept before the flap's column is dropped
    selected = keep_static_gains(two).for_surface("aileron")
    assert list(selected.system.input_labels) == ["aileron_deflection_rad", "gust_velocity_m_s"]
    (auth,) = case_authority(case, [selected], [60.0], design_gust_m_s=gust)
    assert selected.operating_point[STATIC_GAINS_KEY] == StaticGains.of(two.system).to_json()
    assert auth.surfaces == ("flap", "aileron")
    # independent: each surface's steady gains from its own single-surface wing
    g_flap, g_ail = StaticGains.of(flap.system), StaticGains.of(aileron.system)
    d_flap, d_ail = auth.twist_neutral.deflection_per_gust_rad_per_m_s
    gust_in = signals.GUST_VELOCITY

    def superposed(out):
        return (
            g_ail.value(out, gust_in)
            + g_flap.value(out, "flap_deflection_rad") * d_flap
            + g_ail.value(out, "aileron_deflection_rad") * d_ail
        )

    # the lattices agree to round-off amplified by the FD step (1e-12, tests/linear); the
    # steady solve of ~10^3 states adds its conditioning: 1e-8 allowed
    m0 = g_ail.value(signals.ROOT_BENDING_MOMENT, gust_in)
    t0 = g_ail.value(signals.TIP_TWIST, gust_in)
    assert superposed(signals.ROOT_BENDING_MOMENT) / m0 == pytest.approx(
        1.0 - auth.twist_neutral.reduction, abs=1e-8
    )
    scale = abs(g_ail.value(signals.TIP_TWIST, "aileron_deflection_rad") * d_ail)
    assert abs(superposed(signals.TIP_TWIST) - t0) <= 1e-8 * scale
    assert 0.0 < auth.twist_neutral.reduction <= 1.0
    # the one-surface wing: no twist-neutral combination, the old analysis unchanged
    (alone,) = case_authority(
        load_case("luton1991", surface_overrides), [aileron], [60.0], design_gust_m_s=gust
    )
    assert alone.single("aileron") == quasi_static_authority(aileron.system, 60.0)
    assert alone.twist_neutral.reduction == 0.0
