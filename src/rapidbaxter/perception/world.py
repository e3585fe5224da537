"""KnownEnvironment: the perceived world, for the states to query (thesis §4.2).

It holds what perception has found — each object's pose, colour, size, when it was
last seen and by which camera — and answers questions about it: all objects, one by
id, those matching a predicate or a stateful functor ("the ten nearest"), the one
nearest a pose, distances between objects, objects of a colour. Perception replaces
its contents as one snapshot under a writer-preferring readers-writer lock, so
readers never see a half-written state and the writer is never starved.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from readerwriterlock import rwlock

from rapidbaxter.errors import UnknownName
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.workpieces import COLOUR_NAMES, DUPLO_SIZE, colour_of_marker

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PerceivedObject:
    """A piece perception has found.

    Attributes:
        marker_id: the id of its marker.
        name: its name in the planning scene (``piece_<id>``).
        colour: what the marker id says.
        size: (x, y, z) m.
        pose: the piece's centre in the base frame (its marker is on the top face).
        last_seen: robot time of the last image that showed it, s.
        camera: the camera whose estimate this is.
    """

    marker_id: int
    name: str
    colour: str
    size: tuple[float, float, float]
    pose: Pose
    last_seen: float
    camera: str

    @property
    def position(self) -> FloatArray:
        return self.pose.position


@dataclass(frozen=True)
class MarkerType:
    """What a marker id marks. Attributes: colour; size (x, y, z) of the piece, m."""

    colour: str
    size: tuple[float, float, float] = DUPLO_SIZE


class MarkerRegistry:
    """Maps marker ids to what they mark. By default every id of the Duplo scheme
    (``id = 10 · colour index + k``); unknown ids are reported once and ignored."""

    def __init__(self, types: dict[int, MarkerType] | None = None) -> None:
        self._types = dict(types) if types is not None else None
        self._reported: set[int] = set()

    def lookup(self, marker_id: int) -> MarkerType | None:
        if self._types is not None:
            t = self._types.get(marker_id)
        else:
            colour = colour_of_marker(marker_id)
            t = MarkerType(colour) if colour is not None else None
        if t is None and marker_id not in self._reported:
            self._reported.add(marker_id)
            log.warning("marker %d marks nothing known: ignored", marker_id)
        return t

    @property
    def unknown_seen(self) -> frozenset[int]:
        return frozenset(self._reported)


class KnownEnvironment:
    """The perceived objects, safe for many readers and one writer."""

    def __init__(self) -> None:
        self._lock = rwlock.RWLockWrite()  # writer-preferring: perception is never starved
        self._objects: MappingProxyType[int, PerceivedObject] = MappingProxyType({})
        self.version = 0
        """Increases with every update."""

    # ------------------------------------------------------------------ writing

    def replace(self, objects: Iterable[PerceivedObject]) -> None:
        """Make ``objects`` the whole perceived world (one atomic change)."""
        snapshot = MappingProxyType({o.marker_id: o for o in objects})
        with self._lock.gen_wlock():
            self._objects = snapshot
            self.version += 1

    # ------------------------------------------------------------------ reading

    def snapshot(self) -> MappingProxyType[int, PerceivedObject]:
        """All objects by marker id, as one consistent, read-only snapshot."""
        with self._lock.gen_rlock():
            return self._objects

    def objects(self) -> list[PerceivedObject]:
        """All objects, sorted by marker id."""
        snapshot = self.snapshot()  # one snapshot: a replace between two would lose keys
        return [snapshot[k] for k in sorted(snapshot)]

    def get(self, marker_id: int) -> PerceivedObject:
        objs = self.snapshot()
        if marker_id not in objs:
            raise UnknownName("perceived object", str(marker_id), [str(k) for k in sorted(objs)])
        return objs[marker_id]

    def filter(self, predicate: Callable[[PerceivedObject], bool]) -> list[PerceivedObject]:
        """Objects for which ``predicate`` holds, in id order — a function, or a functor
        with state (it is called once per object, in order)."""
        return [o for o in self.objects() if predicate(o)]

    def nearest(
        self, pose: Pose | FloatArray, among: Iterable[PerceivedObject] | None = None
    ) -> PerceivedObject | None:
        """The object nearest a pose or point (None when there are none)."""
        point = pose.position if isinstance(pose, Pose) else np.asarray(pose, dtype=float)
        objs = list(among) if among is not None else self.objects()
        if not objs:
            return None
        return min(objs, key=lambda o: float(np.linalg.norm(o.position - point)))

    def by_distance(self, pose: Pose | FloatArray) -> list[PerceivedObject]:
        """All objects, nearest ``pose`` first."""
        point = pose.position if isinstance(pose, Pose) else np.asarray(pose, dtype=float)
        return sorted(self.objects(), key=lambda o: float(np.linalg.norm(o.position - point)))

    def distance(self, a: int, b: int) -> float:
        """m between the centres of objects ``a`` and ``b`` (marker ids)."""
        objs = self.snapshot()
        return float(np.linalg.norm(self._of(objs, a).position - self._of(objs, b).position))

    def of_colour(self, colour: str) -> list[PerceivedObject]:
        if colour not in COLOUR_NAMES:
            raise UnknownName("colour", colour, COLOUR_NAMES)
        return self.filter(lambda o: o.colour == colour)

    def __len__(self) -> int:
        return len(self.snapshot())

    @staticmethod
    def _of(objs: MappingProxyType[int, PerceivedObject], marker_id: int) -> PerceivedObject:
        if marker_id not in objs:
            raise UnknownName("perceived object", str(marker_id), [str(k) for k in sorted(objs)])
        return objs[marker_id]


class Nearest:
    """A stateful filter: the ``n`` objects nearest ``point`` (thesis §4.2's example).
    Use with :meth:`KnownEnvironment.filter` after sorting, or call :meth:`select`."""

    def __init__(self, point: FloatArray, n: int) -> None:
        self.point = np.asarray(point, dtype=float)
        self.n = n
        self._taken = 0

    def __call__(self, obj: PerceivedObject) -> bool:
        self._taken += 1
        return self._taken <= self.n

    def select(self, env: KnownEnvironment) -> list[PerceivedObject]:
        self._taken = 0
        return [o for o in env.by_distance(self.point) if self(o)]
