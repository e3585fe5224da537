"""States that only choose the way on: a machine's ``if``."""

from __future__ import annotations

from collections.abc import Callable

from rapidbaxter.tasks.context import TaskContext, TaskState


class Branch(TaskState):
    """``yes`` when ``test(ctx)`` holds, else ``no`` (moves nothing): a step of the work
    that only some pieces need, e.g. a look at the border before a piece is put down
    there for the other arm.

    Example::

        b.add("hand_over?", Branch(lambda ctx: is_hand_over(ctx)), yes="look", no="work")
    """

    outcomes = ("yes", "no")

    def __init__(self, test: Callable[[TaskContext], bool]) -> None:
        super().__init__()
        self.test = test

    def handle(self, ctx: TaskContext) -> str:
        return "yes" if self.test(ctx) else "no"
