"""Cost of the Monte Carlo clearance (``aeroservo.verify.monte_carlo``) at the default lattice.

The thesis wing (``luton1991``, default mesh, trimmed to the case's lift) with the demo's
two-gain velocity law (``benchmarks/certificate.py``'s ``demo_law``), certified at the
velocity-multipoint spec's design speeds (60 m/s to 1.6 x the open-loop flutter speed), over
the documented default uncertainty (EI, GJ +-10 %, mass +-5 %, actuator lag 0-20 ms, sensor
delay 0-1 step). Printed as one JSON object:

- ``model_s``: per speed, the seconds of a perturbed model by structural re-assembly on the
  nominal aerodynamics, and by a full re-linearisation of the perturbed case (its own
  trim), median over ``--probes`` samples, with the ratio;
- ``sample_s``: one whole sample (models and certificates at every speed), both ways;
- ``run``: ``--samples`` samples on ``--workers`` local dask workers (structural reuse, the
  worst-case search with ``--starts`` starts), wall seconds, seconds per sample, and two
  projections to 200 samples (stated as projections): ``(wall - search) / samples x 200``
  at this load, and ``median sample CPU x 200 / workers``, what two idle cores would take;
- the cleared fraction, its Wilson interval and the worst point;
- the machine's load before and after (a shared machine: only ratios of back-to-back runs
  count).

Each sample's check is the envelope certificate (``certify_envelope_sample``) over the
demo's default envelope (``--envelope``, default 60 m/s to 1.15 x the top design speed, the
CS 25.629 widening), the design speeds on its grid, against the velocity-multipoint spec's
requirements (``EnvelopeRequirements.from_spec``, what ``--envelope`` reads from a design
record); ``--speeds-only`` certifies at the design speeds only (the previous check). The run
adds ``points_per_sample`` (certified speeds: grid, refinements, bisections) and
``cpu_s_per_point``; ``nominal_linearisations`` per sample (the nominal speeds a sample had
to linearise itself: neither in its worker nor in the work folder's store) and the CPU of
the samples that linearised nothing (``steady_sample_cpu_s_median``: what the 200-sample
run costs per sample once the store holds the speeds the samples share), with the
projection ``(steady median x 200 + the store's linearisations x their median) / workers``.
``--work-dir`` keeps the samples and the nominal store (a fresh folder measures the
store's filling too); ``--no-track`` certifies every point's eigenvalues by Arnoldi (the
reference for the continuation's speed-up).

    OPENBLAS_NUM_THREADS=1 python benchmarks/monte_carlo.py [--samples 20] [--workers 2]
        [--probes 2] [--starts 1] [--coarse] [--envelope VMIN:VMAX | --speeds-only]
        [--work-dir DIR] [--no-track]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

COARSE = ("discretisation.n_chord=2", "discretisation.n_span=8", "aero.shed_placement=thesis")


def _demo_law():
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from certificate import FLUTTER_M_S, FLUTTER_RAD_S, demo_law  # benchmarks/certificate.py

    return demo_law(), FLUTTER_M_S, FLUTTER_RAD_S


def design_speeds_m_s(flutter_m_s: float, flutter_rad_s: float) -> list[float]:
    """The velocity-multipoint spec's design speeds for the given open-loop flutter point."""
    from aeroservo.design import load_spec
    from aeroservo.workflows.stages import OpenLoopFlutter, design_speeds

    open_loop = OpenLoopFlutter(flutter_m_s, flutter_rad_s)
    spec = load_spec("velocity-multipoint")
    return [float(v) for v in design_speeds(spec, open_loop).speeds_m_s]


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def probe_models(case, law, speeds, declaration, n_probes: int) -> dict:
    """Seconds per model (re-assembly vs full re-linearisation) and per whole sample."""
    from aeroservo.verify.monte_carlo import NominalAero, PerturbedModels, certify_at_speeds

    nominal = NominalAero(case, {"trim_lift_N": float(case.flight.trim_lift_N)})
    for v in speeds:
        nominal.at(v)  # the nominal aerodynamics, once (what each worker keeps)
    structural = [
        {k: s[k] for k in s if k.endswith("_factor")} for s in declaration.sample(n_probes)
    ]
    out = {"reuse": [], "full": [], "sample_reuse": [], "sample_full": []}
    for params in structural:
        for key, reuse in (("reuse", True), ("full", False)):
            models = PerturbedModels(case, params, nominal, reuse=reuse)
            for v in speeds:
                out[key].append(_timed(lambda v=v, m=models: m(v))[1])
            _, seconds = _timed(lambda m=models: certify_at_speeds(case, law, m, speeds_m_s=speeds))
            out[f"sample_{key}"].append(seconds)
    med = {k: statistics.median(v) for k, v in out.items()}
    return {
        "model_s": {
            "reuse": med["reuse"],
            "full_relinearisation": med["full"],
            "ratio": med["full"] / med["reuse"],
        },
        "sample_s": {
            "reuse": med["sample_reuse"],
            "full_relinearisation": med["sample_full"],
            "ratio": med["sample_full"] / med["sample_reuse"],
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--probes", type=int, default=2)
    parser.add_argument("--starts", type=int, default=1)
    parser.add_argument("--evaluations", type=int, default=8)
    parser.add_argument("--coarse", action="store_true", help="the 8 x 2 lattice (CI)")
    parser.add_argument("--work-dir", default=None)
    parser.add_argument("--envelope", default=None, help="VMIN:VMAX [m/s] of each sample")
    parser.add_argument("--speeds-only", action="store_true", help="the design speeds only")
    parser.add_argument("--no-track", action="store_true", help="Arnoldi at every point")
    args = parser.parse_args()

    import aeroservo
    from aeroservo.config import load_case
    from aeroservo.design import load_spec
    from aeroservo.sweeps.executor import ExecutorOptions
    from aeroservo.verify.envelope import CS25_WIDENING, EnvelopeRequirements
    from aeroservo.verify.monte_carlo import certify_envelope_sample, monte_carlo_clearance
    from aeroservo.verify.uncertainty import UncertaintyDeclaration

    load_before = os.getloadavg()
    case = load_case("luton1991", list(COARSE) if args.coarse else [])
    law, flutter_m_s, flutter_rad_s = _demo_law()
    speeds = design_speeds_m_s(flutter_m_s, flutter_rad_s)
    declaration = UncertaintyDeclaration.default(seed=20)
    probes = probe_models(case, law, speeds, declaration, args.probes) if args.probes else {}
    print(json.dumps(probes), file=sys.stderr, flush=True)
    envelope = None
    if not args.speeds_only:
        envelope = (
            tuple(float(v) for v in args.envelope.split(":"))
            if args.envelope
            else (min(speeds), round(CS25_WIDENING * max(speeds), 1))
        )
    check = None
    if envelope and args.no_track:
        import functools

        check = functools.partial(
            certify_envelope_sample,
            v_min_m_s=envelope[0],
            v_max_m_s=envelope[1],
            design_speeds_m_s=tuple(speeds),
            track_spectrum=False,
        )
    t0 = time.perf_counter()
    result = monte_carlo_clearance(
        case,
        law,
        declaration,
        n_samples=args.samples,
        speeds_m_s=speeds,
        envelope_m_s=envelope,
        check=check,
        requirements=EnvelopeRequirements.from_spec(load_spec("velocity-multipoint")),
        executor=ExecutorOptions(workers=args.workers, dashboard=False),
        worst_case_starts=args.starts,
        worst_case_evaluations=args.evaluations,
        work_dir=args.work_dir,
    )
    wall = time.perf_counter() - t0
    # the first sample of each worker also linearises the nominal wing: the median is a
    # steady-state sample's CPU time
    cpu = [s["cpu_seconds"] for s in result.samples]
    search = sum(w["seconds"] for w in result.worst_case) / max(result.n_workers, 1)
    data = result.to_json()
    points = [len(s.get("points_m_s") or ()) for s in result.samples]
    linearised = [int(s.get("nominal_linearisations", 0)) for s in result.samples]
    steady = [c for c, k in zip(cpu, linearised, strict=True) if k == 0]
    steady_median = statistics.median(steady) if steady else None
    # a sample's CPU less what it spent linearising: (its CPU - steady median) / its count
    per_linearisation = [
        (c - steady_median) / k for c, k in zip(cpu, linearised, strict=True) if k and steady
    ]
    lin_cost = statistics.median(per_linearisation) if per_linearisation else None
    print(
        json.dumps(
            {
                "package": os.path.dirname(aeroservo.__file__),
                "lattice": "8 x 2" if args.coarse else "default",
                "speeds_m_s": speeds,
                "envelope_m_s": envelope,
                **probes,
                "run": {
                    "samples": args.samples,
                    "workers": result.n_workers,
                    "wall_s": wall,
                    "worst_case_search_s": search,
                    "per_sample_s": (wall - search) / args.samples,
                    "projected_200_samples_s": (wall - search) / args.samples * 200,
                    "sample_task_s_median": statistics.median(s["seconds"] for s in result.samples),
                    "sample_task_cpu_s_median": statistics.median(cpu),
                    "projected_200_samples_idle_s": statistics.median(cpu)
                    * 200
                    / max(result.n_workers, 1),
                    "points_per_sample_median": statistics.median(points) if envelope else None,
                    "cpu_s_per_point_median": (
                        statistics.median(c / max(p, 1) for c, p in zip(cpu, points, strict=True))
                        if envelope
                        else None
                    ),
                    "sample_cpu_s": cpu,
                    "nominal_linearisations": linearised,
                    "track_spectrum": not args.no_track,
                    "steady_sample_cpu_s_median": steady_median,
                    "steady_samples": len(steady),
                    "cpu_s_per_linearisation_estimate": lin_cost,
                    "projected_200_samples_steady_s": (
                        (steady_median * 200 + sum(linearised) * lin_cost)
                        / max(result.n_workers, 1)
                        if steady_median is not None and lin_cost is not None
                        else None
                    ),
                },
                "cleared_fraction": data["cleared_fraction"],
                "confidence_interval": data["confidence_interval"],
                "worst": data["worst"],
                "load_average": {"before": load_before, "after": os.getloadavg()},
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
