"""Write a :class:`~aeroservo.report.model.Report` as one self-contained HTML file + JSON twin.

The HTML is rendered by jinja2 (autoescape on, undefined names are errors) from the package
template ``templates/report.html.j2``; figures are embedded as base64 PNG, styles inline, and a
Content-Security-Policy forbids anything from outside, so the one file is the whole report.
``report.json`` holds the same numbers (SI; non-finite values as ``null``).
"""

from __future__ import annotations

import base64
import dataclasses
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

import jinja2
import numpy as np

from aeroservo.fileio import atomic_write
from aeroservo.report import figures, model
from aeroservo.report.model import Report, ReportError, unit_of

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "ReportFiles",
    "read_report",
    "render_html",
    "report_from_dict",
    "report_to_dict",
    "write_report",
]

FORMAT = "aeroservo-report"
FORMAT_VERSION = 1


@dataclasses.dataclass(frozen=True)
class ReportFiles:
    """Paths written by :func:`write_report` (``screenshot`` None unless asked for)."""

    html: Path
    json: Path
    screenshot: Path | None = None


# ---------------------------------------------------------------- JSON twin


def _plain(value, where: str):
    """JSON-compatible copy: arrays to lists, non-finite floats to None, complex to re/im."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: _plain(getattr(value, f.name), f"{where}.{f.name}")
            for f in dataclasses.fields(value)
        }
    if isinstance(value, np.ndarray):
        if np.iscomplexobj(value):
            return {"real": _plain(value.real, where), "imag": _plain(value.imag, where)}
        return _plain(value.tolist(), where)
    if isinstance(value, Mapping):
        return {str(k): _plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, complex | np.complexfloating):
        return {"real": _plain(value.real, where), "imag": _plain(value.imag, where)}
    if value is None or isinstance(value, str):
        return value
    raise ReportError(f"{where}: {type(value).__name__} cannot be written to JSON")


#: Keys ``report_to_dict`` derives from a section's fields (dropped again on reading).
_DERIVED = {"gust_rms": ("ratio", "change_percent")}


def report_to_dict(report: Report) -> dict:
    """The report as JSON-compatible data: every field, plus ``verdict`` and ``missing``,
    and per gust case ``ratio`` (closed / open RMS) and ``change_percent``.

    Examples
    --------
    >>> from aeroservo.report.model import Report, requirement
    >>> report = Report(title="toy", case_name="luton1991",
    ...     requirements=(requirement("gain margin", achieved=7.0, required=6.0, unit="dB"),))
    >>> from aeroservo.report.writer import report_to_dict
    >>> data = report_to_dict(report)
    >>> data["format_version"] > 0, data["requirements"][0]["passed"]
    (True, True)
    """
    data = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "verdict": report.verdict,
        "missing": report.missing(),
        **_plain(report, "report"),
    }
    for g, out in zip(report.gust_rms, data["gust_rms"], strict=True):
        out["ratio"] = _plain(g.ratio(), "report.gust_rms.ratio")
        out["change_percent"] = _plain(g.change_percent(), "report.gust_rms.change_percent")
    return data


#: Report fields holding one section, and the section's class.
_SECTIONS = {
    "plant": model.PlantSummary,
    "controller": model.ControllerSummary,
    "open_loop_flutter": model.FlutterBranches,
    "closed_loop_flutter": model.FlutterBranches,
    "margins": model.MarginsVsSpeed,
    "envelope": model.EnvelopeCurve,
    "loop": model.LoopResponse,
    "actuator": model.ActuatorUsage,
}
#: (class, field) holding a tuple of sections, and the class of each.
_LISTS = {
    (Report, "requirements"): model.Requirement,
    (Report, "root_loci"): model.RootLocusData,
    (Report, "runs"): model.VerificationRun,
    (Report, "gust_rms"): model.GustRMS,
    (Report, "synthesis"): model.SynthesisStart,
    (Report, "attached_figures"): model.AttachedFigure,
    (model.PlantSummary, "reductions"): model.Reduction,
    (model.ControllerSummary, "bands"): model.ControllerSummary,
}


def _section(cls, data, where: str):
    if not isinstance(data, Mapping):
        raise ReportError(f"{where}: expected an object, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ReportError(f"{where}: unknown keys {unknown}")
    kwargs = {}
    for key, value in data.items():
        if (cls, key) in _LISTS:
            value = tuple(
                _section(_LISTS[cls, key], v, f"{where}.{key}[{i}]") for i, v in enumerate(value)
            )
        elif isinstance(value, Mapping) and set(value) == {"real", "imag"}:
            value = np.array(value["real"], dtype=float) + 1j * np.array(value["imag"], float)
        kwargs[key] = value
    if cls is model.RootLocusData and kwargs.get("speed_m_s", 0.0) is None:
        kwargs["speed_m_s"] = math.nan
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ReportError(f"{where}: {exc}") from None


def report_from_dict(data: Mapping) -> Report:
    """Inverse of :func:`report_to_dict` (``null`` numbers come back as NaN).

    Examples
    --------
    >>> import math
    >>> from aeroservo.report.model import GustRMS, Report
    >>> gust = GustRMS("1-cos", 74.0, ("tip_twist_rad",), [0.01], [math.nan])
    >>> from aeroservo.report.writer import report_from_dict, report_to_dict
    >>> data = report_to_dict(Report(title="toy", gust_rms=(gust,)))
    >>> data["gust_rms"][0]["closed_loop_rms"]
    [None]
    >>> report_from_dict(data).gust_rms[0].closed_loop_rms
    array([nan])
    """
    if not isinstance(data, Mapping) or data.get("format") != FORMAT:
        raise ReportError(f"report JSON: 'format' is not {FORMAT!r}")
    if data.get("format_version") != FORMAT_VERSION:
        raise ReportError(
            f"report JSON: format_version {data.get('format_version')!r} is not {FORMAT_VERSION}"
        )
    body = {
        k: v for k, v in data.items() if k not in ("format", "format_version", "verdict", "missing")
    }
    for key, derived in _DERIVED.items():
        if isinstance(body.get(key), list):
            body[key] = [
                {k: v for k, v in item.items() if k not in derived}
                if isinstance(item, Mapping)
                else item
                for item in body[key]
            ]
    for key, cls in _SECTIONS.items():
        if body.get(key) is not None:
            body[key] = _section(cls, body[key], f"report.{key}")
    return _section(Report, body, "report")


def read_report(path: str | os.PathLike) -> Report:
    """Load a ``report.json`` written by :func:`write_report` (to render it again).

    Examples
    --------
    >>> from aeroservo.report.model import Report
    >>> report = Report(title="toy", case_name="luton1991")
    >>> import tempfile
    >>> from aeroservo.report.writer import read_report, write_report
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     files = write_report(report, folder)
    ...     read_report(files.json).case_name
    'luton1991'
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ReportError(f"report JSON {str(path)!r}: cannot be read ({exc})") from None
    return report_from_dict(data)


