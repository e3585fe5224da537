"""Blind search: sweep the hand cameras over a rectangle of the table (thesis §4.1).

The rectangle (a corner pose, a width along the corner's x axis and a height along its
y axis) is cut into camera footprints at a viewing height, overlapping a little; each
arm visits its share of them in a back-and-forth order, looking straight down, and
rests at each one for a moment, because marker detection needs still images. The
search runs on its own thread behind a handle like a trajectory's: wait on it, cancel
it, or give it a condition (``until``: perception has found what it looks for) that
it checks itself as the robot's time passes, so that it stops at the same robot time
on every run whatever the machine's load. Its report says how
much of the rectangle the cameras actually saw (from the arms' real joint angles).

A :class:`SweepMemory` passed to it keeps the views rested at to the end, so that the
next sweep need not look there again while the scene has not changed (the task layer
forgets it when something might have moved a piece: a miss, a drop, a put-back).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field

import numpy as np

from rapidbaxter.errors import ActionTimeout, ConfigurationError, PlanningError, TrajectoryError
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.motion.move_group import MoveGroup
from rapidbaxter.motion.search_views import SearchArea as SearchArea
from rapidbaxter.motion.search_views import SearchGeometry
from rapidbaxter.motion.sweep_memory import SweepMemory as SweepMemory
from rapidbaxter.motion.timing import TimingOptions
from rapidbaxter.robot import (
    ActionHandle,
    ActionResult,
    ActionStatus,
    JointTrajectory,
)

log = logging.getLogger(__name__)

RETRY_WAIT = 3.0
"""s of robot time at most a view put back waits for the other arm's next motion."""


@dataclass(frozen=True)
class SearchOptions:
    """How the cameras sweep.

    Attributes:
        height: camera height above the table, m (at 0.3 m a 2.25 cm marker is ~30 px
            wide in a 640 × 400 hand-camera image; ArUco wants ≥ ~20).
        overlap: share of a footprint that neighbouring views share.
        dwell: s at most to rest at each view: perception accepts a marker after more
            than 5 consecutive frames (thesis §5.5), 0.6 s at 10 Hz; 0.8 s leaves a
            margin. A search told when a view is looked at enough (``looked``) moves on
            sooner.
        velocity_scaling: speed of the moves between views (the arm at rest at each
            view, so the images are as sharp at full speed: the transfer moves of a
            pick and place run at 1.0 too).
    """

    height: float = 0.30
    overlap: float = 0.15
    dwell: float = 0.8
    velocity_scaling: float = 1.0

    def __post_init__(self) -> None:
        if not (0.1 <= self.height <= 1.0 and 0 <= self.overlap < 0.9 and self.dwell >= 0):
            raise ConfigurationError("height in [0.1, 1] m, overlap in [0, 0.9), dwell ≥ 0 s")


@dataclass
class SearchReport:
    """What a search saw.

    Attributes:
        coverage: share of the rectangle seen by a resting camera, 0..1.
        visited: views reached and rested at, per arm.
        skipped: views that could not be reached (no IK or no plan), per arm.
        planned: views planned, per arm.
        recalled: views not looked at again because a :class:`SweepMemory` had them,
            or had views that saw all they would, per arm (their footprints count in
            ``coverage``).
        hidden: views rested at part of which the other arm hid (moving at once), per
            arm; the part hidden does not count in ``coverage``, and the view does not
            join the memory.
    """

    coverage: float = 0.0
    visited: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    planned: dict[str, int] = field(default_factory=dict)
    recalled: dict[str, int] = field(default_factory=dict)
    hidden: dict[str, int] = field(default_factory=dict)


class SearchHandle:
    """A running blind search (wait on it, cancel it, read its report)."""

    def __init__(self, search: BlindSearch) -> None:
        self._search = search
        self._done = threading.Event()
        self._cancel = threading.Event()
        self._result: ActionResult | None = None
        self._active: list[ActionHandle] = []
        self._lock = threading.Lock()
        self.report = SearchReport()

    @property
    def done(self) -> bool:
        return self._done.is_set()

    @property
    def result(self) -> ActionResult | None:
        return self._result

    def wait(self, timeout: float | None = None) -> ActionResult:
        """Wait until the search ends (``timeout`` in robot time); the search's thread
        moves the robot meanwhile, an actor of the clock (see ``robot.sim_clock``)."""
        if not self._search.clock.wait_until(self._done.is_set, timeout):
            raise ActionTimeout(f"the search did not finish within {timeout} s of robot time")
        assert self._result is not None
        return self._result

    def cancel(self) -> None:
        """Stop the search: the arms stop where they are, and the search has ended when
        this returns (its thread ends it at its next step of robot time)."""
        self._cancel.set()
        with self._lock:
            active = list(self._active)
        for h in active:
            h.cancel()
        self._search.clock.wait_until(self._done.is_set, 30.0)


