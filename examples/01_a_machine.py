"""Lesson 1 — a machine. Two states of your own and a builder that wires their
outcomes: Baxter looks around the table twice, then nods and smiles. Run it with
``python examples/01_a_machine.py``: it runs on the simulated Baxter."""

import rapidbaxter as rb

ROUNDS = rb.BlackboardKey("rounds", int)


class LookAround(rb.TaskState):
    def handle(self, ctx: rb.TaskContext) -> str:
        ctx.face.show(rb.Faces.SEARCHING, "Looking around the table")
        for y in (0.4, -0.4):  # m: a point on the robot's left, then one on its right
            self.wait(ctx.face.look_at((0.6, y, -0.19)))
        return rb.SUCCESS


class Greet(rb.TaskState):
    def handle(self, ctx: rb.TaskContext) -> str:
        ctx.blackboard.set(ROUNDS, ctx.blackboard.get(ROUNDS, 0) + 1)
        if ctx.blackboard.get(ROUNDS) < 2:
            return rb.FAILURE  # look around once more
        ctx.face.show(rb.Faces.HAPPY, "Hello! Ready to sort some Duplo")
        self.wait(ctx.face.nod())
        return rb.SUCCESS


def main(robot: rb.Robot | None = None) -> str:
    return (
        rb.StateMachineBuilder("hello")
        .add("look", LookAround(), success="greet", failure="failure")
        .add("greet", Greet(), success="success", failure="look")
        .initial("look")
        .build()
        .run(rb.TaskContext(robot or rb.SimRobot("rainbow")))
    )


if __name__ == "__main__":
    print(main())
