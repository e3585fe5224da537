"""Both arms' move groups, moved one after the other (thesis §4.4: dual-arm demos)."""

from __future__ import annotations

from collections.abc import Sequence

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.model import SIDES
from rapidbaxter.motion.move_group import MoveGroup
from rapidbaxter.motion.plans import ExecutionReport, MoveGroupOptions
from rapidbaxter.motion.scene import PlanningScene
from rapidbaxter.robot import Robot


class DualMoveGroup:
    """Both arms, moved one after the other (thesis §4.4: dual-arm demos)."""

    def __init__(
        self, robot: Robot, scene: PlanningScene, options: MoveGroupOptions | None = None
    ) -> None:
        self.groups = {side: MoveGroup(robot, side, scene, options) for side in SIDES}

    def __getitem__(self, side: str) -> MoveGroup:
        if side not in self.groups:
            raise ConfigurationError(f"no arm {side!r}: use 'left' or 'right'")
        return self.groups[side]

    @property
    def left(self) -> MoveGroup:
        return self.groups["left"]

    @property
    def right(self) -> MoveGroup:
        return self.groups["right"]

    def move_to_named(self, name: str, order: Sequence[str] = SIDES) -> dict[str, ExecutionReport]:
        """Move each arm in ``order`` to the named pose, one after the other."""
        return {side: self[side].move_to_named(name) for side in order}

    def stop(self) -> None:
        for g in self.groups.values():
            g.stop()
