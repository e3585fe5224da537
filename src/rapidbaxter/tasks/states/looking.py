"""The states that look: search the table for a piece, focus on it."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from rapidbaxter.errors import ActionCancelled, ConfigurationError, RobotFailure
from rapidbaxter.geometry import Pose
from rapidbaxter.hri import Faces
from rapidbaxter.manipulation.grasp import crowded
from rapidbaxter.motion import BlindSearch, SearchArea, SearchOptions, SearchReport
from rapidbaxter.perception import PerceivedObject, look_until_accepted, look_until_steady
from rapidbaxter.robot import ActionResult, ActionStatus
from rapidbaxter.tasks.context import TaskContext, TaskState
from rapidbaxter.tasks.keys import DONE, SKIPPED, SWEPT, TARGET, TARGET_ROOM, Swept
from rapidbaxter.tasks.log import Event
from rapidbaxter.tasks.states.arms import reaches_into
from rapidbaxter.tasks.states.support import (
    Predicate,
    arm_of,
    failed,
    tried_again,
    waiting,
    world_of,
)

log = logging.getLogger(__name__)


COVERED = 0.98
"""Share of the area a sweep with unreachable views must still have seen for "nothing
found" to mean nothing is there (the views overlap: a missing corner view is covered)."""


SWEEP_AGAIN = 2
"""Sweeps again at most, each after the other arm moved on, when views were out of
reach with the other arm working at once."""
YIELD_IDLE, YIELD_TIMEOUT = 2.0, 10.0
"""s: as :class:`~rapidbaxter.tasks.states.team.YieldToTheOtherArm` waits for the
other arm to move on (it gives up when that arm starts no motion within the first)."""
MAKE_WAY_BAND, MAKE_WAY_HOME = 0.25, "parked"
"""An arm whose views the other arm is in the way of, and which reaches within this
(m) of the middle, waits for it at this named pose: the other may be waiting for it
(measured, the parallel dual demo's seed 2 at 81908f0, two episodes on the two cores:
the left arm's grasp of a piece handed over at the middle found no way past the right
arm, whose sweep found a view blocked by the left arm; each waited for the other, and
the search ended the demo)."""


def _blocked(result: ActionResult, report: SearchReport) -> bool:
    """Whether a sweep failed to get to views enough that "nothing found" does not
    mean nothing is there."""
    failed_sweep = result.status in (ActionStatus.FAILED, ActionStatus.ABORTED)
    return failed_sweep and report.coverage < COVERED


