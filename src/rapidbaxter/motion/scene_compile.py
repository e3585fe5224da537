"""The planning scene compiled for checking: one pinocchio geometry model per planning
group, holding the robot, the world's objects and the held ones, with only the pairs
that group's motion can change and no allowed pair.

What the planned arm must avoid is padded: the world's objects by their padding, the
other arm by the coordination margin, the body like the world, the head's generous
spheres less. A body link that already sits nearer the moving arm at a rest pose than
its padding is checked as a copy padded by half that distance instead."""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin
import trimesh

from rapidbaxter.geometry import Pose
from rapidbaxter.model import SIDES
from rapidbaxter.model.kinematics import HEAD_LINKS, HEAD_PADDING, convex_hull
from rapidbaxter.motion.collision import CollisionChecker, RobotGeometry
from rapidbaxter.motion.world_objects import AttachedObject, WorldObject

GROUPS = (*SIDES, "both")


@dataclass
class CompiledScene:
    """A scene's geometry models by planning group, as of its ``version``."""

    version: int
    geom_models: dict[str, pin.GeometryModel]
    owners: tuple[str, ...]


class _Checkers(threading.local):
    def __init__(self) -> None:
        self.by_group: dict[str, CollisionChecker] = {}


class CheckerCache:
    """A scene's compilation, made again once the scene has changed, and each thread's
    collision checkers for it (a checker's data is not shared between threads)."""

    def __init__(self, model: pin.Model) -> None:
        self._model = model
        self._lock = threading.Lock()
        self._compiled: CompiledScene | None = None
        self._checkers = _Checkers()

    def checker(
        self, group: str, version: Callable[[], int], compile: Callable[[], CompiledScene]
    ) -> CollisionChecker:
        """This thread's checker for ``group`` as of the scene's ``version()``."""
        compiled = self._compiled
        if compiled is None or compiled.version != version():
            with self._lock:
                compiled = self._compiled
                if compiled is None or compiled.version != version():
                    compiled = compile()
                    self._compiled = compiled
        checker = self._checkers.by_group.get(group)
        if checker is None or checker.version != compiled.version:
            checker = CollisionChecker(
                self._model, compiled.geom_models[group], compiled.owners, compiled.version
            )
            self._checkers.by_group[group] = checker
        return checker


