"""A hand or head camera through ROS: images with their stamps and the camera's pose
at capture time (TF from the joint history)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import RobotUnreachable
from rapidbaxter.robot.ros.node import Subscription
from rapidbaxter.robot.ros.topics import camera_topics, image_rgb
from rapidbaxter.robot.types import CameraFrame

if TYPE_CHECKING:
    from rapidbaxter.robot.ros.backend import RosRobot


class RosCamera:
    """A camera's image topic; subscribed while the camera has subscribers."""

    def __init__(self, robot: RosRobot, name: str) -> None:
        self._robot = robot
        self._name = name
        self._image_topic, info = camera_topics(name)
        self._intrinsics: CameraIntrinsics | None = None
        self._callbacks: list[Callable[[CameraFrame], None]] = []
        self._latest: CameraFrame | None = None
        self._sub: Any = None
        self._lock = threading.Lock()
        self._sequence = 0
        self._optical = robot._desc.optical_frame(name)
        self._link = robot._desc.camera_link(name)
        self._info_sub = robot.rospy.Subscriber(
            info, robot._sensor.CameraInfo, self._on_info, queue_size=1
        )

    @property
    def name(self) -> str:
        return self._name

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            self._robot.wait_wall(
                lambda: self._intrinsics is not None, self._robot.connect_timeout, alive=False
            )
        if self._intrinsics is None:
            raise RobotUnreachable(
                f"no camera_info for {self._name} within {self._robot.connect_timeout} s"
            )
        return self._intrinsics

    def latest(self) -> CameraFrame | None:
        return self._latest

    def subscribe(self, callback: Callable[[CameraFrame], None]) -> Subscription:
        with self._lock:
            self._callbacks.append(callback)
            if self._sub is None:
                self._sub = self._robot.rospy.Subscriber(
                    self._image_topic,
                    self._robot._sensor.Image,
                    self._on_image,
                    queue_size=1,
                    buff_size=2**24,
                )

        def cancel() -> None:
            with self._lock:
                if callback in self._callbacks:
                    self._callbacks.remove(callback)
                if not self._callbacks and self._sub is not None:
                    self._sub.unregister()
                    self._sub = None

        return Subscription(cancel)

    def _on_info(self, msg: Any) -> None:
        k = msg.K
        self._intrinsics = CameraIntrinsics(
            width=int(msg.width),
            height=int(msg.height),
            fx=float(k[0]),
            fy=float(k[4]),
            cx=float(k[2]),
            cy=float(k[5]),
            distortion=tuple(float(v) for v in msg.D) or (0.0,) * 5,
        )
        self._robot.notify()

    def _on_image(self, msg: Any) -> None:
        stamp = msg.header.stamp.to_sec()
        self._robot._note_stamp(f"{self._name} image", stamp)
        intr = self._intrinsics
        if intr is None:
            return  # no intrinsics yet: the frame cannot be used
        image = image_rgb(msg)
        pose = self._robot._pose_at(self._link, stamp) @ self._optical
        self._sequence += 1
        frame = CameraFrame(self._name, image, stamp, pose, intr, self._sequence)
        self._latest = frame
        with self._lock:
            callbacks = list(self._callbacks)
        for cb in callbacks:
            cb(frame)
        self._robot.notify()

    def close(self) -> None:
        with self._lock:
            self._callbacks.clear()
            if self._sub is not None:
                self._sub.unregister()
                self._sub = None
        self._info_sub.unregister()
