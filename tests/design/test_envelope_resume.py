"""The envelope respects the wing (issue 21 item 7).

On the Patil HALE wing (8 x 2 lattice), whose divergence speed (published 37.29 m/s) lies
below the preset's top speed (1.6 x its 32.21 m/s flutter speed = 51.5 m/s): the envelope is
cut at the divergence-bounded limit and says so, and an infeasible request fails in seconds
naming the stage and the field. On the coarse thesis wing (whose two-gain synthesis is known
to succeed, tests/design/test_workflow.py): a design cut at a lowered limit, failing late
(a solver error injected at the certificate), keeps what came before, and its rerun resumes.

References, independent of the chain: the published flutter and divergence speeds (Patil,
Hodges & Cesnik 2001), a freshly computed lattice divergence speed
(:func:`aeroservo.coupled.trim.divergence_speed_m_s`) for the limit, and the files a failed
design leaves (read back with the controller file reader).
"""

from __future__ import annotations

import json
import math
import time

import pytest

from aeroservo.config import load_case
from aeroservo.controllers import read_controller_file
from aeroservo.coupled import AeroelasticSystem
from aeroservo.coupled.trim import divergence_speed_m_s
from aeroservo.design.spec import load_spec, parse_spec
from aeroservo.errors import CaseError, SolverError
from aeroservo.workflows import design as design_module
from aeroservo.workflows.design import design_controller
from aeroservo.workflows.envelope import speed_limit, wing_estimate
from aeroservo.workflows.stages import design_speeds, open_loop_flutter

pytestmark = pytest.mark.slow  # a small design (3 speeds, 1 start) on the coarse HALE wing

COARSE = ["discretisation.n_span=8", "discretisation.n_chord=2"]
#: the two-gain structure on 3 speeds, 1 start, no closed-loop search; the limit lowered to
#: half the divergence speed so that it cuts the top (1.4 x flutter) on the thesis wing
SMALL = {
    "structure": "velocity",
    "speeds": {
        "count": 3,
        "max_flutter_ratio": 1.4,
        "max_divergence_ratio": 0.5,
        "closed_loop_max_flutter_ratio": 0.0,
    },
    "objective": {"n_starts": 1},
}


@pytest.fixture(scope="module")
def hale():
    return load_case("patil-hale", COARSE)


def test_hale_envelope_is_cut_at_its_divergence_and_says_so(hale):
    spec = load_spec("velocity-multipoint")
    estimate = wing_estimate(hale)
    open_loop = open_loop_flutter(hale, spec, estimate=estimate)
    # the open-loop flutter speed: the published 32.21 m/s within 3 % (UVLM vs strip theory)
    v_f = open_loop.speed_m_s
    assert v_f == pytest.approx(32.21, rel=0.03)
    # the limit: 0.95 x the lattice's divergence speed, computed here afresh
    v_div = divergence_speed_m_s(AeroelasticSystem(hale, speed_m_s=20.0, alpha_rad=0.0))
    limit = speed_limit(spec, estimate.divergence_speed_m_s)
    assert limit == pytest.approx(math.floor(9.5 * v_div) / 10.0)
    # the preset's top (1.6 x flutter) is past divergence: cut to the limit, and said
    assert 1.6 * v_f > v_div
    speeds = design_speeds(spec, open_loop, limit_m_s=limit)
    assert speeds.speeds_m_s[-1] == pytest.approx(limit)
    assert speeds.speeds_m_s[0] == pytest.approx(round(0.739 * v_f, 1))
    (said,) = speeds.cuts
    assert "speeds.max_flutter_ratio" in said and f"{limit:.1f} m/s" in said


@pytest.fixture(scope="module")
def failed_then_resumed(coarse_case, tmp_path_factory):
    """A design whose certificate stage fails (a solver error injected there), then the
    same design rerun with the same work folder."""
    work = tmp_path_factory.mktemp("resume") / "c.design"
    spec = parse_spec(SMALL)
    real = design_module.certify_law

    def broken(*args, **kwargs):
        raise SolverError("injected: the certificate's eigenvalue solve failed")

    design_module.certify_law = broken
    try:
        with pytest.raises(SolverError) as info:
            design_controller(coarse_case, spec, work_dir=work)
    finally:
        design_module.certify_law = real
    failed = json.loads((work / "failed.json").read_text())
    calls = []
    result = design_controller(
        coarse_case, spec, work_dir=work, progress=lambda *c: calls.append(c)
    )
    return str(info.value), failed, work, result, calls


def test_a_late_failure_names_its_stage_and_keeps_what_came_before(failed_then_resumed):
    message, failed, work, _, _ = failed_then_resumed
    assert message.startswith("certificate: injected") and str(work) in message
    assert failed["stage"] == "certificate" and "injected" in failed["error"]
    # the models, the open-loop point and the law (as a readable controller file) are kept
    assert "open_loop" in failed["kept"] and "synthesis" in failed["kept"]
    assert "reductions" in failed["kept"]
    assert sum(k.startswith("model_") for k in failed["kept"]) == 3
    law = read_controller_file(work / "law.json")
    assert len(law.controller.sensors) == 2


def test_the_rerun_resumes_within_the_cut_envelope(failed_then_resumed, coarse_case):
    _, _, work, result, calls = failed_then_resumed
    assert not (work / "failed.json").exists()
    # resumed: no open-loop sweep, no synthesis; the models read back
    stages = {c[0] for c in calls}
    assert "open-loop flutter" not in stages and "synthesis" not in stages
    assert "reduction" not in stages  # the reduced plants read back too
    assert any(n.startswith("resumed from") for n in result.envelope_notes)
    v_f = result.open_loop_flutter_speed_m_s
    v_div = divergence_speed_m_s(AeroelasticSystem(coarse_case, speed_m_s=50.0, alpha_rad=0.0))
    assert result.speed_limit_m_s == pytest.approx(math.floor(5.0 * v_div) / 10.0)
    assert 1.4 * v_f > result.speed_limit_m_s
    assert result.design_speeds_m_s[-1] == pytest.approx(result.speed_limit_m_s)
    said = [n for n in result.envelope_notes if n.startswith("design speeds:")]
    assert len(said) == 1 and "speeds.max_flutter_ratio" in said[0]
    payload = result.to_json()
    assert payload["envelope_notes"] == list(result.envelope_notes)
    # the verification speeds (1.23 .. 1.85 x flutter) are cut at the limit too (all of them
    # past it: verified at the limit itself)
    asked = [round(r * v_f, 1) for r in (1.23, 1.54, 1.85)]
    kept = [v for v in asked if v <= result.speed_limit_m_s] or [result.speed_limit_m_s]
    assert payload["verification_speeds_m_s"] == pytest.approx(kept)
    assert any(n.startswith("verification speeds:") for n in result.envelope_notes)
    # the certificate ran on the resumed models: one per design speed
    assert len(result.certificates) == 3


def test_an_infeasible_request_fails_in_seconds_naming_stage_and_field(hale):
    # the published divergence is 37.29 m/s: no design speed can start at 40 m/s
    spec = parse_spec({"speeds": {"min_m_s": 40.0}})
    t0 = time.perf_counter()
    with pytest.raises(CaseError) as info:
        design_controller(hale, spec)
    seconds = time.perf_counter() - t0
    message = str(info.value)
    assert message.startswith("feasibility:") and "speeds.min_m_s" in message
    assert "40.0 m/s" in message and "speeds.max_divergence_ratio" in message
    assert seconds < 60.0
