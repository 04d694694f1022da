"""Profile of a preset design and of a verification: wall time, CPU time and peak memory of
every stage, printed as one JSON object (issue 24 item 1).

Design: ``design_controller(case, preset)`` (default ``luton1991`` with
``velocity-multipoint`` as shipped: every design speed and IPOPT start of the preset), then
the ``lqg-accelerometers`` preset on the same wing (its open-loop point given from the first
design, so it runs no flutter sweep of its own), then a verification of the first design's
law (``verify_controller`` at the design's verification speeds, the nonlinear march beside
the linear closed loop, and its report written to a temporary folder). Each stage is
delimited by the workflow's own progress calls (``progress(stage, done, total)``: the
open-loop flutter search, the linear models, the reduction, the synthesis, the certificate,
the closed-loop flutter search; the verification's runs; what comes before the first call
is ``setup``: the envelope feasibility, imports) and carries

- ``wall_s`` and ``cpu_s``: the CPU of this process (``time.process_time``, every thread)
  plus that of its worker processes (``--workers N``: the local dask cluster's, read from
  ``/proc`` through psutil while they live, ``getrusage(RUSAGE_CHILDREN)`` once reaped),
  and ``cores_busy = cpu_s / wall_s`` (1.0: one core busy; the machine has
  ``os.cpu_count()``); ``client_cpu_s`` is this process's part alone;
- ``peak_rss_MiB``: the largest resident set seen during the stage (``/proc/self/statm``
  sampled every 50 ms by a thread: every allocation, numpy's and CasADi/IPOPT's alike,
  and what earlier stages keep), and ``rss_growth_MiB`` over the stage's start;
  ``peak_workers_rss_MiB``: the largest sum of the worker processes' resident sets.

The workflow's own ``seconds`` (``DesignResult.seconds``) are printed beside them. The load
(``os.getloadavg``) before and after: timings on a shared machine are pessimistic, only
ratios of back-to-back runs count. ``--coarse`` (for CI): 8 x 4 panels, a wake of 4 chords,
3 bending + 2 torsion modes, 3 design speeds, 2 starts, one verification speed of 0.5 s.

    OPENBLAS_NUM_THREADS=1 python benchmarks/design.py [--coarse] [--speeds N] [--starts N]
        [--case luton1991] [--preset velocity-multipoint] [--no-lqg] [--no-verify]
        [--workers N]

``--workers N`` (issue 24 items 3, 4): the designs run on a local dask cluster of N worker
processes (``design_controller(..., executor=ExecutorOptions(workers=N))``: the speeds,
reductions, IPOPT starts and certificates as tasks), started inside each design's ``setup``
stage; 0 (default): serially in this process.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402

#: Lattice and structure of ``--coarse`` (the settings of tests/design/test_presets_on_wings.py).
COARSE = (
    "discretisation.n_span=8",
    "discretisation.n_chord=4",
    "discretisation.wake_length_chords=4",
    "structure.n_bending_modes=3",
    "structure.n_torsion_modes=2",
)
MIB = 1024.0 * 1024.0


def rss_mib() -> float:
    """Resident set of this process [MiB] (Linux ``/proc/self/statm``)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / MIB


def _children():
    import psutil

    try:
        return psutil.Process().children(recursive=True)
    except psutil.Error:
        return []


def children_cpu_s() -> float:
    """CPU seconds of this process's descendants: the live ones' (``/proc``) and the reaped
    ones' (``getrusage(RUSAGE_CHILDREN)``) [s]."""
    import resource

    import psutil

    total = 0.0
    for child in _children():
        try:
            t = child.cpu_times()
        except psutil.Error:
            continue
        total += t.user + t.system
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return total + usage.ru_utime + usage.ru_stime


def children_rss_mib() -> float:
    """Sum of the live descendants' resident sets [MiB]."""
    import psutil

    total = 0.0
    for child in _children():
        try:
            total += child.memory_info().rss / MIB
        except psutil.Error:
            continue
    return total


