"""A gripper through Rethink's end-effector command and state topics."""

from __future__ import annotations

import itertools
import time
from typing import TYPE_CHECKING, Any

from rapidbaxter.errors import RobotUnreachable
from rapidbaxter.robot.handles import PolledActionHandle
from rapidbaxter.robot.ros.topics import gripper_topics
from rapidbaxter.robot.types import ActionResult, ActionStatus

if TYPE_CHECKING:
    from rapidbaxter.robot.ros.backend import RosRobot


class RosGripper:
    """Rethink's electric gripper through ``EndEffectorCommand`` and ``…State``."""

    def __init__(self, robot: RosRobot, side: str) -> None:
        self._robot = robot
        self._side = side
        command, state = gripper_topics(side)
        self._state: Any = None
        self._seq = itertools.count(int(time.time()) % 100000 * 10)
        self._current = 0
        self._effort = robot._desc.joints[robot._desc.arms[side].gripper.finger_joints[0]].effort
        self._pub = robot.rospy.Publisher(command, robot.baxter.EndEffectorCommand, queue_size=10)
        self._sub = robot.rospy.Subscriber(
            state, robot.baxter.EndEffectorState, self._on_state, queue_size=1
        )

    def _on_state(self, msg: Any) -> None:
        self._state = msg
        self._robot.notify()

    def wait_ready(self, timeout: float) -> None:
        self._robot.wait_wall(lambda: self._state is not None, timeout, alive=False)
        if self._state is None:
            raise RobotUnreachable(
                f"no {self._side} gripper state on {gripper_topics(self._side)[1]} within "
                f"{timeout} s: is a Rethink electric gripper fitted and the robot enabled?"
            )
        if not self._state.calibrated:
            self._command("calibrate").wait(timeout=10.0)

    def _command(self, command: str) -> PolledActionHandle:
        r = self._robot
        r.check_alive()
        state = self._state
        seq = next(self._seq)
        self._current = seq
        msg = r.baxter.EndEffectorCommand()
        msg.id = state.id if state is not None else 0
        msg.command = command
        msg.sender = "rapidbaxter"
        msg.sequence = seq
        self._pub.publish(msg)

        def poll() -> ActionResult | None:
            if self._current != seq:
                return ActionResult(
                    ActionStatus.CANCELLED, "overridden by a newer gripper command", r.clock.now()
                )
            st = self._state
            if st is None or st.command_sequence != seq or st.moving:
                return None
            if st.error:
                return ActionResult(
                    ActionStatus.FAILED,
                    "the gripper reported an error (check the robot's actual state)",
                    r.clock.now(),
                )
            return ActionResult(ActionStatus.SUCCEEDED, f"gripper {command}", r.clock.now())

        def cancel() -> None:
            self._current = next(self._seq)
            stop = r.baxter.EndEffectorCommand()
            stop.id, stop.command, stop.sequence = msg.id, "stop", self._current
            self._pub.publish(stop)

        return PolledActionHandle(r.clock, poll, cancel)

    def open(self) -> PolledActionHandle:
        return self._command("release")

    def close(self) -> PolledActionHandle:
        return self._command("grip")

    @property
    def position(self) -> float:
        return float(self._state.position) if self._state is not None else 0.0

    @property
    def force(self) -> float:
        return float(self._state.force) / 100.0 * self._effort if self._state is not None else 0.0

    @property
    def is_gripping(self) -> bool:
        return bool(self._state is not None and self._state.gripping)

    def unregister(self) -> None:
        self._sub.unregister()
        self._pub.unregister()
