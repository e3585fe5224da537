"""How far apart the two arms are: for coordinating them in time.

Each arm, and what its gripper holds, is the planner's collision geometry (the URDF's
cylinders and boxes). A :class:`Sweep` is one arm over many time samples, as bounding
spheres (a few per object, each at most √2 × the object's thickness); the distance
between two sweeps is bounded by the spheres first, and made exact (``coal``) only for
the object pairs the spheres cannot clear.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial.distance import cdist

from rapidbaxter.geometry import FloatArray
from rapidbaxter.model import SIDES
from rapidbaxter.motion.scene import PlanningScene
from rapidbaxter.motion.scene_compile import se3


@dataclass(frozen=True)
class Body:
    joint: int  # pinocchio joint the object moves with
    placement: pin.SE3  # in the joint's frame
    geometry: coal.CollisionGeometry
    centres: FloatArray  # (k, 3) bounding spheres, in the object's frame
    radii: FloatArray  # (k,)


def spheres(geometry: coal.CollisionGeometry) -> tuple[FloatArray, FloatArray]:
    """Spheres covering the object, along its longest axis, each at most √2 × its
    thickness in radius (a cylinder's thickness is its radius; a box's, the
    half-diagonal of its cross-section)."""
    geometry.computeLocalAABB()
    lo, hi = np.array(geometry.aabb_local.min_), np.array(geometry.aabb_local.max_)
    half, mid = (hi - lo) / 2, (hi + lo) / 2
    if isinstance(geometry, coal.Cylinder):
        axis, thick = 2, float(geometry.radius)
    else:
        axis = int(np.argmax(half))
        thick = float(np.linalg.norm(np.delete(half, axis)))
    n = max(1, int(np.ceil(half[axis] / max(thick, 1e-3))))
    seg = half[axis] / n
    offsets = (np.arange(n) * 2 + 1 - n) * seg
    centres = np.repeat(mid[None, :], n, axis=0)
    centres[:, axis] += offsets
    return centres, np.full(n, float(np.hypot(thick, seg)))


class ArmGeometry:
    """Both arms' geometry in ``scene`` (and what they hold, read at each sweep)."""

    def __init__(self, scene: PlanningScene) -> None:
        self.scene = scene
        self.model = scene.model
        self._data = self.model.createData()
        rg = scene.robot
        self._arm_bodies = {
            side: [
                Body(g.parentJoint, g.placement, g.geometry, *spheres(g.geometry))
                for i, g in enumerate(rg.objects)
                if i in rg.moving[side]
            ]
            for side in SIDES
        }
        self._ee_frame = scene.state.ee_frames
        self._q_index = scene.state.arm_index
        # The fingers wide open: the widest the hand gets, whatever the gripper does
        # during a motion (measured: with the URDF's neutral, closed fingers, the
        # coordinator's 3 cm left a real 1.7 cm between an open finger tip and the
        # other gripper in the parallel dual demo).
        self._fingers = {
            side: (scene.state.finger_index[side], scene.desc.arms[side].gripper.opening_range[1])
            for side in SIDES
        }

    def bodies(self, side: str) -> list[Body]:
        bodies = list(self._arm_bodies[side])
        for att in self.scene.attached().values():
            if att.side != side:
                continue
            frame = self.model.frames[self._ee_frame[side]]
            geometry = att.shape.collision_geometry(0.0)
            bodies.append(
                Body(
                    frame.parentJoint,
                    frame.placement * se3(att.in_hand),
                    geometry,
                    *spheres(geometry),
                )
            )
        return bodies

    def sweep(self, side: str, Q: FloatArray) -> Sweep:
        """``side``'s arm (and what it holds) at each row of ``Q``: its spheres' centres."""
        bodies = self.bodies(side)
        joints = np.unique([b.joint for b in bodies])
        slot = {int(j): k for k, j in enumerate(joints)}
        which = np.array([slot[b.joint] for b in bodies for _ in b.centres])
        pts = np.array([b.placement.act(c) for b in bodies for c in b.centres])  # joint frames
        full = pin.neutral(self.model)
        fingers, opening = self._fingers[side]
        full[fingers] = [opening, -opening]
        frames = np.empty((len(Q), len(joints), 4, 4))
        for i, q in enumerate(Q):
            full[self._q_index[side]] = q
            pin.forwardKinematics(self.model, self._data, full)
            for k, j in enumerate(joints):
                frames[i, k] = self._data.oMi[int(j)].homogeneous
        per = frames[:, which]  # (m, k, 4, 4)
        centres = np.einsum("mkab,kb->mka", per[:, :, :3, :3], pts) + per[:, :, :3, 3]
        return Sweep(
            bodies=bodies,
            centres=centres,
            radii=np.array([r for b in bodies for r in b.radii]),
            owner=np.array([i for i, b in enumerate(bodies) for _ in b.centres]),
            frames={int(j): frames[:, k] for k, j in enumerate(joints)},
        )


