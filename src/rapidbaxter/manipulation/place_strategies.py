"""Where a held piece goes: a :class:`PlaceGenerator` — :class:`BoxPlace` (the box of
the piece's colour, the next free spot in it), :class:`SpectrumPlace` (the piece's
colour picks its slot along the colour strip, the next free position in the slot),
:class:`HandOver` (onto the border, for the other arm), :class:`PutBack` (where it was
found) — or any callable from the piece to a pose."""

from __future__ import annotations

import logging
import re
from collections.abc import Iterable, Sequence

import numpy as np

from rapidbaxter.errors import ConfigurationError, PlanningFailed
from rapidbaxter.geometry import Pose, rz, yaw_of
from rapidbaxter.manipulation.grasp import TABLE
from rapidbaxter.motion import Box, PlanningScene
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.robot import FixedObject
from rapidbaxter.scenario.checks import corners, rects_overlap, top_down_reach
from rapidbaxter.scenario.layout import FINGER_ROOM
from rapidbaxter.scenario.parts import TABLE_TOP_Z
from rapidbaxter.workpieces import DUPLO_SIZE

log = logging.getLogger(__name__)


class PlaceGenerator:
    """The place strategy: ``pose(obj)`` is where the piece's centre goes (its
    orientation: the gripper's yaw about the vertical)."""

    def pose(self, obj: PerceivedObject) -> Pose:
        raise NotImplementedError

    def contacts(self, obj: PerceivedObject) -> list[str]:
        """Scene objects the piece may touch in the last centimetres (a box's walls)."""
        return []

    def final(self, obj: PerceivedObject) -> bool:
        """Whether ``obj`` is done once put there (False: put down for another arm)."""
        return True

    def pose_in(self, obj: PerceivedObject, scene: PlanningScene) -> Pose:
        """Where ``obj`` goes, knowing what lies in ``scene`` (default: :meth:`pose`)."""
        return self.pose(obj)

    def holds(self, obj: PerceivedObject, position: np.ndarray) -> bool | None:
        """Whether ``obj``, its centre seen at ``position`` after it was put down, lies
        where it belongs (None: the strategy cannot tell; the place is taken as made)."""
        return None

    def fell_out(self, obj: PerceivedObject) -> None:
        """``obj`` did not stay where :meth:`pose` put it: its spot is free again."""

    def __call__(self, obj: PerceivedObject) -> Pose:
        return self.pose(obj)


PLACE_SLACK = 0.02
"""m beyond a box's inside (or a strip slot) a piece's centre may be seen and still
count as put there: the box's measured position (±1 cm under ``harsh``) and a single
image's estimate. A piece that fell out lies further: its centre is at least half its
width (1.6 cm) beyond the wall, which stands 0.5 cm outside the inside."""


class _Stacks:
    """How many pieces of each colour a place strategy has stacked where it puts them."""

    def __init__(self) -> None:
        self._count: dict[str, int] = {}

    def take_level(self, colour: str) -> int:
        """The level the next piece of ``colour`` goes on (0: the bottom)."""
        k = self._count.get(colour, 0)
        self._count[colour] = k + 1
        return k

    def free_level(self, colour: str) -> None:
        """The last piece of ``colour`` did not stay: its level is free again."""
        self._count[colour] = max(0, self._count.get(colour, 0) - 1)


