"""The state-machine framework without a robot: running, nesting, validation, cancel."""

import threading

import pytest

from rapidbaxter.errors import ConfigurationError, RobotFailure
from rapidbaxter.tasks import (
    CANCELLED,
    Blackboard,
    BlackboardKey,
    InvalidOutcome,
    MachineDefinitionError,
    State,
    StateMachineBuilder,
)


class Count(State):
    """Succeeds until it has run ``limit`` times, then fails."""

    def __init__(self, limit, log):
        super().__init__()
        self.limit, self.log, self.runs = limit, log, 0

    def enter(self, ctx):
        self.log.append(("enter", id(self)))

    def handle(self, ctx):
        self.runs += 1
        return "success" if self.runs < self.limit else "failure"

    def exit(self, ctx):
        self.log.append(("exit", id(self)))


class Say(State):
    outcomes = ("yes", "no")

    def __init__(self, answer):
        super().__init__()
        self.answer = answer

    def handle(self, ctx):
        ctx.append(self.answer)
        return self.answer


class Block(State):
    """Waits until cancelled (or 30 s, so a broken cancel cannot hang the suite)."""

    def __init__(self):
        super().__init__()
        self.started = threading.Event()
        self.stopped_by_cancel = False
        self.exited = False

    def on_cancel(self):
        self.stopped_by_cancel = True

    def handle(self, ctx):
        self.started.set()
        self._event.wait(30)
        return "success"

    def exit(self, ctx):
        self.exited = True


def test_machine_runs_through_its_states_and_returns_the_final_outcome():
    log = []
    a, b = Count(3, log), Say("no")
    machine = (
        StateMachineBuilder("loop")
        .add("count", a)
        .on("success", "count")
        .on("failure", "ask")
        .add("ask", b, yes="success", no="failure")
        .initial("count")
        .build()
    )
    seen = []
    assert machine.run(seen) == "failure"
    assert a.runs == 3 and seen == ["no"]
    # enter/exit pair for every visit
    assert log == [("enter", id(a)), ("exit", id(a))] * 3
    assert [(r.source, r.outcome, r.target, r.final) for r in machine.history] == [
        ("count", "success", "count", False),
        ("count", "success", "count", False),
        ("count", "failure", "ask", False),
        ("ask", "no", "failure", True),
    ]
    times = [r.time for r in machine.history]
    assert times == sorted(times)
    assert machine.current is None


def test_machines_nest_as_states():
    inner = (
        StateMachineBuilder("inner", outcomes=("agreed", "refused"))
        .add("ask", Say("yes"), yes="agreed", no="refused")
        .initial("ask")
        .build()
    )
    outer = (
        StateMachineBuilder("outer")
        .add("sub", inner, agreed="again", refused="failure")
        .add("again", Say("no"), yes="success", no="success")
        .initial("sub")
        .build()
    )
    seen = []
    assert outer.run(seen) == "success"
    assert seen == ["yes", "no"]
    assert [r.target for r in inner.history] == ["agreed"]
    assert [r.source for r in outer.history] == ["sub", "again"]


def test_the_current_state_is_observable():
    entered, transitions = [], []
    machine = (
        StateMachineBuilder()
        .add("first", Say("yes"), yes="second", no="failure")
        .add("second", Say("no"), yes="success", no="success")
        .initial("first")
        .build()
    )
    machine.on_enter(entered.append)
    remove = machine.on_transition(transitions.append)
    machine.run([])
    assert entered == ["first", "second"]
    assert [t.source for t in transitions] == ["first", "second"]
    remove()
    machine.run([])
    assert len(transitions) == 2 and entered == ["first", "second"] * 2


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (
            lambda: StateMachineBuilder().add("a", Say("yes"), yes="success").initial("a"),
            "state 'a': outcome 'no' has no transition; add .on('no',",
        ),
        (
            lambda: StateMachineBuilder().add("a", Say("yes"), yes="b", no="success").initial("a"),
            "outcome 'yes' goes to 'b', which is neither a state nor a final outcome",
        ),
        (
            lambda: (
                StateMachineBuilder()
                .add("search", Say("yes"), yes="success", no="success")
                .add("focus", Say("yes"), yes="serch", no="success")
                .initial("search")
            ),
            "(did you mean 'search'?)",
        ),
        (
            lambda: (
                StateMachineBuilder()
                .add("a", Say("yes"), yes="success", no="failure")
                .add("b", Say("yes"), yes="a", no="a")
                .initial("a")
            ),
            "state 'b' can never be reached from the initial state 'a'",
        ),
        (
            lambda: StateMachineBuilder().add("a", Say("yes"), yes="success", no="failure"),
            "no initial state: call .initial(name) with one of ['a']",
        ),
        (
            lambda: (
                StateMachineBuilder()
                .add("a", Say("yes"), yes="success", no="x", maybe="a")
                .initial("a")
            ),
            "state 'a' (Say) has no outcome 'maybe'; its outcomes are ('yes', 'no')",
        ),
        (lambda: StateMachineBuilder(), "it has no states"),
    ],
)
def test_build_reports_what_to_fix(build, message):
    with pytest.raises(MachineDefinitionError) as err:
        build().build()
    assert message in str(err.value)


def test_build_lists_every_problem_at_once():
    builder = StateMachineBuilder().add("a", Say("yes"), yes="nowhere").initial("a")
    with pytest.raises(MachineDefinitionError) as err:
        builder.build()
    text = str(err.value)
    assert "outcome 'no' has no transition" in text and "goes to 'nowhere'" in text


