"""The simulated robot's parts behind the robot interface: its grippers, arms and head
(its cameras are in :mod:`~rapidbaxter.robot.sim_camera`). Each reads and commands
the :class:`~rapidbaxter.sim.physics.Simulation` through its
:class:`~rapidbaxter.robot.sim_backend.SimRobot`, under the robot's lock; their actions
are polled handles that step the simulation while they are waited for."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.robot.handles import PolledActionHandle
from rapidbaxter.robot.sim_camera import SimCamera
from rapidbaxter.robot.trajectory import check_head_pan, check_trajectory
from rapidbaxter.robot.types import ActionResult, ActionStatus, JointTrajectory
from rapidbaxter.sim.controllers import JointReference, MotionStatus

if TYPE_CHECKING:
    from rapidbaxter.robot.sim_backend import SimRobot

_MOTION_STATUS = {
    MotionStatus.SUCCEEDED: (ActionStatus.SUCCEEDED, "reached the goal"),
    MotionStatus.PATH_TOLERANCE_VIOLATED: (
        ActionStatus.ABORTED,
        "stopped: the arm fell too far behind the trajectory (blocked or overloaded)",
    ),
    MotionStatus.GOAL_TOLERANCE_VIOLATED: (
        ActionStatus.ABORTED,
        "stopped: the arm did not settle at the goal in time",
    ),
    MotionStatus.PREEMPTED: (ActionStatus.CANCELLED, "cancelled"),
}
FALSE_FAILURE_MESSAGE = "the controller reported a failure (check the robot's actual state)"


class SimGripper:
    def __init__(self, robot: SimRobot, side: str) -> None:
        self._robot = robot
        self._side = side
        self._upper = robot.sim.desc.arms[side].gripper.opening_range[1]

    def _command(self, closed: bool) -> PolledActionHandle:
        r = self._robot
        with r._locked():
            r.sim.command_gripper(self._side, closed)
            fake = r._false_failure(r.sim.realism.false_gripper_failure)
        verb = "closed" if closed else "opened"

        def poll() -> ActionResult | None:
            if r.sim.hands[self._side].closing != closed:
                return ActionResult(
                    ActionStatus.CANCELLED, "overridden by a newer gripper command", r.clock.now()
                )
            if not r.sim.gripper_settled(self._side):
                return None
            if fake:
                return ActionResult(ActionStatus.FAILED, FALSE_FAILURE_MESSAGE, r.clock.now())
            return ActionResult(ActionStatus.SUCCEEDED, f"gripper {verb}", r.clock.now())

        def cancel() -> None:
            # Stop where the fingers are.
            g = r.sim.hands[self._side].target
            g.goal = g.value

        return PolledActionHandle(r.clock, poll, cancel, r._locked)

    def open(self) -> PolledActionHandle:
        return self._command(False)

    def close(self) -> PolledActionHandle:
        return self._command(True)

    @property
    def position(self) -> float:
        return 100.0 * self._robot.sim.gripper_opening(self._side) / self._upper

    @property
    def force(self) -> float:
        return max(0.0, self._robot.sim.gripper_force(self._side))

    @property
    def is_gripping(self) -> bool:
        return self._robot.sim.gripper_gripping(self._side)


class SimArm:
    def __init__(self, robot: SimRobot, side: str, camera: SimCamera) -> None:
        self._robot = robot
        self._side = side
        group = robot.sim.desc.arm(side)
        self._group = group
        self._lower, self._upper = robot.sim.desc.limits(group.joints)
        self._vmax = robot.sim.desc.velocity_limits(group.joints)
        self._gripper = SimGripper(robot, side)
        self._camera = camera

    @property
    def side(self) -> str:
        return self._side

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._group.joints

    @property
    def joint_positions(self) -> FloatArray:
        return self._robot.sim.arm_positions(self._side)

    @property
    def joint_velocities(self) -> FloatArray:
        return self._robot.sim.arm_velocities(self._side)

    @property
    def endpoint_pose(self) -> Pose:
        """From the reported joint angles, as the real robot computes it."""
        with self._robot._locked():
            q = dict(zip(self._group.joints, self.joint_positions, strict=True))
            return self._robot._kinematics.frame_pose(self._group.ee_link, q)

    def follow(self, trajectory: JointTrajectory) -> PolledActionHandle:
        r = self._robot
        with r._locked():
            checked = check_trajectory(
                trajectory,
                self._group.joints,
                self._lower,
                self._upper,
                self._vmax,
                self.joint_positions,
            )
            ref = JointReference(
                checked.times, checked.positions, checked.velocities, checked.accelerations
            )
            gen = r.sim.follow(self._side, ref, r.clock.now())
            fake = r._false_failure(r.sim.realism.false_trajectory_failure)
        ctrl = r.sim.arms[self._side]

        def poll() -> ActionResult | None:
            if ctrl.generation != gen:
                return ActionResult(
                    ActionStatus.CANCELLED, "preempted by a newer trajectory", r.clock.now()
                )
            if ctrl.status is MotionStatus.ACTIVE:
                return None
            status, message = _MOTION_STATUS[ctrl.status]
            if status is ActionStatus.SUCCEEDED and fake:
                status, message = ActionStatus.FAILED, FALSE_FAILURE_MESSAGE
            return ActionResult(status, message, float(ctrl.ended_at or 0.0), ctrl.max_error)

        return PolledActionHandle(r.clock, poll, lambda: r.sim.stop_arm(self._side), r._locked)

    def stop(self) -> None:
        with self._robot._locked():
            self._robot.sim.stop_arm(self._side)

    @property
    def gripper(self) -> SimGripper:
        return self._gripper

    @property
    def camera(self) -> SimCamera:
        return self._camera


class SimHead:
    def __init__(self, robot: SimRobot, camera: SimCamera) -> None:
        self._robot = robot
        self._camera = camera
        self._queue: tuple[object | None, list[float]] = (None, [])

    @property
    def pan(self) -> float:
        return self._robot.sim.head_pan()

    def set_pan(self, angle: float, speed: float = 1.0) -> PolledActionHandle:
        return self.pan_through([angle], speed)

    def pan_through(self, angles: Sequence[float], speed: float = 1.0) -> PolledActionHandle:
        goals = check_head_pan(angles, speed)
        r = self._robot
        with r._locked():
            token = object()  # identifies this command; a newer one overrides it
            self._queue = (token, goals[1:])
            r.sim.set_head_pan(goals[0], speed)
            j = r.sim.desc.joint(r.sim.desc.head_pan)
            final = float(np.clip(goals[-1], j.lower, j.upper))

        def poll() -> ActionResult | None:
            owner, rest = self._queue
            if owner is not token:
                return ActionResult(ActionStatus.CANCELLED, "overridden", r.clock.now())
            if not rest and r.sim.head.arrived and abs(r.sim.head_pan() - final) < 0.01:
                return ActionResult(ActionStatus.SUCCEEDED, "head turned", r.clock.now())
            return None

        def cancel() -> None:
            if self._queue[0] is token:
                self._queue = (None, [])
                r.sim.head.goal = r.sim.head.value

        return PolledActionHandle(r.clock, poll, cancel, r._locked)

    def _tick(self) -> None:
        """Start the next pan of a sequence once the head has reached the last one."""
        owner, rest = self._queue
        sim = self._robot.sim
        if rest and sim.head.arrived and abs(sim.head_pan() - sim.head.goal) < 0.03:
            sim.set_head_pan(rest[0], sim.head.speed)
            self._queue = (owner, rest[1:])

    def nod(self) -> PolledActionHandle:
        r = self._robot
        with r._locked():
            r.sim.nod()

        def poll() -> ActionResult | None:
            if r.sim.nodding or abs(r.sim.head_nod()) > 0.02:  # done once back up
                return None
            return ActionResult(ActionStatus.SUCCEEDED, "nodded", r.clock.now())

        return PolledActionHandle(r.clock, poll, lambda: None, r._locked)

    def display(self, image: np.ndarray) -> None:
        with self._robot._locked():
            try:
                self._robot.sim.set_screen(image)
            except ValueError as exc:
                raise ConfigurationError(str(exc)) from None

    @property
    def camera(self) -> SimCamera:
        return self._camera
