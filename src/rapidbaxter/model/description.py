"""The Baxter description, read from the URDF and SRDF shipped by ``example-robot-data``.

Nothing here retypes a number the URDF holds: joint names, limits, link frames,
camera links, the gripper and the head all come from the files. What the files do
not say (which joints make an arm group, which link is the end effector) is named
here once, as Rethink's SDK names it.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Literal

import numpy as np

from rapidbaxter.errors import ConfigurationError, DescriptionError, UnknownName
from rapidbaxter.geometry import FloatArray, Pose, rpy_to_matrix
from rapidbaxter.model.calibration import KinematicCalibration

Side = Literal["left", "right"]
SIDES: tuple[str, str] = ("left", "right")

# Rethink's SDK names: <side>_s0 ... <side>_w2 (baxter_interface.Limb.joint_names()).
_ARM_JOINT_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
CAMERA_NAMES = ("head_camera", "left_hand_camera", "right_hand_camera")
# The hand camera links are optical frames (z forward, x right, y down). The head
# camera link has z forward but x left and y up — its images render upside down unless
# turned half a turn about z (seen in the rendered head image). Pose of the optical
# frame in each camera link, as an (axis, angle) rotation.
CAMERA_OPTICAL_CORRECTION: dict[str, tuple[tuple[float, float, float], float]] = {
    "head_camera": ((0.0, 0.0, 1.0), 3.141592653589793),
    "left_hand_camera": ((0.0, 0.0, 1.0), 0.0),
    "right_hand_camera": ((0.0, 0.0, 1.0), 0.0),
}


@dataclass(frozen=True)
class JointInfo:
    """One URDF joint.

    Attributes:
        name: URDF joint name.
        type: ``revolute``, ``prismatic`` or ``fixed``.
        parent, child: link names.
        origin: pose of the child frame in the parent frame at q = 0.
        axis: unit axis in the child frame.
        lower, upper: position limits (rad or m).
        velocity: velocity limit (rad/s or m/s).
        effort: effort limit (N·m or N).
        mimic: name of the joint this one mimics, with its multiplier.
    """

    name: str
    type: str
    parent: str
    child: str
    origin: Pose
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float
    effort: float
    mimic: tuple[str, float] | None = None


@dataclass(frozen=True)
class GripperInfo:
    """Baxter's electric parallel gripper on one arm.

    Attributes:
        finger_joints: the two prismatic finger joints (driver first, mimic second).
        finger_links: the links of the two fingers.
        tip_links: the finger-tip pad links.
        base_link: the gripper's base link.
        opening_range: (closed, open) driver joint position in metres.
    """

    finger_joints: tuple[str, str]
    finger_links: tuple[str, str]
    tip_links: tuple[str, str]
    base_link: str
    opening_range: tuple[float, float]


@dataclass(frozen=True)
class ArmGroup:
    """One arm: 7 joints from the shoulder to the wrist, an end effector and a camera.

    Attributes:
        side: ``left`` or ``right``.
        joints: the 7 joint names, shoulder first.
        ee_link: the end-effector frame, between the gripper fingers (URDF ``<side>_gripper``).
        camera: name of the hand camera (its link is ``<camera>_link``).
        gripper: the electric gripper.
    """

    side: str
    joints: tuple[str, ...]
    ee_link: str
    camera: str
    gripper: GripperInfo


@dataclass(frozen=True, eq=False)  # compared and hashed by identity: one per loaded file
class BaxterDescription:
    """Everything the framework needs to know about Baxter, from URDF and SRDF.

    Attributes:
        urdf_path, srdf_path: the files read.
        package_dir: the ``baxter_description`` directory (meshes under ``meshes/``).
        joints: every URDF joint by name, in file order.
        links: every URDF link name, in file order.
        arms: the two arm groups.
        head_pan: the head pan joint.
        screen_link: the link of the head display (1024 × 600 screen).
        disabled_collisions: the SRDF's ``disable_collisions`` link pairs (sorted pairs)
            with the reason MoveIt's setup assistant gave (``Adjacent``, ``Default``,
            ``Never``, ``User``). Not all of them may go unchecked: see
            :func:`rapidbaxter.model.kinematics.exempt_collisions`.
        group_states: SRDF named states (joint name → value).
        calibration: this robot's kinematic calibration, folded into its kinematics
            (:func:`rapidbaxter.model.kinematics.pinocchio_model`) and optical frames;
            None for the URDF as shipped. See :meth:`calibrated`.
    """

    urdf_path: Path
    srdf_path: Path
    package_dir: Path
    joints: dict[str, JointInfo]
    links: tuple[str, ...]
    arms: dict[str, ArmGroup]
    head_pan: str
    screen_link: str
    disabled_collisions: Mapping[tuple[str, str], str]
    group_states: dict[str, dict[str, float]]
    calibration: KinematicCalibration | None = None

    def calibrated(self, calibration: KinematicCalibration | None) -> BaxterDescription:
        """This description with ``calibration`` folded in (the same object for the
        same calibration, so the caches keyed on a description are built once)."""
        if calibration == self.calibration:
            return self
        if self.calibration is not None:
            raise ConfigurationError(
                "this description is calibrated already; calibrate the URDF's own "
                "(load_description().calibrated(...))"
            )
        assert calibration is not None
        for joint, _ in calibration.joint_offsets:
            if self.joint(joint).type not in ("revolute", "continuous"):
                raise ConfigurationError(f"calibration offsets joint {joint}, which does not turn")
        for camera, _ in calibration.camera_mounts:
            self.camera_link(camera)
        return _calibrated(self, calibration)

    def arm(self, side: str) -> ArmGroup:
        if side not in self.arms:
            raise UnknownName("arm", side, list(self.arms))
        return self.arms[side]

    def joint(self, name: str) -> JointInfo:
        if name not in self.joints:
            raise UnknownName("joint", name, list(self.joints))
        return self.joints[name]

    def limits(self, joints: tuple[str, ...] | list[str]) -> tuple[FloatArray, FloatArray]:
        """Lower and upper position limits of ``joints``, in order."""
        infos = [self.joint(j) for j in joints]
        return np.array([i.lower for i in infos]), np.array([i.upper for i in infos])

    def velocity_limits(self, joints: tuple[str, ...] | list[str]) -> FloatArray:
        return np.array([self.joint(j).velocity for j in joints])

    def camera_link(self, camera: str) -> str:
        if camera not in CAMERA_NAMES:
            raise UnknownName("camera", camera, CAMERA_NAMES)
        return f"{camera}_link"

    def optical_frame(self, camera: str) -> Pose:
        """Pose of ``camera``'s optical frame (z forward, x right, y down) in its link."""
        self.camera_link(camera)
        axis, angle = CAMERA_OPTICAL_CORRECTION[camera]
        s = np.sin(angle / 2)
        optical = Pose(np.zeros(3), np.array([np.cos(angle / 2), *(s * np.array(axis))]))
        mount = self.calibration.mount(camera) if self.calibration is not None else None
        return optical if mount is None else mount @ optical

    def is_collision_disabled(self, link_a: str, link_b: str) -> bool:
        return _pair(link_a, link_b) in self.disabled_collisions


