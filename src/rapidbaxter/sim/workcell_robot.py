"""What the simulator adds to the robot's model: cameras at the URDF's camera links
(with the realism profile's mount error), the head screen and its nod hinge, and the
actuators — a position and a velocity servo per arm joint, head pan and nod, one motor
per gripper — with the finger pads' friction."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from rapidbaxter.model import CAMERA_NAMES, BaxterDescription
from rapidbaxter.scenario.realism import RealismProfile
from rapidbaxter.screen import SCREEN_SIZE  # Baxter's head display
from rapidbaxter.sim.workcell_table import quat_about, texture, textured_slab

# Physical screen inside the URDF's 0.218 × 0.16 m display box: a 10.1" 16:9.4 panel.
SCREEN_METRES = (0.218, 0.218 * SCREEN_SIZE[1] / SCREEN_SIZE[0])
# Baxter hand cameras stream 640 × 400 with fx ≈ fy ≈ 405 px (camera_info of a
# Baxter hand camera at that resolution): vertical field of view 2·atan(200/405).
HAND_CAMERA_FOVY = math.degrees(2 * math.atan(200 / 405))
HEAD_CAMERA_FOVY = HAND_CAMERA_FOVY
# The head nods about its screen's horizontal axis; the URDF models the nod joint as
# fixed, so the simulator adds a hinge there with this travel (rad, reasoned from
# videos of Baxter's nod: a short dip of the screen).
NOD_RANGE = (-0.35, 0.05)

# Position servo gains per joint group (N·m/rad and N·m·s/rad). Reasoned: stiff enough
# to track a 1 rad/s² trajectory within ~5 mrad, soft enough to stay stable at 2 ms.
ARM_GAINS = {"s": (400.0, 40.0), "e": (300.0, 30.0), "w": (120.0, 8.0)}
HEAD_GAINS = (20.0, 2.0)
# Gripper: one motor drives both fingers (the URDF's mimic); force limited to the URDF
# effort of the finger joint, so a closed grasp squeezes with that force.
GRIPPER_KP = 4000.0  # N/m
GRIPPER_KV = 20.0  # N·s/m
FINGER_PAD_FRICTION = (1.2, 0.02, 0.0001)  # sliding, torsional, rolling
# Stiff contacts for fingers and pieces: with MuJoCo's default (solref 0.02 s) a 20 N
# squeeze sinks the pads 4 mm into a 12 g brick. 0.004 s is the stiffest that the 2 ms
# step resolves (timeconst ≥ 2 · timestep).
STIFF_SOLREF = (0.004, 1.0)
STIFF_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)

HEAD_SHELL_GROUP = 4
"""The geom group of the head's visual shell, which the head camera does not render."""


def screen_body_name(desc: BaxterDescription) -> str:
    return desc.joints["display_joint"].parent


def add_cameras(
    spec: mujoco.MjSpec,
    desc: BaxterDescription,
    realism: RealismProfile,
    rng: np.random.Generator,
) -> tuple[list[str], str]:
    """Add the robot's cameras and the scene camera; return their names."""
    world = spec.worldbody
    # Cameras on the URDF camera links, at their optical frames (z forward, x right,
    # y down); a MuJoCo camera looks along -z with y up: a further half turn about x.
    # The realism profile's mount error moves the rendering camera but not the
    # reported pose.
    to_mujoco = quat_about((1, 0, 0), math.pi)
    cams = []
    for cam in CAMERA_NAMES:
        err_q = _rotation_noise(rng, realism.camera_mount_rotation_error)
        err_p = rng.normal(0.0, realism.camera_mount_position_error, 3).tolist()
        optical = desc.optical_frame(cam).quaternion.tolist()
        spec.body(desc.camera_link(cam)).add_camera(
            name=cam,
            pos=err_p,
            quat=_quat_mul(err_q, _quat_mul(optical, to_mujoco)),
            fovy=HEAD_CAMERA_FOVY if cam == "head_camera" else HAND_CAMERA_FOVY,
        )
        cams.append(cam)
    scene_cam = "scene"
    world.add_camera(
        name=scene_cam,
        pos=[1.95, -1.05, 0.55],
        xyaxes=[0.48, 0.88, 0.0, -0.26, 0.14, 0.95],
        fovy=50,
    )
    return cams, scene_cam


def add_head_screen(spec: mujoco.MjSpec, desc: BaxterDescription) -> None:
    """Add the head screen (texture ``head_screen``), hide the head's shell from the
    head camera and add the nod hinge."""
    # Head screen: a textured slab on the URDF display, tilted as its visual box is.
    blank = np.zeros((SCREEN_SIZE[1], SCREEN_SIZE[0], 3), np.uint8)
    texture(spec, "head_screen", blank)
    spec.materials[-1].emission = 0.6  # a lit screen
    textured_slab(spec, "head_screen_slab", *SCREEN_METRES)
    display = spec.body(desc.screen_link)
    for geom in display.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_BOX:
            tilt = list(geom.quat)
            break
    else:
        tilt = [1.0, 0.0, 0.0, 0.0]
    display.add_geom(
        name="head_screen",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="head_screen_slab",
        material="head_screen",
        quat=tilt,
        pos=[0, 0, 0.0008],
        contype=0,
        conaffinity=0,
        group=2,
        mass=0,
    )
    # The head camera sits inside the head's visual meshes; they go to a group that
    # the head camera does not render (HEAD_SHELL_GROUP).
    for body_name in ("head", screen_body_name(desc), desc.screen_link):
        for geom in spec.body(body_name).geoms:
            if geom.contype == 0 and geom.name != "head_screen":
                geom.group = HEAD_SHELL_GROUP
    # The nod hinge (see NOD_RANGE) on the body that carries the screen.
    screen_body = spec.body(screen_body_name(desc))
    screen_body.add_joint(
        name="head_nod",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[1, 0, 0],
        range=list(NOD_RANGE),
        armature=0.01,
        damping=0.5,
    )