def test_duplicate_names_and_shared_instances_are_refused_when_added():
    b = StateMachineBuilder().add("a", Say("yes"))
    with pytest.raises(MachineDefinitionError, match="duplicate state name 'a'"):
        b.add("a", Say("no"))
    shared = Say("yes")
    with pytest.raises(MachineDefinitionError, match="create one instance per state"):
        StateMachineBuilder().add("x", shared).add("y", shared)
    with pytest.raises(MachineDefinitionError, match="also a final outcome"):
        StateMachineBuilder().add("success", Say("yes"))
    with pytest.raises(MachineDefinitionError, match="got the class Say; pass an instance"):
        StateMachineBuilder().add("x", Say)  # type: ignore[arg-type]
    with pytest.raises(MachineDefinitionError, match="before any state"):
        StateMachineBuilder().on("success", "x")
    with pytest.raises(ConfigurationError, match="not valid"):
        StateMachineBuilder().add("has space", Say("yes"))


def test_declared_outcomes_are_checked_when_the_class_is_defined():
    with pytest.raises(ConfigurationError, match="'cancelled' is implicit"):

        class Bad(State):
            outcomes = ("done", "cancelled")

    with pytest.raises(ConfigurationError, match="non-empty tuple"):

        class Worse(State):
            outcomes = "done"


def test_an_undeclared_outcome_at_run_time_names_the_state():
    class Liar(State):
        def handle(self, ctx):
            return "maybe"

    m = StateMachineBuilder().add("liar", Liar(), success="success", failure="failure")
    with pytest.raises(InvalidOutcome, match="state 'liar' \\(Liar\\) returned 'maybe'"):
        m.initial("liar").build().run()


def test_a_robot_failure_is_the_failure_outcome_and_a_bug_propagates_after_exit():
    class Miss(State):
        exited = False

        def handle(self, ctx):
            raise RobotFailure("missed the grasp")

        def exit(self, ctx):
            type(self).exited = True

    m = StateMachineBuilder().add("grasp", Miss(), success="success", failure="failure")
    assert m.initial("grasp").build().run() == "failure"
    assert Miss.exited

    class Bug(Miss):
        def handle(self, ctx):
            raise ZeroDivisionError

    Bug.exited = False
    m = StateMachineBuilder().add("grasp", Bug(), success="success", failure="failure")
    with pytest.raises(ZeroDivisionError):
        m.initial("grasp").build().run()
    assert Bug.exited


def test_cancel_from_another_thread_stops_the_running_state_and_runs_its_exit():
    block = Block()
    inner = StateMachineBuilder("inner").add("block", block, success="success", failure="failure")
    machine = (
        StateMachineBuilder("outer")
        .add("nested", inner.initial("block").build(), success="success", failure="failure")
        .initial("nested")
        .build()
    )
    machine.start()
    assert block.started.wait(10)
    assert machine.running and machine.current == "nested"
    machine.cancel()
    assert machine.join(10) == CANCELLED
    assert block.stopped_by_cancel and block.exited
    assert machine.history[-1].target == CANCELLED and machine.history[-1].final


def test_a_cancel_that_waits_for_the_state_to_end_lets_the_machine_end():
    # As a search's cancel does: it waits until the action has ended, and the machine,
    # ending meanwhile, must not wait for the cancelling thread (this hung).
    ended = threading.Event()

    class WaitsForTheEnd(State):
        def __init__(self):
            super().__init__()
            self.go = threading.Event()

        def handle(self, ctx):
            assert self.go.wait(10)
            return "success"

        def on_cancel(self):
            self.go.set()
            if machine._finished.wait(5):
                ended.set()

    state = WaitsForTheEnd()
    machine = (
        StateMachineBuilder("m")
        .add("wait", state, success="success", failure="failure")
        .initial("wait")
        .build()
    )
    machine.start()
    machine.cancel()
    assert ended.is_set()  # the machine ended while the cancel waited for it
    assert machine.join(10) == CANCELLED


def test_a_started_machine_hands_back_its_exception():
    class Bug(State):
        def handle(self, ctx):
            raise KeyError("oops")

    m = StateMachineBuilder().add("bug", Bug(), success="success", failure="failure")
    machine = m.initial("bug").build().start()
    with pytest.raises(KeyError):
        machine.join(10)


def test_mermaid_names_every_state_and_transition():
    inner = (
        StateMachineBuilder("pick", outcomes=("picked", "missed"))
        .add("grasp", Say("yes"), yes="picked", no="missed")
        .initial("grasp")
        .build()
    )
    machine = (
        StateMachineBuilder("demo")
        .add("search", Say("yes"), yes="pick", no="search")
        .add("pick", inner, picked="success", missed="search")
        .initial("search")
        .build()
    )
    text = machine.to_mermaid()
    assert text.startswith("stateDiagram-v2\n")
    for line in (
        "[*] --> search",
        "search --> pick: yes",
        "search --> search: no",
        "state pick {",
        "pick__grasp --> pick__end_picked: yes",
        "pick__grasp --> pick__end_missed: no",
        "pick --> end_success: picked",
        "pick --> search: missed",
        "end_success --> [*]",
    ):
        assert line in text, line


def test_blackboard_is_typed():
    target = BlackboardKey("target", str)
    count = BlackboardKey("count", int)
    bb = Blackboard()
    bb.set(target, "red")
    assert bb.get(target) == "red" and target in bb and count not in bb
    assert bb.get(count, 0) == 0
    with pytest.raises(ConfigurationError, match="holds str, not int"):
        bb.set(target, 3)  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match=r"blackboard key 'count'.*target"):
        bb.get(count)
    with pytest.raises(ConfigurationError, match="already used with type str"):
        bb.set(BlackboardKey("target", int), 3)
    assert bb.pop(target) == "red" and target not in bb
