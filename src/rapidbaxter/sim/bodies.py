"""Which bodies, joints, actuators and geoms of the compiled workcell are what: the
addresses the simulator writes and reads every step, the robot's subtrees, an arm's
bodies, the static workcell's colliding boxes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.model import SIDES, BaxterDescription
from rapidbaxter.sim.workcell import WorkcellLayout


@dataclass(frozen=True)
class ModelIndex:
    """Ids and addresses in the compiled model, looked up once (not every step)."""

    actuators: dict[str, int]
    arm_pos: dict[str, np.ndarray]  # each arm's position servos
    arm_vel: dict[str, np.ndarray]  # and velocity servos
    arm_ff: dict[str, np.ndarray]  # and torque motors (the feed-forward)
    arm_qpos: dict[str, np.ndarray]  # each arm's joints in qpos
    arm_dof: dict[str, np.ndarray]  # and in qvel
    pan_qpos: int
    piece_qpos: dict[int, int]  # piece body id: its free joint in qpos

    @classmethod
    def build(
        cls, m: mujoco.MjModel, desc: BaxterDescription, layout: WorkcellLayout
    ) -> ModelIndex:
        names = [layout.head_actuator, layout.nod_actuator, *layout.gripper_actuators.values()]
        for s in SIDES:
            names += [
                *layout.arm_actuators[s],
                *layout.arm_velocity_actuators[s],
                *layout.arm_torque_actuators[s],
            ]
        act = {n: m.actuator(n).id for n in names}
        return cls(
            actuators=act,
            arm_pos={s: np.array([act[a] for a in layout.arm_actuators[s]]) for s in SIDES},
            arm_vel={
                s: np.array([act[a] for a in layout.arm_velocity_actuators[s]]) for s in SIDES
            },
            arm_ff={s: np.array([act[a] for a in layout.arm_torque_actuators[s]]) for s in SIDES},
            arm_qpos={
                s: np.array([m.jnt_qposadr[m.joint(j).id] for j in desc.arms[s].joints])
                for s in SIDES
            },
            arm_dof={
                s: np.array([m.jnt_dofadr[m.joint(j).id] for j in desc.arms[s].joints])
                for s in SIDES
            },
            pan_qpos=m.jnt_qposadr[m.joint(desc.head_pan).id],
            piece_qpos={
                m.body(p).id: int(m.jnt_qposadr[m.body_jntadr[m.body(p).id]]) for p in layout.pieces
            },
        )


def subtree(m: mujoco.MjModel, top: int) -> set[int]:
    """Body ``top`` and every body below it."""
    out = set()
    for b in range(m.nbody):
        c = b
        while c not in (0, top):
            c = int(m.body_parentid[c])
        if c == top:
            out.add(b)
    return out


def arm_bodies(m: mujoco.MjModel, desc: BaxterDescription, side: str) -> set[int]:
    """The bodies of ``side``'s arm: its first joint's body and all below it."""
    return subtree(m, int(m.jnt_bodyid[m.joint(desc.arms[side].joints[0]).id]))


def fixed_boxes(
    m: mujoco.MjModel, d: mujoco.MjData, bodies: Sequence[str]
) -> list[tuple[str, tuple[float, float, float], Pose]]:
    """The colliding box geoms of ``bodies`` where they are: (name, full size in m,
    world pose)."""
    out = []
    for body in bodies:
        bid = m.body(body).id
        for g in range(m.ngeom):
            if (
                m.geom_bodyid[g] != bid
                or m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX
                or not (m.geom_contype[g] or m.geom_conaffinity[g])
            ):
                continue
            size = tuple(float(2 * v) for v in m.geom_size[g])
            pose = Pose.from_rotation(
                np.array(d.geom_xpos[g]), np.array(d.geom_xmat[g]).reshape(3, 3)
            )
            out.append((m.geom(g).name, (size[0], size[1], size[2]), pose))
    return out
