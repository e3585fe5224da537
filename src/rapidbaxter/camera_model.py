"""The pinhole camera model, shared by the simulator that renders images and every
layer that reads them (below all layers, like :mod:`rapidbaxter.geometry`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rapidbaxter.geometry import FloatArray


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics (OpenCV convention), pixels; no distortion in simulation."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def matrix(self) -> FloatArray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])
