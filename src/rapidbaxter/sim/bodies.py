"""Which bodies and geoms of the compiled workcell are what: the robot's subtrees, an
arm's bodies, the static workcell's colliding boxes."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.model import BaxterDescription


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
