"""The demos (thesis ch. 7), each a short machine of stock states: ``rainbow``,
``boxes`` and ``dual``. Run them with ``rapidbaxter demo NAME`` or :func:`run_demo`."""

from rapidbaxter.demos.options import DEMOS, DemoOptions, DemoResult
from rapidbaxter.demos.referee import pieces_in_place
from rapidbaxter.demos.runner import run_demo

__all__ = ["DEMOS", "DemoOptions", "DemoResult", "pieces_in_place", "run_demo"]
