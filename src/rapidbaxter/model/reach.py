"""Which table points an arm can reach with the gripper pointing straight down.

The scenario loader uses this to refuse pieces that no arm of the demo could pick
(thesis §7.1 demos all grasp from above). It is a feasibility check, not the motion
layer's IK: damped least squares from a few fixed seeds, deterministic, ~2 ms a query,
and a check that the arm keeps clear of the robot's own body there (near the robot's
front edge of the table the elbow or the gripper meets the torso).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from rapidbaxter.geometry import FloatArray, rz
from rapidbaxter.model.description import BaxterDescription
from rapidbaxter.model.kinematics import (
    HEAD_LINKS,
    HEAD_PADDING,
    collision_data,
    collision_model,
    pinocchio_model,
)
from rapidbaxter.model.poses import named_pose

# The gripper points down: its z axis is -z of the world; yaw turns it about world z.
_DOWN = np.diag([1.0, -1.0, -1.0])


def top_down_rotation(yaw: float) -> FloatArray:
    return rz(yaw) @ _DOWN


CLEARANCE = 0.01
"""m the arm keeps from the torso and pedestal (the planning scene's padding): a pose
the arm reaches only by brushing its own body is no pose a plan can reach."""


class TopDownReach:
    """Reachability of top-down end-effector poses for one arm: within the joint
    limits, the arm clear of the robot's body (torso, pedestal, head; not the other
    arm, which can move aside)."""

    def __init__(self, desc: BaxterDescription, side: str) -> None:
        self.arm = desc.arm(side)
        self.model = pinocchio_model(desc)
        self.data = self.model.createData()
        self._fid = self.model.getFrameId(self.arm.ee_link)
        jids = [self.model.getJointId(j) for j in self.arm.joints]
        self._iq = [self.model.joints[j].idx_q for j in jids]
        self._iv = [self.model.joints[j].idx_v for j in jids]
        self._lo, self._hi = desc.limits(self.arm.joints)
        self._seeds = [
            np.array(named_pose(desc, "untucked", side)),
            np.array(named_pose(desc, "neutral", side)),
        ]
        full = collision_model(desc)
        arm_joints = {
            self.model.getJointId(j) for j in (*self.arm.joints, *self.arm.gripper.finger_joints)
        }
        on_arms = {
            self.model.getJointId(j)
            for a in desc.arms.values()
            for j in (*a.joints, *a.gripper.finger_joints)
        }
        objs = full.geometryObjects
        self._geom = pin.GeometryModel()
        for o in objs:
            self._geom.addGeometryObject(o)
        margins = []
        for p in full.collisionPairs:
            a, b = objs[p.first], objs[p.second]
            mine = (a.parentJoint in arm_joints, b.parentJoint in arm_joints)
            body = (a.parentJoint not in on_arms, b.parentJoint not in on_arms)
            if (mine[0] and body[1]) or (mine[1] and body[0]):
                self._geom.addCollisionPair(pin.CollisionPair(p.first, p.second))
                links = {
                    self.model.frames[a.parentFrame].name,
                    self.model.frames[b.parentFrame].name,
                }
                margins.append(HEAD_PADDING if links & HEAD_LINKS else CLEARANCE)
        self._geom_data = collision_data(self._geom)
        for req, margin in zip(self._geom_data.collisionRequests, margins, strict=True):
            req.security_margin = margin

    def clear_of_body(self, q_arm: FloatArray) -> bool:
        """True if the arm at ``q_arm`` keeps clear of the robot's body."""
        q = pin.neutral(self.model)
        q[self._iq] = q_arm
        return not pin.computeCollisions(
            self.model, self.data, self._geom, self._geom_data, q, True
        )

    def solve(
        self, position: FloatArray, rotation: FloatArray, *, iterations: int = 150
    ) -> FloatArray | None:
        """Joint values reaching the pose within 1 mm / 0.01 rad, or None."""
        target = pin.SE3(np.asarray(rotation, dtype=float), np.asarray(position, dtype=float))
        q = pin.neutral(self.model)
        for seed in self._seeds:
            q[self._iq] = seed
            for _ in range(iterations):
                pin.framesForwardKinematics(self.model, self.data, q)
                err = pin.log6(self.data.oMf[self._fid].actInv(target)).vector
                if np.linalg.norm(err[:3]) < 1e-3 and np.linalg.norm(err[3:]) < 1e-2:
                    return np.array(q[self._iq])
                J = pin.computeFrameJacobian(self.model, self.data, q, self._fid, pin.LOCAL)
                J = J[:, self._iv]
                dq = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), err)
                q[self._iq] = np.clip(q[self._iq] + 0.5 * dq, self._lo, self._hi)
        return None

    def reachable_from_above(self, x: float, y: float, z: float, yaw: float) -> bool:
        """True if the gripper can point down at (x, y, z) with ``yaw`` or ``yaw + π``,
        and also 10 cm above it (the pre-grasp of thesis §2.4.4)."""
        for flip in (0.0, np.pi):
            R = top_down_rotation(yaw + flip)
            at = self.solve(np.array([x, y, z]), R)
            if at is None or not self.clear_of_body(at):
                continue
            above = self.solve(np.array([x, y, z + 0.10]), R)
            if above is not None and self.clear_of_body(above):
                return True
        return False
