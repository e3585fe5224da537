"""Machines at the same time: the simulated clock's actors, and the Concurrence
container's outcome and cancellation rules."""

import threading
import time

import pytest

from rapidbaxter.errors import ConfigurationError, RobotConnectionLost
from rapidbaxter.robot import SimRobot
from rapidbaxter.tasks import (
    CANCELLED,
    DONE,
    Concurrence,
    State,
    StateMachineBuilder,
    TaskContext,
    TaskState,
)


@pytest.fixture(scope="module")
def robot():
    r = SimRobot("rainbow", seed=0)
    yield r
    r.close()


def _actors_log(robot: SimRobot) -> list[tuple[str, float]]:
    clock = robot.clock
    seen: list[tuple[str, float]] = []
    plan = {"a": [0.3, 0.3, 0.1], "b": [0.2, 0.4, 0.5]}
    actors = {name: clock.actor(name) for name in plan}

    def work(name: str) -> None:
        with actors[name]:
            for dt in plan[name]:
                clock.sleep(dt)
                seen.append((name, round(clock.now() - start, 6)))

    start = clock.now()
    threads = [threading.Thread(target=work, args=(n,)) for n in plan]
    for t in threads:
        t.start()
    clock.wait_until(lambda: not any(t.is_alive() for t in threads), None)
    for t in threads:
        t.join()
    return seen


def test_actors_wake_in_time_order_and_repeat(robot):
    first = _actors_log(robot)
    assert first == _actors_log(robot)  # the same on every run
    times = [t for _, t in first]
    assert times == sorted(times)  # each wakes at its instant, never late
    assert dict.fromkeys(n for n, _ in first) == {"b": None, "a": None}
    # At the same instant (0.6 s) the actor made first runs first.
    at_06 = [n for n, t in first if abs(t - 0.6) < 1e-3]
    assert at_06 == ["a", "b"]


def test_time_stands_still_while_an_actor_works(robot):
    clock = robot.clock
    a, b = clock.actor("a"), clock.actor("b")
    stamps: dict[str, tuple[float, float]] = {}

    def busy() -> None:
        with a:
            t0 = clock.now()
            time.sleep(0.2)  # computing (planning), no robot wait
            stamps["a"] = (t0, clock.now())

    def sleeper() -> None:
        with b:
            clock.sleep(0.05)
            stamps["b"] = (0.0, clock.now())

    threads = [threading.Thread(target=busy), threading.Thread(target=sleeper)]
    for t in threads:
        t.start()
    clock.wait_until(lambda: len(stamps) == 2, None)
    assert stamps["a"][0] == stamps["a"][1]
    assert stamps["b"][1] >= stamps["a"][1] + 0.05 - 1e-6


def test_an_actor_cannot_be_entered_twice(robot):
    actor = robot.clock.actor("once")
    with actor, pytest.raises(ConfigurationError, match="already in use"), actor:
        pass
    with pytest.raises(ConfigurationError, match="has left"), actor:
        pass


class Ends(State):
    outcomes = ("success", "failure", "other")

    def __init__(self, outcome: str, after: float = 0.0) -> None:
        super().__init__()
        self.outcome, self.after = outcome, after

    def handle(self, ctx):
        if self._event.wait(self.after):
            return CANCELLED
        return self.outcome


class WaitsForCancel(State):
    def handle(self, ctx):
        if not self._event.wait(10.0):
            raise AssertionError("never cancelled")
        return CANCELLED


class Raises(State):
    def handle(self, ctx):
        raise RobotConnectionLost("the robot is gone")


def test_all_succeed():
    c = Concurrence("both", {"left": Ends("success"), "right": Ends("success", 0.05)})
    assert c.handle(None) == "success"
    assert c.child_outcomes == {"left": "success", "right": "success"}


def test_the_first_failure_cancels_the_other():
    c = Concurrence("both", {"left": Ends("failure", 0.05), "right": WaitsForCancel()})
    assert c.handle(None) == "failure"
    assert c.child_outcomes == {"left": "failure", "right": CANCELLED}