class BlindSearch:
    """Sweeps the hand cameras of one or both arms over a table rectangle."""

    def __init__(
        self,
        groups: Sequence[MoveGroup],
        options: SearchOptions | None = None,
        also: Sequence[MoveGroup] = (),
    ) -> None:
        """``also``: arms that do not sweep in this search, but whose views a memory
        holds count as seen (another arm working at once, whose last look saw the
        middle of the table)."""
        if not groups:
            raise ConfigurationError("a blind search needs at least one MoveGroup")
        self.groups = {g.side: g for g in groups}
        if len(self.groups) != len(groups):
            raise ConfigurationError("give each arm's MoveGroup once")
        # The arms whose remembered views count as seen: these, and ``also``.
        self._seers = {**{g.side: g for g in also}, **self.groups}
        self.options = options or SearchOptions()
        first = groups[0]
        self.clock = first.robot.clock
        self.geometry = SearchGeometry(
            first.scene.desc,
            {side: g.arm.camera.intrinsics for side, g in self._seers.items()},
            self.options.height,
            self.options.overlap,
        )
        """Where the views are and what each sees."""

    # ------------------------------------------------------------------ planning

    def footprint(self, side: str) -> tuple[float, float]:
        """Width and height (m) of the table patch one view of ``side``'s camera sees
        clear of the fingers."""
        return self.geometry.footprint(side)

    def views(self, area: SearchArea, sides: Sequence[str]) -> dict[str, list[FloatArray]]:
        """Camera positions per arm: the rectangle split across the arms (each arm the
        part on its side), each part covered by a back-and-forth grid of footprints."""
        for s in sides:
            if s not in self.groups:
                raise ConfigurationError(f"no MoveGroup for the {s} arm in this search")
        return self.geometry.views(area, sides)

    def ee_targets(self, side: str, camera_position: FloatArray, area: SearchArea) -> list[Pose]:
        """End-effector poses putting ``side``'s camera at ``camera_position`` looking
        straight down at the table (two: the hand turned a half turn sees the same)."""
        return self.geometry.ee_targets(side, camera_position, area)

    def _hidden(
        self, side: str, ee: Pose, cells: FloatArray, view: np.ndarray, since: float
    ) -> np.ndarray:
        """Which of the ``view`` cells ``side``'s camera (its hand at ``ee``) saw from
        robot time ``since`` to now the other arm stood in front of, by the other arm's
        promises over that while (its planner geometry and what it holds, as the
        coordinator sweeps it). None hidden without a coordinator: then only one arm
        moves at a time, and the other is parked or sweeping its own half."""
        hidden = np.zeros(len(cells), dtype=bool)
        coordinator = self.groups[side].coordinator
        if coordinator is None or not view.any():
            return hidden
        other = coordinator.other(side)
        q = coordinator.promised(other, since, self.clock.now())
        sweep = coordinator.geometry.sweep(other, q)
        centres = sweep.centres.reshape(-1, 3)
        radii = np.tile(sweep.radii, len(q))
        hidden[view] = self.geometry.shadowed(side, ee, cells[view], centres, radii)
        return hidden

    def _known(self, memory: SweepMemory, cells: FloatArray) -> np.ndarray:
        """Which ``cells`` the views ``memory`` holds saw (those of the arms that sweep,
        and of the arms given as ``also``)."""
        seen = np.zeros(len(cells), dtype=bool)
        for s, q in memory.views():
            if s in self._seers:
                seen |= self.geometry.seen(s, self._seers[s].ik.fk(q), cells)
        return seen

    def forget_around(self, memory: SweepMemory, point: FloatArray, radius: float) -> int:
        """Forget the views in ``memory`` whose camera saw the table within ``radius``
        m of ``point`` (something was put down there: what they saw of it no longer
        holds), and those of arms this search does not know; how many."""
        centre = np.asarray(point, dtype=float)
        area = SearchArea(Pose(centre - [radius, radius, 0.0]), 2 * radius, 2 * radius)
        cells = self.geometry.cells(area)
        cells = cells[np.linalg.norm(cells[:, :2] - centre[:2], axis=1) <= radius]

        def saw(side: str, q: FloatArray) -> bool:
            seer = self._seers.get(side)
            if seer is None:
                return True
            return bool(self.geometry.seen(side, seer.ik.fk(q), cells).any())

        return memory.forget_where(saw)

    def _recalled(
        self,
        memory: SweepMemory,
        side: str,
        point: FloatArray,
        area: SearchArea,
        cells: FloatArray,
        seen: np.ndarray,
    ) -> bool:
        """Whether the view at ``point`` need not be looked from: ``memory`` holds it, or
        all it would see (the hand either way round) is ``seen``."""
        if memory.recall(side, point) is not None:
            return True
        would = np.zeros(len(cells), dtype=bool)
        for ee in self.geometry.ee_targets(side, point, area):
            would |= self.geometry.seen(side, ee, cells)
        return bool(would.any()) and not bool(np.any(would & ~seen))

    def _views_for(
        self, area: SearchArea, sides: Sequence[str], memory: SweepMemory | None
    ) -> dict[str, list[FloatArray]]:
        """The views of a sweep of ``area``: the grid over it, or — when ``memory``'s views
        saw part of it and fewer views are then left to look from — the grid over the
        smallest rectangle of each arm's part they did not see (measured, the parallel
        dual demo's seed 3: the last look over an arm's half and the middle, after a
        sweep of the half alone, recalled 2 of its views on the area's grid)."""
        views = self.views(area, sides)
        if memory is None or not len(memory):
            return views
        cells = self.geometry.cells(area)
        seen = self._known(memory, cells)
        if seen.all():
            return {side: [] for side in views}

        def to_look(vs: dict[str, list[FloatArray]]) -> int:
            return sum(
                not self._recalled(memory, s, p, area, cells, seen) for s in vs for p in vs[s]
            )

        narrower = self.geometry.views(area, sides, unseen=~seen)
        return narrower if to_look(narrower) < to_look(views) else views

    # ------------------------------------------------------------------ running

    def start(
        self,
        area: SearchArea,
        sides: Sequence[str] | None = None,
        until: Callable[[], bool] | None = None,
        looked: Callable[[str, float], bool] | None = None,
        memory: SweepMemory | None = None,
    ) -> SearchHandle:
        """Start the search with ``sides`` (default: every arm given) and return its
        handle at once. ``until``: a condition the search checks at each step of the
        robot's time (from the thread that moves the robot, so it must be quick and
        must not command the robot); once it holds, the arms stop where they are and
        the search ends ``SUCCEEDED`` ("stopped: …"); with a ``memory``, an arm resting
        at a view then finishes its dwell there first, so that the view joins the
        memory (measured, realistic profile: the rainbow demo's seed 0 took 57.6 robot
        s instead of 58.5 and the boxes demo's seed 1 58.5 instead of 60.9, the next
        sweeps no longer coming back to the view where a piece was found).
        ``looked(side, since)``: whether that arm's camera, at its view since
        ``since``, has nothing more to find there (e.g.
        :meth:`PerceptionService.looked`); the dwell at a view ends when every arm's
        has, ``dwell`` at most. ``memory``: views it holds are not looked at
        again (their footprints count as seen), and the views this search rests at to
        the end join it."""
        sides = tuple(sides or self.groups)
        for s in sides:
            if s not in self.groups:
                raise ConfigurationError(f"no MoveGroup for the {s} arm in this search")
        views = self._views_for(area, sides, memory)
        handle = SearchHandle(self)
        handle.report.planned = {s: len(v) for s, v in views.items()}
        # The thread is an actor of the clock, made here: simulated time then waits for
        # it, and the run repeats however the threads are scheduled.
        actor = self.clock.actor("search")

        def body() -> None:
            with actor:
                self._run(handle, area, views, until or (lambda: False), looked, memory)

        thread = threading.Thread(
            target=body,
            daemon=True,
            name="blind-search",
        )
        thread.start()
        return handle

    def run(
        self,
        area: SearchArea,
        sides: Sequence[str] | None = None,
        until: Callable[[], bool] | None = None,
    ) -> SearchReport:
        handle = self.start(area, sides, until)
        handle.wait()
        return handle.report

    def _run(
        self,
        handle: SearchHandle,
        area: SearchArea,
        views: dict[str, list[FloatArray]],
        until: Callable[[], bool],
        looked: Callable[[str, float], bool] | None = None,
        memory: SweepMemory | None = None,
    ) -> None:
        """The sweep, one arm moving at a time: an arm goes on to its next view once its
        dwell at the last one is over and no other arm is moving, so each move is
        planned against where the other arm rests (the planning scene has it there),
        and one arm's dwell is the other's move. Measured, rainbow seed 0: two arms
        moving at once, each planned against the other's start, met forearm to
        forearm."""
        report = handle.report
        report.visited = dict.fromkeys(views, 0)
        report.skipped = dict.fromkeys(views, 0)
        report.recalled = dict.fromkeys(views, 0)
        report.hidden = dict.fromkeys(views, 0)
        cells = self.geometry.cells(area)
        seen = np.zeros(len(cells), dtype=bool)
        timing = TimingOptions(velocity_scaling=self.options.velocity_scaling)
        status, message = ActionStatus.SUCCEEDED, ""
        met = False
        pending = {side: list(pts) for side, pts in views.items()}
        resting: dict[str, tuple[FloatArray, float]] = {}  # at a view: which, since when
        dwell = self.options.dwell

        def stop() -> bool:
            nonlocal met
            met = met or until()
            return met or handle._cancel.is_set()

        def dwelt(side: str) -> bool:
            since = resting[side][1]
            return self.clock.now() - since >= dwell - 1e-9 or (
                looked is not None and looked(side, since)
            )

        def rested(side: str, whole: bool) -> None:
            """``side``'s dwell at its view is over: what its camera saw counts, but for
            what the other arm hid (moving at once); a view it hid none of joins the
            memory."""
            point, since = resting.pop(side)
            g = self.groups[side]
            q = g.joint_positions
            ee = g.ik.fk(q)
            nonlocal seen
            view = self.geometry.seen(side, ee, cells)
            hidden = self._hidden(side, ee, cells, view, since)
            seen |= view & ~hidden
            report.coverage = float(seen.mean())
            if hidden.any():
                report.hidden[side] += 1
                once_more(side, point)
            elif memory is not None and whole:
                memory.remember(side, point, q)

        again: dict[tuple[str, tuple[float, ...]], int] = {}  # views put back: see once_more
        refused: set[tuple[str, tuple[float, ...]]] = set()  # moves the robot refused once

        def once_more(side: str, point: FloatArray) -> bool:
            """With the other arm moving at once: a view it stood in front of, or in the
            way of, is looked from again once, after the arm's other views and after
            the other arm's next motion (measured, the parallel dual demo's seed 3:
            two last looks at once, one view in the other's way, 93 % seen, and the
            demo ended in failure)."""
            coordinator = self.groups[side].coordinator
            key = (side, tuple(round(float(v), 4) for v in point))
            if coordinator is None or key in again:
                return False
            again[key] = coordinator.motions(coordinator.other(side))
            pending[side].append(point)
            return True

        def after_the_other_moved(side: str, point: FloatArray) -> None:
            """Before a view put back is tried again: the other arm's next motion (a
            few seconds at most)."""
            coordinator = self.groups[side].coordinator
            before = again.get((side, tuple(round(float(v), 4) for v in point)))
            if coordinator is None or before is None:
                return
            coordinator.wait_for_the_other(side, since=before, timeout=RETRY_WAIT, stop=stop)

        if memory is not None:  # what the views it holds saw counts as seen
            seen |= self._known(memory, cells)
            report.coverage = float(seen.mean())

        parts = ExitStack()  # each sweeping arm's time is the search's
        for side in views:
            parts.enter_context(self.groups[side].timeline.part(side, "search"))
        try:
            while not stop() and (resting or any(pending.values())):
                for side in [s for s in resting if dwelt(s)]:
                    rested(side, whole=True)
                movers = [s for s in views if pending[s] and s not in resting]
                if not movers:  # every arm with views left is resting at one
                    self.clock.wait_until(lambda: stop() or any(dwelt(s) for s in resting),
                                          dwell)  # fmt: skip
                    continue
                side = movers[0]
                point = pending[side].pop(0)
                if memory is not None and self._recalled(memory, side, point, area, cells, seen):
                    # looked at already (or all it would see), and nothing has changed
                    report.recalled[side] += 1
                    continue
                after_the_other_moved(side, point)
                traj = self._plan_view(side, point, area, timing)
                if traj is None:
                    if not once_more(side, point):
                        report.skipped[side] += 1
                    continue
                group = self.groups[side]
                if not group.wait_to_start(traj, stop):  # the other arm's turn first
                    break
                try:
                    h = group.arm.follow(traj)
                except TrajectoryError as exc:
                    # The robot refused the move (through ROS: the arm was not where the
                    # plan began, its state read late under load): plan it again, once,
                    # from where the arm is now.
                    key = (side, tuple(round(float(v), 4) for v in point))
                    log.warning("search: %s view at %s: %s", side, np.round(point, 3), exc)
                    group.settled()  # it did not move: its promise is where it rests
                    if key in refused:
                        raise
                    refused.add(key)
                    pending[side].insert(0, point)
                    continue
                group.timeline.moved(side, traj.duration or 0.0)
                group.sending.notify(traj)
                with handle._lock:
                    handle._active = [h]
                self.clock.wait_until(_all_done([h], stop), 60.0)
                if stop():
                    h.cancel()
                    group.settled()
                    break
                end = np.array(traj.points[-1].positions)

                def there() -> bool:
                    return float(np.max(np.abs(group.joint_positions - end))) < 0.02  # noqa: B023

                # The controller reports the move over; an arm not yet there (through ROS
                # under load, its state read late) is given the settle time to arrive
                # before it is judged and its next move planned from it (measured: the
                # next view planned from a state 0.086 rad from the arm's, and refused).
                self.clock.wait_until(lambda: stop() or there(), group.options.settle_time)
                group.settled()
                # A view is reached when the arm is there, whatever the controller said
                # (Baxter's controllers sometimes report a failure that did not happen).
                if there():
                    report.visited[side] += 1
                    resting[side] = (point, self.clock.now())
            if met and memory is not None and not handle._cancel.is_set():
                # Found while resting at a view: the dwell there ends first (a piece is
                # accepted after 0.6 s of a 0.8 s dwell), so the view joins the memory
                # and the next sweep need not come back to it.
                self.clock.wait_until(
                    lambda: handle._cancel.is_set() or all(dwelt(s) for s in resting), dwell
                )
            for side in list(resting):  # a dwell cut short may have left a marker unaccepted
                rested(side, whole=dwelt(side))
        except Exception as exc:  # the thread must end its handle whatever happens
            log.exception("blind search failed")
            status, message = ActionStatus.ABORTED, f"the search failed: {exc}"
        finally:
            parts.close()
        if handle._cancel.is_set():
            status, message = ActionStatus.CANCELLED, "cancelled"
            for g in self.groups.values():
                g.arm.stop()
        elif met and status is ActionStatus.SUCCEEDED:
            status, message = ActionStatus.SUCCEEDED, "stopped: the condition was met"
            for g in self.groups.values():
                g.arm.stop()
        elif status is ActionStatus.SUCCEEDED:
            skipped = sum(report.skipped.values())
            message = f"covered {report.coverage:.0%} of the area" + (
                f"; {skipped} view(s) unreachable" if skipped else ""
            )
            if skipped:
                status = ActionStatus.FAILED
        handle._result = ActionResult(status, message, self.clock.now())
        handle._done.set()

    def _plan_view(
        self, side: str, point: FloatArray, area: SearchArea, timing: TimingOptions
    ) -> JointTrajectory | None:
        g = self.groups[side]
        start = g.sync()
        # The view as the sweep's footprints were laid out, else the hand turned a half
        # turn. (The nearer of the two for every view, plan_to_any_pose, was tried: the
        # moves between views were no shorter, 1.4–1.65 s a view against 1.4–1.5, and
        # the rainbow demo's seed 0 took 58.1 robot s with it, 58.5 without.)
        for target in self.ee_targets(side, point, area):
            try:
                return g.plan_to_pose(target, start, timing=timing).trajectory
            except PlanningError as exc:
                log.info("search: %s view at %s: %s", side, np.round(point, 3), exc)
        return None


def _all_done(handles: list[ActionHandle], stop: Callable[[], bool]) -> Callable[[], bool]:
    """Whether every handle is done, or ``stop()`` holds."""
    return lambda: all(h.done for h in handles) or stop()
