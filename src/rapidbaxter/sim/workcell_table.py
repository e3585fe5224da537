"""What the workcell's table carries: the table, the working area drawn on it, the
pieces (free bodies held only by friction, a marker label on top), the boxes, the
obstacles, the decoy labels and the colour strip."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from rapidbaxter.scenario import Scenario
from rapidbaxter.scenario.fixed import (
    TABLE_TOP,
    box_body_name,
    box_walls,
    table_origin,
    table_parts,
)
from rapidbaxter.workpieces import (
    COLOURS,
    DUPLO_MASS,
    DUPLO_SIZE,
    MARKER_LABEL_SIZE,
    marker_label_image,
)

PIECE_FRICTION = (0.6, 0.01, 0.0001)
TABLE_FRICTION = (0.5, 0.005, 0.0001)


def add_table_objects(
    spec: mujoco.MjSpec, scenario: Scenario
) -> tuple[list[str], dict[str, int], dict[str, str], list[str]]:
    """Add the scenario's table and what lies on it to ``spec``; return the piece body
    names, their marker ids and colours, and the box body names."""
    world = spec.worldbody
    t = scenario.table
    # Table: a top slab and four legs at its far corners and sides, clear of the pedestal.
    table = world.add_body(name="table", pos=list(table_origin(t)))
    for name, half, pos in table_parts(t):
        top = name == TABLE_TOP
        table.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(half),
            pos=list(pos),
            rgba=[0.82, 0.78, 0.70, 1] if top else [0.4, 0.35, 0.3, 1],
            **({"friction": TABLE_FRICTION} if top else {}),
        )
    # The working area, drawn as a faint outline on the table.
    cx = t.center_x - (t.near_edge + t.size[0] / 2)
    for i, (dx, dy, hx, hy) in enumerate(
        (
            (0, t.work_area[1] / 2, t.work_area[0] / 2, 0.002),
            (0, -t.work_area[1] / 2, t.work_area[0] / 2, 0.002),
            (t.work_area[0] / 2, 0, 0.002, t.work_area[1] / 2),
            (-t.work_area[0] / 2, 0, 0.002, t.work_area[1] / 2),
        )
    ):
        table.add_geom(
            name=f"work_area_edge{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[hx, hy, 0.0002],
            pos=[cx + dx, dy, 0.0002],
            rgba=[0.3, 0.3, 0.3, 1],
            contype=0,
            conaffinity=0,
            group=2,
        )

    # Pieces: free bodies; the marker label is a textured slab on the top face.
    px, py, pz = DUPLO_SIZE
    pieces, markers, colors = [], {}, {}
    for i, p in enumerate(scenario.pieces):
        assert p.marker is not None  # the scenario loader assigned every id
        name = f"piece{i}_{p.color}_{p.marker}"
        x, y, z = scenario.table_to_base(p.x, p.y, pz / 2 + 0.0005)
        body = world.add_body(name=name, pos=[x, y, z], quat=quat_about((0, 0, 1), p.yaw))
        body.add_freejoint(name=f"{name}_free")
        rgb = COLOURS[p.color]
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[px / 2, py / 2, pz / 2],
            mass=DUPLO_MASS,
            rgba=[*rgb, 1],
            friction=PIECE_FRICTION,
            condim=4,
        )
        tex = f"marker{p.marker}"
        texture(spec, tex, marker_label_image(p.marker))
        textured_slab(spec, f"{tex}_slab", MARKER_LABEL_SIZE, MARKER_LABEL_SIZE)
        body.add_geom(
            name=f"{name}_label",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{tex}_slab",
            material=tex,
            pos=[0, 0, pz / 2],
            contype=0,
            conaffinity=0,
            group=2,
            mass=0,
        )
        pieces.append(name)
        markers[name] = p.marker
        colors[name] = p.color

    boxes = []
    for i, b in enumerate(scenario.boxes):
        name = box_body_name(i, b.color)
        x, y, z = scenario.table_to_base(b.x, b.y)
        body = world.add_body(name=name, pos=[x, y, z], quat=quat_about((0, 0, 1), b.yaw))
        rgba = [*COLOURS[b.color], 1]
        for k, (half, pos) in enumerate(box_walls(b)):
            body.add_geom(
                name=f"{name}_wall{k}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(half),
                pos=list(pos),
                rgba=rgba,
                friction=TABLE_FRICTION,
            )
        boxes.append(name)

    if scenario.obstacles:
        obstacles = world.add_body(name="obstacles", pos=[0, 0, 0])
        for i, o in enumerate(scenario.obstacles):
            x, y, z = scenario.table_to_base(o.x, o.y, o.size[2] / 2)
            obstacles.add_geom(
                name=f"obstacle{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[v / 2 for v in o.size],
                pos=[x, y, z],
                quat=quat_about((0, 0, 1), o.yaw),
                rgba=[0.45, 0.47, 0.5, 1],
                friction=TABLE_FRICTION,
            )

    for i, dc in enumerate(scenario.decoys):
        tex = f"decoy{dc.marker}"
        texture(spec, tex, marker_label_image(dc.marker))
        textured_slab(spec, f"{tex}_slab", MARKER_LABEL_SIZE, MARKER_LABEL_SIZE)
        x, y, _ = scenario.table_to_base(dc.x, dc.y)
        table.add_geom(
            name=f"decoy{i}_{dc.marker}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"{tex}_slab",
            material=tex,
            pos=[x - table.pos[0], y, 0.0],
            quat=quat_about((0, 0, 1), dc.yaw),
            contype=0,
            conaffinity=0,
            group=2,
        )

    if scenario.strip is not None:
        st = scenario.strip
        slot = (st.x_to - st.x_from) / len(st.colors)
        for i, c in enumerate(st.colors):
            x, y, z = scenario.table_to_base(st.x_from + (i + 0.5) * slot, st.y, 0.0003)
            table.add_geom(
                name=f"strip_{c}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[slot / 2 - 0.002, st.width / 2, 0.0003],
                pos=[x - table.pos[0], y, 0.0003],
                rgba=[*COLOURS[c], 1],
                contype=0,
                conaffinity=0,
                group=2,
            )
    return pieces, markers, colors, boxes


def textured_slab(spec: mujoco.MjSpec, name: str, width: float, height: float) -> None:
    """A 0.2 mm slab mesh whose top face carries a whole 2-D texture (u along x)."""
    w, h, t = width / 2, height / 2, 0.0002
    verts = [-w, -h, t, w, -h, t, w, h, t, -w, h, t, -w, -h, 0, w, -h, 0, w, h, 0, -w, h, 0]
    # Texture row 0 is the image's top row; u runs along +x, v = 0 at +y.
    uv = [0, 1, 1, 1, 1, 0, 0, 0] * 2
    faces = [0, 1, 2, 0, 2, 3, 4, 6, 5, 4, 7, 6]
    for a, b in ((0, 1), (1, 2), (2, 3), (3, 0)):
        faces += [a, b + 4, b, a, a + 4, b + 4]
    spec.add_mesh(name=name, uservert=verts, usertexcoord=uv, userface=faces)


def texture(spec: mujoco.MjSpec, name: str, image: np.ndarray) -> None:
    tex = spec.add_texture(
        name=name,
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        width=image.shape[1],
        height=image.shape[0],
        nchannel=3,
    )
    tex.data = np.ascontiguousarray(image, dtype=np.uint8).tobytes()
    mat = spec.add_material(name=name)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name


def quat_about(axis: tuple[float, float, float], angle: float) -> list[float]:
    s = math.sin(angle / 2)
    return [math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s]
