"""Data model checks, the JSON twin, the HTML's escaping and self-containment, atomic writes."""

from __future__ import annotations

import base64
import json
import math
import re

import numpy as np
import pytest
import section_model

from aeroservo.errors import AeroservoError
from aeroservo.report import (
    ControllerSummary,
    FlutterBranches,
    MarginsVsSpeed,
    Report,
    ReportError,
    RootLocusData,
    VerificationRun,
    figures,
    read_report,
    render_html,
    report_from_dict,
    report_to_dict,
    requirement,
    write_report,
)


@pytest.fixture(scope="module")
def section_report():
    return section_model.section_report()


@pytest.fixture(scope="module")
def written_report(tmp_path_factory):
    return section_model.written_report(tmp_path_factory)


def test_requirement_computes_pass_and_shortfall():
    low = requirement("flutter damping", achieved=0.018, required=0.03, unit="1")
    assert (low.passed, low.note) == (False, "not met by 0.012")
    high = requirement("peak aileron", achieved=0.2, required=0.26, unit="rad", sense="<=")
    assert (high.passed, high.note) == (True, "margin 0.06 rad")
    none = requirement("gust RMS", achieved=math.nan, required=0.8, unit="1")
    assert none.passed is None and none.achieved is None


def test_verdict_fail_pass_incomplete():
    ok = requirement("a", achieved=1.0, required=0.5, unit="1")
    bad = requirement("b", achieved=0.1, required=0.5, unit="1")
    open_ = requirement("c", achieved=None, required=0.5, unit="1")
    assert Report(requirements=(ok, bad, open_)).verdict == "FAIL"
    assert Report(requirements=(ok,)).verdict == "PASS"
    assert Report(requirements=(ok, open_)).verdict == "INCOMPLETE"
    assert Report().verdict == "INCOMPLETE"


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: FlutterBranches([1.0, 2.0], np.ones((3, 2)), np.ones((2, 2)), ("a", "b")),
         "FlutterBranches.frequencies_rad_s"),
        (lambda: ControllerSummary("pid", ("twist_rate_rad_s",), gains=[[1.0]]),
         "ControllerSummary.kind"),
        (lambda: ControllerSummary("static", ("twist_rate_rad_s",), gains=[[1.0, 2.0]]),
         "ControllerSummary.gains"),
        (lambda: ControllerSummary("static", ("mystery_signal",), gains=[[1.0]]),
         "mystery_signal"),
        (lambda: VerificationRun("r", 100.0, [0.0, 1.0], {"tip_twist_rad": [0.0]}, {}),
         "VerificationRun.linear['tip_twist_rad']"),
        (lambda: MarginsVsSpeed([1.0], [1.0], [1.0, 2.0], [1.0]),
         "MarginsVsSpeed.phase_margin_deg"),
        (lambda: Report(runs=("not a run",)), "Report.runs[0]"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_error_naming_the_field(build, field):
    with pytest.raises(AeroservoError) as err:
        build()
    assert isinstance(err.value, ReportError)
    assert field in str(err.value) and "\n" not in str(err.value)


def test_arrays_are_read_only_copies():
    speeds = np.array([10.0, 20.0])
    b = FlutterBranches(speeds, np.ones((2, 1)), np.zeros((2, 1)), ("B1",))
    speeds[0] = 99.0
    assert b.speeds_m_s[0] == 10.0
    with pytest.raises(ValueError):
        b.speeds_m_s[0] = 1.0


def test_discrete_locus_maps_to_the_s_plane():
    s = np.array([[-0.5 + 10j, -2.0 + 0j]])
    dt = 0.01
    locus = RootLocusData([1.0], np.exp(s * dt), dt_s=dt)
    np.testing.assert_allclose(locus.s_plane(), s, rtol=1e-12)


@pytest.mark.slow
def test_json_twin_holds_the_same_numbers_with_nulls(section_report, written_report):
    data = json.loads(written_report.json.read_text())
    assert data["format"] == "aeroservo-report" and data["verdict"] == section_report.verdict
    ol = data["open_loop_flutter"]
    assert ol["flutter_speed_m_s"] == pytest.approx(
        section_report.open_loop_flutter.flutter_speed_m_s
    )
    np.testing.assert_array_equal(
        ol["damping_ratio"], section_report.open_loop_flutter.damping_ratio
    )
    assert data["margins"]["gain_margin_db"][-1] is None  # unstable closed loop at 90 m/s: NaN
    assert (
        data["requirements"][-1]["achieved"] is None and data["requirements"][-1]["passed"] is None
    )
    z = section_report.root_loci[0].eigenvalues
    np.testing.assert_array_equal(data["root_loci"][0]["eigenvalues"]["imag"], z.imag)
    run = section_report.runs[0]
    np.testing.assert_array_equal(
        data["runs"][0]["nonlinear"]["pitch_rad"], run.nonlinear["pitch_rad"]
    )
    assert data["missing"] == []


def test_non_finite_values_become_null():
    b = FlutterBranches([10.0], [[math.inf]], [[math.nan]], ("B1",))
    data = report_to_dict(Report(open_loop_flutter=b))
    assert data["open_loop_flutter"]["frequencies_rad_s"] == [[None]]
    assert data["open_loop_flutter"]["damping_ratio"] == [[None]]
    json.dumps(data, allow_nan=False)


def test_html_is_self_contained_and_escaped(written_report):
    page = written_report.html.read_text(encoding="utf-8")
    assert "&lt;b&gt;escaped&lt;/b&gt; &amp; kept" in page
    assert "<b>escaped</b>" not in page
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", page)
    assert "<script" not in page  # the page needs no script; its policy forbids them
    assert "default-src 'none'" in page
    assert page.count('src="data:image/png;base64,') == 8


def test_units_in_every_table_header_and_axis(written_report):
    page = written_report.html.read_text(encoding="utf-8")
    headers = ("speed [m/s]", "gain margin [dB]", "phase margin [deg]", "flutter frequency [rad/s]")
    headers += ("peak deflection [deg]", "wall time [s]", "open-loop RMS")
    for header in headers:
        assert header in page
    assert "rad/(m/s)" in page  # gain unit of the plunge-rate gain


def test_report_without_verification_renders_and_says_what_is_missing(section_report, tmp_path):
    design_only = Report(
        title="design only",
        controller=section_report.controller,
        open_loop_flutter=section_report.open_loop_flutter,
        closed_loop_flutter=section_report.closed_loop_flutter,
        requirements=section_report.requirements[:2],
    )
    page = render_html(design_only)
    assert "No nonlinear verification runs" in page
    assert "nonlinear verification runs; gust response" in page  # the summary's missing list
    assert page.count("data:image/png;base64,") == 1
    files = write_report(design_only, tmp_path)
    assert json.loads(files.json.read_text())["runs"] == []


def test_write_is_atomic_and_leaves_no_temporaries(section_report, tmp_path, monkeypatch):
    files = write_report(Report(title="first"), tmp_path)
    before = files.html.read_text()

    def broken(report):
        raise RuntimeError("render failed")

    monkeypatch.setattr("aeroservo.report.writer.render_html", broken)
    with pytest.raises(RuntimeError):
        write_report(section_report, tmp_path)
    assert files.html.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html", "report.json"]


def test_out_dir_that_is_a_file_is_refused(tmp_path):
    path = tmp_path / "file"
    path.write_text("x")
    with pytest.raises(ReportError, match="out_dir"):
        write_report(Report(), path)


def test_each_embedded_figure_is_a_png_of_the_stated_width(written_report, section_report):
    page = written_report.html.read_text(encoding="utf-8")
    embedded = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    pngs = [base64.b64decode(text) for text in embedded]
    pngs.append(figures.flutter_figure(None, section_report.closed_loop_flutter))
    for png in pngs:
        width, height = figures.png_size(png)
        assert width == figures.WIDTH_IN * figures.DPI and height > 100


def test_state_space_controller_tables(tmp_path):
    c = ControllerSummary(
        "statespace",
        ("bending_acceleration_m_s2",),
        A=[[-1.0, 0.0], [0.0, -2.0]],
        B=[[1.0], [0.5]],
        C=[[0.1, 0.2]],
        D=[[0.0]],
        dt_s=0.004,
        states=("xc1", "xc2"),
    )
    page = render_html(Report(controller=c))
    # issue 20 item 6: a state-space law is summarised (order, poles, zeros, the file), its
    # matrices never printed as tables (they stay in the controller file and report.json)
    for name in "ABCD":
        assert f'data-name="controller-{name}"' not in page
    assert 'data-name="controller-summary"' in page and "order 2" in page
    assert 'data-name="controller-poles"' in page and "bending_acceleration_m_s2" in page


def test_speed_banded_controller_tables_and_json_round_trip(tmp_path):
    """Each band's law is tabulated under its own speed range, and the JSON twin reads back
    to the same nested summary."""
    ss = ControllerSummary(
        "statespace",
        ("bending_acceleration_m_s2",),
        A=[[-1.0]],
        B=[[1.0]],
        C=[[0.1]],
        D=[[0.0]],
        states=("xc1",),
    )
    gain = ControllerSummary("static", ("bending_acceleration_m_s2",), gains=[[0.002]])
    c = ControllerSummary(
        "speed_bands", ("bending_acceleration_m_s2",), bands=(ss, gain), band_edges_m_s=[92.6]
    )
    report = Report(controller=c)
    page = render_html(report)
    assert 'data-name="band1-controller-summary"' in page and 'data-name="band2-gains"' in page
    assert "Band 1: V &lt; 92.6 m/s" in page and "Band 2: 92.6 m/s ≤ V" in page
    back = report_from_dict(json.loads(json.dumps(report_to_dict(report))))
    assert back.controller.kind == "speed_bands"
    assert [b.kind for b in back.controller.bands] == ["statespace", "static"]
    np.testing.assert_array_equal(back.controller.band_edges_m_s, [92.6])
    with pytest.raises(ReportError, match="1 edges for 1 bands"):
        ControllerSummary("speed_bands", ("twist_rate_rad_s",), bands=(gain,), band_edges_m_s=[1.0])


def test_built_from_sweep_and_locus_results_by_attribute():
    """Attributes as aeroservo's FlutterResult and RootLocus (its EigenBranches) name them."""
    from types import SimpleNamespace

    sweep = SimpleNamespace(
        speeds_m_s=np.array([80.0, 100.0]),
        frequencies_rad_s=np.array([[19.0, 40.0], [19.2, 39.0]]),
        damping_ratio=np.array([[0.004, 0.02], [-0.005, 0.03]]),
        branch_labels=("B1", "T1"),
        flutter_speed_m_s=92.6,
        flutter_frequency_rad_s=19.0,
    )
    b = FlutterBranches.from_sweep(sweep, "open loop")
    assert b.flutter_speed_m_s == 92.6 and b.branch_labels == ("B1", "T1")
    z = np.exp(0.01 * np.array([[-1 + 19j, -1 - 19j, -5.0], [-2 + 20j, -2 - 20j, -4.0]]))
    locus = SimpleNamespace(
        scales=np.array([0.0, 1.0]), branches=SimpleNamespace(eigenvalues=z, dt_s=0.01)
    )
    data = RootLocusData.from_locus(locus, speed_m_s=100.0, keep=[0, 2])
    assert data.eigenvalues.shape == (2, 2) and data.dt_s == 0.01
    np.testing.assert_allclose(data.s_plane()[1], [-2 + 20j, -4.0], atol=1e-9)
    with pytest.raises(ReportError, match="not a sweep result"):
        FlutterBranches.from_sweep(object())


def test_json_reads_back_to_the_same_report(written_report):
    data = json.loads(written_report.json.read_text())
    again = read_report(written_report.json)
    assert report_to_dict(again) == data
    assert again.runs[0].nonlinear.keys() == {"plunge_m", "pitch_rad", "aileron_deflection_rad"}


def test_json_of_another_format_is_refused():
    with pytest.raises(ReportError, match="format"):
        report_from_dict({"format": "aeroservo-controller", "format_version": 1})
    with pytest.raises(ReportError, match=r"report\.margins: unknown keys \['bogus'\]"):
        report_from_dict(
            {"format": "aeroservo-report", "format_version": 1, "margins": {"bogus": 1}}
        )