class StageProfile:
    """Wall, CPU and resident-memory peak per stage; the stage is named by the workflow's
    progress calls (``profile(stage, done, total)``), a new name closing the previous
    stage. A thread samples the resident set every ``interval_s``."""

    def __init__(self, interval_s: float = 0.05, label=None):
        self.stages: dict = {}
        self.label = label or (lambda name: name)
        self._name = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, args=(interval_s,), daemon=True)

    def _sample(self, interval_s: float) -> None:
        tick = 0
        while not self._stop.wait(interval_s):
            value = rss_mib()
            tick += 1
            workers = children_rss_mib() if tick % 10 == 0 else 0.0  # every 0.5 s
            with self._lock:
                if self._name is not None:
                    row = self.stages[self._name]
                    row["peak_rss_MiB"] = max(row["peak_rss_MiB"], value)
                    row["peak_workers_rss_MiB"] = max(row["peak_workers_rss_MiB"], workers)

    def _open(self, name: str) -> None:
        now, own, rss = time.perf_counter(), time.process_time(), rss_mib()
        cpu = own + children_cpu_s()
        with self._lock:
            self._close(now, cpu, own, rss)
            row = self.stages.setdefault(
                name,
                {
                    "wall_s": 0.0,
                    "cpu_s": 0.0,
                    "client_cpu_s": 0.0,
                    "peak_rss_MiB": rss,
                    "rss_growth_MiB": 0.0,
                    "peak_workers_rss_MiB": 0.0,
                },
            )
            row["_t"], row["_cpu"], row["_own"], row["_rss"] = now, cpu, own, rss
            self._name = name

    def _close(self, now: float, cpu: float, own: float, rss: float) -> None:
        if self._name is None:
            return
        row = self.stages[self._name]
        row["wall_s"] += now - row.pop("_t")
        row["cpu_s"] += cpu - row.pop("_cpu")
        row["client_cpu_s"] += own - row.pop("_own")
        row["peak_rss_MiB"] = max(row["peak_rss_MiB"], rss)
        row["rss_growth_MiB"] = max(row["rss_growth_MiB"], row["peak_rss_MiB"] - row.pop("_rss"))
        row["cores_busy"] = row["cpu_s"] / max(row["wall_s"], 1e-9)
        self._name = None

    def __call__(self, stage, done=None, total=None) -> None:
        name = self.label(str(stage))
        if name != self._name:
            self._open(name)

    def __enter__(self):
        self._thread.start()
        self._open("setup")
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        own = time.process_time()
        with self._lock:
            self._close(time.perf_counter(), own + children_cpu_s(), own, rss_mib())

    def to_json(self) -> dict:
        """Per stage, rounded: wall and CPU [s] to 10 ms, memory [MiB] to 0.1."""
        return {
            name: {
                k: round(v, 2 if k.endswith("_s") or k == "cores_busy" else 1)
                for k, v in row.items()
            }
            for name, row in self.stages.items()
        }


def profiled_design(case, spec, workers: int = 0) -> tuple:
    """``(DesignResult, profile, wall_s)`` of one design (on ``workers`` local processes)."""
    from aeroservo.sweeps import ExecutorOptions
    from aeroservo.workflows import design_controller

    executor = ExecutorOptions(workers=workers, dashboard=False) if workers else None
    t0 = time.perf_counter()
    with StageProfile() as profile:
        result = design_controller(case, spec, progress=profile, executor=executor)
    return result, profile, time.perf_counter() - t0


def design_summary(result, profile, wall_s: float) -> dict:
    """A design's stages and its headline numbers."""
    summary = result.to_json()
    keys = (
        "min_damping_ratio",
        "flutter_branch_min_damping_ratio",
        "gain_margin_db",
        "phase_margin_deg",
        "closed_loop_flutter_speed_m_s",
        "verdict",
    )
    starts = getattr(result.synthesis, "starts", None) or []
    return {
        "design_speeds_m_s": [round(float(v), 3) for v in result.design_speeds_m_s],
        "total_s": round(wall_s, 2),
        # what stands in the way: each IPOPT start's wall time [s], the models' orders
        "ipopt_start_s": [round(float(r.get("seconds", math.nan)), 2) for r in starts],
        "ipopt_iterations": [r.get("ipopt_iterations") for r in starts],
        "ipopt_converged": [r.get("converged") for r in starts],
        # the start returned and why (the synthesis's own account)
        "synthesis_solver": {
            k: v
            for k, v in (getattr(result.synthesis, "solver", None) or {}).items()
            if k != "stabilisation"
        },
        "full_orders": [int(r.full_order) for r in result.reductions],
        "reduced_orders": [int(r.order) for r in result.reductions],
        "stages": profile.to_json(),
        "workflow_seconds": {k: round(float(v), 2) for k, v in result.seconds.items()},
        **{k: summary.get(k) for k in keys},
    }


