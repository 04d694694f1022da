"""A real dask cluster for the verification tests: ``dask scheduler`` and ``dask worker``
(two single-threaded worker processes) as separate processes on 127.0.0.1, importing this
checkout through PYTHONPATH with numba and BLAS pinned to one thread each. The finaliser
kills both process groups."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).with_name("dask")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def verify_cluster(tmp_path_factory):
    """``tcp://127.0.0.1:PORT`` of a scheduler with two worker processes."""
    if not DASK.exists():
        pytest.fail(f"no dask command line at {DASK} (dask[distributed] is a dependency)")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    threads = {v: "1" for v in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    env = {**os.environ, "PYTHONPATH": str(ROOT), **threads}
    logs = tmp_path_factory.mktemp("dask")
    started: list[subprocess.Popen] = []

    def launch(args: list[str], name: str) -> None:
        log = open(logs / f"{name}.log", "wb")  # noqa: SIM115 - lives as long as the process
        started.append(
            subprocess.Popen(
                [str(DASK), *args],
                env=env,
                cwd=logs,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        )

    try:
        launch(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], "sch")
        launch(
            ["worker", address, "--nworkers", "2", "--nthreads", "1", "--host", "127.0.0.1"]
            + ["--no-dashboard", "--local-directory", str(logs)],
            "workers",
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
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)  # its own session: nannies too
            process.wait(timeout=30)
