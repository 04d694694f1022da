"""The envelope certificate on the coarse thesis wing, through ``aeroservo verify
--envelope`` (issue 20 item 7 a): a banded law stable at both design speeds but flying the
open loop in its middle band is found unstable mid-band, the instability checked by dense
eigenvalues of the independently closed loop."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aeroservo.cli import main
from aeroservo.config import case_to_toml
from aeroservo.controllers import SpeedBands, StaticOutputFeedback, close_loop, save_controller
from aeroservo.linear import linearize

SENSORS = ["bending_velocity_m_s", "twist_rate_rad_s"]
#: the demo velocity law's gains near 100 m/s (it stabilises the coarse wing there)
ON = StaticOutputFeedback(SENSORS, [[0.0066, 0.082]])
OFF = StaticOutputFeedback(SENSORS, [[0.0, 0.0]])


def _radius(case, law, v):
    """Spectral radius of the closed loop at ``v``: the case linearised at its trim, the
    band's law closed by ``close_loop`` and ``numpy.linalg.eigvals`` (no certificate)."""
    model = linearize(case, speed_m_s=v, trim_lift_N=case.flight.trim_lift_N, alpha_rad=0.03)
    loop = close_loop(model.system, law, speed_m_s=v)
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A)))))


@pytest.mark.slow  # about 20 coarse linearisations and certificates
def test_banded_law_unstable_between_stable_design_speeds(
    tmp_path, capsys, coarse_case, coarse_overrides
):
    law = SpeedBands((ON, OFF, ON), (75.0, 95.0))
    path = save_controller(tmp_path / "bands.json", law, case=case_to_toml(coarse_case))
    sets = [a for o in coarse_overrides for a in ("--set", o)]
    args = ["verify", "luton1991", *sets, "--controller", str(path), "--envelope", "65:105"]
    status = main([*args, "--envelope-only", "--out", str(tmp_path / "env"), "--json"])
    captured = capsys.readouterr()
    assert status == 1, captured.err[-2000:]  # a requirement not met: exit 1, files written
    out = json.loads(captured.out)
    env = out["envelope"]
    assert out["passed"] is False
    assert out["failures"][0].startswith("stability (absolute flutter speed")
    v_f = env["absolute_flutter_speed_m_s"]
    assert 75.0 < v_f < 95.0  # inside the open-loop band, between the design speeds
    assert set(env["unstable_speeds_m_s"]) and max(env["unstable_speeds_m_s"]) < 95.0
    assert env["robust_flutter_speed_m_s"] <= v_f
    assert set(out) >= {"passed", "envelope", "margins", "failures"}
    assert set(out["margins"]) >= {
        "gain_margin_db",
        "phase_margin_deg",
        "disk_margin_db",
        "delay_margin_ms",
        "sensitivity_peak_db",
    }
    assert (tmp_path / "env" / "report.html").is_file()
    # independently: the design speeds are stable and the bisected flutter speed brackets
    # the first closed-loop eigenvalue outside the unit circle (bisection tolerance 0.2 m/s)
    assert _radius(coarse_case, ON, 70.0) < 1.0 and _radius(coarse_case, ON, 100.0) < 1.0
    assert _radius(coarse_case, OFF, v_f - 0.3) < 1.0 < _radius(coarse_case, OFF, v_f + 0.3)
    # bad input: one line, exit 2
    status = main([*args[:-1], "100:60", "--envelope-only", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert status == 2 and "--envelope = '100:60'" in err
