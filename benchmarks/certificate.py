"""Cost of one full-order certificate (``certify_law`` on a default-mesh design plant).

The thesis wing (``luton1991``, default mesh, about 1100 states per design plant) at the
demo's four design speeds (60 m/s to 1.6 x the open-loop flutter speed 81.2 m/s, the spec's
trim), linearised once; then the certificate of a law on every plant, ``--repeats`` times.
The law is the demo's two-gain velocity law (its gain schedule, rounded to 4 digits, as
``make demo`` designed it on 2026-12-25), or any controller file given with
``--controller`` (for instance the demo's LQG, ``demo/lqg/controller.json``).

Printed: one JSON object with the median, minimum and every run's seconds per certificate
(a run's total over the plants divided by their number; and the median CPU seconds, a
better guide to the idle cost on a loaded machine), the seconds of one dense closed-loop
eigen-decomposition (``closed_loop_eig_s``: what a certificate costs at least while its
eigenvalues are dense), the frequency-response work per certificate
(``response_evaluations_per_certificate``: calls, frequencies, one-frequency calls of the
searches; counted on one more, untimed, run), each certificate's numbers and
``eigenvalue_method`` (so a change of the code that moves them shows), the machine's load
(``os.getloadavg``) before and after, and which ``aeroservo`` package ran (run from a
worktree's root, or with ``PYTHONPATH`` set to it, to time that worktree's code). Timings
on a shared machine are pessimistic; only ratios of back-to-back runs count.

    OPENBLAS_NUM_THREADS=1 python benchmarks/certificate.py [--repeats 5] [--controller FILE]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

#: The demo's open-loop flutter point (README, docs/design.md): given, so no sweep runs.
FLUTTER_M_S, FLUTTER_RAD_S = 81.215, 19.1986
#: The demo's two-gain law (controller.json of ``make demo``, 2026-12-25): gains
#: [rad/(m/s), s] on (bending velocity, twist rate) at the schedule's ends, linear between.
SCHEDULE_M_S = (60.0, 129.944)
SCHEDULE_GAINS = ((0.015864, 0.15957), (-0.00057339, 0.022302))


def demo_law():
    """The demo's two-gain velocity law, scheduled linearly in speed."""
    from aeroservo.controllers import StaticOutputFeedback

    gains = np.array(SCHEDULE_GAINS)
    return StaticOutputFeedback(
        sensors=("bending_velocity_m_s", "twist_rate_rad_s"),
        gains=gains[:1],
        schedule_speeds_m_s=np.array(SCHEDULE_M_S),
        schedule_gains=gains,
    )


def plants_for(law, count: int):
    """The design plants of the velocity-multipoint spec at ``count`` speeds, with the law's
    sensors (one linearisation per speed)."""
    from aeroservo.config import load_case
    from aeroservo.design import load_spec
    from aeroservo.workflows.stages import OpenLoopFlutter, design_plants, design_speeds

    case = load_case("luton1991")
    spec = load_spec("velocity-multipoint")
    spec = spec.model_copy(
        update={
            "sensors": list(law.sensors),
            "speeds": spec.speeds.model_copy(update={"count": count}),
        }
    )
    open_loop = OpenLoopFlutter(FLUTTER_M_S, FLUTTER_RAD_S)
    return case, design_plants(case, spec, design_speeds(spec, open_loop), open_loop)


def eigen_floor(case, law, plants) -> dict:
    """Wall and CPU seconds of one dense eigen-decomposition (values and vectors) of the last
    plant's closed loop: the part of a certificate that the frequency-domain work does not
    touch."""
    from aeroservo.controllers import close_loop

    model, full = plants.models[-1], plants.plants[-1]
    loop = close_loop(
        model.system, law, speed_m_s=full.speed_m_s, actuator=plants.options.actuator()
    )
    A = np.asarray(loop.A)
    t0, c0 = time.perf_counter(), time.process_time()
    np.linalg.eig(A)
    return {"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, "n": A.shape[0]}


def evaluation_counts(case, law, plants) -> dict:
    """Frequency-response work of one more certificate per plant (after the timed runs):
    ``evaluate`` calls of the plants' responses, the frequencies they were asked for, and
    the calls for one frequency (the searches'), each per certificate."""
    from aeroservo.lti import frequency
    from aeroservo.workflows.stages import certify_law

    counts = {"calls": 0, "frequencies": 0, "single_frequency_calls": 0}
    originals = {cls: cls.evaluate for cls in (frequency.ChainResponse, frequency.SchurResponse)}

    def counting(original):
        def evaluate(self, omega_rad_s, with_phase=True):
            n = np.atleast_1d(omega_rad_s).size
            counts["calls"] += 1
            counts["frequencies"] += n
            counts["single_frequency_calls"] += n == 1
            return original(self, omega_rad_s, with_phase)

        return evaluate

    try:
        for cls, original in originals.items():
            cls.evaluate = counting(original)
        certify_law(case, law, plants)
    finally:
        for cls, original in originals.items():
            cls.evaluate = original
    return {k: v / len(plants.plants) for k, v in counts.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--speeds", type=int, default=4, help="design speeds (plants)")
    parser.add_argument("--controller", default=None, help="a controller file (default: demo)")
    args = parser.parse_args()

    import aeroservo
    from aeroservo.workflows.stages import certify_law

    if args.controller:
        from aeroservo.controllers.files import load_controller

        law = load_controller(args.controller)
    else:
        law = demo_law()
    load_before = os.getloadavg()
    case, plants = plants_for(law, args.speeds)
    certify_law(case, law, plants)  # warm-up: numba kernels loaded, caches filled
    runs, cpu = [], []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        certification = certify_law(case, law, plants)
        runs.append((time.perf_counter() - t0) / len(plants.plants))
        cpu.append((time.process_time() - c0) / len(plants.plants))
    floor = eigen_floor(case, law, plants)
    evaluations = evaluation_counts(case, law, plants)
    numbers = []
    for cert in certification.certificates:
        j = cert.to_json()
        j.pop("aeroelastic_modes")
        j["eigenvalue_method"] = getattr(cert, "eigenvalue_method", "dense")
        numbers.append(j)
    print(
        json.dumps(
            {
                "package": os.path.dirname(aeroservo.__file__),
                "python": sys.version.split()[0],
                "n_states": [int(p.system.nstates) for p in plants.plants],
                "speeds_m_s": [float(v) for v in plants.speeds_m_s],
                "certificate_s": {
                    "median": statistics.median(runs),
                    "min": min(runs),
                    "runs": runs,
                    "cpu_median": statistics.median(cpu),
                },
                "closed_loop_eig_s": floor,
                "response_evaluations_per_certificate": evaluations,
                "load_average": {"before": load_before, "after": os.getloadavg()},
                "certificates": numbers,
            },
            indent=1,
            default=str,
        )
    )


if __name__ == "__main__":
    main()
