"""The rainbow demo (thesis ch. 7): one arm sorts randomly placed pieces along the
colour strip by spectrum."""

from __future__ import annotations

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.manipulation import SpectrumPlace
from rapidbaxter.scenario import Scenario
from rapidbaxter.scenario.fixed import table_top_of
from rapidbaxter.tasks import (
    Cell,
    StateMachine,
    around_the_work_area,
    pick_and_place,
    sorting,
    table_area,
)

ARM = "left"  # the arm on the strip's side


def build(cell: Cell, scenario: Scenario, arm: str = ARM) -> StateMachine:
    t, s = scenario.table, scenario.strip
    if s is None:
        raise ConfigurationError(
            f"the rainbow demo needs a colour strip; scenario {scenario.name!r} has none "
            "(add a 'strip:' section, or use the boxes demo)"
        )
    # On the table as the robot knows it (as its calibration surveyed it, if it did).
    top = table_top_of(cell.robot.workcell)
    spectrum = SpectrumPlace(
        s.y, t.center_x + s.x_from, t.center_x + s.x_to, s.colors,
        t.top_z if top is None else top, s.width,
    )  # fmt: skip
    area = table_area((t.center_x, 0.0, t.top_z), t.work_area)
    return sorting("rainbow", area, arm, pick_and_place(arm, spectrum), around_the_work_area(t))
