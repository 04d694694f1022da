"""Cost of one linearisation and its aeroelastic eigenvalues, per stage, against the lattice.

The thesis wing (``luton1991``) at 100 m/s, 1.2 deg, with a 10-chord wake
(``discretisation.wake_length_chords = 10``), at 4 x 16, 8 x 24 and 16 x 32 panels
(n_chord x n_span). Each lattice runs in a fresh subprocess (so its peak resident memory is
its own) after a warm-up linearisation of a 2 x 4 lattice (numba compilation excluded). The
stages are those of :func:`aeroservo.linear.linearize.linearize` (its ``profiler`` hook):
static equilibrium, developed wake, wake influence, circulation columns, geometric
finite-difference columns, output equation, assembly; then the eigenvalues
(``LinearModel.eigen``).

With ``--repeats N`` each lattice runs N times (each in its own subprocess) and every
figure is the median over the runs (the runs' totals and load averages are listed too): on a
machine shared with other jobs, a single run measures the neighbours as much as the code.

Printed: one JSON object with, per lattice, each stage's seconds and traced peak memory
(tracemalloc: Python and numpy allocations while the stage ran) and CPU seconds (the
process's, all threads: on a loaded machine a better guide to the idle cost than the wall
clock), the process's peak RSS,
and per stage the growth exponent ``p`` of a least-squares fit ``seconds ~ n_states^p``
over the lattices run; plus the machine's load (``os.getloadavg``) before and after —
timings on a loaded machine are pessimistic.

Usage::

    python benchmarks/linearize_scaling.py            # 4x16 and 8x24 (CI-friendly)
    python benchmarks/linearize_scaling.py --all      # and 16x32
    python benchmarks/linearize_scaling.py --lattice 4x16 --no-tracemalloc
    python benchmarks/linearize_scaling.py --lattice 16x32 --no-tracemalloc --repeats 3
    python benchmarks/linearize_scaling.py --lattice 16x32 --no-tracemalloc --wake-far-field 0

The wake's kernel is the case's ``aero.wake_far_field_opening_angle``: its default
``"auto"`` runs the treecode of :mod:`aeroservo.aero.wake_far_field` for wakes of at least
``AUTO_MIN_WAKE_RINGS`` rings (the 16 x 32 lattice's 7 680), the exact kernel for the
smaller ones (docs/linear-models.md, "The treecode as a case setting").
``--wake-far-field THETA`` overrides it (0: the exact kernel everywhere); each result names
the kernel that ran (``wake_kernel``, ``wake_far_field_opening_angle``). The JSON names the
``aeroservo`` package that ran: run from a worktree with ``PYTHONPATH`` set to it, or the
installed (main) package is timed.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc

SMALL = ("4x16", "8x24")
ALL = SMALL + ("16x32",)
SPEED_M_S = 100.0
ALPHA_DEG = 1.2
WAKE_CHORDS = 10.0


class StageProfiler:
    """Times each stage and records the traced peak memory while it ran."""

    def __init__(self, trace_memory: bool):
        self.trace = trace_memory
        self.stages: dict[str, dict] = {}

    @contextlib.contextmanager
    def stage(self, name: str):
        if self.trace:
            tracemalloc.reset_peak()
        t0 = time.perf_counter()
        c0 = time.process_time()
        try:
            yield
        finally:
            dt = time.perf_counter() - t0
            entry = {"seconds": dt, "cpu_s": time.process_time() - c0}
            if self.trace:
                entry["peak_MiB"] = tracemalloc.get_traced_memory()[1] / 2**20
            self.stages[name] = entry


def _case(lattice: str, wake_far_field: float | None = None):
    """The benchmark's case; ``wake_far_field`` overrides the kernel setting (0: exact)."""
    from aeroservo.config import load_case, with_overrides

    n_chord, n_span = (int(v) for v in lattice.split("x"))
    overrides = [
        f"discretisation.n_chord={n_chord}",
        f"discretisation.n_span={n_span}",
        f"discretisation.wake_length_chords={WAKE_CHORDS}",
    ]
    if wake_far_field is not None:
        overrides.append(f"aero.wake_far_field_opening_angle={wake_far_field}")
    return with_overrides(load_case("luton1991"), overrides)


def _compile_treecode() -> None:
    """Compile the treecode's kernels on a small grid (numba), outside the timed run."""
    import numpy as np

    from aeroservo.aero.wake_far_field import FarField, wake_velocity

    grid = np.random.default_rng(0).random((9, 9, 3)) + np.arange(9)[:, None, None]
    wake_velocity(grid.reshape(-1, 3), grid, np.ones((8, 8)), FarField(), symmetric=True)