# ---------------------------------------------------------------- formatting for the page


def _num(value, digits: int = 4) -> str:
    if value is None:
        return "—"
    value = float(value)
    if math.isnan(value):
        return "—"
    if math.isinf(value):
        return "∞" if value > 0 else "−∞"
    text = f"{value:.{digits}g}"
    return text.replace("-", "−") if text.startswith("-") else text


def _deg(value_rad, digits: int = 3) -> str:
    return _num(None if value_rad is None else math.degrees(float(value_rad)), digits)


def _flatten(spec: Mapping, prefix: str = "") -> list[tuple[str, str]]:
    rows = []
    for key, value in spec.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            rows.extend(_flatten(value, name + "."))
        else:
            rows.append((name, json.dumps(_plain(value, f"spec.{name}"), ensure_ascii=False)))
    return rows


def _img(png: bytes) -> dict:
    width, height = figures.png_size(png)
    return {
        "src": "data:image/png;base64," + base64.b64encode(png).decode("ascii"),
        "width": width,
        "height": height,
    }


def _figures(report: Report) -> dict:
    figs: dict = {"root_loci": [], "runs": [], "gust_rms": []}
    if report.open_loop_flutter or report.closed_loop_flutter:
        figs["flutter"] = _img(
            figures.flutter_figure(report.open_loop_flutter, report.closed_loop_flutter)
        )
    figs["root_loci"] = [_img(figures.root_locus_figure(r)) for r in report.root_loci]
    if report.margins is not None:
        figs["margins"] = _img(figures.margins_figure(report.margins))
    if report.envelope is not None:
        figs["envelope"] = _img(figures.envelope_figure(report.envelope))
    if report.loop is not None:
        figs["loop"] = _img(figures.loop_figure(report.loop))
    figs["runs"] = [_img(figures.time_history_figure(r)) for r in report.runs]
    figs["gust_rms"] = [_img(figures.gust_rms_figure(g)) for g in report.gust_rms]
    if report.actuator is not None:
        figs["actuator"] = _img(figures.actuator_figure(report.actuator))
    figs["attached"] = [_img(base64.b64decode(f.png_base64)) for f in report.attached_figures]
    return figs


