"""The head through ROS: pan, nod, its state, and the head screen."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.robot.handles import PolledActionHandle
from rapidbaxter.robot.ros.camera import RosCamera
from rapidbaxter.robot.ros.topics import (
    HEAD_NOD,
    HEAD_PAN,
    HEAD_STATE,
    XDISPLAY,
    head_max_speed,
    image_message,
)
from rapidbaxter.robot.trajectory import check_head_pan
from rapidbaxter.robot.types import ActionResult, ActionStatus
from rapidbaxter.screen import fit_to_screen

if TYPE_CHECKING:
    from rapidbaxter.robot.ros.backend import RosRobot


class RosHead:
    def __init__(self, robot: RosRobot) -> None:
        self._robot = robot
        self._state: Any = None
        self._queue: tuple[object | None, list[float], float] = (None, [], 1.0)
        self._target: float | None = None
        self._nodding_seen = False
        self._max_speed = head_max_speed(robot._desc)
        j = robot._desc.joint(robot._desc.head_pan)
        self._range = (j.lower, j.upper)
        self._pan_pub = robot.rospy.Publisher(HEAD_PAN, robot.baxter.HeadPanCommand, queue_size=1)
        self._nod_pub = robot.rospy.Publisher(HEAD_NOD, robot._std.Bool, queue_size=1)
        self._screen = robot.rospy.Publisher(
            XDISPLAY, robot._sensor.Image, queue_size=1, latch=True
        )
        self._sub = robot.rospy.Subscriber(
            HEAD_STATE, robot.baxter.HeadState, self._on_state, queue_size=1
        )
        self._camera = RosCamera(robot, "head_camera")

    @property
    def pan(self) -> float:
        return float(self._robot._joint_array((self._robot._desc.head_pan,), 0)[0])

    def _on_state(self, msg: Any) -> None:
        self._state = msg
        if msg.isNodding:
            self._nodding_seen = True
        owner, rest, speed = self._queue
        if rest and self._target is not None and self._arrived(self._target, 0.03):
            self._queue = (owner, rest[1:], speed)
            self._command(rest[0], speed)
        self._robot.notify()

    def _arrived(self, target: float, tol: float) -> bool:
        st = self._state
        return st is not None and not st.isTurning and abs(float(st.pan) - target) < tol

    def _command(self, angle: float, speed: float) -> None:
        self._target = float(np.clip(angle, *self._range))
        msg = self._robot.baxter.HeadPanCommand()
        msg.target = self._target
        msg.speed_ratio = float(np.clip(speed / self._max_speed, 0.0, 1.0))
        msg.enable_pan_request = msg.REQUEST_PAN_ENABLE
        self._pan_pub.publish(msg)

    def set_pan(self, angle: float, speed: float = 1.0) -> PolledActionHandle:
        return self.pan_through([angle], speed)

    def pan_through(self, angles: Sequence[float], speed: float = 1.0) -> PolledActionHandle:
        goals = check_head_pan(angles, speed)
        r = self._robot
        r.check_alive()
        token = object()
        self._queue = (token, goals[1:], speed)
        self._command(goals[0], speed)
        final = float(np.clip(goals[-1], *self._range))

        def poll() -> ActionResult | None:
            owner, rest, _ = self._queue
            if owner is not token:
                return ActionResult(ActionStatus.CANCELLED, "overridden", r.clock.now())
            if not rest and self._arrived(final, 0.01) and abs(self.pan - final) < 0.01:
                return ActionResult(ActionStatus.SUCCEEDED, "head turned", r.clock.now())
            return None

        def cancel() -> None:
            if self._queue[0] is token:
                self._queue = (None, [], speed)
                self._command(self.pan, speed)

        return PolledActionHandle(r.clock, poll, cancel)

    def nod(self) -> PolledActionHandle:
        r = self._robot
        r.check_alive()
        self._nodding_seen = False
        self._nod_pub.publish(r._std.Bool(True))
        start = r.clock.now()

        def poll() -> ActionResult | None:
            st = self._state
            if self._nodding_seen and st is not None and not st.isNodding:
                return ActionResult(ActionStatus.SUCCEEDED, "nodded", r.clock.now())
            if r.clock.now() - start > 5.0:
                return ActionResult(ActionStatus.FAILED, "the head did not nod", r.clock.now())
            return None

        return PolledActionHandle(r.clock, poll, lambda: None)

    def display(self, image: np.ndarray) -> None:
        try:
            img = fit_to_screen(image)
        except ValueError as exc:
            raise ConfigurationError(str(exc)) from None
        self._screen.publish(image_message(img, "bgr8"))

    @property
    def camera(self) -> RosCamera:
        return self._camera

    def unregister(self) -> None:
        self._sub.unregister()
        for p in (self._pan_pub, self._nod_pub, self._screen):
            p.unregister()
        self._camera.close()
