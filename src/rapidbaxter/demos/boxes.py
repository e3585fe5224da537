"""The boxes demo: one arm puts each piece into the box of its colour. It is the
rainbow demo with another place strategy."""

from __future__ import annotations

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.manipulation import BoxPlace
from rapidbaxter.scenario import Scenario
from rapidbaxter.tasks import (
    Cell,
    StateMachine,
    around_the_work_area,
    pick_and_place,
    sorting,
    table_area,
)

ARM = "right"  # the arm on the boxes' side


def build(cell: Cell, scenario: Scenario, arm: str = ARM) -> StateMachine:
    if not scenario.boxes:
        raise ConfigurationError(
            f"the boxes demo needs boxes; scenario {scenario.name!r} has none "
            "(add a 'boxes:' section)"
        )
    t = scenario.table
    area = table_area((t.center_x, 0.0, t.top_z), t.work_area)
    into_boxes = BoxPlace.from_workcell(cell.robot.workcell)
    return sorting("boxes", area, arm, pick_and_place(arm, into_boxes), around_the_work_area(t))
