"""Where the pieces go: marker ids for pieces that name none, and the seeded random
placement of ``random`` pieces (clear of one another, reachable)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from rapidbaxter.errors import ScenarioError, UnknownName
from rapidbaxter.scenario.checks import (
    corners,
    obstacle_rect,
    piece_rect,
    reachable_by,
    rects_overlap,
)
from rapidbaxter.scenario.parts import (
    RANDOM_PIECE_CLEARANCE,
    ObstacleSpec,
    PieceSpec,
    RandomPieces,
    TableSpec,
)
from rapidbaxter.workpieces import COLOUR_NAMES, DUPLO_SIZE, marker_id


def assign_markers(pieces: Sequence[PieceSpec]) -> tuple[PieceSpec, ...]:
    """Give every piece without a marker the next free id of its colour."""
    used = {p.marker for p in pieces if p.marker is not None}
    counters = dict.fromkeys(COLOUR_NAMES, 0)
    out = []
    for p in pieces:
        if p.marker is None and p.color in counters:
            while True:
                mid = marker_id(p.color, counters[p.color])  # raises past 10 of a colour
                counters[p.color] += 1
                if mid not in used:
                    break
            used.add(mid)
            p = dataclasses.replace(p, marker=mid)
        out.append(p)
    return tuple(out)


LAYOUTS = ("random", "crowded", "cross", "centre", "edge", "rotated")
"""The families random pieces are placed by (``pieces.random.layout``, ``--layout``):

- ``random``: anywhere in the working area, clear of one another by
  :data:`RANDOM_PIECE_CLEARANCE`, turned up to ±90°;
- ``crowded``: up to :data:`CROWDED_MAX` pieces packed into a patch of the table, a
  :data:`CROWDED_GAP` apart (a few centimetres between centres), in an order in which
  each can be taken once the ones before it are gone (no two block each other's
  fingers both ways round);
- ``cross``: :data:`CROSS_SHARE` of the pieces on the side of the table away from
  where their colour goes (their box or strip slot);
