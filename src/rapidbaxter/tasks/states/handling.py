"""The states that handle a piece: grasp it, place it, give up on it, say it is all done."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import partial

import numpy as np

from rapidbaxter.errors import ConfigurationError, PlanningError, RobotFailure
from rapidbaxter.geometry import Pose
from rapidbaxter.hri import Faces
from rapidbaxter.manipulation import (
    AimAcross,
    DroppedPiece,
    FellOutOfPlace,
    GraspGenerator,
    GraspNotTried,
    MissedGrasp,
    NoGraspReachable,
    PlaceGenerator,
    PlaceNotTried,
    default_grasp,
    pick,
    place,
)
from rapidbaxter.motion import MoveGroup
from rapidbaxter.perception import KnownEnvironment, PerceivedObject
from rapidbaxter.tasks.context import TaskContext, TaskState
from rapidbaxter.tasks.keys import (
    DEFERRED,
    DONE,
    HELD,
    IN_THE_WAY,
    LAST_ARM,
    PLACED,
    PROBLEM,
    SKIPPED,
    TARGET,
)
from rapidbaxter.tasks.states.support import (
    add_marker,
    arm_of,
    failed,
    misses_in_a_row,
    piece_fields,
    places_made,
    world_of,
)

log = logging.getLogger(__name__)


@dataclass
class _TooHigh:
    """A miss that may show the ``side`` arm's fingers ``dz`` m too high at ``at``."""

    side: str
    marker: int
    at: np.ndarray
    dz: float
    since: float = 0.0  # robot time of the miss
    confirmed: bool = False  # the piece found again where it was missed
    seen: float | None = None  # m the arm's own camera saw the piece below the table


SAME_SPOT = 0.025
"""m: a piece found again within this of where the fingers missed it was there then.
A piece the fingers pushed away as they closed, or one moved (4 cm in the stock-states
test), is found further away. Not less: from one view to the next an uncalibrated
arm's estimates differ by more than the piece moved (harsh random seed 2 at b0a3657:
the missed pieces truly 0-7 mm from where the fingers closed, found again 16.2-22.7 mm
from the missed spot in 5 of 6 checks). At 8 mm the lowering was kept off there; at
25 mm seed 2's six layouts took 55 grasps, 15 missed, 5 of 6 episodes sorting every
piece (62, 22 and 3 of 6 at 8 mm), no finger on the table."""
TOO_HIGH_RADIUS = 0.10
"""m around a grasp that found the fingers too high within which later grasps by that
arm go as much lower. Measured, harsh seed 2's right arm: its height error changes by
11 mm over 40 cm of the table, about 3 mm in 10 cm."""
TOO_HIGH_FADE = 0.03
"""m less lowering per m beyond :data:`TOO_HIGH_RADIUS`: 3 mm in 10 cm, the same
measured change of the height error. Fingers that were too high at the miss are, that
far away, too high by at most that much less, and so lowered by that much less they
clear the table by as much as at the radius. Measured, harsh seed 2 at 781c3e3: 5 of
its 15 misses were 14.5-22 cm from an earlier one seen again where it was missed, and
the fingers closed 10.1-12.7 mm above the piece's centre, unlowered (holds: 5.9-10.2).
With this fade and any look counting as seen again, its six layouts took 50 grasps, 10
missed (55 and 15 before), 4 of 6 episodes sorting every piece (5: in rotated, a piece
held after a faded lowering slipped out on the way), no finger on the table."""
TOO_HIGH_MAX = 0.012
"""m lower at most: with the arm as planned, the fingertips would then be 5.6 mm into
the table, but at least two misses that showed them too high are needed to get there
(``HIGH_IF_NOTHING``: closing on nothing, they were 12.8 mm or more too high)."""
LOWER_MAX = 0.025
"""m lower at most, carried over by the camera (see :meth:`GraspState.lower_at`):
harsh seed 8's right fingers closed up to 24.9 mm too high."""
SEEN_SHARE = 0.5
"""Of how far below the table the arm's own hand camera sees a piece, the share its
grasps go lower before any miss (:data:`SEEN_LOWER_MAX` at most). The camera rides on
the hand, so what it sees below the table is the hand's height error there plus its
mount's error: measured against the simulator's truth at 3753c5d (the fingers' height
error at the close, 23 grasps), realistic crowded boxes seed 3's right arm: seen
-3.1 to -1.7 mm, the hand -1.7 to -1.0 mm; realistic centre seed 8's: seen 5.9-9.9 mm,
the hand 4.6-7.6 mm too high, holding the brick by its top 3.5-6.5 mm, and a piece
held so slipped out on its transport; harsh random seed 4's: seen 23.5-25.5 mm (its
mount off), the hand 4.0-6.0 mm too high. Half of it, as the mount's share is not
known before a miss."""
SEEN_LOWER_MAX = 0.004
"""m lower at most by the camera's view alone: were all of it the camera's error, the
fingertips would still end 2.4 mm above the table (6.4 mm as planned)."""
BACK = 0.01
"""m: a piece put down this near where it was found was put back (no change)."""


