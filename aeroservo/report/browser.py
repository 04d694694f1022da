"""Open a written report in headless Chromium: what renders, and a screenshot of the first screen.

Chromium is an operating-system package (Debian: ``apt-get install chromium``), not a Python
dependency; :func:`find_chromium` says clearly when it is absent. The check works without any
browser-automation package: a probe script is inserted into a *copy* of the page, it records
every image's natural size, every table's row count and every error (script errors, failed
resources, ``console.error``, Content-Security-Policy violations) into a ``<pre>`` element on
the load event, and ``chromium --dump-dom`` returns the DOM after load.
"""

from __future__ import annotations

import dataclasses
import html
import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from aeroservo.errors import AeroservoError

__all__ = [
    "BrowserCheck",
    "BrowserError",
    "ChromiumNotFoundError",
    "check_in_browser",
    "find_chromium",
    "screenshot",
]

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
STATUS_ID = "aeroservo-render-status"

# Installed first in <head>, so it sees every later error; capture phase catches resource
# errors (a broken <img> fires "error" on the element, not on window).
_PROBE = """<script>
(function () {
  var errors = [];
  window.addEventListener("error", function (e) {
    var t = e.target;
    errors.push(t && t !== window && t.tagName ? "failed to load " + t.tagName.toLowerCase()
      + " " + String(t.currentSrc || t.src || t.href || "").slice(0, 60) : String(e.message));
  }, true);
  window.addEventListener("unhandledrejection", function (e) { errors.push(String(e.reason)); });
  document.addEventListener("securitypolicyviolation", function (e) {
    errors.push("CSP blocked " + e.violatedDirective + " " + String(e.blockedURI).slice(0, 60));
  });
  ["error", "warn"].forEach(function (level) {
    var original = console[level];
    console[level] = function () {
      errors.push("console." + level + ": " + Array.prototype.join.call(arguments, " "));
      return original.apply(console, arguments);
    };
  });
  window.addEventListener("load", function () {
    var status = {
      title: document.title,
      errors: errors,
      images: Array.prototype.map.call(document.images, function (img) {
        return {alt: img.alt, complete: img.complete, natural_width: img.naturalWidth,
                natural_height: img.naturalHeight, shown_width: img.clientWidth,
                shown_height: img.clientHeight};
      }),
      tables: Array.prototype.map.call(document.querySelectorAll("table"), function (t) {
        return {name: t.getAttribute("data-name") || "", body_rows: t.tBodies.length
                ? t.tBodies[0].rows.length : 0, header_cells: t.tHead
                ? t.tHead.rows[0].cells.length : 0, shown_height: t.clientHeight};
      }),
      resources: performance.getEntriesByType("resource").map(function (r) { return r.name; }),
      sections: Array.prototype.map.call(document.querySelectorAll("section"), function (s) {
        return s.id;
      }),
      verdict: (document.getElementById("verdict") || {}).textContent || null
    };
    var pre = document.createElement("pre");
    pre.id = "%s";
    pre.textContent = JSON.stringify(status);
    document.body.appendChild(pre);
  });
})();
</script>""".replace("%s", STATUS_ID)


class BrowserError(AeroservoError, RuntimeError):
    """Chromium is absent or did not render the page."""


class ChromiumNotFoundError(BrowserError):
    """No Chromium executable on PATH (the tests that need one skip outside CI)."""


@dataclasses.dataclass(frozen=True)
class BrowserCheck:
    """What the browser saw after the page's load event.

    Attributes
    ----------
    title : str
    errors : list of str
        Script errors, failed resources, console errors/warnings, CSP violations.
    images : list of dict
        ``alt``, ``complete``, ``natural_width``, ``natural_height`` [px], ``shown_width``,
        ``shown_height`` [CSS px].
    tables : list of dict
        ``name`` (data-name), ``body_rows``, ``header_cells``, ``shown_height`` [CSS px].
    resources : list of str
        URLs fetched after the document itself (a self-contained report fetches none).
    sections : list of str
        Section ids in page order.
    verdict : str or None
    """

    title: str
    errors: list
    images: list
    tables: list
    resources: list
    sections: list
    verdict: str | None


def find_chromium() -> str:
    """Path of a Chromium executable, or a ChromiumNotFoundError saying how to install one.

    Examples
    --------
    >>> import os
    >>> try:
    ...     path = find_chromium()
    ... except ChromiumNotFoundError as exc:
    ...     path = None
    ...     assert "apt-get install chromium" in str(exc)
    >>> path is None or os.access(path, os.X_OK)
    True
    """
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    raise ChromiumNotFoundError(
        "headless Chromium not found on PATH (looked for " + ", ".join(CANDIDATES) + "): "
        "install the operating system's package (Debian/Ubuntu: 'apt-get install chromium'; "
        "make test does it when run as root)"
    )