class SearchState(TaskState):
    """Sweeps the cameras over ``area`` until the world holds an object inside the area
    matching ``predicate``; it becomes ``TARGET``: the least by ``order`` (a sort key
    of the object; by default the one nearest the table's near edge) of those with
    room for the fingers beside them (:func:`~rapidbaxter.manipulation.grasp.crowded`),
    if any has. Pieces already placed (``DONE``) or given up on (``SKIPPED``) are
    looked past, and so are those left for later (``DEFERRED``) until another piece
    has been placed, or until a sweep finds nothing else (then once, in a scene that
    has not changed). The cameras sweep ``sweep`` (default: ``area``; e.g. only an
    arm's own half of the table, while the area takes in the middle too). Outcomes:
    ``found``, ``not_found`` (the sweep ended without one), ``failure``: a sweep that
    could not get to some views (or failed) and saw less than :data:`COVERED` of the
    area, where "nothing found" would not mean nothing is there; ``PROBLEM`` and the
    face say how much it saw and why.

    With ``remember`` (the default), a sweep does not look again where an earlier one
    of the machine rested to the end of its dwell, while nothing has happened since
    that could have moved a piece there: only grasps that took their piece and pieces
    put where they go keep them all; a piece put down for later (a hand-over, a
    put-back) where its event says forgets the views that saw that spot; a miss, a
    drop, a skipped or deferred piece, anything else forgets every view. So the sweep
    that makes sure the table is empty looks only where the last one did not get to,
    whatever its area: a view all of whose footprint earlier views saw is not looked
    from again either. With both arms at once (a machine run beside another,
    ``ctx.actor``) each machine remembers its own arm's views, but not those the other
    arm stood in front of, and anything the other arm does that may move a piece (a
    hand-over put down, a drop) forgets them too, as above: the run's events are both
    arms', those made while it swept included.
    Machines that share ``SWEPT`` (a :class:`~rapidbaxter.tasks.Concurrence`'s
    ``shared`` keys) share the memory: where the other arm's views saw counts as seen.
    A demo whose table others add pieces to while it runs (visitors at a fair) wants
    ``remember=False``.

    With ``whole``, it sweeps all of ``sweep`` even when the world already holds a
    piece it looks for (where the memory has not seen it all): a look that must see a
    spot clear before a piece is put down there, say. ``keeps`` (an event → whether
    what the views saw still holds after it) gives the state a memory of its own with
    that rule: :func:`put_down_anywhere` for a look that only needs the pieces no
    camera has seen (the planning scene holds every piece put down, where the hand let
    go of it); ``memory``, that memory itself, for looks that share it (each arm's
    look over the same spots, both arms at once: what one saw the other need not)."""

    outcomes: tuple[str, ...] = ("found", "not_found", "failure")

    def __init__(
        self,
        area: SearchArea,
        predicate: Predicate | None = None,
        sides: Sequence[str] | None = None,
        options: SearchOptions | None = None,
        order: Callable[[PerceivedObject], Any] | None = None,
        sweep: SearchArea | None = None,
        remember: bool = True,
        whole: bool = False,
        keeps: Callable[[Event], bool] | None = None,
        memory: Swept | None = None,
    ) -> None:
        super().__init__()
        self.area, self.predicate, self.sides, self.options = area, predicate, sides, options
        self.order = order or (lambda o: float(o.position[0]))
        self.sweep = sweep or area
        self.remember, self.whole, self.keeps = remember, whole, keeps
        if memory is not None and keeps is None:
            raise ConfigurationError(
                "SearchState memory= is the memory of a look with its own rule: give "
                "keeps= too (without it, machines share the memory through SWEPT)"
            )
        self.memory = memory
        self._own: dict[str, Swept] = {}  # with ``keeps``: per machine (its actor)

    def wanted(self, ctx: TaskContext, later: bool = False) -> Callable[[PerceivedObject], bool]:
        """Whether an object is one this search looks for (inside the area, matching
        the predicate, neither placed nor given up on, nor left for later and still
        waiting — unless ``later``, and it was not tried again already in a scene
        unchanged)."""
        extra = self.predicate or (lambda o: True)
        board = ctx.blackboard

        def wanted(o: PerceivedObject) -> bool:
            # Read each time: an arm working at once may place or give up meanwhile.
            past = (*board.get(DONE, ()), *board.get(SKIPPED, ()))
            return (
                o.marker_id not in past
                and self.area.contains(o.position)
                and extra(o)
                and (not waiting(ctx, o.marker_id) or (later and not tried_again(ctx, o.marker_id)))
            )

        return wanted

    def handle(self, ctx: TaskContext) -> str:
        world = world_of(ctx)
        wanted = self.wanted(ctx)
        found = [o for o in world.objects() if wanted(o)]
        if self.whole or not found:
            result, report, found = self._sweep(ctx, wanted)
            # Views out of reach with the other arm working at once: it may be what
            # stands in the way (measured, the parallel dual demo: a sweep by the
            # middle, the other arm on its way to a piece there, 93 % seen, and the
            # demo ended). Once that arm has moved on, a sweep again — the views seen
            # are remembered — before "what it did not see may hold a piece" ends it.
            tries = 0
            while (not found and _blocked(result, report) and tries < SWEEP_AGAIN
                   and self._other_arm_moved_on(ctx)):  # fmt: skip
                tries += 1
                result, report, found = self._sweep(ctx, wanted)
        if not found:
            if _blocked(result, report):
                # Views it could not get to: what it did not see may hold a piece, so
                # "nothing found" would not mean an empty table (measured: two arms
                # that met stayed in contact, no view was reachable, 0 % covered, and
                # the demo ended "All done!" with a piece on the table). An outcome,
                # not an error: the demo ends saying so, with its summary (it had
                # raised, and a campaign recorded a crash: 9a584b9, seed 0).
                return failed(
                    ctx,
                    f"the search saw only {report.coverage:.0%} of the table "
                    f"({result.message}) and found nothing there: the rest may hold "
                    "pieces; check what blocks the arms",
                )
            # Nothing else left: a piece left for later is tried again (with a new
            # look), though no other was placed since — once in a scene unchanged
            # (measured: the edge layout's seed 1, its last piece left for later after
            # one grasp that found no way, was never tried again).
            found = [o for o in world.objects() if self.wanted(ctx, later=True)(o)]
            if not found:
                return "not_found"
        # A piece whose fingers' room another takes waits for that one (crowded boxes
        # campaign, realistic, seeds 0-9: 86 planning failures at d058906, 10 at
        # 81eb738, with the approach's 5 mm and the layouts' true finger room too).
        others = world.objects()
        target = min(found, key=lambda o: (crowded(o, others), self.order(o)))
        ctx.blackboard.set(TARGET, target)
        ctx.blackboard.set(TARGET_ROOM, not crowded(target, others))
        ctx.face.show(Faces.HAPPY, f"Found a {target.colour} piece")
        return "found"

    def _sweep(
        self,
        ctx: TaskContext,
        wanted: Callable[[PerceivedObject], bool],
        until: Callable[[], bool] | None = None,
    ) -> tuple[ActionResult, SearchReport, list[PerceivedObject]]:
        """One sweep (until a wanted piece is in the world, or over all of ``sweep``
        with ``whole``; ``until`` instead, given): its result, its report and the
        wanted pieces then known."""
        world = world_of(ctx)
        ctx.face.show(Faces.SEARCHING, "Looking for pieces")
        groups = [ctx.moves[s] for s in (self.sides or ctx.moves)]
        # The search's own thread moves the robot (and the clock), and stops it at
        # the step of robot time when perception has one.
        # The whole dwell at each view (not moving on once nothing waits to be
        # accepted, ``looked``): through ROS that missed a piece — 1 of 6 at 2a5da91.
        swept = self._swept(ctx)
        # Views of the other arms count too where the memory holds them (a memory
        # the machines of both arms at once share, ``SWEPT``).
        others = [g for s, g in ctx.moves.items() if s not in (self.sides or ctx.moves)]
        search = BlindSearch(groups, self.options, also=others).start(
            self.sweep,
            self.sides,
            until=until or (None if self.whole else lambda: any(map(wanted, world.objects()))),
            memory=swept.memory if swept is not None else None,
        )
        result = self.wait(search)
        found = [o for o in world.objects() if wanted(o)]
        # What the sweep saw (a piece not found may lie where no camera got to).
        report = search.report
        ctx.record("search", coverage=round(report.coverage, 3), found=len(found),
                   unreachable_views=sum(report.skipped.values()),
                   recalled_views=sum(report.recalled.values()),
                   message=result.message)  # fmt: skip
        if swept is not None:
            # What happened while it swept counts as after its views (another arm
            # working at once may have put a piece down where it had looked).
            self._check(ctx, swept)
        return result, report, found

    def _other_arm_moved_on(self, ctx: TaskContext) -> bool:
        """With one arm searching and the other working at once: wait until the other
        has moved on (two motions, or moved and come to rest), out of the middle if
        it reaches in (:data:`MAKE_WAY_BAND`); whether it did."""
        sides = list(self.sides or ctx.moves)
        group = ctx.moves[sides[0]]
        coordinator = group.coordinator
        if len(sides) != 1 or coordinator is None:
            return False
        t0 = ctx.robot.clock.now()
        if reaches_into(group, 0.0, MAKE_WAY_BAND):
            try:
                with self.moving(group):
                    group.move_to_named(MAKE_WAY_HOME)
            except RobotFailure as exc:
                if exc.fatal:
                    raise
                log.info("%s arm: no way out of the middle to wait (%s)", group.side, exc)
        moved = coordinator.wait_for_the_other(
            sides[0], motions=2, idle=YIELD_IDLE, timeout=YIELD_TIMEOUT,
            stop=lambda: self.cancel_requested,
        )  # fmt: skip
        if self.cancel_requested:
            raise ActionCancelled("SearchState was cancelled")
        ctx.record("yield", arm=sides[0], waited=round(ctx.robot.clock.now() - t0, 3),
                   to="search")  # fmt: skip
        return moved

    def _swept(self, ctx: TaskContext) -> Swept | None:
        """The machine's memory of the views looked at, emptied first if anything has
        happened since its last search that could have moved a piece (the events of
        every machine of the run count: another arm working at once puts pieces down
        whenever its own work says). None when not remembering."""
        if not self.remember:
            return None
        if self.keeps is not None:
            swept = self.memory or self._own.setdefault(ctx.actor, Swept())
        else:  # atomically: machines at once sharing ``SWEPT`` may both be first
            swept = ctx.blackboard.update(SWEPT, lambda s: s if s is not None else Swept())
        self._check(ctx, swept)
        return swept

    def _check(self, ctx: TaskContext, swept: Swept) -> None:
        """Forget the views if an event since ``swept``'s mark may have moved a piece;
        a piece put down for later (a hand-over, a put-back) where it says forgets only
        the views that saw within :data:`PUT_DOWN_REACH` of there."""
        keeps = self.keeps or _leaves_the_table
        events = ctx.log.events()
        for e in events[swept.mark :]:
            if keeps(e):
                continue
            at = _put_down_at(e)
            if at is None or not ctx.moves:
                swept.memory.forget()
                break
            BlindSearch(list(ctx.moves.values()), self.options).forget_around(
                swept.memory, at, PUT_DOWN_REACH
            )
        swept.mark = len(events)


