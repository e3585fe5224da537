"""Whether a scenario makes sense: everything on the table and in the working
area, nothing overlapping, marker ids that encode their colours, every piece and
strip slot reachable from above by an arm of the scenario. Each failure names the
offending field (:class:`ScenarioError`)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from rapidbaxter.errors import ScenarioError, UnknownName
from rapidbaxter.model import SIDES, load_description
from rapidbaxter.model.reach import TopDownReach
from rapidbaxter.scenario.parts import (
    BOX_WALL,
    STRIP_SLOT,
    BoxSpec,
    ObstacleSpec,
    PieceSpec,
    TableSpec,
)
from rapidbaxter.scenario.realism import PROFILES
from rapidbaxter.workpieces import COLOUR_NAMES, DUPLO_SIZE, IDS_PER_COLOUR

if TYPE_CHECKING:
    from rapidbaxter.scenario.cell import Scenario


def corners(x: float, y: float, yaw: float, sx: float, sy: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    half = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) / 2
    return half @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def rects_overlap(a: np.ndarray, b: np.ndarray, gap: float) -> bool:
    """Separating-axis test of two rectangles (4×2 corner arrays), grown by ``gap``."""
    for poly in (a, b):
        for i in range(2):
            edge = poly[i + 1] - poly[i]
            axis = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = a @ axis, b @ axis
            if pa.max() + gap <= pb.min() or pb.max() + gap <= pa.min():
                return False
    return True


def piece_rect(p: PieceSpec) -> np.ndarray:
    return corners(p.x, p.y, p.yaw, DUPLO_SIZE[0], DUPLO_SIZE[1])


def box_rect(b: BoxSpec) -> np.ndarray:
    wall = 2 * BOX_WALL
    return corners(b.x, b.y, b.yaw, b.size[0] + wall, b.size[1] + wall)


def obstacle_rect(o: ObstacleSpec) -> np.ndarray:
    return corners(o.x, o.y, o.yaw, o.size[0], o.size[1])


@functools.cache
def top_down_reach(side: str) -> TopDownReach:
    """The arm's top-down reachability (one per side, built once)."""
    return TopDownReach(load_description(), side)


def reachable_by(table: TableSpec, x: float, y: float, yaw: float, arms: Sequence[str]) -> bool:
    """True if one of ``arms`` reaches a piece at (x, y, yaw) from above."""
    z = table.top_z + DUPLO_SIZE[2] / 2
    # The fingers close across the short side (the piece's x): the gripper's closing
    # axis (its y) must lie along it, which is a gripper yaw of piece yaw + π/2.
    g = yaw + math.pi / 2
    return any(top_down_reach(a).reachable_from_above(table.center_x + x, y, z, g) for a in arms)


