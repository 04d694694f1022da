"""Shared objects of the sweep tests: a coarse case, a small p-k sweep, a real dask cluster.

The cluster is the dask command line (``dask scheduler`` and ``dask worker`` as separate
processes, bound to 127.0.0.1 on free ports), importing this checkout of aeroservo through
PYTHONPATH, with numba and BLAS pinned to one thread per worker. The finaliser always kills
both process groups.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aeroservo import sweeps

ROOT = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).with_name("dask")

#: 1 bending + 1 torsion mode: the bending-torsion flutter of the thesis wing, ~1 s of p-k
COARSE = ["structure.n_bending_modes=1", "structure.n_torsion_modes=1"]
#: 2 CG offsets x 2 elastic-axis positions
GRID = ["sections.cg_offset_m=0:0.1:0.1", "geometry.elastic_axis_chord_frac=0.3,0.35"]


@pytest.fixture(scope="session")
def pk_analysis():
    # a 1 m/s bracket: the test compares the machinery, not the boundary's last digit
    return sweeps.FlutterAnalysis(
        speeds_m_s=tuple(range(40, 201, 40)), method="pk", speed_tol_m_s=1.0
    )


@pytest.fixture(scope="session")
def serial_reference(pk_analysis, tmp_path_factory):
    """The small p-k sweep run serially in this process (the reference of the others)."""
    out = tmp_path_factory.mktemp("serial") / "pk.nc"
    return sweeps.run_sweep(
        "luton1991",
        GRID,
        pk_analysis,
        overrides=COARSE,
        out=out,
        executor=sweeps.ExecutorOptions(workers=0),
    )


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)  # its own session: the worker and its nannies
    process.wait(timeout=30)


@pytest.fixture(scope="session")
def dask_cluster(tmp_path_factory):
    """``tcp://127.0.0.1:PORT`` of a scheduler with two single-threaded worker processes."""
    if not DASK.exists():
        pytest.skip(f"no dask command line at {DASK}")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "NUMBA_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
    }
    logs = tmp_path_factory.mktemp("dask")
    started = []

    def launch(args, name):
        log = open(logs / f"{name}.log", "wb")  # noqa: SIM115 - lives as long as the process
        process = subprocess.Popen(
            [str(DASK), *args],
            env=env,
            cwd=logs,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        started.append(process)
        return process

    try:
        launch(
            ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], "scheduler"
        )
        launch(
            [
                "worker",
                address,
                "--nworkers",
                "2",
                "--nthreads",
                "1",
                "--host",
                "127.0.0.1",
                "--no-dashboard",
                "--local-directory",
                str(logs),
            ],
            "worker",
        )
        from distributed import Client

        deadline = time.monotonic() + 120
        while True:
            try:
                with Client(address, timeout="5s") as client:
                    client.wait_for_workers(2, timeout=max(1, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        yield address
    finally:
        for process in reversed(started):
            _stop(process)