_QUIET = frozenset({"transition", "face", "part", "search", "reserve", "release", "yield"})
"""Events that move no piece."""


class LookWhileWaiting(SearchState):
    """Sweeps ``sweep`` (default: ``area``) where the memory has not looked, until
    ``until()`` comes true or all of it is seen: for an arm that waits (for the other
    to free the middle, say), so that the sweep that makes sure its part of the table
    is empty need not look there later. What it sees goes into the world model; it
    leaves ``TARGET`` alone. Outcomes: ``success`` (however far it got)."""

    outcomes = ("success", "failure")

    def __init__(self, area: SearchArea, until: Callable[[], bool], **kwargs: Any) -> None:
        super().__init__(area, whole=True, **kwargs)
        self.until = until

    def handle(self, ctx: TaskContext) -> str:
        if not self.until():
            until = self.until
            self._sweep(ctx, self.wanted(ctx), until=lambda: until() or self.cancel_requested)
        return "success"


def _leaves_the_table(event: Event) -> bool:
    """Whether ``event`` leaves the table as the cameras last saw it but for the piece
    it names being gone: a grasp that took its piece, a piece put where it goes, and
    the events that move nothing (a grasp that found none reachable, a place that found
    no way down, among them). A miss
    may have pushed a piece, a drop or a put-back puts one down, a hand-over leaves one
    on the table; an event of a kind not known here counts as a change."""
    if event.kind in _QUIET:
        return True
    if event.kind in ("grasp", "blocked", "place") and event.data.get("unmoved") is True:
        return True  # no grasp reachable, no way down: the gripper never went down
    if event.kind == "grasp":
        return event.data.get("result") == "success"
    if event.kind == "place":
        return event.data.get("result") == "success" and event.data.get("final") is True
    return False


