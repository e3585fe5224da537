"""Whether a point could be seen in a camera frame (a hand camera's fingers hide part
of its image, thesis figure 31)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rapidbaxter.motion.search_views import FINGER_HALF_WIDTH, FINGER_ROWS
from rapidbaxter.robot import CameraFrame


def in_view(frame: CameraFrame, margin: float = 15.0) -> Callable[[np.ndarray], bool]:
    """Whether a point could be seen in ``frame``: in front of the camera, inside the
    image by ``margin`` px, and not behind the gripper's fingers."""
    world_to_cam = frame.camera_pose.inverse()
    k = frame.intrinsics

    def visible(point: np.ndarray) -> bool:
        p = world_to_cam.transform_point(point)
        if p[2] < 0.05:
            return False
        u, v = k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy
        if not (margin <= u < k.width - margin and margin <= v < k.height - margin):
            return False
        behind_fingers = v < FINGER_ROWS * k.height and abs(u / k.width - 0.5) < FINGER_HALF_WIDTH
        return not behind_fingers

    return visible
