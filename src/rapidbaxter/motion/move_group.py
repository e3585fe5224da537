"""MoveGroup: plan and move one arm (the analogue of MoveIt's, thesis §4.1).

A move group reads the robot's state into the planning scene, plans (joint goals,
pose goals through IK, Cartesian lines), time-parameterizes every trajectory with
toppra, executes it through the robot interface and checks the motion the robot
actually made against the plan.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import numpy as np

from rapidbaxter.errors import (
    ActionCancelled,
    ConfigurationError,
    ExecutionFailed,
    NoIKSolution,
    PlanningFailed,
)
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.listeners import Listeners
from rapidbaxter.model import SIDES, named_pose
from rapidbaxter.motion.cartesian import CartesianOptions, cartesian_path
from rapidbaxter.motion.coordination import ArmCoordinator, OtherArmInTheWay
from rapidbaxter.motion.ik import ArmIK, IKOptions
from rapidbaxter.motion.planner import JointPlanner
from rapidbaxter.motion.planner_options import PlannerOptions
from rapidbaxter.motion.scene import PlanningScene
from rapidbaxter.motion.timing import TimingOptions, time_parameterize
from rapidbaxter.robot import ActionHandle, ActionResult, ActionStatus, JointTrajectory, Robot
from rapidbaxter.timeline import Timeline

log = logging.getLogger(__name__)

MAX_GOAL_STARTS = 150  # random IK starts at most when looking for a free goal posture
SETTLED = 0.001  # rad (≈ 1 mm at the gripper): close enough to its goal for a grasp


@dataclass(frozen=True)
class MotionPlan:
    """A planned, timed motion of one arm.

    Attributes:
        side: the arm.
        path: (N, 7) the collision-checked joint waypoints.
        trajectory: the timed trajectory (positions, velocities, accelerations).
        planning_time: s of planning (IK and simplification included).
        stage: how it was found (``direct``, an OMPL planner's name, ``cartesian``).
        fraction: share of a Cartesian path achieved (1 for other plans).
    """

    side: str
    path: FloatArray
    trajectory: JointTrajectory
    planning_time: float
    stage: str
    fraction: float = 1.0

    @property
    def goal(self) -> FloatArray:
        return self.path[-1]


@dataclass(frozen=True)
class MotionRecord:
    """One planned motion sent to the arm (for benchmarks: :attr:`MoveGroup.records`).

    Attributes:
        stage: how it was planned (``direct``, an OMPL planner, ``cartesian``).
        path: (N, 7) its joint waypoints.
        planning_ms: wall ms of planning.
        coordination_ms: wall ms of checking it against the other arm (0 alone).
    """

    stage: str
    path: FloatArray
    planning_ms: float
    coordination_ms: float

    @property
    def length(self) -> float:
        """Joint-space path length, rad."""
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())


@dataclass(frozen=True)
class ExecutionReport:
    """What the arm did with a plan.

    Attributes:
        result: the controller's result.
        final_error: largest joint error at the end, rad.
        max_deviation: largest joint deviation from the plan seen while moving, rad.
        ok: the arm ended within the goal tolerance and the motion was not stopped.
        false_report: the controller reported a failure, but the arm is at the goal
            (Baxter's controllers do this, thesis §4.4; the actual state decides).
    """

    result: ActionResult
    final_error: float
    max_deviation: float
    ok: bool
    false_report: bool = False


@dataclass(frozen=True)
class MoveGroupOptions:
    """Options of a move group (each part has its own options object).

    Attributes:
        planner: joint-space planning.
        timing: velocity and acceleration scaling, sampling.
        ik: IK for pose goals.
        cartesian: straight-line paths.
        goal_tolerance: rad; the arm must end this close to the plan's goal.
        settle_time: s to wait at most, after the controller reports success, for the
            arm to come within ``SETTLED`` of the goal.
        ik_goals: distinct IK solutions tried as goals of a pose goal.
    """

    planner: PlannerOptions = field(default_factory=PlannerOptions)
    timing: TimingOptions = field(default_factory=TimingOptions)
    ik: IKOptions = field(default_factory=lambda: IKOptions(tool_axis="fixed"))
    cartesian: CartesianOptions = field(default_factory=CartesianOptions)
    goal_tolerance: float = 0.02
    settle_time: float = 0.75
    ik_goals: int = 4


class MotionScope:
    """A hold on a move group's motions (:meth:`MoveGroup.scope`): :meth:`cancel`, from
    any thread, stops the motion running now, and every later plan or motion in the
    scope raises :class:`ActionCancelled`. Tracked by a state like an action handle,
    so that cancelling a machine stops a pick or a place in the middle."""

    def __init__(self, group: MoveGroup) -> None:
        self._group = group
        self._cancelled = threading.Event()
        self.done = False

    @property
    def cancelled(self) -> bool:
        return self._cancelled.is_set()

    def cancel(self) -> None:
        self._cancelled.set()
        if not self.done:
            self._group.stop()


class MoveGroup:
    """Plans and moves one arm of ``robot`` in ``scene``."""

    def __init__(
        self,
        robot: Robot,
        side: str,
        scene: PlanningScene,
        options: MoveGroupOptions | None = None,
        rng: np.random.Generator | None = None,
        coordinator: ArmCoordinator | None = None,
        timeline: Timeline | None = None,
    ) -> None:
        if side not in SIDES:
            raise ConfigurationError(f"a MoveGroup is for one arm, 'left' or 'right', not {side!r}")
        self.robot = robot
        self.side = side
        self.arm = robot.arm(side)
        self.scene = scene
        self.options = options or MoveGroupOptions()
        self.ik = ArmIK(side, scene.desc)
        self.planner = JointPlanner(scene, side, self.options.planner)
        self.rng = rng or np.random.default_rng(0)
        arm = scene.desc.arm(side)
        self.joint_names = arm.joints
        self._vmax = scene.desc.velocity_limits(arm.joints)
        self._open = arm.gripper.opening_range[1]
        self._active: ActionHandle | None = None
        self._scope: MotionScope | None = None
        self.coordinator = coordinator
        """Keeps this arm's motions apart in time from the other arm's, when both work
        at once (see :mod:`rapidbaxter.motion.coordination`); None: one at a time."""
        self.records: list[MotionRecord] = []
        """Every planned motion sent to the arm, in order."""
        self.timeline = timeline or Timeline(robot.clock.now)
        """Where the arm's robot time goes (shared by the groups of one cell); planning,
        settling and waiting for the other arm are marked here."""
        self.sending: Listeners[JointTrajectory] = Listeners()
        """Hear each trajectory just before it goes to the arm (a live view draws it)."""

    # ------------------------------------------------------------------ state

    def sync(self) -> FloatArray:
        """Copy both arms' and grippers' state from the robot into the scene; return
        this arm's joints."""
        for side in SIDES:
            a = self.robot.arm(side)
            self.scene.set_arm(side, a.joint_positions, self._open * a.gripper.position / 100.0)
        return np.asarray(self.arm.joint_positions, dtype=float)

    @property
    def joint_positions(self) -> FloatArray:
        return np.asarray(self.arm.joint_positions, dtype=float)

    def end_effector_pose(self) -> Pose:
        return self.ik.fk(self.joint_positions)

    # ------------------------------------------------------------------ planning

    def plan_to_joints(
        self,
        goal: FloatArray,
        start: FloatArray | None = None,
        timing: TimingOptions | None = None,
    ) -> MotionPlan:
        """Plan to joint values (``start``: the arm's current joints)."""
        self.check_cancelled()
        start = self.sync() if start is None else np.asarray(start, dtype=float)
        with self._planning():
            res = self.planner.plan(start, [np.asarray(goal, dtype=float)])
        return self.timed(res.path, res.planning_time, res.stage, timing=timing)

    def plan_to_pose(
        self,
        pose: Pose,
        start: FloatArray | None = None,
        ik: IKOptions | None = None,
        timing: TimingOptions | None = None,
    ) -> MotionPlan:
        """Plan to an end-effector pose: goals from IK (nearest the start first, then
        others from restarts), the planner takes the nearest one it can reach."""
        self.check_cancelled()
        t0 = time.perf_counter()
        start = self.sync() if start is None else np.asarray(start, dtype=float)
        label = f"pose ({', '.join(f'{v:.3f}' for v in pose.position)}) m"
        with self._planning():
            goals = self.ik_goals(pose, start, ik)
            res = self.planner.plan(start, goals, goal_label=label)
        return self.timed(res.path, time.perf_counter() - t0, res.stage, timing=timing)

    def ik_goals(
        self, pose: Pose, seed: FloatArray, ik: IKOptions | None = None
    ) -> list[FloatArray]:
        """Distinct IK solutions for ``pose``, collision-free ones first: from ``seed``,
        then from random starts until ``ik_goals`` free ones are found (after twelve
        starts per wanted goal it settles for fewer; with none free it keeps going up to
        ``MAX_GOAL_STARTS``: near an obstacle few arm postures fit). Raises
        :class:`NoIKSolution` if there is no solution at all."""
        with self.timeline.part(self.side, "planning"):
            return self._ik_goals(pose, seed, ik)

    def _ik_goals(self, pose: Pose, seed: FloatArray, ik: IKOptions | None) -> list[FloatArray]:
        ik = ik or self.options.ik
        free: list[FloatArray] = []
        blocked: list[FloatArray] = []
        wanted = self.options.ik_goals
        lo, hi = self.ik.lower, self.ik.upper
        error: NoIKSolution | None = None
        # After the first solve, one attempt from each random start and no restarts:
        # restarts from the IK's seed library would find the same solution every time.
        single = replace(ik, max_attempts=1)
        for k in range(1 + MAX_GOAL_STARTS):
            if len(free) >= wanted or (free and k > 12 * wanted):
                break
            start = seed if k == 0 else self.rng.uniform(lo, hi)
            try:
                q = self.ik.solve(pose, start, ik if k == 0 else single, self.rng)
            except NoIKSolution as exc:
                if k == 0:
                    error = exc
                continue
            if any(float(np.max(np.abs(q - g))) < 0.1 for g in (*free, *blocked)):
                continue
            (free if self.scene.is_free(self.side, q) else blocked).append(q)
        if not free and not blocked:
            raise error or NoIKSolution(f"{self.side} arm: no IK solution for {pose}")
        return [*free, *blocked]

    def plan_cartesian(
        self,
        waypoints: Sequence[Pose],
        start: FloatArray | None = None,
        options: CartesianOptions | None = None,
        min_fraction: float = 1.0,
        timing: TimingOptions | None = None,
    ) -> MotionPlan:
        """A straight-line motion through ``waypoints``; raises :class:`PlanningFailed`
        when less than ``min_fraction`` of it is possible. ``timing``: how fast (default:
        the group's)."""
        self.check_cancelled()
        t0 = time.perf_counter()
        start = self.sync() if start is None else np.asarray(start, dtype=float)
        with self._planning():
            cp = cartesian_path(
                self.ik, self.planner, start, waypoints, options or self.options.cartesian
            )
        if cp.fraction < min_fraction - 1e-9:
            end = waypoints[-1].position
            raise PlanningFailed(
                f"{self.side} arm: the straight line to ({end[0]:.3f}, {end[1]:.3f}, "
                f"{end[2]:.3f}) m is only {cp.fraction:.0%} possible ({cp.stopped_because}); "
                f"needed {min_fraction:.0%}"
            )
        return self.timed(
            cp.path, time.perf_counter() - t0, "cartesian", cp.fraction, timing=timing
        )

    def timed(
        self,
        path: FloatArray,
        planning_time: float = 0.0,
        stage: str = "given",
        fraction: float = 1.0,
        timing: TimingOptions | None = None,
    ) -> MotionPlan:
        """A joint path (one row per waypoint) timed within this arm's limits, as it
        is: nothing checks it for collisions."""
        traj = time_parameterize(
            self.joint_names,
            path,
            self._vmax,
            timing or self.options.timing,
            position_limits=(self.ik.lower, self.ik.upper),
        )
        return MotionPlan(self.side, path, traj, planning_time, stage, fraction)

    @contextmanager
    def _planning(self) -> Iterator[None]:
        """Plan (robot time marked ``planning``) with the other arm where its committed
        motion leaves it (when both arms work at once)."""
        with self.timeline.part(self.side, "planning"):
            if self.coordinator is None:
                yield
            else:
                with self.coordinator.planning(self.side):
                    yield

    # ------------------------------------------------------------------ execution

    @contextmanager
    def scope(self) -> Iterator[MotionScope]:
        """The motions of this block, cancellable together (see :class:`MotionScope`)."""
        outer, scope = self._scope, MotionScope(self)
        self._scope = scope
        try:
            yield scope
        finally:
            scope.done = True
            self._scope = outer

    def cancelled(self) -> bool:
        """Whether the current scope was cancelled."""
        return self._scope is not None and self._scope.cancelled

    def check_cancelled(self) -> None:
        """Raise :class:`ActionCancelled` if the current scope was cancelled."""
        if self._scope is not None and self._scope.cancelled:
            raise ActionCancelled(f"{self.side} arm: cancelled")

    def execute(
        self, plan: MotionPlan | JointTrajectory, wait: bool = True, settle: bool = True
    ) -> ExecutionReport | ActionHandle:
        """Send the plan's trajectory to the arm. With ``wait``, follow it to the end and
        report how the real motion compared with the plan; else return the handle.
        With ``settle`` the arm is let come to rest at the goal before it is judged
        (what a grasp or a release needs); without, a motion the controller reports
        done within the goal tolerance is over at once (the next one starts from
        there). In a cancelled :meth:`scope` it raises :class:`ActionCancelled` (the
        arm stopped where it was)."""
        self.check_cancelled()
        traj = plan.trajectory if isinstance(plan, MotionPlan) else plan
        checked = 0.0
        if self.coordinator is not None:
            self._wait_for_the_other_arm(traj)
            checked = self.coordinator.stats[self.side].check_ms[-1]
        if isinstance(plan, MotionPlan):
            self.records.append(
                MotionRecord(plan.stage, plan.path, plan.planning_time * 1000.0, checked)
            )
        self.timeline.moved(self.side, traj.duration or 0.0)
        self.sending.notify(traj)
        handle = self.arm.follow(traj)
        self._active = handle
        if not wait:
            return handle
        return self.monitor(handle, traj, settle)

    def _wait_for_the_other_arm(self, traj: JointTrajectory) -> None:
        """Commit ``traj`` with the coordinator and wait (cancellably) for the start it
        gives: the earliest at which the other arm's committed motion leaves room."""
        scope = self._scope
        if not self.wait_to_start(traj, lambda: scope is not None and scope.cancelled):
            raise ActionCancelled(f"{self.side} arm: cancelled while waiting for the other arm")

    def wait_to_start(self, traj: JointTrajectory, stop: Callable[[], bool]) -> bool:
        """With a coordinator: commit ``traj`` and wait for the start it gives (False,
        and the arm promised to stay, if ``stop()`` comes first). Without: True."""
        coordinator = self.coordinator
        if coordinator is None:
            return True
        clock = self.robot.clock
        now = clock.now()
        start = coordinator.schedule(self.side, traj, now)
        if start > now:
            with self.timeline.part(self.side, "wait"):
                clock.wait_until(stop, start - now)
            coordinator.stats[self.side].waited += clock.now() - now
        if stop():
            coordinator.settle(self.side, self.joint_positions)  # it stays here
            return False
        return True

    def settled(self) -> None:
        """Tell the coordinator (if any) that the arm is at rest where it is."""
        if self.coordinator is not None:
            self.coordinator.settle(self.side, self.joint_positions)

    def monitor(
        self, handle: ActionHandle, traj: JointTrajectory, settle: bool = True
    ) -> ExecutionReport:
        """Wait for ``handle`` while comparing the arm with ``traj`` every 0.1 s (and,
        with a coordinator, checking every 0.05 s that the other arm keeps its promise)."""
        times = np.array([p.time_from_start or 0.0 for p in traj.points])
        pos = np.array([p.positions for p in traj.points])
        clock = self.robot.clock
        t_start = clock.now()
        deviation = 0.0
        duration = float(times[-1])
        scope = self._scope
        stopped = (lambda: scope.cancelled) if scope is not None else (lambda: False)
        coordinator = self.coordinator
        period = 0.1 if coordinator is None else coordinator.options.step
        while not handle.done and not stopped():
            clock.wait_until(lambda: handle.done or stopped(), period)
            t = min(clock.now() - t_start, duration)
            ref = np.array([np.interp(t, times, pos[:, j]) for j in range(pos.shape[1])])
            deviation = max(deviation, float(np.max(np.abs(self.joint_positions - ref))))
            if coordinator is not None and not handle.done:
                other = self.robot.arm("right" if self.side == "left" else "left")
                why = coordinator.check(self.side, self.joint_positions, other.joint_positions)
                if why is not None:
                    self.stop()
                    self.sync()
                    coordinator.settle(self.side, self.joint_positions)
                    log.warning("%s", why)
                    raise OtherArmInTheWay(why)
        if stopped():
            self.stop()
            self.sync()
            if coordinator is not None:
                coordinator.settle(self.side, self.joint_positions)
            raise ActionCancelled(f"{self.side} arm: cancelled mid-motion")
        result = handle.result
        assert result is not None
        reported = result.status in (ActionStatus.SUCCEEDED, ActionStatus.FAILED)
        there = result.status is ActionStatus.SUCCEEDED and (
            float(np.max(np.abs(self.joint_positions - pos[-1]))) <= self.options.goal_tolerance
        )
        if reported and self.options.settle_time > 0 and (settle or not there):
            # The controller reports the motion over; let the arm come to rest before
            # judging (a grasp needs the last millimetres). A reported failure may be
            # false: the arm's actual state decides.
            goal = pos[-1]
            with self.timeline.part(self.side, "settle"):
                clock.wait_until(
                    lambda: (
                        stopped() or float(np.max(np.abs(self.joint_positions - goal))) < SETTLED
                    ),
                    self.options.settle_time,
                )
            self.check_cancelled()
        final = float(np.max(np.abs(self.joint_positions - pos[-1])))
        ok = reported and final <= self.options.goal_tolerance
        false_report = ok and result.status is ActionStatus.FAILED
        if false_report:
            log.info(
                "%s arm: %r, but the arm is at the goal (error %.4f rad): carrying on",
                self.side, result.message, final,
            )  # fmt: skip
        if not ok:
            log.warning(
                "%s arm: execution %s (%s), final error %.3f rad, max deviation %.3f rad",
                self.side, result.status.name, result.message, final, deviation,
            )  # fmt: skip
        self.sync()
        if coordinator is not None:
            coordinator.settle(self.side, self.joint_positions)
        return ExecutionReport(result, final, deviation, ok, false_report)

    def move_to_joints(self, goal: FloatArray) -> ExecutionReport:
        """Plan and move to joint values; raises a :class:`PlanningError` when there is
        no plan and :class:`ExecutionFailed` when the arm does not get there."""
        return self._checked(self.execute(self.plan_to_joints(goal)))

    def move_to_pose(self, pose: Pose) -> ExecutionReport:
        return self._checked(self.execute(self.plan_to_pose(pose)))

    def move_to_named(self, name: str) -> ExecutionReport:
        """Move to a named pose (``neutral`` from the SRDF, ``untucked``/``ready``)."""
        goal = np.array(named_pose(self.scene.desc, name, self.side))
        return self.move_to_joints(goal)

    def stop(self) -> None:
        """Stop the arm where it is."""
        if self._active is not None and not self._active.done:
            self._active.cancel()
        self.arm.stop()

    def _checked(self, report: ExecutionReport | ActionHandle) -> ExecutionReport:
        assert isinstance(report, ExecutionReport)
        if not report.ok:
            raise ExecutionFailed(
                f"{self.side} arm: the motion ended {report.result.status.name.lower()} "
                f"({report.result.message}); final joint error {report.final_error:.3f} rad "
                f"(tolerance {self.options.goal_tolerance} rad), largest deviation from the "
                f"plan {report.max_deviation:.3f} rad"
            )
        return report


class DualMoveGroup:
    """Both arms, moved one after the other (thesis §4.4: dual-arm demos)."""

    def __init__(
        self, robot: Robot, scene: PlanningScene, options: MoveGroupOptions | None = None
    ) -> None:
        self.groups = {side: MoveGroup(robot, side, scene, options) for side in SIDES}

    def __getitem__(self, side: str) -> MoveGroup:
        if side not in self.groups:
            raise ConfigurationError(f"no arm {side!r}: use 'left' or 'right'")
        return self.groups[side]

    @property
    def left(self) -> MoveGroup:
        return self.groups["left"]

    @property
    def right(self) -> MoveGroup:
        return self.groups["right"]

    def move_to_named(self, name: str, order: Sequence[str] = SIDES) -> dict[str, ExecutionReport]:
        """Move each arm in ``order`` to the named pose, one after the other."""
        return {side: self[side].move_to_named(name) for side in order}

    def stop(self) -> None:
        for g in self.groups.values():
            g.stop()
