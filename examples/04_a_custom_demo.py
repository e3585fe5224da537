"""Lesson 4 — a demo of your own, from stock states and one custom state. The right
arm puts the warm-coloured pieces into their boxes and leaves the others where they
lie. The README's tutorial walks through it."""

import rapidbaxter as rb

WARM = ("red", "orange", "yellow")


def warm(piece: rb.PerceivedObject) -> bool:
    return piece.colour in WARM


class OnlyWarm(rb.TaskState):
    """The custom state: is the piece found one we want?"""

    outcomes = ("wanted", "unwanted", "failure")

    def handle(self, ctx: rb.TaskContext) -> str:
        piece = ctx.blackboard.get(rb.TARGET)
        if warm(piece):
            return "wanted"
        ctx.blackboard.set(rb.PROBLEM, f"{piece.colour} is not a warm colour")
        return "unwanted"


def build(cell: rb.Cell, scenario: rb.Scenario) -> rb.StateMachine:
    t = scenario.table
    area = rb.table_area((t.center_x, 0.0, t.top_z), t.work_area)
    arm = rb.pick_and_place("right", rb.BoxPlace.from_workcell(cell.robot.workcell))
    return (
        rb.StateMachineBuilder("warm")
        .add("park", rb.ParkArm("left"), success="search", failure="failure")
        .add(
            "search",
            rb.SearchState(area, sides=["right"]),
            found="choose",
            not_found="done",
            failure="failure",
        )
        .add("choose", OnlyWarm(), wanted=arm.name, unwanted="skip", failure="failure")
        .add(arm.name, arm, placed="search", lost="search", skip="skip", failure="failure")
        .add("skip", rb.SkipTargetState(tries=1), success="search", failure="failure")
        .add("done", rb.Done(wanted=warm), success="success", failure="failure")
        .initial("park")
        .build()
    )


def main(pieces: int = 3, seed: int = 0) -> tuple[str, list[str]]:
    """Run it; the outcome and the pieces in their boxes (the simulator's truth)."""
    scenario = rb.load_scenario("boxes", seed=seed, pieces=pieces)
    robot = rb.SimRobot(scenario, seed=seed)
    cell = rb.open_cell(robot)
    try:
        return build(cell, scenario).run(cell.ctx), rb.pieces_in_place(robot, scenario)
    finally:
        cell.close()
        robot.close()


if __name__ == "__main__":
    print(main())
