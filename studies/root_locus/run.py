"""Root loci of the thesis wing (luton1991) under the velocity feedback of thesis eq. 5.1.

Gain-scale loci at 100, 125 and 150 m/s for the thesis gain directions (G1, G2) = (-5, 50)
and (-1, 1000), thesis convention (non-dimensional rates, beta in rad: see
aeroservo/controllers/laws.py), and speed loci (gains fixed, k = 1) over 70-130 m/s.
Angles of attack: the thesis's pairs (100 m/s 1.2 deg, 125 m/s 0.65 deg, 150 m/s 0.45 deg).

Usage: python studies/root_locus/run.py [--quick] [--out DIR]
(--quick: coarse lattice 2 x 8, 3 bending modes, for a smoke run in about a minute.)
Writes PNG figures and summary.json into DIR (default: studies/root_locus/out).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from aeroservo.aeroelastic import wing_gain_locus, wing_speed_locus
from aeroservo.config import load_case
from aeroservo.figures import plot_wing_gain_locus, plot_wing_speed_locus
from aeroservo.results import atomic_write

CONDITIONS = ((100.0, 1.2), (125.0, 0.65), (150.0, 0.45))
GAIN_DIRECTIONS = ((-5.0, 50.0), (-1.0, 1000.0))
SCALES = np.round(np.arange(0.0, 2.0001, 0.05), 10)
#: Speed-locus speeds at 1.2 deg [m/s]: at 140 m/s the 1.2 deg equilibrium already bends the
#: tip beyond the model's range (50 % of the semi-span), so the locus stops at 130 m/s.
SPEEDS = np.arange(70.0, 130.0001, 10.0)


def _plain(obj):
    """JSON-ready values: numpy scalars and arrays as Python ones, NaN/inf as null."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "out")
    args = parser.parse_args()
    overrides = (
        ["discretisation.n_chord=2", "discretisation.n_span=8", "structure.n_bending_modes=3"]
        if args.quick
        else []
    )
    case = load_case("luton1991", overrides)
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {"case": case.name, "overrides": overrides, "gain_loci": [], "speed_loci": []}
    for gains in GAIN_DIRECTIONS:
        for speed, alpha in CONDITIONS:
            name = f"locus_{speed:g}ms_G{gains[0]:g}_{gains[1]:g}.png"
            result = wing_gain_locus(
                case,
                speed,
                gains,
                SCALES,
                alpha_rad=math.radians(alpha),
                gain_convention="thesis",
            )
            plot_wing_gain_locus(result, args.out / name)
            res = result.to_dict()
            flutter = min(res["branches"], key=lambda b: abs(b["open_loop_frequency_rad_s"] - 19))
            row = {
                "speed_m_s": speed,
                "alpha_deg": alpha,
                "gains_thesis": list(gains),
                "g1_rad_per_m_s": res["g1_rad_per_m_s"],
                "g2_s": res["g2_s"],
                "open_loop_min_damping": res["min_damping_ratio"][0],
                "k1_min_damping": res["min_damping_ratio"][int(np.argmin(np.abs(SCALES - 1)))],
                "flutter_branch_damping_k1": flutter["damping_ratio"][
                    int(np.argmin(np.abs(SCALES - 1)))
                ],
                "stabilising_scale_range": res["stabilising_scale_range"],
                "n_states_full": res["n_states_full"],
                "n_states_locus": res["n_states_locus"],
                "reduction_error_bound": res["reduction_error_bound"],
                "full_model_check_rel": res["full_model_check_rel"],
                "figure": name,
            }
            summary["gain_loci"].append(row)
            print(json.dumps(_plain(row)), flush=True)
    for gains in ((0.0, 0.0),) + GAIN_DIRECTIONS:
        name = f"speed_locus_G{gains[0]:g}_{gains[1]:g}.png"
        result = wing_speed_locus(
            case, SPEEDS, gains, alpha_rad=math.radians(1.2), gain_convention="thesis"
        )
        plot_wing_speed_locus(result, args.out / name)
        res = result.to_dict()
        row = {
            "gains_thesis": list(gains),
            "speeds_m_s": res["speeds_m_s"],
            "min_damping_ratio": res["min_damping_ratio"],
            "first_unstable_speed_m_s": res["first_unstable_speed_m_s"],
            "figure": name,
        }
        summary["speed_loci"].append(row)
        print(json.dumps(_plain(row)), flush=True)
    text = json.dumps(_plain(summary), indent=2)
    atomic_write(args.out / "summary.json", lambda tmp: tmp.write_text(text))


if __name__ == "__main__":
    main()