def test_an_outcome_map_picks_the_outcome():
    c = Concurrence(
        "both",
        {"left": Ends("other"), "right": Ends("success")},
        outcomes=("success", "partly", "failure"),
        outcome_map={
            "success": {"left": "success", "right": "success"},
            "partly": {"right": "success"},
        },
    )
    assert c.handle(None) == "partly"


def test_cancelling_the_container_cancels_both():
    c = Concurrence("both", {"left": WaitsForCancel(), "right": WaitsForCancel()})
    result: list[str] = []
    t = threading.Thread(target=lambda: result.append(c.handle(None)))
    t.start()
    time.sleep(0.1)
    c.request_cancel()
    t.join(5.0)
    assert result == [CANCELLED]
    assert c.child_outcomes == {"left": CANCELLED, "right": CANCELLED}


def test_an_error_stops_the_others_and_is_raised():
    c = Concurrence("both", {"left": Raises(), "right": WaitsForCancel()})
    with pytest.raises(RobotConnectionLost):
        c.handle(None)
    assert c.child_outcomes["right"] == CANCELLED


def test_bad_definitions_are_clear():
    with pytest.raises(ConfigurationError, match="not a child"):
        Concurrence("c", {"a": Ends("success")}, outcome_map={"success": {"b": "success"}})
    with pytest.raises(ConfigurationError, match="no outcome 'placed'"):
        Concurrence("c", {"a": Ends("success")}, outcome_map={"success": {"a": "placed"}})
    with pytest.raises(ConfigurationError, match="not a State"):
        Concurrence("c", {"a": Ends})  # type: ignore[dict-item]


class Sleeps(TaskState):
    def __init__(self, seconds: float, marker: int) -> None:
        super().__init__()
        self.seconds, self.marker = seconds, marker

    def handle(self, ctx: TaskContext) -> str:
        self.sleep(ctx, self.seconds)
        ctx.blackboard.update(DONE, lambda old: (*(old or ()), self.marker))
        ctx.record("slept", seconds=self.seconds)
        return "success"


def test_machines_at_once_on_the_robot_take_the_longer_time(robot):
    ctx = TaskContext(robot, attach_face=False)
    c = Concurrence("arms", {"left": Sleeps(1.0, 1), "right": Sleeps(0.4, 2)})
    machine = (
        StateMachineBuilder("m").add("arms", c, success="success", failure="failure")
        .initial("arms").build()
    )  # fmt: skip
    t0 = robot.clock.now()
    assert machine.run(ctx) == "success"
    assert robot.clock.now() - t0 == pytest.approx(1.0, abs=0.01)  # not 1.4 s: at once
    events = ctx.log.events("slept")
    assert [e.data["actor"] for e in events] == ["right", "left"]  # each names its arm
    assert sorted(ctx.blackboard.get(DONE)) == [1, 2]  # shared, both got in
    mermaid = machine.to_mermaid()
    assert "state arms {" in mermaid and "--" in mermaid


def test_a_team_shares_out_pieces_and_hands_over_given_up_ones():
    from types import SimpleNamespace

    from rapidbaxter.tasks import Team

    piece = SimpleNamespace(marker_id=7, position=(0.6, -0.2, 0.0))
    team = Team(("left", "right"), owner=lambda o: "right" if o.position[1] < 0 else "left")
    assert team.takes("right", piece) and not team.takes("left", piece)
    assert team.give_up("right", piece) == "left"  # the other arm may try it now
    assert team.takes("left", piece) and not team.takes("right", piece)
    assert team.posts("left") == [7] and team.take_posts("left") == [7] and not team.posts("left")
    assert team.give_up("left", piece) is None  # every arm gave up: left for later
    # ... and its owner's again, not nobody's: SkipTargetState holds it back until
    # the scene has changed, and then it is tried again.
    assert team.takes("right", piece) and not team.takes("left", piece)
    assert team.give_up("right", piece) == "left"
    team.moved(7)  # put down somewhere new: its owner may try again
    assert team.takes("right", piece)
    team.set_idle("left", True)
    assert not team.all_idle()
    team.set_idle("right", True)
    assert team.all_idle()
    # Done for good: the arm that ends last knows none is left to need room.
    assert not team.others_finished("right")
    team.finish("left")
    assert team.others_finished("right") and not team.others_finished("left")
    with pytest.raises(ConfigurationError, match="two arms"):
        Team(("left",), owner=lambda o: "left")


