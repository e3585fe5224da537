"""The robot's joint values as the planning scene knows them: as set from the robot's
reports, and, on one thread, an arm assumed elsewhere (where the other arm's committed
motion will end)."""

from __future__ import annotations

import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

import numpy as np
import pinocchio as pin

from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES, BaxterDescription


class _Assumed(threading.local):
    def __init__(self) -> None:
        self.arms: dict[str, FloatArray] = {}


class RobotConfiguration:
    """The full configuration of the scene's robot model, shared by every thread; a
    change of it is no change of the scene (collision checkers stay valid)."""

    def __init__(self, model: pin.Model, desc: BaxterDescription) -> None:
        self.model = model
        self._q = pin.neutral(model)
        self._lock = threading.Lock()
        self._assumed = _Assumed()

        def index(joints: tuple[str, ...]) -> np.ndarray:
            return np.array([model.joints[model.getJointId(j)].idx_q for j in joints])

        self.arm_index = {side: index(arm.joints) for side, arm in desc.arms.items()}
        """Each arm's 7 joints' places in the configuration."""
        self._finger_index = {
            side: index(arm.gripper.finger_joints) for side, arm in desc.arms.items()
        }
        self.ee_frames = {side: model.getFrameId(arm.ee_link) for side, arm in desc.arms.items()}
        """Each arm's end-effector frame id."""

    def set_joints(self, joints: Mapping[str, float]) -> None:
        with self._lock:
            for name, value in joints.items():
                if not self.model.existJointName(name):
                    raise UnknownName("joint", name, list(self.model.names)[1:])
                self._q[self.model.joints[self.model.getJointId(name)].idx_q] = float(value)

    def set_arm(self, side: str, q: FloatArray, gripper_opening: float | None = None) -> None:
        q = arm_values(side, q)
        with self._lock:
            self._q[self.arm_index[side]] = q
            if gripper_opening is not None:
                self._q[self._finger_index[side]] = [gripper_opening, -gripper_opening]

    @property
    def finger_index(self) -> dict[str, np.ndarray]:
        """Each arm's two finger joints in the configuration (opening, −opening)."""
        return self._finger_index

    def arm_joints(self, side: str) -> FloatArray:
        return np.array(self._q[self.arm_index[checked_side(side)]])

    @contextmanager
    def assume(self, side: str, q: FloatArray) -> Iterator[None]:
        side = checked_side(side)
        q = arm_values(side, q)
        assumed = self._assumed.arms
        before = assumed.get(side)
        assumed[side] = q
        try:
            yield
        finally:
            if before is None:
                del assumed[side]
            else:
                assumed[side] = before

    def configuration(self, side: str | None = None, q: FloatArray | None = None) -> FloatArray:
        with self._lock:
            full = np.array(self._q)
        for other, q_other in self._assumed.arms.items():
            full[self.arm_index[other]] = q_other
        if side is not None and q is not None:
            full[self.arm_index[side]] = q
        return full

    def ee_pose(self, side: str, q: FloatArray | None = None) -> Pose:
        full = self.configuration(side, q)
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, full)
        m = data.oMf[self.ee_frames[checked_side(side)]]
        return Pose.from_rotation(np.array(m.translation), np.array(m.rotation))


def checked_side(side: str) -> str:
    """``side`` if it names an arm, else a clear error."""
    if side not in SIDES:
        raise UnknownName("arm", side, SIDES)
    return side


def arm_values(side: str, q: FloatArray) -> FloatArray:
    """``q`` as one arm's 7 finite joint values, else a clear error."""
    checked_side(side)
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise ConfigurationError(f"{side} arm: expected 7 finite joint values, got {q!r}")
    return q
