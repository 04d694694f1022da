"""Flutter suppression on the thesis wing (luton1991): designed laws beside the thesis's.

Laws: the thesis's velocity feedback (eq. 5.1) with (G1, G2) = (-5, 50) and (-1, 1000) in its
non-dimensional convention (per-speed SI gains, ``aeroservo.verify.thesis_velocity_law``),
and - when the design package is installed (``aeroservo.workflows.design``) - the designed
``velocity-multipoint`` and ``lqg-accelerometers`` laws. For each law:

* the closed-loop flutter boundary (``flutter_sweep(..., controller=law)``, full-order linear
  models, constant lift 7819 N as the design presets) beside the open-loop one;
* damping ratio of the least-damped aeroelastic branch against speed (figure);
* the nonlinear verification at 100 and 125 m/s (0.2 deg kick, actuator limits active):
  fitted damping beside the linear prediction, peak aileron deflection and rate;
* a seeded von Kármán gust (sigma 1 m/s, L 100 m, seed 1) at 0.8 x the open-loop flutter
  speed, open vs closed loop in the nonlinear march: RMS root bending moment and tip twist.

Usage: python studies/flutter_suppression/run.py [--quick] [--out DIR]
(--quick: the 2 x 8 lattice, short marches.) Writes PNG figures and summary.json into DIR
(default: studies/flutter_suppression/out).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import time
from pathlib import Path

import numpy as np

from aeroservo.aeroelastic import flutter_sweep
from aeroservo.config import load_case
from aeroservo.results.dataset import atomic_write
from aeroservo.verify import GustCase, thesis_velocity_law, verify_controller

TRIM_LIFT_N = 7819.0
THESIS_GAINS = ((-5.0, 50.0), (-1.0, 1000.0))
VERIFY_SPEEDS = (100.0, 125.0)


def _laws(case, speeds):
    laws = {
        f"thesis ({g1:g}, {g2:g})": thesis_velocity_law(case, g1, g2, speeds)
        for g1, g2 in THESIS_GAINS
    }
    has_designer = importlib.util.find_spec("aeroservo.workflows") is not None and (
        importlib.util.find_spec("aeroservo.workflows.design") is not None
    )
    if has_designer:
        from aeroservo.design.spec import load_spec
        from aeroservo.workflows.design import design_controller

        for preset in ("velocity-multipoint", "lqg-accelerometers"):
            t0 = time.perf_counter()
            result = design_controller(case, load_spec(preset))
            laws[f"designed {preset}"] = result.law
            print(f"designed {preset} in {time.perf_counter() - t0:.0f} s", flush=True)
    return laws


def _least_damped(sweep):
    z = np.where(np.isfinite(sweep.damping_ratio), sweep.damping_ratio, np.inf)
    out = z.min(axis=1)
    return np.where(np.isfinite(out), out, np.nan)


def _save(fig, path: Path) -> None:
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "out")
    args = parser.parse_args()
    # --quick: 2 x 8 lattice and 3 bending modes (the march at 74 m/s needs omega dt < 1.23)
    quick = ["discretisation.n_chord=2", "discretisation.n_span=8", "structure.n_bending_modes=3"]
    overrides = quick if args.quick else []
    case = load_case("luton1991", overrides)
    args.out.mkdir(parents=True, exist_ok=True)
    speeds = np.arange(60.0, 160.001, 20.0 if args.quick else 10.0)
    duration = 1.0 if args.quick else 1.5
    laws = _laws(case, speeds)
    sweep_kw = dict(trim_lift_N=TRIM_LIFT_N, alpha_rad=math.radians(2.0), speed_tol_m_s=0.5)
    t0 = time.perf_counter()
    open_loop = flutter_sweep(case, speeds, **sweep_kw)
    v_f = open_loop.flutter_speed_m_s
    gust_speed = round(0.8 * v_f, 1) if v_f else 74.0
    summary = {
        "case": case.name,
        "overrides": overrides,
        "trim_lift_N": TRIM_LIFT_N,
        "open_loop": {
            "flutter_speed_m_s": v_f,
            "flutter_frequency_rad_s": open_loop.flutter_frequency_rad_s,
        },
        "gust_speed_m_s": gust_speed,
        "laws": {},
    }
    print(f"open loop: flutter {v_f} m/s ({time.perf_counter() - t0:.0f} s)", flush=True)
    gust = GustCase(
        speed_m_s=gust_speed, intensity_m_s=1.0, length_m=100.0, seed=1, duration_s=duration
    )
    sweeps = {}
    for name, law in laws.items():
        t0 = time.perf_counter()
        closed = flutter_sweep(case, speeds, controller=law, **sweep_kw)
        sweeps[name] = closed
        ver = verify_controller(
            case,
            law,
            speeds_m_s=VERIFY_SPEEDS,
            trim_lift_N=TRIM_LIFT_N,
            duration_s=duration,
            gusts=[gust],
            open_loop=False,
        )
        # a gust run that could not be flown is listed failed with its reason (no RMS)
        pairs = [p for p in ver.gust_pairs() if p[1].completed and p[2].completed]
        o, c = (pairs[0][1], pairs[0][2]) if pairs else (None, None)
        summary["laws"][name] = {
            "controller": law.describe(),
            "closed_loop_flutter_speed_m_s": closed.flutter_speed_m_s,
            "closed_loop_flutter_frequency_rad_s": closed.flutter_frequency_rad_s,
            "least_damped_vs_speed": _least_damped(closed).tolist(),
            "runs": [r.to_json() for r in ver.closed_loop_runs],
            "gust_rms_open": None if o is None else o.rms,
            "gust_rms_closed": None if c is None else c.rms,
            "rbm_rms_reduction": None
            if o is None
            else 1 - c.rms["root_bending_moment_N_m"] / o.rms["root_bending_moment_N_m"],
            "failed_runs": [
                {"name": r.name, "loop": r.loop, "reason": r.stop_reason}
                for r in ver.runs
                if not r.completed
            ],
            "seconds": time.perf_counter() - t0,
        }
        print(f"{name}: closed-loop flutter {closed.flutter_speed_m_s} m/s", flush=True)
    _figures(args.out, speeds, open_loop, sweeps, summary)
    text = json.dumps(summary, indent=1, default=float)
    atomic_write(args.out / "summary.json", lambda tmp: tmp.write_text(text))
    print(f"wrote {args.out}")


def _figures(out: Path, speeds, open_loop, sweeps, summary) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(speeds, _least_damped(open_loop), "k--", label="open loop")
    for name, sweep in sweeps.items():
        ax.plot(speeds, _least_damped(sweep), ".-", label=name)
    ax.axhline(0.0, color="grey", lw=0.5)
    ax.set_ylim(-0.1, 0.5)
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("least aeroelastic damping ratio [-]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out / "damping_vs_speed.png")

    names = list(summary["laws"])
    fig = Figure(figsize=(9, 4))
    FigureCanvasAgg(fig)
    a1, a2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    x = np.arange(len(names))
    for j, v in enumerate(VERIFY_SPEEDS):
        defl = [summary["laws"][n]["runs"][j]["max_aileron_command_deg"] for n in names]
        rate = [summary["laws"][n]["runs"][j]["max_aileron_rate_deg_s"] for n in names]
        a1.bar(x + 0.35 * j, defl, 0.35, label=f"{v:g} m/s")
        a2.bar(x + 0.35 * j, rate, 0.35, label=f"{v:g} m/s")
    for a, unit in ((a1, "peak aileron command [deg]"), (a2, "peak aileron rate [deg/s]")):
        a.set_xticks(x + 0.175, names, rotation=20, fontsize=7)
        a.set_ylabel(unit)
        a.legend(fontsize=7)
        a.grid(alpha=0.3, axis="y")
    fig.suptitle("aileron use after a 0.2 deg kick (nonlinear march)")
    fig.tight_layout()
    _save(fig, out / "aileron_use.png")

    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    sig = ("root_bending_moment_N_m", "tip_twist_rad", "tip_bending_m")
    for j, s in enumerate(sig):
        ratio = [
            math.nan  # a gust run that could not be flown: no bar
            if summary["laws"][n]["gust_rms_open"] is None
            else 100
            * summary["laws"][n]["gust_rms_closed"][s]
            / summary["laws"][n]["gust_rms_open"][s]
            for n in names
        ]
        ax.bar(x + 0.27 * j, ratio, 0.27, label=s)
    ax.axhline(100.0, color="k", lw=0.8)
    ax.set_xticks(x + 0.27, names, rotation=20, fontsize=7)
    ax.set_ylabel("RMS closed / open loop [%]")
    ax.set_title(f"von Kármán gust at {summary['gust_speed_m_s']:g} m/s (nonlinear march)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    _save(fig, out / "gust_rms.png")


if __name__ == "__main__":
    main()
