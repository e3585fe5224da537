"""Watching a run live in a browser (``rapidbaxter demo … --view``), on ``viser``."""

from rapidbaxter.view.controls import ViewOptions as ViewOptions
from rapidbaxter.view.live import LiveView as LiveView

__all__ = ["LiveView", "ViewOptions"]
