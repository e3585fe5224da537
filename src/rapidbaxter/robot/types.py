"""Value types of the robot interface: trajectories, action results, camera frames.

These are the only data that cross the interface; no simulator type appears here, so
a real-robot backend can produce the same values.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.scenario.fixed import FixedObject as FixedObject  # the scenario's


@dataclass(frozen=True)
class TrajectoryPoint:
    """One waypoint.

    Attributes:
        positions: joint positions, rad, in the trajectory's joint order.
        velocities: joint velocities, rad/s (optional).
        accelerations: joint accelerations, rad/s² (optional; needs velocities).
        time_from_start: when the arm should be here, s (optional: all points or none).
    """

    positions: tuple[float, ...]
    velocities: tuple[float, ...] | None = None
    accelerations: tuple[float, ...] | None = None
    time_from_start: float | None = None


@dataclass(frozen=True)
class JointTrajectory:
    """A joint trajectory for one arm.

    The controller interpolates between points with quintic polynomials when every
    point carries velocities and accelerations, with cubic Hermite splines when they
    carry velocities, and linearly otherwise (thesis §5.4: linear interpolation makes
    Baxter's joints judder and can make them refuse to move — give velocities).

    When no point has ``time_from_start``, each segment is timed by its slowest joint
    at the URDF velocity limit. When the first point is later than 0 s the arm moves
    there from where it is; a first point at 0 s must be where the arm is.

    Attributes:
        joint_names: the arm's joint names, in the order of the point values.
        points: the waypoints.
    """

    joint_names: tuple[str, ...]
    points: tuple[TrajectoryPoint, ...]

    @classmethod
    def from_arrays(
        cls,
        joint_names: tuple[str, ...] | list[str],
        positions: FloatArray,
        times: FloatArray | None = None,
        velocities: FloatArray | None = None,
        accelerations: FloatArray | None = None,
    ) -> JointTrajectory:
        """Build from (N, J) arrays (and (N,) times)."""
        q = np.asarray(positions, dtype=float)
        pts = []
        for i in range(q.shape[0]):
            pts.append(
                TrajectoryPoint(
                    positions=tuple(q[i]),
                    velocities=None if velocities is None else tuple(np.asarray(velocities)[i]),
                    accelerations=None
                    if accelerations is None
                    else tuple(np.asarray(accelerations)[i]),
                    time_from_start=None if times is None else float(np.asarray(times)[i]),
                )
            )
        return cls(tuple(joint_names), tuple(pts))

    @property
    def duration(self) -> float | None:
        return self.points[-1].time_from_start if self.points else None


class ActionStatus(enum.Enum):
    """How a long action ended."""

    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    FAILED = "failed"  # the controller reports failure (check the actual state)
    ABORTED = "aborted"  # the motion was stopped: tracking error, blocked, limits
    CANCELLED = "cancelled"


@dataclass(frozen=True)
class ActionResult:
    """Result of a long action.

    Attributes:
        status: how it ended.
        message: what happened, for people.
        time: sim (or ROS) time it ended, s.
        max_tracking_error: largest joint error during the motion, rad (arm motions).
    """

    status: ActionStatus
    message: str = ""
    time: float = 0.0
    max_tracking_error: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status is ActionStatus.SUCCEEDED


@dataclass(frozen=True)
class CameraFrame:
    """An image from a camera.

    Attributes:
        camera: camera name.
        image: H × W × 3 RGB, uint8.
        stamp: capture time on the robot clock, s.
        camera_pose: world pose of the optical frame (z forward, x right, y down)
            at the capture time.
        intrinsics: the camera's intrinsics.
        sequence: frame counter of this camera.
    """

    camera: str
    image: np.ndarray = field(repr=False)
    stamp: float
    camera_pose: Pose
    intrinsics: CameraIntrinsics
    sequence: int

    def __post_init__(self) -> None:
        # One frame goes to every subscriber (perception, a video, the live view): one
        # that drew on it in place would change what the others see. Copy to draw.
        self.image.setflags(write=False)