- ``centre``: on and around the middle line (y = 0, where the arms' sides meet);
- ``edge``: at the reach boundary (a piece :data:`EDGE_STEP` further from the robot
  could not be reached);
- ``rotated``: anywhere, turned by any angle (the marker upside down too).

What a fair's visitors do with the pieces, seeded like everything else."""

CROWDED_MAX = 12
CROWDED_GAP = 0.015
"""m between crowded pieces' sides (centres about 5 cm apart across their short sides)."""
CROWDED_PATCH = 0.20
"""m: the side of the square patch crowded pieces start packed into (grown by 5 cm
while they do not fit)."""
FINGER_REACH = 0.028
"""m beyond the long side of the piece they are centred on that the open fingers'
collision boxes reach (the URDF's, which the simulator collides): 13 mm of the 57.7 mm
opening, then the finger's 13.5 mm box, set a little outward (measured on the planner's
geometry: 27.5 mm, tests/test_layouts.py)."""
FINGER_ROOM = FINGER_REACH + 0.005 + 0.002
"""m beside a piece's long sides that the closing fingers need: :data:`FINGER_REACH`,
the 5 mm the approach keeps from a neighbour
(:data:`~rapidbaxter.manipulation.grasp.APPROACH_PADDING`) and 2 mm for the
neighbour's estimate. (Until 3949b70: 25 mm, from a 6.5 mm pad the fingers are not:
pieces the layout called takeable in turn blocked one another in truth.)"""
FINGER_WIDTH = 0.03
"""m along the piece's long side that a finger covers (its pad, with margin)."""
CROSS_SHARE = 0.8
CENTRE_BAND = 0.08
"""m either side of the middle line that ``centre`` pieces lie within (their centres)."""
EDGE_STEP = 0.05


def place_random(
    rnd: RandomPieces,
    table: TableSpec,
    arms: Sequence[str],
    fixed: Sequence[PieceSpec],
    obstacles: Sequence[ObstacleSpec] = (),
    destinations: Mapping[str, float] | None = None,
) -> tuple[PieceSpec, ...]:
    """Place ``rnd.count`` pieces by the family ``rnd.layout`` (seeded), clear of one
    another, of ``fixed`` and of ``obstacles``, each reachable by one of ``arms``.
    ``destinations``: colour → the y (table frame) where its pieces go (a box, a strip
    slot), for the ``cross`` family."""
    for i, c in enumerate(rnd.colors):
        if c not in COLOUR_NAMES:
            raise ScenarioError(
                f"pieces.random.colors[{i}]", str(UnknownName("colour", c, COLOUR_NAMES))
            )
    if rnd.count < 0:
        raise ScenarioError("pieces.random.count", "must be zero or more")
    if not rnd.colors and rnd.count:
        raise ScenarioError("pieces.random.colors", "name at least one colour")
    if rnd.layout not in LAYOUTS:
        raise ScenarioError("pieces.random.layout", str(UnknownName("layout", rnd.layout, LAYOUTS)))
    rng = np.random.default_rng(rnd.seed)
    margin = math.hypot(DUPLO_SIZE[0], DUPLO_SIZE[1]) / 2
    wx, wy = table.work_area[0] / 2 - margin, table.work_area[1] / 2 - margin
    layout = rnd.layout
    count = rnd.count
    gap = RANDOM_PIECE_CLEARANCE
    patch = (-wx, wx, -wy, wy)
    if layout == "crowded":
        count = int(rng.integers(count, max(count, CROWDED_MAX) + 1))
        gap = CROWDED_GAP
        patch = _patch(rng, CROWDED_PATCH, wx, wy)
    # Which pieces of a cross layout lie away from where they go (drawn once each).
    away = rng.uniform(size=count) < CROSS_SHARE if layout == "cross" else np.zeros(count, bool)
    placed: list[PieceSpec] = list(fixed)
    out: list[PieceSpec] = []
    attempts = 0
    while len(out) < count:
        attempts += 1
        if layout == "crowded" and attempts % 400 == 0:  # no room left in the patch
            x0, x1, y0, y1 = patch
            patch = (max(x0 - 0.025, -wx), min(x1 + 0.025, wx),
                     max(y0 - 0.025, -wy), min(y1 + 0.025, wy))  # fmt: skip
        if attempts > 300 * max(count, 1):
            raise ScenarioError(
                "pieces.random.count",
                f"could place only {len(out)} of {count} pieces of the {layout!r} layout clear "
                "of one another and reachable; ask for fewer pieces",
            )
        colour = rnd.colors[len(out) % len(rnd.colors)]
        goal = (destinations or {}).get(colour) if away[len(out)] else None
        x, y, yaw = _draw(rng, layout, patch, wx, wy, goal)
        cand = PieceSpec(color=colour, x=x, y=y, yaw=yaw)
        rect = piece_rect(cand)
        if any(rects_overlap(rect, piece_rect(p), gap) for p in placed):
            continue
        if any(rects_overlap(rect, obstacle_rect(o), RANDOM_PIECE_CLEARANCE) for o in obstacles):
            continue
        # Each arm works its own side in the demos: a random piece is for the arm on
        # its side (where there is one), not for one reaching across past the body.
        own = [a for a in arms if (a == "left") == (cand.y > 0)] or list(arms)
        if not reachable_by(table, cand.x, cand.y, cand.yaw, own):
            continue
        if layout == "edge" and _reachable_further(table, cand, own, wx, wy):
            continue
        if layout == "crowded" and _deadlocked([*out, cand]):
            continue
        placed.append(cand)
        out.append(cand)
    return assign_markers([*fixed, *out])


def _patch(
    rng: np.random.Generator, side: float, wx: float, wy: float
) -> tuple[float, float, float, float]:
    """A square patch of ``side`` (x0, x1, y0, y1) inside the working area, seeded."""
    hx, hy = min(side / 2, wx), min(side / 2, wy)
    cx, cy = float(rng.uniform(-wx + hx, wx - hx)), float(rng.uniform(-wy + hy, wy - hy))
    return (cx - hx, cx + hx, cy - hy, cy + hy)


def _draw(
    rng: np.random.Generator,
    layout: str,
    patch: tuple[float, float, float, float],
    wx: float,
    wy: float,
    away_from: float | None,
) -> tuple[float, float, float]:
    """A candidate (x, y, yaw) of the family; on the side of the table away from the
    y ``away_from`` when there is one."""
    x0, x1, y0, y1 = patch
    x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
    yaw = float(rng.uniform(-math.pi / 2, math.pi / 2))
    if layout == "rotated":
        yaw = float(rng.uniform(-math.pi, math.pi))
    elif layout == "centre":
        y = float(rng.uniform(-CENTRE_BAND, CENTRE_BAND))
    if away_from is not None:
        y = -math.copysign(1.0, away_from) * float(rng.uniform(0.0, wy))
    return x, y, yaw


def _reachable_further(
    table: TableSpec, p: PieceSpec, arms: Sequence[str], wx: float, wy: float
) -> bool:
    """Whether the piece, moved :data:`EDGE_STEP` further from the robot, is still
    reachable on the working area (then it is not at the reach boundary)."""
    bx, by = table.center_x + p.x, p.y
    r = math.hypot(bx, by)
    x = (bx * (r + EDGE_STEP) / r) - table.center_x
    y = by * (r + EDGE_STEP) / r
    if abs(x) > wx or abs(y) > wy:
        return False  # the working area ends first: the piece is at its edge, not the reach's
    return reachable_by(table, x, y, p.yaw, arms)


def finger_zone(x: float, y: float, yaw: float, room: float = FINGER_ROOM) -> np.ndarray:
    """Where the fingers closing from above on a piece at (x, y, yaw) go: ``room``
    beyond each long side, :data:`FINGER_WIDTH` along it (corners, as
    :func:`~rapidbaxter.scenario.checks.corners`)."""
    return corners(x, y, yaw, DUPLO_SIZE[0] + 2 * room, FINGER_WIDTH)


def _blocks(a: PieceSpec, b: PieceSpec) -> bool:
    """Whether ``b`` lies where the fingers closing on ``a`` go."""
    return rects_overlap(finger_zone(a.x, a.y, a.yaw), piece_rect(b), 0.0)


def _deadlocked(pieces: Sequence[PieceSpec]) -> bool:
    """Whether no order takes the pieces one by one, each with its fingers' room free
    of the pieces still there (a cycle of pieces blocking one another)."""
    left = list(range(len(pieces)))
    while left:
        free = [i for i in left if not any(_blocks(pieces[i], pieces[j]) for j in left if j != i)]
        if not free:
            return True
        left = [i for i in left if i not in free]
    return False
