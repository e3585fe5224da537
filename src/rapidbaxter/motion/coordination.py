"""Two arms moving at once, coordinated in time.

Each arm plans its own motion, short and direct, as when it works alone — with the
other arm where its committed motion will leave it. Before the motion starts, it is
checked against what the other arm will do *over the same time*: the other's
committed trajectory, swept in time (and the other held at its end afterwards). When
they would come nearer than ``margin``, the start is delayed, in steps of ``step``,
until they would not. This is prioritised planning with a reservation of each arm's
timed trajectory (Erdmann and Lozano-Pérez, "On multiple moving objects", 1987) in
its simplest coordination, delaying starts along fixed paths (O'Donnell and
Lozano-Pérez, "Deadlock-free and collision-free coordination of two robot
manipulators", ICRA 1989): a delay of the other's remaining time always works,
because the other's motion was itself checked against this arm held where it is.
The path is never changed, so the motions stay as short as planned alone.

While the arms move, :meth:`ArmCoordinator.check` (called by each arm's move group as
it follows its trajectory) compares the other arm's *actual* joints with its
commitment: an arm that is late (slow, stopped, a controller that reported a false
end) no longer keeps the promise, and the arm whose next moments would bring it
nearer than ``stop_margin`` to where the other really is is stopped.

Distances come from the planner's collision geometry (:mod:`~rapidbaxter.motion.arm_distance`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from rapidbaxter.errors import (
    ActionCancelled,
    ConfigurationError,
    ExecutionFailed,
    PlanningFailed,
)
from rapidbaxter.geometry import FloatArray
from rapidbaxter.model import SIDES
from rapidbaxter.motion.arm_distance import ArmGeometry, box_gap, clearance
from rapidbaxter.motion.scene import PlanningScene
from rapidbaxter.robot import Clock, JointTrajectory

HISTORY = 30.0
"""s of robot time each arm's past promises are kept for (:meth:`ArmCoordinator.promised`;
a search's dwell at a view, the longest while asked about, is about a second)."""


class ArmsConflict(PlanningFailed):
    """No start of the motion within ``max_delay`` keeps the arms ``margin`` apart."""


class OtherArmInTheWay(ExecutionFailed):
    """The arm was stopped: the other arm is not where it promised to be, and going on
    would bring them nearer than the stop margin. Plan again from where it stopped."""


