"""The sim-server's trajectory action servers: ``FollowJointTrajectory`` for each arm,
answering as Baxter's joint trajectory action server does — rejecting a goal while the
robot is disabled, with an old stamp or the wrong joints; preempting the running goal
with a newer one; feedback at 50 Hz; a goal-tolerance failure reported as one even when
the arm arrived."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rapidbaxter.errors import TrajectoryError
from rapidbaxter.model import SIDES
from rapidbaxter.robot.protocol import ActionHandle
from rapidbaxter.robot.ros.topics import trajectory_action
from rapidbaxter.robot.types import ActionStatus, JointTrajectory, TrajectoryPoint
from rapidbaxter.sim.controllers import MotionStatus

if TYPE_CHECKING:
    from rapidbaxter.robot.ros.server import SimServer


@dataclass
class _Goal:
    handle: Any  # actionlib ServerGoalHandle
    action: ActionHandle


class TrajectoryServers:
    """Both arms' action servers of ``server`` (started here)."""

    def __init__(self, server: SimServer) -> None:
        import actionlib

        self._server = server
        self.robot = server.robot
        self.control = server.control
        self._lock = threading.Lock()
        self._goals: dict[str, _Goal | None] = {s: None for s in SIDES}
        self._servers = {
            s: actionlib.ActionServer(
                trajectory_action(s),
                self.control.FollowJointTrajectoryAction,
                goal_cb=lambda gh, side=s: self._on_goal(side, gh),
                cancel_cb=lambda gh, side=s: self._on_cancel(side, gh),
                auto_start=False,
            )
            for s in SIDES
        }
        for action_server in self._servers.values():
            action_server.start()

    def _on_goal(self, side: str, gh: Any) -> None:
        result = self.control.FollowJointTrajectoryResult()
        if not self._server.enabled:
            result.error_code = result.INVALID_GOAL
            result.error_string = "the robot is disabled: enable it (/robot/set_super_enable)"
            gh.set_rejected(result, result.error_string)
            return
        goal = gh.get_goal()
        traj = goal.trajectory
        stamp = traj.header.stamp.to_sec()
        if stamp > 0 and self._server.stamp().to_sec() - stamp > 1.0:
            result.error_code = result.OLD_HEADER_TIMESTAMP
            result.error_string = f"the trajectory's start stamp {stamp:.3f} s is in the past"
            gh.set_rejected(result, result.error_string)
            return
        joints = self.robot.arm(side).joint_names
        if sorted(traj.joint_names) != sorted(joints):
            result.error_code = result.INVALID_JOINTS
            result.error_string = (
                f"the {side} arm's joints are {list(joints)}, the goal names "
                f"{list(traj.joint_names)}"
            )
            gh.set_rejected(result, result.error_string)
            return
        try:
            trajectory = from_ros(traj)
            with self._lock:
                action = self.robot.arm(side).follow(trajectory)
                previous = self._goals[side]
                self._goals[side] = _Goal(gh, action)
        except (TrajectoryError, ValueError) as exc:
            result.error_code = result.INVALID_GOAL
            result.error_string = str(exc)
            gh.set_rejected(result, result.error_string)
            return
        gh.set_accepted("following")
        if previous is not None:
            previous.handle.set_canceled(None, "preempted by a newer trajectory")

    def _on_cancel(self, side: str, gh: Any) -> None:
        with self._lock:
            current = self._goals[side]
            if current is not None and current.handle == gh:
                current.action.cancel()
                self._goals[side] = None
                gh.set_canceled(None, "cancelled")

    def poll(self, feedback: bool) -> None:
        with self._lock:
            for side, g in self._goals.items():
                if g is not None and not g.action.done and feedback:
                    self._feedback(side, g)
                if g is None or not g.action.done:
                    continue
                self._goals[side] = None
                res = g.action.result
                assert res is not None
                result = self.control.FollowJointTrajectoryResult()
                result.error_string = res.message
                if res.status is ActionStatus.SUCCEEDED:
                    result.error_code = result.SUCCESSFUL
                    g.handle.set_succeeded(result, res.message)
                elif res.status is ActionStatus.CANCELLED:
                    g.handle.set_canceled(result, res.message)
                else:
                    # FAILED: the controller reports failure (goal tolerance, as Baxter's
                    # action server does even when the arm arrived); ABORTED: stopped.
                    why = self.robot.sim.arms[side].status  # why the controller stopped
                    failed = res.status is ActionStatus.FAILED or (
                        why is MotionStatus.GOAL_TOLERANCE_VIOLATED
                    )
                    result.error_code = (
                        result.GOAL_TOLERANCE_VIOLATED if failed else result.PATH_TOLERANCE_VIOLATED
                    )
                    g.handle.set_aborted(result, res.message)

    def _feedback(self, side: str, g: _Goal) -> None:
        """Desired, actual and error of the motion now, as Baxter's action server."""
        ctrl = self.robot.sim.arms[side]
        ref = ctrl.reference
        if ref is None:
            return
        desired, _ = ref.sample(self.robot.clock.now() - ctrl.start)
        actual = self.robot.arm(side).joint_positions
        fb = self.control.FollowJointTrajectoryFeedback()
        fb.header.stamp = self._server.stamp()
        fb.joint_names = list(self.robot.arm(side).joint_names)
        fb.desired.positions = [float(v) for v in desired]
        fb.actual.positions = [float(v) for v in actual]
        fb.error.positions = [float(a - d) for a, d in zip(actual, desired, strict=True)]
        g.handle.publish_feedback(fb)


def from_ros(traj: Any) -> JointTrajectory:
    """A ``trajectory_msgs/JointTrajectory`` as the robot interface's value."""
    points = []
    for p in traj.points:
        points.append(
            TrajectoryPoint(
                positions=tuple(p.positions),
                velocities=tuple(p.velocities) if len(p.velocities) else None,
                accelerations=tuple(p.accelerations) if len(p.accelerations) else None,
                time_from_start=p.time_from_start.to_sec(),
            )
        )
    return JointTrajectory(tuple(traj.joint_names), tuple(points))
