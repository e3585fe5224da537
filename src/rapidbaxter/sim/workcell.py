"""Build the MuJoCo workcell: Baxter (from the URDF) plus a scenario's table and pieces.

Everything is composed onto one MjSpec: the robot spec from :mod:`rapidbaxter.model`,
then the floor, table, pieces (free bodies held only by friction), boxes, colour
strip, cameras, the head screen and the actuators. Names of what was added are
returned in a :class:`WorkcellLayout` so the simulator never searches by string.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from rapidbaxter.model import CAMERA_NAMES, BaxterDescription
from rapidbaxter.model.mujoco_robot import robot_spec
from rapidbaxter.scenario import BOX_WALL, Scenario
from rapidbaxter.scenario.fixed import (
    FLOOR_Z,
    TABLE_TOP,
    box_body_name,
    box_walls,
    table_origin,
    table_parts,
)
from rapidbaxter.scenario.realism import RealismProfile
from rapidbaxter.screen import SCREEN_SIZE  # Baxter's head display
from rapidbaxter.workpieces import (
    COLOURS,
    DUPLO_MASS,
    DUPLO_SIZE,
    MARKER_LABEL_SIZE,
    marker_label_image,
)

TIMESTEP = 0.002  # s; stiff enough for the finger pads, 2 × real time on this machine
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
PIECE_FRICTION = (0.6, 0.01, 0.0001)
TABLE_FRICTION = (0.5, 0.005, 0.0001)


HEAD_SHELL_GROUP = 4


def screen_body_name(desc: BaxterDescription) -> str:
    return desc.joints["display_joint"].parent


@dataclass(frozen=True)
class WorkcellLayout:
    """Names of what the builder added (bodies, actuators, cameras, textures)."""

    pieces: tuple[str, ...]
    piece_markers: dict[str, int]
    piece_colors: dict[str, str]
    boxes: tuple[str, ...]
    arm_actuators: dict[str, tuple[str, ...]]
    arm_velocity_actuators: dict[str, tuple[str, ...]]
    gripper_actuators: dict[str, str]
    head_actuator: str
    nod_actuator: str
    cameras: tuple[str, ...]
    scene_camera: str
    screen_texture: str
    static_env_bodies: tuple[str, ...] = field(default=())


@dataclass(frozen=True)
class WorkcellError:
    """How the true workcell differs from the scenario the robot is told: a scenario
    is a measurement. A lab measures its cell with the robot (the gripper jogged onto
    the table and onto each box's rim, its endpoint pose read off), so what it tells
    the robot carries the robot's own kinematic error there, plus the realism
    profile's ``table_height_error`` and ``box_position_error`` for the touching.
    Pieces, strip and boxes lie on the true table.

    Attributes:
        table_dz: true table height minus the told one, m.
        box_offsets: per box body, its true (x, y) minus the told one, m.
    """

    table_dz: float = 0.0
    box_offsets: dict[str, tuple[float, float]] = field(default_factory=dict)

    @classmethod
    def draw(
        cls,
        scenario: Scenario,
        realism: RealismProfile,
        rng: np.random.Generator,
        reported_minus_true: Callable[[np.ndarray], np.ndarray],
    ) -> WorkcellError:
        """``reported_minus_true(point)``: how far from ``point`` the robot's reported
        kinematics put its gripper when the gripper truly is at ``point``."""
        touch = reported_minus_true(np.array(scenario.table_to_base(0.0, 0.0)))
        dz = -float(touch[2] + rng.normal(0.0, realism.table_height_error))
        offsets = {}
        for i, b in enumerate(scenario.boxes):
            rim = np.array(scenario.table_to_base(b.x, b.y, b.size[2] + BOX_WALL))
            err = reported_minus_true(rim)[:2] + rng.normal(0.0, realism.box_position_error, 2)
            offsets[box_body_name(i, b.color)] = (-float(err[0]), -float(err[1]))
        return cls(dz, offsets)

    def offset_of(self, body: str) -> tuple[float, float, float]:
        """How far ``body`` of the static workcell truly is from where it is told, m."""
        dx, dy = self.box_offsets.get(body, (0.0, 0.0))
        return (dx, dy, self.table_dz)

    def summary(self) -> dict[str, object]:
        """For JSON (the sim-server's ground truth), in m."""
        return {"table_dz": self.table_dz, "box_offsets": {k: list(v) for k, v in self.box_offsets.items()}}  # fmt: skip

    @classmethod
    def from_summary(cls, data: dict[str, object]) -> WorkcellError:
        offsets = data.get("box_offsets", {})
        assert isinstance(offsets, dict)
        dz = data.get("table_dz", 0.0)
        assert isinstance(dz, float | int)
        return cls(float(dz), {k: (float(v[0]), float(v[1])) for k, v in offsets.items()})


def apply_workcell_error(spec: mujoco.MjSpec, layout: WorkcellLayout, error: WorkcellError) -> None:
    """Move the table (with what is drawn on it), the pieces, boxes and obstacles of a
    built workcell to where they truly are."""
    for name in (*layout.static_env_bodies, *layout.pieces):
        body = spec.body(name)
        body.pos = (np.asarray(body.pos) + np.asarray(error.offset_of(name))).tolist()


def _textured_slab(spec: mujoco.MjSpec, name: str, width: float, height: float) -> None:
    """A 0.2 mm slab mesh whose top face carries a whole 2-D texture (u along x)."""
    w, h, t = width / 2, height / 2, 0.0002
    verts = [-w, -h, t, w, -h, t, w, h, t, -w, h, t, -w, -h, 0, w, -h, 0, w, h, 0, -w, h, 0]
    # Texture row 0 is the image's top row; u runs along +x, v = 0 at +y.
    uv = [0, 1, 1, 1, 1, 0, 0, 0] * 2
    faces = [0, 1, 2, 0, 2, 3, 4, 6, 5, 4, 7, 6]
    for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
        faces += [a, b + 4, b, a, a + 4, b + 4]
    spec.add_mesh(name=name, uservert=verts, usertexcoord=uv, userface=faces)


def _texture(spec: mujoco.MjSpec, name: str, image: np.ndarray) -> None:
    tex = spec.add_texture(
        name=name,
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        width=image.shape[1],
        height=image.shape[0],
        nchannel=3,
    )
    tex.data = np.ascontiguousarray(image, dtype=np.uint8).tobytes()
    mat = spec.add_material(name=name)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name


def _quat_about(axis: tuple[float, float, float], angle: float) -> list[float]:
    s = math.sin(angle / 2)
    return [math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s]


def _rotation_noise(rng: np.random.Generator, std: float) -> list[float]:
    v = rng.normal(0.0, std, 3)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return [1.0, 0.0, 0.0, 0.0]
    axis = v / angle
    return _quat_about((axis[0], axis[1], axis[2]), angle)


def _quat_mul(a: list[float], b: list[float]) -> list[float]:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.array(a), np.array(b))
    return out.tolist()


def build_workcell(
    desc: BaxterDescription,
    scenario: Scenario,
    realism: RealismProfile,
    rng: np.random.Generator,
) -> tuple[mujoco.MjSpec, WorkcellLayout]:
    spec = robot_spec(desc)
    spec.modelname = f"baxter_{scenario.name}"
    opt = spec.option
    opt.timestep = TIMESTEP
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Grasps that do not creep: elliptic cones with impratio well above 1.
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = 10.0
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 800
    spec.visual.quality.shadowsize = 0  # software rendering: shadows cost too much
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    world = spec.worldbody
    t = scenario.table

    # Floor at the pedestal's foot (lowest point of its collision mesh, compiled below).
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3, 3, 0.1],
        pos=[0, 0, FLOOR_Z],
        rgba=[0.55, 0.55, 0.52, 1],
    )
    world.add_light(
        name="ceiling",
        pos=[0.8, 0, 2.0],
        dir=[-0.2, 0, -1],
        castshadow=False,
        diffuse=[0.6, 0.6, 0.6],
    )

    # Table: a top slab and four legs at its far corners and sides, clear of the pedestal.
    table = world.add_body(name="table", pos=list(table_origin(t)))
    for name, half, pos in table_parts(t):
        top = name == TABLE_TOP
        table.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(half),
            pos=list(pos),
            rgba=[0.82, 0.78, 0.70, 1] if top else [0.4, 0.35, 0.3, 1],
            **({"friction": TABLE_FRICTION} if top else {}),
        )
    # The working area, drawn as a faint outline on the table.
    cx = t.center_x - (t.near_edge + t.size[0] / 2)
    for i, (dx, dy, hx, hy) in enumerate(
        (
            (0, t.work_area[1] / 2, t.work_area[0] / 2, 0.002),
            (0, -t.work_area[1] / 2, t.work_area[0] / 2, 0.002),
            (t.work_area[0] / 2, 0, 0.002, t.work_area[1] / 2),
            (-t.work_area[0] / 2, 0, 0.002, t.work_area[1] / 2),
        )
    ):
        table.add_geom(
            name=f"work_area_edge{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[hx, hy, 0.0002],
            pos=[cx + dx, dy, 0.0002],
            rgba=[0.3, 0.3, 0.3, 1],
            contype=0,
            conaffinity=0,
            group=2,
        )

    # Pieces: free bodies; the marker label is a textured slab on the top face.
    px, py, pz = DUPLO_SIZE
    pieces, markers, colors = [], {}, {}
    for i, p in enumerate(scenario.pieces):
        assert p.marker is not None  # the scenario loader assigned every id
        name = f"piece{i}_{p.color}_{p.marker}"
        x, y, z = scenario.table_to_base(p.x, p.y, pz / 2 + 0.0005)
        body = world.add_body(name=name, pos=[x, y, z], quat=_quat_about((0, 0, 1), p.yaw))
        body.add_freejoint(name=f"{name}_free")
        rgb = COLOURS[p.color]
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[px / 2, py / 2, pz / 2],
            mass=DUPLO_MASS,
            rgba=[*rgb, 1],
            friction=PIECE_FRICTION,
            condim=4,
        )
        tex = f"marker{p.marker}"
        _texture(spec, tex, marker_label_image(p.marker))
        _textured_slab(spec, f"{tex}_slab", MARKER_LABEL_SIZE, MARKER_LABEL_SIZE)
        body.add_geom(
            name=f"{name}_label",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{tex}_slab",
            material=tex,
            pos=[0, 0, pz / 2],
            contype=0,
            conaffinity=0,
            group=2,
            mass=0,
        )
        pieces.append(name)
        markers[name] = p.marker
        colors[name] = p.color

    boxes = []
    for i, b in enumerate(scenario.boxes):
        name = box_body_name(i, b.color)
        x, y, z = scenario.table_to_base(b.x, b.y)
        body = world.add_body(name=name, pos=[x, y, z], quat=_quat_about((0, 0, 1), b.yaw))
        rgba = [*COLOURS[b.color], 1]
        for k, (half, pos) in enumerate(box_walls(b)):
            body.add_geom(
                name=f"{name}_wall{k}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(half),
                pos=list(pos),
                rgba=rgba,
                friction=TABLE_FRICTION,
            )
        boxes.append(name)

    if scenario.obstacles:
        obstacles = world.add_body(name="obstacles", pos=[0, 0, 0])
        for i, o in enumerate(scenario.obstacles):
            x, y, z = scenario.table_to_base(o.x, o.y, o.size[2] / 2)
            obstacles.add_geom(
                name=f"obstacle{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[v / 2 for v in o.size],
                pos=[x, y, z],
                quat=_quat_about((0, 0, 1), o.yaw),
                rgba=[0.45, 0.47, 0.5, 1],
                friction=TABLE_FRICTION,
            )

    for i, dc in enumerate(scenario.decoys):
        tex = f"decoy{dc.marker}"
        _texture(spec, tex, marker_label_image(dc.marker))
        _textured_slab(spec, f"{tex}_slab", MARKER_LABEL_SIZE, MARKER_LABEL_SIZE)
        x, y, _ = scenario.table_to_base(dc.x, dc.y)
        table.add_geom(
            name=f"decoy{i}_{dc.marker}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{tex}_slab",
            material=tex,
            pos=[x - table.pos[0], y, 0.0],
            quat=_quat_about((0, 0, 1), dc.yaw),
            contype=0,
            conaffinity=0,
            group=2,
        )

    if scenario.strip is not None:
        st = scenario.strip
        slot = (st.x_to - st.x_from) / len(st.colors)
        for i, c in enumerate(st.colors):
            x, y, z = scenario.table_to_base(st.x_from + (i + 0.5) * slot, st.y, 0.0003)
            table.add_geom(
                name=f"strip_{c}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[slot / 2 - 0.002, st.width / 2, 0.0003],
                pos=[x - table.pos[0], y, 0.0003],
                rgba=[*COLOURS[c], 1],
                contype=0,
                conaffinity=0,
                group=2,
            )

    # Cameras on the URDF camera links, at their optical frames (z forward, x right,
    # y down); a MuJoCo camera looks along -z with y up: a further half turn about x.
    # The realism profile's mount error moves the rendering camera but not the
    # reported pose.
    to_mujoco = _quat_about((1, 0, 0), math.pi)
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

    # Head screen: a textured slab on the URDF display, tilted as its visual box is.
    blank = np.zeros((SCREEN_SIZE[1], SCREEN_SIZE[0], 3), np.uint8)
    _texture(spec, "head_screen", blank)
    spec.materials[-1].emission = 0.6  # a lit screen
    _textured_slab(spec, "head_screen_slab", *SCREEN_METRES)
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

    # Actuators: position + velocity servo per arm joint (velocity feed-forward),
    # torque-limited to the URDF effort; head pan and nod; one motor per gripper.
    arm_act: dict[str, tuple[str, ...]] = {}
    arm_vel: dict[str, tuple[str, ...]] = {}
    grip: dict[str, str] = {}
    for side, arm in desc.arms.items():
        pos_names, vel_names = [], []
        for j in arm.joints:
            kp, kv = ARM_GAINS[j.split("_")[1][0]]
            kp *= realism.tracking_stiffness_scale
            effort = desc.joints[j].effort
            spec.add_actuator(
                name=f"{j}_pos",
                target=j,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                gainprm=[kp] + [0] * 9,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                biasprm=[0, -kp, 0] + [0] * 7,
                ctrlrange=[desc.joints[j].lower, desc.joints[j].upper],
                ctrllimited=True,
                forcerange=[-effort, effort],
                forcelimited=True,
            )
            spec.add_actuator(
                name=f"{j}_vel",
                target=j,
                trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                gainprm=[kv] + [0] * 9,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                biasprm=[0, 0, -kv] + [0] * 7,
                forcerange=[-effort, effort],
                forcelimited=True,
            )
            pos_names.append(f"{j}_pos")
            vel_names.append(f"{j}_vel")
        arm_act[side] = tuple(pos_names)
        arm_vel[side] = tuple(vel_names)
        driver = arm.gripper.finger_joints[0]
        lo, hi = arm.gripper.opening_range
        effort = desc.joints[driver].effort
        spec.add_actuator(
            name=f"{side}_gripper",
            target=driver,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gaintype=mujoco.mjtGain.mjGAIN_FIXED,
            gainprm=[GRIPPER_KP] + [0] * 9,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            biasprm=[0, -GRIPPER_KP, -GRIPPER_KV] + [0] * 7,
            # The target may lie past the closed stop so that a closed, empty gripper
            # still presses with its full force against nothing (like the real one).
            ctrlrange=[lo - 0.01, hi],
            ctrllimited=True,
            forcerange=[-effort, effort],
            forcelimited=True,
        )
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
        spec.add_actuator(
            name=f"{name}_pos",
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            gaintype=mujoco.mjtGain.mjGAIN_FIXED,
            gainprm=[kp] + [0] * 9,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            biasprm=[0, -kp, -kv] + [0] * 7,
        )

    layout = WorkcellLayout(
        pieces=tuple(pieces),
        piece_markers=markers,
        piece_colors=colors,
        boxes=tuple(boxes),
        arm_actuators=arm_act,
        arm_velocity_actuators=arm_vel,
        gripper_actuators=grip,
        head_actuator="head_pan_pos",
        nod_actuator="head_nod_pos",
        cameras=tuple(cams),
        scene_camera=scene_cam,
        screen_texture="head_screen",
        static_env_bodies=("table", *boxes, *(["obstacles"] if scenario.obstacles else [])),
    )
    return spec, layout
