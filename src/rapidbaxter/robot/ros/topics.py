"""The names and encodings of Baxter's ROS interface (Rethink's SDK), shared by the
ROS backend and the sim-server."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.model import BaxterDescription

JOINT_STATES = "/robot/joint_states"
ASSEMBLY_STATE = "/robot/state"
ENABLE = "/robot/set_super_enable"
HEAD_PAN = "/robot/head/command_head_pan"
HEAD_NOD = "/robot/head/command_head_nod"
HEAD_STATE = "/robot/head/head_state"
XDISPLAY = "/robot/xdisplay"
GROUND_TRUTH = "/rapidbaxter/sim/ground_truth"


def trajectory_action(side: str) -> str:
    return f"/robot/limb/{side}/follow_joint_trajectory"


def gripper_topics(side: str) -> tuple[str, str]:
    """(command, state) topics of ``side``'s gripper."""
    base = f"/robot/end_effector/{side}_gripper"
    return f"{base}/command", f"{base}/state"


def camera_topics(name: str) -> tuple[str, str]:
    """(image, camera_info) topics of camera ``name`` (e.g. ``left_hand_camera``)."""
    return f"/cameras/{name}/image", f"/cameras/{name}/camera_info"


def gripper_id(side: str) -> int:
    """The end-effector id of Rethink's electric gripper on ``side`` (hardware id 65664
    on both arms of the robots we know; commands carry the id the state reports)."""
    return 65664


def head_max_speed(desc: BaxterDescription) -> float:
    """Head pan speed at ``speed_ratio`` 1, rad/s (the URDF's velocity limit)."""
    return float(desc.joint(desc.head_pan).velocity)


_CHANNELS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}


def image_rgb(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/Image`` as H × W × 3 RGB uint8."""
    channels = _CHANNELS.get(msg.encoding)
    if channels is None:
        raise ConfigurationError(
            f"image encoding {msg.encoding!r} is not supported; use one of {list(_CHANNELS)}"
        )
    buf = np.frombuffer(msg.data, dtype=np.uint8)
    if msg.step < msg.width * channels or buf.size < msg.step * msg.height:
        raise ConfigurationError(
            f"image of {msg.width}×{msg.height} {msg.encoding} has only {buf.size} bytes"
        )
    img = buf[: msg.step * msg.height].reshape(msg.height, msg.step)[:, : msg.width * channels]
    img = img.reshape(msg.height, msg.width, channels)
    if msg.encoding == "mono8":
        return np.repeat(img, 3, axis=2)
    if msg.encoding.startswith("bgr"):
        return np.ascontiguousarray(img[:, :, 2::-1])
    return np.ascontiguousarray(img[:, :, :3])


def image_message(image: np.ndarray, encoding: str = "bgr8") -> Any:
    """An H × W × 3 RGB uint8 image as a ``sensor_msgs/Image`` in ``encoding``
    (``rgb8`` or ``bgr8``)."""
    import sensor_msgs.msg

    img: np.ndarray = np.asarray(image, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ConfigurationError(f"an image must be H×W×3 RGB, got shape {img.shape}")
    if encoding == "bgr8":
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    elif encoding != "rgb8":
        raise ConfigurationError(f"encoding must be rgb8 or bgr8, got {encoding!r}")
    msg = sensor_msgs.msg.Image()
    msg.height, msg.width = img.shape[:2]
    msg.encoding = encoding
    msg.step = img.shape[1] * 3
    msg.data = np.ascontiguousarray(img).tobytes()
    return msg
