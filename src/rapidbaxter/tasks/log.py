"""The events of a run (robot time, kind, what the state said) and the grasp figures
they add up to (thesis table 3)."""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from rapidbaxter.listeners import Listeners


@dataclass(frozen=True)
class Event:
    """One thing that happened in a run: robot time, a kind (``grasp``, ``place``,
    ``skip``…) and what the state that recorded it said about it."""

    time: float
    kind: str
    data: Mapping[str, Any]


@dataclass(frozen=True)
class GraspTally:
    """The grasp figures of a run (thesis table 3).

    Attributes:
        grasps: grasp attempts (each closing of a gripper on a piece, and each attempt
            that found no way to the piece).
        missed: attempts that closed on nothing.
        failed: attempts without a reachable grasp or a plan.
        max_retries: most failed attempts on one piece before it was grasped.
        stage_retries: motion stages retried inside the attempts (planning again,
            or with the pose changed slightly).
        placed: pieces put down where the place strategy said.
        skipped: pieces given up on.
    """

    grasps: int
    missed: int
    failed: int
    max_retries: int
    stage_retries: int
    placed: int
    skipped: int

    @property
    def reliability(self) -> float:
        """Successful grasps / attempts (1.0 with no attempts)."""
        return 1.0 - (self.missed + self.failed) / self.grasps if self.grasps else 1.0


class TaskLog:
    """The events of a run, in order; listeners hear each one as it is recorded
    (a progress bar, an ``events.jsonl`` writer). Safe from any thread."""

    def __init__(self) -> None:
        self._events: list[Event] = []
        self._listeners: Listeners[Event] = Listeners()
        self._lock = threading.Lock()

    def record(self, time: float, kind: str, **data: Any) -> Event:
        event = Event(time, kind, data)
        with self._lock:
            self._events.append(event)
        self._listeners.notify(event)
        return event

    def subscribe(self, callback: Callable[[Event], None]) -> Callable[[], None]:
        """Call ``callback`` with every new event; returns the unsubscribe function."""
        return self._listeners.subscribe(callback)

    def events(self, kind: str | None = None) -> list[Event]:
        with self._lock:
            return [e for e in self._events if kind is None or e.kind == kind]

    def tally(self) -> GraspTally:
        grasps = self.events("grasp")
        results = [str(e.data.get("result")) for e in grasps]
        per_piece: dict[Any, int] = {}
        max_retries = 0
        for e in grasps:
            piece = e.data.get("marker")
            if e.data.get("result") == "success":
                max_retries = max(max_retries, per_piece.pop(piece, 0))
            else:
                per_piece[piece] = per_piece.get(piece, 0) + 1
        return GraspTally(
            grasps=len(grasps),
            missed=results.count("missed"),
            failed=results.count("failure"),
            max_retries=max_retries,
            stage_retries=sum(int(e.data.get("stage_retries", 0)) for e in grasps),
            placed=len([e for e in self.events("place") if e.data.get("result") == "success"]),
            skipped=len(self.events("skip")),
        )
