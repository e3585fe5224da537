"""The dual demo: both arms in turn (``build``) or at once (``build_parallel``), each
with the single-arm machine of the other demos. An arm takes the pieces on its side
(near the border: the arm whose box it is); a piece whose box is on the other side is
put down on the border for the other arm, its arm having looked over the hand-over
spots first (the search stops at the first piece it finds). The pieces that need no
hand-over go first, so that the border stays clear for those that do. An arm turns
aside (parked) when it leaves the shared area after its work, and before the other
works if it still reaches into the middle.

At once, each arm runs its own loop — search its side, take a piece, put it in its box
or down on the border for the other arm, again — in a :class:`Concurrence`; an
:class:`ArmCoordinator` keeps their motions apart in time, and the middle of the table
is held by one arm at a time for work on the border (a hand-over put down or taken up),
until the arm carries its piece off the border to its own box. Before a piece goes down
on the border, its arm looks over the hand-over spots (the halves' sweeps stop short of
them). An arm with nothing left in its half looks over the middle (when the other arm
does not hold it), then waits for the other's hand-overs; both done, each looks once
more where no camera has looked since a piece may have moved there (the arms share one
memory of the views), and all is done."""

from __future__ import annotations

import functools
from collections.abc import Callable

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.manipulation import BoxPlace, HandOver
from rapidbaxter.manipulation.place_strategies import HANDOVER_SPREAD
from rapidbaxter.motion import SearchArea
from rapidbaxter.motion.coordination import part
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.scenario import Scenario
from rapidbaxter.tasks import (
    DEFERRED,
    DONE,
    HELD,
    SKIPPED,
    SWEPT,
    TARGET,
    Cell,
    Concurrence,
    Done,
    State,
    StateMachine,
    StateMachineBuilder,
    Swept,
    TaskContext,
    around_the_work_area,
    pick_and_place,
    table_area,
)
from rapidbaxter.tasks.states import (
    Branch,
    Busy,
    DecideArmState,
    Finished,
    HandToTheOtherArm,
    LeaveSharedAreaState,
    LookWhileWaiting,
    LostPieces,
    OtherArmState,
    Reserving,
    SearchState,
    SkipTargetState,
    Team,
    TellTheOtherArm,
    WaitForWork,
    put_down_anywhere,
)

ARMS = ("left", "right")
MIDDLE = 0.10
"""m either side of the border: the band whose pieces either arm may take."""
RESERVED = 0.15
"""m either side of the border: work on a piece this near it holds the middle (measured:
an arm at a piece 12 cm from the border found no grasp while the other worked on it)."""
APART = 0.10
"""m either side of a piece in the arm's own half, in distance from the robot (x), that
the work on it holds of the middle (``coordination.part``): two arms work by the
border at once on pieces 2 × 10 cm apart or more, a hand's width and more between the
grippers. A hand-over, or a piece across the border, holds all of the middle."""
SWEEP_SHORT = 0.045
"""m short of the border an arm's sweeps of its half stop (measured: sweeps over the
middle blocked the other arm). Then the strip its last look has left, to
:data:`MIDDLE` into the other half, is 14.5 cm: one row of views (the footprint is
14.6 cm across). At 8 cm it took two rows (measured, seed 3 at once: 83.27 robot s at
8 cm, 77.32 at 4.5 cm)."""
LOOK_BEYOND = 0.06
"""m beyond the hand-over spots the arm looks before it puts a piece down there: a
piece centred that far from the one put down (two half-diagonals of a 2×4 piece,
7.2 cm) touches it only with the open fingers between them."""


def hand_over_spots(scenario: Scenario, border: float) -> SearchArea:
    """Where a hand-over may go down (``HandOver``'s spots, ±5 cm off the border) and
    :data:`LOOK_BEYOND` around them: the pieces that could be in the way of the piece
    or of the open fingers there."""
    t = scenario.table
    lo, hi = HandOver.spots_x(t.center_x)
    return table_area(((lo + hi) / 2, border, t.top_z),
                      (hi - lo + 2 * LOOK_BEYOND, 2 * (HANDOVER_SPREAD + LOOK_BEYOND)))  # fmt: skip


def hands_over(boxes: BoxPlace, border: float, side: str) -> Callable[[TaskContext], bool]:
    """Whether ``side``'s ``TARGET`` goes to the other arm's box: down on the border."""

    def to_the_other_arm(ctx: TaskContext) -> bool:
        return boxes.arm_for(ctx.blackboard.get(TARGET), border) not in (side, None)

    return to_the_other_arm