PUT_DOWN_REACH = 0.08
"""m around a piece put down for later within which what the cameras saw no longer
holds: the piece's own half-diagonal (3.5 cm for a 2×4 brick) and the open fingers
beside it (the dual demo's hand-over looks keep 6 cm clear around a spot), with room."""


def _put_down_at(event: Event) -> np.ndarray | None:
    """Where a piece was put down for later (a hand-over, a put-back), if ``event`` is
    that and says where."""
    if event.kind != "place" or event.data.get("result") != "success":
        return None
    at = event.data.get("at")
    if event.data.get("final", True) or not isinstance(at, list | tuple) or len(at) != 3:
        return None
    return np.asarray(at, dtype=float)


def put_down_anywhere(event: Event) -> bool:
    """As what a search remembers by default holds (see ``_leaves_the_table``), and
    also after a piece put down for later (for the other arm, back where it was): the
    planning scene holds it where the hand let go, so that no piece a camera has not
    seen is left on the table by it. A miss or a drop still forgets: a piece may lie
    anywhere."""
    if _leaves_the_table(event):
        return True
    return event.kind == "place" and event.data.get("result") == "success"


class FocusState(TaskState):
    """Moves a hand camera above ``TARGET`` at ``height``, offset so the fingers do not
    hide it (thesis figure 31), and looks until its estimate is steady (see
    :func:`~rapidbaxter.perception.look_until_steady`; ``look`` s at most); if the
    estimate moved more than ``steady`` m across the table from where the camera was
    aimed, it looks again from above the new estimate, ``looks`` times at most.
    ``TARGET`` is updated. Then it looks on (``look`` s at most) until no other marker
    the view shows waits to be accepted by the filter: a neighbour not yet accepted is
    not in the planning scene, and the grasp beside it would plan as if it were not
    there (:func:`~rapidbaxter.perception.look_until_accepted`). A piece the search
    chose as having room for the fingers (``TARGET_ROOM``) that has, by what this view
    shows, a neighbour where they go leaves through ``failure``, that neighbour first.
    The first look averages what it sees afresh (``PerceptionService.restart``: the
    search's farther view does not pull the estimate back; measured on the rainbow
    demo, the first look took its whole 1 s in five of six grasps before, 0.4–0.8 s
    after).

    ``steady`` is 1.5 cm across the table (the height comes from the table): a view
    that far off centre sees the piece as well as one above it. Measured with 2 mm in
    3-D (realistic profile, rainbow seed 0 and boxes seed 1, 12 grasps): after first
    looks that moved the estimate 1.1–12.1 mm across the table, the second look from
    above the new estimate moved it 0.06–0.17 mm more. With 1.5 cm neither run looked
    twice, the true offset across the fingers as they closed was within 0.5 mm of
    what it was (4.4 mm at most, 4.6 before), and the runs took 53.2 and 55.7 robot s
    instead of 57.6 and 58.5."""

    def __init__(
        self, height: float = 0.20, steady: float = 0.015, looks: int = 3, look: float = 1.0
    ) -> None:
        super().__init__()
        self.height, self.steady, self.looks, self.look = height, steady, looks, look

    def handle(self, ctx: TaskContext) -> str:
        world = world_of(ctx)
        group = arm_of(ctx)
        target = ctx.blackboard.get(TARGET)
        ctx.face.show(Faces.CONCENTRATING, f"Taking a closer look at the {target.colour} piece")
        search = BlindSearch([group], SearchOptions(height=self.height))
        table = np.array([0.0, 0.0, target.position[2] - 0.0096])
        area = SearchArea(Pose(table), 1.0, 1.0)
        last = target.position
        for look in range(self.looks):
            cam_at = np.array([target.position[0], target.position[1], table[2] + self.height])
            moved = False
            with group.timeline.part(group.side, "focus_move"):
                # The view or the hand turned a half turn, whichever is nearer.
                try:
                    plan = group.plan_to_any_pose(search.ee_targets(group.side, cam_at, area))
                    self.wait(group.execute(plan, wait=False))  # type: ignore[arg-type]
                    moved = True
                except RobotFailure as exc:
                    if exc.fatal:
                        raise
                    log.info("focus: %s", exc)
            if not moved:
                return failed(ctx, f"No way to look at the {target.colour} piece closer")
            if look == 0 and ctx.perception is not None:
                # Closer than the search's view: average what this one sees afresh.
                ctx.perception.restart(target.marker_id)
            looked_from = ctx.robot.clock.now()
            with group.timeline.part(group.side, "focus_look"):
                seen = look_until_steady(world, target.marker_id, ctx.robot.clock, self.look,
                                         stop=lambda: self.cancel_requested)  # fmt: skip
            if self.cancel_requested:
                raise ActionCancelled(f"{type(self).__name__} was cancelled")
            if seen is None:
                return failed(ctx, f"Lost sight of the {target.colour} piece")
            target = seen
            ctx.blackboard.set(TARGET, target)
            if float(np.linalg.norm((target.position - last)[:2])) < self.steady:
                break
            last = target.position
        if ctx.perception is not None:
            # The neighbours this view shows, into the planning scene before the grasp
            # beside them (measured: crowded boxes, seed 3, calibrated: a neighbour seen
            # in 5 images of the focus, one short of the filter's 6, was never
            # accepted; the fingers planned past it, turned it over, and the demo ended
            # "All done!" without it).
            with group.timeline.part(group.side, "focus_look"):
                look_until_accepted(ctx.perception, group.side, looked_from, self.look,
                                    stop=lambda: self.cancel_requested)  # fmt: skip
            if self.cancel_requested:
                raise ActionCancelled(f"{type(self).__name__} was cancelled")
        chosen_with_room = ctx.blackboard.get(TARGET_ROOM, False)
        blocking = [o for o in world.objects() if crowded(target, [o])]
        if chosen_with_room and blocking:
            # Chosen before that neighbour was seen (measured: crowded boxes at f578050,
            # 4 of the 5 planning failures, seeds 3 and 5, were the fingers' way down
            # blocked by a piece the focus view had just shown): that one first, no
            # attempt.
            return failed(
                ctx,
                f"The {blocking[0].colour} piece beside the {target.colour} one is where "
                "the fingers go: that one first",
            )
        return "success"
