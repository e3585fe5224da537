"""The demos (thesis ch. 7), each a short machine of stock states: ``rainbow``,
``boxes`` and ``dual``. Run them with ``rapidbaxter demo NAME`` or :func:`run_demo`."""

from rapidbaxter.demos.common import Cell, open_cell, pick_and_place, sorting, table_area
from rapidbaxter.demos.runner import DEMOS, DemoOptions, DemoResult, run_demo

__all__ = [
    "DEMOS",
    "Cell",
    "DemoOptions",
    "DemoResult",
    "open_cell",
    "pick_and_place",
    "run_demo",
    "sorting",
    "table_area",
]
