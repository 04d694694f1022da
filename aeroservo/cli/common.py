"""Checks and output helpers shared by the CLI commands (the options: :mod:`.options`)."""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import typer

from aeroservo.errors import ArgumentError

__all__ = [
    "check_alpha_or_trim",
    "check_angle_deg",
    "check_out_folder",
    "check_speed",
    "emit_json",
    "emit_or_show",
    "executor_options",
    "parse_gains",
    "rerun_recorder",
]


def parse_gains(text: str) -> tuple[float, float]:
    """``--gains G1,G2`` as two finite floats (one-line ArgumentError otherwise)."""
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 2 or not all(math.isfinite(p) for p in parts):
        raise ArgumentError(f"--gains = {text!r}: expected two finite numbers G1,G2 (e.g. -5,50)")
    return parts[0], parts[1]


def check_speed(speed_m_s: float, option: str = "--speed") -> float:
    """``speed_m_s`` if it is a finite speed > 0 [m/s], else a one-line ArgumentError.

    Examples
    --------
    >>> check_speed(120.0)
    120.0
    >>> check_speed(-1.0)
    Traceback (most recent call last):
    ...
    aeroservo.errors.ArgumentError: --speed = -1.0: must be a finite speed > 0 m/s
    """
    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise ArgumentError(f"{option} = {speed_m_s!r}: must be a finite speed > 0 m/s")
    return speed_m_s


def check_angle_deg(angle_deg: float, option: str = "--alpha-deg") -> float:
    """``angle_deg`` if it is finite [deg], else a one-line ArgumentError.

    Examples
    --------
    >>> check_angle_deg(2.5)
    2.5
    >>> check_angle_deg(float("nan"))
    Traceback (most recent call last):
    ...
    aeroservo.errors.ArgumentError: --alpha-deg = nan: must be a finite angle
    """
    if not math.isfinite(angle_deg):
        raise ArgumentError(f"{option} = {angle_deg!r}: must be a finite angle")
    return angle_deg


def check_alpha_or_trim(alpha_deg: float | None, trim_lift_N: float | None) -> None:
    """A speed sweep flies at a fixed ``--alpha-deg`` (|alpha| < 30 deg) or ``--trim-lift-N``.

    One-line ArgumentError when both are given or the angle is out of range; neither given
    is the command's to decide.

    Examples
    --------
    >>> check_alpha_or_trim(2.0, None)
    >>> check_alpha_or_trim(2.0, 500.0)
    Traceback (most recent call last):
    ...
    aeroservo.errors.ArgumentError: --alpha-deg and --trim-lift-N exclude each other; give one
    """
    if alpha_deg is not None and trim_lift_N is not None:
        raise ArgumentError("--alpha-deg and --trim-lift-N exclude each other; give one")
    if alpha_deg is not None and not (math.isfinite(alpha_deg) and abs(alpha_deg) < 30):
        raise ArgumentError(f"--alpha-deg = {alpha_deg!r}: allowed |alpha| < 30 deg")


def check_out_folder(out, option: str = "--out"):
    """``out`` (None or a path) if its folder exists, else a one-line ArgumentError.

    Examples
    --------
    >>> check_out_folder(None) is None
    True
    >>> check_out_folder("/no/such/f.png")
    Traceback (most recent call last):
    ...
    aeroservo.errors.ArgumentError: --out = '/no/such/f.png': folder '/no/such' does not exist
    """
    if out is not None and not Path(out).parent.is_dir():
        raise ArgumentError(
            f"{option} = {str(out)!r}: folder {str(Path(out).parent)!r} does not exist"
        )
    return out


def rerun_recorder(rerun, *, spawn: bool = False):
    """A context with an open Rerun recorder on ``--rerun``'s path, or None without one.

    The recorder (:class:`aeroservo.recording.RunRecorder`) opens on entering the ``with``
    block and closes on leaving it, also on an error.

    Examples
    --------
    >>> with rerun_recorder(None) as recorder:
    ...     print(recorder)
    None
    """
    if rerun is None:
        return contextlib.nullcontext()
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.recording import RunRecorder

    return RunRecorder(rerun, spawn=spawn)


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        return _plain(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None  # JSON has no NaN/inf
    return obj


def emit_json(payload: dict) -> None:
    """Print ``payload`` as one JSON object (numpy values converted, non-finite -> null)."""
    typer.echo(json.dumps(_plain(payload), indent=2))


def emit_or_show(summary: dict, as_json: bool, show: Callable[[dict], None]) -> None:
    """``summary`` as one JSON object under ``--json`` (:func:`emit_json`), else ``show(summary)``.

    Examples
    --------
    >>> emit_or_show({"speed_m_s": 60.0}, False, lambda s: print(f"{s['speed_m_s']:g} m/s"))
    60 m/s
    >>> emit_or_show({"speed_m_s": float("nan")}, True, print)
    {
      "speed_m_s": null
    }
    """
    if as_json:
        emit_json(summary)
    else:
        show(summary)


def executor_options(workers: int | None, scheduler: str | None, *, serial: bool = True):
    """``--workers``/``--scheduler`` as :class:`aeroservo.sweeps.ExecutorOptions`.

    Neither given: serial in this process when ``serial`` (a cluster costs seconds to start
    and warm, more than a short run gains), else the executor's own default (one worker per
    core). Both given, or a bad value: the executor's one-line CaseError.
    """
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.sweeps import ExecutorOptions

    if serial and workers is None and scheduler is None:
        workers = 0
    return ExecutorOptions(workers=workers, scheduler=scheduler)
