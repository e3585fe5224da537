"""The states of arms that work at the same time (a :class:`Concurrence` of one loop
per arm): who takes which piece, pieces put down for the other arm, a place both may
need held by one at a time, and knowing when both are done."""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

import numpy as np

from rapidbaxter.errors import ActionCancelled, ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.hri import Faces
from rapidbaxter.motion import MotionScope
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.robot import JointTrajectory
from rapidbaxter.tasks.context import TaskContext, TaskState
from rapidbaxter.tasks.keys import ARM, DONE, HELD, IN_THE_WAY, PLACED, PROBLEM, TARGET
from rapidbaxter.tasks.running import run_state
from rapidbaxter.tasks.state import State
from rapidbaxter.tasks.states.arms import is_parked, reaches_into
from rapidbaxter.tasks.states.looking import MAKE_WAY_BAND, MAKE_WAY_HOME, SearchState
from rapidbaxter.tasks.states.support import piece_fields


class Team:
    """What arms working at once tell each other (one ``Team`` shared by their loops).

    Args:
        sides: the arms.
        owner: the arm a piece belongs to (e.g. ``DecideArmState(...).decide``).
    """

    def __init__(
        self, sides: Sequence[str], owner: Callable[[PerceivedObject], str | None]
    ) -> None:
        if len(set(sides)) < 2:
            raise ConfigurationError(f"a team needs two arms or more, got {tuple(sides)}")
        self.sides = tuple(sides)
        self.owner = owner
        self._lock = threading.Lock()
        self._idle: set[str] = set()
        self._posted: dict[str, list[int]] = {s: [] for s in self.sides}
        self._gave_up: dict[int, set[str]] = {}
        self._finished: set[str] = set()

    def takes(self, side: str, obj: PerceivedObject) -> bool:
        """Whether ``side`` is the arm for ``obj``: its owner, or the arm left when the
        owner gave up on it."""
        with self._lock:
            gave = set(self._gave_up.get(obj.marker_id, ()))
        if side in gave:
            return False
        if gave:
            return True
        return self.owner(obj) == side

    def give_up(
        self, side: str, obj: PerceivedObject, can: Callable[[str], bool] | None = None
    ) -> str | None:
        """``side`` cannot take ``obj``: the arm that may try it now, of those that have
        not and ``can`` (None: none left). With none left, who gave up is forgotten:
        left for later (``SkipTargetState``), the piece is its owner's again once the
        scene has changed (measured, the parallel dual demo: a piece the left arm gave
        up on, its view blocked by the right arm at work, was the right arm's, out of
        its reach; neither took it again, and the demo ended with it on the table)."""
        with self._lock:  # one step: both arms may give up on it at once
            gave = set(self._gave_up.get(obj.marker_id, ())) | {side}
            left = [s for s in self.sides if s not in gave and (can is None or can(s))]
            if left:
                self._gave_up[obj.marker_id] = gave
            else:
                self._gave_up.pop(obj.marker_id, None)
        if left:
            self.post(left[0], obj.marker_id)
        return left[0] if left else None

    def moved(self, marker: int) -> None:
        """The piece lies somewhere new (put down for the other arm): the arms that
        gave up on it where it was may try it again (measured: else an arm took back,
        and put down again, the piece it had just handed over, round and round)."""
        with self._lock:
            self._gave_up.pop(marker, None)

    def post(self, side: str, marker: int) -> None:
        """Tell ``side`` there is a piece for it (put down at the border, or given up)."""
        with self._lock:
            self._posted[side].append(marker)

    def posts(self, side: str) -> list[int]:
        """The markers posted to ``side`` and not yet taken."""
        with self._lock:
            return list(self._posted[side])

    def take_posts(self, side: str) -> list[int]:
        with self._lock:
            posts, self._posted[side] = self._posted[side], []
            return posts

    def set_idle(self, side: str, idle: bool) -> None:
        with self._lock:
            (self._idle.add if idle else self._idle.discard)(side)

    def all_idle(self) -> bool:
        with self._lock:
            return self._idle >= set(self.sides)

    def others_idle(self, side: str) -> bool:
        """Whether every arm but ``side`` waits for work (or is done)."""
        with self._lock:
            return self._idle >= set(self.sides) - {side}

    def finish(self, side: str) -> None:
        """``side`` is done for good (its loop ends): it needs nothing more of the table."""
        with self._lock:
            self._finished.add(side)

    def others_finished(self, side: str) -> bool:
        """Whether every arm but ``side`` is done for good (:meth:`finish`)."""
        with self._lock:
            return set(self.sides) - {side} <= self._finished