class GraspState(TaskState):
    """Grasps ``TARGET`` (or the object nearest the gripper) with a ``GraspGenerator``.
    Outcomes: ``success`` (now ``HELD``), ``missed`` (closed on nothing: locate it
    again), ``failure`` (no grasp reachable, no plan, or missed ``max_misses`` times in
    a row; the reason is in ``PROBLEM``). Each attempt is logged as a ``grasp`` event.

    A miss that may show the fingers were too high (they closed on nothing, or lost the
    piece on the lift: :attr:`MissedGrasp.high`) is remembered where it happened, per
    arm. Once a look since shows the piece where it was missed (within
    :data:`SAME_SPOT`: it was there, under the fingers, not moved away; the world
    model's estimates are checked before every grasp, whichever piece it is), grasps
    by that arm within :data:`TOO_HIGH_RADIUS` go that much lower (added up,
    :data:`TOO_HIGH_MAX` at most), and further away less (:data:`TOO_HIGH_FADE`). An
    uncalibrated arm's height error changes slowly over the table, so the next try at
    the piece, and at the pieces around it, is taken where the fingers hold it. A piece
    found elsewhere was missed for that reason.

    Where the arm's own hand camera saw both pieces — the one missed and the one to
    grasp — the lowering is carried over by how much lower that camera saw the one than
    the other, instead of fading with distance (:meth:`lower_at`). Before any miss, a
    piece that camera sees below the table is grasped half as much lower, 4 mm at most:
    the hand is likely that high there.

    With ``aim`` (the default), each arm's grasps move across the fingers by how far
    off its hand camera saw the pieces its fingers held, and, the fingers open around
    the piece, the hand centres it if that camera sees it off (:class:`AimAcross`; the
    grasp event's ``aimed_mm`` and ``centred_mm``)."""

    outcomes = ("success", "missed", "failure")

    def __init__(
        self, generator: GraspGenerator | None = None, max_misses: int = 3, aim: bool = True
    ) -> None:
        super().__init__()
        if max_misses < 1:
            raise ConfigurationError(f"GraspState max_misses must be ≥ 1, got {max_misses}")
        self.generator = generator or default_grasp()
        self.aim = AimAcross() if aim else None
        self.max_misses = max_misses
        self._too_high: list[_TooHigh] = []

    def lower_at(self, side: str, where: np.ndarray, seen: float | None = None) -> float:
        """m the ``side`` arm's grasps at ``where`` (x, y) go lower than planned;
        ``seen``: m that arm's hand camera sees the piece there below the table (None:
        not that camera's estimate).

        The camera rides on the hand: what the arm's model gets wrong (its joint
        offsets) puts the camera too, and so the pieces it sees, lower than they are,
        as the hand is higher than the model says. Its mount's error adds the same
        amount everywhere, so how much lower the camera sees one piece than another is
        how much higher the hand is at the one than at the other, wherever they are
        (:data:`LOWER_MAX` at most). Measured against the simulator's truth at b29ace0
        (harsh random seed 8's right arm, 7 pieces): the camera's depth below the table
        at the last look and the fingers' height error at the close differed by -1.3 to
        +1.6 mm, the height error 11.3-23.7 mm; but one camera seeing the pieces 25 mm
        low is not an arm 25 mm too high (seed 4's right camera, its mount 17 mm off,
        sees them so, and the hand is 4-6 mm too high), so only a miss tells how high
        the hand is. Before one, the grasps go :data:`SEEN_SHARE` of what the camera
        sees below the table lower, :data:`SEEN_LOWER_MAX` at most."""
        lower = 0.0 if seen is None else min(max(SEEN_SHARE * seen, 0.0), SEEN_LOWER_MAX)
        for m in self._too_high:
            if m.confirmed and m.side == side:
                if m.seen is not None and seen is not None:
                    lower = max(lower, min(m.dz + seen - m.seen, LOWER_MAX))
                else:
                    beyond = max(0.0, float(np.linalg.norm(m.at - where[:2])) - TOO_HIGH_RADIUS)
                    lower = max(lower, m.dz - TOO_HIGH_FADE * beyond)
        return lower

    def _seen(self, group: MoveGroup, obj: PerceivedObject) -> float | None:
        """m the arm's own hand camera sees ``obj`` below the table (None: another
        camera's estimate)."""
        if obj.camera != group.arm.camera.name:
            return None
        return self.generator.seen_below(obj, group.scene)

    def _lower_for(self, group: MoveGroup, obj: PerceivedObject) -> float:
        return self.lower_at(group.side, obj.position, self._seen(group, obj))

    def _found_again(self, side: str, seen: Iterable[PerceivedObject]) -> None:
        """The misses by ``side`` of pieces in ``seen`` that an image taken since the
        miss showed where they were missed: the fingers were too high there. Any piece
        seen, not only the one to grasp now: the arm's next grasp may be of another,
        near it."""
        now = {o.marker_id: o for o in seen}
        for m in self._too_high:
            o = now.get(m.marker)
            if m.side == side and not m.confirmed and o is not None and o.last_seen >= m.since:
                m.confirmed = float(np.linalg.norm(m.at - o.position[:2])) < SAME_SPOT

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
        seen = ctx.world.objects() if isinstance(ctx.world, KnownEnvironment) else []
        self._found_again(group.side, [*seen, target])
        lower = self._lower_for(group, target)
        generator = self.generator.lowered(lower) if lower else self.generator
        try:
            with self.moving(group):
                result = pick(
                    group, target, generator, ctx.perception, ctx.face, self.aim,
                    lower_for=partial(self._lower_for, group),
                )  # fmt: skip
        except MissedGrasp as exc:
            log.info("%s", exc)
            lower = exc.lowered
            if exc.high:
                # Lower there by as much again, up to TOO_HIGH_MAX; never less than a
                # camera's carried-over lowering that missed.
                dz = max(min(lower + exc.high, TOO_HIGH_MAX), lower)
                at = np.array(target.position[:2])
                by = self._seen(group, exc.estimate or target)
                self._too_high.append(
                    _TooHigh(group.side, target.marker_id, at, dz, ctx.robot.clock.now(), seen=by)
                )
            ctx.record("grasp", **piece_fields(target), arm=group.side, result="missed",
                       duration=ctx.robot.clock.now() - start, message=str(exc),
                       **({"lowered_mm": round(lower * 1000, 1)} if lower else {}))  # fmt: skip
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
            # Not when there is no grasp even with the other arm parked: a failure now.
            in_the_way = group.coordinator is not None and isinstance(exc, PlanningError)
            if isinstance(exc, NoGraspReachable) and exc.other_arm is False:
                in_the_way = False
            if group.coordinator is not None:
                ctx.blackboard.set(IN_THE_WAY, in_the_way)
            kind = "blocked" if in_the_way else "grasp"
            # ``unmoved``: no way before the fingers went down, nothing touched (the
            # table is as it was).
            ctx.record(kind, **piece_fields(target), arm=group.side, result="failure",
                       duration=ctx.robot.clock.now() - start, message=str(exc),
                       unmoved=isinstance(exc, GraspNotTried))  # fmt: skip
            return failed(ctx, f"Cannot grasp the {target.colour} piece", exc)
        ctx.record(
            "grasp", **piece_fields(target), arm=group.side, result="success",
            duration=ctx.robot.clock.now() - start, stage_retries=result.retries,
            grasp=result.choice.grasp.label,
            **({"aimed_mm": round(result.across * 1000, 1)} if result.across else {}),
            **({"centred_mm": round(result.centred * 1000, 1)} if result.centred else {}),
            **({"lowered_mm": round(result.lowered * 1000, 1)} if result.lowered else {}),
        )  # fmt: skip
        ctx.blackboard.set(HELD, target)
        ctx.blackboard.set(LAST_ARM, group.side)
        return "success"