@dataclass(frozen=True)
class SceneCompiler:
    """Compiles snapshots of a scene's contents for one robot.

    Args:
        robot: the robot's collision geometry.
        ee_frames: each arm's end-effector frame id (where held objects hang).
        padding: m around world objects (unless an object says otherwise) and around
            the robot's body when an arm is planned.
        arm_padding: m around the other arm when one is planned.
    """

    robot: RobotGeometry
    ee_frames: Mapping[str, int]
    padding: float
    arm_padding: float

    def compile(
        self,
        version: int,
        world_objs: Mapping[str, WorldObject],
        attached: Mapping[str, AttachedObject],
        allowances: Mapping[int, tuple[str, str]],
        near: Mapping[int, tuple[str, str, float]] | None = None,
    ) -> CompiledScene:
        """``near``: pairs allowed nearer (:meth:`PlanningScene.allow_near`): each checked
        against a copy of the world object padded less."""
        rg = self.robot
        model = rg.model
        objects: list[pin.GeometryObject] = list(rg.objects)
        owners: list[str] = list(rg.links)
        world_idx: dict[str, int] = {}
        pads: dict[int, float] = {}
        for obj in world_objs.values():
            pad = self.padding if obj.padding is None else obj.padding
            pads[len(objects)] = pad
            world_idx[obj.name] = len(objects)
            objects.append(
                pin.GeometryObject(obj.name, 0, 0, se3(obj.pose), obj.shape.collision_geometry(pad))
            )
            owners.append(obj.name)
        attached_idx: dict[str, tuple[int, str]] = {}
        for att in attached.values():
            fid = self.ee_frames[att.side]
            frame = model.frames[fid]
            placement = frame.placement * se3(att.in_hand)  # in the parent joint's frame
            attached_idx[att.name] = (len(objects), att.side)
            objects.append(
                pin.GeometryObject(
                    att.name,
                    frame.parentJoint,
                    fid,
                    placement,
                    att.shape.collision_geometry(att.padding),
                )
            )
            owners.append(att.name)

        allowed = self._allowed_index_pairs(allowances, world_idx, attached_idx)
        nearer = self._near_index_pairs(near or {}, world_idx, attached_idx, pads)
        copies: dict[tuple[int, float], int] = {}

        def less_padded(w: int, pad: float) -> int:
            """The index of world object ``w`` padded by ``pad`` (added once)."""
            if (w, pad) not in copies:
                obj = world_objs[owners[w]]
                copies[w, pad] = len(objects)
                objects.append(pin.GeometryObject(
                    obj.name, 0, 0, se3(obj.pose), obj.shape.collision_geometry(pad)))  # fmt: skip
                owners.append(obj.name)
            return copies[w, pad]

        world = list(world_idx.values())
        models: dict[str, pin.GeometryModel] = {}
        for group in GROUPS:
            sides = SIDES if group == "both" else (group,)
            moving: set[int] = set()
            for s in sides:
                moving |= rg.moving[s]
                moving |= {i for i, side in attached_idx.values() if side == s}
            pairs: set[tuple[int, int]] = set()
            for a, b in rg.self_pairs:
                if a in moving or b in moving:
                    pairs.add((a, b))
            robot_moving = [i for i in moving if i < len(rg.objects)]
            for w in world:
                for r in robot_moving:
                    pairs.add((r, w))
            for i, side in attached_idx.values():
                if side not in sides:
                    continue
                for w in world:
                    pairs.add((i, w))
                for r in range(len(rg.objects)):
                    if r not in rg.gripper[side]:
                        pairs.add((r, i))
                for j, other in attached_idx.values():
                    if j != i and (other != side or j > i):
                        pairs.add((min(i, j), max(i, j)))
            if group != "both":
                pairs = {self._near_at_rest(a, b, moving, objects, owners) for a, b in pairs}
            for pair, pad in nearer.items():
                if pair in pairs and frozenset(pair) not in allowed:
                    pairs.discard(pair)
                    r, w = pair
                    pairs.add((r, less_padded(w, pad)))
            gm = pin.GeometryModel()
            for i, o in enumerate(objects):
                if group != "both" and i < len(rg.objects) and i not in moving:
                    # What the planned arm must avoid is padded, the rest of the robot
                    # (the other arm, the torso) as much as the world's objects, the
                    # head's generous spheres less.
                    o = padded(o, self._robot_padding(i))
                gm.addGeometryObject(o)
            for a, b in sorted(pairs):
                if frozenset((a, b)) not in allowed:
                    gm.addCollisionPair(pin.CollisionPair(min(a, b), max(a, b)))
            models[group] = gm
        return CompiledScene(version, models, tuple(owners))

    def _robot_padding(self, i: int) -> float:
        """The padding of robot object ``i`` when it is not what moves."""
        rg = self.robot
        if rg.links[i] in HEAD_LINKS:
            return HEAD_PADDING
        if any(i in rg.moving[s] for s in SIDES):
            return self.arm_padding  # the other arm's
        return self.padding

    def _near_at_rest(
        self,
        a: int,
        b: int,
        moving: set[int],
        objects: list[pin.GeometryObject],
        owners: list[str],
    ) -> tuple[int, int]:
        """The pair to check for robot pair ``(a, b)`` when one of them moves: a link
        of the robot's body that is nearer the moving link at a rest pose than its
        padding is checked as a copy padded by half that distance instead (appended
        to ``objects``; the "both" group never pads the robot)."""
        rg = self.robot
        clearance = rg.rest_clearance.get((a, b))
        still = b if a in moving else a
        if clearance is None or (a in moving) == (b in moving):
            return (a, b)
        pad = self._robot_padding(still)
        if clearance >= pad:
            return (a, b)
        copy = padded(rg.objects[still], max(clearance, 0.0) / 2)
        objects.append(copy)
        owners.append(owners[still])
        other = a if still == b else b
        return (min(other, len(objects) - 1), max(other, len(objects) - 1))

    def _allowed_index_pairs(
        self,
        allowances: Mapping[int, tuple[str, str]],
        world_idx: Mapping[str, int],
        attached_idx: Mapping[str, tuple[int, str]],
    ) -> set[frozenset[int]]:
        out: set[frozenset[int]] = set()
        for a, b in allowances.values():
            ia, ib = (
                self._resolve(a, world_idx, attached_idx),
                self._resolve(b, world_idx, attached_idx),
            )
            for i in ia:
                for j in ib:
                    if i != j:
                        out.add(frozenset((i, j)))
        return out

    def _near_index_pairs(
        self,
        near: Mapping[int, tuple[str, str, float]],
        world_idx: Mapping[str, int],
        attached_idx: Mapping[str, tuple[int, str]],
        pads: Mapping[int, float],
    ) -> dict[tuple[int, int], float]:
        """(robot or held object, world object) index pairs → the padding to check them
        at, where that is less than the world object's own (the least asked for)."""
        out: dict[tuple[int, int], float] = {}
        for a, b, pad in near.values():
            for i in self._resolve(a, world_idx, attached_idx):
                for w in self._resolve(b, world_idx, attached_idx):
                    if w in pads and i not in pads and pad < min(pads[w], out.get((i, w), 1.0)):
                        out[i, w] = pad
        return out

    def _resolve(
        self,
        name: str,
        world_idx: Mapping[str, int],
        attached_idx: Mapping[str, tuple[int, str]],
    ) -> set[int]:
        rg = self.robot
        if name in world_idx:
            return {world_idx[name]}
        if name == "world":
            return set(world_idx.values())
        if name in attached_idx:
            return {attached_idx[name][0]}
        for side in SIDES:
            if name == f"{side}_fingers":
                return set(rg.fingers[side])
            if name == f"{side}_gripper":
                return set(rg.gripper[side])
            if name == f"{side}_arm":
                return set(rg.moving[side])
        if name == "robot":
            return set(range(len(rg.objects)))
        links = {i for i, link in enumerate(rg.links) if link == name}
        return links  # an object not (yet) in the scene resolves to nothing


