"""Load and save hand specifications as TOML, with an exact round trip.

The file layout mirrors the dataclasses (SI units throughout)::

    name = "my_hand"

    [palm]
    length = 0.07   # L0 [m]
    height = 0.1    # h [m]
    width = 0.05    # b [m]

    [[fingers]]
    base_position = [0.035, 0.1, -0.025]   # MCP joint [m]
    base_rpy = [0.0, 0.0, 0.0]             # [rad]

    [[fingers.phalanges]]                  # proximal, then intermediate, distal
    length = 0.05
    mass = 0.034
    com = 0.025
    inertia = { ixx = 4.25e-07, iyy = 7.083e-06, izz = 7.083e-06 }

Errors name the field path (``fingers[1].phalanges[0].length``, 0-based
indices as in the file), the value, the valid range and the line.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import tomli_w
import tomllib

from multifinger.exceptions import SpecError, SpecFileError
from multifinger.spec.finger import FingerSpec
from multifinger.spec.hand import HandSpec
from multifinger.spec.palm import PalmSpec
from multifinger.spec.phalanx import Inertia, JointLimits, Phalanx

HEADER = (
    "# multifinger hand specification (SI units: m, kg, kg m^2, rad).\n"
    "# Generate its URDF with: multifinger urdf THIS_FILE -o HAND.urdf\n\n"
)


# --------------------------------------------------------------------------- dict -> spec
def _table(data: Any, path: str, cls: type, nested: dict[str, Any]) -> dict[str, Any]:
    """Check ``data`` is a table with only ``cls``'s fields; build nested fields."""
    if not isinstance(data, dict):
        raise SpecError(path, data, "must be a table")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        key = unknown[0]
        raise SpecError(
            _join(path, key), data[key], f"unknown key; valid keys: {', '.join(fields)}"
        )
    kwargs: dict[str, Any] = {}
    for key, f in fields.items():
        if key not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise SpecError(_join(path, key), "<missing>", "this key is required")
            continue
        value = data[key]
        if key in nested:
            value = nested[key](value, _join(path, key))
        kwargs[key] = value
    return kwargs


def _construct(cls: type, kwargs: dict[str, Any], path: str) -> Any:
    try:
        return cls(**kwargs)
    except SpecError as e:
        raise e.within(path) if path else e from None


def _inertia(data: Any, path: str) -> Inertia:
    return _construct(Inertia, _table(data, path, Inertia, {}), path)


def _joint(data: Any, path: str) -> JointLimits:
    return _construct(JointLimits, _table(data, path, JointLimits, {}), path)


def _phalanx(data: Any, path: str) -> Phalanx:
    kwargs = _table(data, path, Phalanx, {"inertia": _inertia, "joint": _joint})
    return _construct(Phalanx, kwargs, path)


def _array(data: Any, path: str, item: Any) -> tuple[Any, ...]:
    if not isinstance(data, list):
        raise SpecError(path, data, "must be an array of tables")
    return tuple(item(x, f"{path}[{i}]") for i, x in enumerate(data))


def _finger(data: Any, path: str) -> FingerSpec:
    kwargs = _table(data, path, FingerSpec, {"phalanges": lambda d, p: _array(d, p, _phalanx)})
    return _construct(FingerSpec, kwargs, path)


def _palm(data: Any, path: str) -> PalmSpec:
    return _construct(PalmSpec, _table(data, path, PalmSpec, {}), path)


