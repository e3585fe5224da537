"""The demos (thesis ch. 7), each a short machine of stock states: ``rainbow``,
``boxes`` and ``dual``. Run them with ``rapidbaxter demo NAME`` or :func:`run_demo`."""

from rapidbaxter.demos.common import (
    Cell,
    Done,
    ParkArm,
    UseArm,
    open_cell,
    pick_and_place,
    sorting,
    table_area,
)
from rapidbaxter.demos.runner import DEMOS, DemoOptions, DemoResult, pieces_in_place, run_demo

__all__ = [
    "DEMOS",
    "Cell",
    "DemoOptions",
    "DemoResult",
    "Done",
    "ParkArm",
    "UseArm",
    "open_cell",
    "pick_and_place",
    "pieces_in_place",
    "run_demo",
    "sorting",
    "table_area",
]
