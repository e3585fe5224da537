"""The planning scene: the robot, the world's objects, held objects and allowed contacts.

The analogue of MoveIt's planning scene (thesis §2.4.1, §2.4.4). What it holds:

- the robot's own collision geometry, with the SRDF's disabled pairs (self-collision);
- world objects: the fixed workcell (table, boxes) and pieces added or updated by
  perception, each padded by a safety margin;
- attached objects: a held piece moves with its gripper and is checked against the
  world and the rest of the robot (not against the fingers that hold it);
- allowed contacts between named things, e.g. the fingers and the piece being
  grasped, or the fingertips and the table in the last centimetres of an approach.
  Allowances are scoped: ``with scene.allow("left_fingers", "table"): ...``.

Every change is one call. Many readers (planners checking paths) and one writer
(perception, the pick state) share it through a readers-writer lock; each reading
thread checks on its own collision data, rebuilt when the scene changed.
"""

from __future__ import annotations

import itertools
import threading
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import coal
import numpy as np
import pinocchio as pin
import trimesh
from readerwriterlock import rwlock

from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES, BaxterDescription, load_description
from rapidbaxter.model.kinematics import HEAD_LINKS, HEAD_PADDING, convex_hull
from rapidbaxter.motion.collision import (
    Box,
    CollisionChecker,
    Cylinder,
    RobotGeometry,
    Shape,
    robot_geometry,
)
from rapidbaxter.robot import FixedObject

DEFAULT_PADDING = 0.01
"""m added around world objects. The planner checks joint paths every 0.01 rad (≈ 1 cm
at the gripper at full reach), so a 1 cm margin keeps points between checks clear."""

HELD_PADDING = 0.005
"""m around a held piece (at most): a piece goes down between its neighbours (2 cm
apart in a colour strip) along a straight, finely checked line, where the path
resolution that :data:`DEFAULT_PADDING` covers does not matter; what is left is the
few millimetres by which the piece's pose in the hand is uncertain."""

GROUPS = (*SIDES, "both")


@dataclass(frozen=True)
class WorldObject:
    """An object in the world.

    Attributes:
        name: unique name (perception uses the piece's name, e.g. ``piece_12``).
        shape: a :class:`Box`, :class:`Cylinder` or :class:`Sphere`.
        pose: the shape's centre in the base frame.
        fixed: part of the workcell (table, boxes), as opposed to a movable piece.
        padding: m around the shape (None: the scene's default).
    """

    name: str
    shape: Shape
    pose: Pose
    fixed: bool = False
    padding: float | None = None

    @property
    def top(self) -> float:
        """m: the height of the object's highest point (base frame)."""
        return float(self.pose.position[2] + _half_height(self))


@dataclass(frozen=True)
class AttachedObject:
    """An object held by a gripper.

    Attributes:
        name: the object's name.
        shape: its shape.
        side: the arm holding it.
        in_hand: its pose in the end-effector frame.
        padding: m around the shape.
    """

    name: str
    shape: Shape
    side: str
    in_hand: Pose
    padding: float


class Allowance:
    """A granted contact allowance; revoke it, or use it as a context manager."""

    def __init__(self, scene: PlanningScene, key: int, a: str, b: str) -> None:
        self._scene, self._key, self.pair = scene, key, (a, b)

    def revoke(self) -> None:
        self._scene._revoke(self._key)

    def __enter__(self) -> Allowance:
        return self

    def __exit__(self, *exc: object) -> None:
        self.revoke()


@dataclass
class _Compiled:
    version: int
    geom_models: dict[str, pin.GeometryModel]
    owners: tuple[str, ...]


@dataclass
class _Local(threading.local):
    checkers: dict[str, CollisionChecker] = field(default_factory=dict)
    assumed: dict[str, FloatArray] = field(default_factory=dict)