def build(cell: Cell, scenario: Scenario) -> StateMachine:
    if not scenario.boxes:
        raise ConfigurationError(f"the dual demo needs boxes; scenario {scenario.name!r} has none")
    t = scenario.table
    area = table_area((t.center_x, 0.0, t.top_z), t.work_area)
    boxes = BoxPlace.from_workcell(cell.robot.workcell)
    arms = {
        s: pick_and_place(s, HandOver(boxes, s, x=t.center_x), clear_the_way=True) for s in ARMS
    }
    decide = DecideArmState(owner=boxes.arm_for)

    def hand_overs_last(o: PerceivedObject) -> tuple[bool, float]:
        arm = decide.decide(o, cell.ctx.moves)  # the arm that will take it
        return (boxes.arm_for(o, decide.border) not in (arm, None), float(o.position[0]))

    def takes(side: str) -> Callable[[PerceivedObject], bool]:
        return lambda o: decide.decide(o, cell.ctx.moves) == side

    # A hand-over goes down on the border, where a search that stopped at the first
    # piece it found may not have looked: the arm looks over the spots first, as both
    # arms at once do (measured, bench dual seed 0 in turn at b37e4d7: a red piece put
    # down 5 cm from a green one no camera had seen pushed it 5.5 mm, and then each
    # stood where the other's fingers go: 5 failed grasps, 4 of them on the red piece).
    # One memory for both arms' looks: where one saw the spots clear, the other need
    # not look again until a piece may have moved there.
    spots = hand_over_spots(scenario, decide.border)
    spots_seen = Swept()

    b = StateMachineBuilder("dual")
    b.add("search", SearchState(area, sides=ARMS, order=hand_overs_last), found="decide",
          not_found="lost", failure="failure")  # fmt: skip
    # A piece that slipped out of a gripper and was not found again: once further out.
    b.add("lost", LostPieces(), found="decide", lost="look_further", none="done")
    b.add("look_further", SearchState(around_the_work_area(t), sides=ARMS,
                                      order=hand_overs_last),
          found="decide", not_found="done", failure="failure")  # fmt: skip
    b.add("done", Done(), success="success", failure="failure")
    b.add("decide", decide, left="left_work", right="right_work", failure="failure")
    for side, machine in arms.items():  # a piece one arm cannot take goes to the other
        b.add(
            f"{side}_work",
            Branch(hands_over(boxes, decide.border, side)),
            yes=f"{side}_look",
            no=machine.name,
        )
        # The piece it finds first is its work: a piece of its own seen there goes
        # before the hand-over, as the search's order has it.
        b.add(f"{side}_look", SearchState(area, sweep=spots, predicate=takes(side),
                                          sides=[side], order=hand_overs_last, whole=True,
                                          keeps=put_down_anywhere, memory=spots_seen),
              found=machine.name, not_found="search", failure="failure")  # fmt: skip
        b.add(machine.name, machine, placed="leave", lost="search", skip="other", failure="failure")
    b.add("other", OtherArmState(home="parked"), left="left_work", right="right_work",
          skip="skip", failure="failure")  # fmt: skip
    b.add("leave", LeaveSharedAreaState(home="parked"), success="search", failure="failure")
    b.add("skip", SkipTargetState(), success="search", failure="failure")
    return b.initial("search").build()


