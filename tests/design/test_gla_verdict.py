"""The gust-load prediction's checks as rows of the design's verdict (issue 22, GLA22b item 1).

References independent of the prediction's arithmetic: a law with zero gains changes nothing,
so its closed loop is the open loop and its RMS root-bending-moment reduction is exactly 0
(the 25 % row must fail and name itself in the verdict) and its tip-twist ratio exactly 1
(the 10 % rise row passes); the linear loop's surface demand is proportional to the gust
intensity, so a surface row judged at a fraction ``f`` of the design intensity reads ``f``
times the row at the full intensity.
"""

from __future__ import annotations

import pytest
from conftest import toy_wing

from aeroservo.controllers import StaticOutputFeedback, close_loop
from aeroservo.design.authority import design_verdict
from aeroservo.design.gla import predict_gust_loads
from aeroservo.design.spec import GustLoadSpec
from aeroservo.workflows.stages import GustPredictions, gust_requirement_rows

LIMITS = {"aileron": (0.26, 3.5)}


def _prediction(gains, spec, speed_m_s=60.0):
    wing = toy_wing(speed_m_s)
    law = StaticOutputFeedback(["bending_velocity_m_s", "twist_rate_rad_s"], [gains])
    loop = close_loop(wing, law, speed_m_s=speed_m_s)
    return predict_gust_loads(loop, wing, speed_m_s=speed_m_s, surface_limits=LIMITS, spec=spec)


def test_a_zero_law_fails_the_rms_reduction_row_and_the_verdict_names_it():
    spec = GustLoadSpec(gradients_m=[9.0, 107.0])
    rows = gust_requirement_rows(GustPredictions([_prediction([0.0, 0.0], spec)]))
    by = {r["name"]: r for r in rows}
    rms = by["gust loads at 60 m/s: RMS root bending moment reduction, turbulence"]
    assert rms["measured"] == pytest.approx(0.0, abs=1e-9)
    assert rms["passed"] is False and rms["shortfall"] == pytest.approx(0.25, abs=1e-9)
    twist = by["gust loads at 60 m/s: RMS tip twist ratio, turbulence"]
    assert twist["measured"] == pytest.approx(1.0, abs=1e-9) and twist["passed"]
    flight_rows = [{"name": "gain_margin_db", "passed": True}]
    verdict = design_verdict(flight_rows + rows)
    assert verdict.startswith("FAIL (")
    head = verdict.splitlines()[0]
    assert rms["name"] in head and twist["name"] not in head and "gain_margin_db" not in head
    # the verdict lists exactly the rows not met, the gust rows among them
    failed = [r["name"] for r in flight_rows + rows if not r["passed"]]
    assert head == f"FAIL ({', '.join(failed)})"


def test_the_surface_rows_are_judged_at_the_stated_fraction_of_the_design_intensity():
    full = GustLoadSpec(gradients_m=[9.0, 107.0])
    tenth = full.model_copy(update={"surface_gust_fraction": 0.1})
    gains = [0.02, 0.05]
    at_full = {c["name"]: c for c in _prediction(gains, full).checks}
    at_tenth = _prediction(gains, tenth)
    pairs = [
        (
            "aileron deflection at U_sigma, turbulence [deg]",
            "aileron deflection at 0.1 U_sigma, turbulence [deg]",
        ),
        (
            "aileron rate, 1-cos gusts at U_ds [deg/s]",
            "aileron rate, 1-cos gusts at 0.1 U_ds [deg/s]",
        ),
    ]
    checks = {c["name"]: c for c in at_tenth.checks}
    for one, frac in pairs:
        assert checks[frac]["value"] == pytest.approx(0.1 * at_full[one]["value"], rel=1e-12)
    # the saturation at the full intensity is reported whatever the fraction
    demand = at_tenth.saturation["aileron"]["deflection_demand_ratio"]
    limit_deg = at_tenth.limits["aileron"]["max_deflection_deg"]
    full_turb = at_full["aileron deflection at U_sigma, turbulence [deg]"]["value"]
    assert demand >= full_turb / limit_deg * (1 - 1e-12)


def test_the_clearance_report_reads_each_gust_row_with_its_own_sense_and_unit():
    from types import SimpleNamespace

    from aeroservo.verify.report import design_sections

    spec = GustLoadSpec(gradients_m=[9.0, 107.0], surface_gust_fraction=0.1)
    rows = gust_requirement_rows(GustPredictions([_prediction([0.02, 0.05], spec)]))
    report_rows = design_sections(SimpleNamespace(requirements=rows))["extra_requirements"]
    by = {r.name: r for r in report_rows}
    for row in rows:
        got = by[row["name"]]
        assert got.sense == row["sense"] and got.required == row["required"]
        assert got.passed == row["passed"]  # the report judges as the design did
        unit = (
            "deg/s" if row["name"].endswith("[deg/s]") else "deg" if "[deg]" in row["name"] else "1"
        )
        assert got.unit == unit
        assert got.where == "design, linear prediction on the full-order loop"
