"""An arm through its FollowJointTrajectory action, with the clock-trust and
liveness checks before and while it moves."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np

from rapidbaxter.errors import RobotConnectionLost, RobotUnreachable, TrajectoryError
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.robot.handles import PolledActionHandle
from rapidbaxter.robot.ros.camera import RosCamera
from rapidbaxter.robot.ros.gripper import RosGripper
from rapidbaxter.robot.ros.node import ACCEPT_TIMEOUT
from rapidbaxter.robot.ros.topics import trajectory_action
from rapidbaxter.robot.trajectory import check_trajectory
from rapidbaxter.robot.types import ActionResult, ActionStatus, JointTrajectory

if TYPE_CHECKING:
    from rapidbaxter.robot.ros.backend import RosRobot


class RosArm:
    def __init__(self, robot: RosRobot, side: str) -> None:
        import actionlib

        self._robot = robot
        self._side = side
        group = robot._desc.arm(side)
        self._group = group
        self._lower, self._upper = robot._desc.limits(group.joints)
        self._vmax = robot._desc.velocity_limits(group.joints)
        self._client = actionlib.ActionClient(
            trajectory_action(side), robot.control.FollowJointTrajectoryAction
        )
        self._gripper = RosGripper(robot, side)
        self._camera = RosCamera(robot, f"{side}_hand_camera")
        self.start_latencies: list[float] = []
        """Wall seconds from :meth:`follow` to the robot accepting each trajectory."""

    def wait_for_server(self, timeout: float) -> None:
        rospy = self._robot.rospy
        if not self._client.wait_for_server(rospy.Duration(timeout)):
            raise RobotUnreachable(
                f"no trajectory action server at {trajectory_action(self._side)} within "
                f"{timeout} s: on a real Baxter, run baxter_interface's "
                "joint_trajectory_action_server.py"
            )

    @property
    def side(self) -> str:
        return self._side

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._group.joints

    @property
    def joint_positions(self) -> FloatArray:
        return self._robot._joint_array(self._group.joints, 0)

    @property
    def joint_velocities(self) -> FloatArray:
        return self._robot._joint_array(self._group.joints, 1)

    @property
    def endpoint_pose(self) -> Pose:
        q = dict(zip(self._group.joints, self.joint_positions, strict=True))
        return self._robot._frame_pose(self._group.ee_link, q)

    def follow(self, trajectory: JointTrajectory) -> PolledActionHandle:
        r = self._robot
        r.check_alive()
        r.check_clock()
        checked = check_trajectory(
            trajectory, self._group.joints, self._lower, self._upper, self._vmax,
            self.joint_positions,
        )  # fmt: skip
        goal = r.control.FollowJointTrajectoryGoal()
        traj = goal.trajectory
        traj.joint_names = list(self._group.joints)
        from trajectory_msgs.msg import JointTrajectoryPoint

        for i, t in enumerate(checked.times):
            p = JointTrajectoryPoint()
            p.positions = [float(v) for v in checked.positions[i]]
            if checked.velocities is not None:
                p.velocities = [float(v) for v in checked.velocities[i]]
            if checked.accelerations is not None:
                p.accelerations = [float(v) for v in checked.accelerations[i]]
            p.time_from_start = r.rospy.Duration.from_sec(float(t))
            traj.points.append(p)
        return self._send(goal)

    def _send(self, goal: Any) -> PolledActionHandle:
        """Send a goal and wait until the robot accepts it (or raise what it rejects)."""
        import actionlib

        r = self._robot
        t0 = time.perf_counter()
        worst = [0.0]  # largest joint error the robot's feedback reported

        def on_feedback(_: Any, fb: Any) -> None:
            if len(fb.error.positions):
                worst[0] = max(worst[0], float(np.max(np.abs(fb.error.positions))))

        gh = self._client.send_goal(
            goal, feedback_cb=on_feedback, transition_cb=lambda _: r.notify()
        )
        comm, status = actionlib.CommState, actionlib.GoalStatus
        waiting = (comm.WAITING_FOR_GOAL_ACK, comm.PENDING)

        def answered() -> bool:  # accepted, or rejected with its result (the reason)
            state = gh.get_comm_state()
            if state in waiting:
                return False
            return gh.get_goal_status() != status.REJECTED or state == comm.DONE

        # As long as the robot may stay silent before it counts as lost.
        patience = max(ACCEPT_TIMEOUT, r.liveness_timeout)
        r.wait_wall(answered, patience)  # woken by the goal's transitions
        if not answered():
            gh.cancel()
            raise RobotConnectionLost(
                f"the {self._side} arm's trajectory server did not answer the goal within "
                f"{patience} s"
            )
        self.start_latencies.append(time.perf_counter() - t0)
        if gh.get_goal_status() == status.REJECTED:
            res = gh.get_result()
            text = (res.error_string if res is not None else "") or gh.get_goal_status_text()
            raise TrajectoryError(f"the robot rejected the trajectory: {text}")

        def poll() -> ActionResult | None:
            if gh.get_comm_state() != comm.DONE:
                return None
            code = gh.get_goal_status()
            res = gh.get_result()
            text = (res.error_string if res is not None else "") or gh.get_goal_status_text()
            now, err = r.clock.now(), worst[0]
            if code == status.SUCCEEDED:
                return ActionResult(ActionStatus.SUCCEEDED, text or "reached the goal", now, err)
            if code in (status.PREEMPTED, status.RECALLED):
                why = "preempted by a newer trajectory" if code == status.PREEMPTED else "cancelled"
                return ActionResult(ActionStatus.CANCELLED, text or why, now, err)
            error = res.error_code if res is not None else None
            if error == r.control.FollowJointTrajectoryResult.GOAL_TOLERANCE_VIOLATED:
                return ActionResult(ActionStatus.FAILED, text, now, err)
            return ActionResult(ActionStatus.ABORTED, text or "aborted by the robot", now, err)

        return PolledActionHandle(r.clock, poll, gh.cancel)

    def stop(self) -> None:
        self._client.cancel_all_goals()

    def unregister(self) -> None:
        self._client.stop()
        self._gripper.unregister()
        self._camera.close()

    @property
    def gripper(self) -> RosGripper:
        return self._gripper

    @property
    def camera(self) -> RosCamera:
        return self._camera
