"""Where the robot's time goes: each arm's time split into the parts of the cycle.

A part is a block of robot time one arm spends on one thing (``approach``,
``release``…), marked with :meth:`Timeline.part`. Parts nest, and time goes to the
innermost: the planning inside a pre-grasp move is ``planning``, the rest of it
``pregrasp``. So the spans of one arm never overlap, and with the time no part holds
(``other``) they add up to the run. Trajectory durations are kept beside (the motion
alone: what the cycle would take if the arm never stopped to plan, look or wait).

Robot time is the robot clock's: simulated seconds in the simulator, where time stands
still while the workstation plans (planning then takes no robot time, and its wall
time is kept beside), the ROS clock on a real robot, where it does not.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from rapidbaxter.listeners import Listeners

PARTS = (
    "park",
    "search",
    "focus_move",
    "focus_look",
    "open",
    "pregrasp",
    "last_look",
    "approach",
    "centring",
    "close",
    "held_look",
    "lift",
    "transport",
    "place_look",
    "place_descent",
    "release",
    "retreat",
    "place_check",
    "settle",
    "planning",
    "wait",
)
"""The parts of a pick-and-place cycle, in the order they come (``place_look``: a look
from above the spot, at the box the piece goes into (a calibrated robot) or at the
pieces beside the spot, when their estimates block the way down;
``place_check``: the still image after the retreat that shows the piece stayed where
it was put; ``centring``: the
hand camera's look at the piece between the open fingers, and the hand moved across to
centre it; ``held_look``: the hand camera's look, the fingers closed, at the piece
they hold (:class:`~rapidbaxter.manipulation.aim.AimAcross`); ``settle``: waiting for the arm to come to rest after a motion the
controller reports over; ``wait``: for the other arm to leave room)."""

OTHER = "other"
"""The run's time in no part (deciding, the face, states that mark no part)."""


@dataclass(frozen=True)
class Span:
    """One arm's robot time in one part, ``start`` to ``end`` (s), and the wall time it
    took (s)."""

    arm: str
    part: str
    start: float
    end: float
    wall: float

    @property
    def duration(self) -> float:
        return self.end - self.start


@dataclass
class _Open:
    name: str
    since: float
    wall_since: float


class Timeline:
    """The parts each arm's robot time went to (see the module); safe from any thread
    (each arm's parts are marked by the thread moving it)."""

    def __init__(self, now: Callable[[], float]) -> None:
        self._now = now
        self._lock = threading.Lock()
        self._open: dict[str, list[_Open]] = {}  # each arm's parts entered, innermost last
        self.spans: list[Span] = []
        self.motion: dict[str, float] = {}
        """Robot seconds of trajectory sent to each arm (the motion alone)."""
        self.motion_parts: dict[str, float] = {}
        """The same by the part the arm was in when it was sent (``other``: in none)."""
        self._moving: list[tuple[float, float]] = []  # (sent, ends) of every trajectory
        self.listeners: Listeners[Span] = Listeners()

    @contextmanager
    def part(self, arm: str, name: str) -> Iterator[None]:
        """Mark the block's robot time as ``arm``'s ``name`` (see the module)."""
        if name not in PARTS:
            raise ValueError(f"unknown part {name!r}; the parts are {', '.join(PARTS)}")
        self._enter(arm, name)
        try:
            yield
        finally:
            self._leave(arm)

    def moved(self, arm: str, seconds: float) -> None:
        """``arm`` was sent a trajectory of ``seconds``."""
        now = self._now()
        with self._lock:
            self._moving.append((now, now + seconds))
            self.motion[arm] = self.motion.get(arm, 0.0) + seconds
            stack = self._open.get(arm)
            part = stack[-1].name if stack else OTHER
            self.motion_parts[part] = self.motion_parts.get(part, 0.0) + seconds

    def _enter(self, arm: str, name: str) -> None:
        now, wall = self._now(), time.perf_counter()
        with self._lock:
            stack = self._open.setdefault(arm, [])
            closed = self._close(arm, stack, now, wall) if stack else None
            stack.append(_Open(name, now, wall))
        if closed is not None:
            self.listeners.notify(closed)

    def _leave(self, arm: str) -> None:
        now, wall = self._now(), time.perf_counter()
        with self._lock:
            stack = self._open[arm]
            closed = self._close(arm, stack, now, wall)
            stack.pop()
            if stack:  # the outer part goes on from here
                stack[-1].since, stack[-1].wall_since = now, wall
        if closed is not None:
            self.listeners.notify(closed)

    def _close(self, arm: str, stack: list[_Open], now: float, wall: float) -> Span | None:
        top = stack[-1]
        if now <= top.since and wall - top.wall_since < 1e-4:
            return None  # nothing happened in it
        span = Span(arm, top.name, top.since, now, wall - top.wall_since)
        self.spans.append(span)
        return span

    def totals(self) -> dict[str, float]:
        """Robot seconds by part, summed over the arms, in :data:`PARTS` order."""
        with self._lock:
            spans = list(self.spans)
        return _by_part(spans, lambda s: s.duration)

    def wall(self) -> dict[str, float]:
        """Wall seconds by part, summed over the arms."""
        with self._lock:
            spans = list(self.spans)
        return _by_part(spans, lambda s: s.wall)

    def busy(self) -> float:
        """Robot seconds in which some arm was in some part (the union of the spans)."""
        with self._lock:
            spans = [(s.start, s.end) for s in self.spans]
        return _union(spans)

    def motion_union(self) -> float:
        """Robot seconds in which some arm had a trajectory to follow (two arms moving
        at once count once): the motion alone of a run."""
        with self._lock:
            moving = list(self._moving)
        return _union(moving)

    def breakdown(self, run_seconds: float) -> dict[str, float]:
        """Robot seconds by part over a run of ``run_seconds``, with ``other``: the
        run's time in no part. They add up to the run: while both arms are in parts at
        once (both cameras sweeping, two arms working), each instant is shared evenly
        between the parts it is in (:meth:`totals` counts each arm's in full)."""
        with self._lock:
            spans = [s for s in self.spans if s.end > s.start]
        # A sweep over the spans' ends (an end before a start at the same instant).
        events = sorted(
            [(s.start, 1, i) for i, s in enumerate(spans)]
            + [(s.end, 0, i) for i, s in enumerate(spans)]
        )
        parts = dict.fromkeys(PARTS, 0.0)
        active: set[int] = set()
        last = events[0][0] if events else 0.0
        for t, starts, i in events:
            if active and t > last:
                for j in active:
                    parts[spans[j].part] += (t - last) / len(active)
            last = t
            if starts:
                active.add(i)
            else:
                active.discard(i)
        out = {k: v for k, v in parts.items() if v > 0.0}
        out[OTHER] = max(0.0, run_seconds - self.busy())
        return out


def _union(intervals: Iterable[tuple[float, float]]) -> float:
    total, reach = 0.0, float("-inf")
    for start, end in sorted(intervals):
        if end <= reach:
            continue
        total += end - max(start, reach)
        reach = end
    return total


def _by_part(spans: Iterable[Span], value: Callable[[Span], float]) -> dict[str, float]:
    out = dict.fromkeys(PARTS, 0.0)
    for s in spans:
        out[s.part] += value(s)
    return {k: v for k, v in out.items() if v > 0.0}
