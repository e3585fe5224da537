"""A pinocchio model of Baxter, built from the same URDF as everything else."""

from __future__ import annotations

import functools
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from rapidbaxter.errors import UnknownName
from rapidbaxter.geometry import Pose
from rapidbaxter.model.description import BaxterDescription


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
