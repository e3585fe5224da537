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
from collections.abc import Iterable, Iterator, Mapping
from contextlib import AbstractContextManager, contextmanager
from dataclasses import replace

import numpy as np
from readerwriterlock import rwlock

from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES, BaxterDescription, load_description
from rapidbaxter.motion.collision import (
    Box,
    CollisionChecker,
    RobotGeometry,
    robot_geometry,
)
from rapidbaxter.motion.scene_compile import GROUPS, CheckerCache, CompiledScene, SceneCompiler
from rapidbaxter.motion.scene_state import RobotConfiguration, checked_side
from rapidbaxter.motion.world_objects import AttachedObject as AttachedObject
from rapidbaxter.motion.world_objects import WorldObject as WorldObject
from rapidbaxter.robot import FixedObject

DEFAULT_PADDING = 0.01
"""m added around world objects. The planner checks joint paths every 0.01 rad (≈ 1 cm
at the gripper at full reach), so a 1 cm margin keeps points between checks clear."""

HELD_PADDING = 0.005
"""m around a held piece (at most): a piece goes down between its neighbours (2 cm
apart in a colour strip) along a straight, finely checked line, where the path
resolution that :data:`DEFAULT_PADDING` covers does not matter; what is left is the
few millimetres by which the piece's pose in the hand is uncertain."""


def _two_names(method: str, a: object, b: object) -> None:
    if not all(isinstance(n, str) and n for n in (a, b)):
        raise ConfigurationError(f"{method}() takes two names, got {a!r} and {b!r}")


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
        self._version = 0
        self._checkers = CheckerCache(self.model)
        self._world: dict[str, WorldObject] = {}
        self._attached: dict[str, AttachedObject] = {}
        self._allowed: dict[int, tuple[str, str]] = {}
        self._near: dict[int, tuple[str, str, float]] = {}
        self._keys = itertools.count()
        self.state = RobotConfiguration(self.model, self.desc)
        """The robot's joint values as this scene knows them."""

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
        self.state.set_joints(joints)

    def set_arm(self, side: str, q: FloatArray, gripper_opening: float | None = None) -> None:
        """Set one arm's 7 joint values and, optionally, its finger opening (m per finger)."""
        self.state.set_arm(side, q, gripper_opening)

    def arm_joints(self, side: str) -> FloatArray:
        return self.state.arm_joints(side)

    def assume(self, side: str, q: FloatArray) -> AbstractContextManager[None]:
        """In this block, on this thread only, take ``side``'s arm to be at ``q`` rather
        than as set: where the other arm will be when its committed motion ends, for
        planning while it still moves."""
        return self.state.assume(side, q)

    def configuration(self, side: str | None = None, q: FloatArray | None = None) -> FloatArray:
        """The full robot configuration with ``side``'s arm at ``q`` (others as set, or
        as assumed on this thread)."""
        return self.state.configuration(side, q)

    def ee_pose(self, side: str, q: FloatArray | None = None) -> Pose:
        """World pose of ``side``'s end effector at ``q`` (default: as set)."""
        return self.state.ee_pose(side, q)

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
        side = checked_side(side)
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
        _two_names("allow", a, b)
        with self._writing():
            key = next(self._keys)
            self._allowed[key] = (a, b)
        return Allowance(self, key, a, b)

    def allow_near(self, a: str, b: str, padding: float) -> Allowance:
        """Let ``a`` come nearer the world objects ``b`` names than their padding, until
        the allowance is revoked: the pair is still checked, with ``b`` padded by
        ``padding`` (m) instead, when that is less. ``a`` names robot parts as in
        :meth:`allow`; ``b`` a world object, or ``world`` (every world object). For
        motions checked finely where what is near them lies, such as the fingers'
        straight approach between pieces on the table."""
        _two_names("allow_near", a, b)
        if not 0.0 <= padding < 0.2:
            raise ConfigurationError(f"allow_near() padding must be in [0, 0.2) m, got {padding}")
        with self._writing():
            key = next(self._keys)
            self._near[key] = (a, b, float(padding))
        return Allowance(self, key, a, b)

    def _revoke(self, key: int) -> None:
        with self._writing():
            self._allowed.pop(key, None)
            self._near.pop(key, None)

    def allowed(self) -> list[tuple[str, str]]:
        with self._lock.gen_rlock():
            return list(self._allowed.values())

    # ------------------------------------------------------------------ checking

    def checker(self, group: str) -> CollisionChecker:
        """This thread's checker for ``group`` (``left``, ``right`` or ``both``): only
        pairs that can change when that group moves are checked."""
        if group not in GROUPS:
            raise UnknownName("planning group", group, GROUPS)
        return self._checkers.checker(group, lambda: self._version, self._compile)

    def is_free(self, side: str, q: FloatArray) -> bool:
        """Whether ``side``'s arm at ``q`` (the rest as set) is collision-free."""
        return self.checker(side).is_free(self.configuration(side, q))

    def collisions(self, group: str = "both", q: FloatArray | None = None) -> list[tuple[str, str]]:
        """The colliding pairs (by name) with ``group``'s arm at ``q``, or as set."""
        side = group if group in SIDES else None
        return self.checker(group).colliding(self.configuration(side, q))

    # ------------------------------------------------------------------ internals

    def _compile(self) -> CompiledScene:
        # Snapshots first (each dict copy is atomic under the GIL), so that a writer
        # changing the scene meanwhile cannot break the compilation; the version read
        # before them makes the next checker() compile again if it did.
        version = self._version
        world, attached, allowances = dict(self._world), dict(self._attached), dict(self._allowed)
        near = dict(self._near)
        compiler = SceneCompiler(self.robot, self.state.ee_frames, self.padding, self.arm_padding)
        return compiler.compile(version, world, attached, allowances, near)

    def _world_object(self, name: str) -> WorldObject:
        obj = self._world.get(name)
        if obj is None:
            raise UnknownName("world object", name, sorted(self._world))
        return obj

    def _check_object(self, obj: WorldObject) -> None:
        if not obj.name or obj.name in self.robot.links or obj.name == "world":
            raise ConfigurationError(
                f"world object name {obj.name!r} is empty, names a robot link or is "
                "'world' (every world object, for allow_near); choose another"
            )
        if not np.all(np.isfinite(obj.pose.position)):
            raise ConfigurationError(f"world object {obj.name!r}: its pose is not finite")
