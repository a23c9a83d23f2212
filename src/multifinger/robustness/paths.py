"""Dotted field paths into a scenario (moved to :mod:`multifinger.scenarios.field_paths`).

The setter is public in :mod:`multifinger.scenarios` (``set_path``), where
``scenario()`` and ``load_scenario()`` apply dotted overrides with it; this
module keeps the old import path of the robustness campaigns.
"""

from multifinger.scenarios.field_paths import (
    axis_label,
    coerce,
    field_unit,
    get_path,
    is_number,
    leaf_paths,
    numeric_field,
    parse_path,
    resolve_key,
    seed_paths,
    set_path,
    walk_fields,
)

__all__ = [
    "axis_label",
    "coerce",
    "field_unit",
    "get_path",
    "is_number",
    "leaf_paths",
    "numeric_field",
    "parse_path",
    "resolve_key",
    "seed_paths",
    "set_path",
    "walk_fields",
]