def validate(s: Scenario) -> None:
    """Raise :class:`ScenarioError` naming the first malformed field of ``s``."""
    if s.realism not in PROFILES:
        raise ScenarioError(
            "realism", str(UnknownName("realism profile", s.realism, list(PROFILES)))
        )
    if not s.arms:
        raise ScenarioError("arms", "name at least one arm (left, right)")
    for i, arm in enumerate(s.arms):
        if arm not in SIDES:
            raise ScenarioError(f"arms[{i}]", str(UnknownName("arm", arm, SIDES)))
    t = s.table
    if not (t.work_area[0] <= t.size[0] and t.work_area[1] <= t.size[1]):
        raise ScenarioError("table.work_area", "the working area must fit on the table")
    # The table-top rectangle in table-frame coordinates.
    tx0, tx1 = t.near_edge - t.center_x, t.near_edge - t.center_x + t.size[0]
    ty = t.size[1] / 2
    wx, wy = t.work_area[0] / 2, t.work_area[1] / 2
    if tx0 > -wx:
        raise ScenarioError("table.near_edge", "the working area starts before the table does")

    seen_ids: dict[int, int] = {}
    rects: list[tuple[str, np.ndarray]] = []
    for i, p in enumerate(s.pieces):
        where = f"pieces[{i}]"
        if p.color not in COLOUR_NAMES:
            raise ScenarioError(f"{where}.color", str(UnknownName("colour", p.color, COLOUR_NAMES)))
        for name in ("x", "y", "yaw"):
            if not math.isfinite(getattr(p, name)):
                raise ScenarioError(f"{where}.{name}", "must be a finite number")
        rect = piece_rect(p)
        if (np.abs(rect[:, 0]) > wx + 1e-9).any() or (np.abs(rect[:, 1]) > wy + 1e-9).any():
            raise ScenarioError(
                where,
                f"piece at x={p.x:.3f}, y={p.y:.3f} m lies (partly) off the "
                f"{t.work_area[0]:.2f} × {t.work_area[1]:.2f} m working area "
                f"(|x| ≤ {wx:.3f}, |y| ≤ {wy:.3f} in the table frame)",
            )
        if p.marker is not None:
            if p.marker in seen_ids:
                raise ScenarioError(
                    f"{where}.marker",
                    f"marker id {p.marker} is already used by pieces[{seen_ids[p.marker]}]",
                )
            if p.marker // IDS_PER_COLOUR != COLOUR_NAMES.index(p.color):
                raise ScenarioError(
                    f"{where}.marker",
                    f"marker id {p.marker} does not encode '{p.color}' "
                    f"(ids {IDS_PER_COLOUR * COLOUR_NAMES.index(p.color)}–"
                    f"{IDS_PER_COLOUR * COLOUR_NAMES.index(p.color) + IDS_PER_COLOUR - 1})",
                )
            seen_ids[p.marker] = i
        for other, orect in rects:
            if rects_overlap(rect, orect, 0.0):
                raise ScenarioError(where, f"overlaps {other}; move one of them")
        rects.append((where, rect))
    for i, b in enumerate(s.boxes):
        where = f"boxes[{i}]"
        if b.color not in COLOUR_NAMES:
            raise ScenarioError(f"{where}.color", str(UnknownName("colour", b.color, COLOUR_NAMES)))
        _place_on_table(where, "box", box_rect(b), (tx0, tx1, ty), rects)
    for i, o in enumerate(s.obstacles):
        where = f"obstacles[{i}]"
        if min(o.size) <= 0 or not all(math.isfinite(v) for v in (o.x, o.y, o.yaw, *o.size)):
            raise ScenarioError(where, "give a finite position and a size > 0 in every direction")
        _place_on_table(where, "obstacle", obstacle_rect(o), (tx0, tx1, ty), rects)
    if s.strip is not None:
        st = s.strip
        if st.x_to - st.x_from < STRIP_SLOT * len(st.colors):
            raise ScenarioError(
                "strip",
                f"too short: give every colour at least {STRIP_SLOT * 100:.1f} cm "
                "(a piece lies along it, with room beside it)",
            )
        for i, c in enumerate(st.colors):
            if c not in COLOUR_NAMES:
                raise ScenarioError(
                    f"strip.colors[{i}]", str(UnknownName("colour", c, COLOUR_NAMES))
                )
        if st.x_from < tx0 or st.x_to > tx1 or abs(st.y) + st.width / 2 > ty:
            raise ScenarioError("strip", "the colour strip lies (partly) off the table")
        strip_rect = corners((st.x_from + st.x_to) / 2, st.y, 0.0, st.x_to - st.x_from, st.width)
        for other, orect in rects:
            if rects_overlap(strip_rect, orect, 0.0):
                raise ScenarioError("strip", f"overlaps {other}; move one of them")
        slot = (st.x_to - st.x_from) / len(st.colors)
        for i, c in enumerate(st.colors):
            x = st.x_from + (i + 0.5) * slot
            # A piece lies in its slot along the strip (yaw -π/2, as SpectrumPlace puts it).
            if not reachable_by(t, x, st.y, -math.pi / 2, s.arms):
                raise ScenarioError(
                    "strip",
                    f"no arm of {list(s.arms)} reaches the {c} slot at x={x:.3f}, "
                    f"y={st.y:.3f} m from above; shorten the strip or move it nearer",
                )
    for i, p in enumerate(s.pieces):
        if not reachable_by(t, p.x, p.y, p.yaw, s.arms):
            raise ScenarioError(
                f"pieces[{i}]",
                f"no arm of {list(s.arms)} can reach the piece at x={p.x:.3f}, y={p.y:.3f} m "
                "from above; move it nearer the robot or add the other arm to 'arms'",
            )


def _place_on_table(
    where: str,
    what: str,
    rect: np.ndarray,
    bounds: tuple[float, float, float],
    rects: list[tuple[str, np.ndarray]],
) -> None:
    """Check that ``rect`` lies on the table and overlaps nothing in ``rects``; add it."""
    x0, x1, ty = bounds
    if (rect[:, 0] < x0).any() or (rect[:, 0] > x1).any() or (np.abs(rect[:, 1]) > ty).any():
        raise ScenarioError(where, f"{what} lies (partly) off the table")
    for other, orect in rects:
        if rects_overlap(rect, orect, 0.0):
            raise ScenarioError(where, f"overlaps {other}; move one of them")
    rects.append((where, rect))
