"""Design specs (presets, one-line errors) and the ``aeroservo design`` command's errors."""

from __future__ import annotations

import pytest

from aeroservo.cli import main
from aeroservo.design.spec import list_spec_presets, load_spec
from aeroservo.errors import CaseError


def test_presets_load_and_validate():
    assert {"velocity-multipoint", "static-two-sensor"} <= set(list_spec_presets())
    spec = load_spec("velocity-multipoint")
    assert spec.structure == "velocity"
    assert spec.sensors == ["bending_velocity_m_s", "twist_rate_rad_s"]
    assert spec.requirements.flutter_branch_min_damping_ratio == 0.03
    assert load_spec("static-two-sensor").structure == "static-output"


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('structure = "hinf"\n', "structure"),
        ("[objective]\nn_starts = 0\n", "objective.n_starts = 0"),
        ('sensors = ["lift_N"]\ngain_bounds = [1.0]\nstructure = "static-output"\n', "lift_N"),
        ("bogus = 1\n", "bogus"),
        ('structure = "fixed-order"\n', "order 1..4"),
        ("[trim]\nlift_N = 100.0\nalpha_deg = 1.0\n", "exactly one of lift_N and alpha_deg"),
    ],
)
def test_bad_spec_is_one_line_naming_the_field(tmp_path, text, needle):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    with pytest.raises(CaseError) as info:
        load_spec(str(path))
    message = str(info.value)
    assert needle in message and "\n" not in message


def test_design_cli_bad_spec_is_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text("[speeds]\ncount = 99\n")
    status = main(["design", "luton1991", "--spec", str(path), "--json"])
    out, err = capsys.readouterr()
    assert status == 2
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "speeds.count = 99" in lines[0], err
    assert "Traceback" not in err and out == ""


def test_design_cli_missing_spec_is_one_line(capsys):
    status = main(["design", "luton1991", "--spec", "no-such-spec"])
    _, err = capsys.readouterr()
    assert status == 2 and "neither a preset" in err and len(err.strip().splitlines()) == 1


def test_each_structure_is_its_own_model():
    """The presets load as their structure's model, all of them DesignSpecs; no structure
    key is the velocity structure (the documented default)."""
    from aeroservo.design.spec import (
        DesignSpec,
        FixedStructureSpec,
        LQGSpec,
        StaticOutputSpec,
        VelocitySpec,
        parse_spec,
    )

    kinds = {
        "velocity-multipoint": VelocitySpec,
        "static-two-sensor": StaticOutputSpec,
        "lqg-accelerometers": LQGSpec,
    }
    for name, kind in kinds.items():
        spec = load_spec(name)
        assert type(spec) is kind and isinstance(spec, DesignSpec)
    assert not isinstance(load_spec("lqg-accelerometers"), FixedStructureSpec)
    assert type(parse_spec({})) is VelocitySpec
    assert parse_spec({"structure": "fixed-order", "order": 3}).order == 3


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        # a structure that cannot run is not accepted (it validated, then raised, before)
        ({"structure": "lqr"}, "structure = 'lqr': a full-state law cannot be flown"),
        # each structure takes its own keys only
        (
            {"structure": "lqg", "sensor_noise_rms": [0.1, 0.1], "gain_bounds": [1.0, 1.0]},
            "gain_bounds = [1.0, 1.0]: Extra inputs are not permitted",
        ),
        ({"sensor_noise_rms": [0.1, 0.1]}, "sensor_noise_rms = [0.1, 0.1]: Extra inputs"),
        ({"structure": "static-output", "order": 2}, "order = 2: Extra inputs"),
        ({"structure": "fixed-order", "order": 2, "schedule": "linear"}, "schedule = 'linear'"),
        ({"structure": "velocity", "lqg_points": []}, "lqg_points = []: Extra inputs"),
        # the multi-start synthesis's keys are the fixed structures' only
        (
            {"structure": "lqg", "sensor_noise_rms": [0.1, 0.1], "objective": {"n_starts": 3}},
            "objective.n_starts = 3: Extra inputs",
        ),
        ({"structure": "lqg"}, "structure 'lqg' needs sensor_noise_rms"),
        (
            {"structure": "velocity", "sensors": ["twist_rate_rad_s"], "gain_bounds": [0.5]},
            "structure 'velocity' feeds back",
        ),
    ],
)
def test_a_spec_takes_only_its_structures_keys(data, needle):
    from aeroservo.design.spec import parse_spec

    with pytest.raises(CaseError) as info:
        parse_spec(data)
    message = str(info.value)
    assert needle in message and "\n" not in message, message


SMALL_SPEC = """
name = "velocity-small"
structure = "velocity"
[speeds]
count = 2
max_flutter_ratio = 1.3
closed_loop_max_flutter_ratio = 0.0
[objective]
n_starts = 1
"""


@pytest.mark.slow  # a 2-speed, 1-start design and 3 short marches on the 8 x 2 thesis wing
def test_design_then_verify_with_no_speed_given(tmp_path, capsys, coarse_overrides):
    """``aeroservo design`` then ``aeroservo verify`` with no speed, no trim: the design's
    speeds are the spec's ratios of the wing's own flutter speed, and verify flies the ones
    the controller file records (issue 21 item 4's done-when, on the coarse thesis wing)."""
    import json

    spec = tmp_path / "spec.toml"
    spec.write_text(SMALL_SPEC)
    sets = [a for o in coarse_overrides for a in ("--set", o)]
    out = tmp_path / "c.json"
    status = main(["design", "luton1991", *sets, "--spec", str(spec), "--out", str(out)])
    err = capsys.readouterr().err
    record = json.loads(out.read_text())["design"]
    passed = all(r["passed"] for r in record["results"]["requirements"])
    assert status == (0 if passed else 1), err[-2000:]  # 1: verdict FAIL, file written
    results = record["results"]
    v_f = results["open_loop_flutter_speed_m_s"]
    # the design speeds: 0.739 and 1.3 x the wing's own flutter speed (to 0.1 m/s rounding)
    assert results["design_speeds_m_s"] == pytest.approx([round(0.739 * v_f, 1), 1.3 * v_f])
    asked = [round(r * v_f, 1) for r in (1.23, 1.54, 1.85)]
    limit = results["speed_limit_m_s"]
    assert results["verification_speeds_m_s"] == [v for v in asked if v <= limit]
    # the trim is the case's (luton1991's case file: 7819 N)
    assert record["spec"]["trim"] == {"lift_N": 7819.0, "alpha_deg": None}
    assert (tmp_path / "c.design" / "law.json").is_file()
    report = tmp_path / "clearance"
    status = main(
        [
            "verify",
            "luton1991",
            *sets,
            "--controller",
            str(out),
            "--out",
            str(report),
            "--duration-s",
            "0.2",
            "--no-open-loop",
            "--no-screenshot",
            "--locus-scales",
            "none",
            "--json",
        ]
    )
    captured = capsys.readouterr()
    payload = json.loads(captured.out)
    assert status == (0 if payload["passed"] else 1), captured.err[-2000:]
    assert [r["speed_m_s"] for r in payload["runs"]] == pytest.approx(
        results["verification_speeds_m_s"]
    )
    assert (report / "report.html").is_file() and (report / "report.json").is_file()
