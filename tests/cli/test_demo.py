"""``aeroservo demo``: the whole chain runs end to end and writes what it says it writes."""

from __future__ import annotations

import json
import math

import pytest

from aeroservo.cli import main


@pytest.mark.slow
def test_demo_writes_designs_reports_recording_and_summary(tmp_path, capsys):
    out = tmp_path / "demo"
    # 0.4 s per march (~100-160 steps) keeps the test short; the fitted damping of so short a
    # record is not checked here (tests/verify checks the march against the linear loop).
    status = main(["demo", "--out", str(out), "--duration-s", "0.4", "--json"])
    assert status == 0
    summary = json.loads(capsys.readouterr().out)
    assert json.loads((out / "summary.json").read_text()) == summary
    for name in (
        "velocity/runs.rrd",
        "lqg/runs.rrd",
        "velocity/controller.json",
        "velocity/report.html",
        "velocity/report.json",
        "lqg/controller.json",
        "lqg/report.html",
        "lqg/report.json",
    ):
        assert (out / name).stat().st_size > 0, name
    # Independent checks of two stages: the strip-theory p-k flutter of the thesis wing
    # (docs/pk.md: 75.8 m/s, 19.3 rad/s) and the closed-form first bending frequency.
    assert summary["pk"]["flutter_speed_m_s"] == pytest.approx(75.8, abs=0.1)
    assert summary["modes_rad_s"][0] == pytest.approx(6.7504, rel=1e-4)
    # the designs were made at the open-loop flutter point of step 3
    v_f = summary["uvlm_linear"]["flutter_speed_m_s"]
    for name in ("velocity", "lqg"):
        design = summary[name]["design"]
        assert design["open_loop_flutter_speed_m_s"] == pytest.approx(v_f)
        # the demo's 4 design speeds; the LQG adds its design points (0.8 and 1.28 V_f)
        # unless a design speed lies within 2 % of them
        assert 4 <= len(design["design_speeds_m_s"]) <= 6
        # the actuator limits are active in the march: no run exceeds the case's 15 deg
        for run in summary[name]["verification"]["runs"]:
            assert run["completed"], run["name"]
            assert run["max_aileron_deg"] <= 15.0 + 1e-9
    # the two-gain law's gains stay inside the spec's bounds |g1| <= 0.2, |g2| <= 0.5
    g1, g2 = summary["velocity"]["design"]["gains"][0]
    assert abs(g1) <= 0.2 and abs(g2) <= 0.5
    speeds = [run["speed_m_s"] for run in summary["velocity"]["verification"]["runs"]]
    assert sorted(set(speeds)) == [100.0, 125.0, 150.0]
    # the LQG's gust pair: open and closed loop in the same seeded field at 0.8 V_f
    (gust,) = summary["lqg"]["gusts"]
    assert gust["speed_m_s"] == pytest.approx(round(0.8 * v_f, 1))
    march = gust["nonlinear"]
    assert march["rms_open"]["root_bending_moment_N_m"] > 0
    assert math.isfinite(march["rms_closed"]["root_bending_moment_N_m"])
    # the LQG flies two bands: gust alleviation below V_f, flutter suppression above
    assert [b["up_to_m_s"] is None for b in summary["lqg"]["design"]["bands"]] == [False, True]