def spec_from_dict(data: dict[str, Any]) -> HandSpec:
    """Build a :class:`HandSpec` from the nested dict of a parsed TOML file.

    Raises:
        SpecError: Naming the first invalid, unknown or missing field.
    """
    kwargs = _table(
        data, "", HandSpec, {"palm": _palm, "fingers": lambda d, p: _array(d, p, _finger)}
    )
    return _construct(HandSpec, kwargs, "")


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# --------------------------------------------------------------------------- spec -> dict
def spec_to_dict(spec: HandSpec) -> dict[str, Any]:
    """Return the nested dict that :func:`spec_from_dict` turns back into ``spec``."""

    def convert(obj: Any) -> Any:
        if dataclasses.is_dataclass(obj):
            return {f.name: convert(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        if isinstance(obj, tuple):
            return [convert(x) for x in obj]
        return obj

    return convert(spec)


def dumps_spec(spec: HandSpec) -> str:
    """Serialise a hand specification to TOML text (floats in shortest exact form)."""
    return HEADER + tomli_w.dumps(spec_to_dict(spec))


def save_spec(spec: HandSpec, path: str | Path) -> None:
    """Write a hand specification to a TOML file."""
    Path(path).write_text(dumps_spec(spec), encoding="utf-8")


# --------------------------------------------------------------------------- text -> spec
_LINE_RE = re.compile(r"at line (\d+)")


def loads_spec(text: str, source: str = "<string>") -> HandSpec:
    """Parse TOML text into a :class:`HandSpec`.

    Args:
        text: TOML document.
        source: Name used in error messages (usually the file path).

    Raises:
        SpecFileError: Empty text or a TOML syntax error (with its line).
        SpecError: An invalid field, located to its line where possible.
    """
    if not text.strip():
        raise SpecFileError(source, "the file is empty; expected a TOML hand specification")
    try:
        data = tomllib.loads(text)
    except ValueError as e:  # TOMLDecodeError, or an integer literal over Python's digit limit
        match = _LINE_RE.search(str(e))
        reason = _LINE_RE.sub("", str(e)).replace("(, ", "(").replace(" ()", "").strip()
        raise SpecFileError(
            source, f"TOML syntax error: {reason}", int(match.group(1)) if match else None
        ) from None
    try:
        return spec_from_dict(data)
    except SpecError as e:
        raise e.located(source, locate_field(text, e.field)) from None


def load_spec(path: str | Path) -> HandSpec:
    """Read a hand specification from a TOML file.

    Raises:
        SpecFileError: The file is missing, unreadable, empty or not TOML.
        SpecError: An invalid field, with its line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecFileError(str(p), "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SpecFileError(str(p), f"cannot read the file ({e})") from None
    return loads_spec(text, str(p))


# --------------------------------------------------------------------------- locating lines
_SEGMENT_RE = re.compile(r"([A-Za-z0-9_]+)(?:\[(\d+)\])?")
_HEADER_RE = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\s\"']+?)\s*\]\]?\s*(#.*)?$")
_KEY_RE = re.compile(r"^\s*([A-Za-z0-9_.\"'\s]+?)\s*=")


def _split_field(field: str) -> list[str | int]:
    out: list[str | int] = []
    for part in field.split("."):
        m = _SEGMENT_RE.fullmatch(part)
        if not m:
            return out
        out.append(m.group(1))
        if m.group(2) is not None:
            out.append(int(m.group(2)))
    return out


def locate_field(text: str, field: str) -> int | None:
    """Best-effort 1-based line number of a field path in a TOML document.

    Tracks table headers (``[palm]``, ``[[fingers]]``, ``[[fingers.phalanges]]``)
    and keys, and returns the line whose path shares the longest prefix with
    ``field``; None if nothing matches.
    """
    target = _split_field(field)
    table: list[str | int] = []
    counters: dict[tuple[str | int, ...], int] = {}
    best, best_len = None, 0
    for lineno, line in enumerate(text.splitlines(), start=1):
        header = _HEADER_RE.match(line)
        if header:
            names = [n.strip().strip("\"'") for n in header.group(2).split(".")]
            path: list[str | int] = []
            # Resolve each array-of-tables prefix to its current element.
            for i, n in enumerate(names):
                path.append(n)
                key = tuple(path)
                last = i == len(names) - 1
                if header.group(1) == "[[" and last:
                    counters[key] = counters.get(key, -1) + 1
                    # A new element resets the counters of its sub-arrays.
                    for k in [k for k in counters if len(k) > len(key) and k[: len(key)] == key]:
                        del counters[k]
                    path.append(counters[key])
                elif key in counters:
                    path.append(counters[key])
            table = path
            candidate = table
        else:
            keym = _KEY_RE.match(line)
            if not keym or line.lstrip().startswith("#"):
                continue
            candidate = table + [k.strip().strip("\"'") for k in keym.group(1).split(".")]
        n = _common_prefix(candidate, target)
        if n == len(candidate) and n >= best_len and n > 0:
            best, best_len = lineno, n
    return best


def _common_prefix(a: list[Any], b: list[Any]) -> int:
    n = 0
    for x, y in zip(a, b):
        if x != y:
            break
        n += 1
    return n


__all__ = [
    "dumps_spec",
    "load_spec",
    "loads_spec",
    "locate_field",
    "save_spec",
    "spec_from_dict",
    "spec_to_dict",
]
