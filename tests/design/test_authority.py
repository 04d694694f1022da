"""Quasi-static authority against long simulations of the wing model held in a steady gust
with a steady aileron deflection (the steady state of the recursion, not the formula)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from aeroservo import signals
from aeroservo.design.authority import QuasiStaticAuthority, quasi_static_authority
from aeroservo.errors import CaseError


def _steady(sys, delta, gust, n=40_000):
    """RBM and tip twist after ``n`` steps of constant inputs (the toy's slowest mode,
    |z| ~ 0.9992 per step at 80 m/s, leaves e^-31 of the transient after 40 000 steps)."""
    T = np.arange(n) * sys.dt
    U = np.vstack([np.full(n, delta), np.full(n, gust)])
    y = ct.forced_response(sys, T, U).outputs
    out = list(sys.output_labels)
    return y[out.index(signals.ROOT_BENDING_MOMENT), -1], y[out.index(signals.TIP_TWIST), -1]


@pytest.mark.parametrize("reduction", [0.2, 0.5])
def test_cut_and_twist_ratio_equal_the_held_simulation(toy, reduction):
    sys = toy(80.0)
    auth = quasi_static_authority(sys, 80.0)
    m0, t0 = _steady(sys, 0.0, 1.0)
    delta = auth.aileron_per_gust(reduction)
    m1, t1 = _steady(sys, delta, 1.0)
    # the transient left after 40 000 steps is below 1e-5 of the steady values
    assert m1 / m0 == pytest.approx(1.0 - reduction, rel=1e-5)
    assert abs(t1 / t0) == pytest.approx(auth.twist_ratio(reduction), rel=1e-5)


def test_largest_cut_without_a_twist_rise():
    """Closed-form cases: twist ratio 1 at the largest cut when the aileron's twist opposes
    the gust's; no cut at all when it adds to it."""
    opposing = QuasiStaticAuthority(70.0, 7e4, 1e4, 0.2, 0.003)  # c = 1e4*0.2/7e4 = 0.0286
    r = opposing.max_reduction_without_twist_rise
    assert r == pytest.approx(2 * 0.003 / (1e4 * 0.2 / 7e4))
    assert opposing.twist_ratio(r) == pytest.approx(1.0, rel=1e-12)
    assert opposing.twist_ratio(0.5 * r) < 1.0
    adding = QuasiStaticAuthority(70.0, 7e4, 1e4, -0.14, 0.0026)
    assert adding.max_reduction_without_twist_rise == 0.0
    assert adding.twist_ratio(0.2) == pytest.approx((0.0026 + 0.14 * 0.2 * 1e4 / 7e4) / 0.0026)


def test_model_without_the_signals_is_a_one_line_error(toy):
    sys = toy(80.0)
    bare = ct.ss(sys.A, sys.B, sys.C[:2], sys.D[:2], sys.dt)
    with pytest.raises(CaseError, match="no output 'root_bending_moment_N_m'|no input"):
        quasi_static_authority(bare)
