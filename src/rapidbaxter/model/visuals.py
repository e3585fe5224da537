"""What Baxter looks like: the URDF's visual shapes as triangle meshes, and where each
one is for given joint values (pinocchio's visual geometry model), for views of the
robot that are not the simulator (a browser, a replay)."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import trimesh
from scipy.spatial.transform import Rotation

from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model.description import BaxterDescription
from rapidbaxter.model.kinematics import Kinematics, _package_root, pinocchio_model
from rapidbaxter.model.meshes import converted_mesh

SMALLEST_SHAPE = 0.004
"""m; visual shapes smaller than this are markers of frames, not parts (the URDF's
1 mm head collision spheres): left out."""


@dataclass(frozen=True)
class VisualPart:
    """One visual shape of a link.

    Attributes:
        name: pinocchio's name for it (``<link>_<k>``).
        mesh: its triangles in its own frame (scaled as the URDF says).
        rgba: the URDF material's colour, 0..1.
    """

    name: str
    mesh: trimesh.Trimesh
    rgba: tuple[float, float, float, float]


def _mesh_of(obj: pin.GeometryObject) -> trimesh.Trimesh | None:
    g = obj.geometry
    if isinstance(g, coal.Box):
        mesh = trimesh.creation.box(extents=2.0 * np.asarray(g.halfSide))
    elif isinstance(g, coal.Cylinder):
        mesh = trimesh.creation.cylinder(radius=g.radius, height=2.0 * g.halfLength)
    elif isinstance(g, coal.Sphere):
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=g.radius)
    else:  # a mesh: the decimated STL the simulator renders too
        loaded = trimesh.load(converted_mesh(Path(obj.meshPath), decimate=True), force="mesh")
        assert isinstance(loaded, trimesh.Trimesh)  # force='mesh' guarantees it
        mesh = loaded
        mesh.apply_scale(np.asarray(obj.meshScale))
    if float(np.max(mesh.extents)) < SMALLEST_SHAPE:
        return None
    return mesh


class RobotVisuals:
    """Baxter's visual parts and their world poses for given joint values.

    Not thread-safe (it owns one kinematics workspace): one per thread.
    """

    def __init__(self, desc: BaxterDescription) -> None:
        self.desc = desc
        self._model = pinocchio_model(desc)
        self._geom, kept = _visual_model(desc)
        self._kept = kept
        self.parts: tuple[VisualPart, ...] = tuple(part for _, part in kept)
        self._data = self._model.createData()
        self._geom_data = pin.GeometryData(self._geom)
        self._kinematics = Kinematics(desc)

    def placements(self, joints: Mapping[str, float]) -> tuple[FloatArray, FloatArray]:
        """World positions ((n, 3)) and orientations ((n, 4), w x y z, w ≥ 0) of
        :attr:`parts` with ``joints`` (others at neutral), in one go: a view redraws
        them many times a second, beside the run."""
        q = self._kinematics.configuration(joints)
        pin.forwardKinematics(self._model, self._data, q)
        pin.updateGeometryPlacements(self._model, self._data, self._geom, self._geom_data)
        placed = [self._geom_data.oMg[index] for index, _ in self._kept]
        positions = np.array([M.translation for M in placed])
        xyzw = Rotation.from_matrix(np.array([M.rotation for M in placed])).as_quat()
        wxyz = np.roll(xyzw, 1, axis=1)
        wxyz[wxyz[:, 0] < 0] *= -1.0
        return positions, wxyz

    def poses(self, joints: Mapping[str, float]) -> list[Pose]:
        """World pose of each of :attr:`parts` with ``joints`` (others at neutral)."""
        positions, wxyz = self.placements(joints)
        return [Pose(p, q) for p, q in zip(positions, wxyz, strict=True)]

    def positions(self, joints: Mapping[str, float]) -> FloatArray:
        """(n, 3) positions of the parts (for tests and framing a camera)."""
        return np.array([p.position for p in self.poses(joints)])


@functools.cache
def _visual_model(
    desc: BaxterDescription,
) -> tuple[pin.GeometryModel, list[tuple[int, VisualPart]]]:
    """The URDF's visual geometry (read once: the COLLADA files take seconds) and the
    parts worth drawing, with their index in it."""
    model = pinocchio_model(desc)
    geom = pin.buildGeomFromUrdf(
        model, str(desc.urdf_path), pin.GeometryType.VISUAL, package_dirs=[str(_package_root(desc))]
    )
    kept = []
    for i, obj in enumerate(geom.geometryObjects):
        mesh = _mesh_of(obj)
        if mesh is None:
            continue
        r, g, b, a = (float(v) for v in obj.meshColor)
        kept.append((i, VisualPart(obj.name, mesh, (r, g, b, a))))
    return geom, kept