def padded(obj: pin.GeometryObject, pad: float) -> pin.GeometryObject:
    """A copy of a robot geometry object grown by ``pad`` m."""
    g = obj.geometry
    if isinstance(g, coal.Cylinder):
        grown: coal.CollisionGeometry = coal.Cylinder(g.radius + pad, 2 * g.halfLength + 2 * pad)
    elif isinstance(g, coal.Sphere):
        grown = coal.Sphere(g.radius + pad)
    elif isinstance(g, coal.Box):
        grown = coal.Box(*(2 * np.asarray(g.halfSide) + 2 * pad))
    elif isinstance(g, coal.ConvexBase):
        grown = _grown_convex(g, pad)
    else:
        return obj
    return pin.GeometryObject(obj.name, obj.parentJoint, obj.parentFrame, obj.placement, grown)


_GROWN_CONVEX: dict[tuple[int, float], coal.ConvexBase] = {}


def _grown_convex(convex: coal.ConvexBase, pad: float) -> coal.ConvexBase:
    """A convex hull (the torso's, the pedestal's) grown by ``pad`` m: the hull of its
    faces each moved ``pad`` out along its normal (exact on the faces, the edges
    bevelled). Built once."""
    key = (id(convex), round(pad, 6))
    if key not in _GROWN_CONVEX:
        hull = trimesh.convex.convex_hull(np.asarray(convex.points()))
        moved = hull.triangles + pad * hull.face_normals[:, None, :]
        _GROWN_CONVEX[key] = convex_hull(trimesh.convex.convex_hull(moved.reshape(-1, 3)))
    return _GROWN_CONVEX[key]


def se3(pose: Pose) -> pin.SE3:
    """A pose as pinocchio's SE3."""
    return pin.SE3(np.array(pose.rotation), np.array(pose.position))