class WaitForWork(TaskState):
    """An arm that found nothing to do waits: for a piece the other arm puts down for
    it (or gave up on), a piece of its own that perception sees meanwhile, or every
    arm idle — then all is done. Outcomes: ``work`` (search again), ``done``; with
    ``look``, also ``look`` once a wait, as soon as ``look()`` says a look it could
    make now would help (the middle, free again, that the last looks must see: made
    while the other arm works, not after it)."""

    outcomes: tuple[str, ...] = ("work", "done", "failure")

    def __init__(
        self,
        team: Team,
        search: SearchState,
        side: str,
        poll: float = 1.0,
        look: Callable[[], bool] | None = None,
    ) -> None:
        super().__init__()
        self.team, self.search, self.side, self.poll = team, search, side, poll
        self.look = look
        if look is not None:
            self.outcomes = (*type(self).outcomes, "look")
        self._looked = False  # this wait's look made

    def handle(self, ctx: TaskContext) -> str:
        team, side = self.team, self.side
        world = ctx.world
        wanted = self.search.wanted(ctx)

        def work() -> bool:
            done = ctx.blackboard.get(DONE, ())
            posted = any(m not in done for m in team.posts(side))  # not taken meanwhile
            return posted or any(wanted(o) for o in world.objects())

        look = self.look

        def to_look() -> bool:
            return look is not None and not self._looked and look()

        group = ctx.moves[side]
        # Out of the other's way while it works — not while it waits too: all is then
        # done (measured, bench dual at 54415c4: every run at once ended with a park,
        # 1.6 s, made for a last look that had no view left to make).
        reaches = [reaches_into(group, 0.0, MAKE_WAY_BAND)]

        def in_the_way() -> bool:
            return reaches[0] and not team.others_idle(side)

        team.set_idle(side, True)
        ctx.face.show(Faces.NEUTRAL, f"The {side} arm waits for the other")
        while True:
            if in_the_way():
                with self.moving(group):
                    group.move_to_named(MAKE_WAY_HOME)
                reaches[0] = False
            ctx.robot.clock.wait_until(
                lambda: self.cancel_requested or work() or team.all_idle() or to_look()
                or in_the_way(),
                self.poll,
            )  # fmt: skip
            if self.cancel_requested:
                team.set_idle(side, False)
                raise ActionCancelled("WaitForWork was cancelled")
            if work():
                team.set_idle(side, False)
                team.take_posts(side)
                self._looked = False
                return "work"
            if team.all_idle():
                self._looked = False
                return "done"  # it stays idle: the other arms see that it is done
            if to_look():
                # Busy while it looks: the other arm, idle meanwhile, must not end.
                team.set_idle(side, False)
                self._looked = True
                return "look"


class Finished(TaskState):
    """The arm is done for good (:meth:`Team.finish`): the other arms need not leave it
    room any more. Until they are done too it stands by where its work ended, and turns
    aside (``MAKE_WAY_HOME``) only when another arm needs the room: it waits for this
    one to move on (``ArmCoordinator.wait_for_the_other``: a last look's view, a grasp
    in its way), or works again while this one reaches into the middle. (It had turned
    aside before it ended, for a last look of the other's that might need the room:
    measured, bench dual at 54415c4, every run at once ended with a park, 1.6 s of it,
    the other's last look then making no view.)"""

    def __init__(self, team: Team, side: str, poll: float = 1.0) -> None:
        super().__init__()
        self.team, self.side, self.poll = team, side, poll

    def handle(self, ctx: TaskContext) -> str:
        team, side = self.team, self.side
        team.finish(side)
        group = ctx.moves[side]
        coordinator = group.coordinator
        if coordinator is None:
            return "success"
        others = [s for s in team.sides if s != side]
        reaches = reaches_into(group, 0.0, MAKE_WAY_BAND)  # it stays where it is

        def needed() -> bool:
            return any(coordinator.waits_for_the_other(s) for s in others) or (
                reaches and not team.others_idle(side)
            )

        def ended() -> bool:
            if self.cancel_requested:
                raise ActionCancelled("Finished was cancelled")
            return team.others_finished(side)

        while not ended():  # standing by
            ctx.robot.clock.wait_until(
                lambda: self.cancel_requested or needed() or team.others_finished(side),
                self.poll,
            )
            if not ended() and needed():
                if not is_parked(group):
                    with self.moving(group), group.timeline.part(side, "park"):
                        group.move_to_named(MAKE_WAY_HOME)
                break
        while not ended():  # aside
            ctx.robot.clock.wait_until(
                lambda: self.cancel_requested or team.others_finished(side), self.poll
            )
        return "success"


