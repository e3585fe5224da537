"""Build the MuJoCo workcell: Baxter (from the URDF) plus a scenario's table and pieces.

Everything is composed onto one MjSpec: the robot spec from :mod:`rapidbaxter.model`,
then the floor, table, pieces (free bodies held only by friction), boxes, colour
strip, cameras, the head screen and the actuators. Names of what was added are
returned in a :class:`WorkcellLayout` so the simulator never searches by string.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from rapidbaxter.model import BaxterDescription
from rapidbaxter.model.mujoco_robot import robot_spec
from rapidbaxter.scenario import Scenario
from rapidbaxter.scenario.fixed import FLOOR_Z
from rapidbaxter.scenario.realism import RealismProfile
from rapidbaxter.sim.workcell_robot import add_actuators, add_cameras, add_head_screen
from rapidbaxter.sim.workcell_table import add_table_objects

TIMESTEP = 0.002  # s; stiff enough for the finger pads, 2 × real time on this machine


@dataclass(frozen=True)
class WorkcellLayout:
    """Names of what the builder added (bodies, actuators, cameras, textures)."""

    pieces: tuple[str, ...]
    piece_markers: dict[str, int]
    piece_colors: dict[str, str]
    boxes: tuple[str, ...]
    arm_actuators: dict[str, tuple[str, ...]]
    arm_velocity_actuators: dict[str, tuple[str, ...]]
    arm_torque_actuators: dict[str, tuple[str, ...]]
    gripper_actuators: dict[str, str]
    head_actuator: str
    nod_actuator: str
    cameras: tuple[str, ...]
    scene_camera: str
    screen_texture: str
    static_env_bodies: tuple[str, ...] = field(default=())


def build_workcell(
    desc: BaxterDescription,
    scenario: Scenario,
    realism: RealismProfile,
    rng: np.random.Generator,
) -> tuple[mujoco.MjSpec, WorkcellLayout]:
    """The workcell of ``scenario`` around the robot of ``desc``, with the realism
    profile's camera mount errors drawn from ``rng``, and the names of what it holds."""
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

    pieces, markers, colors, boxes = add_table_objects(spec, scenario)
    cams, scene_cam = add_cameras(spec, desc, realism, rng)
    add_head_screen(spec, desc)
    actuators = add_actuators(spec, desc, realism)

    layout = WorkcellLayout(
        pieces=tuple(pieces),
        piece_markers=markers,
        piece_colors=colors,
        boxes=tuple(boxes),
        arm_actuators=actuators.position,
        arm_velocity_actuators=actuators.velocity,
        arm_torque_actuators=actuators.torque,
        gripper_actuators=actuators.gripper,
        head_actuator="head_pan_pos",
        nod_actuator="head_nod_pos",
        cameras=tuple(cams),
        scene_camera=scene_cam,
        screen_texture="head_screen",
        static_env_bodies=("table", *boxes, *(["obstacles"] if scenario.obstacles else [])),
    )
    return spec, layout