def _key_numbers(report: Report) -> list[tuple[str, str]]:
    """The headline numbers shown beside the verdict."""
    out = []
    ol, cl = report.open_loop_flutter, report.closed_loop_flutter
    if ol is not None:
        out.append(("open-loop flutter speed", _speed(ol)))
    if cl is not None:
        out.append(("closed-loop flutter speed", _speed(cl)))
    if ol is not None and cl is not None and ol.flutter_speed_m_s:
        if cl.flutter_speed_m_s is not None:
            ratio = cl.flutter_speed_m_s / ol.flutter_speed_m_s
            out.append(("closed / open flutter speed", _num(ratio, 3)))
        else:
            ratio = float(cl.speeds_m_s.max()) / ol.flutter_speed_m_s
            out.append(("closed / open flutter speed", f"> {_num(ratio, 3)}"))
    if report.requirements:
        n_ok = sum(r.passed is True for r in report.requirements)
        out.append(("requirements met", f"{n_ok} of {len(report.requirements)}"))
    if report.margins is not None:
        m = report.margins
        out.append(("worst gain margin", f"{_num(_worst(m.gain_margin_db), 3)} dB"))
        out.append(("worst phase margin", f"{_num(_worst(m.phase_margin_deg), 3)} deg"))
        out.append(("worst disk margin α", _num(_worst(m.disk_margin), 3)))
    if report.envelope is not None:
        e = report.envelope
        for label, speed in (
            ("absolute closed-loop flutter speed", e.absolute_flutter_speed_m_s),
            ("robust flutter speed", e.robust_flutter_speed_m_s),
        ):
            top = float(np.max(e.speeds_m_s)) if len(e.speeds_m_s) else math.nan
            out.append((label, f"{_num(speed)} m/s" if speed is not None else f"> {_num(top)} m/s"))
    if report.runs:
        judged = [r for r in report.runs if r.passed is not None]
        n_ok = sum(r.passed for r in judged)
        out.append(("verification runs passed", f"{n_ok} of {len(judged)} judged"))
    if report.actuator is not None and len(report.actuator.runs):
        a = report.actuator
        out.append(
            (
                "peak aileron deflection / rate",
                f"{_num(100 * a.deflection_used().max(), 3)}"
                f" % / {_num(100 * a.rate_used().max(), 3)} % of limit",
            )
        )
    return out


def _worst(values: np.ndarray) -> float | None:
    """Smallest defined value (NaN marks an unstable closed loop; +inf counts)."""
    defined = values[~np.isnan(values)]
    return float(defined.min()) if defined.size else None


def _speed(branches) -> str:
    if branches.flutter_speed_m_s is None:
        return f"none up to {_num(branches.speeds_m_s.max())} m/s"
    w = branches.flutter_frequency_rad_s
    at = f" at {_num(w)} rad/s" if w is not None else ""
    return f"{_num(branches.flutter_speed_m_s)} m/s{at}"


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("aeroservo.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["num"] = _num
    env.filters["deg"] = _deg
    env.globals["unit_of"] = unit_of
    env.globals["math"] = math
    return env


def render_html(report: Report) -> str:
    """The report as one self-contained HTML document (figures embedded).

    Examples
    --------
    >>> from aeroservo.report.model import Report
    >>> report = Report(title="toy", notes=("aileron authority: enough at 120 m/s",))
    >>> from aeroservo.report.writer import render_html
    >>> page = render_html(report)
    >>> page.lstrip().lower().startswith("<!doctype html>"), "aileron authority" in page
    (True, True)
    """
    if not isinstance(report, Report):
        raise ReportError(f"render_html: expected a Report, got {type(report).__name__}")
    template = _environment().get_template("report.html.j2")
    return template.render(
        r=report,
        figs=_figures(report),
        key_numbers=_key_numbers(report),
        spec_rows=_flatten(report.spec) if report.spec is not None else [],
        missing=report.missing(),
    )


# ---------------------------------------------------------------- atomic files


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) onto ``path`` atomically (:func:`aeroservo.fileio.atomic_write`)."""
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_report(
    report: Report, out_dir: str | os.PathLike, *, screenshot: bool = False
) -> ReportFiles:
    """Write ``report.html`` and ``report.json`` into ``out_dir`` (created if absent).

    Both are rendered completely in memory first and each file is replaced atomically, so a
    reader never sees a half-written report. With ``screenshot=True`` headless Chromium also
    writes ``report_screenshot.png``, the first screen (1280 x 900), beside them; a missing
    Chromium is then a :class:`~aeroservo.report.browser.BrowserError`.

    Returns
    -------
    ReportFiles
        The paths written.

    Examples
    --------
    >>> from aeroservo.report.model import Report
    >>> report = Report(title="toy")
    >>> import tempfile
    >>> from pathlib import Path
    >>> from aeroservo.report.writer import write_report
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     files = write_report(report, folder)
    ...     sorted(p.name for p in Path(folder).iterdir())
    ['report.html', 'report.json']
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ReportError(f"write_report out_dir: {str(out)!r} exists and is not a directory")
    data = json.dumps(report_to_dict(report), indent=1, ensure_ascii=False, allow_nan=False)
    page = render_html(report)
    out.mkdir(parents=True, exist_ok=True)
    files = ReportFiles(html=out / "report.html", json=out / "report.json")
    for f in report.attached_figures:  # the PNGs stay beside the one-file report
        target = out / Path(f.file_name).name
        if not target.exists():
            png = base64.b64decode(f.png_base64)
            atomic_write(target, lambda tmp, png=png: tmp.write_bytes(png))
    _write_atomic(files.json, data + "\n")
    _write_atomic(files.html, page)
    if screenshot:
        from aeroservo.report.browser import screenshot as take

        files = dataclasses.replace(files, screenshot=take(files.html))
    return files
