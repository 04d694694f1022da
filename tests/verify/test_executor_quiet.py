"""A local cluster's workers: dask's profiler and monitors quieted, and no
``MALLOC_TRIM_THRESHOLD_`` (glibc's adaptive heap, as in a plain process).

Read inside a worker process (what the worker itself sees after the nanny spawned it),
against the settings the executor documents. The client's environment is given the
variable first, as an earlier cluster's nanny leaves it there (it writes its pre-spawn
variables into ``os.environ``), and gets it back afterwards.
"""

from __future__ import annotations

import os

import pytest

from aeroservo.sweeps.executor import (
    QUIET_WORKER_CONFIG,
    UNSET_WORKER_VARIABLES,
    ExecutorOptions,
)

pytestmark = pytest.mark.slow  # a local dask cluster


def _worker_settings(_task):
    import os

    import dask

    config = {key: dask.config.get(key) for key in QUIET_WORKER_CONFIG}
    return config, {name: os.environ.get(name) for name in UNSET_WORKER_VARIABLES}


def test_workers_see_the_quiet_config_and_no_trim_threshold(monkeypatch):
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    with ExecutorOptions(workers=1, dashboard=False).session() as session:
        config, variables = session.map(_worker_settings, [0])[0]
    assert config == QUIET_WORKER_CONFIG
    assert config["distributed.worker.profile.enabled"] is False
    assert variables == {"MALLOC_TRIM_THRESHOLD_": None}
    assert os.environ["MALLOC_TRIM_THRESHOLD_"] == "65536"  # the client's, restored
