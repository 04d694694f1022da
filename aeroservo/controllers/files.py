"""Controller files: a small JSON file per controller (format ``aeroservo-controller`` v1).

Keys (docs/control.md, "Controller files"): ``format``, ``format_version``, ``kind``
(``velocity`` | ``static`` | ``statespace`` | ``speed_bands``), ``sensors`` (canonical
names, SI), ``units``
(informative), ``output`` (``aileron_command_rad``) or, for a ``statespace`` law driving
several surfaces, ``outputs`` (``<surface>_command_rad`` per surface), ``gains`` (1 x n_sensors) or
``statespace`` {``A``, ``B``, ``C``, ``D``, ``dt_s`` (0 = continuous), ``states``}, optional
``gain_schedule`` {``speeds_m_s``, ``gains``}, ``bands`` (``speed_bands``: a list of
{``up_to_m_s`` (null for the last band), ``controller`` (a non-banded controller's keys
without ``sensors``)}), ``on_time_s``, ``case`` {``name``, ``sha256``
of the resolved case TOML} and ``design`` {``spec``, ``results``} (free-form).

Floats are written with Python's shortest round-trip representation, so a saved controller
loads back bit-identical.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from aeroservo import signals
from aeroservo.config.loader import case_to_toml
from aeroservo.config.schema import WingCase
from aeroservo.controllers.bands import SpeedBands
from aeroservo.controllers.base import Controller
from aeroservo.controllers.laws import (
    StateSpaceController,
    StaticOutputFeedback,
    VelocityFeedback,
)
from aeroservo.errors import CaseError
from aeroservo.fileio import atomic_write

__all__ = [
    "CONTROLLER_FORMAT",
    "CONTROLLER_FORMAT_VERSION",
    "ControllerFile",
    "case_stamp",
    "controller_from_dict",
    "load_controller",
    "read_controller_file",
    "save_controller",
]

CONTROLLER_FORMAT = "aeroservo-controller"
CONTROLLER_FORMAT_VERSION = 1
_KINDS = ("velocity", "static", "statespace", "speed_bands")


def case_stamp(case) -> dict:
    """``{"name", "sha256"}`` of a case: the sha256 of its resolved TOML text.

    Parameters
    ----------
    case : WingCase, str or mapping
        The case as :func:`aeroservo.config.load_case` returns it, its resolved TOML text
        (``aeroservo.config.case_to_toml(case)``, whose sha256 identifies it), or an existing
        stamp ``{"name": ..., "sha256": ...}``.

    Returns
    -------
    dict
        ``{"name": str, "sha256": str}``; a ``WingCase`` and its TOML text give the same.

    Examples
    --------
    >>> from aeroservo.config import case_to_toml, load_case
    >>> case = load_case("luton1991")
    >>> case_stamp(case) == case_stamp(case_to_toml(case))
    True
    >>> case_stamp(case)["name"]
    'luton1991'
    """
    if isinstance(case, WingCase):
        case = case_to_toml(case)
    if isinstance(case, Mapping):
        if not {"name", "sha256"} <= set(case):
            raise CaseError(f"case stamp {dict(case)!r}: needs 'name' and 'sha256'")
        return {"name": str(case["name"]), "sha256": str(case["sha256"])}
    if not isinstance(case, str):
        raise CaseError(
            f"case = {type(case).__name__}: pass the WingCase (aeroservo.config.load_case), "
            "its resolved TOML (aeroservo.config.case_to_toml(case)) or a {'name', 'sha256'} "
            "stamp"
        )
    try:
        name = str(tomllib.loads(case).get("name", ""))
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"case TOML does not parse ({exc})") from None
    return {"name": name, "sha256": hashlib.sha256(case.encode("utf-8")).hexdigest()}


def _need(data: Mapping, key: str, where: str = "controller file"):
    if key not in data:
        raise CaseError(f"{where}: key {key!r} is missing")
    return data[key]


def controller_from_dict(data: Mapping) -> Controller:
    """The controller described by a controller file's dict (see the module docstring)."""
    if not isinstance(data, Mapping):
        raise CaseError(f"controller: {type(data).__name__} is not a JSON object")
    kind = _need(data, "kind")
    if kind not in _KINDS:
        raise CaseError(f"controller kind = {kind!r}: choose from {list(_KINDS)}")
    output = data.get("output", signals.AILERON_COMMAND)
    if output != signals.AILERON_COMMAND:
        raise CaseError(f"controller output = {output!r}: must be {signals.AILERON_COMMAND!r}")
    sensors = _need(data, "sensors")
    on = data.get("on_time_s", 0.0)
    if kind == "speed_bands":
        return _speed_bands(data, sensors, on)
    if kind == "velocity":
        if [signals.canonical(s) for s in sensors] != list(signals.VELOCITY_SENSORS):
            raise CaseError(
                f"velocity controller sensors = {sensors!r}: must be "
                f"{list(signals.VELOCITY_SENSORS)}"
            )
        gains = _need(data, "gains")
        try:
            (g1, g2), *rest = gains
        except (TypeError, ValueError):
            rest = True
        if rest:
            raise CaseError(f"velocity controller gains = {gains!r}: must be [[g1, g2]]")
        try:
            return VelocityFeedback(float(g1), float(g2), float(on))
        except (TypeError, ValueError):
            raise CaseError(f"velocity controller gains = {gains!r}: must be numbers") from None
    if kind == "static":
        schedule = data.get("gain_schedule")
        speeds = table = None
        if schedule is not None:
            if not isinstance(schedule, Mapping):
                raise CaseError("gain_schedule must be an object {speeds_m_s, gains}")
            speeds = _need(schedule, "speeds_m_s", "gain_schedule")
            table = _need(schedule, "gains", "gain_schedule")
        return StaticOutputFeedback(sensors, _need(data, "gains"), on, speeds, table)
    ss = _need(data, "statespace")
    if not isinstance(ss, Mapping):
        raise CaseError("statespace must be an object {A, B, C, D, dt_s, states}")
    return StateSpaceController(
        _need(ss, "A", "statespace"),
        _need(ss, "B", "statespace"),
        _need(ss, "C", "statespace"),
        _need(ss, "D", "statespace"),
        sensors,
        _need(ss, "dt_s", "statespace"),
        ss.get("states"),
        on_time_s=on,
        outputs=data.get("outputs"),
    )


