"""A pinocchio model of Baxter, built from the same URDF as everything else."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from rapidbaxter.errors import UnknownName
from rapidbaxter.geometry import Pose
from rapidbaxter.model.description import BaxterDescription


def _package_root(desc: BaxterDescription) -> Path:
    """The directory that ``package://example-robot-data/...`` mesh paths resolve in."""
    root = desc.package_dir
    while root.name != "robots" and root != root.parent:
        root = root.parent
    return root.parent.parent  # .../share, which holds example-robot-data/robots/...


HEAD_LINKS = frozenset(
    {"collision_head_link_1", "collision_head_link_2", "head", "screen", "sonar_ring"}
)
"""Links with a thinner safety margin (:data:`HEAD_PADDING`): the URDF's head and sonar
shapes are already generous spheres around them, and a full margin would forbid
reaching near the robot's front (the elbow passes close by)."""
HEAD_PADDING = 0.004
"""m around the head links: with none, a planned elbow pass 0 mm from the head sphere
touched it by 0.1 mm in execution (tracking error of the realistic profile)."""


@functools.cache
def collision_model(desc: BaxterDescription) -> pin.GeometryModel:
    """The URDF's collision geometry with every pair the SRDF does not disable (built
    once per description; copy it before changing it). Meshes are their convex hulls:
    the simulator collides a mesh as its hull (MuJoCo does), and the torso's hull
    bulges past its mesh (a plan that kept 1 cm from the mesh touched the hull,
    measured in the rainbow demo). coal's plain convex representation of the raw
    mesh is no hull: its support search stops at a local maximum (it put the torso's
    front 17 cm back)."""
    geom = pin.buildGeomFromUrdf(
        pinocchio_model(desc),
        str(desc.urdf_path),
        pin.GeometryType.COLLISION,
        package_dirs=[str(_package_root(desc))],
    )
    for g in geom.geometryObjects:
        if isinstance(g.geometry, coal.BVHModelBase):
            g.geometry.buildConvexHull(False, "Qt")
            g.geometry = g.geometry.convex
    geom.addAllCollisionPairs()
    pin.removeCollisionPairs(pinocchio_model(desc), geom, str(desc.srdf_path))
    return geom


@functools.cache
def pinocchio_model(desc: BaxterDescription) -> pin.Model:
    """The kinematic tree (fixed base at the URDF ``base`` frame = the world frame)."""
    return pin.buildModelFromUrdf(str(desc.urdf_path))


class Kinematics:
    """Forward kinematics of named frames for a given set of joint values.

    Not thread-safe: each thread should own one (they are cheap, the model is shared).
    """

    def __init__(self, desc: BaxterDescription) -> None:
        self.desc = desc
        self.model = pinocchio_model(desc)
        self.data = self.model.createData()

    def configuration(self, joints: Mapping[str, float]) -> np.ndarray:
        """A full pinocchio configuration: neutral, overridden by ``joints``."""
        q = pin.neutral(self.model)
        for name, value in joints.items():
            if not self.model.existJointName(name):
                raise UnknownName("joint", name, list(self.model.names)[1:])
            jid = self.model.getJointId(name)
            q[self.model.joints[jid].idx_q] = value
        return q

    def frame_pose(self, frame: str, joints: Mapping[str, float]) -> Pose:
        """World pose of URDF link or joint frame ``frame``."""
        if not self.model.existFrame(frame):
            raise UnknownName("frame", frame, [f.name for f in self.model.frames])
        q = self.configuration(joints)
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[self.model.getFrameId(frame)]
        return Pose.from_rotation(np.array(oMf.translation), np.array(oMf.rotation))
