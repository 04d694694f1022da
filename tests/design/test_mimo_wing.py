"""A static law on both surfaces of ``luton1991-two-surface`` (coarse lattice) designed,
certified and flown (issue 22 item 3).

References, independent of the certificate's frequency-domain search: each surface input's
loop-at-a-time gain margin is checked by the closed-loop eigenvalues of the march's loop
(``controllers.close_loop`` on the wing's freshly linearised full model) with that surface's
command scaled just inside and just outside the critical gain; the nonlinear march above the
open-loop flutter speed decays (an unstable wing that the law holds) with both surfaces
moving inside their own limits (``verify.surfaces``' limits of the case).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from aeroservo.config import load_case
from aeroservo.controllers import StateSpaceController, close_loop
from aeroservo.design.spec import parse_spec
from aeroservo.verify import verify_controller
from aeroservo.verify.surfaces import case_actuator, surface_histories, surface_limits
from aeroservo.workflows.design import design_controller

pytestmark = pytest.mark.slow  # a design (synthesis, certificates) and a march

#: The design speeds [m/s]: below and above the coarse wing's open-loop flutter (~85 m/s).
SPEEDS_M_S = [70.0, 110.0]
#: Relative step either side of a critical gain: the spectral radius moves through 1 there
#: linearly in the gain, by far more than the eigen-solver's rounding.
GAIN_STEP = 1e-3

SPEC = {
    "name": "mimo-two-surface",
    "structure": "static-output",
    "sensors": ["bending_velocity_m_s", "twist_rate_rad_s"],
    "gain_bounds": [0.2, 0.5],
    "control_surface": "all",
    "speeds": {"speeds_m_s": SPEEDS_M_S, "closed_loop_max_flutter_ratio": 0.0},
    "trim": {"lift_N": 7819.0},
    "objective": {"n_starts": 1, "seed": 0},
}


@pytest.fixture(scope="module")
def two_surface(surface_overrides):
    return load_case("luton1991-two-surface", surface_overrides)


@pytest.fixture(scope="module")
def design(two_surface):
    return design_controller(two_surface, parse_spec(SPEC))


def _scaled(law, row, k):
    A, B, C, D = (np.array(M, dtype=float) for M in (law.A, law.B, law.C, law.D))
    D[row] *= k
    return StateSpaceController(
        A=A, B=B, C=C, D=D, sensors=law.sensors, outputs=law.outputs, dt_s=0.0
    )


def _radius(model, law, speed):
    loop = close_loop(model.system, law, speed_m_s=speed)
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(loop.A)))))


def test_the_law_commands_each_surface_and_is_certified_per_surface(design):
    law = design.law
    assert isinstance(law, StateSpaceController)
    assert law.outputs == ("flap_command_rad", "aileron_command_rad")
    assert np.shape(law.D) == (2, 2) and np.size(law.A) == 0
    for cert in design.certificates:
        assert cert.stable
        assert [m["surface"] for m in cert.input_margins] == ["flap", "aileron"]
        assert 0 < cert.input_multiloop_disk_margin <= cert.input_multiloop_disk_margin_upper
        # the certificate's margins are the worst over the inputs' loops
        assert cert.gain_margin_high_db == min(m["gain_margin_high_db"] for m in cert.input_margins)
        assert cert.to_json()["input_margins"][0]["surface"] == "flap"


def test_each_inputs_gain_margin_is_where_the_marchs_loop_goes_unstable(design):
    checked = 0
    for cert in design.certificates:
        speed = cert.speed_m_s
        model = design.linear_models[min(design.linear_models, key=lambda v: abs(v - speed))]
        for row, m in enumerate(cert.input_margins):
            for side, sign in (("gain_margin_low_db", -1.0), ("gain_margin_high_db", 1.0)):
                db = m[side]
                # none, or beyond any use (the aileron-only start's law: 41-48 dB upper
                # margins and no lower one, both surfaces holding the wing alone)
                if not math.isfinite(db) or abs(db) > 60.0:
                    continue
                k = 10.0 ** (db / 20.0)
                inside = _radius(model, _scaled(design.law, row, k * (1 - sign * GAIN_STEP)), speed)
                outside = _radius(
                    model, _scaled(design.law, row, k * (1 + sign * GAIN_STEP)), speed
                )
                assert inside < 1.0 < outside, (speed, m["surface"], side, inside, outside)
                checked += 1
    assert checked >= 1  # at least one finite margin


def test_one_kick_above_flutter_decays_with_both_surfaces_inside_their_limits(
    two_surface, design, tmp_path
):
    speed = SPEEDS_M_S[-1]
    out = verify_controller(
        two_surface,
        design.law,
        speeds_m_s=[speed],
        trim_lift_N=7819.0,
        open_loop=False,
        duration_s=0.5,
        out_dir=tmp_path,
    )
    run = out.runs[0]
    assert run.completed
    assert run.nonlinear_damping_ratio is not None and run.nonlinear_damping_ratio > 0.0
    with xr.open_dataset(run.path) as ds:
        histories = surface_histories(ds, list(two_surface.surface_names))
    limits = surface_limits(two_surface, case_actuator(two_surface))
    for name, (beta, rate) in histories.items():
        assert np.max(np.abs(beta)) > 0.0, name  # every surface moves
        assert np.max(np.abs(beta)) <= limits[name][0] and np.max(np.abs(rate)) <= limits[name][1]
