"""The blackboard: data one state hands to the next (the piece a search chose, then
grasped by the next state), under typed keys, safe from any thread."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.tasks.state import check_name

T = TypeVar("T")
_MISSING: Any = object()


@dataclass(frozen=True)
class BlackboardKey(Generic[T]):
    """A typed slot on the blackboard: ``TARGET = BlackboardKey("target", Piece)``.

    Attributes:
        name: the slot's name.
        type: the type its values must have.
    """

    name: str
    type: type[T]

    def __post_init__(self) -> None:
        check_name("blackboard key", self.name)


class Blackboard:
    """Data shared between states, under typed keys; safe from any thread.

    A concurrent container gives each of its machines a :meth:`fork`: its own slots
    (the piece it works on), with the ``shared`` keys (the pieces done) read and
    written through to this one."""

    def __init__(self) -> None:
        self._values: dict[str, tuple[BlackboardKey[Any], Any]] = {}
        self._lock = threading.Lock()
        self._updates = threading.Lock()  # for read-modify-write; not held by get/set
        self._parent: Blackboard | None = None
        self._shared: frozenset[str] = frozenset()

    def fork(self, shared: tuple[BlackboardKey[Any], ...] = ()) -> Blackboard:
        """A blackboard of its own, but for the ``shared`` keys, which stay this one's."""
        child = Blackboard()
        child._parent, child._shared = self, frozenset(k.name for k in shared)
        return child

    def _owner(self, key: BlackboardKey[Any]) -> Blackboard:
        if self._parent is not None and key.name in self._shared:
            return self._parent._owner(key)
        return self

    def update(self, key: BlackboardKey[T], change: Callable[[T | None], T]) -> T:
        """Set ``key`` to ``change(old)`` (``old`` None when unset), atomically: two
        machines adding to a shared tuple at once both get in."""
        board = self._owner(key)
        with board._updates:
            value = change(board.get(key) if key in board else None)
            board.set(key, value)
            return value

    def set(self, key: BlackboardKey[T], value: T) -> None:
        owner = self._owner(key)
        if owner is not self:
            owner.set(key, value)
            return
        if not isinstance(value, key.type):
            raise ConfigurationError(
                f"blackboard key {key.name!r} holds {key.type.__name__}, not {type(value).__name__}"
            )
        with self._lock:
            old = self._values.get(key.name)
            if old is not None and old[0] != key:
                raise ConfigurationError(
                    f"blackboard key {key.name!r} is already used with type "
                    f"{old[0].type.__name__}; give the new key another name"
                )
            self._values[key.name] = (key, value)

    def get(self, key: BlackboardKey[T], default: T = _MISSING) -> T:
        """The value under ``key``; without a default, a missing key is an error that
        lists the keys that are set."""
        owner = self._owner(key)
        if owner is not self:
            return owner.get(key, default)
        with self._lock:
            entry = self._values.get(key.name)
            if entry is None or entry[0] != key:
                if default is not _MISSING:
                    return default
                raise UnknownName("blackboard key", key.name, sorted(self._values))
            value: T = entry[1]
            return value

    def pop(self, key: BlackboardKey[T], default: T = _MISSING) -> T:
        owner = self._owner(key)
        if owner is not self:
            return owner.pop(key, default)
        value = self.get(key, default)
        with self._lock:
            self._values.pop(key.name, None)
        return value

    def __contains__(self, key: BlackboardKey[Any]) -> bool:
        owner = self._owner(key)
        if owner is not self:
            return key in owner
        with self._lock:
            entry = self._values.get(key.name)
            return entry is not None and entry[0] == key

    def clear(self) -> None:
        with self._lock:
            self._values.clear()
