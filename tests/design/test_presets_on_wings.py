"""Every design preset on every benchmark wing with an aileron ends in a report (issue 21
item 5): PASS, or FAIL naming each failed requirement and why the aileron cannot meet it
(:func:`aeroservo.design.authority.explain_shortfalls`: modal authority and phase).

Coarse settings that keep the physics of each wing (the flutter mechanism, its speed within
a few per cent, the aileron): 8 x 4 panels (the aileron one chordwise panel, two spanwise), a
wake of 4 chords, 3 bending + 2 torsion modes (the LQG preset weighs in-vacuo modes 4 and 5);
Goland's fixed-structure designs 2 + 2 modes (a third bending mode makes the auto step
Hamming-limited: 1096 states at 80 m/s, against 317 at 133 m/s with 2 + 2, and the same
flutter point). Measured on these
settings (linear UVLM sweep at alpha 0): Goland flutters at 166.3 m/s, 69.2 rad/s with 3 + 2
modes and 166.4 m/s, 69.1 rad/s with 2 + 2 (the default lattice: 168.0; published UVLM about
166), divergence 323 m/s; the Patil HALE wing at 33.2 m/s, 22.4 rad/s (published 32.2),
divergence 39.6 m/s (1.19 x flutter). The open-loop point is given to the spec (its search
is a stage of its own, tested in tests/design/test_workflow.py); the trim is the wing's own:
no gravity on either benchmark, so the undeformed wing at alpha 0 is the equilibrium. Design
speeds: below and above flutter, the top below 0.95 x divergence (the HALE wing's envelope is
cut there). One start per synthesis, no closed-loop flutter search: each test is one small design.

The check that can disagree: the closed loop of each full-order linear model with the
designed law is built here by python-control's ``feedback`` (plant, actuator, one-step sensor
delays and the controller as separate blocks), not by the chain's ``close_loop``; its
spectral radius must agree with the certificate's, and the stability row's PASS/FAIL with it.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import control as ct
import numpy as np
import pytest

import aeroservo.design.spec as spec_module
from aeroservo.config import load_case
from aeroservo.controllers import DELAYED_SENSORS
from aeroservo.design.authority import design_verdict, explain_shortfalls
from aeroservo.design.plant import design_plant
from aeroservo.design.spec import parse_spec
from aeroservo.workflows.design import design_controller
from aeroservo.workflows.stages import plant_options

pytestmark = pytest.mark.slow

COARSE = (
    "discretisation.n_span=8",
    "discretisation.n_chord=4",
    "discretisation.wake_length_chords=4",
    "structure.n_torsion_modes=2",
)


def overrides(wing: str, preset: str) -> list[str]:
    """COARSE and the bending modes: 2 for Goland's fixed-structure designs, else 3."""
    bending = 2 if wing == "goland" and preset != "lqg-accelerometers" else 3
    return [*COARSE, f"structure.n_bending_modes={bending}"]


#: Per wing: the open-loop flutter point on COARSE [m/s], [rad/s] (measured, module notes)
#: and the design speeds [m/s] (0.8 and 1.2 x flutter for Goland; 0.6 and 0.93 x flutter,
#: below 0.95 x divergence, for the HALE wing).
WINGS = {
    "goland": (166.3, 69.2, [133.0, 200.0]),
    "patil-hale": (33.2, 22.4, [20.0, 31.0, 37.0]),
}
PRESETS = ("velocity-multipoint", "static-two-sensor", "lqg-accelerometers")
#: Combinations that stop before their report today, in other owners' paths (strict: each
#: fails loudly once fixed, so the mark comes off with the fix).
BROKEN: dict = {}
#: What each of BROKEN raises today. The two LQG runs that stopped before their report (the
#: HALE wing's flutter-band point past divergence; Goland's Kalman DARE raising SLICOT's
#: accuracy warning) end in a report since the divergence cap (ENV21) and design/lqg.py's
#: SciPy fallback for that warning (LQG21).
BROKEN_RAISES: dict = {}


def cases():
    for wing in sorted(WINGS):
        for preset in PRESETS:
            reason = BROKEN.get((wing, preset))
            raises = BROKEN_RAISES.get((wing, preset))
            marks = [pytest.mark.xfail(strict=True, raises=raises, reason=reason)] if reason else []
            yield pytest.param(wing, preset, marks=marks, id=f"{wing}-{preset}")


