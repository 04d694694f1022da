"""Clearance reports: a data model, its figures, one self-contained HTML file and a JSON twin.

This is the bottom (results) layer: it imports numpy, matplotlib and jinja2 only, never the
simulator, the design package or the CLI. A workflow fills a :class:`Report` from its design
and verification results and calls :func:`write_report`; :func:`check_in_browser` and
:func:`screenshot` open the written file in headless Chromium (an OS package).

Examples
--------
>>> import tempfile
>>> from aeroservo.report import Report, requirement, write_report
>>> rep = Report(title="example", requirements=(
...     requirement("gain margin", achieved=7.1, required=6.0, unit="dB"),))
>>> files = write_report(rep, tempfile.mkdtemp())
>>> files.html.name, rep.verdict
('report.html', 'PASS')
"""

from aeroservo.report.browser import (
    BrowserCheck,
    BrowserError,
    check_in_browser,
    find_chromium,
    screenshot,
)
from aeroservo.report.model import (
    ActuatorUsage,
    ControllerSummary,
    FlutterBranches,
    GustRMS,
    MarginsVsSpeed,
    PlantSummary,
    Reduction,
    Report,
    ReportError,
    Requirement,
    RootLocusData,
    VerificationRun,
    requirement,
    unit_of,
)
from aeroservo.report.writer import (
    ReportFiles,
    read_report,
    render_html,
    report_from_dict,
    report_to_dict,
    write_report,
)

__all__ = [
    "ActuatorUsage",
    "BrowserCheck",
    "BrowserError",
    "ControllerSummary",
    "FlutterBranches",
    "GustRMS",
    "MarginsVsSpeed",
    "PlantSummary",
    "Reduction",
    "Report",
    "ReportError",
    "ReportFiles",
    "Requirement",
    "RootLocusData",
    "VerificationRun",
    "check_in_browser",
    "find_chromium",
    "read_report",
    "render_html",
    "report_from_dict",
    "report_to_dict",
    "requirement",
    "screenshot",
    "unit_of",
    "write_report",
]