class PlanningScene:
    """The world as the planner sees it.

    Args:
        desc: the robot description (default: the Baxter of ``example-robot-data``).
        padding: default safety margin around world objects, m.
        arm_padding: margin around the other arm when planning one, m (default:
            ``padding``); when both arms move at once, the coordination margin.
    """

    def __init__(
        self,
        desc: BaxterDescription | None = None,
        *,
        padding: float = DEFAULT_PADDING,
        arm_padding: float | None = None,
    ):
        for name, value in (("padding", padding), ("arm_padding", arm_padding)):
            if value is not None and not 0.0 <= value < 0.2:
                raise ConfigurationError(f"{name} must be in [0, 0.2) m, got {value}")
        self.arm_padding = padding if arm_padding is None else arm_padding
        self.desc = desc or load_description()
        self.robot: RobotGeometry = robot_geometry(self.desc)
        self.model = self.robot.model
        self.padding = padding
        self._lock = rwlock.RWLockFair()
        self._compile_lock = threading.Lock()
        self._version = 0
        self._compiled: _Compiled | None = None
        self._local = _Local()
        self._world: dict[str, WorldObject] = {}
        self._attached: dict[str, AttachedObject] = {}
        self._allowed: dict[int, tuple[str, str]] = {}
        self._keys = itertools.count()
        self._q = pin.neutral(self.model)
        self._state_lock = threading.Lock()
        self._q_index = {
            side: np.array([self.model.joints[self.model.getJointId(j)].idx_q for j in arm.joints])
            for side, arm in self.desc.arms.items()
        }
        self._finger_index = {
            side: np.array(
                [
                    self.model.joints[self.model.getJointId(j)].idx_q
                    for j in arm.gripper.finger_joints
                ]
            )
            for side, arm in self.desc.arms.items()
        }
        self._ee_frame = {
            side: self.model.getFrameId(arm.ee_link) for side, arm in self.desc.arms.items()
        }

    # ------------------------------------------------------------------ locking

    @contextmanager
    def reading(self) -> Iterator[PlanningScene]:
        """Hold the scene unchanged (e.g. while planning)."""
        with self._lock.gen_rlock():
            yield self

    @contextmanager
    def _writing(self) -> Iterator[None]:
        with self._lock.gen_wlock():
            yield
            self._version += 1

    @property
    def version(self) -> int:
        """Increases with every change."""
        return self._version

    # ------------------------------------------------------------------ the robot

    def set_joints(self, joints: Mapping[str, float]) -> None:
        """Set the robot's joint values (those not given keep theirs). The robot's state
        is not a change of the scene: checkers stay valid."""
        with self._state_lock:
            for name, value in joints.items():
                if not self.model.existJointName(name):
                    raise UnknownName("joint", name, list(self.model.names)[1:])
                self._q[self.model.joints[self.model.getJointId(name)].idx_q] = float(value)

    def set_arm(self, side: str, q: FloatArray, gripper_opening: float | None = None) -> None:
        """Set one arm's 7 joint values and, optionally, its finger opening (m per finger)."""
        q = self._arm_values(side, q)
        with self._state_lock:
            self._q[self._q_index[side]] = q
            if gripper_opening is not None:
                self._q[self._finger_index[side]] = [gripper_opening, -gripper_opening]

    def arm_joints(self, side: str) -> FloatArray:
        return np.array(self._q[self._q_index[self._side(side)]])

    @contextmanager
    def assume(self, side: str, q: FloatArray) -> Iterator[None]:
        """In this block, on this thread only, take ``side``'s arm to be at ``q`` rather
        than as set: where the other arm will be when its committed motion ends, for
        planning while it still moves."""
        side = self._side(side)
        q = self._arm_values(side, q)
        assumed = self._local.assumed
        before = assumed.get(side)
        assumed[side] = q
        try:
            yield
        finally:
            if before is None:
                del assumed[side]
            else:
                assumed[side] = before

    def configuration(self, side: str | None = None, q: FloatArray | None = None) -> FloatArray:
        """The full robot configuration with ``side``'s arm at ``q`` (others as set, or
        as assumed on this thread)."""
        with self._state_lock:
            full = np.array(self._q)
        for other, q_other in self._local.assumed.items():
            full[self._q_index[other]] = q_other
        if side is not None and q is not None:
            full[self._q_index[side]] = q
        return full

    def ee_pose(self, side: str, q: FloatArray | None = None) -> Pose:
        """World pose of ``side``'s end effector at ``q`` (default: as set)."""
        full = self.configuration(side, q)
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, full)
        m = data.oMf[self._ee_frame[self._side(side)]]
        return Pose.from_rotation(np.array(m.translation), np.array(m.rotation))

    # ------------------------------------------------------------------ world objects

    def add(self, obj: WorldObject) -> None:
        """Add ``obj`` (or replace the world object of the same name)."""
        self._check_object(obj)
        with self._writing():
            if obj.name in self._attached:
                raise ConfigurationError(
                    f"{obj.name!r} is attached to the {self._attached[obj.name].side} gripper; "
                    "detach it first"
                )
            self._world[obj.name] = obj

    def add_box(
        self, name: str, size: tuple[float, float, float], pose: Pose, *, fixed: bool = False
    ) -> WorldObject:
        obj = WorldObject(name, Box(tuple(float(s) for s in size)), pose, fixed)  # type: ignore[arg-type]
        self.add(obj)
        return obj

    def add_workcell(self, objects: Iterable[FixedObject]) -> None:
        """Add the robot's fixed workcell (``robot.workcell``) as fixed boxes."""
        objs = [WorldObject(o.name, Box(o.size), o.pose, fixed=True) for o in objects]
        for o in objs:
            self._check_object(o)
        with self._writing():
            for o in objs:
                self._world[o.name] = o

    def update(self, name: str, pose: Pose) -> None:
        """Move world object ``name`` to ``pose``."""
        with self._writing():
            obj = self._world_object(name)
            self._world[name] = replace(obj, pose=pose)

    def remove(self, name: str) -> WorldObject:
        """Remove world object ``name`` and return it."""
        with self._writing():
            obj = self._world_object(name)
            del self._world[name]
            return obj

    def objects(self) -> dict[str, WorldObject]:
        """The world objects by name (a snapshot)."""
        with self._lock.gen_rlock():
            return dict(self._world)

    def highest_top(self, within: float) -> float | None:
        """m: the top of the highest world object within ``within`` m of the base's
        vertical axis (None: none). It takes no lock: a planner calls it while it holds
        :meth:`reading` (a fair lock would block a nested read behind a waiting writer)."""
        tops = [
            o.top
            for o in list(self._world.values())
            if np.linalg.norm(o.pose.position[:2]) < within
        ]
        return max(tops) if tops else None

    def get(self, name: str) -> WorldObject:
        with self._lock.gen_rlock():
            return self._world_object(name)

    # ------------------------------------------------------------------ attached objects

    def attach(self, name: str, side: str) -> AttachedObject:
        """Take world object ``name`` into ``side``'s gripper where it is now relative to
        the gripper: from now on it moves with the hand."""
        side = self._side(side)
        ee = self.ee_pose(side)
        with self._writing():
            obj = self._world_object(name)
            att = AttachedObject(
                name,
                obj.shape,
                side,
                ee.inverse() @ obj.pose,
                min(HELD_PADDING, self.padding if obj.padding is None else obj.padding),
            )
            del self._world[name]
            self._attached[name] = att
        return att

    def detach(self, name: str, *, keep: bool = True) -> WorldObject | None:
        """Let go of ``name``: it stays in the world where it is now (``keep``) or is
        removed (e.g. when perception will report it again)."""
        with self._lock.gen_rlock():
            att = self._attached.get(name)
        if att is None:
            raise UnknownName("attached object", name, sorted(self._attached))
        pose = self.ee_pose(att.side) @ att.in_hand
        with self._writing():
            del self._attached[name]
            obj = WorldObject(name, att.shape, pose, padding=att.padding)
            if keep:
                self._world[name] = obj
        return obj if keep else None

    def attached(self) -> dict[str, AttachedObject]:
        with self._lock.gen_rlock():
            return dict(self._attached)

    # ------------------------------------------------------------------ allowed contacts

    def allow(self, a: str, b: str) -> Allowance:
        """Allow contact between ``a`` and ``b`` until the allowance is revoked. Each is
        a world or attached object's name, a robot link, ``<side>_fingers``,
        ``<side>_gripper`` (hand and fingers), ``<side>_arm`` or ``robot``."""
        for n in (a, b):
            if not isinstance(n, str) or not n:
                raise ConfigurationError(f"allow() takes two names, got {a!r} and {b!r}")
        with self._writing():
            key = next(self._keys)
            self._allowed[key] = (a, b)
        return Allowance(self, key, a, b)

    def _revoke(self, key: int) -> None:
        with self._writing():
            self._allowed.pop(key, None)

    def allowed(self) -> list[tuple[str, str]]:
        with self._lock.gen_rlock():
            return list(self._allowed.values())

    # ------------------------------------------------------------------ checking

    def checker(self, group: str) -> CollisionChecker:
        """This thread's checker for ``group`` (``left``, ``right`` or ``both``): only
        pairs that can change when that group moves are checked."""
        if group not in GROUPS:
            raise UnknownName("planning group", group, GROUPS)
        compiled = self._compiled
        if compiled is None or compiled.version != self._version:
            with self._compile_lock:
                compiled = self._compiled
                if compiled is None or compiled.version != self._version:
                    compiled = self._compile()
                    self._compiled = compiled
        checker = self._local.checkers.get(group)
        if checker is None or checker.version != compiled.version:
            checker = CollisionChecker(
                self.model, compiled.geom_models[group], compiled.owners, compiled.version
            )
            self._local.checkers[group] = checker
        return checker

    def is_free(self, side: str, q: FloatArray) -> bool:
        """Whether ``side``'s arm at ``q`` (the rest as set) is collision-free."""
        return self.checker(side).is_free(self.configuration(side, q))

    def collisions(self, group: str = "both", q: FloatArray | None = None) -> list[tuple[str, str]]:
        """The colliding pairs (by name) with ``group``'s arm at ``q``, or as set."""
        side = group if group in SIDES else None
        return self.checker(group).colliding(self.configuration(side, q))

    # ------------------------------------------------------------------ internals

    def _compile(self) -> _Compiled:
        # Snapshots first (each dict copy is atomic under the GIL), so that a writer
        # changing the scene meanwhile cannot break the loops; the version read before
        # them makes the next checker() compile again if it did.
        version = self._version
        world_objs, attached = dict(self._world), dict(self._attached)
        allowances = dict(self._allowed)
        rg = self.robot
        objects: list[pin.GeometryObject] = list(rg.objects)
        owners: list[str] = list(rg.links)
        world_idx: dict[str, int] = {}
        for obj in world_objs.values():
            pad = self.padding if obj.padding is None else obj.padding
            world_idx[obj.name] = len(objects)
            objects.append(
                pin.GeometryObject(
                    obj.name, 0, 0, _se3(obj.pose), obj.shape.collision_geometry(pad)
                )
            )
            owners.append(obj.name)
        attached_idx: dict[str, tuple[int, str]] = {}
        for att in attached.values():
            fid = self._ee_frame[att.side]
            frame = self.model.frames[fid]
            placement = frame.placement * _se3(att.in_hand)  # in the parent joint's frame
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

        allowed = self._allowed_index_pairs(allowances, owners, world_idx, attached_idx)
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
            gm = pin.GeometryModel()
            for i, o in enumerate(objects):
                if group != "both" and i < len(rg.objects) and i not in moving:
                    # What the planned arm must avoid is padded, the rest of the robot
                    # (the other arm, the torso) as much as the world's objects, the
                    # head's generous spheres less.
                    o = _padded(o, self._robot_padding(i))
                gm.addGeometryObject(o)
            for a, b in sorted(pairs):
                if frozenset((a, b)) not in allowed:
                    gm.addCollisionPair(pin.CollisionPair(min(a, b), max(a, b)))
            models[group] = gm
        return _Compiled(version, models, tuple(owners))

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
        copy = _padded(rg.objects[still], max(clearance, 0.0) / 2)
        objects.append(copy)
        owners.append(owners[still])
        other = a if still == b else b
        return (min(other, len(objects) - 1), max(other, len(objects) - 1))

    def _allowed_index_pairs(
        self,
        allowances: Mapping[int, tuple[str, str]],
        owners: list[str],
        world_idx: Mapping[str, int],
        attached_idx: Mapping[str, tuple[int, str]],
    ) -> set[frozenset[int]]:
        out: set[frozenset[int]] = set()
        for a, b in allowances.values():
            ia, ib = (
                self._resolve(a, owners, world_idx, attached_idx),
                self._resolve(b, owners, world_idx, attached_idx),
            )
            for i in ia:
                for j in ib:
                    if i != j:
                        out.add(frozenset((i, j)))
        return out

    def _resolve(
        self,
        name: str,
        owners: list[str],
        world_idx: Mapping[str, int],
        attached_idx: Mapping[str, tuple[int, str]],
    ) -> set[int]:
        rg = self.robot
        if name in world_idx:
            return {world_idx[name]}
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

    def _world_object(self, name: str) -> WorldObject:
        obj = self._world.get(name)
        if obj is None:
            raise UnknownName("world object", name, sorted(self._world))
        return obj

    def _side(self, side: str) -> str:
        if side not in SIDES:
            raise UnknownName("arm", side, SIDES)
        return side

    def _arm_values(self, side: str, q: FloatArray) -> FloatArray:
        self._side(side)
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ConfigurationError(f"{side} arm: expected 7 finite joint values, got {q!r}")
        return q

    def _check_object(self, obj: WorldObject) -> None:
        if not obj.name or obj.name in self.robot.links:
            raise ConfigurationError(
                f"world object name {obj.name!r} is empty or names a robot link; choose another"
            )
        if not np.all(np.isfinite(obj.pose.position)):
            raise ConfigurationError(f"world object {obj.name!r}: its pose is not finite")


def _half_height(obj: WorldObject) -> float:
    """Half the vertical extent of ``obj`` (a box's along its pose's z), m."""
    shape = obj.shape
    if isinstance(shape, Box):
        return float(np.abs(obj.pose.rotation[2, :]) @ np.array(shape.size)) / 2
    if isinstance(shape, Cylinder):
        return float(shape.height / 2 + shape.radius)
    return float(shape.radius)


def _padded(obj: pin.GeometryObject, pad: float) -> pin.GeometryObject:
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


def _se3(pose: Pose) -> pin.SE3:
    return pin.SE3(np.array(pose.rotation), np.array(pose.position))
