"""Time a 25-speed UVLM flutter sweep (40:160:5 m/s) of luton1991 at the default mesh.

Every speed re-solves the static equilibrium and builds the frozen-wake linear model; the
flutter speed is then bisected to 0.1 m/s (re-linearising). Prints per-speed figures and, on
the last line, a JSON object with ``total_s`` and ``n_speeds``. Target: under 2 minutes on
the 2-core development machine.

    .venv/bin/python benchmarks/flutter_sweep.py [--trim-lift-N 7640 | --alpha-deg A]

Default: trimmed at every speed to a constant lift of 7640 N (the static lift at 100 m/s,
1.2 deg; thesis 5.3), which keeps an equilibrium within the model's range (tip bending
< 50 %) at all 25 speeds, so every speed is linearised; a fixed angle leaves the range at
the high speeds (e.g. 0.6 deg: beyond 145 m/s) and those speeds cost nothing.
"""

from __future__ import annotations

import os

# One BLAS thread: the work is many small dense operations (see aeroservo.linear.linearize).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alpha-deg", type=float, default=None, help="fixed root angle [deg]")
    parser.add_argument("--trim-lift-N", type=float, default=7640.0, help="trim lift [N]")
    parser.add_argument("--speeds", default="40:160:5", help="start:stop:step [m/s]")
    args = parser.parse_args()

    from aeroservo.aeroelastic.flutter import flutter_sweep, parse_speeds

    speeds = parse_speeds(args.speeds)
    marks = [time.perf_counter()]

    def progress(done, total):
        marks.append(time.perf_counter())
        print(
            f"speed {done:2d}/{total}: {speeds[done - 1]:6.1f} m/s  {marks[-1] - marks[-2]:5.2f} s",
            flush=True,
        )

    t0 = time.perf_counter()
    if args.alpha_deg is not None:
        kwargs = {"alpha_rad": math.radians(args.alpha_deg)}
    else:
        kwargs = {"trim_lift_N": args.trim_lift_N, "alpha_rad": math.radians(1.2)}
    result = flutter_sweep("luton1991", speeds, progress=progress, **kwargs)
    total = time.perf_counter() - t0
    sweep_s = marks[-1] - marks[0]
    print(
        f"sweep {sweep_s:.1f} s ({sweep_s / speeds.size:.2f} s per speed), "
        f"refinement {total - sweep_s:.1f} s, {result.n_linearisations} linearisations"
    )
    print(
        f"flutter {result.flutter_speed_m_s} m/s at {result.flutter_frequency_rad_s} rad/s; "
        f"divergence {result.divergence_speed_m_s}"
    )
    zeta = result.damping_ratio
    for v, row, a in zip(speeds, zeta, result.alpha_rad, strict=True):
        print(
            f"  {v:6.1f} m/s  min damping ratio {np.min(row):+.4f}  alpha {math.degrees(a):.3f} deg"
        )
    print(
        json.dumps(
            {
                "total_s": round(total, 2),
                "n_speeds": int(speeds.size),
                "flutter_speed_m_s": result.flutter_speed_m_s,
                "n_linearisations": result.n_linearisations,
            }
        )
    )


if __name__ == "__main__":
    main()
