"""Case description: typed schema, TOML loading, presets and overrides (SI units)."""

from aeroservo.config.loader import (
    case_from_dict,
    case_to_dict,
    case_to_toml,
    list_presets,
    load_case,
    parse_override,
    preset_path,
    with_overrides,
)
from aeroservo.config.ranges import parse_range
from aeroservo.config.schema import (
    POSITIVE_SECTION_PROPERTIES,
    SECTION_PROPERTY_NAMES,
    AeroSettings,
    Aileron,
    ControlSurface,
    Discretisation,
    Flight,
    Geometry,
    Sections,
    SpanTable,
    StructureSettings,
    TaperedSemispan,
    WingCase,
)

__all__ = [
    "load_case",
    "case_from_dict",
    "case_to_dict",
    "case_to_toml",
    "with_overrides",
    "list_presets",
    "preset_path",
    "parse_override",
    "parse_range",
    "WingCase",
    "Geometry",
    "TaperedSemispan",
    "Aileron",
    "ControlSurface",
    "Sections",
    "SpanTable",
    "Flight",
    "StructureSettings",
    "Discretisation",
    "AeroSettings",
    "SECTION_PROPERTY_NAMES",
    "POSITIVE_SECTION_PROPERTIES",
]