@dataclass
class Sweep:
    """One arm over time samples: bounding spheres, and joint frames for exact checks."""

    bodies: list[Body]
    centres: FloatArray  # (m, k, 3)
    radii: FloatArray  # (k,)
    owner: FloatArray  # (k,) body index of each sphere
    frames: dict[int, FloatArray]  # joint id → (m, 4, 4)

    def transform(self, body: int, row: int) -> coal.Transform3s:
        b = self.bodies[body]
        m = self.frames[b.joint][row] @ b.placement.homogeneous
        return coal.Transform3s(m[:3, :3], m[:3, 3])


def _gaps(a: Sweep, i: int, b: Sweep, ib: np.ndarray) -> FloatArray:
    """(len(ib), ka, kb): sphere-to-sphere gaps between ``a`` at row ``i`` and ``b`` at
    rows ``ib``."""
    gap = np.linalg.norm(a.centres[i][None, :, None, :] - b.centres[ib][:, None, :, :], axis=-1)
    return gap - (a.radii[:, None] + b.radii[None, :])[None]


def _bounds(a: Sweep, ia: np.ndarray, b: Sweep, ib: np.ndarray, known: FloatArray) -> FloatArray:
    """The spheres' lower bound of the distance for each row pair (``ia``, ``ib``),
    from ``known`` (rows of a × rows of b, NaN where not yet computed), which it fills."""
    here = known[ia, ib]
    todo = np.flatnonzero(np.isnan(here))
    reach = a.radii[:, None, None] + b.radii[None, None, :]
    kb = b.centres.shape[1]
    for i in np.unique(ia[todo]):  # one row of a against all its partners at once
        at = todo[ia[todo] == i]
        rows = ib[at]
        gap = cdist(a.centres[i], b.centres[rows].reshape(-1, 3)).reshape(-1, len(rows), kb)
        here[at] = (gap - reach).min(axis=(0, 2))
        known[i, rows] = here[at]
    return here


def clearance(
    a: Sweep, ia: np.ndarray, b: Sweep, ib: np.ndarray, below: float,
    cache: dict[tuple[int, int], float], known: FloatArray | None = None,
) -> float:  # fmt: skip
    """The smallest distance between ``a`` at rows ``ia`` and ``b`` at rows ``ib``
    (paired): the spheres' bound (kept in ``known`` across calls on the same sweeps),
    made exact (``coal``) where it is under ``below``. Stops at the first exact
    distance under ``below`` (the answer is then "too near"). ``cache`` keeps the
    exact distances by row pair."""
    if not len(ia):
        return np.inf
    if known is None:
        known = np.full((len(a.centres), len(b.centres)), np.nan)
    bounds_here = _bounds(a, ia, b, ib, known)
    near = np.flatnonzero(bounds_here < below)
    best = float(np.delete(bounds_here, near).min()) if len(near) < len(bounds_here) else np.inf
    for row in near[np.argsort(bounds_here[near])]:  # the most likely to be too near first
        key = (int(ia[row]), int(ib[row]))
        d = cache.get(key)
        if d is None:
            gap = _gaps(a, key[0], b, np.array([key[1]]))[0]
            ka, kb = np.nonzero(gap < below)
            pairs: dict[tuple[int, int], float] = {}
            for x, y in zip(ka, kb, strict=True):
                pair = (int(a.owner[x]), int(b.owner[y]))
                pairs[pair] = min(pairs.get(pair, np.inf), float(gap[x, y]))
            d = np.inf
            for i, j in sorted(pairs, key=pairs.__getitem__):  # nearest first
                d = min(d, float(coal.distance(
                    a.bodies[i].geometry, a.transform(i, key[0]),
                    b.bodies[j].geometry, b.transform(j, key[1]),
                    coal.DistanceRequest(), coal.DistanceResult(),
                )))  # fmt: skip
                if d < below:
                    break
            if not np.isfinite(d):
                d = float(bounds_here[row])
            cache[key] = d
        best = min(best, d)
        if best < below:
            break
    return best


def box_gap(a: Sweep, b: Sweep) -> float:
    """A lower bound of the distance between two sweeps over all their rows: the gap
    between the boxes that hold all their spheres."""
    a_lo = (a.centres - a.radii[None, :, None]).min(axis=(0, 1))
    a_hi = (a.centres + a.radii[None, :, None]).max(axis=(0, 1))
    b_lo = (b.centres - b.radii[None, :, None]).min(axis=(0, 1))
    b_hi = (b.centres + b.radii[None, :, None]).max(axis=(0, 1))
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(a_lo - b_hi, b_lo - a_hi))))