def _speed_bands(data: Mapping, sensors, on) -> SpeedBands:
    bands = _need(data, "bands")
    if not isinstance(bands, list) or not bands:
        raise CaseError("speed_bands.bands must be a non-empty list of {up_to_m_s, controller}")
    laws, edges = [], []
    for i, band in enumerate(bands):
        if not isinstance(band, Mapping):
            raise CaseError(f"speed_bands.bands[{i}] must be an object {{up_to_m_s, controller}}")
        inner = _need(band, "controller", f"speed_bands.bands[{i}]")
        if not isinstance(inner, Mapping) or inner.get("kind") == "speed_bands":
            raise CaseError(f"speed_bands.bands[{i}].controller must be a non-banded controller")
        laws.append(controller_from_dict({**inner, "sensors": sensors, "on_time_s": on}))
        up = band.get("up_to_m_s")
        if (up is None) != (i == len(bands) - 1):
            raise CaseError(
                f"speed_bands.bands[{i}].up_to_m_s = {up!r}: every band but the last needs "
                "its upper edge [m/s]; the last has none (null)"
            )
        if up is not None:
            edges.append(up)
    return SpeedBands(tuple(laws), tuple(edges), on)


@dataclass(frozen=True)
class ControllerFile:
    """A controller file as read: the controller, the case stamp and the design record."""

    controller: Controller
    case: dict | None = None
    design: dict = field(default_factory=dict)
    format_version: int = CONTROLLER_FORMAT_VERSION


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) onto ``path`` atomically (:func:`aeroservo.fileio.atomic_write`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def save_controller(path, controller: Controller, *, case=None, design=None) -> Path:
    """Write a controller file atomically.

    Parameters
    ----------
    path : path-like
        Destination (``.json``); replaced atomically if it exists.
    controller : Controller
        ``VelocityFeedback``, ``StaticOutputFeedback`` or ``StateSpaceController``.
    case : WingCase, str or mapping, optional
        The case (as :func:`aeroservo.config.load_case` returns it), its resolved TOML
        (``aeroservo.config.case_to_toml(case)``) or its stamp (:func:`case_stamp`); a file
        with a case refuses to load for another case.
    design : mapping, optional
        ``{"spec": ..., "results": ...}`` of the design that produced it (JSON-serialisable).

    Returns
    -------
    pathlib.Path
    """
    if not isinstance(controller, Controller):
        raise CaseError(f"controller = {type(controller).__name__}: not a Controller")
    body = controller.to_dict()
    record = {"format": CONTROLLER_FORMAT, "format_version": CONTROLLER_FORMAT_VERSION}
    record.update(body)
    record["units"] = {name: signals.UNITS.get(name, "") for name in controller.sensors}
    if case is not None:
        record["case"] = case_stamp(case)
    if design is not None:
        record["design"] = dict(design)
    try:
        text = json.dumps(record, indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise CaseError(f"controller file: design is not JSON-serialisable ({exc})") from None
    path = Path(path)
    _write_atomic(path, text)
    return path


def read_controller_file(path) -> ControllerFile:
    """Read and validate a controller file (one-line CaseError on any problem)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CaseError(f"controller file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        reason = str(exc).splitlines()[0]
        raise CaseError(f"controller file {str(path)!r} is not JSON ({reason})") from None
    if not isinstance(data, Mapping) or data.get("format") != CONTROLLER_FORMAT:
        found = data.get("format") if isinstance(data, Mapping) else type(data).__name__
        raise CaseError(f"{str(path)!r}: format = {found!r}, not an {CONTROLLER_FORMAT!r} file")
    version = data.get("format_version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise CaseError(f"{str(path)!r}: format_version = {version!r}: must be an integer >= 1")
    if version > CONTROLLER_FORMAT_VERSION:
        raise CaseError(
            f"{str(path)!r}: format_version = {version} is newer than this aeroservo reads "
            f"({CONTROLLER_FORMAT_VERSION}); update aeroservo"
        )
    try:
        controller = controller_from_dict(data)
    except CaseError as exc:
        raise CaseError(f"{str(path)!r}: {exc}") from None
    case = data.get("case")
    return ControllerFile(
        controller=controller,
        case=None if case is None else case_stamp(case),
        design=dict(data.get("design") or {}),
        format_version=version,
    )


def load_controller(path, *, case=None, speed_m_s=None, dt_s=None) -> Controller:
    """Load a controller file, checked against a case and the march's step.

    Parameters
    ----------
    path : path-like
    case : WingCase, str or mapping, optional
        The case, its resolved TOML or its stamp (:func:`case_stamp`): refuse a file written
        for another case.
    speed_m_s : float, optional
        With ``dt_s``: return the controller bound to this speed [m/s] and step
        (``for_march``: gain schedule evaluated, continuous controller discretised).
    dt_s : float, optional
        The march's step [s]: refuse a discrete controller with another sample time.

    Returns
    -------
    Controller
    """
    record = read_controller_file(path)
    controller = record.controller
    if case is not None and record.case is not None:
        expected = case_stamp(case)
        if expected["sha256"] != record.case["sha256"]:
            raise CaseError(
                f"{str(path)!r} was designed for case {record.case['name']!r} "
                f"(sha256 {record.case['sha256'][:12]}...); this case {expected['name']!r} "
                f"differs (sha256 {expected['sha256'][:12]}...)"
            )
    if dt_s is not None:
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise CaseError(f"dt_s = {dt_s!r}: must be > 0 [s]")
        if speed_m_s is not None:
            return controller.for_march(speed_m_s=speed_m_s, dt_s=dt_s)
        controller.check_sample_time(dt_s)
    return controller