def preset_spec(preset: str, wing: str):
    """The preset as shipped, with the wing's speeds given, its own trim and one start."""
    path = Path(spec_module.__file__).parent / "presets" / f"{preset}.toml"
    data = tomllib.loads(path.read_text())
    flutter_m_s, frequency_rad_s, speeds = WINGS[wing]
    data["speeds"] = {
        "speeds_m_s": speeds,
        "open_loop_flutter_m_s": flutter_m_s,
        "open_loop_flutter_frequency_rad_s": frequency_rad_s,
        "closed_loop_max_flutter_ratio": 0.0,
    }
    data["trim"] = {"lift_N": None, "alpha_deg": 0.0}
    if data.get("structure") != "lqg":
        data.setdefault("objective", {})["n_starts"] = 1
    return parse_spec(data, source=preset)


def feedback_radius(model, law, speed_m_s, actuator) -> float:
    """Spectral radius of the loop assembled from blocks with python-control: actuator ->
    wing -> sensors (delayed one step where the march delays them) -> law, positive
    feedback ``u = K y`` as the controllers define it."""
    dt = model.dt_s
    wing = model.system
    flown = law.for_march(speed_m_s=speed_m_s, dt_s=dt)
    outputs = [list(wing.output_labels).index(s) for s in flown.sensors]
    i_aileron = list(wing.input_labels).index("aileron_deflection_rad")
    G = ct.ss(wing.A, wing.B[:, [i_aileron]], wing.C[outputs], wing.D[outputs][:, [i_aileron]], dt)
    act = actuator.linear_model(dt, hold="foh")
    path = G * ct.ss(act.A, act.B, act.C, act.D, dt)
    delays = [
        ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], dt)
        if s in DELAYED_SENSORS
        else ct.ss([], [], [], [[1.0]], dt)
        for s in flown.sensors
    ]
    path = ct.append(*delays) * path
    K = ct.ss(*(np.asarray(M, dtype=float) for M in flown.realisation()), dt)
    loop = ct.feedback(path, K, sign=1)
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A)))))


@pytest.mark.parametrize(("wing", "preset"), list(cases()))
def test_preset_ends_in_a_report_that_agrees_with_the_loop(wing, preset):
    case = load_case(wing, overrides(wing, preset))
    spec = preset_spec(preset, wing)
    result = design_controller(case, spec)
    options = plant_options(case, spec)
    plants = [
        design_plant(
            result.linear_models[float(v)].system,
            spec.sensors,
            speed_m_s=float(v),
            **options.plant_kwargs(),
        )
        for v in result.design_speeds_m_s
    ]
    rows = list(result.requirements)  # the fixed structures' IPOPT row among them
    # the bounds the design flew: the preset's ratios resolved on this wing
    bounds = getattr(result.spec, "gain_bounds", None) if spec.structure != "lqg" else None
    reasons = explain_shortfalls(rows, result.certificates, plants, bounds)
    verdict = design_verdict(rows, reasons)
    print(f"{wing} x {preset}: {verdict}")
    assert result.verdict == verdict  # the design says it (aeroservo design prints it)

    # the report: PASS, or FAIL naming every failed requirement with a reason line each
    failed = [r["name"] for r in rows if not r["passed"]]
    assert verdict == "PASS" if not failed else verdict.startswith("FAIL")
    assert len(reasons) == len(failed)
    for name, line in zip(failed, reasons, strict=True):
        assert line.startswith(name)

    # the independent loop at every design speed: its spectral radius is the certificate's,
    # so the stability row's verdict is the loop's
    radii = []
    for v, cert in zip(result.design_speeds_m_s, result.certificates, strict=True):
        radius = feedback_radius(
            result.linear_models[float(v)], result.law, float(v), options.actuator()
        )
        # the same eigenvalues by another assembly: round-off of a ~1000-state eigensolve
        assert radius == pytest.approx(cert.spectral_radius, rel=1e-6, abs=1e-9)
        radii.append(radius)
    stable_row = next(r for r in rows if r["name"].startswith("all design speeds stable"))
    assert stable_row["passed"] == (max(radii) < 1.0)
    assert math.isfinite(max(radii))
