"""The parts of a workcell scenario, as frozen dataclasses: the table, the pieces
(explicit, or ``random`` with a seed), the boxes, the colour strip, obstacles and
decoy markers. Positions are in the *table frame*: origin at the centre of the
working area on the table top, axes parallel to Baxter's ``base`` frame (x away
from the robot, y to its left)."""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import ConfigDict, StrictInt

from rapidbaxter.workpieces import COLOUR_NAMES

# How a scenario file's section becomes a part (pydantic): a field the part does not
# have is an error, not ignored.
_FILE_FIELDS = ConfigDict(extra="forbid")

BOX_WALL = 0.005  # box wall thickness, m

TABLE_TOP_Z = -0.19
"""m: the table top's height in the ``base`` frame (DESIGN.md: ≈ -0.19), the default of
every scenario's table; code that needs the table of the cell at hand reads it from
the scenario or the robot's workcell."""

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

    __pydantic_config__ = _FILE_FIELDS

    top_z: float = TABLE_TOP_Z
    center_x: float = 0.53
    work_area: tuple[float, float] = (0.60, 0.60)
    size: tuple[float, float] = (0.75, 1.40)
    near_edge: float = 0.23


@dataclass(frozen=True)
class PieceSpec:
    """A piece on the table. Attributes: colour; x, y (m) and yaw (rad) in the table
    frame (yaw 0: long side along y); marker id (None: next free id of its colour)."""

    __pydantic_config__ = _FILE_FIELDS

    color: str
    x: float
    y: float
    yaw: float = 0.0
    marker: StrictInt | None = None


@dataclass(frozen=True)
class RandomPieces:
    """``count`` pieces of ``colors`` (cycled) at random non-overlapping reachable
    spots, placed by the family ``layout`` (``scenario.layout.LAYOUTS``: ``random``,
    ``crowded``, ``cross``, ``centre``, ``edge``, ``rotated``)."""

    __pydantic_config__ = _FILE_FIELDS

    count: StrictInt
    colors: tuple[str, ...] = COLOUR_NAMES
    seed: StrictInt = 0
    layout: str = "random"


@dataclass(frozen=True)
class BoxSpec:
    """An open box. Attributes: colour it collects; x, y (m) and yaw (rad) of its centre
    in the table frame; inner (depth, width, height) in m."""

    __pydantic_config__ = _FILE_FIELDS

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

    __pydantic_config__ = _FILE_FIELDS

    x: float
    y: float
    yaw: float = 0.0
    size: tuple[float, float, float] = (0.04, 0.04, 0.25)


@dataclass(frozen=True)
class DecoySpec:
    """A printed marker lying flat on the table that marks no piece (a perception test:
    it must not become an object). Attributes: x, y (m), yaw (rad) in the table frame;
    marker: an ArUco id no piece uses (60 and above)."""

    __pydantic_config__ = _FILE_FIELDS

    x: float
    y: float
    marker: StrictInt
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

    __pydantic_config__ = _FILE_FIELDS

    y: float = 0.36
    x_from: float = -0.21
    x_to: float = 0.32
    width: float = 0.07
    colors: tuple[str, ...] = COLOUR_NAMES
