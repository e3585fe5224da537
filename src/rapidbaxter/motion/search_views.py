"""Where a blind search looks: the rectangle cut into camera footprints at a viewing
height, split between the arms, each part in a back-and-forth order; the hand poses
that put a camera over a view; and what a camera at rest there sees, clear of the
gripper's fingers."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import BaxterDescription
from rapidbaxter.model.kinematics import camera_in_hand
from rapidbaxter.workpieces import MARKER_SIZE

FINGER_ROWS = 0.40
"""Share of the hand camera image, from its top, that the gripper fingers hide (thesis
§4.4, figure 31; on the simulated hand camera the fingers fill the top ~35 % of the
middle of the image)."""
FINGER_HALF_WIDTH = 0.30  # half the width of the hidden band, as a share of the image
MARKER_REACH = MARKER_SIZE / np.sqrt(2.0)
"""m from a marker's centre to its farthest corner, whatever its yaw: a point of the
table counts as seen by a view only when a marker centred there would be wholly in the
image, clear of the fingers — the detector finds no marker cut by the image's edge
(measured: the parallel dual demo's seed 0, a piece whose centre was 23 px inside the
image's edge counted as seen; no view found it, the sweeps reported 100 %, and the demo
ended with it on the table)."""


@dataclass(frozen=True)
class SearchArea:
    """A rectangle on the table.

    Attributes:
        corner: pose of one corner; the rectangle spans its x and y axes and its z axis
            points up, away from the table.
        width: extent along the corner's x axis, m.
        height: extent along the corner's y axis, m.
    """

    corner: Pose
    width: float
    height: float

    def __post_init__(self) -> None:
        if not (0 < self.width <= 3 and 0 < self.height <= 3):
            raise ConfigurationError(
                f"search area must be 0 < width, height ≤ 3 m, got {self.width} × {self.height}"
            )

    def point(self, u: float, v: float) -> FloatArray:
        """The point at (u, v) m from the corner along its x and y axes."""
        R = self.corner.rotation
        return self.corner.position + u * R[:, 0] + v * R[:, 1]

    def contains(self, point: FloatArray) -> bool:
        """Whether ``point`` (base frame) lies over the rectangle, at any height."""
        local = self.corner.inverse().transform_point(np.asarray(point, dtype=float))
        return bool(0.0 <= local[0] <= self.width and 0.0 <= local[1] <= self.height)


class SearchGeometry:
    """The views of a search with the hand cameras of ``desc``'s arms (their
    ``intrinsics`` by side) at ``height`` m above the table, neighbouring views sharing
    ``overlap`` of a footprint."""

    def __init__(
        self,
        desc: BaxterDescription,
        intrinsics: Mapping[str, CameraIntrinsics],
        height: float,
        overlap: float,
    ) -> None:
        self.height, self.overlap = height, overlap
        self._ee_to_camera = {side: camera_in_hand(desc, side) for side in intrinsics}
        self._intrinsics = dict(intrinsics)

    def footprint(self, side: str) -> tuple[float, float]:
        """Width and height (m) of the table patch one view of ``side``'s camera sees
        clear of the fingers (the image below ``FINGER_ROWS``), where a whole marker
        fits (:data:`MARKER_REACH` in from each side)."""
        k = self._intrinsics[side]
        h = self.height
        return (k.width / k.fx * h - 2 * MARKER_REACH,
                k.height / k.fy * h * (1.0 - FINGER_ROWS) - 2 * MARKER_REACH)  # fmt: skip

    def views(
        self, area: SearchArea, sides: Sequence[str], unseen: np.ndarray | None = None
    ) -> dict[str, list[FloatArray]]:
        """Camera positions per arm: the rectangle split across the arms (each arm the
        part on its side), each part covered by a back-and-forth grid of footprints.
        With ``unseen`` (a mask of :meth:`cells`), each part shrinks to the smallest
        rectangle holding its cells not seen yet (none: no views for that arm)."""
        parts: dict[str, tuple[float, float, float, float] | None] = dict(self._split(area, sides))
        if unseen is not None:
            parts = self._shrunk(area, parts, unseen)
        out: dict[str, list[FloatArray]] = {}
        up = area.corner.rotation[:, 2]
        for side, part in parts.items():
            if part is None:
                out[side] = []
                continue
            u0, u1, v0, v1 = part
            fw, fh = self.footprint(side)
            step_u, step_v = fw * (1 - self.overlap), fh * (1 - self.overlap)
            nu, nv = _count(u1 - u0, fw, step_u), _count(v1 - v0, fh, step_v)
            us = np.linspace(u0 + min(fw, u1 - u0) / 2, u1 - min(fw, u1 - u0) / 2, nu)
            vs = np.linspace(v0 + min(fh, v1 - v0) / 2, v1 - min(fh, v1 - v0) / 2, nv)
            pts = []
            for i, v in enumerate(vs):
                for u in us if i % 2 == 0 else us[::-1]:
                    pts.append(area.point(u, v) + up * self.height)
            out[side] = pts
        return out

    def _shrunk(
        self,
        area: SearchArea,
        parts: dict[str, tuple[float, float, float, float] | None],
        unseen: np.ndarray,
    ) -> dict[str, tuple[float, float, float, float] | None]:
        """Each part shrunk to the rectangle of the centres of its ``unseen`` cells (a
        cell is seen when its centre is), padded by a quarter of a cell for the arm's
        own error at a view, or None when it has none. (Padded by half a cell, the band
        of the parallel dual demo's last look, 18 cm, is 2 mm wider than a footprint, and
        takes a second row of views 2 mm from the first.)"""
        size = 0.01
        pad = size / 4
        uv = self.cell_uv(area, size)
        u, v = uv[:, 0], uv[:, 1]
        out: dict[str, tuple[float, float, float, float] | None] = {}
        for side, part in parts.items():
            if part is None:
                out[side] = None
                continue
            u0, u1, v0, v1 = part
            mine = unseen & (u >= u0) & (u <= u1) & (v >= v0) & (v <= v1)
            out[side] = (
                (max(u0, float(u[mine].min()) - pad), min(u1, float(u[mine].max()) + pad),
                 max(v0, float(v[mine].min()) - pad), min(v1, float(v[mine].max()) + pad))
                if mine.any() else None
            )  # fmt: skip
        return out

    def _split(
        self, area: SearchArea, sides: Sequence[str]
    ) -> dict[str, tuple[float, float, float, float]]:
        if len(sides) == 1:
            return {sides[0]: (0.0, area.width, 0.0, area.height)}
        # Split along the axis closer to the robot's y axis (left–right), at the middle.
        R = area.corner.rotation
        along_v = abs(R[1, 1]) >= abs(R[1, 0])
        axis = R[:, 1] if along_v else R[:, 0]
        half = (area.height if along_v else area.width) / 2
        low_is_left = axis[1] < 0  # the low half has the larger base y
        lo_side, hi_side = ("left", "right") if low_is_left else ("right", "left")
        if along_v:
            return {
                lo_side: (0.0, area.width, 0.0, half),
                hi_side: (0.0, area.width, half, area.height),
            }
        return {
            lo_side: (0.0, half, 0.0, area.height),
            hi_side: (half, area.width, 0.0, area.height),
        }

    def ee_targets(self, side: str, camera_position: FloatArray, area: SearchArea) -> list[Pose]:
        """End-effector poses putting ``side``'s camera at ``camera_position`` looking
        straight down at the table, image x along the area's x (or turned a half turn,
        which sees the same patch)."""
        R = area.corner.rotation
        x, z = R[:, 0], -R[:, 2]
        y = np.cross(z, x)
        k = self._intrinsics[side]
        # The clear part of the image is its lower part (image y points down): shift the
        # camera so that part's centre looks at the point.
        shift = k.height / k.fy * self.height * FINGER_ROWS / 2
        out = []
        for flip in (1.0, -1.0):
            position = np.asarray(camera_position) - flip * y * shift
            cam = Pose.from_rotation(position, np.stack([flip * x, flip * y, z], axis=1))
            out.append(self.ee_of_camera(side, cam))
        return out

    def ee_of_camera(self, side: str, optical: Pose) -> Pose:
        """The end-effector pose that puts ``side``'s camera's optical frame at
        ``optical``."""
        return optical @ self._ee_to_camera[side].inverse()

    def cells(self, area: SearchArea, size: float = 0.01) -> FloatArray:
        """The centres of ``size`` m cells covering ``area``."""
        return np.array([area.point(u, v) for u, v in self.cell_uv(area, size)])

    @staticmethod
    def cell_uv(area: SearchArea, size: float = 0.01) -> FloatArray:
        """The :meth:`cells` in the area's own coordinates (m along its sides), (n, 2)."""
        us = np.arange(size / 2, area.width, size)
        vs = np.arange(size / 2, area.height, size)
        return np.array([(u, v) for v in vs for u in us])

    def seen(self, side: str, ee: Pose, cells: FloatArray) -> np.ndarray:
        """Which ``cells`` ``side``'s camera sees, its hand at ``ee``, clear of the
        fingers."""
        cam = ee @ self._ee_to_camera[side]
        p = (cells - cam.position) @ cam.rotation  # into the optical frame
        k = self._intrinsics[side]
        z = p[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = k.fx * p[:, 0] / z + k.cx
            v = k.fy * p[:, 1] / z + k.cy
            mu, mv = k.fx * MARKER_REACH / z, k.fy * MARKER_REACH / z  # px, at that depth
        inside = (z > 0.05) & (u >= mu) & (u < k.width - mu) & (v >= mv) & (v < k.height - mv)
        hidden = (v < FINGER_ROWS * k.height + mv) & (
            np.abs(u - k.width / 2) < FINGER_HALF_WIDTH * k.width + mu
        )
        return inside & ~hidden

    def shadowed(
        self, side: str, ee: Pose, cells: FloatArray, centres: FloatArray, radii: FloatArray
    ) -> np.ndarray:
        """Which ``cells`` (n, 3) the line of sight from ``side``'s camera, its hand at
        ``ee``, passes through a sphere of ``centres`` (m, 3) and ``radii`` (m,) on the
        way to: the cells something (the other arm) hides."""
        cam = (ee @ self._ee_to_camera[side]).position
        out = np.zeros(len(cells), dtype=bool)
        if not len(cells) or not len(centres):
            return out
        ray = cells - cam  # (n, 3), the camera to each cell
        length2 = np.einsum("na,na->n", ray, ray)
        to_centre = centres - cam  # (m, 3)
        # The nearest point of each sight line to each centre, along the line in [0, 1].
        s = np.clip((ray @ to_centre.T) / length2[:, None], 0.0, 1.0)  # (n, m)
        nearest = cam + s[:, :, None] * ray[:, None, :]
        gap2 = np.sum((nearest - centres[None, :, :]) ** 2, axis=2)
        return np.any(gap2 < (radii**2)[None, :], axis=1)


def _count(extent: float, footprint: float, step: float) -> int:
    """Views along one side: one if a footprint spans it, else enough at ``step``."""
    if extent <= footprint + 1e-9:
        return 1
    return int(np.ceil((extent - footprint) / step - 1e-9)) + 1
