"""Verification marches on a real dask cluster give the serial verification's results.

Reference: the same verification run serially in this process. Each march is a pure task
(case TOML, controller, speed, settings); the cluster's two worker processes (separate
``dask worker`` processes, one numba/BLAS thread each) must hand back the same runs — every
fitted damping, every history sample, every check — and the CLI's ``--scheduler`` path the
same JSON and netCDF files.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from aeroservo.config import case_to_toml
from aeroservo.controllers import save_controller
from aeroservo.sweeps import ExecutorOptions
from aeroservo.verify import GustCase, thesis_velocity_law, verify_controller

pytestmark = pytest.mark.slow  # verification marches on dask workers

ALPHA_RAD = math.radians(1.2)
#: Four tasks for two workers: the kick runs closed and open loop, a gust pair (the CLI's
#: gust runs last --duration-s, so the gust case has the kick runs' length).
SETTINGS = dict(
    speeds_m_s=[100.0],
    alpha_rad=ALPHA_RAD,
    duration_s=0.3,
    gusts=[GustCase(speed_m_s=100.0, duration_s=0.3, seed=4, min_rbm_rms_reduction=0.0)],
    root_locus_scales=(0.0, 1.0),
)


@pytest.fixture(scope="module")
def law(coarse_case):
    return thesis_velocity_law(coarse_case, -1.0, 10.0, [100.0])


@pytest.fixture(scope="module")
def serial(coarse_case, law, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return verify_controller(coarse_case, law, out_dir=out, **SETTINGS)


def _same(a, b):
    assert [r.name for r in a.runs] == [r.name for r in b.runs]
    for ra, rb in zip(a.runs, b.runs, strict=True):
        for field in ("nonlinear_damping_ratio", "linear_damping_ratio", "max_aileron_rad"):
            assert getattr(ra, field) == getattr(rb, field), (ra.name, field)
        for name in ra.nonlinear:
            np.testing.assert_array_equal(ra.nonlinear[name], rb.nonlinear[name])
            np.testing.assert_array_equal(ra.linear[name], rb.linear[name])
        assert ra.checks == rb.checks
    for la, lb in zip(a.root_loci, b.root_loci, strict=True):
        np.testing.assert_array_equal(la.eigenvalues, lb.eigenvalues)


def test_a_cluster_verification_equals_the_serial_one(
    coarse_case, law, serial, verify_cluster, tmp_path
):
    progress = []
    remote = verify_controller(
        coarse_case,
        law,
        executor=ExecutorOptions(scheduler=verify_cluster),
        out_dir=tmp_path,
        progress=lambda name, k, n: progress.append((name, k, n)),
        **SETTINGS,
    )
    assert remote.executor.startswith("scheduler tcp://")
    n = len(serial.runs)
    assert n == 4 and [k for _, k, _ in progress] == list(range(1, n + 1))
    _same(serial, remote)
    assert len(remote.root_loci) == 1 and all(r.path.exists() for r in remote.runs)
    gust = remote.gust_rms_json()[0]
    assert gust["rbm_rms_reduction"] == serial.gust_rms_json()[0]["rbm_rms_reduction"]


def test_the_cli_runs_the_marches_on_the_scheduler(
    coarse_case, coarse_set_args, law, serial, verify_cluster, tmp_path, capsys
):
    from aeroservo.cli import main
    from aeroservo.results import read_dataset

    path = save_controller(tmp_path / "law.json", law, case=case_to_toml(coarse_case))
    args = ["verify", "luton1991", *coarse_set_args, "--controller", str(path)]
    args += ["--speeds", "100", "--alpha-deg", "1.2", "--duration-s", "0.3"]
    args += ["--gust-speed", "100", "--gust-seed", "4", "--min-rbm-reduction", "0"]
    args += ["--locus-scales", "0,1", "--scheduler", verify_cluster, "--no-screenshot"]
    args += ["--out", str(tmp_path / "o")]
    status = main([*args, "--json"])
    payload = json.loads(capsys.readouterr().out)
    assert status == (0 if payload["passed"] else 1)  # 1: a requirement not met (issue 20)
    assert payload["executor"].startswith("scheduler")
    expected = serial.to_json()
    for key in ("runs", "open_loop_runs", "gust_rms", "root_loci", "all_passed"):
        got, want = payload[key], expected[key]
        if key in ("runs", "open_loop_runs"):
            for g, w in zip(got, want, strict=True):
                for k in ("name", "linear_damping_ratio", "nonlinear_damping_ratio", "rms"):
                    assert g[k] == w[k], (g["name"], k)
        else:
            assert got == want, key
    ds = read_dataset(payload["runs"][0]["netcdf"])
    assert ds.time.size == serial.runs[0].time_s.size
