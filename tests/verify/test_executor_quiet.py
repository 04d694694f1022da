"""The local cluster's workers run with dask's profiler and monitors quieted.

Read inside a worker process (what the worker itself sees after the nanny spawned it),
against the settings the executor documents.
"""

from __future__ import annotations

import pytest

from aeroservo.sweeps.executor import QUIET_WORKER_CONFIG, ExecutorOptions

pytestmark = pytest.mark.slow  # a local dask cluster


def _worker_settings(_task):
    import dask

    return {key: dask.config.get(key) for key in QUIET_WORKER_CONFIG}


def test_workers_see_the_quiet_config():
    with ExecutorOptions(workers=1, dashboard=False).session() as session:
        seen = session.map(_worker_settings, [0])[0]
    assert seen == QUIET_WORKER_CONFIG
    assert seen["distributed.worker.profile.enabled"] is False
