"""What blind searches have looked at: the views rested at to the end of their dwell
(see :class:`SweepMemory`), so that a later sweep need not look there again while the
scene has not changed."""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from rapidbaxter.geometry import FloatArray


class SweepMemory:
    """The views searches have rested at to the end of their dwell, each with the
    arm's joints there, until :meth:`forget`. A view is known by its arm and its
    camera position (to the millimetre), whatever the area it was planned for; its
    footprint is worked out again from the joints for the area of the search that
    recalls it, and a search of another area need not look where the footprints held
    cover what its view would see. Safe from any thread."""

    def __init__(self) -> None:
        self._views: dict[tuple[str, tuple[int, ...]], FloatArray] = {}
        self._lock = threading.Lock()

    @staticmethod
    def _key(side: str, view: FloatArray) -> tuple[str, tuple[int, ...]]:
        return side, tuple(round(float(v) * 1000) for v in view)

    def remember(self, side: str, view: FloatArray, joints: FloatArray) -> None:
        with self._lock:
            self._views[self._key(side, view)] = np.array(joints, dtype=float)

    def recall(self, side: str, view: FloatArray) -> FloatArray | None:
        """The joints ``side``'s arm rested at to look from ``view``, or None."""
        with self._lock:
            return self._views.get(self._key(side, view))

    def views(self) -> list[tuple[str, FloatArray]]:
        """Every view held: the arm, and its joints there."""
        with self._lock:
            return [(side, q.copy()) for (side, _), q in self._views.items()]

    def forget(self) -> None:
        with self._lock:
            self._views.clear()

    def forget_where(self, saw: Callable[[str, FloatArray], bool]) -> int:
        """Forget the views for which ``saw(side, joints)`` says yes (those that saw
        where something changed); how many."""
        with self._lock:
            held = list(self._views.items())
        gone = [key for key, q in held if saw(key[0], q)]
        with self._lock:
            for key in gone:
                self._views.pop(key, None)
        return len(gone)

    def __len__(self) -> int:
        with self._lock:
            return len(self._views)
