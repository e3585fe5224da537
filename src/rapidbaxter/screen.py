"""Baxter's head screen: its size and fitting an image to it (shared by the simulator
and the ROS backend, below all layers like :mod:`rapidbaxter.camera_model`)."""

from __future__ import annotations

import cv2
import numpy as np

SCREEN_SIZE = (1024, 600)
"""The head screen, pixels (width, height)."""


def fit_to_screen(image: np.ndarray) -> np.ndarray:
    """``image`` (H × W grey, RGB or RGBA) as 600 × 1024 × 3 RGB uint8, resized if
    needed; raises ``ValueError`` naming the shape for anything else."""
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"screen image must be H×W×3 RGB, got shape {img.shape}")
    img = img[:, :, :3].astype(np.uint8)
    if img.shape[:2] != (SCREEN_SIZE[1], SCREEN_SIZE[0]):
        img = cv2.resize(img, SCREEN_SIZE, interpolation=cv2.INTER_AREA)
    return img
