"""UVLM time-step benchmark (issue 3): flat rectangular wing, free wake, impulsive start.

Case (the one PteraSoftware 5.1 was timed on): chord 1 m, span 10 m, 6 x 20 panels, 50 m/s,
alpha 5 deg, free wake, 200 steps, air density 1.225 kg/m^3. "Span 10 m" is the whole wing: an
isolated wing (``root="isolated"``, both tips free, aspect ratio 10) with 20 spanwise panels
across it, shedding from the trailing edge only, as PteraSoftware's solver does; after 200
steps its wake has 200 x 20 = 4000 rings, the figure quoted for PteraSoftware. The time step is
one bound-panel chord of travel (PteraSoftware's default, and the thesis's).

Two configurations are timed:

* ``free``: every wake point convected with the full induced velocity (cost per step grows as
  the square of the wake length);
* ``accelerated`` (the headline figure): wake rows younger than ``--free-chords`` chords of
  travel (default 4) are free, older rows move with the freestream; the influence of every
  ring on the wing and on the free rows is still computed exactly, so the cost grows linearly
  with the wake length; with a truncated wake (``--growth``) it stops growing. The CL error
  against ``free`` is printed.

Per-step times are the median over ``--repeats`` runs of each step's time; the last line is a
JSON object with ``total_s``, ``ms_per_step_mean``, ``ms_per_step_last``, ``wake_rings_final``
and ``CL`` of the accelerated configuration (plus the same for ``free`` under ``free``) and
the machine's load average before and after.

Usage: ``python benchmarks/uvlm_step.py [--repeats 3] [--steps 200] [--growth]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

from aeroservo.aero import UVLM, AeroOptions, Planform

SPEED_M_S = 50.0
ALPHA_RAD = math.radians(5.0)
RHO_KG_M3 = 1.225
#: PteraSoftware 5.1 on this machine, same case, 2 threads (issue 3).
PTERA_TOTAL_S = 25.7


def planform() -> Planform:
    """Isolated flat rectangular wing, span 10 m, chord 1 m, 6 x 20 uniform panels."""
    return Planform(
        semispan_m=10.0,
        root_chord_m=1.0,
        tip_chord_m=1.0,
        elastic_axis_chord_frac=0.25,
        n_chord=6,
        n_span=20,
        root="isolated",
    )


def model(free_chords: float, wake_chords: float = 1.0e4) -> UVLM:
    """UVLM of the benchmark case with the given free-wake and total wake lengths [chords]."""
    pf = planform()
    options = AeroOptions(
        tip_shedding=False, wake_length_chords=wake_chords, free_wake_length_chords=free_chords
    )
    return UVLM(pf, SPEED_M_S, ALPHA_RAD, RHO_KG_M3, pf.panel_chord_m / SPEED_M_S, options=options)


def march(uvlm: UVLM, n_steps: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Per-step wall times [s], CL history and the final number of wake rings."""
    state = uvlm.initial_state()
    kin = uvlm.rigid_kinematics()
    times = np.empty(n_steps)
    cl = np.empty(n_steps)
    for k in range(n_steps):
        t0 = time.perf_counter()
        sol = uvlm.solve(state, kin, state.t_s)
        state = uvlm.advance(state, sol)
        times[k] = time.perf_counter() - t0
        cl[k] = sol.CL
    return times, cl, state.n_wake_rings


def timed(name: str, free_chords: float, n_steps: int, repeats: int) -> dict:
    """Median-of-repeats timing of one configuration; prints a summary line."""
    runs = [march(model(free_chords), n_steps) for _ in range(repeats)]
    per_step = np.median(np.stack([r[0] for r in runs]), axis=0)
    totals = [float(r[0].sum()) for r in runs]
    cl = runs[0][1]
    out = {
        "total_s": float(np.median(totals)),
        "ms_per_step_mean": 1e3 * float(per_step.mean()),
        "ms_per_step_last": 1e3 * float(per_step[-1]),
        "wake_rings_final": int(runs[0][2]),
        "CL": float(cl[-1]),
    }
    print(
        f"{name:12s} total {out['total_s']:6.2f} s (runs: "
        f"{', '.join(f'{t:.2f}' for t in totals)}), {out['ms_per_step_mean']:6.1f} ms/step mean, "
        f"{out['ms_per_step_last']:6.1f} ms last, {out['wake_rings_final']} wake rings, "
        f"CL {out['CL']:.5f}"
    )
    marks = [k for k in (25, 50, 100, 200, 400) if k <= n_steps]
    print(
        "  " + ", ".join(f"step {k}: {1e3 * np.median(per_step[k - 5 : k]):.1f} ms" for k in marks)
    )
    out["cl_history"] = cl
    return out


def growth(free_chords: float, wake_chords: float, n_steps: int) -> None:
    """Per-step cost against the wake length, with a free near wake and a truncated wake."""
    uvlm = model(free_chords, wake_chords)
    times, cl, rings = march(uvlm, n_steps)
    print(
        f"growth: free near wake {free_chords:g} chords, wake truncated at {wake_chords:g} "
        f"chords ({uvlm.max_wake_rows} rows)"
    )
    for k in (50, 100, 200, 400, 700, 1000, 2000, 3000):
        if k <= n_steps:
            window = times[max(0, k - 10) : k]
            print(
                f"  step {k:5d}: {1e3 * np.median(window):7.1f} ms/step, "
                f"wake rows {min(k, uvlm.max_wake_rows)}"
            )
    print(f"  {n_steps} steps in {times.sum():.1f} s, final CL {cl[-1]:.5f}, {rings} rings")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument(
        "--free-chords",
        type=float,
        default=4.0,
        help="free near-wake length of the accelerated run [chords]",
    )
    parser.add_argument(
        "--growth", action="store_true", help="also time 1000 steps with a truncated wake (slow)"
    )
    args = parser.parse_args(argv)
    load_before = os.getloadavg()
    print(
        f"UVLM benchmark: 6 x 20 panels, span 10 m, 50 m/s, alpha 5 deg, {args.steps} steps, "
        f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'default')}, "
        f"load average {load_before[0]:.2f}"
    )
    march(model(args.free_chords), 3)  # compile / load the numba kernels outside the timing
    accel = timed("accelerated", args.free_chords, args.steps, args.repeats)
    free = timed("free", math.inf, args.steps, max(1, args.repeats // 2))
    err = accel["cl_history"] - free["cl_history"]
    print(
        f"CL error of the accelerated wake: final {err[-1]:+.2e} "
        f"({err[-1] / free['CL']:+.2e} relative), max over the run {np.abs(err).max():.2e}"
    )
    print(
        f"speed-up over PteraSoftware's {PTERA_TOTAL_S} s: accelerated "
        f"{PTERA_TOTAL_S / accel['total_s']:.1f}x, free {PTERA_TOTAL_S / free['total_s']:.1f}x"
    )
    if args.growth:
        growth(args.free_chords, 30.0, 1000)
    result = {k: v for k, v in accel.items() if k != "cl_history"}
    result["free"] = {k: v for k, v in free.items() if k != "cl_history"}
    result["cl_error_accelerated"] = float(err[-1])
    # timings on a machine shared with other jobs are pessimistic: say how busy it was
    result["load_average_before"] = load_before
    result["load_average_after"] = os.getloadavg()
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
