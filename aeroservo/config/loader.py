"""Reading, overriding and writing case descriptions (TOML).

``load_case(spec, overrides)`` accepts a built-in preset name or the path of a TOML file, applies
``dotted.key=value`` overrides (values parsed as TOML literals, falling back to plain strings)
and validates the result. Every failure raises :class:`aeroservo.errors.CaseError` with one line
that names the field, the value and what is allowed.
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from aeroservo.config.schema import (
    SECTION_PROPERTY_NAMES,
    ControlSurface,
    SpanTable,
    WingCase,
)
from aeroservo.errors import CaseError

__all__ = [
    "load_case",
    "case_from_dict",
    "case_to_toml",
    "case_to_dict",
    "with_overrides",
    "list_presets",
    "preset_path",
    "parse_override",
]

_PRESET_PACKAGE = "aeroservo.config.presets"
_MAX_VALUE_CHARS = 60


def list_presets() -> list[str]:
    """Names of the built-in presets (TOML files shipped in ``aeroservo/config/presets``)."""
    folder = resources.files(_PRESET_PACKAGE)
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def preset_path(name: str) -> Path:
    """Path of a built-in preset's TOML file.

    Raises
    ------
    CaseError
        If no preset has this name (the message lists the presets).
    """
    presets = list_presets()
    if name not in presets:
        raise CaseError(
            f"case {name!r}: unknown preset and not a .toml path; presets: {', '.join(presets)}"
        )
    return Path(str(resources.files(_PRESET_PACKAGE).joinpath(f"{name}.toml")))


def _looks_like_path(spec: str) -> bool:
    return spec.endswith(".toml") or os.sep in spec or "/" in spec or Path(spec).is_file()


def _read_toml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise CaseError(
            f"case file {str(path)!r} not found (give a preset name or an existing .toml path)"
        )
    try:
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(
            f"case file {str(path)!r} is not valid TOML: {_one_line(str(exc))}"
        ) from None
    except OSError as exc:
        raise CaseError(f"case file {str(path)!r} cannot be read: {_one_line(str(exc))}") from None


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split one ``dotted.key=value`` override into its key path and parsed value.

    The value is parsed as a TOML literal (``1.5``, ``true``, ``"x"``, ``[1, 2]``,
    ``{span_frac = [0, 1], value = [2, 1]}``); text that is not a TOML literal is kept as a string.

    Raises
    ------
    CaseError
        If the text has no ``=`` or an empty key part.
    """
    if "=" not in text:
        raise CaseError(
            f"--set {text!r}: expected dotted.key=value (e.g. flight.air_density_kg_m3=1.225)"
        )
    key, raw = text.split("=", 1)
    parts = [p.strip() for p in key.strip().split(".")]
    if not key.strip() or any(not p for p in parts):
        raise CaseError(f"--set {text!r}: the key must be dotted names such as geometry.semispan_m")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return parts, value


