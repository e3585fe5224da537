"""Looking at a piece until its estimate is steady, not for a fixed time.

The marker filter's estimate is a moving average (weight ``alpha`` of each new image):
after the camera comes to a new view, it moves towards what the new view sees by a
share of the remaining gap at each image, so the gap left is about the last few
images' movement divided by the share they took (``1 − (1 − alpha)^n``). When the
estimate has moved less than ``step`` over the last ``frames`` images, the look is
over — at the 0.3 default weight, 3 images and 0.5 mm, less than 0.8 mm is left to
come — and otherwise it goes on to ``at_most``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from rapidbaxter.errors import UnknownName
from rapidbaxter.perception.world import KnownEnvironment, PerceivedObject
from rapidbaxter.robot import Clock

if TYPE_CHECKING:
    from rapidbaxter.perception.service import PerceptionService


def look_until_steady(
    world: KnownEnvironment,
    marker_id: int,
    clock: Clock,
    at_most: float,
    at_least: float = 0.3,
    step: float = 0.0005,
    frames: int = 3,
    stop: Callable[[], bool] = lambda: False,
) -> PerceivedObject | None:
    """Wait (robot time, ``at_least`` to ``at_most`` s) until the estimate of
    ``marker_id`` has moved less than ``step`` m over the last ``frames`` images taken
    since the call, or ``stop()``; return the estimate then (None: not in the world)."""
    start = clock.now()
    seen: list[np.ndarray] = []
    last = -1.0

    def steady() -> bool:
        nonlocal last
        if stop():
            return True
        try:
            o = world.get(marker_id)
        except UnknownName:
            return False
        if o.last_seen > max(last, start):
            last = o.last_seen
            seen.append(np.asarray(o.position, dtype=float))
        if clock.now() - start < at_least or len(seen) <= frames:
            return False
        return float(np.linalg.norm(seen[-1] - seen[-1 - frames])) < step

    clock.wait_until(steady, at_most)
    try:
        return world.get(marker_id)
    except UnknownName:
        return None


def look_until_accepted(
    perception: PerceptionService,
    camera: str,
    since: float,
    at_most: float,
    stop: Callable[[], bool] = lambda: False,
) -> bool:
    """Wait (robot time, ``at_most`` s at most) until no marker that ``camera`` (a name
    or an arm side) has shown since ``since`` waits to be accepted — seen, but in fewer
    images in a row than the filter wants (``add_after``) — or ``stop()``. A marker not
    yet accepted is in neither the world model nor the planning scene: a grasp beside
    it plans as if it were not there. Returns whether none waits."""
    perception.robot.clock.wait_until(lambda: stop() or perception.looked(camera, since), at_most)
    return perception.looked(camera, since)
