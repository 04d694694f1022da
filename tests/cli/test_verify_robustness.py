"""``aeroservo verify --samples N`` (Monte Carlo clearance) and ``--gust-ladder-speed V``
(the CS 25.341(a) amplitude ladder) end to end on the coarse thesis wing: the JSON keys of
issue 20's interface, the report's requirement rows, the figures, the exit status, and the
design gust against CS 25.341(a) at the case's density (computed here from the ISA table)."""

from __future__ import annotations

import json
import math

import pytest

from aeroservo.cli import main
from aeroservo.config import case_to_toml
from aeroservo.controllers import StaticOutputFeedback, save_controller

SENSORS = ["bending_velocity_m_s", "twist_rate_rad_s"]


def _design_gust_9m(rho: float) -> float:
    """CS 25.341(a)(5) at H = 9 m, the altitude interpolated (log-linear) in the ISA table:
    1500 m 1.0581 kg/m^3, 1600 m 1.0476 kg/m^3 (geometric; 0.35 m less geopotential)."""
    h = 1500.0 + 100.0 * math.log(1.0581 / rho) / math.log(1.0581 / 1.0476) - 0.35
    u_ref_eas = 17.07 - (17.07 - 13.41) * h / 4572.0
    return u_ref_eas * math.sqrt(1.225 / rho) * (9.0 / 107.0) ** (1.0 / 6.0)


@pytest.mark.slow  # 2 samples x 1 speed of certificates and 6 short coarse marches
def test_verify_with_monte_carlo_and_gust_ladder(tmp_path, capsys, coarse_case, coarse_overrides):
    law = StaticOutputFeedback(SENSORS, [[0.0066, 0.082]])
    path = save_controller(tmp_path / "law.json", law, case=case_to_toml(coarse_case))
    sets = [a for o in coarse_overrides for a in ("--set", o)]
    out = tmp_path / "v"
    args = ["verify", "luton1991", *sets, "--controller", str(path), "--speeds", "90"]
    args += ["--no-open-loop", "--locus-scales", "none", "--duration-s", "0.5"]
    args += ["--samples", "2", "--gust-ladder-speed", "90", "--gust-ladder-gradients-m", "9"]
    args += ["--gust-ladder-fractions", "0.01,1", "--no-screenshot", "--out", str(out)]
    status = main([*args, "--json"])
    captured = capsys.readouterr()
    assert status in (0, 1), captured.err[-2000:]
    js = json.loads(captured.out)
    assert status == (0 if js["passed"] else 1)
    mc = js["monte_carlo"]
    assert mc["samples"] == 2 and 0.0 <= mc["cleared_fraction"] <= 1.0
    low, high = mc["confidence_interval"]
    assert low <= mc["cleared_fraction"] <= high
    assert ("monte_carlo_cleared_fraction" in js["failures"]) == (mc["cleared_fraction"] < 1.0)
    ladder = js["gust_ladder"]
    assert [r["fraction"] for r in ladder["rows"]] == [0.01, 1.0]
    # ISA-table altitude: 4-5 digit densities hold it to ~5 m, U_ref to 0.03 %
    rho = coarse_case.flight.air_density_kg_m3
    assert ladder["rows"][1]["gust_velocity_m_s"] == pytest.approx(_design_gust_9m(rho), rel=1e-3)
    assert (out / "monte_carlo.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "gust_ladder.png").read_bytes()[:4] == b"\x89PNG"
    report = json.loads((out / "report.json").read_text())
    names = [r["name"] for r in report["requirements"]]
    assert "Monte Carlo: samples cleared (every sample)" in names
    assert "gust ladder: linear to the design gust (H = 9 m)" in names


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--samples", "-1"], "--samples = -1"),
        (["--uncertainty", "u.toml"], "--uncertainty needs --samples"),
        # the ladder's lists are checked before any march, named by their options (CS
        # 25.341(a) gradients 9-107 m; at least two amplitudes, else no linearity to read)
        (
            ["--gust-ladder-speed", "90", "--gust-ladder-gradients-m", "5,31"],
            "--gust-ladder-gradients-m = '5,31'",
        ),
        (
            ["--gust-ladder-speed", "90", "--gust-ladder-fractions", "0.5"],
            "--gust-ladder-fractions = '0.5'",
        ),
        # the gust loads' options, before any march
        (
            ["--gust-loads-speed", "65", "--gust-ladder-gradients-m", "120"],
            "--gust-ladder-gradients-m = '120'",
        ),
        (
            ["--gust-loads-speed", "65", "--turbulence-speeds", "60,-1"],
            "--turbulence-speeds = '60,-1'",
        ),
        (["--gust-loads-speed", "65", "--turbulence-scale-m", "0"], "--turbulence-scale-m = 0"),
        (
            ["--gust-loads-speed", "65", "--gust-loads-fraction", "-0.1"],
            "--gust-loads-fraction = -0.1",
        ),
    ],
)
def test_bad_robustness_options_exit_2(tmp_path, capsys, extra, message):
    path = tmp_path / "law.json"
    path.write_text("{}")
    status = main(
        ["verify", "luton1991", "--controller", str(path), "--out", str(tmp_path), *extra]
    )
    err = capsys.readouterr().err
    assert status == 2 and message in err and "Traceback" not in err


@pytest.mark.parametrize(("omega_rad_s", "expected_s"), [(2.0 * math.pi, 4.5), (None, 1.5)])
def test_the_default_march_is_four_and_a_half_flutter_periods(monkeypatch, omega_rad_s, expected_s):
    """``--duration-s`` left out: 4.5 periods of the wing's p-k flutter mode (a 1 Hz mode:
    4.5 s), 1.5 s when the estimate finds no flutter."""
    from types import SimpleNamespace

    from aeroservo.cli import verify_cmd
    from aeroservo.workflows import envelope

    estimate = SimpleNamespace(pk_flutter_frequency_rad_s=omega_rad_s)
    monkeypatch.setattr(envelope, "wing_estimate", lambda wing: estimate)
    assert verify_cmd._march_duration_s(None, object()) == pytest.approx(expected_s)
    assert verify_cmd._march_duration_s(0.8, object()) == 0.8  # given: kept
