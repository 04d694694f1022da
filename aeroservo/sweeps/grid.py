"""Sweep grids: ``KEY=RANGE`` axes over the dotted case keys of ``--set``.

A grid is the outer product of its axes. Every point's case is built and validated when the
grid is resolved, so a bad grid (unknown key, empty range, a value the schema rejects) fails
with one line naming the key and the value before any work is submitted.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
from collections.abc import Sequence

from aeroservo.config import case_to_toml, load_case, parse_override, with_overrides
from aeroservo.errors import CaseError

__all__ = [
    "GridAxis",
    "GridError",
    "GridPoint",
    "SweepGrid",
    "key_units",
    "parse_axis",
    "parse_values",
    "resolve_grid",
]

#: Largest number of points one axis may have (a typo such as 0:1:1e-6 fails at once).
MAX_AXIS_POINTS = 10_000

#: Unit suffixes of the case keys (docs/case-file.md) -> the ``units`` attribute written.
_UNIT_SUFFIXES = (
    ("_kg_m3", "kg/m^3"),
    ("_kg_m", "kg/m"),
    ("_N_m2", "N m^2"),
    ("_m_s2", "m/s^2"),
    ("_deg_s", "deg/s"),
    ("_deg", "deg"),
    ("_frac", "1"),
    ("_chords", "1"),
    ("_m", "m"),
)


class GridError(CaseError):
    """A ``--grid`` axis that cannot be swept (the key, the value and what is allowed)."""


def key_units(key: str) -> str:
    """The unit of a dotted case key from its suffix (``"1"`` when it has none)."""
    for suffix, unit in _UNIT_SUFFIXES:
        if key.endswith(suffix):
            return unit
    return "1"


@dataclasses.dataclass(frozen=True)
class GridAxis:
    """One swept case key and its values (numbers, booleans or strings), in sweep order."""

    key: str
    values: tuple

    @property
    def units(self) -> str:
        return key_units(self.key)

    def override(self, i: int) -> str:
        """The ``--set`` text that puts value ``i`` of this axis into a case."""
        value = self.values[i]
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, str):
            text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
        else:
            text = repr(value)
        return f"{self.key}={text}"


def _number(text: str, key: str, spec: str) -> float | int:
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise GridError(
            f"--grid {key}={spec}: {text.strip()!r} is not a finite number "
            "(give start:stop:step or a comma list)"
        )
    return value


def _range(spec: str, key: str) -> tuple:
    parts = spec.split(":")
    if len(parts) != 3:
        raise GridError(f"--grid {key}={spec}: a range is start:stop:step (stop included)")
    start, stop, step = (_number(p, key, spec) for p in parts)
    if not step > 0:
        raise GridError(f"--grid {key}={spec}: step = {step!r} must be > 0")
    if stop < start:
        raise GridError(f"--grid {key}={spec}: empty range (stop {stop!r} < start {start!r})")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > MAX_AXIS_POINTS:
        raise GridError(f"--grid {key}={spec}: {n} values; at most {MAX_AXIS_POINTS} per axis")
    if all(isinstance(v, int) for v in (start, stop, step)):
        return tuple(start + step * i for i in range(n))
    # round away the binary noise of start + i*step (0.1 + 2*0.05 -> 0.2, not 0.20000000000000004)
    return tuple(float(f"{start + step * i:.12g}") for i in range(n))


def parse_values(spec: str, key: str = "KEY") -> tuple:
    """Values of a ``--grid`` axis.

    ``start:stop:step`` (stop included; integers stay integers) or a comma list of TOML
    literals (``0.1,0.2``, ``true,false``, ``symmetry,isolated`` — text that is not a TOML
    literal is a string, as in ``--set``).

    Raises
    ------
    GridError
        Empty range or list, step <= 0, a non-number in a range, a table or array value.
    """
    spec = spec.strip()
    if not spec:
        raise GridError(f"--grid {key}=: no values (give start:stop:step or a comma list)")
    if ":" in spec and not spec.startswith(("'", '"')):
        return _range(spec, key)
    values = []
    for item in spec.split(","):
        if not item.strip():
            raise GridError(f"--grid {key}={spec}: empty item in the comma list")
        _, value = parse_override(f"v={item}")
        if isinstance(value, dict | list):
            raise GridError(
                f"--grid {key}={spec}: {item.strip()!r} is a table or an array; an axis takes "
                "numbers, true/false or strings"
            )
        values.append(value)
    if len(set(map(repr, values))) != len(values):
        raise GridError(f"--grid {key}={spec}: repeated value in the list")
    return tuple(values)


def parse_axis(text: str) -> GridAxis:
    """``"sections.cg_offset_m=-0.05:0.10:0.05"`` -> :class:`GridAxis` (syntax only)."""
    if "=" not in text:
        raise GridError(
            f"--grid {text!r}: expected KEY=RANGE (e.g. sections.cg_offset_m=-0.05:0.10:0.05)"
        )
    key, spec = text.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not p.strip() for p in parts):
        raise GridError(
            f"--grid {text!r}: the key must be dotted names such as sections.cg_offset_m"
        )
    return GridAxis(key=key, values=parse_values(spec, key))


@dataclasses.dataclass(frozen=True)
class GridPoint:
    """One point of the grid: its index along every axis and its validated case as TOML."""

    index: tuple[int, ...]
    overrides: tuple[str, ...]
    case_toml: str


@dataclasses.dataclass(frozen=True)
class SweepGrid:
    """The resolved grid: axes (outer product, C order) and every point's case."""

    axes: tuple[GridAxis, ...]
    points: tuple[GridPoint, ...]
    base_toml: str

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.axes)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.axes)