class Busy(TaskState):
    """The arm has work again (after it was idle): the other arms must not take the
    team as done."""

    def __init__(self, team: Team, side: str) -> None:
        super().__init__()
        self.team, self.side = team, side

    def handle(self, ctx: TaskContext) -> str:
        self.team.set_idle(self.side, False)
        return "success"


class YieldToTheOtherArm(TaskState):
    """A grasp or place found no way, and the other arm may be what is in the way (it
    works near, or its next motion ends there): wait until it has moved on — made two
    motions, or moved and rested ``idle`` s since (within ``timeout`` s; if it makes
    none within ``idle`` s, it is not what will move away) — then try again. Outcomes: ``again``; ``stuck`` after ``tries``
    yields for one piece (or with no other arm working at once), and at once after a
    grasp that would find no way even with the other arm parked (``IN_THE_WAY``)."""

    outcomes = ("again", "stuck", "failure")

    def __init__(self, side: str, tries: int = 3, timeout: float = 10.0, idle: float = 2.0) -> None:
        super().__init__()
        self.side, self.tries, self.timeout, self.idle = side, tries, timeout, idle
        self._yields: dict[int, int] = {}

    def handle(self, ctx: TaskContext) -> str:
        coordinator = ctx.moves[self.side].coordinator
        key = HELD if HELD in ctx.blackboard else TARGET  # placing it, or grasping it
        if coordinator is None or key not in ctx.blackboard:
            return "stuck"
        piece = ctx.blackboard.get(key)
        marker = piece.marker_id
        if not ctx.blackboard.pop(IN_THE_WAY, True) and key == TARGET:
            return "stuck"  # no grasp even with the other arm parked (logged as failed)
        done = self._yields.get(marker, 0)
        if done >= self.tries:
            if key == TARGET:  # the grasp that never found a way counts as a failed one
                ctx.record("grasp", **piece_fields(piece), arm=self.side, result="failure",
                           duration=0.0, message=ctx.blackboard.get(PROBLEM, ""))  # fmt: skip
            return "stuck"
        self._yields[marker] = done + 1
        t0 = ctx.robot.clock.now()
        # An other arm that makes no motion for a while is not what will move away.
        coordinator.wait_for_the_other(self.side, motions=2, idle=self.idle, timeout=self.timeout,
                                       stop=lambda: self.cancel_requested)  # fmt: skip
        if self.cancel_requested:
            raise ActionCancelled("YieldToTheOtherArm was cancelled")
        ctx.record(
            "yield", arm=self.side, marker=marker, waited=round(ctx.robot.clock.now() - t0, 3)
        )
        return "again"


class TellTheOtherArm(TaskState):
    """After a place: a piece put down for the other arm (not ``DONE``: a hand-over) is
    posted to it, so that an idle other arm wakes up for it."""

    def __init__(self, team: Team) -> None:
        super().__init__()
        self.team = team

    def handle(self, ctx: TaskContext) -> str:
        if PLACED not in ctx.blackboard:
            return "success"
        placed = ctx.blackboard.get(PLACED)
        side = ctx.blackboard.get(ARM)
        if placed.marker_id not in ctx.blackboard.get(DONE, ()):
            self.team.moved(placed.marker_id)
            for other in self.team.sides:
                if other != side:
                    self.team.post(other, placed.marker_id)
        return "success"


class HandToTheOtherArm(TaskState):
    """The arm gave up on ``TARGET`` (no grasp it can reach): another arm that has not
    tried it, and ``can(arm, piece)`` take it (its search's area holds it, say; None:
    any arm), gets it. Outcomes: ``other`` (given), ``skip`` (no arm left: leave it for
    later, see :meth:`Team.give_up`)."""

    outcomes = ("other", "skip", "failure")

    def __init__(
        self, team: Team, can: Callable[[str, PerceivedObject], bool] | None = None
    ) -> None:
        super().__init__()
        self.team, self.can = team, can

    def handle(self, ctx: TaskContext) -> str:
        target = ctx.blackboard.get(TARGET)
        can = self.can
        other = self.team.give_up(ctx.blackboard.get(ARM), target,
                                  None if can is None else lambda s: can(s, target))  # fmt: skip
        if other is None:
            return "skip"
        ctx.blackboard.pop(TARGET)
        ctx.face.show(Faces.CONCENTRATING, f"The {other} arm will try the {target.colour} piece")
        return "other"


