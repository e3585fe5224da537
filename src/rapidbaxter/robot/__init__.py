"""The robot interface (the analogue of Rethink's SDK) and its simulated backend."""

from rapidbaxter.robot.protocol import (
    ActionHandle,
    Arm,
    Camera,
    Clock,
    Gripper,
    Head,
    Robot,
    Subscription,
)
from rapidbaxter.robot.sim_backend import SimRobot
from rapidbaxter.robot.types import (
    ActionResult,
    ActionStatus,
    CameraFrame,
    CameraIntrinsics,
    FixedObject,
    JointTrajectory,
    TrajectoryPoint,
)

__all__ = [
    "ActionHandle",
    "ActionResult",
    "ActionStatus",
    "Arm",
    "Camera",
    "CameraFrame",
    "CameraIntrinsics",
    "Clock",
    "FixedObject",
    "Gripper",
    "Head",
    "JointTrajectory",
    "Robot",
    "SimRobot",
    "Subscription",
    "TrajectoryPoint",
]
