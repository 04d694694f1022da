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
    .venv/bin/python benchmarks/sweep_scaling.py --probe
    .venv/bin/python benchmarks/sweep_scaling.py --single [--workers 2]

``--single`` times one UVLM flutter sweep of the case's own lattice (9 speeds 50:130:10 m/s
at 1.2 deg, bisected to 0.5 m/s) serially and with its speeds on N local workers
(``flutter_sweep(..., executor=...)``), and checks the results are identical; the bisection
rounds are sequential, which bounds this speed-up (Amdahl), unlike a grid of sweeps.

``--probe`` measures what limits the 2-worker speed-up instead: each kernel is timed in one
process alone and in two processes at once (started together at a barrier, every process
single-threaded, as a worker is): a pure-Python loop (the core itself, nothing from memory),
a 128 x 128 matrix product loop (floating point in cache), a triad over 64 MB arrays (memory
bandwidth) and one UVLM flutter point of the case's lattice (``analyse_speed`` at 90 m/s,
the real task). ``slowdown`` = time with both running / time alone: 1.0 means two independent
cores; ``cpu_slowdown`` the same in CPU time, which other jobs taking turns on the cores do
not inflate (a loaded machine still shows the hardware's share). It also reads the thread
settings inside two local dask workers (``NUMBA_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``,
numba's thread count), which must give workers x threads <= cores.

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


def _kernel(name: str):
    """A callable doing about a second or more of one kind of work, single-threaded."""
    import numpy as np

    if name == "python_loop":

        def run():
            total = 0
            for i in range(20_000_000):
                total += i & 7
            return total

    elif name == "matmul_128":
        a = np.random.default_rng(0).standard_normal((128, 128))

        def run():
            b = a
            for _ in range(4000):
                b = a @ b
                b *= 1.0 / np.abs(b).max()
            return float(b[0, 0])

    elif name == "triad_64MB":
        b = np.ones(8_000_000)
        c = np.ones(8_000_000)
        out = np.empty_like(b)

        def run():
            for _ in range(60):
                np.multiply(c, 1.5, out=out)
                np.add(out, b, out=out)
            return float(out[0])

    elif name == "uvlm_point":
        from aeroservo.aeroelastic.flutter import SpeedTask, analyse_speed
        from aeroservo.config import case_to_toml, load_case

        task = SpeedTask(
            case_toml=case_to_toml(load_case("luton1991")), speed_m_s=90.0, alpha_rad=0.021
        )

        def run():
            return analyse_speed(task).reason

    else:  # pragma: no cover
        raise ValueError(name)
    return run


def _timed(args) -> float:
    name, barrier = args
    run = _kernel(name)
    run()  # warm: imports, numba caches, page faults
    barrier.wait()
    t0, c0 = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - t0, time.process_time() - c0


def _worker_threads() -> dict:
    import numba

    return {
        "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS"),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        "numba_threads": numba.get_num_threads(),
    }


def single(workers: list[int]) -> dict:
    """One flutter sweep, serial and with its speeds on local workers (see the notes)."""
    import dataclasses

    import numpy as np

    from aeroservo.aeroelastic.flutter import FlutterResult, flutter_sweep
    from aeroservo.config import load_case
    from aeroservo.sweeps import ExecutorOptions

    case = load_case("luton1991")
    speeds = np.arange(50.0, 130.1, 10.0)
    runs, results = {}, {}
    for n in [0, *workers]:
        label = "serial" if n == 0 else f"workers_{n}"
        t0 = time.perf_counter()
        results[label] = flutter_sweep(
            case,
            speeds,
            alpha_rad=math.radians(1.2),
            speed_tol_m_s=0.5,
            executor=ExecutorOptions(workers=n, dashboard=False),
        )
        runs[label] = time.perf_counter() - t0
        print(label, f"{runs[label]:.1f} s", results[label].flutter_speed_m_s, flush=True)
    ref = results["serial"]
    identical = all(
        np.array_equal(getattr(r, f.name), getattr(ref, f.name), equal_nan=True)
        if isinstance(getattr(ref, f.name), np.ndarray)
        else getattr(r, f.name) == getattr(ref, f.name)
        for r in results.values()
        for f in dataclasses.fields(FlutterResult)
        if f.name != "seconds"
    )
    out = {
        "single_sweep": True,
        "n_speeds": int(speeds.size),
        "n_linearisations": ref.n_linearisations,
        "cores": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "seconds": runs,
        "identical": identical,
    }
    for label, seconds in runs.items():
        if label != "serial":
            out[f"speedup_{label.split('_')[1]}"] = runs["serial"] / seconds
    return out


def probe() -> dict:
    """Per-task slowdown when both cores compute, per kind of work (see the module notes)."""
    import multiprocessing

    from aeroservo.sweeps import ExecutorOptions, available_cores

    with ExecutorOptions(workers=2, dashboard=False).session() as session:
        threads = list(session.client.run(_worker_threads).values())
    ctx = multiprocessing.get_context("spawn")
    kernels = {}
    for name in ("python_loop", "matmul_128", "triad_64MB", "uvlm_point"):
        row = {}
        for n in (1, 2):
            manager = ctx.Manager()
            barrier = manager.Barrier(n)
            with ctx.Pool(n) as pool:
                times = pool.map(_timed, [(name, barrier)] * n)
            manager.shutdown()
            row[f"seconds_{n}"] = [t[0] for t in times]
            row[f"cpu_seconds_{n}"] = [t[1] for t in times]
        row["slowdown"] = (sum(row["seconds_2"]) / 2) / row["seconds_1"][0]
        # CPU time: the work itself, so a slowdown here is the hardware's (shared caches,
        # memory bandwidth, a shared physical core), not other jobs taking turns on the core
        row["cpu_slowdown"] = (sum(row["cpu_seconds_2"]) / 2) / row["cpu_seconds_1"][0]
        kernels[name] = row
        print(name, row, flush=True)
    return {
        "cores": available_cores(),
        "load_average_1min": os.getloadavg()[0],
        "worker_threads": threads,
        "kernels": kernels,
    }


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
    parser.add_argument("--probe", action="store_true", help="measure the per-task slowdown")
    parser.add_argument("--single", action="store_true", help="one flutter sweep's speeds")
    args = parser.parse_args()
    if args.probe:
        print(json.dumps(probe()))
        return
    if args.single:
        print(json.dumps(single([int(w) for w in args.workers.split(",") if int(w) > 0])))
        return

    import xarray as xr

    from aeroservo.sweeps import ExecutorOptions, available_cores, parts_dir, run_sweep

    analysis, overrides = _analysis(args.method, args.lattice)
    runs, task_s, task_cpu_s, datasets = {}, {}, {}, {}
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
        task_cpu_s[label] = sum(p.get("cpu_seconds", math.nan) for p in parts)
        datasets[label] = result.dataset
        print(
            f"{label}: {runs[label]:.1f} s, tasks {task_s[label]:.1f} s "
            f"(CPU {task_cpu_s[label]:.1f} s) "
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
        "task_cpu_seconds_sum": task_cpu_s,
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
