"""What the stock states share: the arm and the world they work with, the failure
they report, the pieces' bookkeeping."""

from __future__ import annotations

import logging
from collections.abc import Callable

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.motion import MoveGroup
from rapidbaxter.perception import KnownEnvironment, PerceivedObject
from rapidbaxter.tasks.blackboard import BlackboardKey
from rapidbaxter.tasks.context import TaskContext
from rapidbaxter.tasks.keys import ARM, DEFERRED, PROBLEM

log = logging.getLogger(__name__)


def add_marker(ctx: TaskContext, key: BlackboardKey[tuple], marker: int) -> None:
    ctx.blackboard.update(key, lambda old: (*(old or ()), marker))


def piece_fields(obj: PerceivedObject) -> dict[str, object]:
    return {"marker": obj.marker_id, "colour": obj.colour}


Predicate = Callable[[PerceivedObject], bool]


def arm_of(ctx: TaskContext) -> MoveGroup:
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


def world_of(ctx: TaskContext) -> KnownEnvironment:
    if not isinstance(ctx.world, KnownEnvironment):
        raise ConfigurationError("this state needs ctx.world: the perception's KnownEnvironment")
    return ctx.world


def misses_in_a_row(ctx: TaskContext, marker: int) -> int:
    n = 0
    for e in reversed(ctx.log.events("grasp")):
        if e.data.get("marker") != marker or e.data.get("result") != "missed":
            break
        n += 1
    return n


def failed(ctx: TaskContext, message: str, exc: Exception | None = None) -> str:
    """Leave through ``failure``, saying why on the face, the log and the blackboard."""
    if exc is not None:
        log.warning("%s: %s", message, exc)
    ctx.blackboard.set(PROBLEM, f"{message}: {exc}" if exc is not None else message)
    ctx.face.failure(message)
    return "failure"


def places_made(ctx: TaskContext) -> int:
    """Pieces put down so far in their place or for the other arm: how the scene has
    changed (a piece put back where it was found changes nothing)."""
    return sum(
        e.data.get("result") == "success" and not e.data.get("back", False)
        for e in ctx.log.events("place")
    )


def tried_again(ctx: TaskContext, marker: int) -> bool:
    """Whether a piece was left for later twice with no piece placed in between: tried
    again in a scene that had not changed, it failed again."""
    placed = [p for m, p in ctx.blackboard.get(DEFERRED, ()) if m == marker]
    return len(placed) >= 2 and placed[-1] == placed[-2]


def waiting(ctx: TaskContext, marker: int) -> bool:
    """Whether a piece left for later (``DEFERRED``) still waits for the scene to
    change: no piece has been placed since it was last left."""
    last = [placed for m, placed in ctx.blackboard.get(DEFERRED, ()) if m == marker]
    return bool(last) and places_made(ctx) <= last[-1]