class BoxPlace(PlaceGenerator):
    """Into the box of the piece's colour, in its middle; successive pieces of a colour
    go on top of one another (Duplo stacks)."""

    def __init__(
        self,
        boxes: dict[str, tuple[Pose, tuple[float, float]]],
        walls: dict[str, list[str]] | None = None,
    ) -> None:
        """``boxes``: colour → (pose of the box floor's top centre, inner (x, y) size);
        ``walls``: colour → the box's scene objects the piece may touch going in."""
        if not boxes:
            raise ConfigurationError("BoxPlace needs at least one box")
        self.boxes = boxes
        self.walls = walls or {}
        self._stacks = _Stacks()

    @classmethod
    def from_workcell(cls, objects: Iterable[FixedObject]) -> BoxPlace:
        """The boxes of a workcell (its ``box<i>_<colour>_wall0`` floors)."""
        boxes = {}
        walls: dict[str, list[str]] = {}
        for o in objects:
            m = re.fullmatch(r"box\d+_([a-z]+)_wall(\d)", o.name)
            if not m:
                continue
            walls.setdefault(m.group(1), []).append(o.name)
            if m.group(2) == "0":  # the floor
                top = o.pose @ Pose(np.array([0.0, 0.0, o.size[2] / 2]))
                boxes[m.group(1)] = (top, (o.size[0] - 0.01, o.size[1] - 0.01))
        return cls(boxes, walls)

    def contacts(self, obj: PerceivedObject) -> list[str]:
        return list(self.walls.get(obj.colour, []))

    def holds(self, obj: PerceivedObject, position: np.ndarray) -> bool | None:
        """Whether the piece's centre lies over the inside of its box, with
        :data:`PLACE_SLACK` for the box's measured position and the estimate."""
        if obj.colour not in self.boxes:
            return None
        floor, (ix, iy) = self.boxes[obj.colour]
        local = floor.rotation.T @ (np.asarray(position, dtype=float) - floor.position)
        return bool(abs(local[0]) <= ix / 2 + PLACE_SLACK and abs(local[1]) <= iy / 2 + PLACE_SLACK)

    def fell_out(self, obj: PerceivedObject) -> None:
        self._stacks.free_level(obj.colour)

    def arm_for(self, obj: PerceivedObject, border: float = 0.0) -> str | None:
        """The arm on whose side the box for ``obj`` stands (None: no box for it)."""
        if obj.colour not in self.boxes:
            return None
        return "left" if float(self.boxes[obj.colour][0].position[1]) > border else "right"

    def pose(self, obj: PerceivedObject) -> Pose:
        if obj.colour not in self.boxes:
            raise ConfigurationError(f"no box for {obj.colour} pieces; boxes: {sorted(self.boxes)}")
        floor, (ix, iy) = self.boxes[obj.colour]
        # The centre of the box (the fingers, 6.5 cm across when closed on a brick, fit
        # the 10 cm box only there); the next piece goes on top of the last.
        k = self._stacks.take_level(obj.colour)
        centre = floor.position + np.array([0.0, 0.0, (k + 0.5) * obj.size[2]])
        # The piece's long side (its y) along the box's shorter side: the fingers close
        # across the piece's short side, so they open along the box's longer side,
        # where there is room (measured: opened across the 10 cm side, a finger grazed
        # the wall when the piece was held 2 mm off centre).
        axis = floor.rotation[:, 0] if iy >= ix else floor.rotation[:, 1]
        return Pose.from_rotation(centre, rz(float(np.arctan2(axis[1], axis[0])) - np.pi / 2))


HANDOVER_CLEARANCE = 0.10
"""m between a piece put down on the border and any other piece (centres): two
half-diagonals of a 2×4 piece (7.2 cm) and room for the open fingers."""

HANDOVER_SPREAD = 0.05
"""m off the border a hand-over spot may lie when the border itself is taken: well
inside the band where ``DecideArmState`` (threshold 8 cm) gives a piece to the arm
whose box it is, with 3 cm for the estimate's error."""

HANDOVER_REACH = 0.15
"""m into the receiving arm's side a hand-over spot may lie when the band along the
border is taken (pieces lying on and around the middle line take it all: the first
hand-over then found no room); a spot that far must be reachable by both arms."""

PUT_BACKS = 2
"""Times a piece may be put back where it was found, for want of a hand-over spot,
before the hand-over fails: the pieces that block the border go first meanwhile."""


