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

# The package exports what its modules export (each module's ``__all__`` is the one list).
from aeroservo.report import browser, model, writer
from aeroservo.report.browser import *  # noqa: F403
from aeroservo.report.model import *  # noqa: F403
from aeroservo.report.writer import *  # noqa: F403

__all__ = [*browser.__all__, *model.__all__, *writer.__all__]
