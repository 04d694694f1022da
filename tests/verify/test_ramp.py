"""The speed ramp (aeroservo.coupled.speed_ramp, aeroservo.verify.ramp): a frozen ramp is the
fixed-speed march bit for bit; a stiff wing's lift follows the quasi-steady V^2 law through a
slow ramp; a banded law whose upper band is unstable is caught after the switch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aeroservo import signals
from aeroservo.aero.gusts import VonKarmanTurbulence
from aeroservo.config import with_overrides
from aeroservo.controllers import SpeedBands, StaticOutputFeedback
from aeroservo.coupled import AeroelasticSystem, Disturbance, MarchSettings, simulate
from aeroservo.coupled.speed_ramp import RampedLaw, RampGust, SpeedRamp
from aeroservo.errors import CaseError
from aeroservo.verify.laws import thesis_velocity_law
from aeroservo.verify.ramp import envelope_growth, fly_speed_ramp, ramp_breakpoints

V0 = 60.0


def _bands(case, lower, upper, edge_m_s):
    """Two thesis-convention velocity laws (g1, g2) split at ``edge_m_s``."""
    laws = [thesis_velocity_law(case, g1, g2, [v]) for (g1, g2), v in ((lower, V0), (upper, 90.0))]
    return SpeedBands(tuple(laws), (edge_m_s,))


def test_frozen_ramp_is_the_fixed_speed_march_bit_for_bit(coarse_case):
    """Rate 0: the ramp's march (its lattice per step, the law re-bound at V(t), the gust
    met at the distance flown) is the fixed-speed march, every channel bit for bit."""
    law = _bands(coarse_case, (-5.0, 50.0), (-1.0, 10.0), 80.0)
    gust = VonKarmanTurbulence(
        sigma_m_s=0.8, length_scale_m=762.0, speed_m_s=V0, seed=3, length_m=2000.0
    )
    ramp = SpeedRamp(V0, 90.0, 0.0)
    kick = Disturbance(tip_twist_rad=math.radians(0.3))
    runs = []
    for ramp_or_none, field in ((None, gust), (ramp, RampGust(gust, ramp))):
        system = AeroelasticSystem(coarse_case, speed_m_s=V0, alpha_rad=0.03, gust=field)
        settings = MarchSettings(  # an impulsive start: no static solve, no wake hold
            n_steps=30, start="rest", disturbance=kick, controller=law, speed_ramp=ramp_or_none
        )
        runs.append(simulate(system, settings).dataset)
    fixed, frozen = runs
    assert set(frozen.data_vars) - set(fixed.data_vars) == {"speed_m_s", "alpha_rad"}
    for name in fixed.data_vars:
        assert np.array_equal(fixed[name].values, frozen[name].values), name
    assert np.all(frozen["speed_m_s"].values == V0)
    assert np.abs(fixed[signals.AILERON_DEFLECTION].values).max() > 0  # the law flew


def test_ramp_speed_distance_and_band_switch_reset():
    """The ramp's speed, its distance (the integral of the speed, by the trapezoidal rule on
    a fine grid) and the band switch: the incoming band starts from its initial state."""
    ramp = SpeedRamp(60.0, 90.0, 12.0, start_s=0.5)
    assert ramp.end_s == pytest.approx(0.5 + 30.0 / 12.0)
    t = np.linspace(0.0, 4.0, 40001)
    v = np.array([ramp.speed_m_s(x) for x in t])
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    excess = np.array([ramp.excess_distance_m(x) for x in t])
    np.testing.assert_allclose(excess, integral - 60.0 * t, atol=1e-6)
    assert ramp.time_at_speed_s(75.0) == pytest.approx(0.5 + 15.0 / 12.0)
    with pytest.raises(CaseError, match="rate_m_s2"):
        SpeedRamp(60.0, 90.0, -1.0)
    # a dynamic law in each band: its state carries inside a band, resets across the edge
    from aeroservo.controllers import StateSpaceController

    dyn = StateSpaceController([[-1.0]], [[1.0]], [[1.0]], [[0.0]], ("twist_rate_rad_s",))
    law = RampedLaw(SpeedBands((dyn, dyn), (75.0,)), ramp, dt_s=0.01)
    sensed = {"twist_rate_rad_s": 1.0}
    t_edge = ramp.time_at_speed_s(75.0)
    x = law.initial_state()
    x = law.update(t_edge - 0.02, sensed, x)
    assert x[0] > 0  # inside the lower band: the state moves
    assert law.update(t_edge - 0.005, sensed, x)[0] == 0.0  # the next step is in the upper band


def test_envelope_growth_of_a_decaying_and_a_growing_oscillation():
    """The fitted envelope growth per window equals exp(sigma W T) for e^(sigma t) sin(w t)."""
    t = np.arange(0.0, 4.0, 0.002)
    for sigma in (-0.8, 0.4):
        x = np.exp(sigma * t) * np.sin(2.0 * np.pi * 5.0 * t)
        _, env, g = envelope_growth(t, x, 0.2, 5)
        # chunk peaks of a sampled sinusoid: within the sample's phase error (0.2 %)
        np.testing.assert_allclose(np.nanmedian(g), math.exp(sigma * 5 * 0.2), rtol=5e-3)


def test_breakpoints_of_a_scheduled_banded_law(coarse_case):
    low = StaticOutputFeedback(
        ("twist_rate_rad_s",),
        [[0.1]],
        schedule_speeds_m_s=[55.0, 65.0, 72.0, 80.0],
        schedule_gains=[[0.1], [0.2], [0.3], [0.4]],
    )
    high = StaticOutputFeedback(("twist_rate_rad_s",), [[0.5]])
    assert ramp_breakpoints(SpeedBands((low, high), (70.0,)), 60.0, 90.0) == ((70.0,), (65.0,))
    # the same scheduled law in both bands: each band's schedule speeds inside its band
    assert ramp_breakpoints(SpeedBands((low, low), (70.0,)), 60.0, 90.0) == (
        (70.0,),
        (65.0, 72.0, 80.0),
    )


@pytest.mark.slow
def test_stiff_wing_lift_follows_the_quasi_steady_v_squared(coarse_case):
    """Through a slow ramp (10 m/s^2, 60 -> 70 m/s) a very stiff wing's lift follows
    L(V) = L(V0) (V / V0)^2, the quasi-steady lift at fixed angle.

    Tolerance: the circulatory lift lags a changing speed; with Wagner's function (R. T.
    Jones' approximation) the lag of the lift to a ramp is int (1 - phi) ds = 0.165/0.0455 +
    0.335/0.3 = 4.74 semichords of travel, tau = 4.74 (c/2) / V, so the quasi-steady lift
    is missed by at most (dL/dt / L) tau = 4.74 a c / V^2 (1.3 % at 60 m/s): that bound
    (2-D, an upper bound for the finite wing), plus 0.3 % for the stiff wing's remaining
    wash-in (its static twist changes with q).
    """
    stiff = with_overrides(
        coarse_case,
        [
            "sections.bending_stiffness_N_m2=3.686e7",
            "sections.torsion_stiffness_N_m2=2.493e7",
            "structure.n_bending_modes=1",
            "structure.n_torsion_modes=1",
            "structure.damping_ratio=0.2",
            "flight.gravity=false",
        ],
    )
    rate, start = 10.0, 0.3
    ramp = SpeedRamp(V0, 70.0, rate, start_s=start)
    system = AeroelasticSystem(stiff, speed_m_s=V0, alpha_rad=math.radians(3.0))
    n = int(math.ceil((ramp.end_s + 0.2) / system.dt_s))
    ds = simulate(system, MarchSettings(n_steps=n, speed_ramp=ramp)).dataset
    t, lift, v = ds["time"].values, ds[signals.LIFT].values, ds["speed_m_s"].values
    hold = (t > start - 0.05) & (t <= start)
    l0 = float(np.mean(lift[hold]))
    moving = t > start + 0.05
    quasi_steady = l0 * (v[moving] / V0) ** 2
    bound = 4.74 * rate * 1.0 / v[moving] ** 2 + 3e-3
    assert np.all(np.abs(lift[moving] / quasi_steady - 1.0) <= bound)
    assert lift[-1] / l0 == pytest.approx((70.0 / V0) ** 2, rel=4e-3)  # it did rise 36 %


@pytest.mark.slow
def test_banded_law_with_an_unstable_upper_band_is_caught_after_the_switch(coarse_case):
    """Built to fail: open loop below 68 m/s (below the open-loop flutter speed, 75.8 m/s on
    this lattice: decaying), the thesis law with its signs reversed above (destabilising).
    The ramp fails, and only at or after the switch."""
    law = _bands(coarse_case, (0.0, 0.0), (5.0, -50.0), 68.0)
    result = fly_speed_ramp(
        coarse_case,
        law,
        V0,
        76.0,
        alpha_rad=0.03,
        rate_m_s2=16.0,
        flutter_frequency_rad_s=19.3,
        hold_periods=3,
        window_periods=4,
    )
    assert not result.passed
    t_switch = result.ramp.time_at_speed_s(68.0)
    before = [s for s in result.segments if s["t_end_s"] <= t_switch + 1e-9]
    assert before and not any(s["grows"] or s["deflection_limit_hit"] for s in before)
    assert all("68" in f or "76" in f or "march stopped" in f for f in result.failures)
    grew = [s for s in (*result.segments, *result.switches) if s["grows"]]
    assert grew or not result.completed
    assert all(s["t_start_s"] >= t_switch - 1e-9 for s in grew)


@pytest.mark.parametrize("text", ["90:60", "60:90:0"])
def test_bad_speed_ramp_option_exits_2_before_any_march(tmp_path, capsys, text):
    from aeroservo.cli import main

    path = tmp_path / "law.json"
    path.write_text("{}")
    args = ["verify", "luton1991", "--controller", str(path), "--out", str(tmp_path)]
    status = main([*args, "--speed-ramp", text])
    err = capsys.readouterr().err
    assert status == 2 and f"--speed-ramp = {text!r}" in err and "Traceback" not in err


@pytest.mark.slow
def test_killed_ramp_resumes_to_the_identical_result(coarse_case, tmp_path):
    """A checkpointed ramp resumed after a kill: each carried step's lattice is rebuilt at
    its own time's speed, so the resumed run is the uninterrupted one bit for bit."""
    from aeroservo.controllers import StateSpaceController

    dyn = StateSpaceController([[-5.0]], [[1.0]], [[-0.15]], [[0.03]], (signals.TWIST_RATE,))
    law = SpeedBands((dyn, dyn), (62.0,))
    ramp = SpeedRamp(V0, 70.0, 40.0, start_s=0.02)

    def run(path, **kwargs):
        system = AeroelasticSystem(coarse_case, speed_m_s=V0, alpha_rad=0.03)
        settings = MarchSettings(
            n_steps=40,
            start="rest",
            disturbance=Disturbance(tip_twist_rad=math.radians(0.3)),
            controller=law,
            speed_ramp=ramp,
            checkpoint_every=10,
            checkpoint_path=str(path),
        )
        return simulate(system, settings, **kwargs)

    whole = run(tmp_path / "whole.ckpt")

    def kill(step, n_steps):
        if step == 27:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "killed.ckpt", progress=kill)
    resumed = run(tmp_path / "killed.ckpt", resume=True)
    assert resumed.completed and resumed.steps == whole.steps == 40
    assert whole.dataset["speed_m_s"].values[-1] > 62.0  # the switch was crossed
    for name in whole.dataset.data_vars:
        np.testing.assert_array_equal(resumed.dataset[name].values, whole.dataset[name].values)


def test_lattice_at_another_speed_and_back_solves_as_the_original(coarse_case):
    """``UVLM.at_flight``: the copy at 70 m/s and back at 60 m/s is the original model (the
    same solve bit for bit); at 70 m/s the steady lift scales as V^2 (a rigid, flat wing at
    fixed angle: the same circulation per unit speed)."""
    system = AeroelasticSystem(coarse_case, speed_m_s=V0, alpha_rad=0.05)
    uvlm = system.uvlm
    assert uvlm.at_flight(V0) is uvlm
    back = uvlm.at_flight(70.0).at_flight(V0)
    assert back is not uvlm and back.max_wake_rows == uvlm.max_wake_rows
    state, kin = uvlm.initial_state(), uvlm.rigid_kinematics()
    a, b = uvlm.solve(state, kin, 0.0), back.solve(state, kin, 0.0)
    assert np.array_equal(a.bound_circulation, b.bound_circulation)
    assert np.array_equal(a.loads.lift_N_per_m, b.loads.lift_N_per_m)
    lift = [system.total_lift_N(uvlm.at_flight(v).solve_steady()) for v in (V0, 70.0)]
    assert lift[1] / lift[0] == pytest.approx((70.0 / V0) ** 2, rel=1e-12)
