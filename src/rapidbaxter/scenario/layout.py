"""Where the pieces go: marker ids for pieces that name none, and the seeded random
placement of ``random`` pieces (clear of one another, reachable)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from rapidbaxter.errors import ScenarioError, UnknownName
from rapidbaxter.scenario.checks import (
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


def place_random(
    rnd: RandomPieces,
    table: TableSpec,
    arms: Sequence[str],
    fixed: Sequence[PieceSpec],
    obstacles: Sequence[ObstacleSpec] = (),
) -> tuple[PieceSpec, ...]:
    """Place ``rnd.count`` pieces uniformly at random (seeded), clear of one another, of
    ``fixed`` and of ``obstacles`` by :data:`RANDOM_PIECE_CLEARANCE` (room for the
    fingers), each reachable by one of ``arms``."""
    for i, c in enumerate(rnd.colors):
        if c not in COLOUR_NAMES:
            raise ScenarioError(
                f"pieces.random.colors[{i}]", str(UnknownName("colour", c, COLOUR_NAMES))
            )
    if rnd.count < 0:
        raise ScenarioError("pieces.random.count", "must be zero or more")
    if not rnd.colors and rnd.count:
        raise ScenarioError("pieces.random.colors", "name at least one colour")
    rng = np.random.default_rng(rnd.seed)
    margin = math.hypot(DUPLO_SIZE[0], DUPLO_SIZE[1]) / 2
    wx, wy = table.work_area[0] / 2 - margin, table.work_area[1] / 2 - margin
    placed: list[PieceSpec] = list(fixed)
    out: list[PieceSpec] = []
    attempts = 0
    while len(out) < rnd.count:
        attempts += 1
        if attempts > 300 * max(rnd.count, 1):
            raise ScenarioError(
                "pieces.random.count",
                f"could place only {len(out)} of {rnd.count} pieces clear of one another and "
                "reachable; ask for fewer pieces",
            )
        cand = PieceSpec(
            color=rnd.colors[len(out) % len(rnd.colors)],
            x=float(rng.uniform(-wx, wx)),
            y=float(rng.uniform(-wy, wy)),
            yaw=float(rng.uniform(-math.pi / 2, math.pi / 2)),
        )
        rect = piece_rect(cand)
        if any(rects_overlap(rect, piece_rect(p), RANDOM_PIECE_CLEARANCE) for p in placed):
            continue
        if any(rects_overlap(rect, obstacle_rect(o), RANDOM_PIECE_CLEARANCE) for o in obstacles):
            continue
        # Each arm works its own side in the demos: a random piece is for the arm on
        # its side (where there is one), not for one reaching across past the body.
        own = [a for a in arms if (a == "left") == (cand.y > 0)] or list(arms)
        if not reachable_by(table, cand.x, cand.y, cand.yaw, own):
            continue
        placed.append(cand)
        out.append(cand)
    return assign_markers([*fixed, *out])