@functools.cache
def _calibrated(base: BaxterDescription, calibration: KinematicCalibration) -> BaxterDescription:
    return dataclasses.replace(base, calibration=calibration)


def _pair(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def default_package_dir() -> Path:
    """The ``baxter_description`` directory installed by the ``example-robot-data`` wheel."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise DescriptionError(
            "the 'example-robot-data' package is not installed; "
            "install the project's dependencies (./dev test sets them up)"
        ) from exc
    path = Path(
        str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/baxter_description"))
    )
    if not (path / "urdf" / "baxter.urdf").is_file():
        raise DescriptionError(f"example-robot-data is installed but has no Baxter URDF at {path}")
    return path


def _floats(text: str | None, default: str) -> list[float]:
    return [float(v) for v in (text or default).split()]


def _parse_joint(el: ET.Element) -> JointInfo:
    name = el.attrib["name"]
    origin = el.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, "0 0 0")
    rpy = _floats(origin.get("rpy") if origin is not None else None, "0 0 0")
    axis_el = el.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else None, "1 0 0")
    limit = el.find("limit")
    lower = float(limit.get("lower", 0.0)) if limit is not None else 0.0
    upper = float(limit.get("upper", 0.0)) if limit is not None else 0.0
    velocity = float(limit.get("velocity", 0.0)) if limit is not None else 0.0
    effort = float(limit.get("effort", 0.0)) if limit is not None else 0.0
    mimic_el = el.find("mimic")
    mimic = (
        (mimic_el.attrib["joint"], float(mimic_el.get("multiplier", 1.0)))
        if mimic_el is not None
        else None
    )
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None:
        raise DescriptionError(f"URDF joint '{name}' lacks a parent or child link")
    return JointInfo(
        name=name,
        type=el.attrib["type"],
        parent=parent.attrib["link"],
        child=child.attrib["link"],
        origin=Pose.from_rotation(xyz, rpy_to_matrix(*rpy)),
        axis=(axis[0], axis[1], axis[2]),
        lower=lower,
        upper=upper,
        velocity=velocity,
        effort=effort,
        mimic=mimic,
    )


def _strip_prefix(name: str) -> str:
    # The shipped SRDF prefixes joint names with the robot name ("baxter/left_s0").
    return name.split("/", 1)[1] if "/" in name else name


@functools.cache
def load_description(package_dir: Path | None = None) -> BaxterDescription:
    """Read the Baxter URDF and SRDF (cached: the files do not change during a run)."""
    pkg = Path(package_dir) if package_dir is not None else default_package_dir()
    urdf_path = pkg / "urdf" / "baxter.urdf"
    srdf_path = pkg / "srdf" / "baxter_manipulation.srdf"
    for path in (urdf_path, srdf_path):
        if not path.is_file():
            raise DescriptionError(f"Baxter description file missing: {path}")
    urdf = ET.parse(urdf_path).getroot()
    links = tuple(el.attrib["name"] for el in urdf.findall("link"))
    joints = {j.name: j for j in (_parse_joint(el) for el in urdf.findall("joint"))}

    arms: dict[str, ArmGroup] = {}
    for side in SIDES:
        names = tuple(f"{side}_{s}" for s in _ARM_JOINT_SUFFIXES)
        c = side[0]
        fingers = (f"{c}_gripper_l_finger_joint", f"{c}_gripper_r_finger_joint")
        for j in (*names, *fingers, f"{side}_endpoint"):
            if j not in joints:
                raise DescriptionError(f"Baxter URDF {urdf_path} has no joint '{j}'")
        driver = joints[fingers[0]]
        arms[side] = ArmGroup(
            side=side,
            joints=names,
            ee_link=joints[f"{side}_endpoint"].child,
            camera=f"{side}_hand_camera",
            gripper=GripperInfo(
                finger_joints=fingers,
                finger_links=(joints[fingers[0]].child, joints[fingers[1]].child),
                tip_links=(f"{c}_gripper_l_finger_tip", f"{c}_gripper_r_finger_tip"),
                base_link=driver.parent,
                opening_range=(driver.lower, driver.upper),
            ),
        )
    for cam in CAMERA_NAMES:
        if f"{cam}_link" not in links:
            raise DescriptionError(f"Baxter URDF {urdf_path} has no camera link '{cam}_link'")
    if "head_pan" not in joints or "display" not in links:
        raise DescriptionError(f"Baxter URDF {urdf_path} lacks the head pan joint or display")

    srdf = ET.parse(srdf_path).getroot()
    disabled = MappingProxyType(
        {
            _pair(el.attrib["link1"], el.attrib["link2"]): el.attrib.get("reason", "")
            for el in srdf.findall("disable_collisions")
        }
    )
    states = {
        el.attrib["name"]: {
            _strip_prefix(j.attrib["name"]): float(j.attrib["value"]) for j in el.findall("joint")
        }
        for el in srdf.findall("group_state")
    }
    return BaxterDescription(
        urdf_path=urdf_path,
        srdf_path=srdf_path,
        package_dir=pkg,
        joints=joints,
        links=links,
        arms=arms,
        head_pan="head_pan",
        screen_link="display",
        disabled_collisions=disabled,
        group_states=states,
    )
