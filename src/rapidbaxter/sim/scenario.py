"""Workcell scenarios as data: a YAML file or the equivalent frozen dataclasses.

A scenario names the table, the pieces (explicit, or ``random`` with a seed), the
boxes, the colour strip, the arms the demo uses and a realism profile. Positions are
in the *table frame*: origin at the centre of the working area on the table top,
axes parallel to Baxter's ``base`` frame (x away from the robot, y to its left).

Loading validates everything and names the offending field: an unknown colour, a
piece off the working area, overlapping pieces, a duplicate marker id, a piece no
arm of the scenario can reach from above.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rapidbaxter.errors import ScenarioError, UnknownName
from rapidbaxter.model import SIDES, load_description
from rapidbaxter.model.reach import TopDownReach
from rapidbaxter.sim.realism import PROFILES
from rapidbaxter.workpieces import (
    COLOUR_NAMES,
    DUPLO_SIZE,
    IDS_PER_COLOUR,
    colour_of_marker,
    marker_id,
)

# Gap kept free around a randomly placed piece so the open gripper (57.7 mm between
# the pads, 6.5 mm pads) fits beside it when closing across its short side.
RANDOM_PIECE_CLEARANCE = 0.04


@dataclass(frozen=True)
class TableSpec:
    """The table.

    Attributes:
        top_z: height of the table top in the ``base`` frame, m (DESIGN.md: ≈ -0.19).
        center_x: x of the working area's centre in the ``base`` frame, m.
        work_area: (depth, width) of the working area where pieces lie, m.
        size: (depth, width) of the whole table top, m; it starts ``near_edge`` m in
            front of the base frame.
        near_edge: x of the table edge nearest the robot in the ``base`` frame, m
            (clear of the pedestal's collision hull, which is 0.215 m deep there).
    """

    top_z: float = -0.19
    center_x: float = 0.53
    work_area: tuple[float, float] = (0.60, 0.60)
    size: tuple[float, float] = (0.75, 1.40)
    near_edge: float = 0.23


@dataclass(frozen=True)
class PieceSpec:
    """A piece on the table. Attributes: colour; x, y (m) and yaw (rad) in the table
    frame (yaw 0: long side along y); marker id (None: next free id of its colour)."""

    color: str
    x: float
    y: float
    yaw: float = 0.0
    marker: int | None = None


@dataclass(frozen=True)
class RandomPieces:
    """``count`` pieces of ``colors`` (cycled) at random non-overlapping reachable spots."""

    count: int
    colors: tuple[str, ...] = COLOUR_NAMES
    seed: int = 0


@dataclass(frozen=True)
class BoxSpec:
    """An open box. Attributes: colour it collects; x, y (m) and yaw (rad) of its centre
    in the table frame; inner (depth, width, height) in m."""

    color: str
    x: float
    y: float
    yaw: float = 0.0
    size: tuple[float, float, float] = (0.10, 0.12, 0.05)


@dataclass(frozen=True)
class ObstacleSpec:
    """A fixed block standing on the table (a post, a fixture) for the arms to avoid.
    Attributes: x, y (m) and yaw (rad) of its centre in the table frame; size (depth,
    width, height) in m."""

    x: float
    y: float
    yaw: float = 0.0
    size: tuple[float, float, float] = (0.04, 0.04, 0.25)


@dataclass(frozen=True)
class DecoySpec:
    """A printed marker lying flat on the table that marks no piece (a perception test:
    it must not become an object). Attributes: x, y (m), yaw (rad) in the table frame;
    marker: an ArUco id no piece uses (60 and above)."""

    x: float
    y: float
    marker: int
    yaw: float = 0.0


# m per colour: a 2×4 piece (6.4 cm) and more than the planning padding of it and of its
# neighbour (2 × 1 cm) between them.
STRIP_SLOT = 0.085


@dataclass(frozen=True)
class StripSpec:
    """The colour-spectrum strip: a row of coloured slots along one side of the table.

    Attributes: y of its centre line, x_from/x_to of its ends (m, table frame), width
    (m) and the colours in spectrum order.
    """

    y: float = 0.36
    x_from: float = -0.21
    x_to: float = 0.32
    width: float = 0.07
    colors: tuple[str, ...] = COLOUR_NAMES


@dataclass(frozen=True)
class Scenario:
    """A workcell. ``pieces`` is always resolved (random pieces already placed)."""

    name: str = "custom"
    table: TableSpec = field(default_factory=TableSpec)
    pieces: tuple[PieceSpec, ...] = ()
    boxes: tuple[BoxSpec, ...] = ()
    strip: StripSpec | None = None
    obstacles: tuple[ObstacleSpec, ...] = ()
    decoys: tuple[DecoySpec, ...] = ()
    arms: tuple[str, ...] = SIDES
    realism: str = "realistic"
    random: RandomPieces | None = None

    def __post_init__(self) -> None:
        validate(self)

    def table_to_base(self, x: float, y: float, z: float = 0.0) -> tuple[float, float, float]:
        """A table-frame point in the ``base`` (world) frame."""
        return (self.table.center_x + x, y, self.table.top_z + z)


# ---------------------------------------------------------------- geometry checks


def _corners(x: float, y: float, yaw: float, sx: float, sy: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    half = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) / 2
    return half @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def _rects_overlap(a: np.ndarray, b: np.ndarray, gap: float) -> bool:
    """Separating-axis test of two rectangles (4×2 corner arrays), grown by ``gap``."""
    for poly in (a, b):
        for i in range(2):
            edge = poly[i + 1] - poly[i]
            axis = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = a @ axis, b @ axis
            if pa.max() + gap <= pb.min() or pb.max() + gap <= pa.min():
                return False
    return True


def _piece_rect(p: PieceSpec) -> np.ndarray:
    return _corners(p.x, p.y, p.yaw, DUPLO_SIZE[0], DUPLO_SIZE[1])


def _box_rect(b: BoxSpec) -> np.ndarray:
    wall = 2 * BOX_WALL
    return _corners(b.x, b.y, b.yaw, b.size[0] + wall, b.size[1] + wall)


BOX_WALL = 0.005  # box wall thickness, m


def _obstacle_rect(o: ObstacleSpec) -> np.ndarray:
    return _corners(o.x, o.y, o.yaw, o.size[0], o.size[1])


@functools.cache
def _reach(side: str) -> TopDownReach:
    return TopDownReach(load_description(), side)


def reachable_by(table: TableSpec, x: float, y: float, yaw: float, arms: Sequence[str]) -> bool:
    """True if one of ``arms`` reaches a piece at (x, y, yaw) from above."""
    z = table.top_z + DUPLO_SIZE[2] / 2
    # The fingers close across the short side (the piece's x): the gripper's closing
    # axis (its y) must lie along it, which is a gripper yaw of piece yaw + π/2.
    g = yaw + math.pi / 2
    return any(_reach(a).reachable_from_above(table.center_x + x, y, z, g) for a in arms)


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
        rect = _piece_rect(p)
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
            if _rects_overlap(rect, orect, 0.0):
                raise ScenarioError(where, f"overlaps {other}; move one of them")
        rects.append((where, rect))
    for i, b in enumerate(s.boxes):
        where = f"boxes[{i}]"
        if b.color not in COLOUR_NAMES:
            raise ScenarioError(f"{where}.color", str(UnknownName("colour", b.color, COLOUR_NAMES)))
        _place_on_table(where, "box", _box_rect(b), (tx0, tx1, ty), rects)
    for i, o in enumerate(s.obstacles):
        where = f"obstacles[{i}]"
        if min(o.size) <= 0 or not all(math.isfinite(v) for v in (o.x, o.y, o.yaw, *o.size)):
            raise ScenarioError(where, "give a finite position and a size > 0 in every direction")
        _place_on_table(where, "obstacle", _obstacle_rect(o), (tx0, tx1, ty), rects)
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
        strip_rect = _corners((st.x_from + st.x_to) / 2, st.y, 0.0, st.x_to - st.x_from, st.width)
        for other, orect in rects:
            if _rects_overlap(strip_rect, orect, 0.0):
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
        if _rects_overlap(rect, orect, 0.0):
            raise ScenarioError(where, f"overlaps {other}; move one of them")
    rects.append((where, rect))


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
        rect = _piece_rect(cand)
        if any(_rects_overlap(rect, _piece_rect(p), RANDOM_PIECE_CLEARANCE) for p in placed):
            continue
        if any(_rects_overlap(rect, _obstacle_rect(o), RANDOM_PIECE_CLEARANCE) for o in obstacles):
            continue
        # Each arm works its own side in the demos: a random piece is for the arm on
        # its side (where there is one), not for one reaching across past the body.
        own = [a for a in arms if (a == "left") == (cand.y > 0)] or list(arms)
        if not reachable_by(table, cand.x, cand.y, cand.yaw, own):
            continue
        placed.append(cand)
        out.append(cand)
    return assign_markers([*fixed, *out])


# ---------------------------------------------------------------- YAML


def _take(data: Mapping[str, Any], where: str, allowed: Sequence[str]) -> dict[str, Any]:
    if not isinstance(data, Mapping):
        raise ScenarioError(where or "<root>", f"expected a mapping, got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            raise ScenarioError(
                f"{where}.{key}" if where else str(key),
                f"unknown field; expected one of: {', '.join(allowed)}",
            )
    return dict(data)


def _build(cls: type, data: Any, where: str) -> Any:
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = _take(data, where, names)
    types = {f.name: f.type for f in dataclasses.fields(cls)}
    for key, value in list(kwargs.items()):
        t = str(types[key])
        path = f"{where}.{key}" if where else key
        try:
            if t.startswith("tuple"):
                if not isinstance(value, list | tuple):
                    raise TypeError
                kwargs[key] = tuple(float(v) if "float" in t else v for v in value)
            elif t == "float":
                kwargs[key] = float(value)
            elif t.startswith("int"):
                if value is not None and (isinstance(value, bool) or int(value) != value):
                    raise TypeError
                kwargs[key] = None if value is None else int(value)
            elif t == "str" and not isinstance(value, str):
                raise TypeError
        except (TypeError, ValueError):
            raise ScenarioError(path, f"expected {t}, got {value!r}") from None
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ScenarioError(where, f"missing field ({exc})") from None


def scenario_from_dict(
    data: Mapping[str, Any], *, seed: int | None = None, count: int | None = None
) -> Scenario:
    """Build and validate a scenario from parsed YAML. ``seed`` overrides the random
    seed, ``count`` the number of random pieces."""
    d = _take(
        data,
        "",
        ["name", "table", "pieces", "boxes", "strip", "obstacles", "decoys", "arms", "realism"],
    )
    table = _build(TableSpec, d.get("table") or {}, "table")
    arms = tuple(d.get("arms", SIDES))
    pieces_data = d.get("pieces", [])
    random: RandomPieces | None = None
    explicit: list[PieceSpec] = []
    if isinstance(pieces_data, Mapping):
        pd = _take(pieces_data, "pieces", ["random", "fixed"])
        random = _build(RandomPieces, pd["random"], "pieces.random") if "random" in pd else None
        pieces_data = pd.get("fixed", [])
    if not isinstance(pieces_data, list):
        raise ScenarioError("pieces", "expected a list of pieces or a mapping with 'random'")
    explicit = [_build(PieceSpec, p, f"pieces[{i}]") for i, p in enumerate(pieces_data)]
    for i, p in enumerate(explicit):
        if p.color not in COLOUR_NAMES:
            raise ScenarioError(
                f"pieces[{i}].color", str(UnknownName("colour", p.color, COLOUR_NAMES))
            )
    if random is not None and seed is not None:
        random = dataclasses.replace(random, seed=seed)
    if count is not None:
        if random is None:
            raise ScenarioError(
                "pieces", "this scenario places its pieces by hand: there is no count to change"
            )
        random = dataclasses.replace(random, count=count)
    obstacles = tuple(
        _build(ObstacleSpec, o, f"obstacles[{i}]") for i, o in enumerate(d.get("obstacles") or [])
    )
    decoys = tuple(
        _build(DecoySpec, o, f"decoys[{i}]") for i, o in enumerate(d.get("decoys") or [])
    )
    for i, dc in enumerate(decoys):
        if colour_of_marker(dc.marker) is not None or not 0 <= dc.marker < 100:
            raise ScenarioError(
                f"decoys[{i}].marker",
                f"{dc.marker} is a piece's id or outside DICT_4X4_100; use 60–99",
            )
    # Random pieces keep clear of the decoys as of obstacles (a label's footprint).
    clear = (*obstacles, *(ObstacleSpec(dc.x, dc.y, dc.yaw, (0.03, 0.03, 0.001)) for dc in decoys))
    pieces = (
        place_random(random, table, arms, fixed=explicit, obstacles=clear)
        if random is not None
        else assign_markers(explicit)
    )
    boxes = tuple(_build(BoxSpec, b, f"boxes[{i}]") for i, b in enumerate(d.get("boxes") or []))
    strip_data = d.get("strip")
    strip = _build(StripSpec, strip_data, "strip") if strip_data is not None else None
    return Scenario(
        name=str(d.get("name", "custom")),
        table=table,
        pieces=pieces,
        boxes=boxes,
        strip=strip,
        obstacles=obstacles,
        decoys=decoys,
        arms=arms,
        realism=str(d.get("realism", "realistic")),
        random=random,
    )


def builtin_scenario_dir() -> Path:
    """Where the shipped scenarios are: inside the wheel, or ``scenarios/`` of a checkout."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "scenarios", here.parent.parent / "scenarios"):
        if candidate.is_dir():
            return candidate
    raise ScenarioError("scenario", "the shipped scenarios were not found with the package")


def builtin_scenarios() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in builtin_scenario_dir().glob("*.yaml")))


def load_scenario(
    path_or_name: str | Path, *, seed: int | None = None, pieces: int | None = None
) -> Scenario:
    """Load a scenario from a YAML file, or a shipped one by name (``rainbow``)."""
    path = Path(path_or_name)
    if not path.suffix and not path.exists():
        path = builtin_scenario_dir() / f"{path_or_name}.yaml"
        if not path.is_file():
            raise ScenarioError(
                "scenario",
                f"no scenario file '{path_or_name}'; shipped ones: {', '.join(builtin_scenarios())}",
            )
    if not path.is_file():
        raise ScenarioError("scenario", f"no such file: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError("scenario", f"{path} is not valid YAML: {exc}") from None
    if data is None:
        data = {}
    data.setdefault("name", path.stem)
    return scenario_from_dict(data, seed=seed, count=pieces)
