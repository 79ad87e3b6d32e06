"""Named entries filed by the modules that define them: the domains (`lsrl_lab.domains`) and the agents
(`lsrl_lab.agents`). A built-in entry's module is imported on first use, so listing the names imports
nothing (`lsrl-lab --help` stays free of numpy and torch)."""

from __future__ import annotations

import importlib
from typing import Generic, TypeVar

from .errors import LsrlError

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind (`kind`, for messages) by their `name`; `builtin` maps a built-in entry's name
    to the module that registers it."""

    def __init__(self, kind: str, entry_type: type, builtin: dict[str, str]):
        self.kind, self.entry_type, self.builtin = kind, entry_type, dict(builtin)
        self._entries: dict[str, T] = {}

    def register(self, entry: T) -> T:
        """File an entry under its name (a second, different entry of that name is refused)."""
        if not isinstance(entry, self.entry_type):
            raise LsrlError(f"register takes a {self.entry_type.__module__}.{self.entry_type.__name__}, "
                            f"got {type(entry).__name__}")
        if self._entries.get(entry.name, entry) != entry:
            raise LsrlError(f"a {self.kind} named {entry.name!r} is registered already")
        self._entries[entry.name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove an entry (a test's toy); unknown names are ignored."""
        self._entries.pop(name, None)

    def names(self) -> list[str]:
        """Every entry's name: the built-in ones first, then the others in the order they were registered."""
        return [*self.builtin, *(n for n in self._entries if n not in self.builtin)]

    def get(self, name: str) -> T:
        """The entry called `name` (a built-in one's module is imported here, on first use)."""
        if name not in self._entries and name in self.builtin:
            importlib.import_module(self.builtin[name])
        if name not in self._entries:
            raise LsrlError(f"unknown {self.kind} {name!r}; choose one of {', '.join(self.names())}")
        return self._entries[name]