def _apply_overrides(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    data = json.loads(json.dumps(data))  # deep copy of plain TOML data
    for text in overrides:
        parts, value = parse_override(text)
        node = data
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            elif not isinstance(child, dict):
                where = ".".join(parts[: depth + 1])
                raise CaseError(
                    f"--set {text!r}: {where} is a value, not a table, "
                    f"so it has no key {parts[depth + 1]!r}"
                )
            node = child
        node[parts[-1]] = value
    return data


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _short(value: Any) -> str:
    text = _one_line(repr(value))
    return text if len(text) <= _MAX_VALUE_CHARS else text[: _MAX_VALUE_CHARS - 3] + "..."


def _model_at(loc: Sequence[Any]) -> type[BaseModel] | None:
    """The pydantic model whose field set contains the last element of ``loc``."""
    model: type[BaseModel] | None = WingCase
    for part in loc[:-1]:
        if model is None:
            return None
        if str(part).isdigit():  # an index into a list of tables (control_surfaces)
            continue
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        annotation = field.annotation
        if str(part) == "control_surfaces":
            model = ControlSurface
        elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
            model = annotation
        elif str(part) in SECTION_PROPERTY_NAMES:
            model = SpanTable
        else:
            return None
    return model


def _describe(error: Mapping[str, Any]) -> str:
    loc = [str(p) for p in error["loc"] if not str(p).startswith("function-")]
    path = ".".join(loc) if loc else "<case>"
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "extra_forbidden":
        model = _model_at(loc)
        allowed = ", ".join(model.model_fields) if model is not None else "see docs/case-file.md"
        return f"{path}: unknown key (value {_short(value)}); allowed keys here: {allowed}"
    if kind == "missing":
        return f"{path}: required key is missing"
    allowed = {
        "float_type": "expected a number",
        "float_parsing": "expected a number",
        "finite_number": "must be a finite number (NaN and inf are not allowed)",
        "int_type": "expected an integer",
        "int_parsing": "expected an integer",
        "int_from_float": "expected an integer",
        "bool_type": "expected true or false",
        "string_type": "expected a string",
        "string_too_short": "must not be empty",
        "model_type": "expected a table",
        "model_attributes_type": "expected a table",
        "dict_type": "expected a table",
        "tuple_type": "expected an array of numbers",
        "list_type": "expected an array of numbers",
        "literal_error": f"expected one of {ctx.get('expected', '')}",
        "greater_than": f"must be > {ctx.get('gt')}",
        "greater_than_equal": f"must be >= {ctx.get('ge')}",
        "less_than": f"must be < {ctx.get('lt')}",
        "less_than_equal": f"must be <= {ctx.get('le')}",
    }.get(kind, _one_line(error.get("msg", "invalid value")))
    return f"{path} = {_short(value)}: {allowed}"


def case_from_dict(data: Mapping[str, Any], source: str = "case") -> WingCase:
    """Validate plain TOML-like data into a :class:`WingCase`.

    Parameters
    ----------
    data : mapping
        Nested tables and values as read from TOML.
    source : str
        Where the data came from (named in error messages).

    Raises
    ------
    CaseError
        One line naming the first invalid field, its value and what is allowed.
    """
    try:
        return WingCase.model_validate(dict(data))
    except ValidationError as exc:
        # A misspelt key usually also makes a required key "missing": report the typo first.
        errors = sorted(exc.errors(include_url=False), key=lambda e: e["type"] != "extra_forbidden")
        more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
        raise CaseError(f"{source}: {_describe(errors[0])}{more}") from None


def load_case(spec: str, overrides: Iterable[str] = ()) -> WingCase:
    """Load a case from a preset name or a TOML path, apply overrides and validate.

    Parameters
    ----------
    spec : str
        A preset name (see :func:`list_presets`) or the path of a TOML case file.
    overrides : iterable of str
        ``dotted.key=value`` strings, applied in order (e.g. ``"sections.cg_offset_m=0.1"``).

    Returns
    -------
    WingCase
        The validated, frozen case.

    Raises
    ------
    CaseError
        Unknown preset, missing or malformed file, bad override syntax or invalid field.

    Examples
    --------
    >>> import aeroservo as asv
    >>> case = asv.load_case("luton1991", ["discretisation.n_span=8"])
    >>> case.name, case.discretisation.n_span, case.geometry.semispan_m
    ('luton1991', 8, 10.0)
    """
    if not isinstance(spec, str) or not spec:
        raise CaseError(
            f"case {spec!r}: expected a preset name ({', '.join(list_presets())}) or a .toml path"
        )
    if _looks_like_path(spec):
        path = Path(spec)
        data = _read_toml(path)
        data.setdefault("name", path.stem)
        source = str(path)
    else:
        data = _read_toml(preset_path(spec))
        source = f"preset {spec}"
    overrides = list(overrides)
    if overrides:
        data = _apply_overrides(data, overrides)
        source += " with --set"
    return case_from_dict(data, source)


def with_overrides(case: WingCase, overrides: Iterable[str]) -> WingCase:
    """A new, validated case: ``case`` with ``dotted.key=value`` overrides applied."""
    return case_from_dict(_apply_overrides(case_to_dict(case), overrides), f"case {case.name}")


def case_to_dict(case: WingCase) -> dict[str, Any]:
    """Plain nested data (tables as dicts, arrays as lists) that validates back to ``case``."""
    return json.loads(case.model_dump_json())


def _toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    out = []
    for char in text:
        if char in '"\\':
            out.append("\\" + char)
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):  # cannot happen for a validated case
            raise CaseError(f"cannot write the non-finite number {value!r} to a case file")
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise CaseError(f"cannot write {type(value).__name__} value {_short(value)} to a case file")


def case_to_toml(case: WingCase) -> str:
    """The case as TOML text; :func:`load_case` of that text gives back an equal case."""
    data = case.model_dump()
    lines = [f"name = {_toml_value(data.pop('name'))}"]
    for section, table in data.items():
        rows = table if isinstance(table, list | tuple) else [table]
        header = f"[[{section}]]" if isinstance(table, list | tuple) else f"[{section}]"
        for row in rows:
            lines.append("")
            lines.append(header)
            for key, value in row.items():
                if value is None:  # optional key left at its default (TOML has no null)
                    continue
                lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"
