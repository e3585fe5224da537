"""Where a box truly stands, from one still image of it: its walls found by their
colour, the outline back-projected onto the plane of the edge that outlines it, and
the told box moved to fit.

A box is a measurement (``harsh``: placed by hand to ±1 cm after the cell was
measured); the hand that lets a piece go in it opens where the box is told to be, and
its fingers graze a wall that stands 2 cm off (measured: 14 contacts in six
calibrated ``harsh`` episodes at 101df71, every one a finger on a box wall).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import cv2
import numpy as np

from rapidbaxter.robot import Camera, CameraFrame, Clock
from rapidbaxter.scenario.fixed import FixedObject
from rapidbaxter.workpieces import COLOURS

HUE_TOLERANCE = 7
"""OpenCV hue units (0–180) a wall's pixel may differ from its colour's: the nearest
two colours (red and orange) are 13 apart."""

MIN_SATURATION = 90
MIN_VALUE = 35
"""A wall's pixel is saturated: the table, the grey fingers and the white marker
borders are not (8-bit units; the walls' shaded outer faces stay above 35)."""

OUTLINE_GATES = (0.05, 0.015, 0.01)
"""m an outline point may lie from the told box's outline (moved by the fit so far)
and still count, on each pass of the fit: beyond, it belongs to something else of the
colour (a piece beside the box) or to what hides the box (the fingers, the held piece).
The first pass reaches as far as :data:`BOX_LOOK_MAX`; the next only refine."""

MIN_SIDE_POINTS = 30
"""Outline points a side needs to tell where it is (a few centimetres of wall, seen
from the 14 cm above the box's middle a place looks from)."""

BORDER_PX = 3
"""Outline points this near the image's edge are where the image cuts the box, not
its wall."""


BOX_LOOK_FRAMES = 3
"""Still images a look at a box takes; the offset is their median, axis by axis (one
image's fit can be a few millimetres off where glare or the held piece cuts an edge)."""

BOX_LOOK_TIME = 1.0
"""s of robot time at most a look at a box waits for its images (10 Hz, 150 ms late
under ``harsh``, one in twenty lost)."""

BOX_LOOK_MAX = 0.05
"""m: an offset further than this is no box of the cell moved by hand but a fit gone
wrong; the box is then taken as told. Under ``harsh`` the boxes stand up to 4.2 cm
from where they are told (seeds 4–11: ±1 cm by hand and the uncalibrated arm that
measured the cell)."""


def look_at_box(
    camera: Camera,
    clock: Clock,
    walls: Sequence[FixedObject],
    colour: str,
    stop: Callable[[], bool] = lambda: False,
) -> np.ndarray | None:
    """How far (x, y, m) the box with ``walls`` truly stands from where it is told, as
    :data:`BOX_LOOK_FRAMES` images of ``camera`` taken from now on show it (the median
    of their fits; None: fewer than two fitted in :data:`BOX_LOOK_TIME` s, or the fit is
    beyond :data:`BOX_LOOK_MAX`). The hand should be still: each image is fitted from
    the camera pose reported at its capture."""
    since = clock.now()
    frames: list[CameraFrame] = []
    sub = camera.subscribe(lambda f: frames.append(f) if f.stamp >= since else None)
    try:
        clock.wait_until(lambda: stop() or len(frames) >= BOX_LOOK_FRAMES, BOX_LOOK_TIME)
    finally:
        sub.cancel()
    fits = [
        f for f in (box_offset(frame, walls, colour) for frame in list(frames)) if f is not None
    ]
    if len(fits) < 2:
        return None
    offset = np.median(np.array(fits), axis=0)
    return offset if float(np.linalg.norm(offset)) <= BOX_LOOK_MAX else None


def box_offset(frame: CameraFrame, walls: Sequence[FixedObject], colour: str) -> np.ndarray | None:
    """How far (x, y, m, base frame) the box with ``walls`` (its floor ``…_wall0`` and
    four walls, as told) truly stands from where it is told, as ``frame`` shows it
    (None: too little of it in the image to tell).

    Each of the box's four sides tells the offset across it where the image shows
    enough of it: the outer edge of its wall's rim where the camera looks down inside
    it, else (the wall's outer face in view) the bottom edge of that face, at the
    floor's underside. An axis that neither of its sides shows is taken as told (0).
    """
    floor = next((w for w in walls if w.name.endswith("_wall0")), None)
    if floor is None:
        raise ValueError(f"no floor (…_wall0) among the box's walls {[w.name for w in walls]}")
    rotation = floor.pose.rotation
    centre = floor.pose.position
    half = np.array(floor.size[:2]) / 2  # the floor spans the box's outside
    bottom = float(centre[2] - floor.size[2] / 2)
    rim = max(float(w.pose.position[2] + w.size[2] / 2) for w in walls)
    pixels = _outline(frame, colour)
    if len(pixels) == 0:
        return None
    cam = frame.camera_pose
    cam_local = rotation.T @ (cam.position - centre)
    rays = _rays(frame, pixels)
    rays = rays[rays[:, 2] < -1e-3]  # those that come down to the box
    if len(rays) == 0:
        return None

    def on_plane(z: float) -> np.ndarray:
        t = (z - cam.position[2]) / rays[:, 2]
        points = cam.position + t[:, None] * rays
        return (points - centre) @ rotation  # in the box's frame

    at_rim, at_bottom = on_plane(rim)[:, :2], on_plane(bottom)[:, :2]
    offset = np.zeros(2)
    for gate in OUTLINE_GATES:
        found = np.zeros(2)
        seen = [False, False]
        for axis in (0, 1):
            steps = []
            for sign in (1.0, -1.0):
                # The wall's outer face shows where the camera is outside it.
                outside = sign * (cam_local[axis] - offset[axis]) > half[axis]
                points = (at_bottom if outside else at_rim) - offset
                other = 1 - axis
                on_side = (
                    (sign * points[:, axis] > 0)
                    & (
                        np.abs(points[:, axis]) - half[axis]
                        > np.abs(points[:, other]) - half[other]
                    )
                    & (np.abs(points[:, other]) < half[other])
                )
                step = sign * (sign * points[on_side, axis] - half[axis])
                step = step[np.abs(step) < gate]
                if len(step) >= MIN_SIDE_POINTS:
                    steps.append(float(np.median(step)))
            if steps:
                found[axis] = float(np.mean(steps))
                seen[axis] = True
        if not any(seen):
            return None
        offset = offset + found
    return rotation[:2, :2] @ offset


def _outline(frame: CameraFrame, colour: str) -> np.ndarray:
    """The pixels (u, v) of the outer outlines of what has ``colour`` in the image, but
    where the image's edge cuts them."""
    # A 5-pixel median first: the sensor's noise (8 grey levels under ``harsh``) made
    # single pixels of the table pass and single pixels of the walls fail.
    hsv = cv2.cvtColor(cv2.medianBlur(frame.image, 5), cv2.COLOR_RGB2HSV)
    rgb = np.array([[[round(255 * c) for c in COLOURS[colour]]]], dtype=np.uint8)
    hue = int(cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)[0, 0, 0])
    diff = np.abs(hsv[:, :, 0].astype(int) - hue)
    diff = np.minimum(diff, 180 - diff)
    mask = (
        (diff <= HUE_TOLERANCE) & (hsv[:, :, 1] >= MIN_SATURATION) & (hsv[:, :, 2] >= MIN_VALUE)
    ).astype(np.uint8)
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.empty((0, 2))
    pixels = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(float)
    h, w = mask.shape
    inside = (
        (pixels[:, 0] >= BORDER_PX)
        & (pixels[:, 0] < w - BORDER_PX)
        & (pixels[:, 1] >= BORDER_PX)
        & (pixels[:, 1] < h - BORDER_PX)
    )
    return pixels[inside]


def _rays(frame: CameraFrame, pixels: np.ndarray) -> np.ndarray:
    """The directions (base frame) of the rays through ``pixels``."""
    k = frame.intrinsics
    d = np.column_stack(
        [(pixels[:, 0] - k.cx) / k.fx, (pixels[:, 1] - k.cy) / k.fy, np.ones(len(pixels))]
    )
    return d @ frame.camera_pose.rotation.T
