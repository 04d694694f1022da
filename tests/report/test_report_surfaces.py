"""The report's summary of a law on several surfaces (issue 22 item 2): one gain row per
commanded surface, the compensator's zeros per (sensor, output) channel.

References: the law's own matrices (the summary must carry them unchanged, each entry under
its output and sensor), and the transfer function of a compensator written by hand, whose
zeros are known in closed form.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from aeroservo.controllers import StateSpaceController
from aeroservo.report import Report, render_html
from aeroservo.verify.report import controller_summary

SENSORS = ("bending_velocity_m_s", "twist_rate_rad_s")
OUTPUTS = ("flap_command_rad", "aileron_command_rad")


def test_a_static_gain_matrix_on_two_surfaces_is_summarised_and_rendered():
    K = np.array([[1.6e-4, 0.0100], [-6.5e-4, 0.0526]])
    law = StateSpaceController(
        A=np.zeros((0, 0)),
        B=np.zeros((0, 2)),
        C=np.zeros((2, 0)),
        D=K,
        sensors=SENSORS,
        dt_s=0.0,
        outputs=OUTPUTS,
    )
    summary = controller_summary(law)
    assert summary.kind == "static" and summary.outputs == OUTPUTS
    np.testing.assert_array_equal(summary.gains, K)
    assert summary.gain_unit("flap_command_rad", "twist_rate_rad_s") == "rad/(rad/s)"
    page = render_html(Report(title="two surfaces", controller=summary))
    # every (output, sensor) pair has its row, the gain printed beside it
    for i, out in enumerate(OUTPUTS):
        for j, sensor in enumerate(SENSORS):
            row = f'<td class="code">{out}</td><td class="code">{sensor}</td>'
            assert row in page, (out, sensor)
            shown = re.search(r'<td class="n">([^<]+)</td>', page.split(row, 1)[1]).group(1)
            assert float(shown.replace("\u2212", "-")) == pytest.approx(K[i, j], rel=1e-5)


def test_a_two_output_compensator_has_its_zeros_per_channel():
    # x' = -2 x + y1 + y2; u_flap = x + y1, u_aileron = 3 x: the channel y1 -> flap is
    # (s + 3) / (s + 2) (zero at -3), y2 -> flap is 1 / (s + 2) (no zero), y_j -> aileron
    # 3 / (s + 2) (no zeros); one pole at -2
    law = StateSpaceController(
        A=np.array([[-2.0]]),
        B=np.array([[1.0, 1.0]]),
        C=np.array([[1.0], [3.0]]),
        D=np.array([[1.0, 0.0], [0.0, 0.0]]),
        sensors=SENSORS,
        dt_s=0.0,
        outputs=OUTPUTS,
    )
    summary = controller_summary(law)
    assert summary.kind == "statespace" and summary.outputs == OUTPUTS
    assert [p["real"] for p in summary.poles] == pytest.approx([-2.0], abs=1e-12)
    assert [(z["sensor"], z["real"]) for z in summary.zeros] == [
        ("bending_velocity_m_s -> flap_command_rad", pytest.approx(-3.0, abs=1e-9))
    ]
    page = render_html(Report(title="two surfaces", controller=summary))
    assert "bending_velocity_m_s -&gt; flap_command_rad" in page
    assert "2 outputs" in page


def test_a_verification_run_with_each_surfaces_histories_is_reported():
    import dataclasses
    import math

    from aeroservo.verify.report import verification_report
    from aeroservo.verify.results import VerificationResult, failed_run

    t = np.linspace(0.0, 1.0, 11)
    histories = {
        "tip_twist_rad": 0.01 * np.cos(t),
        "flap_deflection_rad": 0.002 * np.sin(t),
        "aileron_deflection_rad": -0.003 * np.sin(t),
        "flap_rate_rad_s": 0.002 * np.cos(t),
    }
    run = dataclasses.replace(
        failed_run("kick_110mps_closed", 110.0, "not flown"),
        time_s=t,
        nonlinear=histories,
        linear=histories,
    )
    result = VerificationResult(
        "luton1991-two-surface",
        {},
        {},
        np.array([110.0]),
        (run,),
        (),
        {},
        0.0,
        aileron_limits=(math.radians(15.0), math.radians(200.0)),
    )
    (flown,) = verification_report(result).runs
    # the flap's signals carry their units (the vocabulary names the aileron's only)
    assert flown.units == {"flap_deflection_rad": "rad", "flap_rate_rad_s": "rad/s"}
    np.testing.assert_array_equal(
        flown.linear["flap_deflection_rad"], histories["flap_deflection_rad"]
    )