class Reserving(State):
    """Runs ``child`` holding ``region`` for the arm, when ``when(ctx)`` says the work
    needs it (a piece on the border, a hand-over): the other arm's ``Reserving`` of the
    same region, or of one overlapping it (``ArmCoordinator.reserve``), waits until
    this one is done — or until ``leaves(ctx, ee)``, asked of
    each motion the arm starts with where it takes the hand (``ee``, the end
    effector's pose at its end), says the work is leaving the region for good (a piece
    taken off the border and carried to a box far from it): the other arm then plans
    against that motion's end, out of the way (should the work come back, a piece put
    back where it was, it goes without the region: the coordinator still keeps the
    arms apart in time). ``region`` may be a function of the context: the part of
    the middle a piece's work needs, say (a stretch of it, ``middle/0.35:0.55``, or all
    of ``middle``).
    ``meanwhile``: a state run while it waits for its turn
    (its place in the queue kept), told of the turn by ``coordinator.turn``: a
    :class:`LookWhileWaiting` over the arm's own half, say. Without a coordinator (one
    arm at a time) it just runs ``child``. Its outcomes are the child's."""

    def __init__(
        self,
        child: State,
        side: str,
        region: str | Callable[[TaskContext], str],
        when: Callable[[TaskContext], bool],
        leaves: Callable[[TaskContext, Pose], bool] | None = None,
        meanwhile: State | None = None,
    ) -> None:
        super().__init__()
        self.child, self.side, self.when = child, side, when
        self._region: Callable[[TaskContext], str]
        if isinstance(region, str):
            self.region, name = region, region
            self._region = lambda ctx: name
        else:
            self.region, self._region = "region", region  # named by what it returns
        self.leaves, self.meanwhile = leaves, meanwhile
        self.outcomes = child.outcomes
        self._scope: MotionScope | None = None

    def handle(self, ctx: TaskContext) -> str:
        self.child.reset_cancel()
        coordinator = ctx.moves[self.side].coordinator
        if coordinator is None or not self.when(ctx):
            return self._run(ctx)
        t0 = ctx.robot.clock.now()
        group = ctx.moves[self.side]
        region = self._region(ctx)
        if not coordinator.free_for(self.side, region) and reaches_into(group, 0.0, 0.25):
            # Out of the way of the arm working there, while this one waits (measured:
            # an untucked forearm waiting by the middle blocked every put-down there;
            # and an arm that asked just as the other, already waiting, got it — seen
            # free, it waited by the middle, and the other's last look found no way).
            with group.scope() as scope:
                self._scope = scope
                if self.cancel_requested:
                    scope.cancel()
                try:
                    group.move_to_named("parked")
                finally:
                    self._scope = None
        worked = [0.0]  # s of the wait spent on ``meanwhile``'s work
        meanwhile: Callable[[], object] | None = None
        if self.meanwhile is not None:
            work = self.meanwhile
            work.reset_cancel()

            def meanwhile() -> None:
                t = ctx.robot.clock.now()
                try:
                    run_state("reserving", "meanwhile", work, ctx)
                finally:
                    worked[0] = ctx.robot.clock.now() - t

        with coordinator.reserve(self.side, region, lambda: self.cancel_requested, meanwhile):
            waited = ctx.robot.clock.now() - t0 - worked[0]
            ctx.record("reserve", arm=self.side, region=region, waited=round(waited, 3),
                       meanwhile=round(worked[0], 3))  # fmt: skip
            if self.leaves is None:
                return self._run(ctx)
            leaves = self.leaves

            def sent(traj: JointTrajectory) -> None:  # on the arm's thread, as it starts
                if coordinator.holder(region) != self.side:
                    return
                end = group.ik.fk(np.asarray(traj.points[-1].positions, dtype=float))
                if leaves(ctx, end) and coordinator.release(self.side, region):
                    ctx.record("release", arm=self.side, region=region)

            stop = group.sending.subscribe(sent)
            try:
                return self._run(ctx)
            finally:
                stop()

    def _run(self, ctx: TaskContext) -> str:
        return run_state("reserving", self.region, self.child, ctx)

    def on_cancel(self) -> None:
        self.child.request_cancel()
        if self.meanwhile is not None:
            self.meanwhile.request_cancel()
        scope = self._scope
        if scope is not None:
            scope.cancel()
