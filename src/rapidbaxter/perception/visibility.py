"""Whether a point could be seen in a camera frame (a hand camera's fingers hide part
of its image, thesis figure 31)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rapidbaxter.motion.search_views import FINGER_HALF_WIDTH, FINGER_ROWS, MARKER_REACH
from rapidbaxter.robot import CameraFrame


def in_view(frame: CameraFrame, margin: float | None = None) -> Callable[[np.ndarray], bool]:
    """Whether a marker centred on a point could be seen in ``frame``: in front of the
    camera, inside the image by ``margin`` px, and clear of the gripper's fingers by as
    much. By default the margin is the marker's half-diagonal at the point's depth: the
    whole marker in the image, as a search counts a point seen (measured at a fixed
    15 px: a piece accepted at 76.3 s in the dual demo's seed 1, then counted missing
    in ten images that cut its marker, was dropped, and the demo ended "All done!"
    with it on the table)."""
    world_to_cam = frame.camera_pose.inverse()
    k = frame.intrinsics

    def visible(point: np.ndarray) -> bool:
        p = world_to_cam.transform_point(point)
        if p[2] < 0.05:
            return False
        u, v = k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy
        mu = k.fx * MARKER_REACH / p[2] if margin is None else margin
        mv = k.fy * MARKER_REACH / p[2] if margin is None else margin
        if not (mu <= u < k.width - mu and mv <= v < k.height - mv):
            return False
        behind_fingers = (
            v < FINGER_ROWS * k.height + mv
            and abs(u - k.width / 2) < FINGER_HALF_WIDTH * k.width + mu
        )
        return not behind_fingers

    return visible
