"""Named registries of pluggable kinds: contact laws, objects, references, allocators.

Each family keeps one :class:`Registry`; a class joins it with the
:meth:`Registry.register` decorator where it is defined. Scenario files, the
CLI and the viewer look kinds up by name through the registry, so adding a
kind is adding one file (and importing it from its subpackage's
``__init__``)::

    CONTACT_LAWS = Registry("contact law", key="model")

    @CONTACT_LAWS.register("my_law")
    @dataclass(frozen=True)
    class MyLawSpec: ...
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

from multifinger.exceptions import SpecError

T = TypeVar("T")


class Registry(Generic[T]):
    """A mapping from names to the classes of one family.

    Args:
        kind: What the family is, for messages (``"contact law"``).
        key: The TOML key that names a kind in a table (``"model"``, ``"type"``,
            ``"shape"``), for messages.
    """

    def __init__(self, kind: str, key: str) -> None:
        self.kind = kind
        self.key = key
        self._entries: dict[str, T] = {}

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator adding a class under ``name``.

        Raises:
            ValueError: If ``name`` is taken (a programming error, not user input).
        """

        def add(entry: T) -> T:
            if name in self._entries:
                raise ValueError(f"{self.kind} {name!r} is registered twice")
            self._entries[name] = entry
            return entry

        return add

    def get(self, name: object, field: str | None = None) -> T:
        """The class registered as ``name``.

        Args:
            name: The requested name.
            field: Field path for the error (default: the registry's key).

        Raises:
            SpecError: If ``name`` is unknown; the message lists the valid names.
        """
        if isinstance(name, str) and name in self._entries:
            return self._entries[name]
        shown = "<missing>" if name is None else name
        raise SpecError(
            field or self.key, shown, f"must be a {self.kind}: one of {', '.join(self.names())}"
        )

    def __getitem__(self, name: str) -> T:
        """``registry[name]``: :meth:`get` with the registry's key as the field."""
        return self.get(name)

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)

    def items(self) -> list[tuple[str, T]]:
        """``(name, class)`` pairs, sorted by name."""
        return [(name, self._entries[name]) for name in self.names()]


__all__ = ["Registry"]
