"""Grasps: compound motions, and the strategies that make them (thesis §2.4.4, §4.1).

A :class:`Grasp` has three stages: the pre-grasp (where the approach starts, a minimum
distance back along the approach direction), the grasp (the end-effector pose at which
the gripper closes) and the post-grasp (the retreat direction and distance).

:class:`GraspGenerator` is the strategy a grasp state is given (thesis §4.4). Its
base class fills in what depends on the robot — approach and retreat distances, the
check that a candidate has an IK solution and is collision-free — and leaves what
depends on the object to subclasses (a template method, thesis §4.1).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from rapidbaxter.errors import NoIKSolution
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import MoveGroup
from rapidbaxter.perception import PerceivedObject

DOWN = np.array([0.0, 0.0, -1.0])
UP = -DOWN


@dataclass(frozen=True)
class Grasp:
    """A grasp of one object.

    Attributes:
        pose: end-effector pose when the gripper closes (base frame).
        approach: unit direction the gripper moves in for the last part.
        pre_distance: m back along ``approach`` where the straight approach starts.
        retreat: unit direction of the retreat after closing.
        retreat_distance: m of the retreat.
        label: what kind of grasp (for logs).
    """

    pose: Pose
    approach: tuple[float, float, float] = (0.0, 0.0, -1.0)
    pre_distance: float = 0.10
    retreat: tuple[float, float, float] = (0.0, 0.0, 1.0)
    retreat_distance: float = 0.10
    label: str = "grasp"

    @property
    def pregrasp(self) -> Pose:
        """Where the approach starts."""
        return Pose(
            self.pose.position - self.pre_distance * np.asarray(self.approach), self.pose.quaternion
        )

    @property
    def postgrasp(self) -> Pose:
        """Where the retreat ends."""
        return Pose(
            self.pose.position + self.retreat_distance * np.asarray(self.retreat),
            self.pose.quaternion,
        )


@dataclass(frozen=True)
class GraspChoice:
    """A grasp chosen for an arm, with the joint values of its stages."""

    grasp: Grasp
    q_pregrasp: FloatArray
    q_grasp: FloatArray


class GraspGenerator(ABC):
    """The grasp strategy. Subclasses say where the gripper can hold an object
    (:meth:`poses`); the base class makes them grasps and picks a feasible one."""

    def __init__(self, pre_distance: float = 0.10, retreat_distance: float = 0.10) -> None:
        self.pre_distance = pre_distance
        self.retreat_distance = retreat_distance

    @abstractmethod
    def poses(self, obj: PerceivedObject) -> list[tuple[Pose, FloatArray, str]]:
        """Candidate (end-effector pose, approach direction, label), best first."""

    def candidates(self, obj: PerceivedObject) -> list[Grasp]:
        out = []
        for pose, approach, label in self.poses(obj):
            a = np.asarray(approach, dtype=float)
            a = a / np.linalg.norm(a)
            out.append(
                Grasp(
                    pose,
                    (a[0], a[1], a[2]),
                    self.pre_distance,
                    (0.0, 0.0, 1.0),
                    self.retreat_distance,
                    label,
                )
            )
        return out

    def choose(self, obj: PerceivedObject, group: MoveGroup) -> GraspChoice | None:
        """The first candidate whose pre-grasp and grasp have IK solutions, nearest the
        arm, with the pre-grasp free (the grasp itself touches the object by design)."""
        start = group.sync()
        for g in self.candidates(obj):
            try:
                q_pre = group.ik.solve(g.pregrasp, start, group.options.ik)
                q_grasp = group.ik.solve(g.pose, q_pre, group.options.ik)
            except NoIKSolution:
                continue
            if float(np.max(np.abs(q_grasp - q_pre))) > 1.0:
                continue  # the approach would swing the arm round, not go straight
            if not group.scene.is_free(group.side, q_pre):
                continue
            return GraspChoice(g, q_pre, q_grasp)
        return None


def _yaw_of(pose: Pose) -> float:
    R = pose.rotation
    return float(np.arctan2(R[1, 0], R[0, 0]))


class TopGrasp(GraspGenerator):
    """From above, the fingers closing across the piece's short side (its x axis);
    the yaw turned by π is the second candidate (the same grip, the other way round)."""

    def __init__(self, height: float = 0.005, **kwargs: float) -> None:
        super().__init__(**kwargs)
        # m above the piece's centre for the end-effector frame: low enough for the pads
        # to hold the brick, high enough that the fingertips clear the table (measured
        # in the simulation: at the centre they graze it by 0.2 mm; 3 mm above cleared
        # it with an ideal arm, but the realistic encoder bias moves the hand ~2 mm).
        self.height = height

    def poses(self, obj: PerceivedObject) -> list[tuple[Pose, FloatArray, str]]:
        yaw = _yaw_of(obj.pose) + np.pi / 2  # the gripper's closing axis along the piece's x
        at = obj.position + np.array([0.0, 0.0, self.height])
        return [
            (Pose.from_rotation(at, top_down_rotation(yaw + flip)), DOWN, f"top {name}")
            for flip, name in ((0.0, "0°"), (np.pi, "180°"))
        ]
