"""Dotted field paths into a scenario: read, set (nested ``dataclasses.replace``), aliases.

A path names a field of the (frozen, nested) :class:`~multifinger.scenarios.Scenario`
dataclasses: ``duration``, ``contact.friction``, ``object.mass``,
``grasp.allocation``; a segment may index a tuple, ``disturbance[0].force[0]``.
Setting a path rebuilds every dataclass on the way with ``dataclasses.replace``,
so each one's own validation (``__post_init__``) runs, and an invalid value is a
:class:`~multifinger.exceptions.SpecError` named by its full path.

A key without a dot that is not a top-level field (``allocation``) is an alias
of the one leaf field of that name in the scenario (``grasp.allocation``); an
ambiguous alias (``friction``: ``contact.friction`` or ``grasp.friction``) is
refused, listing the candidates.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
from collections.abc import Iterator
from typing import Any

from multifinger.exceptions import FieldPathError, SpecError

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(-?\d+)\])?$")


def parse_path(path: str) -> list[tuple[str, int | None]]:
    """``"disturbance[0].force"`` -> ``[("disturbance", 0), ("force", None)]``.

    Raises:
        FieldPathError: If a segment is not ``name`` or ``name[index]``.
    """
    if not isinstance(path, str) or not path:
        raise FieldPathError(str(path), "must be a dotted field path such as contact.friction")
    out: list[tuple[str, int | None]] = []
    for segment in path.split("."):
        m = _SEGMENT.match(segment)
        if m is None:
            raise FieldPathError(
                path, f"{segment!r} is not a field name or name[index] (e.g. disturbance[0].force)"
            )
        out.append((m.group(1), None if m.group(2) is None else int(m.group(2))))
    return out


def _field_names(node: Any) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(node) if f.init)


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _what(node: Any, where: str) -> str:
    return f"{where or 'the scenario'} ({type(node).__name__})"


def _child(node: Any, name: str, index: int | None, path: str, where: str) -> Any:
    """The value of ``name[index]`` in dataclass ``node`` (located at ``where``)."""
    if not dataclasses.is_dataclass(node):
        raise FieldPathError(path, f"{where} is a value, not a section with fields")
    names = _field_names(node)
    if name not in names:
        raise FieldPathError(path, f"{_what(node, where)} has no field {name!r}", names)
    value = getattr(node, name)
    if index is None:
        return value
    here = _join(where, name)
    if not isinstance(value, tuple):
        raise FieldPathError(path, f"{here} is not a list, it cannot be indexed")
    if not -len(value) <= index < len(value):
        raise FieldPathError(path, f"{here} has {len(value)} entries, there is no [{index}]")
    return value[index]


def get_path(root: Any, path: str) -> Any:
    """The value at ``path`` in ``root``.

    Raises:
        FieldPathError: If the path names no field (listing the valid ones), or
            goes through a section the scenario does not have (``noise.seed``
            without ``[noise]``).
    """
    node, where = root, ""
    for name, index in parse_path(path):
        if node is None:
            raise FieldPathError(
                path, f"{where} is not set in this scenario (no [{where}] section)"
            )
        node = _child(node, name, index, path, where)
        where = _join(where, name) + ("" if index is None else f"[{index}]")
    return node


def set_path(root: Any, path: str, value: Any) -> Any:
    """A copy of ``root`` with the field at ``path`` set to ``value``.

    Every dataclass from the leaf up to ``root`` is rebuilt with
    :func:`dataclasses.replace`, so each one's validation runs.

    Raises:
        FieldPathError: If the path names no field.
        SpecError: If a dataclass refuses the value, its field named by the
            full path (``contact.friction = -0.1 is invalid: ...``).
    """
    return _set(root, parse_path(path), value, path, "")


def _set(node: Any, segments: list[tuple[str, int | None]], value: Any, path: str, where: str):
    if node is None:
        raise FieldPathError(path, f"{where} is not set in this scenario (no [{where}] section)")
    (name, index), rest = segments[0], segments[1:]
    old = _child(node, name, index, path, where)
    here = _join(where, name) + ("" if index is None else f"[{index}]")
    new = _set(old, rest, value, path, here) if rest else value
    if index is not None:
        items = getattr(node, name)
        new = (*items[: index % len(items)], new, *items[index % len(items) + 1 :])
    try:
        return dataclasses.replace(node, **{name: new})
    except SpecError as e:
        raise (e.within(where) if where else e) from None
    except (TypeError, ValueError, ArithmeticError) as e:  # a check of a foreign type
        raise SpecError(_join(where, name), value, str(e)) from None


def walk_fields(root: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Every ``(path, value)`` below ``root``: fields, tuple entries, recursively.

    Sections (dataclasses) are yielded and then entered; ``None`` sections
    are yielded and not entered.
    """
    if not dataclasses.is_dataclass(root):
        return
    for name in _field_names(root):
        value = getattr(root, name)
        path = _join(prefix, name)
        yield path, value
        if dataclasses.is_dataclass(value):
            yield from walk_fields(value, path)
        elif isinstance(value, tuple):
            for i, item in enumerate(value):
                if dataclasses.is_dataclass(item):
                    yield f"{path}[{i}]", item
                    yield from walk_fields(item, f"{path}[{i}]")


def leaf_paths(root: Any) -> list[str]:
    """Paths of the settable leaves (not sections), excluding tuple entries."""
    return [
        p for p, value in walk_fields(root) if "[" not in p and not dataclasses.is_dataclass(value)
    ]