class PlaceState(TaskState):
    """Places ``HELD`` with a ``PlaceGenerator`` (or any callable giving a pose); the
    piece then counts as ``DONE``. Outcomes: ``success``, ``dropped`` (it slipped out
    on the way, or was seen outside its place once let go: locate it again),
    ``failure`` (no way to put it down; the reason is in ``PROBLEM``). Logged as a
    ``place`` event."""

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
            # ``fell_out``: let go, and seen afterwards outside where it belongs.
            fell = {"fell_out": True} if isinstance(exc, FellOutOfPlace) else {}
            ctx.record("place", **piece_fields(held), arm=group.side, result="dropped",
                       message=str(exc), **fell)  # fmt: skip
            ctx.blackboard.pop(HELD)
            return "dropped"
        except RobotFailure as exc:
            if exc.fatal:
                raise
            # ``unmoved``: no way down before the arm moved, nothing touched.
            ctx.record("place", **piece_fields(held), arm=group.side, result="failure",
                       message=str(exc), unmoved=isinstance(exc, PlaceNotTried))  # fmt: skip
            return failed(ctx, f"Cannot put the {held.colour} piece down", exc)
        final = not isinstance(self.where, PlaceGenerator) or self.where.final(held)
        # Put back where it was found (for want of room): the scene has not changed.
        moved = float(np.linalg.norm(pose.position[:2] - held.position[:2]))
        back = {"back": True} if not final and moved < BACK else {}
        ctx.record("place", **piece_fields(held), arm=group.side, result="success", final=final,
                   at=[round(float(v), 4) for v in pose.position], **back)  # fmt: skip
        ctx.blackboard.pop(HELD)
        ctx.blackboard.set(PLACED, held)
        if final:
            add_marker(ctx, DONE, held.marker_id)
        if TARGET in ctx.blackboard:
            ctx.blackboard.pop(TARGET)
        ctx.blackboard.set(LAST_ARM, group.side)
        return "success"


