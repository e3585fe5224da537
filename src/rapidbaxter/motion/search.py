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

from rapidbaxter.errors import ActionTimeout, ConfigurationError, PlanningError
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
            per arm (their footprints count in ``coverage``).
    """

    coverage: float = 0.0
    visited: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    planned: dict[str, int] = field(default_factory=dict)
    recalled: dict[str, int] = field(default_factory=dict)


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

    def __init__(self, groups: Sequence[MoveGroup], options: SearchOptions | None = None) -> None:
        if not groups:
            raise ConfigurationError("a blind search needs at least one MoveGroup")
        self.groups = {g.side: g for g in groups}
        if len(self.groups) != len(groups):
            raise ConfigurationError("give each arm's MoveGroup once")
        self.options = options or SearchOptions()
        first = groups[0]
        self.clock = first.robot.clock
        self.geometry = SearchGeometry(
            first.scene.desc,
            {side: g.arm.camera.intrinsics for side, g in self.groups.items()},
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
        the search ends ``SUCCEEDED`` ("stopped: …"). ``looked(side, since)``: whether
        that arm's camera, at its view since ``since``, has nothing more to find there
        (e.g. :meth:`PerceptionService.looked`); the dwell at a view ends when every
        arm's has, ``dwell`` at most. ``memory``: views it holds are not looked at
        again (their footprints count as seen), and the views this search rests at to
        the end join it."""
        sides = tuple(sides or self.groups)
        views = self.views(area, sides)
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
        report = handle.report
        report.visited = dict.fromkeys(views, 0)
        report.skipped = dict.fromkeys(views, 0)
        report.recalled = dict.fromkeys(views, 0)
        cells = self.geometry.cells(area)
        seen = np.zeros(len(cells), dtype=bool)
        timing = TimingOptions(velocity_scaling=self.options.velocity_scaling)
        status, message = ActionStatus.SUCCEEDED, ""
        met = False

        def stop() -> bool:
            nonlocal met
            met = met or until()
            return met or handle._cancel.is_set()

        parts = ExitStack()  # each sweeping arm's time is the search's
        for side in views:
            parts.enter_context(self.groups[side].timeline.part(side, "search"))
        try:
            for step in range(max(len(v) for v in views.values())):
                if stop():
                    break
                moving: dict[str, ActionHandle] = {}
                ends: dict[str, np.ndarray] = {}
                at: dict[str, FloatArray] = {}
                recalled = False
                for side, pts in views.items():
                    if step >= len(pts):
                        continue
                    known = memory.recall(side, pts[step]) if memory is not None else None
                    if known is not None:  # looked at already, and nothing has changed
                        report.recalled[side] += 1
                        recalled = True
                        seen |= self.geometry.seen(side, self.groups[side].ik.fk(known), cells)
                        continue
                    traj = self._plan_view(side, pts[step], area, timing)
                    if traj is None:
                        report.skipped[side] += 1
                        continue
                    group = self.groups[side]
                    if not group.wait_to_start(traj, stop):  # the other arm's turn first
                        break
                    group.timeline.moved(side, traj.duration or 0.0)
                    group.sending.notify(traj)
                    h = group.arm.follow(traj)
                    moving[side] = h
                    ends[side] = np.array(traj.points[-1].positions)
                    at[side] = pts[step]
                with handle._lock:
                    handle._active = list(moving.values())
                if moving:
                    self.clock.wait_until(_all_done(list(moving.values()), stop), 60.0)
                if stop():
                    for h in moving.values():
                        h.cancel()
                    for side in moving:
                        self.groups[side].settled()
                    break
                # A view is reached when the arm is there, whatever the controller said
                # (Baxter's controllers sometimes report a failure that did not happen).
                reached = [
                    side
                    for side in moving
                    if float(np.max(np.abs(self.groups[side].joint_positions - ends[side]))) < 0.02
                ]
                for side in moving:
                    self.groups[side].settled()
                for side in reached:
                    report.visited[side] += 1
                if moving or not recalled:  # (no arm there: nothing to rest for)
                    self.clock.wait_until(
                        _dwelt(stop, looked, reached, self.clock.now()), self.options.dwell
                    )
                whole = not stop()  # a dwell cut short may have left a marker unaccepted
                for side in reached:
                    g = self.groups[side]
                    q = g.joint_positions
                    seen |= self.geometry.seen(side, g.ik.fk(q), cells)
                    if memory is not None and whole:
                        memory.remember(side, at[side], q)
                report.coverage = float(seen.mean())
                if not whole:
                    break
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
        for target in self.ee_targets(side, point, area):
            try:
                return g.plan_to_pose(target, start, timing=timing).trajectory
            except PlanningError as exc:
                log.info("search: %s view at %s: %s", side, np.round(point, 3), exc)
        return None


def _dwelt(
    stop: Callable[[], bool],
    looked: Callable[[str, float], bool] | None,
    sides: list[str],
    since: float,
) -> Callable[[], bool]:
    """Whether the dwell at a view is over: stopped, or every arm there has looked
    enough since ``since``."""
    return lambda: stop() or (looked is not None and all(looked(s, since) for s in sides))


def _all_done(handles: list[ActionHandle], stop: Callable[[], bool]) -> Callable[[], bool]:
    """Whether every handle is done, or ``stop()`` holds."""
    return lambda: all(h.done for h in handles) or stop()