def _check_axis(base, axis: GridAxis) -> None:
    """Validate each value of one axis alone, so the error names this key and value."""
    for i, value in enumerate(axis.values):
        try:
            with_overrides(base, [axis.override(i)])
        except CaseError as exc:
            raise GridError(f"--grid {axis.key} = {value!r}: {exc}") from None


def resolve_grid(case, axes: Sequence[GridAxis | str], overrides: Sequence[str] = ()) -> SweepGrid:
    """Build and validate every point's case.

    Parameters
    ----------
    case : WingCase or str
        The base case (a preset name or TOML path is loaded with ``overrides``).
    axes : sequence of GridAxis or str
        The swept keys (``"KEY=RANGE"`` strings are parsed with :func:`parse_axis`).
    overrides : sequence of str
        ``--set`` overrides of the base case (only when ``case`` is a name or path).

    Raises
    ------
    GridError
        A bad axis or a value the case schema rejects (one line naming key and value).
    """
    if isinstance(case, str):
        base = load_case(case, list(overrides))
    else:
        base = with_overrides(case, list(overrides)) if overrides else case
    parsed = tuple(parse_axis(a) if isinstance(a, str) else a for a in axes)
    if not parsed:
        raise GridError("no --grid axis given (e.g. --grid sections.cg_offset_m=-0.05:0.10:0.05)")
    keys = [a.key for a in parsed]
    for key in keys:
        if keys.count(key) > 1:
            raise GridError(f"--grid {key}: the key is given twice; give each key once")
    for axis in parsed:
        _check_axis(base, axis)
    points = []
    for index in itertools.product(*(range(len(a.values)) for a in parsed)):
        texts = tuple(a.override(i) for a, i in zip(parsed, index, strict=True))
        try:
            point_case = with_overrides(base, list(texts))
        except CaseError as exc:  # a combination that the schema rejects (e.g. spans)
            raise GridError(f"--grid point {', '.join(texts)}: {exc}") from None
        points.append(GridPoint(index=index, overrides=texts, case_toml=case_to_toml(point_case)))
    return SweepGrid(axes=parsed, points=tuple(points), base_toml=case_to_toml(base))