class AimAtPlaced(TaskState):
    """Makes the piece put down last (``PLACED``) the ``TARGET`` again, where it now
    lies: after a put-back, for the states that leave it for later or give it to the
    other arm."""

    def handle(self, ctx: TaskContext) -> str:
        if PLACED not in ctx.blackboard:
            return failed(ctx, "No piece was put down to aim at")
        ctx.blackboard.set(TARGET, ctx.blackboard.get(PLACED))
        return "success"


class SkipTargetState(TaskState):
    """Leaves ``TARGET`` (after a grasp ``failure``: out of reach, no plan, a
    neighbour in the fingers' way) for later: it goes into ``DEFERRED``, and searches
    look past it until another piece has been placed (the scene has changed, the
    neighbour may be gone). The ``tries``-th time it is given up on for good
    (``SKIPPED``). The face says which; each is logged (``defer``, ``skip``)."""

    def __init__(self, tries: int = 5) -> None:
        super().__init__()
        if tries < 1:
            raise ConfigurationError(f"SkipTargetState tries must be ≥ 1, got {tries}")
        self.tries = tries

    def handle(self, ctx: TaskContext) -> str:
        target = ctx.blackboard.pop(TARGET)
        reason = ctx.blackboard.pop(PROBLEM, "")
        marker = target.marker_id
        before = sum(m == marker for m, _ in ctx.blackboard.get(DEFERRED, ()))
        if before + 1 < self.tries:
            placed = places_made(ctx)
            ctx.blackboard.update(DEFERRED, lambda old: (*(old or ()), (marker, placed)))
            ctx.record("defer", **piece_fields(target), reason=reason, placed=placed)
            ctx.face.show(Faces.CONFUSED, f"I cannot take the {target.colour} piece yet: "
                          "the others first")  # fmt: skip
            return "success"
        add_marker(ctx, SKIPPED, marker)
        ctx.record("skip", **piece_fields(target), reason=reason)
        why = reason.split(":")[0] if reason else "I cannot take it"
        ctx.face.show(Faces.SAD, f"Leaving the {target.colour} piece: {why}")
        return "success"


class Done(TaskState):
    """Ends the work, saying so on the face — when it is done: every piece seen (in the
    world model, or worked on) is ``DONE``, or, with ``wanted``, every piece seen that
    the demo wants (a predicate of the perceived piece; a piece worked on and no longer
    perceived counts as wanted). Otherwise it leaves through ``failure``: ``PROBLEM``,
    the face and a ``left`` event say which pieces are left and why."""

    def __init__(self, wanted: Callable[[PerceivedObject], bool] | None = None) -> None:
        super().__init__()
        self.wanted = wanted

    def handle(self, ctx: TaskContext) -> str:
        left = pieces_left(ctx)
        if self.wanted is not None and isinstance(ctx.world, KnownEnvironment):
            seen = ctx.world.snapshot()
            left = [
                p for p in left
                if not isinstance(m := p["marker"], int) or m not in seen or self.wanted(seen[m])
            ]  # fmt: skip
        if not left:
            ctx.face.show(Faces.HAPPY, "All done!")
            return "success"
        ctx.record("left", pieces=left)
        what = "; ".join(f"the {p['colour']} piece {p['marker']}: {p['why']}" for p in left)
        ctx.blackboard.set(PROBLEM, f"{len(left)} pieces not sorted: {what}")
        colours = ", ".join(str(p["colour"]) for p in left)
        ctx.face.show(Faces.SAD, f"Not done: {len(left)} left ({colours})")
        return "failure"