def test_a_piece_given_up_goes_only_to_an_arm_that_can_take_it():
    # The parallel dual demo, seed 2 (with the middle's work ordered otherwise): the
    # left arm's view of a piece deep in its half was blocked by the right arm at work;
    # given to the right arm, out of its reach, it was never tried again, and the demo
    # ended with it on the table.
    from types import SimpleNamespace

    from rapidbaxter.tasks import Team

    deep = SimpleNamespace(marker_id=21, position=(0.6, 0.247, 0.0))
    team = Team(("left", "right"), owner=lambda o: "right" if o.position[1] < 0 else "left")
    reaches = {"left": lambda y: y > -0.1, "right": lambda y: y < 0.1}
    assert team.give_up("left", deep, can=lambda s: reaches[s](deep.position[1])) is None
    assert not team.posts("right")  # nothing posted to an arm that cannot take it
    assert team.takes("left", deep) and not team.takes("right", deep)  # the left's, later
    near = SimpleNamespace(marker_id=22, position=(0.6, 0.05, 0.0))
    assert team.give_up("left", near, can=lambda s: reaches[s](near.position[1])) == "right"
    assert team.takes("right", near) and team.posts("right") == [22]


def test_a_forked_blackboard_keeps_its_own_slots_and_shares_the_rest():
    from rapidbaxter.tasks import ARM, Blackboard

    parent = Blackboard()
    a, b = parent.fork((DONE,)), parent.fork((DONE,))
    a.set(ARM, "left")
    b.set(ARM, "right")
    assert a.get(ARM) == "left" and b.get(ARM) == "right" and ARM not in parent
    a.update(DONE, lambda old: (*(old or ()), 1))
    b.update(DONE, lambda old: (*(old or ()), 2))
    assert parent.get(DONE) == (1, 2) == a.get(DONE) == b.get(DONE)


def test_an_idle_arm_looks_once_when_a_look_would_help_and_is_busy_while_it_looks():
    """The parallel dual demo's idle arm: it looks over the middle as soon as the
    middle is free (``look``), marked busy so that the other arm does not end the run
    meanwhile; a second wait does not look again, and all idle, it is done."""
    from rapidbaxter.tasks import SearchState, Team, open_cell, table_area
    from rapidbaxter.tasks.states import WaitForWork

    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    ctx, clock = cell.ctx, robot.clock
    team = Team(("left", "right"), owner=lambda o: "left")
    # No piece it sees is its (the cameras see rainbow's): it waits.
    area = table_area((0.6, 0.2, -0.17), (0.3, 0.3))
    search = SearchState(area, sides=["left"], predicate=lambda o: False)
    free_at = clock.now() + 0.5
    wait = WaitForWork(team, search, "left", poll=0.1, look=lambda: clock.now() >= free_at)
    assert "look" in wait.outcomes and "look" not in WaitForWork(team, search, "right").outcomes
    assert wait.handle(ctx) == "look"  # the right arm works meanwhile
    assert clock.now() >= free_at  # (it parked first, out of the right arm's way)
    team.set_idle("right", True)
    assert not team.all_idle()  # the left is busy while it looks
    team.set_idle("right", False)
    # Back from its look, it waits (no second look, though ``look()`` still holds)
    # until the right arm is idle too: all is done.
    threading.Timer(0.3, team.set_idle, ("right", True)).start()
    assert wait.handle(ctx) == "done" and team.all_idle()
    cell.close()
    robot.close()