class HandOver(PlaceGenerator):
    """Dual-arm sorting (thesis §2.4.2): into the box when it is on ``side``'s side of
    the table, else down on the border for the other arm to take on (not final).

    The spot on the border is the nearest one clear of the pieces lying there; when the
    border is taken, the nearest clear spot within :data:`HANDOVER_SPREAD` of it, then
    up to :data:`HANDOVER_REACH` into the receiving arm's side where both arms reach;
    when that is taken too (pieces waiting all along the middle), the piece goes back
    where it was found, for later (at most :data:`PUT_BACKS` times): a demo should take
    the pieces that need no hand-over first, so that the border clears."""

    def __init__(self, boxes: BoxPlace, side: str, border: float = 0.0, x: float = 0.53) -> None:
        self.boxes, self.side, self.border, self.x = boxes, side, border, x
        self.put_backs: dict[int, int] = {}

    @staticmethod
    def spots_x(x: float) -> tuple[float, float]:
        """The distances from the robot (m) a hand-over spot lies between, for a table
        whose middle is ``x`` m from it."""
        return x - 0.05, x + 0.15

    def final(self, obj: PerceivedObject) -> bool:
        return self.boxes.arm_for(obj, self.border) in (self.side, None)

    def contacts(self, obj: PerceivedObject) -> list[str]:
        return self.boxes.contacts(obj) if self.final(obj) else []

    def holds(self, obj: PerceivedObject, position: np.ndarray) -> bool | None:
        return self.boxes.holds(obj, position) if self.final(obj) else None

    def fell_out(self, obj: PerceivedObject) -> None:
        if self.final(obj):
            self.boxes.fell_out(obj)

    def pose(self, obj: PerceivedObject) -> Pose:
        return self.pose_in(obj, None)

    def pose_in(self, obj: PerceivedObject, scene: PlanningScene | None) -> Pose:
        """As :meth:`pose`, and on the border at the nearest spot clear of the pieces
        lying in ``scene`` (the one found on the border, say)."""
        if self.final(obj):
            return self.boxes.pose(obj)
        # On the border, at the piece's own distance from the robot (where it was found
        # clear of other pieces), its long side across the border; but not nearer the
        # robot than 5 cm before the middle: an arm reaching the border there passes its
        # elbow by the head (measured: 14 cm nearer, no way down).
        lo, hi = self.spots_x(self.x)
        x0 = float(np.clip(obj.position[0], lo, hi))
        objects = list(scene.objects().values()) if scene is not None else []
        others = [o.pose.position[:2] for o in objects if not o.fixed and o.name != obj.name]
        # What stands on the table (posts, fixtures, box walls): footprints to keep the
        # piece and the open fingers off.
        standing = [
            corners(float(o.pose.position[0]), float(o.pose.position[1]), yaw_of(o.pose),
                    o.shape.size[0], o.shape.size[1])
            for o in objects
            if o.fixed and o.name != TABLE and isinstance(o.shape, Box)
        ]  # fmt: skip

        def clear(x: float, y: float) -> bool:
            if not all(np.linalg.norm(p - (x, y)) >= HANDOVER_CLEARANCE for p in others):
                return False
            rect = corners(x, y, 0.0, *DUPLO_SIZE[:2])  # as it goes down: yaw 0
            return not any(rects_overlap(rect, f, FINGER_ROOM) for f in standing)

        xs = np.arange(lo, hi + 1e-9, 0.01)

        def nearest_first(spot: tuple[float, float]) -> tuple[float, float]:
            return (round(abs(spot[1] - self.border), 3), abs(spot[0] - x0))

        # The border line first, then ever further off it.
        band = sorted(
            (
                (float(x), self.border + dy)
                for x in xs
                for dy in np.arange(-HANDOVER_SPREAD, HANDOVER_SPREAD + 1e-9, 0.01)
            ),
            key=nearest_first,
        )
        # The band taken: further into the other arm's side, where both arms reach.
        toward = 1.0 if self.side == "right" else -1.0
        beyond = sorted(
            (
                (float(x), self.border + toward * dy)
                for x in xs
                for dy in np.arange(HANDOVER_SPREAD + 0.01, HANDOVER_REACH + 1e-9, 0.01)
            ),
            key=nearest_first,
        )
        z = float(obj.position[2])
        for x, y in band + beyond:
            if not clear(x, y):
                continue
            if abs(y - self.border) > HANDOVER_SPREAD + 1e-9 and not self._both_reach(x, y, z):
                continue
            return Pose.from_rotation(np.array([x, y, z]), np.eye(3))
        # Nowhere: back where it was, for later, while pieces on the border go first.
        backs = self.put_backs.get(obj.marker_id, 0)
        if backs >= PUT_BACKS:
            raise PlanningFailed(
                f"no room on the border (y={self.border:.2f} m, x {lo:.2f}–{hi:.2f} m) to "
                f"put the {obj.colour} piece down for the other arm: pieces lie all along "
                f"it, and it was put back {backs} times already"
            )
        self.put_backs[obj.marker_id] = backs + 1
        log.warning(
            "no room on the border for the %s piece %d: putting it back where it was, for later",
            obj.colour,
            obj.marker_id,
        )
        return obj.pose

    @staticmethod
    def _both_reach(x: float, y: float, z: float) -> bool:
        """Whether both arms reach a piece lying at (x, y, z) from above, the gripper
        closing across the border (as :meth:`pose_in` turns it)."""
        return all(
            top_down_reach(s).reachable_from_above(x, y, z, np.pi / 2) for s in ("left", "right")
        )


