"""Flutter boundary of the thesis wing (luton1991): UVLM linear models, strip theory, march.

Writes into ``studies/flutter_boundary/out/``:

* ``fixed_alpha_vg.png``, ``fixed_alpha_vomega.png`` — UVLM sweep at a fixed root angle;
* ``trim_vg.png``, ``trim_vomega.png`` — UVLM sweep trimmed to a constant lift (thesis 5.3),
  with the strip-theory p-k branches beside it;
* ``results.json`` — flutter/divergence speeds and frequencies of every method, the tables,
  and the nonlinear march's growth rates at two speeds bracketing the UVLM flutter speed.

    .venv/bin/python studies/flutter_boundary/run.py [--quick]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse speed steps (10 m/s)")
    args = parser.parse_args()
    from aeroservo.aeroelastic.flutter import flutter_sweep, march_growth_check
    from aeroservo.config import load_case
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.figures.flutter import plot_flutter

    OUT.mkdir(exist_ok=True)
    case = load_case("luton1991")
    step = 10.0 if args.quick else 5.0
    results: dict = {"case": case.name}
    t0 = time.perf_counter()

    # fixed angle: the thesis's 100 m/s case (1.2 deg)
    alpha = math.radians(1.2)
    fixed = flutter_sweep(case, np.arange(40.0, 160.0 + 1e-9, step), alpha_rad=alpha)
    plot_flutter(fixed, OUT, stem="fixed_alpha")
    results["uvlm_fixed_alpha_1p2deg"] = fixed.to_json()
    print(
        f"fixed alpha: flutter {fixed.flutter_speed_m_s} m/s, "
        f"{fixed.flutter_frequency_rad_s} rad/s ({fixed.seconds:.0f} s)",
        flush=True,
    )

    # constant lift: the static lift at 100 m/s, 1.2 deg (the thesis's speeds and angles
    # 50/5.9, 75/2.4, 100/1.2, 125/0.65 deg carry nearly the same lift)
    lift_N = solve_static(AeroelasticSystem(case, speed_m_s=100.0, alpha_rad=alpha)).lift_N
    trim = flutter_sweep(
        case, np.arange(50.0, 150.0 + 1e-9, step), trim_lift_N=lift_N, alpha_rad=alpha
    )
    pk = flutter_sweep(case, np.arange(40.0, 160.0 + 1e-9, step), method="pk")
    plot_flutter([trim, pk], OUT, stem="trim")
    results["trim_lift_N"] = lift_N
    results["uvlm_trimmed"] = trim.to_json()
    results["pk_strip_theory"] = pk.to_json()
    print(
        f"trimmed: flutter {trim.flutter_speed_m_s} m/s, {trim.flutter_frequency_rad_s} rad/s; "
        f"p-k {pk.flutter_speed_m_s} m/s, {pk.flutter_frequency_rad_s} rad/s, divergence "
        f"{pk.divergence_speed_m_s} m/s",
        flush=True,
    )

    # the nonlinear march on both sides of the fixed-angle UVLM flutter speed
    vf = fixed.flutter_speed_m_s
    bracket = [5.0 * math.floor(vf / 5.0 - 1.0), 5.0 * math.ceil(vf / 5.0 + 1.0)]
    checks = march_growth_check(case, bracket, alpha_rad=alpha, duration_s=2.0)
    for c in checks:
        k = int(np.argmin(np.abs(fixed.speeds_m_s - c["speed_m_s"])))
        b = fixed.flutter_branch
        c["linear_damping_ratio"] = float(fixed.damping_ratio[k, b])
        c["linear_frequency_rad_s"] = float(fixed.frequencies_rad_s[k, b])
    results["march_check_fixed_alpha"] = checks
    results["seconds"] = time.perf_counter() - t0
    (OUT / "results.json").write_text(json.dumps(results, indent=1))
    print(json.dumps({k: results[k] for k in ("march_check_fixed_alpha", "seconds")}, indent=1))


if __name__ == "__main__":
    main()
