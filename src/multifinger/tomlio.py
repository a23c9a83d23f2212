"""TOML plumbing shared by hand specifications and scenarios.

Reading a TOML file into typed dataclasses with errors that name the field
path (``fingers[1].phalanges[0].length``), the value, the valid range, the file
and the line: :func:`table_kwargs` checks a table against a dataclass's fields,
:func:`construct` builds it and prefixes nested errors, :func:`load_document`
reads and parses a file and locates a builder's :class:`SpecError` to its line.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from multifinger.exceptions import SpecError, SpecFileError

T = TypeVar("T")
Builder = Callable[[Any, str], Any]


def table_kwargs(
    data: Any,
    path: str,
    cls: type,
    nested: dict[str, Builder] | None = None,
    exclude: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Check ``data`` is a table holding only ``cls``'s fields; build nested ones.

    Args:
        data: The parsed TOML value.
        path: Field path of ``data`` ("" for the document root).
        cls: A dataclass whose fields are the valid keys.
        nested: Key -> builder ``(value, path) -> object`` for non-scalar fields.
        exclude: Fields that are not read from files (set by the caller).

    Raises:
        SpecError: For a non-table, an unknown key (listing the valid ones) or a
            missing required key.
    """
    nested = nested or {}
    if not isinstance(data, dict):
        raise SpecError(path, data, "must be a table")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in exclude}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        key = unknown[0]
        raise SpecError(join(path, key), data[key], f"unknown key; valid keys: {', '.join(fields)}")
    kwargs: dict[str, Any] = {}
    for key, f in fields.items():
        if key not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise SpecError(join(path, key), "<missing>", "this key is required")
            continue
        value = data[key]
        if key in nested:
            value = nested[key](value, join(path, key))
        kwargs[key] = value
    return kwargs


def construct(cls: Callable[..., T], kwargs: dict[str, Any], path: str) -> T:
    """Call ``cls(**kwargs)``, prefixing a :class:`SpecError`'s field with ``path``."""
    try:
        return cls(**kwargs)
    except SpecError as e:
        raise (e.within(path) if path else e) from None


def dataclass_builder(cls: type, nested: dict[str, Builder] | None = None) -> Builder:
    """A builder ``(value, path) -> cls`` for a table mapping onto ``cls``'s fields."""

    def build(data: Any, path: str) -> Any:
        return construct(cls, table_kwargs(data, path, cls, nested), path)

    return build


def array_builder(item: Builder) -> Builder:
    """A builder for an array whose elements ``item`` builds (as a tuple)."""

    def build(data: Any, path: str) -> tuple[Any, ...]:
        if not isinstance(data, list):
            raise SpecError(path, data, "must be an array of tables")
        return tuple(item(x, f"{path}[{i}]") for i, x in enumerate(data))

    return build


def join(path: str, key: str) -> str:
    """Join a field path and a key: ``join("palm", "length") == "palm.length"``."""
    return f"{path}.{key}" if path else key


_LINE_RE = re.compile(r"at line (\d+)")


def parse_document(text: str, source: str, what: str) -> dict[str, Any]:
    """Parse TOML text; empty text and syntax errors become :class:`SpecFileError`.

    Args:
        text: The document.
        source: Its name in messages (usually the path).
        what: What the document should be, for the empty-file message.
    """
    if not text.strip():
        raise SpecFileError(source, f"the file is empty; expected {what}")
    try:
        return tomllib.loads(text)
    except ValueError as e:  # TOMLDecodeError, or an integer literal over Python's digit limit
        match = _LINE_RE.search(str(e))
        line = int(match.group(1)) if match else None
        duplicate = _duplicate(text, line, str(e))
        if duplicate is not None:
            raise SpecFileError(source, f"TOML syntax error: {duplicate}", line) from None
        reason = _LINE_RE.sub("", str(e)).replace("(, ", "(").replace(" ()", "").strip()
        raise SpecFileError(source, f"TOML syntax error: {reason}", line) from None


def _duplicate(text: str, line: int | None, error: str) -> str | None:
    """A clear message for tomllib's duplicate-key errors ("Cannot overwrite a value")."""
    if line is None:
        return None
    lines = text.splitlines()
    if not 1 <= line <= len(lines):
        return None
    here = lines[line - 1].strip()
    if "Cannot declare" in error and here.startswith("["):
        name = here.strip("[] ").split("#")[0].strip().strip("[] ")
        return f"table [{name}] is declared twice; merge the two into one"
    if "Cannot overwrite" not in error or "=" not in here:
        return None
    key = here.split("=", 1)[0].strip()
    table = ""
    for previous in reversed(lines[: line - 1]):
        p = previous.strip()
        if p.startswith("[") and "=" not in p.split("]")[0]:
            table = p.split("#")[0].strip().strip("[]").strip()
            break
    full = f"{table}.{key}" if table else key
    first = None
    for k in range(line - 2, -1, -1):
        p = lines[k].strip()
        if p.startswith("[") and "=" not in p.split("]")[0]:
            break
        if "=" in p and p.split("=", 1)[0].strip() == key:
            first = k + 1
    where = f" (first set on line {first})" if first else ""
    return f"duplicate key {full!r}{where}: each key may appear once; remove one of them"


def loads_document(text: str, source: str, what: str, build: Callable[[dict[str, Any]], T]) -> T:
    """Parse ``text`` and build it, locating a :class:`SpecError` to its line."""
    data = parse_document(text, source, what)
    try:
        return build(data)
    except SpecError as e:
        if e.source is not None:  # already located (e.g. in an included file)
            raise
        raise e.located(source, locate_field(text, e.field)) from None


def read_document(path: str | Path) -> str:
    """Read a text file; a missing or unreadable file is a :class:`SpecFileError`."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecFileError(str(p), "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SpecFileError(str(p), f"cannot read the file ({e})") from None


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