def build_parallel(cell: Cell, scenario: Scenario) -> StateMachine:
    """Both arms at once (see the module); the cell must coordinate the arms
    (``open_cell(..., coordinate=True)``)."""
    if not scenario.boxes:
        raise ConfigurationError(f"the dual demo needs boxes; scenario {scenario.name!r} has none")
    if cell.coordinator is None:
        raise ConfigurationError(
            "the parallel dual demo needs a cell whose arms are coordinated: "
            "open_cell(robot, coordinate=True)"
        )
    t = scenario.table
    boxes = BoxPlace.from_workcell(cell.robot.workcell)
    decide = DecideArmState(owner=boxes.arm_for)
    moves = cell.ctx.moves
    coordinator = cell.coordinator
    team = Team(ARMS, lambda o: decide.decide(o, moves))
    width, depth = t.work_area[1], t.work_area[0]
    x0 = t.center_x - depth / 2

    def area(side: str, band: float) -> SearchArea:
        """The arm's side of the table and ``band`` m of the other's."""
        y0 = -band if side == "left" else -width / 2
        return table_area((x0 + depth / 2, y0 + (width / 2 + band) / 2, t.top_z),
                          (depth, width / 2 + band))  # fmt: skip

    def middle_for(side: str, piece: PerceivedObject) -> str | None:
        """What of the middle ``side``'s work on ``piece`` holds (None: none of it)."""
        if boxes.arm_for(piece, decide.border) not in (side, None):
            return "middle"  # a hand-over: it goes down on the border
        if abs(float(piece.position[1]) - decide.border) >= RESERVED:
            return None
        if (float(piece.position[1]) > decide.border) != (side == "left"):
            return "middle"  # across the border: its forearm over the middle
        x = float(piece.position[0])
        return part("middle", x - APART, x + APART)

    def worked_on(ctx: TaskContext) -> PerceivedObject | None:
        key = TARGET if TARGET in ctx.blackboard else HELD
        return ctx.blackboard.get(key) if key in ctx.blackboard else None

    def on_the_border(side: str) -> Callable[[TaskContext], bool]:
        def needs_middle(ctx: TaskContext) -> bool:
            piece = worked_on(ctx)
            return piece is not None and middle_for(side, piece) is not None

        return needs_middle

    def part_of_the_middle(side: str) -> Callable[[TaskContext], str]:
        def needs(ctx: TaskContext) -> str:  # asked once ``on_the_border`` said yes
            piece = worked_on(ctx)
            return (middle_for(side, piece) if piece is not None else None) or "middle"

        return needs

    border = hand_over_spots(scenario, decide.border)

    def off_the_border(side: str) -> Callable[[TaskContext, Pose], bool]:
        def leaves(ctx: TaskContext, ee: Pose) -> bool:
            # The piece in the hand, bound for this arm's own box, and the motion
            # taking it further than the reserved band from the border: the rest of
            # the work (the carry's end, the place) is the box's, far from the middle.
            if HELD not in ctx.blackboard:
                return False
            piece = ctx.blackboard.get(HELD)
            own_box = boxes.arm_for(piece, decide.border) == side
            return own_box and abs(float(ee.position[1]) - decide.border) > RESERVED

        return leaves

    def hand_overs_first(o: PerceivedObject) -> tuple[bool, float]:
        # At once, the other arm should get its hand-overs while it still has work of
        # its own (measured: the receiving arm idle 21 s for a hand-over made last).
        box_arm = boxes.arm_for(o, decide.border)
        return (box_arm in (team.owner(o), None), float(o.position[0]))

    def middle_free(side: str) -> Callable[[TaskContext], bool]:
        return lambda ctx: coordinator.free_for(side, "middle")

    def last_look(side: str, search: SearchState) -> State:
        # Before it ends, a sweep of the middle too: a piece by the border that the
        # halves' sweeps missed, or that slipped out of a gripper there (measured). It
        # looks only where no camera looked since a piece may have moved there (the
        # sweep memory, shared), and holds the middle: both arms' last looks over the
        # border at once found its views in each other's way (measured, seed 3: 55 %
        # seen, and the demo failed). Nothing found, it stays where it looked: waiting
        # for work (``WaitForWork``), or done (``Finished``), it turns aside when the
        # other arm works, or waits for it to move on (measured: an arm that ended at
        # its last view by the border left the other's views unreachable; and, turned
        # aside at once, every run ended with a park made for nothing, bench dual at
        # 54415c4).
        look = SearchState(area(side, MIDDLE), predicate=search.predicate, sides=[side],
                           order=hand_overs_first)  # fmt: skip
        return Reserving(look, side, "middle", lambda ctx: True)

    # One memory for both arms' looks over the hand-over spots (measured, seed 1: the
    # left arm's first look, 4.4 s holding the middle, looked again where the right
    # arm's had, nothing moved there since).
    spots_seen = Swept()
    loops: dict[str, State] = {}
    for side in ARMS:
        # Pieces up to the middle band's far edge may be this arm's; its camera sweeps
        # its own half only (measured: sweeps over the middle blocked the other arm).
        search = SearchState(
            area(side, MIDDLE),
            sweep=area(side, -SWEEP_SHORT),
            predicate=functools.partial(team.takes, side),
            sides=[side],
            order=hand_overs_first,
        )
        work = pick_and_place(side, HandOver(boxes, side, x=t.center_x), at_once=True)
        # A hand-over goes down on the border, where neither half's sweep looks: the
        # arm looks there first (measured, seeds 0 and 4: a piece put down beside one
        # no camera had seen pushed it, and then neither could be grasped).
        hand = StateMachineBuilder(f"{side}_work", outcomes=work.outcomes)
        hand.add("hand_over", Branch(hands_over(boxes, decide.border, side)), yes="look", no="work")
        hand.add("look", SearchState(area(side, MIDDLE), sweep=border, predicate=search.predicate,
                                     sides=[side], order=hand_overs_first, whole=True,
                                     keeps=put_down_anywhere, memory=spots_seen),
                 found="work", not_found="lost", failure="failure")  # fmt: skip
        hand.add("work", work, placed="placed", lost="lost", skip="skip", failure="failure")
        b = StateMachineBuilder(f"{side}_loop")
        b.add("search", search, found="work", not_found="lost", failure="failure")
        # A piece of its own that fell out of a box (or a gripper) where no search looks
        # but a camera saw it: taken from where it lies.
        b.add("lost", LostPieces(predicate=search.predicate, further=False), found="work",
              lost="free", none="free")  # fmt: skip
        # Waiting for the middle, the arm sweeps the outer part of its half where no
        # camera has looked yet, its turn kept (measured, seed 1: each arm waited 10 s
        # at the start for the other's hand-over, and swept the rest of its half, 7 s,
        # at the end). Not its views by the middle: there its hand blocked the other's
        # put-downs on the border (measured, seeds 1, 2, 5, 7: 4 each, and 4 yields).
        meanwhile = LookWhileWaiting(area(side, MIDDLE), functools.partial(
            coordinator.turn, side), sweep=area(side, -RESERVED),
            predicate=search.predicate, sides=[side])  # fmt: skip
        # Two border pieces far enough apart are worked on at once (measured, bench
        # dual at 5065591: 111 reservations of the one middle, 83.4 s waited in 10
        # episodes).
        b.add("work", Reserving(hand.initial("hand_over").build(), side,
                                part_of_the_middle(side), on_the_border(side),
                                off_the_border(side), meanwhile),
              placed="leave", lost="search", skip="give_up", failure="failure")  # fmt: skip
        # After a hand-over the arm turns aside before its next work. Tried without it
        # (e76901b, reverted): seeds 0-9 took 578.5 robot s against 596.2, but seed 15
        # failed — the right arm's way back up from the handed-over piece was blocked by
        # the left arm, which had gone on by the middle; the right stood at the table,
        # every plan from there in collision, and neither arm could take the piece.
        b.add("leave", LeaveSharedAreaState(home="parked"), success="tell", failure="failure")
        b.add("tell", TellTheOtherArm(team), success="search", failure="failure")
        # Only to an arm whose search looks where the piece lies (its half and the
        # middle); else it is left for later, this arm's again once the scene changed.
        b.add("give_up", HandToTheOtherArm(team, lambda s, o: area(s, MIDDLE).contains(o.position)),
              other="search", skip="skip", failure="failure")  # fmt: skip
        b.add("skip", SkipTargetState(), success="search", failure="failure")
        # Nothing left in its half: it looks over the middle at once if the other arm
        # does not hold it (measured, seeds 3, 4, 6: the arm idle 13-20 s, then both
        # last looks one after the other, 12-16 s after the last piece was placed);
        # what it saw stays in the shared memory while nothing moves a piece there.
        b.add("free", Branch(middle_free(side)), yes="early_look", no="idle")
        b.add("early_look", last_look(side, search),
              found="work", not_found="idle", failure="failure")  # fmt: skip
        # Idle while the other works, it looks over the middle as soon as it is free
        # (measured, bench dual at 5065591, seed 4: the right arm idle 17 s, its look
        # over the middle made after the left's last piece, 3.9 s of the run's end).
        free = functools.partial(coordinator.free_for, side, "middle")
        b.add("idle", WaitForWork(team, search, side, look=free), work="search",
              done="last_look", look="early_look", failure="failure")  # fmt: skip
        b.add("last_look", last_look(side, search),
              found="busy", not_found="finished", failure="failure")  # fmt: skip
        b.add("finished", Finished(team, side), success="success", failure="failure")
        b.add("busy", Busy(team, side), success="work", failure="failure")
        loops[side] = b.initial("search").build()
    b = StateMachineBuilder("dual_parallel")
    # One memory of the views looked at for both arms: the second arm's last look
    # need not look where the first one's just did (measured, seed 5: the two last
    # looks, one after the other with the middle held, took the run's last 12.5 s).
    shared = (DONE, SKIPPED, DEFERRED, SWEPT)
    b.add("arms", Concurrence("arms", loops, shared=shared), success="done", failure="failure")
    b.add("done", Done(), success="success", failure="failure")
    return b.initial("arms").build()
