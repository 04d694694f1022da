"""Time a 16-point flutter sweep serially, on 1 and on 2 local dask workers.

The grid is 4 CG offsets x 4 elastic-axis positions of luton1991; every point is a UVLM
flutter sweep (static equilibrium + frozen-wake linear model at each speed, the boundary
bisected) on a coarse lattice, a few seconds of work, or with ``--method pk`` a strip-theory
p-k sweep (about a second). This process pins numba and BLAS to one thread before importing
them; local workers get cores // workers threads each (2 on 2 cores for one worker, 1 for
two), as ``aeroservo sweep`` gives them. The last line is a JSON object: seconds
per run, ``speedup_1`` and ``speedup_2`` (serial time / time on N workers),
``efficiency_2`` (time on 1 worker / (2 x time on 2 workers)), the sum of the tasks' own wall
times per run and ``busy_fraction_*`` (task time / (workers x wall time): the share not lost
to start-up and scheduling; when it stays near 1 while the tasks themselves get slower, the
cores are busy with other jobs), and whether the datasets are identical (with the
largest flutter-speed difference from the serial run).

    .venv/bin/python benchmarks/sweep_scaling.py [--method uvlm|pk] [--workers 1,2]

The worker runs include the cluster's start (about 1 s idle) and each worker's imports: a
sweep pays them once. On a machine shared with other jobs the numbers are pessimistic.
"""

from __future__ import annotations

import os

for _name in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

GRID = [
    "sections.cg_offset_m=-0.05:0.10:0.05",
    "geometry.elastic_axis_chord_frac=0.28,0.305,0.33,0.355",
]
#: coarse lattice: 8 strips x 2 chordwise panels, 4-chord wake (a point is a few seconds)
COARSE_UVLM = [
    "discretisation.n_span=8",
    "discretisation.n_chord=2",
    "discretisation.wake_length_chords=4",
]


def _analysis(method: str, lattice: str = "coarse"):
    from aeroservo.sweeps import FlutterAnalysis

    if method == "pk":
        return FlutterAnalysis(speeds_m_s=tuple(range(40, 201, 10)), method="pk"), []
    analysis = FlutterAnalysis(
        speeds_m_s=(50.0, 70.0, 90.0, 110.0, 130.0),
        method="uvlm",
        alpha_rad=math.radians(1.2),
        speed_tol_m_s=0.5,
    )
    return analysis, (COARSE_UVLM if lattice == "coarse" else [])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="uvlm", choices=("uvlm", "pk"))
    parser.add_argument("--workers", default="1,2", help="comma list of local worker counts")
    parser.add_argument(
        "--lattice",
        default="coarse",
        choices=("coarse", "default"),
        help="UVLM lattice: coarse 8x2 (points of ~2 s) or the case's own 16x4 (~5 s)",
    )
    args = parser.parse_args()

    import xarray as xr

    from aeroservo.sweeps import ExecutorOptions, available_cores, parts_dir, run_sweep

    analysis, overrides = _analysis(args.method, args.lattice)
    runs, task_s, datasets = {}, {}, {}
    folder = Path(tempfile.mkdtemp(prefix="sweep_scaling_"))
    for workers in [0, *(int(w) for w in args.workers.split(","))]:
        label = "serial" if workers == 0 else f"workers_{workers}"
        out = folder / f"{label}.nc"
        t0 = time.perf_counter()
        result = run_sweep(
            "luton1991",
            GRID,
            analysis,
            overrides=overrides,
            out=out,
            executor=ExecutorOptions(workers=workers),
        )
        runs[label] = time.perf_counter() - t0
        # the tasks' own wall times: shows how much of a run is work and how much overhead
        parts = [json.loads(p.read_text()) for p in parts_dir(out).glob("t*.json")]
        task_s[label] = sum(p["seconds"] for p in parts)
        datasets[label] = result.dataset
        print(
            f"{label}: {runs[label]:.1f} s, tasks {task_s[label]:.1f} s "
            f"({result.n_points} points, {result.n_failed} failed)",
            flush=True,
        )
    identical, max_diff = True, 0.0
    for ds in datasets.values():
        try:
            xr.testing.assert_identical(ds, datasets["serial"])
        except AssertionError:
            identical = False
        diff = abs(ds["flutter_speed_m_s"] - datasets["serial"]["flutter_speed_m_s"])
        max_diff = max(max_diff, float(diff.max(skipna=True).fillna(0.0)))
    out = {
        "method": args.method,
        "n_points": 16,
        "cores": available_cores(),
        "load_average_1min": os.getloadavg()[0],
        "seconds": runs,
        "task_seconds_sum": task_s,
        "identical": identical,
        "max_abs_diff_flutter_speed_m_s": max_diff,
    }
    for label, seconds in runs.items():
        if label != "serial":
            n = int(label.split("_")[1])
            out[f"speedup_{n}"] = runs["serial"] / seconds
    for label, seconds in runs.items():
        # share of the run's worker time spent inside tasks: 1 - overhead (start, scheduling)
        n = 1 if label == "serial" else int(label.split("_")[1])
        out[f"busy_fraction_{label}"] = task_s[label] / (n * seconds)
    if "workers_1" in runs and "workers_2" in runs:
        out["efficiency_2"] = runs["workers_1"] / (2.0 * runs["workers_2"])
    print(json.dumps(out))


if __name__ == "__main__":
    main()
