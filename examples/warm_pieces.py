"""Tutorial: a new demo from stock states and one custom state. The right arm puts
the warm-coloured pieces into their boxes and leaves the others where they lie."""

import rapidbaxter as rb
from rapidbaxter.demos import Done, ParkArm, open_cell, pick_and_place, pieces_in_place, table_area
from rapidbaxter.manipulation import BoxPlace
from rapidbaxter.sim.scenario import load_scenario
from rapidbaxter.tasks import PROBLEM, TARGET
from rapidbaxter.tasks.states import SearchState, SkipTargetState

WARM = ("red", "orange", "yellow")


class OnlyWarm(rb.TaskState):
    """The custom state: is the piece found one we want?"""

    outcomes = ("wanted", "unwanted", "failure")

    def handle(self, ctx: rb.TaskContext) -> str:
        piece = ctx.blackboard.get(TARGET)
        if piece.colour in WARM:
            return "wanted"
        ctx.blackboard.set(PROBLEM, f"{piece.colour} is not a warm colour")
        return "unwanted"


def build(cell, scenario) -> rb.StateMachine:
    t = scenario.table
    area = table_area((t.center_x, 0.0, t.top_z), t.work_area)
    arm = pick_and_place("right", BoxPlace.from_workcell(cell.robot.workcell))
    return (
        rb.StateMachineBuilder("warm")
        .add("park", ParkArm("left"), success="search", failure="failure")
        .add("search", SearchState(area, sides=["right"]), found="choose", not_found="done")
        .add("choose", OnlyWarm(), wanted=arm.name, unwanted="skip", failure="failure")
        .add(arm.name, arm, placed="search", lost="search", skip="skip", failure="failure")
        .add("skip", SkipTargetState(), success="search", failure="failure")
        .add("done", Done(), success="success", failure="failure")
        .initial("park")
        .build()
    )


def main(pieces: int = 3, seed: int = 0) -> tuple[str, list[str]]:
    """Run it; the outcome and the pieces in their boxes (the simulator's truth)."""
    scenario = load_scenario("boxes", seed=seed, pieces=pieces)
    robot = rb.SimRobot(scenario, seed=seed)
    cell = open_cell(robot)
    try:
        return build(cell, scenario).run(cell.ctx), pieces_in_place(robot, scenario)
    finally:
        cell.close()
        robot.close()


if __name__ == "__main__":
    print(main())
