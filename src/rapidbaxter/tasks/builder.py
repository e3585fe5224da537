"""StateMachineBuilder: build a machine by method chaining (thesis §4.4).

::

    machine = (
        StateMachineBuilder("sort")
        .add("search", Search()).on("success", "pick").on("failure", "search")
        .add("pick", Pick(), success="success", failure="search")
        .initial("search")
        .build()
    )

Transitions go to another state or to one of the machine's final outcomes (by
default ``success`` and ``failure``). Construction and use are separate (thesis
§3.6): states never construct their successors. ``build()`` checks the whole machine
and lists every problem with how to fix it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.tasks.machine import StateMachine
from rapidbaxter.tasks.state import CANCELLED, FAILURE, SUCCESS, State, check_name, check_outcomes


class MachineDefinitionError(ConfigurationError):
    """A state machine that cannot be built as described; the message says what to fix."""


class StateMachineBuilder:
    """Fluent construction of a :class:`StateMachine`.

    Args:
        name: the machine's name (in logs and diagrams).
        outcomes: the machine's final outcomes; transitions may end the machine with
            any of them. Nested in another machine, they are its outcomes as a state.
    """

    def __init__(self, name: str = "machine", outcomes: tuple[str, ...] = (SUCCESS, FAILURE)):
        self._name = check_name("machine", name)
        self._outcomes = check_outcomes(f"machine {name!r}", tuple(outcomes))
        self._states: dict[str, State] = {}
        self._transitions: dict[str, dict[str, str]] = {}
        self._initial: str | None = None
        self._last: str | None = None

    def add(self, name: str, state: State, **transitions: str) -> StateMachineBuilder:
        """Add ``state`` as ``name``; keyword arguments are transitions
        (``success="next"``). Later :meth:`on` calls add transitions to it."""
        check_name("state", name)
        if isinstance(state, type) and issubclass(state, State):
            raise MachineDefinitionError(
                f"state {name!r}: got the class {state.__name__}; pass an instance, "
                f"{state.__name__}(...)"
            )
        if not isinstance(state, State):
            raise MachineDefinitionError(
                f"state {name!r}: expected a State instance, got {type(state).__name__}"
            )
        if name in self._states:
            raise MachineDefinitionError(
                f"duplicate state name {name!r}: each state needs its own name"
            )
        if name in self._outcomes:
            raise MachineDefinitionError(
                f"state name {name!r} is also a final outcome of machine {self._name!r}; "
                "rename the state"
            )
        for other, existing in self._states.items():
            if existing is state:
                raise MachineDefinitionError(
                    f"the same {type(state).__name__} object is added as {other!r} and "
                    f"{name!r}: create one instance per state"
                )
        self._states[name] = state
        self._transitions[name] = {}
        self._last = name
        for outcome, target in transitions.items():
            self.on(outcome, target)
        return self

    def on(self, outcome: str, target: str) -> StateMachineBuilder:
        """When the state added last ends with ``outcome``, go to ``target`` (a state's
        name or a final outcome of the machine)."""
        if self._last is None:
            raise MachineDefinitionError(
                f"on({outcome!r}, {target!r}) before any state: call add(name, state) first"
            )
        check_name("outcome", outcome)
        check_name("transition target", target)
        table = self._transitions[self._last]
        if outcome in table:
            raise MachineDefinitionError(
                f"state {self._last!r} already goes to {table[outcome]!r} on {outcome!r}"
            )
        table[outcome] = target
        return self

    def initial(self, name: str) -> StateMachineBuilder:
        """The state the machine starts in."""
        self._initial = check_name("state", name)
        return self

    def build(self) -> StateMachine:
        """Validate and return the machine."""
        problems = self._problems()
        if problems:
            raise MachineDefinitionError(
                f"machine {self._name!r} is not valid:\n" + "\n".join(f"  - {p}" for p in problems)
            )
        assert self._initial is not None
        return StateMachine(
            self._name, self._states, self._transitions, self._initial, self._outcomes
        )

    def _problems(self) -> list[str]:
        states, finals = self._states, self._outcomes
        if not states:
            return ["it has no states: add one with .add(name, state)"]
        problems: list[str] = []
        if self._initial is None:
            problems.append(f"no initial state: call .initial(name) with one of {sorted(states)}")
        elif self._initial not in states:
            problems.append(
                f"the initial state {self._initial!r} is not a state{_hint(self._initial, states)}"
            )
        for name, state in states.items():
            table = self._transitions[name]
            for outcome in table:
                if outcome == CANCELLED:
                    problems.append(
                        f"state {name!r}: {CANCELLED!r} needs no transition (a cancelled "
                        "machine always ends cancelled); remove it"
                    )
                elif outcome not in state.outcomes:
                    problems.append(
                        f"state {name!r} ({type(state).__name__}) has no outcome {outcome!r}; "
                        f"its outcomes are {state.outcomes}"
                    )
            for outcome in state.outcomes:
                if outcome not in table:
                    problems.append(
                        f"state {name!r}: outcome {outcome!r} has no transition; add "
                        f".on({outcome!r}, <state or one of {finals}>) after .add({name!r}, ...)"
                    )
            for outcome, target in table.items():
                if target not in states and target not in finals:
                    problems.append(
                        f"state {name!r}: outcome {outcome!r} goes to {target!r}, which is "
                        f"neither a state nor a final outcome {finals}"
                        f"{_hint(target, [*states, *finals])}"
                    )
        if self._initial in states:
            seen = {self._initial}
            todo = [self._initial]
            while todo:
                for target in self._transitions[todo.pop()].values():
                    if target in states and target not in seen:
                        seen.add(target)
                        todo.append(target)
            for name in states:
                if name not in seen:
                    problems.append(
                        f"state {name!r} can never be reached from the initial state "
                        f"{self._initial!r}: add a transition to it, or remove it"
                    )
        return problems


def _hint(name: str, valid: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(valid), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
