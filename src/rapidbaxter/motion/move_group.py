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
from rapidbaxter.motion.coordination import ArmCoordinator
from rapidbaxter.motion.execution import MotionScope, monitor
from rapidbaxter.motion.ik import ArmIK, IKOptions
from rapidbaxter.motion.ik_goals import ik_goals
from rapidbaxter.motion.planner import JointPlanner
from rapidbaxter.motion.plans import ExecutionReport, MotionPlan, MotionRecord, MoveGroupOptions
from rapidbaxter.motion.scene import PlanningScene
from rapidbaxter.motion.timing import TimingOptions, shortest_duration, time_parameterize
from rapidbaxter.robot import ActionHandle, JointTrajectory, Robot
from rapidbaxter.timeline import Timeline

log = logging.getLogger(__name__)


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
        self._what_if = threading.local()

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

    def plan_through(
        self,
        waypoints: Sequence[FloatArray],
        start: FloatArray | None = None,
        timing: TimingOptions | None = None,
    ) -> MotionPlan:
        """Plan through joint ``waypoints`` in turn (each leg collision-free, the last
        the goal), timed as one motion that stops nowhere on the way."""
        self.check_cancelled()
        if not waypoints:
            raise ConfigurationError("plan_through needs at least one waypoint")
        t0 = time.perf_counter()
        start = self.sync() if start is None else np.asarray(start, dtype=float)
        legs = [start[None, :]]
        with self._planning():
            for goal in waypoints:
                res = self.planner.plan(legs[-1][-1], [np.asarray(goal, dtype=float)])
                legs.append(res.path[1:])
        path = np.concatenate(legs)
        return self.timed(path, time.perf_counter() - t0, "through", timing=timing)

    def plan_to_pose(
        self,
        pose: Pose,
        start: FloatArray | None = None,
        ik: IKOptions | None = None,
        timing: TimingOptions | None = None,
    ) -> MotionPlan:
        """Plan to an end-effector pose: goals from IK (nearest the start first, then
        others from restarts), the planner takes the nearest one it can reach."""
        return self.plan_to_any_pose([pose], start, timing, ik)

    def plan_to_any_pose(
        self,
        poses: Sequence[Pose],
        start: FloatArray | None = None,
        timing: TimingOptions | None = None,
        ik: IKOptions | None = None,
    ) -> MotionPlan:
        """Plan to whichever of ``poses`` (end-effector poses that serve alike, e.g. a
        camera view and the hand turned a half turn) the planner reaches nearest: the
        IK goals of all of them go to the planner at once. Raises :class:`NoIKSolution`
        when none has one, and the planner's error when none is reachable."""
        self.check_cancelled()
        if not poses:
            raise ConfigurationError("plan_to_any_pose needs at least one pose")
        t0 = time.perf_counter()
        start = self.sync() if start is None else np.asarray(start, dtype=float)
        label = " or ".join(f"({', '.join(f'{v:.3f}' for v in p.position)})" for p in poses)
        goals: list[FloatArray] = []
        missing: NoIKSolution | None = None
        with self._planning():
            for pose in poses:
                try:
                    goals += self.ik_goals(pose, start, ik)
                except NoIKSolution as exc:
                    missing = exc
            if not goals:
                assert missing is not None
                raise missing
            res = self.planner.plan(start, goals, goal_label=f"pose {label} m")
        return self.timed(res.path, time.perf_counter() - t0, res.stage, timing=timing)

    def travel_time(self, goal: FloatArray, start: FloatArray | None = None) -> float:
        """s at least the arm takes from ``start`` (default: where it is) to the joint
        values ``goal`` at full speed (:func:`~rapidbaxter.motion.timing.shortest_duration`):
        how to rank postures that reach the same pose."""
        start = self.joint_positions if start is None else start
        return shortest_duration(start, goal, self._vmax)

    def ik_goals(
        self, pose: Pose, seed: FloatArray, ik: IKOptions | None = None
    ) -> list[FloatArray]:
        """Distinct IK solutions for ``pose``, collision-free ones first: from ``seed``,
        then from random starts until ``ik_goals`` free ones are found (after twelve
        starts per wanted goal it settles for fewer; with none free it keeps going up to
        ``MAX_GOAL_STARTS``: near an obstacle few arm postures fit). Raises
        :class:`NoIKSolution` if there is no solution at all."""
        with self.timeline.part(self.side, "planning"):
            return ik_goals(
                self.ik,
                lambda q: self.scene.is_free(self.side, q),
                pose,
                seed,
                ik or self.options.ik,
                self.options.ik_goals,
                self.rng,
            )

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
    def the_other_arm_away(self, named: str = "parked") -> Iterator[None]:
        """In this block, on this thread only, plan as if the other arm stood at its
        ``named`` pose and stayed there (not where its committed motion leaves it):
        would this arm have a way, were the other out of it?"""
        other = ArmCoordinator.other(self.side)
        q = np.array(named_pose(self.scene.desc, named, other))
        before = getattr(self._what_if, "away", False)
        self._what_if.away = True
        try:
            with self.scene.assume(other, q):
                yield
        finally:
            self._what_if.away = before

    @contextmanager
    def _planning(self) -> Iterator[None]:
        """Plan (robot time marked ``planning``) with the other arm where its committed
        motion leaves it (when both arms work at once; see :meth:`the_other_arm_away`)."""
        with self.timeline.part(self.side, "planning"):
            if self.coordinator is None or getattr(self._what_if, "away", False):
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

    @property
    def current_scope(self) -> MotionScope | None:
        """The innermost :meth:`scope` open now (None: none)."""
        return self._scope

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
        with a coordinator, checking every 0.05 s that the other arm keeps its promise);
        see :func:`rapidbaxter.motion.execution.monitor`."""
        return monitor(self, handle, traj, settle)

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
