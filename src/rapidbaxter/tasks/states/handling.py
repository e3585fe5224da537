"""The states that handle a piece: grasp it, place it, give up on it, say it is all done."""

from __future__ import annotations

import logging
from collections.abc import Callable

from rapidbaxter.errors import ConfigurationError, PlanningError, RobotFailure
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
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.tasks.context import TaskContext, TaskState
from rapidbaxter.tasks.keys import DONE, HELD, LAST_ARM, PLACED, PROBLEM, SKIPPED, TARGET
from rapidbaxter.tasks.states.support import (
    add_marker,
    arm_of,
    failed,
    misses_in_a_row,
    piece_fields,
    world_of,
)

log = logging.getLogger(__name__)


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
        group = arm_of(ctx)
        if TARGET in ctx.blackboard:
            target = ctx.blackboard.get(TARGET)
        else:
            nearest = world_of(ctx).nearest(group.end_effector_pose())
            if nearest is None:
                return failed(ctx, "Nothing to grasp")
            target = nearest
        start = ctx.robot.clock.now()
        try:
            with self.moving(group):
                result = pick(group, target, self.generator, ctx.perception, ctx.face)
        except MissedGrasp as exc:
            log.info("%s", exc)
            ctx.record("grasp", **piece_fields(target), arm=group.side, result="missed",
                       duration=ctx.robot.clock.now() - start, message=str(exc))  # fmt: skip
            misses = misses_in_a_row(ctx, target.marker_id)
            if misses >= self.max_misses:
                return failed(ctx, f"Missed the {target.colour} piece {misses} times")
            return "missed"
        except RobotFailure as exc:
            if exc.fatal:
                raise
            # With both arms at once, no way to the piece may be the other arm's doing:
            # "blocked", not an attempt (the gripper never moved); the arm waits and
            # tries again, and YieldToTheOtherArm logs the failure if it never gets one.
            kind = "blocked" if group.coordinator is not None and isinstance(
                exc, PlanningError) else "grasp"  # fmt: skip
            ctx.record(kind, **piece_fields(target), arm=group.side, result="failure",
                       duration=ctx.robot.clock.now() - start, message=str(exc))  # fmt: skip
            return failed(ctx, f"Cannot grasp the {target.colour} piece", exc)
        ctx.record(
            "grasp", **piece_fields(target), arm=group.side, result="success",
            duration=ctx.robot.clock.now() - start, stage_retries=result.retries,
            grasp=result.choice.grasp.label,
        )  # fmt: skip
        ctx.blackboard.set(HELD, target)
        ctx.blackboard.set(LAST_ARM, group.side)
        return "success"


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
        group = arm_of(ctx)
        held = ctx.blackboard.get(HELD)
        try:
            with self.moving(group):
                pose = place(group, held, self.where, ctx.perception, ctx.face)
        except DroppedPiece as exc:
            ctx.record(
                "place", **piece_fields(held), arm=group.side, result="dropped", message=str(exc)
            )
            ctx.blackboard.pop(HELD)
            return "dropped"
        except RobotFailure as exc:
            if exc.fatal:
                raise
            ctx.record(
                "place", **piece_fields(held), arm=group.side, result="failure", message=str(exc)
            )
            return failed(ctx, f"Cannot put the {held.colour} piece down", exc)
        final = not isinstance(self.where, PlaceGenerator) or self.where.final(held)
        ctx.record("place", **piece_fields(held), arm=group.side, result="success", final=final,
                   at=[round(float(v), 4) for v in pose.position])  # fmt: skip
        ctx.blackboard.pop(HELD)
        ctx.blackboard.set(PLACED, held)
        if final:
            add_marker(ctx, DONE, held.marker_id)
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
        add_marker(ctx, SKIPPED, target.marker_id)
        ctx.record("skip", **piece_fields(target), reason=reason)
        ctx.face.show(Faces.SAD, f"Leaving the {target.colour} piece: I cannot take it")
        return "success"


class Done(TaskState):
    """Says on the face that the work is done."""

    def handle(self, ctx: TaskContext) -> str:
        ctx.face.show(Faces.HAPPY, "All done!")
        return "success"
