"""The envelope certificate on hand-built plants whose margins and instability are known in
closed form (issue 20 item 7 a, b and a passing law).

The plant is a constant-peak-gain digital resonator (Steiglitz, "A note on constant-gain
digital resonators", Computer Music Journal 18(4), 1994):

    H(z) = (1 - r^2)/2 (1 - z^-2) / (1 - 2 r cos(theta) z^-1 + r^2 z^-2),

whose response is real, equal to 1, at the one frequency ``cos w0 = 2 r cos(theta) /
(1 + r^2)`` and smaller in modulus everywhere else (|H| <= 1; H = 0 at z = +-1): on the
unit circle ``H = 2c j sin w / ((1 + r^2) cos w - 2 r cos theta + j (1 - r^2) sin w)`` with
``c = (1 - r^2)/2``. The sensor
reads ``y = a(V) H delta``; the law ``u = K y`` (positive feedback) makes the loop at the
actuator ``L = -K a H``, which crosses the negative real axis only at w0, at ``-K a``. So the
gain margin is exactly ``-20 log10(K a)`` dB, the ``|S|`` peak ``-20 log10(1 - K a)`` dB, no
unit-gain crossing (phase and delay margins infinite), and the loop is unstable exactly
where ``K a > 1`` (the Nyquist plot of ``K a H`` encircles +1 iff it reaches past it).
With r = 0.9999 the resonance is 0.02 rad/s wide, far narrower than the certificate's base
frequency grid (about 1 rad/s apart at w0 = 50 rad/s): the margin lies between grid points.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from aeroservo import signals
from aeroservo.controllers import SpeedBands, StaticOutputFeedback
from aeroservo.design.certificate import frequency_grid
from aeroservo.report import write_report
from aeroservo.verify.envelope import EnvelopeRequirements, certify_envelope
from aeroservo.verify.report import envelope_report

DT = 0.005
R = 0.9999
W0 = 50.0  # rad/s
THETA = math.acos((1 + R**2) * math.cos(W0 * DT) / (2 * R))
SENSOR = signals.TWIST_RATE
# the resonator is a lightly damped mode by construction: the test is of the margins
REQ = EnvelopeRequirements(min_damping_ratio=0.0)


def resonator(gain: float) -> ct.StateSpace:
    """``gain x H(z)`` from the aileron to the sensor (and to the tip twist, unused), with a
    gust input that moves nothing: the named signals of a wing model."""
    c = 0.5 * gain * (1 - R**2)
    a1, a2 = -2 * R * math.cos(THETA), R**2
    # H = c (z^2 - 1) / (z^2 + a1 z + a2) = c + c (-a1 z - 1 - a2) / (z^2 + a1 z + a2)
    A = np.array([[-a1, -a2], [1.0, 0.0]])
    B = np.array([[1.0, 0.0], [0.0, 0.0]])
    Crow = c * np.array([-a1, -1.0 - a2])
    C = np.vstack([Crow, Crow])
    D = np.array([[c, 0.0], [c, 0.0]])
    return ct.ss(
        A,
        B,
        C,
        D,
        DT,
        inputs=[signals.AILERON_DEFLECTION, signals.GUST_VELOCITY],
        outputs=[SENSOR, signals.TIP_TWIST],
    )


def _h(w):
    z = np.exp(1j * np.asarray(w) * DT)
    return 0.5 * (1 - R**2) * (1 - z**-2) / (1 - 2 * R * math.cos(THETA) / z + R**2 / z**2)


def test_resonator_is_what_the_closed_forms_assume():
    """H(w0) = 1, |H| <= 1, and the base grid alone never comes near the peak."""
    assert abs(_h(W0) - 1.0) < 1e-9
    w = np.linspace(1e-3, math.pi / DT, 200001)
    assert np.max(np.abs(_h(w))) <= 1 + 1e-9
    assert np.max(np.abs(_h(frequency_grid(DT, 500)))) < 0.1


def _certify(law, a, v_min, v_max, design):
    """The envelope of ``law`` on the resonator family ``a(V)``, bisected to 0.05 m/s."""
    return certify_envelope(
        None,
        law,
        v_min,
        v_max,
        model_at=lambda v: resonator(a(v)),
        requirements=REQ,
        design_speeds_m_s=design,
        speed_tol_m_s=0.05,
    )


def _ramp(v):  # a(V): the loop gain grows linearly with speed
    return 0.3 + 0.004 * (v - 60.0)


def test_narrow_gain_margin_violation_found_at_its_closed_form_speed(tmp_path):
    """(b): the gain margin falls below 6 dB at a = 10^(-6/20), V = 60 + (a - 0.3)/0.004;
    the |S| peak passes 6 dB at 1 - a = 10^(-6/20) (both closed forms)."""
    law = StaticOutputFeedback([SENSOR], [[1.0]])
    env = _certify(law, _ramp, 60.0, 130.0, (70.0, 100.0))
    a_gm = 10 ** (-6 / 20)
    v_gm = 60.0 + (a_gm - 0.3) / 0.004
    assert env.absolute_flutter_speed_m_s is None
    assert env.robust_flutter_speed_m_s == pytest.approx(v_gm, abs=0.05)
    for p in env.points:  # each point's margin to 1e-6 dB of -20 log10 a(V)
        assert p.certificate.gain_margin_db == pytest.approx(
            -20 * math.log10(_ramp(p.speed_m_s)), abs=1e-6
        )
    worst = env.worst()
    assert worst["gain_margin_db"] == (
        pytest.approx(-20 * math.log10(_ramp(130.0)), abs=1e-6),
        130.0,
    )
    assert worst["sensitivity_peak_db"][0] == pytest.approx(
        -20 * math.log10(1 - _ramp(130.0)), abs=1e-6
    )
    assert not env.passed
    assert set(env.failures) == {
        "gain_margin_db",
        f"sensor_gain_margin_db ({SENSOR})",
        "sensitivity_peak_db",
    }
    spacing = np.diff(env.speeds_m_s) / env.speeds_m_s[1:]
    assert spacing.max() <= 0.05 + 1e-12
    assert {70.0, 100.0} <= set(env.speeds_m_s.tolist())
    # the loop kept for the report is the worst gain margin's: on its refined grid (phase
    # steps under 45 deg) the resonance reaches at least cos(22.5 deg) of -a(130) = -0.58
    assert env.loop["speed_m_s"] == 130.0
    low = float(np.min(env.loop["L"].real))
    assert -_ramp(130.0) - 1e-9 <= low <= -math.cos(math.radians(22.5)) * _ramp(130.0)
    # the report: the envelope curve and the loop figures embedded, the rows failing
    report = envelope_report(env, case_name="resonator")
    files = write_report(report, tmp_path)
    html = files.html.read_text()
    # the envelope curve, the loop and the margins over the envelope's stable points
    assert report.verdict == "FAIL" and html.count("data:image/png;base64") == 3
    assert 'alt="minimum damping versus speed"' in html and "Nichols" in html
    rows = {r.name: r.passed for r in report.requirements}
    assert rows["envelope: gain_margin_db (at the actuator)"] is False
    assert rows["envelope: closed loop stable (absolute flutter speed)"] is True


def _bump(v):  # a(V): a resonance of the loop gain between the design speeds
    return 0.3 + 0.35 * math.exp(-(((v - 120.0) / 8.0) ** 2))


def test_stable_at_design_speeds_unstable_between_them():
    """(a): K = 2 in the upper band makes K a(V) > 1 exactly for |V - 120| < 8 sqrt(ln 1.75)
    (closed form), between the design speeds 100 and 140 m/s, where K a = 0.60."""
    low = StaticOutputFeedback([SENSOR], [[1.0]])
    high = StaticOutputFeedback([SENSOR], [[2.0]])
    law = SpeedBands((low, high), (95.0,))
    env = _certify(law, _bump, 80.0, 150.0, (100.0, 140.0))
    v_flutter = 120.0 - 8.0 * math.sqrt(math.log(0.35 / 0.2))
    design = {p.speed_m_s: p.certificate for p in env.points if p.role == "design"}
    assert set(design) == {100.0, 140.0} and all(c.stable for c in design.values())
    assert env.absolute_flutter_speed_m_s == pytest.approx(v_flutter, abs=0.05)
    unstable = env.unstable_speeds_m_s
    assert unstable.size and np.all(np.abs(unstable - 120.0) < 120.0 - v_flutter)
    assert env.failures[0].startswith("stability (absolute flutter speed 114.0 m/s")
    # both sides of the band edge are on the grid, each flying its own band
    edge = [p for p in env.points if p.role == "band_edge"]
    assert sorted(p.band for p in edge) == [0, 1]


def test_known_good_law_passes():
    """A schedule 1.5 .. 0.75 between 80 and 150 m/s on a(V) = 0.45 / K(V): K a = 0.45 at
    every speed only if the law is flown linearly interpolated in speed (as the march
    flies it): gain margin 6.94 dB, |S| peak 5.19 dB, stable."""
    law = StaticOutputFeedback(
        [SENSOR], [[1.0]], schedule_speeds_m_s=[80.0, 150.0], schedule_gains=[[1.5], [0.75]]
    )

    def a(v):
        return 0.45 / np.interp(v, [80.0, 150.0], [1.5, 0.75])

    env = certify_envelope(
        None, law, 80.0, 150.0, model_at=lambda v: resonator(a(v)), requirements=REQ
    )
    assert env.passed, env.failures
    got = np.array([p.certificate.gain_margin_db for p in env.points])
    np.testing.assert_allclose(got, -20 * math.log10(0.45), atol=1e-6)
    assert env.worst()["sensitivity_peak_db"][0] == pytest.approx(-20 * math.log10(0.55), abs=1e-6)
