"""Kinematic calibration of the arms and their hand cameras from views of the markers
on the table (a bundle adjustment).

Every marker pose perception reports goes through the camera pose the robot computes
from its *reported* joints and the URDF's camera mount. A few milliradians of encoder
offset and a hand-measured mount put the markers millimetres off (``bench perception``:
3.1 mm at the focus distance, 8 mm at search height, against 1.3 and 3.2 mm from the
true camera pose). A hand-eye calibration of the mount alone cannot fit: the encoder
offsets move the camera differently in every arm pose. So the joint offsets and the
mounts are estimated together, with the marker poses, as kinematic calibration of a
serial arm with a camera does (Hollerbach, Khalil & Gautier, "Model identification",
*Springer Handbook of Robotics* §6; the bundle adjustment of Triggs et al., 2000):

- the arms look at a few markers on the table — whatever pieces lie there, their
  poses unknown — from varied, tilted and turned views
  (:func:`~rapidbaxter.perception.calibration_run.plan_views`), and each
  marker's four corners are kept in pixels with the reported joints of the view;
- one least-squares problem (``scipy.optimize.least_squares``, robust loss) fits the
  14 joint offsets, the two mount corrections and every marker's pose to all the
  corners. Markers seen by both arms tie the two arms together (without them, a turn of
  one arm's first joint looks the same as the whole table turned about it), and a weak
  prior (a few times the expected error) keeps the directions the views cannot tell
  apart — the last wrist joint against the mount's turn about it — near zero.

The result is a :class:`~rapidbaxter.model.KinematicCalibration`, folded into the
robot's description (``SimRobot(calibration=…)``, ``RosRobot(calibration=…)``,
``rapidbaxter … --calibration FILE``).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import BaxterDescription, KinematicCalibration, pinocchio_model
from rapidbaxter.workpieces import DUPLO_SIZE, MARKER_SIZE

log = logging.getLogger(__name__)

_H = MARKER_SIZE / 2
CORNERS = np.array([[-_H, _H, 0], [_H, _H, 0], [_H, -_H, 0], [-_H, -_H, 0]])
"""A marker's corners in its own frame, in OpenCV's order (as the detector poses them)."""


@dataclass(frozen=True)
class CalibrationView:
    """One image's worth of evidence.

    Attributes:
        side: the arm whose hand camera took it.
        joints: that arm's reported joint angles while it took it, rad.
        intrinsics: the camera's.
        corners: marker id → its four corners in the image, px (OpenCV's order).
    """

    side: str
    joints: tuple[float, ...]
    intrinsics: CameraIntrinsics
    corners: Mapping[int, np.ndarray]


@dataclass(frozen=True)
class CalibrationOptions:
    """Attributes:
    markers: how many markers to look at (those both arms reach first).
    distances: camera-to-marker distances of the views, m.
    tilts: how far the views look away from straight down, rad.
    turns: the views' turns about the vertical, rad.
    frames: images kept per view.
    joint_prior: the std of the offsets the fit assumes before it looks, rad (a few
        times a drifting calibration's).
    mount_prior: the same for a mount correction, (m, rad).
    pixel_noise: the corners' expected error, px (it weighs the prior).
    outlier_px: a sighting whose corners miss the first fit by more is dropped, px.
    piece_height: how high the tagged pieces are, m: their markers lie on their tops,
        so the table the calibration surveys lies this far below the markers.
    """

    markers: int = 4
    distances: tuple[float, ...] = (0.22, 0.32)
    tilts: tuple[float, ...] = (0.0, 0.35)
    turns: tuple[float, ...] = (-0.6, 0.6)
    frames: int = 3
    joint_prior: float = 0.01
    mount_prior: tuple[float, float] = (0.01, 0.05)
    pixel_noise: float = 0.5
    outlier_px: float = 5.0
    piece_height: float = DUPLO_SIZE[2]

    def __post_init__(self) -> None:
        if self.markers < 1 or self.frames < 1:
            raise ConfigurationError("markers and frames must be ≥ 1")
        if not all(0.1 <= d <= 0.6 for d in self.distances):
            raise ConfigurationError(f"distances must be in [0.1, 0.6] m, got {self.distances}")
        if not all(0.0 <= t < 0.8 for t in self.tilts):
            raise ConfigurationError(f"tilts must be in [0, 0.8) rad, got {self.tilts}")


@dataclass
class CalibrationResult:
    """What a calibration measured.

    Attributes:
        calibration: the fit.
        views: the images it used.
        residual_px: RMS reprojection error of the corners before and after the fit.
        markers: the markers' fitted poses.
        dropped: sightings (a marker in a view) left out as outliers.
        skipped: views that could not be reached.
    """

    calibration: KinematicCalibration
    views: list[CalibrationView]
    residual_px: tuple[float, float]
    markers: dict[int, Pose] = field(default_factory=dict)
    dropped: int = 0
    skipped: int = 0


# ---------------------------------------------------------------------- the fit


class _Model:
    """The camera poses as a function of the offsets and mounts, from the URDF's own
    kinematics (the calibration is what is being found, so none is folded in)."""

    def __init__(self, desc: BaxterDescription, sides: Sequence[str]) -> None:
        if desc.calibration is not None:
            raise ConfigurationError(
                "calibrate from the URDF's own description, not a calibrated one"
            )
        self.desc = desc
        self.model = pinocchio_model(desc)
        self.data = self.model.createData()
        self.sides = tuple(sides)
        self._q = pin.neutral(self.model)
        self._index = {
            s: [self.model.joints[self.model.getJointId(j)].idx_q for j in desc.arm(s).joints]
            for s in self.sides
        }
        self._frame = {
            s: self.model.getFrameId(desc.camera_link(desc.arm(s).camera)) for s in self.sides
        }
        self._optical = {s: desc.optical_frame(desc.arm(s).camera).matrix() for s in self.sides}

    def camera(self, side: str, q: FloatArray, mount: FloatArray) -> FloatArray:
        """4 × 4 world pose of ``side``'s optical frame at true joints ``q``, with the
        mount correction ``mount`` (x, y, z, rotation vector)."""
        self._q[self._index[side]] = q
        pin.forwardKinematics(self.model, self.data, self._q)
        link = pin.updateFramePlacement(self.model, self.data, self._frame[side])
        M = np.eye(4)
        M[:3, :3] = Rotation.from_rotvec(mount[3:]).as_matrix()
        M[:3, 3] = mount[:3]
        return np.asarray(link.homogeneous) @ M @ self._optical[side]


def _marker_corners(x: FloatArray) -> FloatArray:
    """World corners (4 × 3) of a marker at pose ``x`` (position, rotation vector)."""
    return CORNERS @ Rotation.from_rotvec(x[3:]).as_matrix().T + x[:3]


def _project(T: FloatArray, points: FloatArray, k: CameraIntrinsics) -> FloatArray:
    inv = np.linalg.inv(T)
    p = points @ inv[:3, :3].T + inv[:3, 3]
    uv, _ = cv2.projectPoints(
        p, np.zeros(3), np.zeros(3), k.matrix(), np.asarray(k.distortion, dtype=np.float64)
    )
    return np.asarray(uv, dtype=np.float64).reshape(-1, 2)


def initial_markers(
    desc: BaxterDescription, views: Sequence[CalibrationView]
) -> dict[int, FloatArray]:
    """Each marker's pose (position, rotation vector) from the uncalibrated views: the
    median over its single-image poses (``solvePnP``, as the detector poses them)."""
    model = _Model(desc, sorted({v.side for v in views}))
    poses: dict[int, list[FloatArray]] = {}
    for v in views:
        T = model.camera(v.side, np.asarray(v.joints), np.zeros(6))
        for mid, c in v.corners.items():
            ok, rvec, tvec = cv2.solvePnP(
                CORNERS, c, v.intrinsics.matrix(), np.asarray(v.intrinsics.distortion),
                flags=cv2.SOLVEPNP_IPPE_SQUARE,
            )  # fmt: skip
            if not ok:
                continue
            R = T[:3, :3] @ cv2.Rodrigues(rvec)[0]
            t = T[:3, :3] @ tvec.ravel() + T[:3, 3]
            poses.setdefault(mid, []).append(
                np.concatenate([t, Rotation.from_matrix(R).as_rotvec()])
            )
    out = {}
    for mid, ps in poses.items():
        arr = np.array(ps)
        rot = Rotation.from_rotvec(arr[:, 3:]).mean().as_rotvec()
        out[mid] = np.concatenate([np.median(arr[:, :3], axis=0), rot])
    return out


class _Problem:
    """The least-squares problem over ``views``: the parameters are each arm's 7 joint
    offsets, each arm's camera mount (6) and each marker's pose (6)."""

    def __init__(
        self,
        model: _Model,
        views: Sequence[CalibrationView],
        options: CalibrationOptions,
    ) -> None:
        self.model, self.views, self.options = model, list(views), options
        self.sides = model.sides
        self.ids = sorted({mid for v in self.views for mid in v.corners})
        self._at = {s: i for i, s in enumerate(self.sides)}
        self._mk = {mid: i for i, mid in enumerate(self.ids)}
        n_s = len(self.sides)
        self.n_robot = 13 * n_s
        self.n_corners = sum(len(v.corners) for v in self.views) * 8
        self._prior = np.concatenate(
            [
                np.full(7 * n_s, options.joint_prior),
                np.tile([options.mount_prior[0]] * 3 + [options.mount_prior[1]] * 3, n_s),
            ]
        )

    def x0(self, robot: FloatArray | None, markers: Mapping[int, FloatArray]) -> FloatArray:
        start = np.zeros(self.n_robot) if robot is None else robot
        return np.concatenate([start, *(markers[m] for m in self.ids)])

    def unpack(self, x: FloatArray) -> tuple[FloatArray, FloatArray, dict[int, FloatArray]]:
        n_s = len(self.sides)
        marks = x[self.n_robot :].reshape(-1, 6)
        return (
            x[: 7 * n_s].reshape(n_s, 7),
            x[7 * n_s : self.n_robot].reshape(n_s, 6),
            {mid: marks[i] for i, mid in enumerate(self.ids)},
        )

    def errors(self, x: FloatArray) -> list[list[FloatArray]]:
        """Per view, per marker (in ``corners`` order): the corners' residuals, px."""
        offsets, mounts, marks = self.unpack(x)
        out = []
        for v in self.views:
            s = self._at[v.side]
            T = self.model.camera(v.side, np.asarray(v.joints) - offsets[s], mounts[s])
            out.append(
                [
                    _project(T, _marker_corners(marks[mid]), v.intrinsics) - c
                    for mid, c in v.corners.items()
                ]
            )
        return out

    def residuals(self, x: FloatArray) -> FloatArray:
        corners = np.concatenate([e.ravel() for view in self.errors(x) for e in view])
        return np.concatenate([corners / self.options.pixel_noise, x[: self.n_robot] / self._prior])

    def rms(self, x: FloatArray) -> float:
        r = np.concatenate([e.ravel() for view in self.errors(x) for e in view])
        return float(np.sqrt(np.mean(r**2)))

    def fit(self, x0: FloatArray) -> FloatArray:
        fit = least_squares(
            self.residuals, x0, loss="soft_l1", f_scale=3.0, x_scale="jac", max_nfev=200
        )
        return np.asarray(fit.x)


def solve(
    desc: BaxterDescription,
    views: Sequence[CalibrationView],
    options: CalibrationOptions | None = None,
) -> CalibrationResult:
    """Fit the joint offsets of every arm in ``views``, their cameras' mount
    corrections and the markers' poses to the corners seen (see the module's text).
    A marker whose corners in a view miss the first fit by more than
    ``options.outlier_px`` (a misread id, a piece that moved) is dropped from that view
    and the fit made again."""
    options = options or CalibrationOptions()
    views = [v for v in views if v.corners]
    if len(views) < 6:
        raise ConfigurationError(
            f"a calibration wants at least 6 views with markers in them, got {len(views)}: "
            "put a few tagged pieces where both arms' cameras can see them"
        )
    model = _Model(desc, sorted({v.side for v in views}))
    first = _Problem(model, views, options)
    x0 = first.x0(None, initial_markers(desc, views))
    before = first.rms(x0)
    x = first.fit(x0)
    kept, dropped = [], 0
    for v, errs in zip(first.views, first.errors(x), strict=True):
        good = {
            mid: c
            for (mid, c), e in zip(v.corners.items(), errs, strict=True)
            if np.max(np.linalg.norm(e, axis=1)) <= options.outlier_px
        }
        dropped += len(v.corners) - len(good)
        if good:
            kept.append(CalibrationView(v.side, v.joints, v.intrinsics, good))
    problem = first
    if dropped:
        problem = _Problem(model, kept, options)
        _, _, marks = first.unpack(x)
        x = problem.fit(problem.x0(x[: first.n_robot], marks))
    after = problem.rms(x)
    offsets, mounts, marks = problem.unpack(x)
    at = {s: i for i, s in enumerate(model.sides)}
    joint_offsets = {
        j: float(offsets[at[s]][i]) for s in model.sides for i, j in enumerate(desc.arm(s).joints)
    }
    camera_mounts = {
        desc.arm(s).camera: Pose.from_rotation(
            mounts[at[s]][:3], Rotation.from_rotvec(mounts[at[s]][3:]).as_matrix()
        )
        for s in model.sides
    }
    # The table as the calibrated arms see it: its pieces' markers, fitted, less the
    # pieces' height (the median: a piece on another one, or tipped, does not move it).
    table_top = float(np.median([m[2] for m in marks.values()])) - options.piece_height
    log.info(
        "calibration: %d views, %d markers, %d sightings dropped, RMS %.2f → %.2f px; "
        "the table top at %.1f mm", len(problem.views), len(problem.ids), dropped, before,
        after, 1000 * table_top,
    )  # fmt: skip
    return CalibrationResult(
        KinematicCalibration.of(
            joint_offsets,
            camera_mounts,
            residual_px=after,
            views=len(problem.views),
            table_top=table_top,
        ),
        problem.views,
        (before, after),
        {
            mid: Pose.from_rotation(m[:3], Rotation.from_rotvec(m[3:]).as_matrix())
            for mid, m in marks.items()
        },
        dropped=dropped,
    )