def profiled_verification(case, result, *, speeds_m_s=None, duration_s: float = 1.5) -> dict:
    """The verification of a design's law (the marches and the report) with its stages."""
    from aeroservo.report import write_report
    from aeroservo.verify import verification_report, verify_controller

    speeds = list(speeds_m_s if speeds_m_s is not None else result.verification_speeds_m_s)
    trim = result.spec.trim
    t0 = time.perf_counter()

    def label(name: str) -> str:
        return name if name in ("setup", "report") else "marches"

    alpha_rad = None if trim.alpha_deg is None else math.radians(trim.alpha_deg)
    flown = {"speeds_m_s": speeds, "trim_lift_N": trim.lift_N, "alpha_rad": alpha_rad}
    flown["require_decay_m_s"] = result.closed_loop_flutter_speed_m_s
    with StageProfile(label=label) as profile, tempfile.TemporaryDirectory() as out:
        verification = verify_controller(
            case, result.law, duration_s=duration_s, out_dir=out, progress=profile, **flown
        )
        profile("report")
        write_report(verification_report(verification, controller=result.law), out)
    return {
        "speeds_m_s": [float(v) for v in speeds],
        "duration_s": duration_s,
        "total_s": round(time.perf_counter() - t0, 2),
        "stages": profile.to_json(),
        "all_passed": verification.all_passed,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="luton1991")
    parser.add_argument("--preset", default="velocity-multipoint")
    parser.add_argument("--coarse", action="store_true", help="CI size (module notes)")
    parser.add_argument("--speeds", type=int, default=None, help="design speeds (preset's)")
    parser.add_argument("--starts", type=int, default=None, help="IPOPT starts (preset's)")
    parser.add_argument("--no-lqg", action="store_true")
    parser.add_argument("--no-verify", action="store_true")
    parser.add_argument("--workers", type=int, default=0, help="local worker processes")
    args = parser.parse_args()

    import aeroservo
    from aeroservo.config import load_case
    from aeroservo.design import load_spec

    load_before = os.getloadavg()
    case = load_case(args.case, list(COARSE) if args.coarse else [])
    spec = load_spec(args.preset)
    speeds = args.speeds if args.speeds is not None else (3 if args.coarse else None)
    starts = args.starts if args.starts is not None else (2 if args.coarse else None)
    update = {}
    if speeds is not None:
        update["speeds"] = spec.speeds.model_copy(update={"count": speeds})
    if starts is not None and hasattr(spec, "objective"):
        update["objective"] = spec.objective.model_copy(update={"n_starts": starts})
    spec = spec.model_copy(update=update)
    result, profile, wall_s = profiled_design(case, spec, args.workers)
    out = {
        "package": os.path.dirname(aeroservo.__file__),
        "case": args.case,
        "coarse": args.coarse,
        "cpu_count": os.cpu_count(),
        "workers": args.workers,
        "design": {"preset": args.preset, **design_summary(result, profile, wall_s)},
    }
    if not args.no_lqg:
        lqg_spec = load_spec("lqg-accelerometers")
        first = result.certificates[0]
        known = {
            "open_loop_flutter_m_s": result.open_loop_flutter_speed_m_s,
            "open_loop_flutter_frequency_rad_s": first.flutter_branch_frequency_rad_s,
        }
        lqg_spec = lqg_spec.model_copy(update={"speeds": lqg_spec.speeds.model_copy(update=known)})
        out["lqg"] = {
            "preset": "lqg-accelerometers",
            **design_summary(*profiled_design(case, lqg_spec, args.workers)),
        }
    if not args.no_verify:
        speeds_v = [result.verification_speeds_m_s[0]] if args.coarse else None
        try:
            out["verification"] = profiled_verification(
                case, result, speeds_m_s=speeds_v, duration_s=0.5 if args.coarse else 1.5
            )
        except Exception as error:  # a profile reports the stage that failed, and goes on
            out["verification"] = {"error": f"{type(error).__name__}: {error}"}
    out["load_average"] = {"before": load_before, "after": os.getloadavg()}
    print(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    main()
