"""The fixed parts of a scenario's workcell as boxes: the table top and legs, the
walls of each box, the obstacles. One home for their geometry: the simulator builds
its bodies from these numbers, and a robot's backend plans around
:func:`fixed_objects` without building a simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from rapidbaxter.geometry import Pose, rz
from rapidbaxter.scenario.cell import Scenario
from rapidbaxter.scenario.parts import BOX_WALL, BoxSpec, TableSpec

TABLE_THICKNESS = 0.03  # m
FLOOR_Z = -0.93  # m in the base frame: the pedestal's foot, where the legs stand
LEG_HALF_SIDE = 0.025  # m
LEG_INSET = 0.03  # m from the table's edges to a leg's centre

TABLE_TOP = "table_top"  # the name of the table's top slab among the fixed objects

Half = tuple[float, float, float]  # half side lengths, m (MuJoCo's box size)
Point = tuple[float, float, float]


@dataclass(frozen=True)
class FixedObject:
    """A fixed part of the workcell (table top, a leg, a box wall), as a box.

    Attributes:
        name: what it is, e.g. ``table_top`` or ``box0_red_wall2``.
        size: full side lengths (x, y, z), m.
        pose: the box centre's pose in the robot's base frame.
    """

    name: str
    size: tuple[float, float, float]
    pose: Pose


def table_origin(t: TableSpec) -> Point:
    """The table body's origin in the base frame: the top's centre, on its surface."""
    return (t.near_edge + t.size[0] / 2, 0.0, t.top_z)


def table_parts(t: TableSpec) -> list[tuple[str, Half, Point]]:
    """The top slab and four legs (at its corners, clear of the pedestal): name, half
    sizes and centre in the table body's frame (:func:`table_origin`)."""
    thickness = TABLE_THICKNESS
    parts: list[tuple[str, Half, Point]] = [
        (TABLE_TOP, (t.size[0] / 2, t.size[1] / 2, thickness / 2), (0, 0, -thickness / 2))
    ]
    leg_h = (t.top_z - thickness) - FLOOR_Z
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        parts.append(
            (
                f"table_leg{i}",
                (LEG_HALF_SIDE, LEG_HALF_SIDE, leg_h / 2),
                (
                    sx * (t.size[0] / 2 - LEG_INSET),
                    sy * (t.size[1] / 2 - LEG_INSET),
                    -thickness - leg_h / 2,
                ),
            )
        )
    return parts


def box_walls(b: BoxSpec) -> list[tuple[Half, Point]]:
    """A box's floor and four walls: half sizes and centre in the box's frame (its
    floor's bottom centre, turned by its yaw)."""
    ix, iy, iz = b.size
    w = BOX_WALL
    return [
        ((ix / 2 + w, iy / 2 + w, w / 2), (0, 0, w / 2)),
        ((w / 2, iy / 2 + w, iz / 2), (ix / 2 + w / 2, 0, iz / 2)),
        ((w / 2, iy / 2 + w, iz / 2), (-ix / 2 - w / 2, 0, iz / 2)),
        ((ix / 2, w / 2, iz / 2), (0, iy / 2 + w / 2, iz / 2)),
        ((ix / 2, w / 2, iz / 2), (0, -iy / 2 - w / 2, iz / 2)),
    ]


def box_body_name(index: int, colour: str) -> str:
    """The name of the ``index``-th box of a scenario (its walls are ``<name>_wall<k>``)."""
    return f"box{index}_{colour}"


def fixed_objects(s: Scenario) -> tuple[FixedObject, ...]:
    """Every fixed part of ``s``'s workcell in the base frame, where the scenario puts
    it (the simulator's realism profile may displace the real ones): the table top and
    legs, each box's walls, the obstacles."""
    out = []
    origin = np.array(table_origin(s.table))
    for name, half, pos in table_parts(s.table):
        out.append(FixedObject(name, _full(half), Pose(origin + pos)))
    for i, b in enumerate(s.boxes):
        body = Pose.from_rotation(s.table_to_base(b.x, b.y), rz(b.yaw))
        for k, (half, pos) in enumerate(box_walls(b)):
            out.append(
                FixedObject(
                    f"{box_body_name(i, b.color)}_wall{k}", _full(half), body @ Pose(np.array(pos))
                )
            )
    for i, o in enumerate(s.obstacles):
        centre = s.table_to_base(o.x, o.y, o.size[2] / 2)
        out.append(FixedObject(f"obstacle{i}", o.size, Pose.from_rotation(centre, rz(o.yaw))))
    return tuple(out)


def _full(half: Half) -> tuple[float, float, float]:
    return (2 * half[0], 2 * half[1], 2 * half[2])


def table_top_of(objects: Sequence[FixedObject]) -> float | None:
    """The height of the table top's surface among ``objects`` (None: no table)."""
    for o in objects:
        if o.name == TABLE_TOP:
            return float(o.pose.position[2] + o.size[2] / 2)
    return None


def resurveyed(objects: Sequence[FixedObject], table_top: float | None) -> tuple[FixedObject, ...]:
    """The fixed ``objects`` of a cell with its table top at ``table_top`` (m; None: as
    they are): all of them raised or lowered alike, for everything in a cell stands on
    its table. A cell is measured with the robot before the robot is calibrated (see
    :class:`~rapidbaxter.model.KinematicCalibration`'s ``table_top``): measured,
    ``harsh`` boxes seed 9, the told table 8.7 mm above the true one, so a calibrated
    arm closed every grasp that much higher than planned, on the pieces' top few
    millimetres, and two of its eight pieces slipped out on the way."""
    told = table_top_of(objects)
    if table_top is None or told is None:
        return tuple(objects)
    dz = np.array([0.0, 0.0, table_top - told])
    return tuple(replace(o, pose=Pose(o.pose.position + dz, o.pose.quaternion)) for o in objects)
