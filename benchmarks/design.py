"""Time a 10-speed multi-point two-gain design with 10 starts, and an LQG design.

Design: ``design_controller("luton1991", velocity-multipoint)`` with 10 design speeds
(60 m/s to 1.6 x the open-loop flutter speed) and 10 IPOPT starts, stage by stage (the
open-loop flutter sweep, the linearisations, the reductions, the synthesis, the full-order
certificates). LQG: at 0.8 x the flutter speed, the design plant on the accelerometers and
the root bending moment, its reduction, ``lqg_design`` and the full-order certificate.
Prints one JSON object. Timings on the shared 2-core machine are pessimistic.

    .venv/bin/python benchmarks/design.py [--speeds 10] [--starts 10]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=10)
    parser.add_argument("--starts", type=int, default=10)
    args = parser.parse_args()

    from aeroservo import signals
    from aeroservo.config import load_case
    from aeroservo.controllers import Actuator
    from aeroservo.design import certify, design_plant, load_spec, lqg_design, reduce_plant
    from aeroservo.linear.linearize import linearize
    from aeroservo.workflows import design_controller

    case = load_case("luton1991")
    spec = load_spec("velocity-multipoint")
    spec = spec.model_copy(
        update={
            "speeds": spec.speeds.model_copy(update={"count": args.speeds}),
            "objective": spec.objective.model_copy(update={"n_starts": args.starts}),
        }
    )
    t0 = time.perf_counter()
    result = design_controller(case, spec)
    design_s = time.perf_counter() - t0
    summary = result.to_json()

    v_lqg = 0.8 * result.open_loop_flutter_speed_m_s
    t1 = time.perf_counter()
    model = linearize(case, speed_m_s=v_lqg, trim_lift_N=spec.trim.lift_N, alpha_rad=0.03)
    t_lin = time.perf_counter() - t1
    sensors = (*signals.ACCELERATION_SENSORS, signals.ROOT_BENDING_MOMENT)
    mx = math.radians(case.aileron.max_deflection_deg)
    mr = math.radians(case.aileron.max_rate_deg_s)
    full = design_plant(
        model.system,
        sensors,
        {signals.TIP_TWIST: math.radians(1.0)},
        max_deflection_rad=mx,
        max_rate_rad_s=mr,
        actuator=Actuator(max_deflection_rad=mx, max_rate_rad_s=mr),
        speed_m_s=v_lqg,
    )
    t2 = time.perf_counter()
    red = reduce_plant(full, hankel_tol=1e-2)
    t3 = time.perf_counter()
    lqg = lqg_design(red.plant, [0.05, 0.5, 50.0])
    t4 = time.perf_counter()
    # the reduced-order compensator on the full plant: its states are the reduced plant's
    cert = certify(full, lqg.controller)
    t5 = time.perf_counter()
    print(
        json.dumps(
            {
                "design": {
                    "n_speeds": args.speeds,
                    "n_starts": args.starts,
                    "total_s": design_s,
                    "stages_s": result.seconds,
                    "gains": summary["gains"],
                    "flutter_branch_min_damping_ratio": summary["flutter_branch_min_damping_ratio"],
                    "min_damping_ratio": summary["min_damping_ratio"],
                    "gain_margin_db": summary["gain_margin_db"],
                    "phase_margin_deg": summary["phase_margin_deg"],
                },
                "lqg": {
                    "speed_m_s": v_lqg,
                    "linearise_s": t_lin,
                    "reduce_s": t3 - t2,
                    "order": red.order,
                    "lqg_design_s": t4 - t3,
                    "certificate_s": t5 - t4,
                    "stable_on_full_order": cert.stable,
                    "min_damping_ratio": cert.min_damping_ratio,
                },
            },
            default=str,
        )
    )


if __name__ == "__main__":
    main()