def run_one(lattice: str, trace_memory: bool, wake_far_field: float | None = None) -> dict:
    """One lattice in this process (after a coarse warm-up)."""
    import aeroservo
    from aeroservo.coupled.system import wake_kernel_for_case
    from aeroservo.linear.linearize import linearize

    alpha = math.radians(ALPHA_DEG)
    case = _case(lattice, wake_far_field)
    if wake_kernel_for_case(case, SPEED_M_S)["wake_kernel"] == "treecode":
        _compile_treecode()
    warm = linearize(_case("2x4"), speed_m_s=SPEED_M_S, alpha_rad=alpha)
    warm.eigen()
    prof = StageProfiler(trace_memory)
    if trace_memory:
        tracemalloc.start()
    t0 = time.perf_counter()
    c0 = time.process_time()
    model = linearize(case, speed_m_s=SPEED_M_S, alpha_rad=alpha, profiler=prof)
    with prof.stage("eigenvalues"):
        modes = model.aeroelastic_modes()
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    if trace_memory:
        tracemalloc.stop()
    flutter = min(modes, key=lambda m: abs(m["frequency_rad_s"] - 19.0))
    return {
        "lattice": lattice,
        "aeroservo": os.path.dirname(aeroservo.__file__),
        "wake_kernel": model.operating_point["wake_kernel"],
        "wake_far_field_opening_angle": model.operating_point["wake_far_field_opening_angle"],
        "n_states": model.n_states,
        "n_wake_rows": model.layout.n_rows,
        "stages": prof.stages,
        "total_s": total,
        "total_cpu_s": cpu,
        "max_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "torsion_branch": {
            "frequency_rad_s": flutter["frequency_rad_s"],
            "damping_ratio": flutter["damping_ratio"],
        },
    }


def growth_exponents(results: list[dict]) -> dict:
    """Least-squares slope of log(seconds) against log(n_states), per stage and in total."""
    if len(results) < 2:
        return {}
    names = list(results[0]["stages"]) + ["total"]
    out = {}
    for name in names:
        xs, ys = [], []
        for r in results:
            sec = r["total_s"] if name == "total" else r["stages"].get(name, {}).get("seconds")
            if sec and sec > 0:
                xs.append(math.log(r["n_states"]))
                ys.append(math.log(sec))
        if len(xs) >= 2:
            mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
            sxx = sum((x - mx) ** 2 for x in xs)
            out[name] = (
                sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx if sxx else None
            )
    return out


def median_of_runs(runs: list[dict]) -> dict:
    """One lattice's result with every timing the median over ``runs`` (same lattice)."""
    out = dict(runs[-1])
    for key in ("total_s", "total_cpu_s", "max_rss_MiB"):
        out[key] = statistics.median(r[key] for r in runs)
    out["stages"] = {
        name: {
            field: statistics.median(r["stages"][name][field] for r in runs)
            for field in runs[0]["stages"][name]
        }
        for name in runs[0]["stages"]
    }
    out["runs_total_s"] = [r["total_s"] for r in runs]
    out["runs_load_average_1min"] = [r["load_average_1min"] for r in runs]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--all", action="store_true", help="include 16x32")
    parser.add_argument("--lattice", action="append", help="n_chord x n_span, e.g. 4x16")
    parser.add_argument("--no-tracemalloc", action="store_true", help="time without tracing")
    parser.add_argument("--repeats", type=int, default=1, help="runs per lattice (medians)")
    parser.add_argument(
        "--wake-far-field",
        type=float,
        metavar="THETA",
        help="the wake's kernel: treecode at this opening angle, 0 exact (default: the "
        "case's 'auto')",
    )
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    trace = not args.no_tracemalloc
    if args.one:
        print(json.dumps(run_one(args.one, trace, args.wake_far_field)))
        return 0
    lattices = args.lattice or (ALL if args.all else SMALL)
    load_before = os.getloadavg()
    results = []
    for lattice in lattices:
        cmd = [sys.executable, os.path.abspath(__file__), "--one", lattice]
        if not trace:
            cmd.append("--no-tracemalloc")
        if args.wake_far_field is not None:
            cmd += ["--wake-far-field", str(args.wake_far_field)]
        runs = []
        for _ in range(max(1, args.repeats)):
            done = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if done.returncode != 0:
                sys.stderr.write(done.stderr)
                return done.returncode
            runs.append(json.loads(done.stdout.strip().splitlines()[-1]))
            runs[-1]["load_average_1min"] = os.getloadavg()[0]
            kernel = runs[-1]["wake_kernel"]
            if kernel == "treecode":
                kernel += f" theta={runs[-1]['wake_far_field_opening_angle']:g}"
            print(
                f"# {lattice}: {runs[-1]['total_s']:.1f} s, wake kernel {kernel}", file=sys.stderr
            )
        results.append(median_of_runs(runs))
    print(
        json.dumps(
            {
                "case": "luton1991",
                "speed_m_s": SPEED_M_S,
                "alpha_deg": ALPHA_DEG,
                "wake_length_chords": WAKE_CHORDS,
                "cpus": os.cpu_count(),
                "load_average_before": load_before,
                "load_average_after": os.getloadavg(),
                "tracemalloc": trace,
                "repeats": max(1, args.repeats),
                "results": results,
                "growth_exponents": growth_exponents(results),
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
