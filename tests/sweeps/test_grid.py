"""Grid parsing and validation: everything is checked before any task is submitted."""

from __future__ import annotations

import pytest

from aeroservo import sweeps
from aeroservo.cli import main
from aeroservo.config import load_case
from aeroservo.errors import CaseError

#: an address nobody listens on: reaching the executor would fail with a connection error
NOWHERE = "tcp://127.0.0.1:1"


def test_range_includes_stop_without_binary_noise():
    assert sweeps.parse_values("-0.05:0.10:0.05") == (-0.05, 0.0, 0.05, 0.1)
    assert sweeps.parse_values("2:6:2") == (2, 4, 6)
    assert all(type(v) is int for v in sweeps.parse_values("2:6:2"))


def test_comma_lists_are_toml_literals_or_strings():
    assert sweeps.parse_values("0.1,0.2") == (0.1, 0.2)
    assert sweeps.parse_values("true,false") == (True, False)
    assert sweeps.parse_values("symmetry,isolated") == ("symmetry", "isolated")


def test_every_point_case_equals_set_overrides():
    grid = sweeps.resolve_grid(
        "luton1991", ["sections.cg_offset_m=0:0.1:0.1", "geometry.root=symmetry,isolated"]
    )
    assert grid.shape == (2, 2)
    point = grid.points[3]
    direct = load_case("luton1991", ["sections.cg_offset_m=0.1", "geometry.root=isolated"])
    assert sweeps.case_from_toml(point.case_toml) == direct


@pytest.mark.parametrize(
    ("axis", "expected"),
    [
        ("sections.cg_offsett_m=0,0.1", "sections.cg_offsett_m"),  # unknown key
        ("sections.cg_offset_m=0.1:0:0.05", "empty range"),
        ("sections.cg_offset_m=", "no values"),
        ("sections.cg_offset_m=0:0.1:0", "step"),
        ("sections.mass_per_length_kg_m=10,-1", "sections.mass_per_length_kg_m = -1"),
        ("structure.n_bending_modes=2,2.5", "structure.n_bending_modes = 2.5"),
        ("geometry.root=symmetry,mirror", "geometry.root = 'mirror'"),
        ("cg_offset", "KEY=RANGE"),
    ],
)
def test_bad_grid_fails_before_submission_with_one_line(axis, expected):
    analysis = sweeps.FlutterAnalysis(speeds_m_s=(40.0, 80.0), method="pk")
    with pytest.raises(CaseError) as info:
        # the scheduler address is unreachable: a connection attempt would raise another error
        sweeps.run_sweep(
            "luton1991", [axis], analysis, executor=sweeps.ExecutorOptions(scheduler=NOWHERE)
        )
    message = str(info.value)
    assert expected in message and "\n" not in message


def test_cli_bad_grid_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "x.nc"
    code = main(
        [
            "sweep",
            "luton1991",
            "--grid",
            "sections.mass_per_length_kg_m=-1,1",
            "--method",
            "pk",
            "--scheduler",
            NOWHERE,
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err == [err[0]] and "sections.mass_per_length_kg_m = -1" in err[0]
    assert not out.exists() and not sweeps.parts_dir(out).exists()


def test_executor_options_are_checked():
    with pytest.raises(CaseError, match="exclude each other"):
        sweeps.ExecutorOptions(workers=2, scheduler=NOWHERE)
    with pytest.raises(CaseError, match="--workers"):
        sweeps.ExecutorOptions(workers=-1)
    with pytest.raises(CaseError, match="--scheduler"):
        sweeps.ExecutorOptions(scheduler="127.0.0.1:8786")


def test_worker_threads_never_oversubscribe():
    for cores in (1, 2, 16):
        for workers in (1, 2, 3, 16):
            threads = int(sweeps.worker_env(workers, cores)["NUMBA_NUM_THREADS"])
            assert threads >= 1 and (workers * threads <= cores or threads == 1)
