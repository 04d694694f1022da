"""The flutter speed's aerodynamic error budget (issue 11): section errors x sensitivities.

For each load scheme of the vortex lattice, the root strip of a very wide wing (semi-span 80
chords, symmetry plane, planar untruncated wake: the 2-D limit) in harmonic plunge and pitch
about the thesis wing's elastic axis (0.305 c) at its flutter's reduced frequency (k = 0.106),
one panel chord of travel per step, gives the relative errors of the four section
coefficients (L_h, L_alpha, M_h, M_alpha) against Theodorsen's; weighted with the strip-theory
p-k flutter speed's sensitivities to them (``aeroservo.flutter_sensitivity``) they predict the
lattice's flutter-speed error on the thesis wing at that chordwise lattice. The prediction is
printed beside the measured 4 x 16 error against the converged (known-order) flutter speed
where docs/aerodynamics.md has it (*Calibrated vorticity moments*).

Usage: ``python benchmarks/flutter_error_budget.py [--n-chord 4] [--k 0.106]``; about a minute
per scheme on one core. The last line is a JSON object of the figures.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

import aeroservo as asv
from aeroservo.aero import UVLM, AeroOptions, BodyMotion, Planform, surface_kinematics
from aeroservo.aero.theory import harmonic_section_loads

AXIS = 0.305  # chord fraction of the thesis wing's elastic axis
SCHEMES = {
    "backward, lattice moments": dict(circulation_rate="backward", vorticity_moments="lattice"),
    "bdf2, lattice moments": dict(circulation_rate="bdf2", vorticity_moments="lattice"),
    "default (bdf2, calibrated moments)": {},
}
#: Measured 4 x 16 flutter speed against the known-order value (docs/aerodynamics.md).
MEASURED_4x16 = {
    "backward, lattice moments": -0.0096,
    "bdf2, lattice moments": -0.0224,
    "default (bdf2, calibrated moments)": -0.0032,
}


def section_errors(n_chord: int, k: float, **options) -> np.ndarray:
    """Relative errors of (L_h, L_alpha, M_h, M_alpha) against Theodorsen, shape (4,)."""
    pf = Planform(
        semispan_m=80.0,
        root_chord_m=1.0,
        tip_chord_m=1.0,
        elastic_axis_chord_frac=AXIS,
        n_chord=n_chord,
        n_span=8,
        root="symmetry",
        span_spacing="cosine",
    )
    omega, amp = 2.0 * k, 0.01  # b = 0.5 m, U = 1 m/s
    period = 2.0 * math.pi / omega
    out = []
    for mode in ("plunge", "pitch"):
        opts = AeroOptions(
            free_wake=False, wake_length_chords=1.0e3, core_radius_m=1.0e-7, **options
        )
        model = UVLM(pf, 1.0, 0.0, 1.0, pf.panel_chord_m, options=opts)
        motion = BodyMotion.harmonic(
            omega,
            plunge_amp_m=amp if mode == "plunge" else 0.0,
            pitch_amp_rad=amp if mode == "pitch" else 0.0,
            pitch_axis_x_m=AXIS,
        )
        n_steps = int(round(2.5 * period / model.dt_s))  # transient below 1e-4 (test_unsteady)
        _, sols = model.run(surface_kinematics(pf, body_motion=motion), n_steps)
        t = np.array([s.t_s for s in sols])
        last = t >= t[-1] - period
        basis = np.column_stack(
            [np.cos(omega * t[last]), np.sin(omega * t[last]), np.ones(last.sum())]
        )

        def phasor(y, basis=basis, last=last):
            a, b, _ = np.linalg.lstsq(basis, y[last], rcond=None)[0]
            return complex(a - 1j * b)

        lift = phasor(np.array([s.loads.lift_N_per_m[0] for s in sols]))
        moment = phasor(np.array([s.loads.moment_ea_N[0] for s in sols]))
        ref_l, ref_m = harmonic_section_loads(
            k,
            0.5,
            1.0,
            1.0,
            plunge_amp_m=-1j * amp if mode == "plunge" else 0.0,  # sin(w t) motion
            pitch_amp_rad=-1j * amp if mode == "pitch" else 0.0,
            pitch_axis_a=(AXIS - 0.5) / 0.5,
        )
        out.append((lift / ref_l - 1.0, moment / ref_m - 1.0))
    (l_h, m_h), (l_a, m_a) = out
    return np.array([l_h, l_a, m_h, m_a])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-chord", type=int, default=4, help="chordwise panels [-]")
    parser.add_argument("--k", type=float, default=0.106, help="reduced frequency [-]")
    args = parser.parse_args()
    t0 = time.perf_counter()
    sens = asv.flutter_sensitivity("luton1991", np.arange(66.0, 90.0, 3.0))
    print(
        f"p-k flutter {sens.flutter_speed_m_s:.2f} m/s; % of V_f per % error "
        "(in phase / in quadrature):"
    )
    names = asv.aeroelastic.sensitivity.COEFFICIENTS
    for name, a, b in zip(names, sens.in_phase, sens.quadrature, strict=True):
        print(f"  {name:8s} {a:+.3f} / {b:+.3f}")
    rows = {}
    for scheme, options in SCHEMES.items():
        err = section_errors(args.n_chord, args.k, **options)
        predicted = sens.predicted_error(err)
        rows[scheme] = {"errors": [[e.real, e.imag] for e in err], "predicted": predicted}
        text = "  ".join(f"{100 * e.real:+.2f}{100 * e.imag:+.2f}i" for e in err)
        measured = MEASURED_4x16.get(scheme) if args.n_chord == 4 else None
        tail = f"; measured 4 x 16 {100 * measured:+.2f} %" if measured is not None else ""
        print(f"{scheme}: {text} %  ->  predicted {100 * predicted:+.2f} %{tail}", flush=True)
    print(
        json.dumps(
            {
                "n_chord": args.n_chord,
                "k": args.k,
                "sensitivity": sens.as_dict(),
                "schemes": rows,
                "seconds": round(time.perf_counter() - t0, 1),
            }
        )
    )


if __name__ == "__main__":
    main()
