"""The stock states (thesis §4.4): search, focus, grasp, place, decide arm, leave the
shared area. They read and write the blackboard under the keys below, so that a
machine of them needs no glue: search chooses ``TARGET``, focus refines it, grasp
holds it (``HELD``), place puts it down."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from rapidbaxter.errors import ConfigurationError, RobotFailure
from rapidbaxter.geometry import Pose
from rapidbaxter.hri import Faces
from rapidbaxter.manipulation import (
    DroppedPiece,
    GraspGenerator,
    MissedGrasp,
    PlaceGenerator,
    TopGrasp,
    pick,
    place,
)
from rapidbaxter.model import Kinematics
from rapidbaxter.motion import BlindSearch, MoveGroup, SearchArea, SearchOptions
from rapidbaxter.perception import KnownEnvironment, PerceivedObject
from rapidbaxter.tasks.context import BlackboardKey, TaskContext, TaskState

log = logging.getLogger(__name__)

TARGET = BlackboardKey("target", PerceivedObject)
"""The object the next states work on."""
HELD = BlackboardKey("held", PerceivedObject)
"""The object in a gripper."""
ARM = BlackboardKey("arm", str)
"""The arm that works on ``TARGET`` (set by ``DecideArmState``; default: the only one)."""
LAST_ARM = BlackboardKey("last_arm", str)
"""The arm that worked last (for ``LeaveSharedAreaState``)."""
DONE = BlackboardKey("done", tuple)
"""Marker ids of the pieces placed (a search looks past them)."""
SKIPPED = BlackboardKey("skipped", tuple)
"""Marker ids of the pieces given up on (``SkipTargetState``; a search looks past them)."""
PROBLEM = BlackboardKey("problem", str)
"""Why the last state that failed did (for the face, the log and the user)."""


def _add_marker(ctx: TaskContext, key: BlackboardKey[tuple], marker: int) -> None:
    ctx.blackboard.set(key, (*ctx.blackboard.get(key, ()), marker))


def _piece(obj: PerceivedObject) -> dict[str, object]:
    return {"marker": obj.marker_id, "colour": obj.colour}


Predicate = Callable[[PerceivedObject], bool]


def _arm(ctx: TaskContext) -> MoveGroup:
    side = ctx.blackboard.get(ARM, "")
    if not side:
        if len(ctx.moves) != 1:
            raise ConfigurationError(
                "more than one move group and no ARM on the blackboard: put DecideArmState "
                "before this state, or give the context one move group"
            )
        side = next(iter(ctx.moves))
    if side not in ctx.moves:
        raise ConfigurationError(f"no move group for the {side} arm in the context")
    return ctx.moves[side]


def _world(ctx: TaskContext) -> KnownEnvironment:
    if not isinstance(ctx.world, KnownEnvironment):
        raise ConfigurationError("this state needs ctx.world: the perception's KnownEnvironment")
    return ctx.world


class SearchState(TaskState):
    """Sweeps the cameras over ``area`` until the world holds an object inside the area
    matching ``predicate``; it becomes ``TARGET``: the least by ``order`` (a sort key
    of the object; by default the one nearest the table's near edge). Pieces already
    placed (``DONE``) or given up on (``SKIPPED``) are looked past. Outcomes:
    ``found``, ``not_found`` (the sweep ended without one)."""

    outcomes = ("found", "not_found")

    def __init__(
        self,
        area: SearchArea,
        predicate: Predicate | None = None,
        sides: Sequence[str] | None = None,
        options: SearchOptions | None = None,
        order: Callable[[PerceivedObject], Any] | None = None,
    ) -> None:
        super().__init__()
        self.area, self.predicate, self.sides, self.options = area, predicate, sides, options
        self.order = order or (lambda o: float(o.position[0]))

    def handle(self, ctx: TaskContext) -> str:
        world = _world(ctx)
        extra = self.predicate or (lambda o: True)
        past = {*ctx.blackboard.get(DONE, ()), *ctx.blackboard.get(SKIPPED, ())}

        def wanted(o: PerceivedObject) -> bool:
            return o.marker_id not in past and _inside(self.area, o.position) and extra(o)

        found = [o for o in world.objects() if wanted(o)]
        if not found:
            ctx.face.show(Faces.SEARCHING, "Looking for pieces")
            groups = [ctx.moves[s] for s in (self.sides or ctx.moves)]
            # The search's own thread moves the robot (and the clock), and stops it at
            # the step of robot time when perception has one.
            search = BlindSearch(groups, self.options).start(
                self.area, self.sides, until=lambda: any(wanted(o) for o in world.objects())
            )
            self.wait(search)
            found = [o for o in world.objects() if wanted(o)]
        if not found:
            return "not_found"
        target = min(found, key=self.order)
        ctx.blackboard.set(TARGET, target)
        ctx.face.show(Faces.HAPPY, f"Found a {target.colour} piece")
        return "found"


def _inside(area: SearchArea, point: np.ndarray) -> bool:
    local = area.corner.inverse().transform_point(point)
    return bool(0.0 <= local[0] <= area.width and 0.0 <= local[1] <= area.height)


class FocusState(TaskState):
    """Moves a hand camera above ``TARGET`` at ``height``, offset so the fingers do not
    hide it (thesis figure 31), and waits until its estimate is steady (moves less than
    ``steady`` m between looks); ``TARGET`` is updated."""

    def __init__(self, height: float = 0.20, steady: float = 0.002, looks: int = 3) -> None:
        super().__init__()
        self.height, self.steady, self.looks = height, steady, looks

    def handle(self, ctx: TaskContext) -> str:
        world = _world(ctx)
        group = _arm(ctx)
        target = ctx.blackboard.get(TARGET)
        ctx.face.show(Faces.CONCENTRATING, f"Taking a closer look at the {target.colour} piece")
        search = BlindSearch([group], SearchOptions(height=self.height))
        area = SearchArea(Pose(np.array([0.0, 0.0, target.position[2] - 0.0096])), 1.0, 1.0)
        last = target.position
        for _ in range(self.looks):
            cam_at = np.array(
                [target.position[0], target.position[1], area.corner.position[2] + self.height]
            )
            moved = False
            for ee in search.ee_targets(group.side, cam_at, area):
                try:
                    self.wait(group.execute(group.plan_to_pose(ee), wait=False))  # type: ignore[arg-type]
                    moved = True
                    break
                except RobotFailure as exc:
                    if exc.fatal:
                        raise
                    log.info("focus: %s", exc)
            if not moved:
                return "failure"
            self.sleep(ctx, 1.0)  # perception refines from still images
            try:
                target = world.get(target.marker_id)
            except ConfigurationError:
                return "failure"  # lost sight of it
            ctx.blackboard.set(TARGET, target)
            if float(np.linalg.norm(target.position - last)) < self.steady:
                break
            last = target.position
        return "success"


class GraspState(TaskState):
    """Grasps ``TARGET`` (or the object nearest the gripper) with a ``GraspGenerator``.
    Outcomes: ``success`` (now ``HELD``), ``missed`` (closed on nothing: locate it
    again), ``failure`` (no grasp reachable, no plan, or missed ``max_misses`` times in
    a row; the reason is in ``PROBLEM``). Each attempt is logged as a ``grasp`` event."""

    outcomes = ("success", "missed", "failure")

    def __init__(self, generator: GraspGenerator | None = None, max_misses: int = 3) -> None:
        super().__init__()
        if max_misses < 1:
            raise ConfigurationError(f"GraspState max_misses must be ≥ 1, got {max_misses}")
        self.generator = generator or TopGrasp()
        self.max_misses = max_misses

    def handle(self, ctx: TaskContext) -> str:
        group = _arm(ctx)
        if TARGET in ctx.blackboard:
            target = ctx.blackboard.get(TARGET)
        else:
            nearest = _world(ctx).nearest(group.end_effector_pose())
            if nearest is None:
                return _failed(ctx, "Nothing to grasp")
            target = nearest
        start = ctx.robot.clock.now()
        try:
            result = pick(group, target, self.generator, ctx.perception, ctx.face)
        except MissedGrasp as exc:
            log.info("%s", exc)
            ctx.record("grasp", **_piece(target), arm=group.side, result="missed",
                       duration=ctx.robot.clock.now() - start, message=str(exc))  # fmt: skip
            misses = _misses_in_a_row(ctx, target.marker_id)
            if misses >= self.max_misses:
                return _failed(ctx, f"Missed the {target.colour} piece {misses} times")
            return "missed"
        except RobotFailure as exc:
            if exc.fatal:
                raise
            ctx.record("grasp", **_piece(target), arm=group.side, result="failure",
                       duration=ctx.robot.clock.now() - start, message=str(exc))  # fmt: skip
            return _failed(ctx, f"Cannot grasp the {target.colour} piece", exc)
        ctx.record(
            "grasp", **_piece(target), arm=group.side, result="success",
            duration=ctx.robot.clock.now() - start, stage_retries=result.retries,
            grasp=result.choice.grasp.label,
        )  # fmt: skip
        ctx.blackboard.set(HELD, target)
        ctx.blackboard.set(LAST_ARM, group.side)
        return "success"


def _misses_in_a_row(ctx: TaskContext, marker: int) -> int:
    n = 0
    for e in reversed(ctx.log.events("grasp")):
        if e.data.get("marker") != marker or e.data.get("result") != "missed":
            break
        n += 1
    return n


def _failed(ctx: TaskContext, message: str, exc: Exception | None = None) -> str:
    """Leave through ``failure``, saying why on the face, the log and the blackboard."""
    if exc is not None:
        log.warning("%s: %s", message, exc)
    ctx.blackboard.set(PROBLEM, f"{message}: {exc}" if exc is not None else message)
    ctx.face.failure(message)
    return "failure"


class PlaceState(TaskState):
    """Places ``HELD`` with a ``PlaceGenerator`` (or any callable giving a pose); the
    piece then counts as ``DONE``. Outcomes: ``success``, ``dropped`` (it slipped out
    on the way: locate it again), ``failure`` (no way to put it down; the reason is in
    ``PROBLEM``). Logged as a ``place`` event."""

    outcomes = ("success", "dropped", "failure")

    def __init__(self, where: PlaceGenerator | Callable[[PerceivedObject], Pose]) -> None:
        super().__init__()
        self.where = where

    def handle(self, ctx: TaskContext) -> str:
        group = _arm(ctx)
        held = ctx.blackboard.get(HELD)
        try:
            pose = place(group, held, self.where, ctx.perception, ctx.face)
        except DroppedPiece as exc:
            ctx.record("place", **_piece(held), arm=group.side, result="dropped", message=str(exc))
            ctx.blackboard.pop(HELD)
            return "dropped"
        except RobotFailure as exc:
            if exc.fatal:
                raise
            ctx.record("place", **_piece(held), arm=group.side, result="failure", message=str(exc))
            return _failed(ctx, f"Cannot put the {held.colour} piece down", exc)
        final = not isinstance(self.where, PlaceGenerator) or self.where.final(held)
        ctx.record("place", **_piece(held), arm=group.side, result="success", final=final,
                   at=[round(float(v), 4) for v in pose.position])  # fmt: skip
        ctx.blackboard.pop(HELD)
        if final:
            _add_marker(ctx, DONE, held.marker_id)
        if TARGET in ctx.blackboard:
            ctx.blackboard.pop(TARGET)
        ctx.blackboard.set(LAST_ARM, group.side)
        return "success"


class SkipTargetState(TaskState):
    """Gives up on ``TARGET`` (after a grasp ``failure``: out of reach, no plan): it is
    added to ``SKIPPED``, so the next search looks past it, and the face says why."""

    def handle(self, ctx: TaskContext) -> str:
        target = ctx.blackboard.pop(TARGET)
        reason = ctx.blackboard.pop(PROBLEM, "")
        _add_marker(ctx, SKIPPED, target.marker_id)
        ctx.record("skip", **_piece(target), reason=reason)
        ctx.face.show(Faces.SAD, f"Leaving the {target.colour} piece: I cannot take it")
        return "success"


class DecideArmState(TaskState):
    """Chooses the arm for ``TARGET`` (thesis §4.4): each arm owns its side of the
    table (``y`` > ``border`` is the left arm's); a target within ``threshold`` of the
    border goes to the arm whose gripper is nearer, or, given ``owner`` (the arm that
    can put the piece where it belongs, e.g. ``BoxPlace.arm_for``), to that arm: both
    reach the shared area. Sets ``ARM``; the outcome is the arm (``left``/``right``),
    so a machine can route to each arm's own states."""

    outcomes = ("left", "right", "failure")

    def __init__(
        self,
        border: float = 0.0,
        threshold: float = 0.08,
        owner: Callable[[PerceivedObject], str | None] | None = None,
    ) -> None:
        super().__init__()
        self.border, self.threshold, self.owner = border, threshold, owner

    def handle(self, ctx: TaskContext) -> str:
        target = ctx.blackboard.get(TARGET)
        side = self.decide(target, ctx.moves)
        ctx.blackboard.set(ARM, side)
        return side

    def decide(self, target: PerceivedObject, moves: Mapping[str, MoveGroup] | None) -> str:
        """The arm for ``target``; ``moves`` gives the grippers' positions near the border
        (None: by side only)."""
        y = float(target.position[1])
        if abs(y - self.border) > self.threshold or not moves:
            return "left" if y > self.border else "right"
        owner = self.owner(target) if self.owner is not None else None
        if owner in moves:
            return str(owner)
        dist = {
            s: float(np.linalg.norm(g.end_effector_pose().position - target.position))
            for s, g in moves.items()
        }
        return min(dist, key=dist.__getitem__)


class OtherArmState(TaskState):
    """After the ``ARM`` arm gave up on ``TARGET`` (no grasp it can reach, missed too
    often), hands the piece to an arm that has not given up on it (first in
    ``ctx.moves`` order); the arm that gave up first moves to ``home``, out of the
    other's way (measured: the arm left hovering over the piece was what blocked every
    grasp of the other). Outcomes: the arm (``left``/``right``; sets ``ARM``), or
    ``skip`` when every arm has given up on it (the reason is in ``PROBLEM``)."""

    outcomes = ("left", "right", "skip", "failure")

    def __init__(self, home: str = "ready") -> None:
        super().__init__()
        self.home = home
        self._gave_up: dict[int, set[str]] = {}  # marker → arms that gave up on it

    def handle(self, ctx: TaskContext) -> str:
        target = ctx.blackboard.get(TARGET)
        gave_up = self._gave_up.setdefault(target.marker_id, set())
        last = ctx.blackboard.get(ARM)
        gave_up.add(last)
        others = [s for s in ctx.moves if s not in gave_up]
        if not others:
            ctx.blackboard.set(PROBLEM, f"no arm can take the {target.colour} piece")
            return "skip"
        ctx.moves[last].move_to_named(self.home)
        ctx.blackboard.set(ARM, others[0])
        ctx.face.show(
            Faces.CONCENTRATING, f"Trying the {others[0]} arm on the {target.colour} piece"
        )
        return others[0]


class LeaveSharedAreaState(TaskState):
    """If the arm that worked last has its gripper within ``half_width`` of the border,
    it moves to the middle of its own side, so the other arm finds the shared area
    free (thesis §2.4.2, figure 10)."""

    def __init__(self, border: float = 0.0, half_width: float = 0.10, home: str = "ready") -> None:
        super().__init__()
        self.border, self.half_width, self.home = border, half_width, home

    def handle(self, ctx: TaskContext) -> str:
        side = ctx.blackboard.get(LAST_ARM, "")
        if not side or side not in ctx.moves:
            return "success"
        group = ctx.moves[side]
        if abs(float(group.end_effector_pose().position[1]) - self.border) < self.half_width:
            group.move_to_named(self.home)
        return "success"


def reaches_into(group: MoveGroup, border: float, half_width: float) -> bool:
    """Whether any of the arm's forearm, wrist or gripper is within ``half_width`` of
    the border (``y = border``), where the other arm may have to go."""
    desc = group.scene.desc
    arm = desc.arm(group.side)
    q = dict(zip(arm.joints, group.arm.joint_positions, strict=True))
    kin = Kinematics(desc)
    links = (f"{group.side}_lower_forearm", f"{group.side}_wrist", arm.ee_link)
    return any(
        abs(float(kin.frame_pose(link, q).position[1]) - border) < half_width for link in links
    )


class ClearTheWayState(TaskState):
    """Before the ``ARM`` arm works, every other arm reaching into the middle band
    (within ``half_width`` of the border; the untucked pose does, its forearm 18 cm from
    the middle) turns aside to ``home``: with the two arms colliding, the untucked
    right forearm blocked the left arm's hand-over at the border (measured in the dual
    demo)."""

    def __init__(self, border: float = 0.0, half_width: float = 0.25, home: str = "parked") -> None:
        super().__init__()
        self.border, self.half_width, self.home = border, half_width, home

    def handle(self, ctx: TaskContext) -> str:
        side = ctx.blackboard.get(ARM)
        for other, group in ctx.moves.items():
            if other != side and reaches_into(group, self.border, self.half_width):
                group.move_to_named(self.home)
        return "success"
        group = ctx.moves[side]
        if abs(float(group.end_effector_pose().position[1]) - self.border) < self.half_width:
            group.move_to_named(self.home)
        return "success"
