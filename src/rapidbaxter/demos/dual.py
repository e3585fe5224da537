"""The dual demo: both arms in turn, each with the single-arm machine of the other
demos. An arm takes the pieces on its side (near the border: the arm whose box it
is); a piece whose box is on the other side is put down on the border for the other
arm. The pieces that need no hand-over go first, so that the border stays clear for
those that do. An arm turns aside (parked) when it leaves the shared area after its
work, and before the other works if it still reaches into the middle."""

from __future__ import annotations

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.manipulation import BoxPlace, HandOver
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.scenario import Scenario
from rapidbaxter.tasks import (
    Cell,
    Done,
    StateMachine,
    StateMachineBuilder,
    pick_and_place,
    table_area,
)
from rapidbaxter.tasks.states import (
    DecideArmState,
    LeaveSharedAreaState,
    OtherArmState,
    SearchState,
    SkipTargetState,
)

ARMS = ("left", "right")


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

    b = StateMachineBuilder("dual")
    b.add("search", SearchState(area, sides=ARMS, order=hand_overs_last), found="decide",
          not_found="done")  # fmt: skip
    b.add("done", Done(), success="success", failure="failure")
    b.add("decide", decide, left="left_arm", right="right_arm", failure="failure")
    for machine in arms.values():  # a piece one arm cannot take goes to the other
        b.add(machine.name, machine, placed="leave", lost="search", skip="other", failure="failure")
    b.add("other", OtherArmState(home="parked"), left="left_arm", right="right_arm",
          skip="skip", failure="failure")  # fmt: skip
    b.add("leave", LeaveSharedAreaState(home="parked"), success="search", failure="failure")
    b.add("skip", SkipTargetState(), success="search", failure="failure")
    return b.initial("search").build()
