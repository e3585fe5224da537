"""A sim-server camera: its images and camera info on ROS, rendered only while someone
subscribes, stamped when captured."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from rapidbaxter.robot.ros.topics import camera_topics, image_message
from rapidbaxter.robot.types import CameraFrame

if TYPE_CHECKING:
    from rapidbaxter.robot.ros.server import SimServer


class CameraStream:
    """Publishes a camera's frames while the image topic has subscribers."""

    def __init__(self, server: SimServer, name: str) -> None:
        import sensor_msgs.msg

        rospy = server.rospy
        self._server = server
        self._camera = server.robot.cameras[name]
        self._sub: Any = None
        image, info = camera_topics(name)
        intr = self._camera.intrinsics
        msg = sensor_msgs.msg.CameraInfo()
        msg.header.frame_id = name
        msg.width, msg.height = intr.width, intr.height
        msg.distortion_model = "plumb_bob"
        msg.D = list(intr.distortion)
        msg.K = [intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0]
        msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        msg.P = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        self._info = rospy.Publisher(info, sensor_msgs.msg.CameraInfo, queue_size=1, latch=True)
        self._info.publish(msg)
        listener = subscribe_listener(self._connect, self._disconnect)
        self._image = rospy.Publisher(
            image, sensor_msgs.msg.Image, queue_size=2, subscriber_listener=listener
        )

    def _connect(self) -> None:
        if self._sub is None:
            self._sub = self._camera.subscribe(self._publish)

    def _disconnect(self) -> None:
        if self._sub is not None and self._image.get_num_connections() == 0:
            self._sub.cancel()
            self._sub = None

    def _publish(self, frame: CameraFrame) -> None:
        msg = image_message(frame.image, "rgb8")
        # Stamped when it was captured (the realism profile's latency ago), as a camera
        # driver stamps it: the backend poses the camera from the joint states there.
        late = self._server.robot.clock.now() - frame.stamp
        msg.header.stamp = self._server.stamp() - self._server.rospy.Duration.from_sec(late)
        if late <= 0.0:
            # Captured now: the joints as they are, with its stamp (hardware-synchronised
            # stamps), so the backend need not interpolate.
            self._server.publish_joints(msg.header.stamp)
        msg.header.frame_id = frame.camera
        self._image.publish(msg)

    def close(self) -> None:
        if self._sub is not None:
            self._sub.cancel()
            self._sub = None


def subscribe_listener(on_connect: Callable[[], None], on_disconnect: Callable[[], None]) -> Any:
    import rospy

    class Listener(rospy.SubscribeListener):
        def peer_subscribe(self, topic: str, num: Any, one: Any) -> None:
            on_connect()

        def peer_unsubscribe(self, topic: str, num: int) -> None:
            on_disconnect()

    return Listener()
