"""What the planning scene holds besides the robot: world objects and held objects."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.motion.collision import Box, Cylinder, Shape


@dataclass(frozen=True)
class WorldObject:
    """An object in the world.

    Attributes:
        name: unique name (perception uses the piece's name, e.g. ``piece_12``).
        shape: a :class:`Box`, :class:`Cylinder` or :class:`Sphere`.
        pose: the shape's centre in the base frame.
        fixed: part of the workcell (table, boxes), as opposed to a movable piece.
        padding: m around the shape (None: the scene's default).
    """

    name: str
    shape: Shape
    pose: Pose
    fixed: bool = False
    padding: float | None = None

    @property
    def top(self) -> float:
        """m: the height of the object's highest point (base frame)."""
        return float(self.pose.position[2] + _half_height(self))


@dataclass(frozen=True)
class AttachedObject:
    """An object held by a gripper.

    Attributes:
        name: the object's name.
        shape: its shape.
        side: the arm holding it.
        in_hand: its pose in the end-effector frame.
        padding: m around the shape.
    """

    name: str
    shape: Shape
    side: str
    in_hand: Pose
    padding: float


def _half_height(obj: WorldObject) -> float:
    """Half the vertical extent of ``obj`` (a box's along its pose's z), m."""
    shape = obj.shape
    if isinstance(shape, Box):
        return float(np.abs(obj.pose.rotation[2, :]) @ np.array(shape.size)) / 2
    if isinstance(shape, Cylinder):
        return float(shape.height / 2 + shape.radius)
    return float(shape.radius)
