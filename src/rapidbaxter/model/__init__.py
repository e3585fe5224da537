"""Baxter's description: URDF/SRDF facts, named poses, pinocchio and MuJoCo models."""

from rapidbaxter.model.calibration import KinematicCalibration, as_calibration
from rapidbaxter.model.description import (
    CAMERA_NAMES,
    SIDES,
    ArmGroup,
    BaxterDescription,
    GripperInfo,
    JointInfo,
    Side,
    load_description,
)
from rapidbaxter.model.kinematics import Kinematics, camera_in_hand, pinocchio_model
from rapidbaxter.model.poses import named_pose, pose_names

__all__ = [
    "CAMERA_NAMES",
    "SIDES",
    "ArmGroup",
    "BaxterDescription",
    "GripperInfo",
    "JointInfo",
    "KinematicCalibration",
    "Kinematics",
    "Side",
    "as_calibration",
    "camera_in_hand",
    "load_description",
    "named_pose",
    "pinocchio_model",
    "pose_names",
]
