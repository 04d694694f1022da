"""The clearance report shows what was computed: embedded figures, the multiloop margin, the
controller summarised (never its matrices), the synthesis status, and FAIL rows that name
their requirement.

Independent references: the poles and zeros of a compensator from closed forms (a rotation
matrix's eigenvalues ``r e^{+-j theta}``, a one-state channel's zero ``a - b c / d``), the
embedded images compared byte for byte with the PNGs drawn, and a requirement the toy loop
cannot meet (a 100 dB multiloop disk margin: the disk gain margin of a loop never exceeds
inf, and alpha = 2 is needed for inf; the torsion-mode law's is finite).
"""

from __future__ import annotations

import base64
import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from aeroservo.controllers import StateSpaceController, StaticOutputFeedback
from aeroservo.design.plant import torsion_mode_model
from aeroservo.report import AttachedFigure, Report, render_html, write_report
from aeroservo.report.writer import read_report
from aeroservo.verify.envelope import EnvelopeRequirements, certify_envelope
from aeroservo.verify.report import (
    controller_summary,
    design_sections,
    envelope_report,
    envelope_sections,
)


def _png(label: str) -> bytes:
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.0, 1.5), dpi=50)
    FigureCanvasAgg(fig)
    fig.subplots().set_title(label)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


@pytest.fixture(scope="module")
def toy_envelope():
    law = StaticOutputFeedback(["twist_rate_rad_s"], [[0.05]])
    req = EnvelopeRequirements(min_damping_ratio=0.02, disk_margin_db=100.0)
    return certify_envelope(
        None, law, 50.0, 60.0, model_at=lambda v: torsion_mode_model(), requirements=req
    ), law


def test_html_embeds_every_figure_made(tmp_path, toy_envelope):
    env, law = toy_envelope
    pngs = {"monte_carlo.png": _png("mc"), "gust_ladder.png": _png("ladder")}
    attached = tuple(AttachedFigure.from_png(n, n, b, "toy") for n, b in pngs.items())
    report = envelope_report(env, controller=law, case_name="toy")
    report = Report(**{**report.__dict__, "attached_figures": attached})
    files = write_report(report, tmp_path)
    page = files.html.read_text()
    sources = re.findall(r'<img src="data:image/png;base64,([^"]+)"', page)
    decoded = [base64.b64decode(s) for s in sources]
    for name, png in pngs.items():
        assert png in decoded  # the histogram and the ladder, inline
        assert (tmp_path / name).read_bytes() == png  # and beside the report
        assert f'href="{name}"' in page
    # the envelope curve, the loop (Bode/Nyquist/Nichols) and the margins are inline too
    for alt in ("minimum damping versus speed", "Bode, Nyquist and Nichols", "margins versus"):
        assert re.search(rf'<img src="data:image/png;base64,[^"]+"[^>]*alt="{alt}', page)
    assert "http://" not in page.replace("http://www.w3.org", "")  # nothing from outside
    # the JSON twin renders the same figures
    again = render_html(read_report(files.json))
    assert len(re.findall(r'<img src="data:image/png;base64,', again)) == len(sources)


def test_fail_row_names_the_multiloop_requirement(toy_envelope):
    env, law = toy_envelope
    assert "disk_margin_db (multiloop at the sensors)" in env.failures
    rows = {r.name: r for r in envelope_sections(env)["requirements"]}
    row = rows["envelope: disk_margin_db (multiloop at the sensors)"]
    assert row.passed is False and row.required == 100.0
    worst = min(p.certificate.multiloop_disk_gain_margin_db for p in env.points)
    assert row.achieved == pytest.approx(worst)
    page = render_html(envelope_report(env, controller=law))
    assert re.search(
        r'<tr class="fail">\s*<td>envelope: disk_margin_db \(multiloop at the sensors\)</td>', page
    )
    # one sensor: the multiloop margin at the sensors is the loop's own disk margin
    for p in env.points:
        c = p.certificate
        assert c.multiloop_disk_margin == pytest.approx(c.disk_margin, rel=1e-9)
    margins = envelope_sections(env)["margins"]
    assert margins.multiloop_disk_margin.size == len(env.points)
    assert "multiloop disk gain margin [dB]" in page


