"""Where sweep tasks run: serially in this process, a local dask cluster, or a running one.

:class:`ExecutorOptions` is the one set of executor options of every command that runs many
independent tasks (``sweep``, ``flutter``, and later ``verify``): ``workers=0`` runs serially
in process, ``workers=N`` starts a :class:`distributed.LocalCluster` of N single-threaded
worker processes (default: one per core), ``scheduler="tcp://host:port"`` uses a running
cluster. :func:`run_tasks` submits pure task functions and hands each result back as it
arrives, in completion order. :meth:`ExecutorOptions.session` opens the executor once for
several rounds of tasks (a flutter sweep's speeds, then its bisection midpoints): a
:class:`TaskSession` whose :meth:`~TaskSession.map` returns each round's results in task order
on the same cluster and warm workers.

Layers below ``sweeps`` (``aeroelastic``, ``verify``) take the options as a value and call only
``options.serial``, ``options.session()`` and ``session.map(fn, tasks, on_result=...)``, so they
need not import this module.

Thread pinning: every local worker process gets ``NUMBA_NUM_THREADS``,
``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` set to
``max(1, cores // workers)`` before it imports anything, so workers x threads <= cores (two
workers with two numba threads each on two cores would oversubscribe). Workers of an external
cluster are started by the user: set the same variables there (docs/sweeps.md).

Memory: dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in every worker (its
``distributed.nanny.pre-spawn-environ``) so that freed memory goes back to the system; glibc
then trims its heap after each free of a large block and, setting the threshold by hand,
stops adapting its mmap threshold, so every large temporary array is mapped and zero-filled
anew. A Monte Carlo sample's task thread took 2.7 million page faults and a third of its CPU
in the kernel that way, and a sample cost about twice its CPU in a plain process
(docs/verification.md, "Where a dask worker's CPU goes"). Local workers start without it
(:data:`UNSET_WORKER_VARIABLES`), with glibc's default, adaptive thresholds, as a plain
process has; a worker's resident memory then stays near its peak between tasks, which
these tasks (tens of MB) can afford.

Quiet workers: a local cluster starts with :data:`QUIET_WORKER_CONFIG` (dask's statistical
profiler off, the system and memory monitors polled every second instead of every 0.5 s and
0.1 s, the event loop's blocked-loop check every 0.2 s instead of 0.02 s). Each of those runs
on a worker's event-loop thread or a thread beside it while the task computes; with one task
thread per core their polling is CPU taken from the tasks (measured on an idle worker: 3.9 %
of a core per worker with dask's defaults; docs/verification.md, "Where a dask worker's CPU
goes"). Memory protection is unchanged (the nanny still restarts a worker past
``distributed.worker.memory.terminate``, within a second). The config is set around the
cluster's start, so a caller's own ``dask.config.set`` of the same keys (outside) is
overridden only for these keys.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import os
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from aeroservo.errors import CaseError

__all__ = [
    "QUIET_WORKER_CONFIG",
    "UNSET_WORKER_VARIABLES",
    "ExecutorInfo",
    "ExecutorOptions",
    "TaskSession",
    "available_cores",
    "run_tasks",
    "worker_env",
]

#: Environment variables that set the thread count of numba and of the BLAS/OpenMP libraries.
THREAD_VARIABLES = (
    "NUMBA_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
)


#: dask settings of a local cluster's workers (module notes: what each costs a task).
QUIET_WORKER_CONFIG = {
    # the statistical profiler: a thread walking every thread's stack every 10 ms
    "distributed.worker.profile.enabled": False,
    # psutil polls (CPU, memory, network, disk) feeding the dashboard's plots
    "distributed.admin.system-monitor.interval": "1s",
    "distributed.admin.system-monitor.disk": False,
    # the nanny's and the worker's memory checks (spill, pause, terminate)
    "distributed.worker.memory.monitor-interval": "1s",
    # the event loop's self-check for blocking (warnings only)
    "distributed.admin.tick.interval": "200ms",
}


#: Variables of dask's ``distributed.nanny.pre-spawn-environ`` a local worker starts without:
#: ``MALLOC_TRIM_THRESHOLD_=65536`` makes glibc hand memory back to the system at every free
#: above 64 kB, so each large temporary array of a task (the certificate's stacked
#: characteristic matrices, 3-7 MB) is mapped and zero-filled again: 2.7 million page faults
#: in one Monte Carlo sample's task thread (module notes).
UNSET_WORKER_VARIABLES = ("MALLOC_TRIM_THRESHOLD_",)


def available_cores() -> int:
    """Cores this process may run on (the affinity mask, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def worker_env(n_workers: int, cores: int | None = None) -> dict[str, str]:
    """Thread-count variables for ``n_workers`` worker processes sharing ``cores`` cores."""
    threads = max(1, (cores or available_cores()) // max(1, n_workers))
    return {name: str(threads) for name in THREAD_VARIABLES}


@dataclasses.dataclass(frozen=True)
class ExecutorOptions:
    """How to run independent tasks.

    Attributes
    ----------
    workers : int or None
        0: serially in this process; N >= 1: a local cluster of N worker processes with one
        thread each; None: one worker per core (:func:`available_cores`).
    scheduler : str or None
        Address of a running dask scheduler (``tcp://host:port``); excludes ``workers``.
    dashboard : bool
        Start the local cluster's dashboard on 127.0.0.1 (needs bokeh; skipped without it).
    """

    workers: int | None = None
    scheduler: str | None = None
    dashboard: bool = True

    def __post_init__(self):
        if self.workers is not None and (
            isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 0
        ):
            raise CaseError(f"--workers = {self.workers!r}: must be an integer >= 0")
        if self.scheduler is not None:
            if self.workers is not None:
                raise CaseError("--workers and --scheduler exclude each other; give one")
            if not (isinstance(self.scheduler, str) and "://" in self.scheduler):
                raise CaseError(
                    f"--scheduler = {self.scheduler!r}: expected an address such as "
                    "tcp://127.0.0.1:8786"
                )

    @property
    def serial(self) -> bool:
        return self.scheduler is None and self.workers == 0

    def session(self) -> contextlib.AbstractContextManager[TaskSession]:
        """Open the executor for one or more rounds of tasks (:class:`TaskSession`).

        Examples
        --------
        >>> with ExecutorOptions(workers=0).session() as session:
        ...     session.map(abs, [-1, 2, -3])
        [1, 2, 3]
        """
        return _session(self)

    def describe(self) -> str:
        if self.serial:
            return "serial (in process)"
        if self.scheduler is not None:
            return f"scheduler {self.scheduler}"
        n = self.workers or available_cores()
        return f"local cluster, {n} worker process{'es' if n != 1 else ''} x 1 thread"


@dataclasses.dataclass(frozen=True)
class ExecutorInfo:
    """What a run is executing on: a description, the worker count, the dashboard if any."""

    description: str
    n_workers: int
    dashboard: str | None = None


def _dashboard_link(client) -> str | None:
    info = client.scheduler_info()
    port = info.get("services", {}).get("dashboard")
    if not port:
        return None
    host = info.get("address", "").split("://")[-1].rsplit(":", 1)[0] or "127.0.0.1"
    return f"http://{host}:{port}/status"


@contextlib.contextmanager
def _without_variables(names) -> Iterator[None]:
    """This process's environment without ``names`` while the cluster runs (its nanny spawns
    and restarts the workers from it, and keeps what an earlier cluster's nanny set there:
    dask's nanny writes its pre-spawn variables into ``os.environ`` and reads them back
    before its config); restored after."""
    saved = {name: os.environ.pop(name) for name in names if name in os.environ}
    try:
        yield
    finally:
        os.environ.update(saved)


@contextlib.contextmanager
def _client(options: ExecutorOptions) -> Iterator[tuple[Any, ExecutorInfo]]:
    # dask is imported only by the executors that use it: serial runs never pay for it
    from distributed import Client, LocalCluster

    if options.scheduler is not None:
        try:
            client = Client(options.scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise CaseError(
                f"--scheduler = {options.scheduler!r}: cannot connect ({type(exc).__name__})"
            ) from None
        with client:
            n = len(client.scheduler_info().get("workers", {}))
            yield client, ExecutorInfo(options.describe(), n, _dashboard_link(client))
        return
    # dask is imported only by the executors that use it: serial runs never pay for it
    import dask

    n = options.workers or available_cores()
    with_dashboard = options.dashboard and importlib.util.find_spec("bokeh") is not None
    # set in the nanny before it spawns each worker, so numba and BLAS read them at import;
    # without dask's MALLOC_TRIM_THRESHOLD_ (module notes)
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **worker_env(n)}
    for name in UNSET_WORKER_VARIABLES:
        environ.pop(name, None)
    with (
        _without_variables(UNSET_WORKER_VARIABLES),
        dask.config.set({**QUIET_WORKER_CONFIG, "distributed.nanny.pre-spawn-environ": environ}),
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0" if with_dashboard else None,
        ) as cluster,
        Client(cluster) as client,
    ):
        link = _dashboard_link(client) if with_dashboard else None
        yield client, ExecutorInfo(options.describe(), n, link)


class TaskSession:
    """An open executor: rounds of tasks on one cluster (one start, warm workers).

    Made by :meth:`ExecutorOptions.session`; valid inside its ``with`` block.

    Attributes
    ----------
    options : ExecutorOptions
    info : ExecutorInfo
        What the tasks run on (description, workers, dashboard).
    """

    def __init__(self, options: ExecutorOptions, info: ExecutorInfo, client=None):
        self.options = options
        self.info = info
        self.client = client

    @property
    def serial(self) -> bool:
        """True when the tasks run in this process, one after the other."""
        return self.client is None

    @property
    def n_workers(self) -> int:
        """Workers the tasks are spread over (1 when serial)."""
        return max(1, self.info.n_workers)

    def as_completed(
        self,
        fn: Callable[[Any], Any],
        tasks: Sequence[Any],
        on_result: Callable[[int, Any], None],
    ) -> None:
        """Run ``fn(task)`` for every task; ``on_result(index, result)`` as each arrives.

        Serially the order is the tasks' order; on a cluster, completion order. Tasks get
        unique keys per call, so runs sharing a scheduler never mix.
        """
        if self.client is None:
            for i, task in enumerate(tasks):
                on_result(i, fn(task))
            return
        if not tasks:
            return
        # dask is imported only by the executors that use it: serial runs never pay for it
        from distributed import as_completed

        run_id = uuid.uuid4().hex[:12]
        futures = [
            self.client.submit(fn, task, key=f"aeroservo-{run_id}-{i}", pure=False)
            for i, task in enumerate(tasks)
        ]
        index = {future.key: i for i, future in enumerate(futures)}
        try:
            for future in as_completed(futures):
                on_result(index[future.key], future.result())
                future.release()
        finally:
            self.client.cancel(futures)

    def map(
        self,
        fn: Callable[[Any], Any],
        tasks: Sequence[Any],
        *,
        on_result: Callable[[Any], None] | None = None,
    ) -> list[Any]:
        """``[fn(task) for task in tasks]``, computed by the executor; results in task order.

        ``on_result(result)`` is called in this process as each result arrives (completion
        order), e.g. to advance a progress bar.
        """
        results: list[Any] = [None] * len(tasks)

        def take(i, result):
            results[i] = result
            if on_result is not None:
                on_result(result)

        self.as_completed(fn, tasks, take)
        return results


@contextlib.contextmanager
def _session(options: ExecutorOptions) -> Iterator[TaskSession]:
    if options.serial:
        yield TaskSession(options, ExecutorInfo(options.describe(), 0))
        return
    with _client(options) as (client, info):
        yield TaskSession(options, info, client)


def run_tasks(
    fn: Callable[[Any], Any],
    tasks: Sequence[Any],
    options: ExecutorOptions = ExecutorOptions(),
    *,
    on_result: Callable[[Any], None] | None = None,
    on_start: Callable[[ExecutorInfo], None] | None = None,
) -> list[Any]:
    """Run ``fn(task)`` for every task; results in completion order.

    Parameters
    ----------
    fn : callable
        A pure, importable (picklable) function of one small task.
    tasks : sequence
        Picklable task values.
    options : ExecutorOptions
    on_result : callable, optional
        ``on_result(result)`` in the client as soon as each result arrives (persist it here:
        a client interrupted later loses nothing already handed over).
    on_start : callable, optional
        ``on_start(info)`` once the executor is up, before the first task is submitted.

    Notes
    -----
    A worker that dies (killed, out of memory) loses only its running task: the scheduler
    runs it again elsewhere (dask's ``distributed.scheduler.allowed-failures``, 3 by
    default). Tasks get unique keys per call, so runs sharing a scheduler never mix.
    """
    results: list[Any] = []

    def take(_index, result):
        results.append(result)
        if on_result is not None:
            on_result(result)

    if not tasks and not options.serial:
        return results
    with options.session() as session:
        if on_start is not None:
            on_start(session.info)
        session.as_completed(fn, tasks, take)
    return results
