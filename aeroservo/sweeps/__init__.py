"""Parameter sweeps and verification campaigns on dask.distributed.

A sweep is a case, a grid over any case keys (the dotted keys of ``--set``) and one analysis
per grid point; every task is a pure function of (case TOML, analysis settings), run serially,
on a local cluster (one single-threaded worker process per core, the default) or on a running
dask cluster. Results are persisted per task as they arrive and merged into one
``xarray.Dataset``. See docs/sweeps.md.

Examples
--------
>>> import aeroservo.sweeps as sw
>>> result = sw.run_sweep(
...     "luton1991",
...     ["sections.cg_offset_m=-0.05:0.10:0.05"],
...     sw.FlutterAnalysis(speeds_m_s=tuple(range(40, 201, 10)), method="pk"),
...     out="cg.nc",
...     executor=sw.ExecutorOptions(workers=2),
... )  # doctest: +SKIP
>>> result.dataset["flutter_speed_m_s"]  # doctest: +SKIP
"""

from aeroservo.sweeps.analyses import (
    ANALYSES,
    FlutterAnalysis,
    MarchAnalysis,
    StaticAnalysis,
    SweepTask,
    Variable,
    analysis_from_dict,
    case_from_toml,
    run_task,
)
from aeroservo.sweeps.executor import (
    ExecutorInfo,
    ExecutorOptions,
    TaskSession,
    available_cores,
    run_tasks,
    worker_env,
)
from aeroservo.sweeps.grid import (
    GridAxis,
    GridError,
    GridPoint,
    SweepGrid,
    key_units,
    parse_axis,
    parse_values,
    resolve_grid,
)
from aeroservo.sweeps.sweep import SweepError, SweepResult, parts_dir, run_sweep, sweep_spec

__all__ = [
    "ANALYSES",
    "ExecutorInfo",
    "ExecutorOptions",
    "FlutterAnalysis",
    "GridAxis",
    "GridError",
    "GridPoint",
    "MarchAnalysis",
    "StaticAnalysis",
    "SweepError",
    "SweepGrid",
    "SweepResult",
    "SweepTask",
    "TaskSession",
    "Variable",
    "analysis_from_dict",
    "available_cores",
    "case_from_toml",
    "key_units",
    "parse_axis",
    "parse_values",
    "parts_dir",
    "resolve_grid",
    "run_sweep",
    "run_task",
    "run_tasks",
    "sweep_spec",
    "worker_env",
]