@dataclass(frozen=True)
class CoordinationOptions:
    """How two arms moving at once keep apart.

    Attributes:
        margin: m; planned motions keep the arms at least this far apart at every instant.
        stop_margin: m; an arm is stopped before it comes this near to a late other arm.
        step: s; the time resolution of the check and of the start delays.
        horizon: s; how far ahead the execution check looks.
        lag_tolerance: rad; an arm further than this from its committed trajectory is late.
        max_delay: s; the longest wait for the other arm before giving up.
    """

    margin: float = 0.03
    stop_margin: float = 0.015
    step: float = 0.05
    horizon: float = 0.4
    lag_tolerance: float = 0.05
    max_delay: float = 30.0

    def __post_init__(self) -> None:
        for name in ("margin", "stop_margin", "step", "horizon", "lag_tolerance", "max_delay"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigurationError(f"CoordinationOptions.{name} must be > 0, got {value}")
        if self.stop_margin > self.margin:
            raise ConfigurationError(
                f"CoordinationOptions.stop_margin ({self.stop_margin} m) must not exceed "
                f"margin ({self.margin} m): a planned motion would be stopped at once"
            )


@dataclass(frozen=True)
class Commitment:
    """Where an arm will be: a timed trajectory from robot time ``start``, then held at
    its last point (a commitment of one point is an arm at rest)."""

    side: str
    start: float
    times: FloatArray  # (n,) s from start
    positions: FloatArray  # (n, 7)

    @classmethod
    def rest(cls, side: str, q: FloatArray, at: float) -> Commitment:
        return cls(side, at, np.zeros(1), np.asarray(q, dtype=float)[None, :])

    @classmethod
    def of(cls, side: str, traj: JointTrajectory, start: float) -> Commitment:
        times = np.array([p.time_from_start or 0.0 for p in traj.points], dtype=float)
        return cls(side, start, times, np.array([p.positions for p in traj.points], dtype=float))

    @property
    def end(self) -> float:
        return self.start + float(self.times[-1])

    @property
    def goal(self) -> FloatArray:
        return self.positions[-1]

    def at(self, t: np.ndarray) -> FloatArray:
        """Joint positions at robot times ``t`` (m,) → (m, 7)."""
        local = np.clip(np.asarray(t, dtype=float) - self.start, 0.0, self.times[-1])
        if len(self.times) == 1:
            return np.repeat(self.positions, len(local), axis=0)
        return np.stack(
            [np.interp(local, self.times, self.positions[:, j]) for j in range(7)], axis=1
        )


@dataclass
class CoordinationStats:
    """What coordination cost one arm (for ``bench dual``).

    Attributes:
        moves: motions scheduled.
        delayed: of them, started later than asked.
        waited: s of robot time spent waiting for the other arm.
        check_ms: wall ms of each scheduling check.
        stops: times the execution check stopped the arm.
        min_planned: m; the smallest planned distance to the other arm.
        reserve_waits: times it waited for a region the other arm held.
    """

    moves: int = 0
    delayed: int = 0
    waited: float = 0.0
    check_ms: list[float] = field(default_factory=list)
    stops: int = 0
    min_planned: float = float("inf")
    reserve_waits: int = 0


def overlap(a: str, b: str) -> bool:
    """Whether regions ``a`` and ``b`` overlap. A region is a name (``middle``) or a
    stretch of one along the table's depth, in m from the robot: ``middle/0.35:0.55``.
    A stretch overlaps the whole region and the stretches it meets, not the others."""
    (ra, sa), (rb, sb) = _stretch(a), _stretch(b)
    if ra != rb:
        return False
    return sa is None or sb is None or (sa[0] < sb[1] and sb[0] < sa[1])


def part(region: str, lo: float, hi: float) -> str:
    """The stretch ``lo`` to ``hi`` m from the robot of ``region`` (see :func:`overlap`)."""
    if not lo < hi:
        raise ConfigurationError(f"a part of {region!r} needs lo < hi, got {lo} and {hi}")
    return f"{region}/{lo:.3f}:{hi:.3f}"


def _stretch(region: str) -> tuple[str, tuple[float, float] | None]:
    root, _, rest = region.partition("/")
    if not rest:
        return root, None
    try:
        lo, hi = (float(v) for v in rest.split(":"))
    except ValueError:
        raise ConfigurationError(
            f"region {region!r}: a part is written name/lo:hi (m), e.g. middle/0.35:0.55"
        ) from None
    return root, (lo, hi)


class ArmCoordinator:
    """Keeps two arms that move at once apart in time (see the module)."""

    def __init__(
        self, scene: PlanningScene, clock: Clock, options: CoordinationOptions | None = None
    ) -> None:
        self.scene = scene
        self.clock = clock
        self.options = options or CoordinationOptions()
        self.geometry = ArmGeometry(scene)
        self._commitments: dict[str, Commitment] = {}
        # Each arm's promises as they were made (robot time made, the promise), for
        # where the arm was over a past while (:meth:`promised`).
        self._history: dict[str, list[tuple[float, Commitment]]] = {s: [] for s in SIDES}
        self._regions: dict[str, str] = {}  # region held -> the arm holding it
        self._queue: list[tuple[str, str]] = []  # (arm, region) waiting, first come first
        self._waiting = dict.fromkeys(SIDES, 0)  # waits for the other arm to move on
        self._lock = threading.RLock()
        self.stats = {side: CoordinationStats() for side in SIDES}

    # ------------------------------------------------------------------ promises

    def commitment(self, side: str) -> Commitment:
        """Where ``side``'s arm has promised to be (at rest where the scene has it, if
        it has promised nothing)."""
        with self._lock:
            c = self._commitments.get(side)
        if c is None:
            return Commitment.rest(side, self.scene.arm_joints(side), self.clock.now())
        return c

    def promised(self, side: str, t0: float, t1: float, step: float = 0.1) -> FloatArray:
        """Where ``side``'s arm was (or will be) by its promises over robot times
        ``t0``..``t1``, a row of joints every ``step`` s: at each time, the promise made
        last before it (the promises of the last :data:`HISTORY` s are kept)."""
        times = np.arange(t0, max(t0, t1) + 1e-9, step)
        with self._lock:
            history = list(self._history[side])
        if not history:
            return self.commitment(side).at(times)
        made = np.array([m for m, _ in history])
        which = np.clip(np.searchsorted(made, times, side="right") - 1, 0, len(history) - 1)
        rows = np.empty((len(times), 7))
        for k in np.unique(which):
            at = which == k
            rows[at] = history[int(k)][1].at(times[at])
        return rows

    def _promise(self, commitment: Commitment) -> None:
        """Make ``commitment`` ``side``'s promise from now (the lock held)."""
        now = self.clock.now()
        self._commitments[commitment.side] = commitment
        history = self._history[commitment.side]
        history.append((now, commitment))
        while len(history) > 1 and history[1][0] < now - HISTORY:
            history.pop(0)

    def goal_of(self, side: str) -> FloatArray:
        """Where ``side``'s arm will be when its committed motion ends."""
        return self.commitment(side).goal

    @contextmanager
    def planning(self, side: str) -> Iterator[None]:
        """Plan ``side``'s motion with the other arm where its commitment leaves it."""
        other = _other(side)
        with self.scene.assume(other, self.goal_of(other)):
            yield

    def schedule(self, side: str, traj: JointTrajectory, now: float) -> float:
        """Commit ``traj`` for ``side`` at the earliest start ≥ ``now`` (in ``step``s)
        at which it keeps ``margin`` from the other arm's commitment; return that start.
        Raises :class:`ArmsConflict` when no start within ``max_delay`` does."""
        t0 = time.perf_counter()
        o = self.options
        stats = self.stats[side]
        with self._lock:
            other = self.commitment(_other(side))
            mine = Commitment.of(side, traj, 0.0)
            n_mine = int(np.ceil(mine.end / o.step)) + 1
            remaining = max(0.0, other.end - now)
            n_delay = int(np.ceil(min(remaining, o.max_delay) / o.step)) + 1
            horizon = now + (n_delay + n_mine) * o.step
            grid = now + np.arange(n_delay + n_mine + 1) * o.step
            theirs = self.geometry.sweep(other.side, other.at(grid))
            ours = self.geometry.sweep(side, mine.at(np.arange(n_mine) * o.step))
            chosen, least = None, np.inf
            apart = box_gap(ours, theirs)
            if apart >= o.margin:  # nowhere near each other, at any time: the usual case
                chosen, least = 0, apart
            # Where the other arm is at rest at its goal, this motion was planned around
            # it (padded by the margin): those instants need only the stop margin.
            settled = grid >= other.end
            moving, resting = np.flatnonzero(~settled), np.flatnonzero(settled)
            cache: dict[tuple[int, int], float] = {}
            known = np.full((n_mine, len(grid)), np.nan)  # sphere bounds by row pair
            for d in range(n_delay if chosen is None else 0):
                ia = np.clip(np.arange(len(grid)) - d, 0, n_mine - 1)
                near = clearance(ours, ia[moving], theirs, moving, o.margin, cache, known)
                if near < o.margin:
                    continue
                rest = clearance(ours, ia[resting], theirs, resting, o.stop_margin, cache, known)
                if rest >= o.stop_margin:
                    chosen, least = d, min(near, rest)
                    break
            stats.check_ms.append((time.perf_counter() - t0) * 1000.0)
            if chosen is None:
                raise ArmsConflict(
                    f"{side} arm: every start within {min(remaining, o.max_delay):.1f} s brings it "
                    f"nearer than {o.margin * 100:.0f} cm to the {other.side} arm's motion "
                    f"(until {horizon:.1f} s); plan it again from where the other arm will be"
                )
            start = now + chosen * o.step
            self._promise(Commitment.of(side, traj, start))
            stats.moves += 1
            stats.delayed += chosen > 0
            stats.min_planned = min(stats.min_planned, least)
            return start

    @contextmanager
    def reserve(
        self,
        side: str,
        region: str,
        stop: Callable[[], bool] = lambda: False,
        meanwhile: Callable[[], object] | None = None,
    ) -> Iterator[None]:
        """Hold ``region`` (a name: ``middle``, the hand-over spot) for ``side`` in this
        block: the other arm's ``reserve`` of the same region, or of one overlapping it,
        waits (in robot time) until it is released. A region may be a stretch of one
        (:func:`part`: ``middle/0.35:0.55``), which overlaps the whole and the
        stretches it meets (:func:`overlap`): the arms may hold two stretches of the
        middle apart at once, and the whole only alone. First come, first
        served among requests that overlap: an arm that releases a region and asks for
        it again goes behind one that was waiting (measured: without the queue, an arm
        handing pieces over kept the middle for 36 s while the other waited to take
        them). For work that needs a place to itself for longer than one motion
        (putting a piece down for the other arm, taking it up). ``meanwhile``: work to
        do while it waits, its place in the queue kept (it should end soon after
        :meth:`turn` comes true: a sweep of the arm's own half, say). Raises
        :class:`ActionCancelled` if ``stop()`` comes true while it waits."""
        clock, stats = self.clock, self.stats[side]
        t0 = clock.now()
        request = (side, region)
        with self._lock:
            mine = self._regions.get(region) == side  # a re-entry: already held
            if not mine:
                self._queue.append(request)

        def my_turn() -> bool:
            return self.turn(side, region)

        busy = 0.0  # s of the wait spent on ``meanwhile``'s work: not waiting
        if not mine and meanwhile is not None and not my_turn():
            try:
                meanwhile()
            except BaseException:
                with self._lock:
                    self._queue.remove(request)
                raise
            busy = clock.now() - t0
        while not mine:
            with self._lock:
                if my_turn():
                    self._queue.remove(request)
                    self._regions[region] = side
                    break
            clock.wait_until(lambda: my_turn() or stop(), None)
            if stop():
                with self._lock:
                    self._queue.remove(request)
                raise ActionCancelled(f"{side} arm: cancelled while waiting for the {region}")
        stats.waited += clock.now() - t0 - busy
        stats.reserve_waits += clock.now() > t0 + busy
        try:
            yield
        finally:
            if not mine:
                self.release(side, region)

    def release(self, side: str, region: str) -> bool:
        """Free ``region`` if ``side`` holds it (before the end of its ``reserve``
        block: the rest of its work needs the place no more); whether it held it."""
        with self._lock:
            if self._regions.get(region) != side:
                return False
            del self._regions[region]
            return True

    def _held_by_the_other(self, side: str, region: str) -> bool:
        return any(s != side and overlap(r, region) for r, s in self._regions.items())

    def turn(self, side: str, region: str | None = None) -> bool:
        """Whether ``side``, waiting in :meth:`reserve` for ``region`` (default: the
        region it waits for first), gets it now: the other arm holds no region
        overlapping it, and no request of the other arm's for one is ahead in the
        queue."""
        with self._lock:
            mine = [i for i, (s, r) in enumerate(self._queue) if s == side]
            if region is not None:
                mine = [i for i in mine if self._queue[i][1] == region]
            if not mine:
                return False
            i = mine[0]
            region = self._queue[i][1]
            ahead = any(s != side and overlap(r, region) for s, r in self._queue[:i])
            return not ahead and not self._held_by_the_other(side, region)

    def free_for(self, side: str, region: str) -> bool:
        """Whether ``side`` would get ``region`` at once: the other arm neither holds
        nor waits for a region overlapping it."""
        with self._lock:
            waiting = any(s != side and overlap(r, region) for s, r in self._queue)
            return not waiting and not self._held_by_the_other(side, region)

    def holder(self, region: str) -> str | None:
        """The arm holding ``region`` itself (None: nobody)."""
        return self._regions.get(region)

    @staticmethod
    def other(side: str) -> str:
        """The arm that is not ``side``."""
        return _other(side)

    def motions(self, side: str) -> int:
        """How many motions ``side``'s arm has started so far."""
        return self.stats[side].moves

    def wait_for_the_other(
        self,
        side: str,
        *,
        timeout: float,
        motions: int = 1,
        since: int | None = None,
        rest: bool = False,
        idle: float | None = None,
        stop: Callable[[], bool] | None = None,
    ) -> bool:
        """Wait, in robot time, until the arm other than ``side`` has started
        ``motions`` more motions than it had at ``since`` (its :meth:`motions`; default:
        now) — and, with ``rest``, has come to rest after them: what is in ``side``'s
        way may be where it was or where it went. With ``idle``, it gives up when that
        arm starts no motion within ``idle`` s (it is not what will move away), and it
        is done when that arm, having moved, has rested ``idle`` s since its last
        motion ended (it stays where it went: measured, the parallel dual demo's seed
        2, an arm that parked and went idle, waited for 8.6 s more for a second
        motion); else within ``timeout`` s. Without ``since``, a motion under way when
        the wait begins counts as one of those waited for: the arm is moving on
        (measured, ``bench dual`` at 2840a75, parallel seed 2: a search whose view the
        other arm's 5.2 s focus motion was in the way of gave up after 2 s, "no motion
        started", and the demo ended). ``stop`` ends the wait early. Whether the other
        arm moved on. While it waits, :meth:`waits_for_the_other` says so (an arm with
        nothing left to do makes way then)."""
        with self._lock:
            self._waiting[side] += 1
        try:
            return self._wait_for_the_other(side, timeout, motions, since, rest, idle, stop)
        finally:
            with self._lock:
                self._waiting[side] -= 1

    def waits_for_the_other(self, side: str) -> bool:
        """Whether ``side``'s arm waits now for the other to move on
        (:meth:`wait_for_the_other`: the other is in its way)."""
        with self._lock:
            return self._waiting[side] > 0

    def _wait_for_the_other(
        self,
        side: str,
        timeout: float,
        motions: int,
        since: int | None,
        rest: bool,
        idle: float | None,
        stop: Callable[[], bool] | None,
    ) -> bool:
        other, clock = _other(side), self.clock
        before = self.motions(other) if since is None else since
        if since is None and self.commitment(other).end > clock.now():
            before -= 1  # under way
        halt = stop or (lambda: False)
        if idle is not None and not clock.wait_until(
            lambda: halt() or self.motions(other) > before, idle
        ):
            return False

        def moved_on() -> bool:
            if self.motions(other) < before + motions:
                return False
            return not rest or self.commitment(other).end <= clock.now()

        def settled() -> bool:
            if idle is None or self.motions(other) <= before:
                return False
            return clock.now() - self.commitment(other).end >= idle

        done = clock.wait_until(lambda: halt() or moved_on() or settled(), timeout)
        return done and (moved_on() or settled())

    def settle(self, side: str, q: FloatArray) -> None:
        """``side``'s arm is at rest at ``q`` (its motion ended, or it was stopped)."""
        with self._lock:
            self._promise(Commitment.rest(side, q, self.clock.now()))

    # ------------------------------------------------------------------ execution

    def check(self, side: str, actual: FloatArray, other_actual: FloatArray) -> str | None:
        """While ``side`` moves: if the other arm is late and the next ``horizon`` s of
        ``side``'s commitment would come nearer than ``stop_margin`` to where the other
        really is, why ``side`` must stop (else None)."""
        o = self.options
        now = self.clock.now()
        other_side = _other(side)
        with self._lock:
            mine, other = self.commitment(side), self.commitment(other_side)
        lag = float(np.max(np.abs(np.asarray(other_actual) - other.at(np.array([now]))[0])))
        if lag <= o.lag_tolerance:
            return None
        t = now + np.arange(int(o.horizon / o.step) + 1) * o.step
        q_mine = np.vstack([np.asarray(actual, dtype=float)[None, :], mine.at(t)])
        ours = self.geometry.sweep(side, q_mine)
        theirs = self.geometry.sweep(other_side, np.asarray(other_actual, dtype=float)[None, :])
        rows = np.arange(len(q_mine))
        dist = clearance(ours, rows, theirs, np.zeros_like(rows), o.stop_margin, {})
        if dist >= o.stop_margin:
            return None
        self.stats[side].stops += 1
        return (
            f"{side} arm stopped: the {other_side} arm is {lag:.2f} rad off its committed "
            f"motion, and going on would bring the arms within {dist * 100:.1f} cm"
        )

    def distance(self, q_left: FloatArray, q_right: FloatArray) -> float:
        """The distance between the two arms (and what they hold) at these joints, m."""
        left = self.geometry.sweep("left", np.asarray(q_left, dtype=float)[None, :])
        right = self.geometry.sweep("right", np.asarray(q_right, dtype=float)[None, :])
        zero = np.zeros(1, dtype=int)
        return clearance(left, zero, right, zero, np.inf, {})


def _other(side: str) -> str:
    return "right" if side == "left" else "left"