def pieces_left(ctx: TaskContext) -> list[dict[str, object]]:
    """The pieces seen and not ``DONE``, each with what became of it (``why``, and as a
    word, ``what``: ``given_up``, ``dropped``, ``missed``, ``unplaceable``,
    ``handed_over`` or ``seen``), from the last thing that happened to it."""
    done: tuple[int, ...] = ctx.blackboard.get(DONE, ())
    colours: dict[int, str] = {}
    what: dict[int, tuple[str, str]] = {}
    for e in ctx.log.events():
        marker = e.data.get("marker")
        if not isinstance(marker, int) or "colour" not in e.data:
            continue
        colours[marker] = str(e.data["colour"])
        result, message = e.data.get("result"), str(e.data.get("message", ""))
        if e.kind in ("skip", "defer"):
            reason = e.data.get("reason") or "no way to take it"
            what[marker] = ("given_up", f"given up on ({reason})")
        elif e.kind == "place" and result == "dropped" and e.data.get("fell_out"):
            what[marker] = ("dropped", "it fell out of its place and was not found again")
        elif e.kind == "place" and result == "dropped":
            what[marker] = ("dropped", "it slipped out of the gripper and was not found again")
        elif e.kind == "place" and result == "failure":
            what[marker] = ("unplaceable", f"no way to put it down ({message})")
        elif e.kind == "place" and result == "success" and not e.data.get("final", True):
            what[marker] = ("handed_over", "put down for the other arm, which did not take it")
        elif e.kind == "grasp" and result == "missed":
            what[marker] = ("missed", "missed, and not found again")
        elif e.kind == "grasp" and result == "success":
            what.pop(marker, None)
    if isinstance(ctx.world, KnownEnvironment):
        for o in ctx.world.objects():
            colours.setdefault(o.marker_id, o.colour)
    seen = ("seen", "seen, but not taken")
    return [
        {"marker": m, "colour": colours[m], "what": what.get(m, seen)[0],
         "why": what.get(m, seen)[1]}
        for m in sorted(colours)
        if m not in done
    ]  # fmt: skip


class LostPieces(TaskState):
    """Whether a piece is lost: it slipped out of a gripper, fell out of its place, or
    a grasp closed on nothing, and no search has found it again. Outcomes: ``found``
    (perception holds it, where the searches do not look: beside a box it fell out
    of, say; it is the ``TARGET``), ``lost`` (look further for it), ``none``. A piece
    is taken from where it lies at most ``looks`` times, and looked for further at most
    ``looks`` times. With ``predicate``, only the pieces held that it wants are found
    (those an arm takes, when both work at once); without ``further`` (a machine with
    nowhere further to look), ``none`` instead of ``lost``."""

    outcomes = ("found", "lost", "none")

    def __init__(
        self,
        looks: int = 1,
        predicate: Callable[[PerceivedObject], bool] | None = None,
        further: bool = True,
    ) -> None:
        super().__init__()
        self.looks = looks
        self.predicate = predicate
        self.further = further
        self._taken: dict[object, int] = {}
        self._looked: dict[object, int] = {}

    def handle(self, ctx: TaskContext) -> str:
        lost = [p for p in pieces_left(ctx) if p["what"] in ("dropped", "missed")]
        seen = ctx.world.snapshot() if isinstance(ctx.world, KnownEnvironment) else {}
        for p in lost:
            marker = p["marker"]
            piece = seen.get(marker) if isinstance(marker, int) else None
            if (
                piece is not None
                and self._taken.get(marker, 0) < self.looks
                and (self.predicate is None or self.predicate(piece))
            ):
                self._taken[marker] = self._taken.get(marker, 0) + 1
                ctx.blackboard.set(TARGET, piece)
                ctx.face.show(Faces.SEARCHING, f"There is the {piece.colour} piece")
                return "found"
        fresh = [p for p in lost if self._looked.get(p["marker"], 0) < self.looks]
        if not fresh or not self.further:
            return "none"
        for p in fresh:
            self._looked[p["marker"]] = self._looked.get(p["marker"], 0) + 1
        colours = ", ".join(str(p["colour"]) for p in fresh)
        ctx.face.show(Faces.SEARCHING, f"Where did it go? Looking further ({colours})")
        return "lost"
