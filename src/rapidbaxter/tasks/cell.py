"""The cell a demo runs in: the robot's workcell in a planning scene, perception
feeding it, a move group per arm, and the context the states get."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rapidbaxter.motion import ArmCoordinator, CoordinationOptions, MoveGroup, PlanningScene
from rapidbaxter.perception import PerceptionService
from rapidbaxter.robot import Robot
from rapidbaxter.tasks.context import TaskContext
from rapidbaxter.timeline import Timeline


@dataclass
class Cell:
    """A running workcell: planning scene, perception and the context states get."""

    robot: Robot
    scene: PlanningScene
    perception: PerceptionService
    ctx: TaskContext
    timeline: Timeline
    """Where the arms' robot time goes (see :mod:`rapidbaxter.timeline`)."""
    coordinator: ArmCoordinator | None = None
    """Keeps the arms apart in time when both work at once (None: one at a time)."""

    def close(self) -> None:
        """Stop perception and let the face go (close the robot after this)."""
        self.perception.stop()
        self.ctx.face.detach()


def open_cell(
    robot: Robot,
    sides: Sequence[str] = ("left", "right"),
    seed: int = 0,
    coordinate: bool | CoordinationOptions = False,
) -> Cell:
    """The workcell's fixed objects in a planning scene, perception feeding it, and
    a move group per arm in ``sides`` (states choose theirs through ``ARM``). With
    ``coordinate`` (True, or the options), the arms may work at once: an
    :class:`ArmCoordinator` keeps their motions apart in time."""
    options = None
    if coordinate:
        options = (
            coordinate if isinstance(coordinate, CoordinationOptions) else CoordinationOptions()
        )
    # Arms at once plan around each other by the coordination margin.
    scene = PlanningScene(
        robot.description, arm_padding=options.margin if options is not None else None
    )
    scene.add_workcell(robot.workcell)
    perception = PerceptionService(robot, scene).start()
    coordinator = None if options is None else ArmCoordinator(scene, robot.clock, options)
    timeline = Timeline(robot.clock.now)  # one for the cell: both arms' time on one clock
    moves = {
        s: MoveGroup(robot, s, scene, coordinator=coordinator, timeline=timeline) for s in sides
    }
    ctx = TaskContext(
        robot,
        world=perception.world,
        moves=moves,
        perception=perception,
        rng=np.random.default_rng(seed),
    )
    return Cell(robot, scene, perception, ctx, timeline, coordinator)
