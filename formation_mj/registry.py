"""One small registry class: named entries (laws, robot types, presets, references).

A `Registry` maps names to entries and raises on a name registered twice with a different entry
(registering the same entry again is a no-op, so a plugin imported twice is harmless). It loads
nothing by itself: built-in entries register when their modules are imported, user code through
`formation_mj.plugins`, which the API and the CLI call.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind by name; `kind` names them in error messages ("controller", ...)."""

    def __init__(self, kind: str, same: Callable[[T, T], bool] | None = None) -> None:
        self.kind = kind
        self._same = same or (lambda a, b: a is b)
        self._entries: dict[str, T] = {}

    def add(self, name: str, entry: T) -> T:
        """Register `entry` as `name`; the entry already there if it is the same one.

        Raises:
            ValueError: the name is not an identifier, or is taken by another entry.
        """
        if not (isinstance(name, str) and name.isidentifier()):
            raise ValueError(f"{self.kind} name must be an identifier, got {name!r}")
        existing = self._entries.get(name)
        if existing is not None:
            if self._same(existing, entry):
                return existing
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._entries[name] = entry
        return entry

    def __getitem__(self, name: str) -> T:
        """The entry; KeyError names the known ones."""
        try:
            return self._entries[name]
        except KeyError:
            raise KeyError(f"unknown {self.kind} {name!r}; known: {', '.join(sorted(self._entries))}") from None

    def get(self, name: str, default: T | None = None) -> T | None:
        return self._entries.get(name, default)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def names(self) -> list[str]:
        """The names, in registration order."""
        return list(self._entries)

    def items(self) -> list[tuple[str, T]]:
        return list(self._entries.items())