def test_state_space_law_is_summarised_by_poles_and_zeros(tmp_path):
    r, theta, dt = 0.9, 0.3, 0.01
    A = np.array(
        [[r * math.cos(theta), -r * math.sin(theta)], [r * math.sin(theta), r * math.cos(theta)]]
    )
    A = np.block([[A, np.zeros((2, 1))], [np.zeros((1, 2)), np.array([[0.5]])]])
    B = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])  # sensor 1 reaches the third state only
    C = np.array([[0.0, 0.0, 2.0]])
    D = np.array([[4.0, 0.0]])
    law = StateSpaceController(A, B, C, D, ["twist_rate_rad_s", "bending_velocity_m_s"], dt_s=dt)
    summary = controller_summary(law, file_name="controller.json")
    s_pair = complex(math.log(r), theta) / dt
    poles = sorted(summary.poles, key=lambda q: q["frequency_rad_s"])
    freqs = sorted([abs(s_pair), abs(math.log(0.5) / dt)])
    assert [q["frequency_rad_s"] for q in poles] == pytest.approx(freqs, rel=1e-12)
    pair = next(q for q in poles if q["imag"] > 0)
    assert pair["damping_ratio"] == pytest.approx(-s_pair.real / abs(s_pair), rel=1e-12)
    zeros = [z for z in summary.zeros if z["sensor"] == "twist_rate_rad_s"]
    # channel 1: 2 / (z - 0.5) + 4 = 0 at z = 0.5 - 2 / 4 = 0 (a root at z = 0: no s)
    assert [round(z["real"], 12) for z in zeros] == [0.0]
    assert zeros[0]["frequency_rad_s"] is None
    page = render_html(Report(title="toy", controller=summary))
    assert 'data-name="controller-poles"' in page and 'href="controller.json"' in page
    assert 'data-name="controller-A"' not in page  # the matrices are not printed
    assert page.count('<tr><td class="n">') >= len(summary.poles)
    data = json.loads(
        write_report(Report(title="toy", controller=summary), tmp_path).json.read_text()
    )
    assert np.asarray(data["controller"]["A"]).shape == (3, 3)  # the twin keeps the numbers


def test_synthesis_status_table_marks_a_failed_start():
    starts = [
        {
            "ipopt_status": "Solve_Succeeded",
            "ipopt_iterations": 41,
            "constraint_violation": 0.2,
            "converged": True,
            "objective": 1.5,
            "from_start": False,
            "seconds": 2.0,
        },
        {
            "ipopt_status": "Infeasible_Problem_Detected",
            "ipopt_iterations": 17,
            "constraint_violation": 7.0,
            "converged": False,
            "objective": None,
            "from_start": True,
        },
    ]
    design = SimpleNamespace(
        synthesis=SimpleNamespace(starts=starts, solver={"start": 0}),
        requirements=[
            {
                "name": "synthesis_converged (IPOPT Infeasible_Problem_Detected)",
                "measured": 0.0,
                "required": 1.0,
            },
            {"name": "sensitivity_peak_db", "measured": 7.5, "required": 6.0},
            {"name": "delay_margin_steps", "measured": 2.0, "required": 1.0},
        ],
    )
    sections = design_sections(design)
    assert [s.converged for s in sections["synthesis"]] == [True, False]
    assert [s.kept for s in sections["synthesis"]] == [True, False]
    rows = {r.name: r for r in sections["extra_requirements"]}
    assert rows["sensitivity_peak_db"].sense == "<=" and rows["sensitivity_peak_db"].passed is False
    assert rows["delay_margin_steps"].unit == "steps" and rows["delay_margin_steps"].passed
    report = Report(
        title="toy", synthesis=sections["synthesis"], requirements=sections["extra_requirements"]
    )
    page = render_html(report)
    assert 'data-name="synthesis"' in page
    assert re.search(
        r'<tr class="fail"><td class="n">1</td><td class="code">'
        r"Infeasible_Problem_Detected</td>",
        page,
    )
    assert re.search(
        r'<tr class="fail">\s*<td>synthesis_converged \(IPOPT '
        r"Infeasible_Problem_Detected\)</td>",
        page,
    )
    assert report.verdict == "FAIL"
