"""One registry class for the task's components (evaders, rewards, observations, start
distributions): named entries in registration order, looked up with an error that names the
config key."""

from __future__ import annotations

from typing import Generic, Protocol, TypeVar

from siege_mj.config import ConfigError


class Named(Protocol):
    name: str


T = TypeVar("T", bound=Named)


class Registry(Generic[T]):
    """The registered ``kind`` entries (an evader, a reward, ...), picked by the config key
    ``key`` (``evader.strategy``, ``reward.kind``, ...)."""

    def __init__(self, kind: str, key: str) -> None:
        self.kind, self.key = kind, key
        self._entries: dict[str, T] = {}

    def register(self, entry: T) -> T:
        """Add ``entry`` under its name (a Python identifier not yet registered); returns it."""
        if not entry.name.isidentifier():
            raise ValueError(f"{self.kind} names must be identifiers, got {entry.name!r}")
        if entry.name in self._entries:
            raise ValueError(f"{self.kind} {entry.name!r} is already registered")
        self._entries[entry.name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove a registered entry (for tests and plugins that replace their own)."""
        del self._entries[name]

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self._entries)

    def get(self, name: str) -> T:
        """The entry registered as ``name``; a :class:`ConfigError` naming the key otherwise."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise ConfigError(f"{self.key} must be one of {self.names()}, got {name!r}") from None

    def functions(self) -> tuple:
        """(register, unregister, names, get): what a component package exports."""
        return self.register, self.unregister, self.names, self.get

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._entries
