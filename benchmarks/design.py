"""Time a 10-speed multi-point two-gain design with 10 starts, and an LQG design.

Design: ``design_controller("luton1991", velocity-multipoint)`` with 10 design speeds
(60 m/s to 1.6 x the open-loop flutter speed) and 10 IPOPT starts, stage by stage (the
open-loop flutter sweep, the linearisations, the reductions, the synthesis, the full-order
certificates, the closed-loop flutter search). LQG: the ``lqg-accelerometers`` preset
through the same workflow (one reduction, full-order certificates at its 7 speeds).
Prints one JSON object. Timings on the shared 2-core machine are pessimistic.

    .venv/bin/python benchmarks/design.py [--speeds 10] [--starts 10]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=10)
    parser.add_argument("--starts", type=int, default=10)
    args = parser.parse_args()

    from aeroservo.config import load_case
    from aeroservo.design import load_spec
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

    lqg_spec = load_spec("lqg-accelerometers")
    lqg_spec = lqg_spec.model_copy(
        update={
            "speeds": lqg_spec.speeds.model_copy(
                update={
                    "open_loop_flutter_m_s": result.open_loop_flutter_speed_m_s,
                    "open_loop_flutter_frequency_rad_s": summary["certificates"][0][
                        "flutter_branch_frequency_rad_s"
                    ]
                    or 19.0,
                }
            )
        }
    )
    t1 = time.perf_counter()
    lqg = design_controller(case, lqg_spec)
    lqg_s = time.perf_counter() - t1
    lqg_summary = lqg.to_json()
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
                    "closed_loop_flutter_speed_m_s": summary["closed_loop_flutter_speed_m_s"],
                },
                "lqg": {
                    "n_speeds": len(lqg_summary["design_speeds_m_s"]),
                    "total_s": lqg_s,
                    "stages_s": lqg.seconds,
                    "order": lqg.reductions[0].order,
                    "spectral_radius_max": lqg_summary["spectral_radius_max"],
                    "flutter_branch_min_damping_ratio": lqg_summary[
                        "flutter_branch_min_damping_ratio"
                    ],
                    "gain_margin_db": lqg_summary["gain_margin_db"],
                    "phase_margin_deg": lqg_summary["phase_margin_deg"],
                    "closed_loop_flutter_speed_m_s": lqg_summary["closed_loop_flutter_speed_m_s"],
                },
            },
            default=str,
        )
    )


if __name__ == "__main__":
    main()
