"""Aiming across the fingers by what the hand camera sees of the piece they hold.

The hand camera's view of the table is off by its mount's error (a camera mount
measured by hand: millimetres) wherever it looks, and a grasp aimed where it sees a
piece is off by as much across the fingers: the first finger to reach the piece pushes
it that far as they close (the referee counts a piece pushed more than 5 mm as
disturbed). A held piece is centred between the fingers by their closing, and the same
camera sees it there: how far across the fingers the camera sees it is how far off its
view is, measured on an arm's first grasps, with no calibration routine and no marker
of its own.

The view of the piece between the open fingers, before they close, is taken from the
same place as the view of a held one: less the camera's offset, it shows how far off
the piece truly lies, whatever else put it there (the arm's kinematic error, the views
the grasp was aimed by), and the hand centres it (``pick``).

Measured (the realistic profile, boxes seed 2, centre and edge layouts, the right arm,
12 grasps): each grasp aimed where the camera saw the piece met it 2.4–6.6 mm off the
fingers' centre, on the same side (one pushed past 5 mm, disturbed); the held pieces
were seen 3.3–3.4 mm the other way (an ideal camera: 0.1–0.2 mm). Aimed by that, the
grasps with the hand turned as at the first met their pieces within 1.3 mm; the two
with the hand turned a half turn, 2.0 and 4.0 mm off; the look between the open fingers
saw the second off, and the hand centred it to 0.4 mm.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import replace
from typing import TypeVar

import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.manipulation.grasp import Grasp
from rapidbaxter.model import camera_in_hand
from rapidbaxter.motion import MoveGroup
from rapidbaxter.perception import PerceivedObject, PerceptionService

T = TypeVar("T")

LEARN = 3
"""Held pieces an arm looks at before it stops waiting for a view of them: the
camera's error is its mount's, fixed, and the median of three views stands against one
misread."""
HELD_LOOK = 0.3
"""s at most an arm waits, its fingers closed on a piece, for an image taken since
(the hand cameras stream at 10 Hz and a frame arrives 50 ms after it is taken, under the
realistic profile): 0.15 s usually."""
MAX_OFF = 0.008
"""m: a piece seen further than this from the open fingers' centre is not between them
(they open 8.2 mm either side of a Duplo brick): a finger is on it, and the hand must
not move across."""
MAX_HELD = 0.02
"""m: a held piece seen further across the fingers than this is a misread, not the
camera's error (``harsh``'s knocked camera, 5 mm and 1.1° off, sees a held piece 5.7 mm
off across the fingers, one standard deviation: this is 3.5 of them)."""


class AimAcross:
    """What the held pieces showed of each arm's hand camera, and the grasps moved by it.

    One per demo (a grasp state keeps it), for both arms: each arm learns its own
    camera. ``offset(side)`` is the median, over the views so far, of how far across
    the fingers (along the end-effector's y axis) the camera saw the piece they held;
    a grasp aimed by that camera's view moves the other way by as much.
    """

    def __init__(self) -> None:
        self._seen: dict[str, list[float]] = {}
        self._in_hand: dict[str, Pose] = {}

    def offset(self, side: str) -> float:
        """m across the fingers that ``side``'s camera sees a centred piece (0 until it
        has seen one)."""
        seen = self._seen.get(side)
        return statistics.median(seen) if seen else 0.0

    def views(self, side: str) -> int:
        """How many held pieces ``side``'s camera was seen to hold so far."""
        return len(self._seen.get(side, ()))

    def learning(self, side: str) -> bool:
        """Whether ``side`` still waits, its fingers closed, for a view of what they hold."""
        return self.views(side) < LEARN

    def aimed(self, grasp: Grasp, side: str) -> Grasp:
        """``grasp`` (aimed where ``side``'s camera saw the piece) moved across the
        fingers by that camera's offset."""
        offset = self.offset(side)
        if offset == 0.0:
            return grasp
        closing = grasp.pose.rotation[:, 1]
        return replace(
            grasp, pose=Pose(grasp.pose.position - offset * closing, grasp.pose.quaternion)
        )

    def learn(
        self, group: MoveGroup, obj: PerceivedObject, perception: PerceptionService, since: float
    ) -> float | None:
        """With the fingers closed on ``obj`` at robot time ``since``: wait (at most
        :data:`HELD_LOOK`) for the hand camera's image of it taken since, and keep how
        far across the fingers it sees it. Returns that (m), or None: the arm has
        learnt enough (:data:`LEARN`), no image came, or the view was implausible
        (:data:`MAX_HELD`)."""
        side = group.side
        if not self.learning(side):
            return None
        seen = _first(group, lambda: perception.seen_from(obj.marker_id, side, since))
        if seen is None:
            return None
        if side not in self._in_hand:
            self._in_hand[side] = camera_in_hand(group.robot.description, side)
        across = float((self._in_hand[side] @ seen).position[1])
        if not np.isfinite(across) or abs(across) > MAX_HELD:
            return None  # a misread, not the camera's error
        self._seen.setdefault(side, []).append(across)
        return across

    def off_centre(
        self,
        group: MoveGroup,
        obj: PerceivedObject,
        perception: PerceptionService,
        since: float,
        grasp: Grasp,
    ) -> float | None:
        """With the fingers open around ``obj`` at ``grasp`` (arrived at robot time
        ``since``): m the hand is to move across them (along ``grasp``'s y axis) to
        centre ``obj`` between them, by the hand camera's image taken since, less the
        camera's own offset. That image is taken from where the views of held pieces
        were, so the camera's error cancels, whatever else put the piece off the aim
        (the arm's kinematic error, the views it was aimed by); and it is placed by the
        arm's reported pose when it was taken, which the next move starts from, not
        where the arm was sent (measured: the arm still 1.8 mm short of it across as the
        image was taken). None: the camera's offset is not learnt yet, or no image came
        (waited at most :data:`HELD_LOOK`), or it is implausibly far
        (:data:`MAX_OFF`)."""
        side = group.side
        if not self.views(side):
            return None
        seen = _first(group, lambda: perception.sighting(obj.marker_id, since, side))
        if seen is None:
            return None
        closing = grasp.pose.rotation[:, 1]
        off = float((seen - grasp.pose.position) @ closing) - self.offset(side)
        return off if abs(off) <= MAX_OFF else None


def _first(group: MoveGroup, seen: Callable[[], T | None]) -> T | None:
    """What ``seen()`` gives first, waiting (robot time, :data:`HELD_LOOK` at most)."""
    got: list[T] = []

    def looked() -> bool:
        value = seen()
        if value is not None:
            got.append(value)
        return bool(got)

    group.robot.clock.wait_until(looked, HELD_LOOK)
    return got[0] if got else None
