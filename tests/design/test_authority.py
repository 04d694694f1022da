"""Quasi-static authority against long simulations of the wing model held in a steady gust
with a steady aileron deflection (the steady state of the recursion, not the formula)."""

from __future__ import annotations

import math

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


# --------------------------------------------------------------------------- modal authority
def _exact_shift(plant, gains, pole_s, eps):
    """``(s(eps K) - s(0)) / eps`` of the pole nearest ``pole_s`` from the exact eigenvalues
    of the closed loop ``u = eps K y`` (the synthesis's loop formula)."""
    from aeroservo.design.closed_loop import closed_loop_matrices

    def pole(scale):
        K = scale * np.asarray(gains, dtype=float)[None, :]
        ctrl = (np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((1, 0)), K)
        z = np.linalg.eigvals(closed_loop_matrices(plant.matrices(), *ctrl)[0])
        s = np.log(z[np.abs(z) > 0].astype(complex)) / plant.dt_s
        return s[np.argmin(np.abs(s - pole_s))]

    return (pole(eps) - pole(0.0)) / eps


@pytest.mark.parametrize("speed_m_s", [60.0, 100.0])
def test_modal_authority_is_the_exact_first_order_pole_shift(toy, speed_m_s):
    from aeroservo.design.authority import modal_authority
    from aeroservo.design.plant import design_plant

    plant = design_plant(
        toy(speed_m_s),
        [signals.BENDING_VELOCITY, signals.TWIST_RATE],
        {signals.TIP_TWIST: 0.0175},
        max_deflection_rad=0.26,
        max_rate_rad_s=3.5,
        speed_m_s=speed_m_s,
    )
    auth = modal_authority(plant, complex(0.0, 20.0))  # the toy's torsion mode
    assert abs(auth.pole_s.imag) == pytest.approx(20.0, rel=0.05)
    for j in range(2):
        gains = np.eye(2)[j]
        # central in eps: the second-order term is O(eps); eps = 1e-5 of a unit gain
        exact = 0.5 * (
            _exact_shift(plant, gains, auth.pole_s, 1e-5)
            + _exact_shift(plant, gains, auth.pole_s, -1e-5)
        )
        assert auth.sensitivity_1_s[j] == pytest.approx(exact, rel=1e-4, abs=1e-8)
    # the box's first-order reach is the sum of |Re| of the two directions, each at its bound
    reach = 0.2 * abs(auth.sensitivity_1_s[0].real) + 0.5 * abs(auth.sensitivity_1_s[1].real)
    assert auth.max_left_shift_1_s([0.2, 0.5]) == pytest.approx(reach, rel=1e-12)


def test_torsion_rate_feedback_authority_equals_the_closed_form():
    """``theta'' + 1.2 theta' + 400 theta = -3 delta``, ``delta = K theta'``: ``Re s =
    -(1.2 + 3K)/2``, ``ds/dK = -1.5`` (leftwards for K > 0). The design plant adds the
    actuator lag and a 5 ms step: at 20 rad/s they turn the shift by a few degrees and leave
    its size within 5 %."""
    from aeroservo.design.authority import modal_authority
    from aeroservo.design.plant import torsion_mode_plant

    auth = modal_authority(torsion_mode_plant(), complex(-0.6, 20.0))
    assert abs(auth.sensitivity_1_s[0]) == pytest.approx(1.5, rel=0.05)
    assert abs(auth.phase_deg[0] - 180.0) < 15.0
    assert auth.needed_left_shift_1_s(0.03) == pytest.approx(
        auth.pole_s.real + 0.03 * abs(auth.pole_s.imag) / math.sqrt(1 - 0.03**2), rel=1e-12
    )


def test_explain_and_verdict_name_each_failed_requirement():
    from types import SimpleNamespace

    from aeroservo.design.authority import design_verdict, explain_shortfalls, modal_authority
    from aeroservo.design.plant import torsion_mode_plant

    cert = SimpleNamespace(
        speed_m_s=80.0,
        min_damping_ratio=0.01,
        flutter_branch_damping_ratio=0.01,
        flutter_branch_frequency_rad_s=20.0,
        aeroelastic_s=np.array([-0.2 + 20j, -0.2 - 20j]),
    )
    rows = [
        {"name": "min_damping_ratio", "required": 0.05, "measured": 0.01, "passed": False},
        {"name": "gain_margin_db", "required": 6.0, "measured": 9.0, "passed": True},
        {
            "name": "synthesis_converged (IPOPT x)",
            "required": 1.0,
            "measured": 0.0,
            "passed": False,
            "reason": "synthesis: IPOPT x",
        },
    ]
    lines = explain_shortfalls(rows, [cert], [torsion_mode_plant()], [0.2])
    assert [line.split(":")[0] for line in lines] == [
        "min_damping_ratio",
        "synthesis_converged (IPOPT x)",
    ]
    # measured from the open-loop mode the aileron acts on (-0.6 + 20j, zeta 0.03): zeta 0.05
    # at 20 rad/s is Re s = -0.05 x 20 / sqrt(1 - 0.05^2) = -1.0013, so 0.4013 1/s to go
    need = modal_authority(torsion_mode_plant(), -0.2 + 20j).needed_left_shift_1_s(0.05)
    assert need == pytest.approx(0.4013, rel=0.01)
    assert f"needs {need:.3g} 1/s leftwards" in lines[0]
    verdict = design_verdict(rows, lines)
    assert verdict.splitlines()[0] == "FAIL (min_damping_ratio, synthesis_converged (IPOPT x))"
    assert design_verdict(rows[1:2]) == "PASS"


def test_a_synthesis_without_feasible_start_is_explained_at_its_slowest_pole():
    from types import SimpleNamespace

    from aeroservo.design.authority import explain_shortfalls, modal_authority
    from aeroservo.design.plant import torsion_mode_plant

    plant = torsion_mode_plant()
    z = np.linalg.eigvals(plant.matrices()[0])
    cert = SimpleNamespace(speed_m_s=80.0, dt_s=plant.dt_s, eigenvalues_z=z)
    row = {
        "name": "synthesis_converged (IPOPT no feasible start)",
        "required": 1.0,
        "measured": 0.0,
        "passed": False,
        "reason": "synthesis: no parameters ...",
        "worst_speed_m_s": 80.0,
    }
    (line,) = explain_shortfalls([row], [cert], [plant])
    # the slowest pole of the (here open) loop is the torsion mode, -0.6 +- 20j
    s = np.log(z[np.abs(z) > 0].astype(complex)) / plant.dt_s
    slowest = s[np.argmax(s.real)]
    assert slowest.real == pytest.approx(-0.6, rel=0.05)
    assert line.endswith(modal_authority(plant, slowest).describe())