def resolve_key(root: Any, key: str) -> str:
    """The canonical dotted path of ``key`` (a path, or an unambiguous leaf alias).

    Raises:
        FieldPathError: If ``key`` names no field, or an alias matches several
            (the candidates are listed).
    """
    segments = parse_path(key)
    top = _field_names(root)
    if len(segments) > 1 or segments[0][0] in top:
        get_path(root, key)  # exists
        return key
    name, index = segments[0]
    matches = [p for p in leaf_paths(root) if p.rsplit(".", 1)[-1] == name]
    if len(matches) == 1:
        path = matches[0] + ("" if index is None else f"[{index}]")
        get_path(root, path)
        return path
    if matches:
        raise FieldPathError(key, "is ambiguous: give the dotted path", tuple(matches))
    raise FieldPathError(key, "is not a field of the scenario", tuple(leaf_paths(root)))


def is_number(value: Any) -> bool:
    """A real number that is not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _annotation(root: Any, path: str) -> str:
    """The declared type of the field at ``path``, as written (``"float | None"``)."""
    parent_path, _, name = path.rpartition(".")
    parent = get_path(root, parent_path) if parent_path else root
    name = name.split("[", 1)[0]
    for f in dataclasses.fields(parent):
        if f.name == name:
            return f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    return ""


def numeric_field(root: Any, path: str) -> type:
    """``int`` or ``float``: the type a varied value at ``path`` is cast to.

    Raises:
        FieldPathError: If the field holds no number (a name, a section, a list).
    """
    value = get_path(root, path)
    if is_number(value):
        return int if isinstance(value, int) else float
    if value is None and _annotation(root, path) == "int | None":
        return int  # an optional count left at its default (substeps: chosen)
    if value is None and _annotation(root, path) == "float | None":
        return float  # an optional number left at its default (tangential_stiffness)
    raise FieldPathError(
        path, f"holds {value!r}, not a number: only numeric fields can be varied over a range"
    )


def coerce(root: Any, path: str, text: str) -> Any:
    """Parse ``text`` as a value of the field at ``path`` (by its current type).

    Numbers stay numbers (``3`` for an integer field), ``true``/``false`` are
    booleans, ``none`` is None, anything else is a string.

    Raises:
        FieldPathError: If the path names no field.
        SpecError: If the text is not a value of the field's type.
    """
    current = get_path(root, path)
    t = text.strip()
    if t.lower() in ("none", "null"):
        return None
    if isinstance(current, bool) or t.lower() in ("true", "false"):
        if t.lower() not in ("true", "false"):
            raise SpecError(path, text, "must be true or false")
        return t.lower() == "true"
    if is_number(current) or current is None:
        try:
            number = float(t)
        except ValueError:
            if current is None:
                return t
            raise SpecError(path, text, "must be a number") from None
        if isinstance(current, int) and number.is_integer():
            return int(number)
        if isinstance(current, int):
            raise SpecError(path, text, "must be an integer")
        if not math.isfinite(number):
            raise SpecError(path, text, "must be a finite number")
        return number
    return t


#: A unit in a docstring's field entry: ``[N/m]``, ``[kg m^2]`` (not a shape such as ``(3,)``).
_UNIT = re.compile(r"\[([^\[\]]{1,24})\]")
#: Words of a field entry that make the quantity dimensionless.
_DIMENSIONLESS = re.compile(
    r"coefficient|ratio|factor|fraction|exponent|relative|\bμ\b|\bmu\b|ζ|number of|count",
    re.IGNORECASE,
)


def _field_doc(cls: type, name: str) -> str:
    """The text of field ``name`` in the ``Args:``/``Attributes:`` of ``cls``'s docstring."""
    for klass in cls.__mro__:
        doc = inspect.getdoc(klass) or ""
        lines = doc.splitlines()
        for i, line in enumerate(lines):
            m = re.match(rf"^(\s*){re.escape(name)}(?: \([^)]*\))?: ?(.*)$", line)
            if m is None:
                continue
            indent = len(m.group(1))
            text = [m.group(2)]
            for more in lines[i + 1 :]:
                if more.strip() and len(more) - len(more.lstrip()) > indent:
                    text.append(more.strip())
                else:
                    break
            return " ".join(text)
    return ""


def field_unit(root: Any, path: str) -> str | None:
    """The unit of the field at ``path``, as its section's docstring gives it.

    ``"N/m"`` for ``contact.stiffness`` (``stiffness: Normal stiffness k
    [N/m]``; brackets inside code spans do not count), ``"-"`` for a
    dimensionless one (an integer field, or a name or entry that says
    coefficient, ratio, factor, fraction, exponent, relative, μ or ζ), None
    when the docstring says neither.

    Raises:
        FieldPathError: If the path names no field.
    """
    get_path(root, path)  # exists
    parent_path, _, leaf = path.rpartition(".")
    parent = get_path(root, parent_path) if parent_path else root
    name = leaf.split("[", 1)[0]
    text = re.sub(r"``[^`]*``|`[^`]*`", "", _field_doc(type(parent), name))  # not code
    m = _UNIT.search(text)
    if m is not None:
        return m.group(1).strip()
    value = get_path(root, path)
    integer = isinstance(value, int) and not isinstance(value, bool)
    if integer or _DIMENSIONLESS.search(f"{name} {text}"):
        return "-"
    return None


def axis_label(root: Any, path: str) -> str:
    """``contact.stiffness [N/m]``: a varied key and its unit, for a plot axis.

    A field without a documented unit is labelled ``[unit not documented]``
    rather than guessed.
    """
    unit = field_unit(root, path)
    return f"{path} [{unit if unit is not None else 'unit not documented'}]"


def seed_paths(root: Any) -> list[str]:
    """Paths of the integer fields named ``seed`` (or ``*_seed``) anywhere in ``root``."""
    return [
        p
        for p, value in walk_fields(root)
        if re.search(r"(^|[._])seed$", p.rsplit(".", 1)[-1])
        and isinstance(value, int)
        and not isinstance(value, bool)
    ]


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
