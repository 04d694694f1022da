"""The spec's new requirements (delay margin in steps, |S| peak, multiloop disk margin) are
validated, read by the envelope from the design record, and each unmet one is a named
failure of the design's requirement rows."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from aeroservo.config import load_case
from aeroservo.design.spec import parse_spec
from aeroservo.errors import CaseError
from aeroservo.verify.envelope import EnvelopeRequirements, envelope_defaults
from aeroservo.workflows.envelope import WingEstimate
from aeroservo.workflows.stages import (
    Certification,
    ClosedLoopFlutter,
    OpenLoopFlutter,
    requirement_rows,
)

ASKED = {"disk_margin_db": 6.0, "delay_margin_steps": 2.0, "sensitivity_peak_db": 4.0}


def test_envelope_reads_the_design_records_requirements():
    spec = parse_spec({"requirements": ASKED})
    req = EnvelopeRequirements.from_spec(spec)
    assert (req.disk_margin_db, req.delay_margin_steps, req.sensitivity_peak_db) == (6.0, 2.0, 4.0)
    record = {"spec": spec.model_dump(), "results": {"open_loop_flutter_speed_m_s": 81.2}}
    got = envelope_defaults(
        load_case("luton1991"), record, estimate=WingEstimate(75.8, 19.3, 183.5, 196.0)
    )["requirements"]
    assert got == req
    # without a record: the default spec's (no multiloop requirement, 1 step, 6 dB)
    plain = EnvelopeRequirements.from_spec(parse_spec({}))
    assert (plain.disk_margin_db, plain.delay_margin_steps, plain.sensitivity_peak_db) == (
        None,
        1.0,
        6.0,
    )


@pytest.mark.parametrize(
    "field, value",
    [("delay_margin_steps", -1.0), ("sensitivity_peak_db", 0.0), ("disk_margin_db", -3.0)],
)
def test_bad_requirement_is_a_one_line_case_error(field, value):
    with pytest.raises(CaseError, match=rf"requirements\.{field} = {value:g}"):
        parse_spec({"requirements": {field: value}})


def test_each_unmet_requirement_is_a_named_design_failure():
    cert = SimpleNamespace(
        spectral_radius=0.99,
        flutter_branch_damping_ratio=0.05,
        min_damping_ratio=0.02,
        gain_margin_db=7.0,
        phase_margin_deg=50.0,
        delay_margin_steps=1.5,  # < 2
        sensitivity_peak_db=4.5,  # > 4 dB
        multiloop_disk_gain_margin_db=3.3,  # < 6 dB
    )
    rows = requirement_rows(
        parse_spec({"requirements": ASKED}),
        Certification([cert]),
        OpenLoopFlutter(100.0, 19.0),
        ClosedLoopFlutter(None, None, None),
    )
    failed = {r["name"]: r for r in rows if not r["passed"]}
    assert set(failed) == {
        "delay_margin_steps",
        "sensitivity_peak_db",
        "disk_margin_db (multiloop at the sensors)",
    }
    assert failed["disk_margin_db (multiloop at the sensors)"]["measured"] == 3.3
    # not asked: no multiloop row (computed and reported, not required)
    names = [
        r["name"]
        for r in requirement_rows(
            parse_spec({}),
            Certification([cert]),
            OpenLoopFlutter(100.0, 19.0),
            ClosedLoopFlutter(None, None, None),
        )
    ]
    assert "disk_margin_db (multiloop at the sensors)" not in names
