"""Fiducial markers in camera images, posed in the world (thesis §2.4.3, §3.2).

OpenCV's ArUco detector finds the markers; each one's pose in the camera comes from
its four corners and its known size (``solvePnP`` with the square-marker method,
IPPE), and goes into the world through the camera's pose *at the image's capture
time*, which the frame carries (thesis §3.1: a transform looked up later is stale
while the arm moves).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.robot import CameraFrame
from rapidbaxter.workpieces import ARUCO_DICTIONARY, MARKER_SIZE


@dataclass(frozen=True)
class MarkerObservation:
    """One marker seen in one image.

    Attributes:
        marker_id: the ArUco id.
        pose: the marker's centre in the world (z out of the marker's face), m.
        camera: the camera that saw it.
        stamp: the image's capture time, s.
        distance: m from the camera to the marker.
        corners: (4, 2) image corners, px.
    """

    marker_id: int
    pose: Pose
    camera: str
    stamp: float
    distance: float
    corners: np.ndarray


@dataclass(frozen=True)
class DetectorOptions:
    """Attributes:
    marker_size: black square side, m.
    dictionary: OpenCV predefined ArUco dictionary.
    subpixel: refine corners to sub-pixel accuracy (worth ~1 mm at 30 cm).
    min_side_px: ignore markers whose image is smaller (unreliable poses).
    """

    marker_size: float = MARKER_SIZE
    dictionary: int = ARUCO_DICTIONARY
    subpixel: bool = True
    min_side_px: float = 12.0

    def __post_init__(self) -> None:
        if not 0.001 < self.marker_size < 1.0:
            raise ConfigurationError(f"marker_size must be in (1 mm, 1 m), got {self.marker_size}")


class MarkerDetector:
    """Detects markers and estimates their world poses. Not thread-safe (OpenCV's
    detector object); one per camera thread."""

    def __init__(self, options: DetectorOptions | None = None) -> None:
        self.options = options or DetectorOptions()
        params = cv2.aruco.DetectorParameters()
        if self.options.subpixel:
            params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(
            cv2.aruco.getPredefinedDictionary(self.options.dictionary), params
        )
        h = self.options.marker_size / 2
        # Corner order of OpenCV's markers: top-left, top-right, bottom-right, bottom-left,
        # with the marker's y up in its image: as IPPE_SQUARE wants them.
        self._object = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], dtype=np.float64)

    def detect(self, frame: CameraFrame) -> list[MarkerObservation]:
        """Every marker in ``frame`` with its world pose."""
        img = frame.image
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        K = frame.intrinsics.matrix()
        dist = np.array(frame.intrinsics.distortion, dtype=np.float64)
        out = []
        for c, mid in zip(corners, ids.ravel(), strict=True):
            c = c.reshape(4, 2).astype(np.float64)
            side = float(np.mean(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)))
            if side < self.options.min_side_px:
                continue
            ok, rvec, tvec = cv2.solvePnP(self._object, c, K, dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
            if not ok:
                continue
            R, _ = cv2.Rodrigues(rvec)
            in_camera = Pose.from_rotation(tvec.reshape(3), R)
            out.append(
                MarkerObservation(
                    int(mid),
                    frame.camera_pose @ in_camera,
                    frame.camera,
                    frame.stamp,
                    float(np.linalg.norm(tvec)),
                    c,
                )
            )
        return out