@dataclass(frozen=True)
class ArmActuators:
    """The actuators added for the arms and grippers, by side."""

    position: dict[str, tuple[str, ...]]
    velocity: dict[str, tuple[str, ...]]
    torque: dict[str, tuple[str, ...]]
    gripper: dict[str, str]


def add_actuators(
    spec: mujoco.MjSpec, desc: BaxterDescription, realism: RealismProfile
) -> ArmActuators:
    """Add the actuators; return the arms' position and velocity servos, their torque
    motors and the grippers' motors by side."""
    # Actuators: position + velocity servo per arm joint (velocity feed-forward) and a
    # torque motor (the inverse-dynamics feed-forward, sim/feedforward.py), each
    # torque-limited to the URDF effort; head pan and nod; one motor per gripper.
    arm_act: dict[str, tuple[str, ...]] = {}
    arm_vel: dict[str, tuple[str, ...]] = {}
    arm_ff: dict[str, tuple[str, ...]] = {}
    grip: dict[str, str] = {}
    for side, arm in desc.arms.items():
        pos_names, vel_names, ff_names = [], [], []
        for j in arm.joints:
            kp, kv = ARM_GAINS[j.split("_")[1][0]]
            kp *= realism.tracking_stiffness_scale
            effort = desc.joints[j].effort
            _servo(spec, f"{j}_pos", j, kp, (kp, 0.0),
                   ctrlrange=[desc.joints[j].lower, desc.joints[j].upper], ctrllimited=True,
                   forcerange=[-effort, effort], forcelimited=True)  # fmt: skip
            _servo(spec, f"{j}_vel", j, kv, (0.0, kv),
                   forcerange=[-effort, effort], forcelimited=True)  # fmt: skip
            _servo(spec, f"{j}_ff", j, 1.0, (0.0, 0.0),
                   forcerange=[-effort, effort], forcelimited=True)  # fmt: skip
            pos_names.append(f"{j}_pos")
            vel_names.append(f"{j}_vel")
            ff_names.append(f"{j}_ff")
        arm_act[side] = tuple(pos_names)
        arm_vel[side] = tuple(vel_names)
        arm_ff[side] = tuple(ff_names)
        driver = arm.gripper.finger_joints[0]
        lo, hi = arm.gripper.opening_range
        effort = desc.joints[driver].effort
        # The target may lie past the closed stop so that a closed, empty gripper
        # still presses with its full force against nothing (like the real one).
        _servo(spec, f"{side}_gripper", driver, GRIPPER_KP, (GRIPPER_KP, GRIPPER_KV),
               ctrlrange=[lo - 0.01, hi], ctrllimited=True,
               forcerange=[-effort, effort], forcelimited=True)  # fmt: skip
        grip[side] = f"{side}_gripper"
        for link in (*arm.gripper.tip_links, *arm.gripper.finger_links):
            for geom in spec.body(link).geoms:
                if geom.contype:  # collision geoms only
                    geom.friction = list(FINGER_PAD_FRICTION)
                    geom.condim = 4  # torsional friction: the piece does not spin
                    geom.solref = list(STIFF_SOLREF)
                    geom.solimp = list(STIFF_SOLIMP)
    for name, gains in (("head_pan", HEAD_GAINS), ("head_nod", HEAD_GAINS)):
        kp, kv = gains
        _servo(spec, f"{name}_pos", name, kp, (kp, kv))
    return ArmActuators(arm_act, arm_vel, arm_ff, grip)


def _servo(
    spec: mujoco.MjSpec,
    name: str,
    joint: str,
    gain: float,
    damping: tuple[float, float],
    **limits: object,
) -> None:
    """A joint actuator with force ``gain · ctrl − p · q − d · q̇`` for ``damping`` =
    (p, d): a position servo (p = gain), a velocity servo (gain on the velocity
    command, d = gain) or both at once."""
    bias_q, bias_qd = (-v or 0.0 for v in damping)  # no negative zero in the model
    spec.add_actuator(
        name=name,
        target=joint,
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        gainprm=[gain] + [0] * 9,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        biasprm=[0, bias_q, bias_qd] + [0] * 7,
        **limits,
    )


def _rotation_noise(rng: np.random.Generator, std: float) -> list[float]:
    v = rng.normal(0.0, std, 3)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return [1.0, 0.0, 0.0, 0.0]
    axis = v / angle
    return quat_about((axis[0], axis[1], axis[2]), angle)


def _quat_mul(a: list[float], b: list[float]) -> list[float]:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.array(a), np.array(b))
    return out.tolist()
