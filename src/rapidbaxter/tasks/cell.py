"""The cell a demo runs in: the robot's workcell in a planning scene, perception
feeding it, a move group per arm, and the context the states get."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rapidbaxter.motion import MoveGroup, PlanningScene
from rapidbaxter.perception import PerceptionService
from rapidbaxter.robot import Robot
from rapidbaxter.tasks.context import TaskContext


@dataclass
class Cell:
    """A running workcell: planning scene, perception and the context states get."""

    robot: Robot
    scene: PlanningScene
    perception: PerceptionService
    ctx: TaskContext

    def close(self) -> None:
        """Stop perception and let the face go (close the robot after this)."""
        self.perception.stop()
        self.ctx.face.detach()


def open_cell(robot: Robot, sides: Sequence[str] = ("left", "right"), seed: int = 0) -> Cell:
    """The workcell's fixed objects in a planning scene, perception feeding it, and
    a move group per arm in ``sides`` (states choose theirs through ``ARM``)."""
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    perception = PerceptionService(robot, scene).start()
    moves = {s: MoveGroup(robot, s, scene) for s in sides}
    ctx = TaskContext(
        robot,
        world=perception.world,
        moves=moves,
        perception=perception,
        rng=np.random.default_rng(seed),
    )
    return Cell(robot, scene, perception, ctx)