class PutBack(PlaceGenerator):
    """Back where the piece was found, to be taken again later (not final): for a
    piece that cannot go where it belongs yet."""

    def pose(self, obj: PerceivedObject) -> Pose:
        return obj.pose

    def final(self, obj: PerceivedObject) -> bool:
        return False


class SpectrumPlace(PlaceGenerator):
    """Along the colour strip: each colour has a slot, the piece lies in it with its
    long side along the strip, and further pieces of a colour stack on the first
    (Duplo studs hold them)."""

    def __init__(
        self,
        y: float,
        x_from: float,
        x_to: float,
        colours: Sequence[str],
        table_z: float = TABLE_TOP_Z,
        width: float = 0.07,
    ) -> None:
        """Strip geometry in the base frame: its centre line at ``y``, from ``x_from``
        to ``x_to``, ``colours`` in order."""
        self.y, self.x_from, self.x_to = y, x_from, x_to
        self.colours = tuple(colours)
        self.table_z, self.width = table_z, width
        self._stacks = _Stacks()

    def pose(self, obj: PerceivedObject) -> Pose:
        if obj.colour not in self.colours:
            raise ConfigurationError(
                f"the strip has no slot for {obj.colour}; it has {self.colours}"
            )
        lo, slot = self._slot(obj.colour)
        if slot < obj.size[1] + 0.005:
            raise ConfigurationError(
                f"the strip's slots are {slot * 100:.1f} cm long, too short for a "
                f"{obj.size[1] * 100:.1f} cm piece: lengthen the strip"
            )
        x = lo + 0.5 * slot
        k = self._stacks.take_level(obj.colour)
        centre = np.array([x, self.y, self.table_z + (k + 0.5) * obj.size[2]])
        # The long side (the piece's y) along the strip: the fingers close across the
        # strip, away from the neighbouring slots (opened along the strip, a finger
        # hit the piece in the next slot).
        return Pose.from_rotation(centre, rz(-np.pi / 2))

    def holds(self, obj: PerceivedObject, position: np.ndarray) -> bool | None:
        """Whether the piece's centre lies in its colour's slot of the strip, with
        :data:`PLACE_SLACK`."""
        if obj.colour not in self.colours:
            return None
        lo, slot = self._slot(obj.colour)
        x, y = float(position[0]), float(position[1])
        return bool(
            lo - PLACE_SLACK <= x <= lo + slot + PLACE_SLACK
            and abs(y - self.y) <= self.width / 2 + PLACE_SLACK
        )

    def fell_out(self, obj: PerceivedObject) -> None:
        self._stacks.free_level(obj.colour)

    def _slot(self, colour: str) -> tuple[float, float]:
        """Where ``colour``'s slot starts along the strip (base x, m) and its length."""
        slot = (self.x_to - self.x_from) / len(self.colours)
        return self.x_from + self.colours.index(colour) * slot, slot