def _run(args: list[str], timeout_s: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="aeroservo-chromium-") as profile:
        cmd = [
            find_chromium(),
            "--headless=new",
            "--disable-gpu",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            *args,
        ]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            cmd.insert(2, "--no-sandbox")  # Chromium refuses to start its sandbox as root
        try:
            return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise BrowserError(f"chromium did not finish within {timeout_s:g} s") from None


def _with_probe(page: str) -> str:
    # The report's policy forbids every script; the probed copy allows inline ones only, and
    # the probe goes straight after the policy so that it runs before anything else loads.
    policy = re.search(r'<meta http-equiv="Content-Security-Policy" content="([^"]*)"[^>]*>', page)
    if policy is None:
        head = page.find("<head>")
        if head < 0:
            raise BrowserError("report has no <head> to put the render probe in")
        at = head + len("<head>")
        return page[:at] + "\n" + _PROBE + page[at:]
    allowed = policy.group(1) + "; script-src 'unsafe-inline'"
    tag = policy.group(0).replace(policy.group(1), allowed)
    return page[: policy.start()] + tag + "\n" + _PROBE + page[policy.end() :]


def check_in_browser(html_path: str | os.PathLike, *, timeout_s: float = 60.0) -> BrowserCheck:
    """Load a probed copy of the report in headless Chromium and return what rendered.

    Parameters
    ----------
    html_path : path-like
        The report (``report.html``).
    timeout_s : float
        Longest the browser may take [s].

    Returns
    -------
    BrowserCheck
        What the probe saw: the sections, the figures and whether they decoded.

    Raises
    ------
    BrowserError
        No report at ``html_path``, or the browser rendered no status.
    ChromiumNotFoundError
        No headless Chromium on this machine (:func:`find_chromium`).

    Examples
    --------
    A path that holds no report is refused before any browser starts:

    >>> from aeroservo.report.browser import check_in_browser
    >>> check_in_browser("no/such/report.html")
    Traceback (most recent call last):
    ...
    aeroservo.report.browser.BrowserError: no report at 'no/such/report.html'

    On a written report (tests/report/test_report_browser.py runs it):

    >>> check = check_in_browser("demo_out/velocity/report.html")  # doctest: +SKIP
    """
    src = Path(html_path)
    if not src.is_file():
        raise BrowserError(f"no report at {str(src)!r}")
    with tempfile.TemporaryDirectory(prefix="aeroservo-probe-") as tmp:
        probed = Path(tmp) / src.name
        probed.write_text(_with_probe(src.read_text(encoding="utf-8")), encoding="utf-8")
        done = _run(["--virtual-time-budget=10000", "--dump-dom", probed.as_uri()], timeout_s)
    match = re.search(rf'<pre id="{STATUS_ID}">(.*?)</pre>', done.stdout, re.S)
    if done.returncode != 0 or match is None:
        tail = (done.stderr or "").strip().splitlines()[-3:]
        raise BrowserError(
            f"chromium rendered no status for {src.name} (exit {done.returncode}): "
            + " | ".join(tail)
        )
    status = json.loads(html.unescape(match.group(1)))
    return BrowserCheck(**status)


def screenshot(
    html_path: str | os.PathLike,
    png_path: str | os.PathLike | None = None,
    *,
    window_size: tuple[int, int] = (1280, 900),
    timeout_s: float = 60.0,
) -> Path:
    """PNG of the report's first screen (``window_size`` in CSS px), written beside it.

    ``png_path`` defaults to ``report_screenshot.png`` next to the HTML file; the file is
    replaced atomically.

    Examples
    --------
    >>> from aeroservo.report.browser import screenshot
    >>> screenshot("no/such/report.html")
    Traceback (most recent call last):
    ...
    aeroservo.report.browser.BrowserError: no report at 'no/such/report.html'
    >>> screenshot("demo_out/velocity/report.html")  # doctest: +SKIP
    PosixPath('demo_out/velocity/report_screenshot.png')
    """
    src = Path(html_path)
    if not src.is_file():
        raise BrowserError(f"no report at {str(src)!r}")
    out = Path(png_path) if png_path is not None else src.with_name(src.stem + "_screenshot.png")
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".png", dir=out.parent)
    os.close(fd)
    try:
        width, height = window_size
        done = _run(
            [f"--screenshot={tmp}", f"--window-size={width},{height}", src.resolve().as_uri()],
            timeout_s,
        )
        if done.returncode != 0 or os.path.getsize(tmp) == 0:
            tail = (done.stderr or "").strip().splitlines()[-3:]
            raise BrowserError(f"chromium wrote no screenshot of {src.name}: " + " | ".join(tail))
        os.replace(tmp, out)
    finally:
        Path(tmp).unlink(missing_ok=True)
    return out
