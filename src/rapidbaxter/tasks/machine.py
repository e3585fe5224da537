"""StateMachine: runs states along their transitions until a final outcome.

A machine is itself a :class:`State` whose outcomes are its final outcomes, so a
machine can be a state of a bigger one (thesis §2.5). Build machines with
:class:`~rapidbaxter.tasks.builder.StateMachineBuilder`, which validates them.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from rapidbaxter.errors import ActionTimeout, RapidBaxterError, RobotFailure
from rapidbaxter.tasks.concurrence import Concurrence
from rapidbaxter.tasks.context import TaskContext
from rapidbaxter.tasks.running import run_state
from rapidbaxter.tasks.state import CANCELLED, FAILURE, State

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TransitionRecord:
    """One transition taken.

    Attributes:
        time: when, s (robot time with a ``TaskContext``, else since the run began).
        source: the state left.
        outcome: the outcome it ended with.
        target: the next state, or the machine's final outcome.
        final: True when ``target`` is a final outcome (the machine ended).
    """

    time: float
    source: str
    outcome: str
    target: str
    final: bool


class StateMachine(State):
    """A validated machine of named states (build it with ``StateMachineBuilder``).

    Run it with :meth:`run` (blocks, returns the final outcome) or :meth:`start`
    (background thread) then :meth:`join`; :meth:`cancel` stops it from any thread.
    """

    def __init__(
        self,
        name: str,
        states: Mapping[str, State],
        transitions: Mapping[str, Mapping[str, str]],
        initial: str,
        outcomes: tuple[str, ...],
    ) -> None:
        super().__init__()
        self.name = name
        self.states: Mapping[str, State] = dict(states)
        self.transitions: Mapping[str, Mapping[str, str]] = {
            k: dict(v) for k, v in transitions.items()
        }
        self.initial = initial
        self.outcomes = outcomes
        self.history: list[TransitionRecord] = []
        """Transitions of the last run, in order."""
        self._current: str | None = None
        self._lock = threading.Lock()
        self._enter_listeners: list[Callable[[str], None]] = []
        self._transition_listeners: list[Callable[[TransitionRecord], None]] = []
        self._thread: threading.Thread | None = None
        self._finished = threading.Event()
        self._thread_result: tuple[str | None, BaseException | None] = (None, None)
        self.fatal_error: RobotFailure | None = None
        """Why a started machine left through ``failure`` at once (the robot was lost)."""

    # ------------------------------------------------------------------ running

    @property
    def current(self) -> str | None:
        """The name of the state running now (None when the machine is not running)."""
        return self._current

    def run(self, ctx: Any = None) -> str:
        """Run from the initial state until a final outcome, and return it."""
        self.reset_cancel()
        return self.handle(ctx)

    def handle(self, ctx: Any) -> str:
        self.history = []
        clock = _clock_of(ctx)
        name = self.initial
        while True:
            state = self.states[name]
            with self._lock:
                self._current = name
                state.reset_cancel()
                if self.cancel_requested:
                    state.request_cancel()
            for enter_cb in list(self._enter_listeners):
                enter_cb(name)
            outcome = self._run_state(name, state, ctx)
            if self.cancel_requested:
                outcome = CANCELLED
            target = CANCELLED if outcome == CANCELLED else self.transitions[name][outcome]
            record = TransitionRecord(clock(), name, outcome, target, target in self._finals)
            self.history.append(record)
            log.info("%s: %s --%s--> %s (t=%.2f s)", self.name, name, outcome, target, record.time)
            for cb in list(self._transition_listeners):
                cb(record)
            if record.final:
                with self._lock:
                    self._current = None
                return target
            name = target

    @property
    def _finals(self) -> tuple[str, ...]:
        return (*self.outcomes, CANCELLED)

    def _run_state(self, name: str, state: State, ctx: Any) -> str:
        return run_state(self.name, name, state, ctx)

    def on_cancel(self) -> None:
        # Not holding the lock while the state cancels: its cancel may wait (in robot
        # time) for an action to end, and this machine's own thread needs the lock to
        # end (measured: the parallel dual demo's seed 2 hung for good, the other
        # arm's thread cancelling this machine's search as the machine ended).
        with self._lock:
            current = self._current
        if current is not None:
            self.states[current].request_cancel()

    # ------------------------------------------------------------------ threads

    def start(self, ctx: Any = None) -> StateMachine:
        """Run the machine on a background thread; :meth:`join` for the outcome."""
        if self.running:
            raise RapidBaxterError(f"machine {self.name!r} is already running")
        self.reset_cancel()
        self._thread_result = (None, None)
        self.fatal_error = None
        # join() waits on this, not on the thread: a Thread.join() interrupted by
        # Ctrl-C leaves the thread looking finished while it still runs (CPython).
        finished = self._finished = threading.Event()

        def body() -> None:
            try:
                self._thread_result = (self.handle(ctx), None)
            except RobotFailure as exc:
                if not (exc.fatal and FAILURE in self.outcomes):
                    self._thread_result = (None, exc)
                    return
                log.error("%s: leaving through failure: %s", self.name, exc)
                self.fatal_error = exc
                self._thread_result = (FAILURE, None)
            except BaseException as exc:  # handed to join()
                self._thread_result = (None, exc)
            finally:
                finished.set()

        self._thread = threading.Thread(target=body, name=f"machine-{self.name}", daemon=True)
        self._thread.start()
        return self

    @property
    def running(self) -> bool:
        return self._thread is not None and not self._finished.is_set()

    def join(self, timeout: float | None = None) -> str:
        """Wait (wall-clock ``timeout`` s) for a started machine; return its outcome,
        or raise what it raised."""
        if self._thread is None:
            raise RapidBaxterError(f"machine {self.name!r} was not started: call start() first")
        if not self._finished.wait(timeout):
            raise ActionTimeout(f"machine {self.name!r} still running after {timeout} s")
        self._thread.join()
        outcome, exc = self._thread_result
        if exc is not None:
            raise exc
        assert outcome is not None
        return outcome

    def cancel(self) -> None:
        """Stop the machine from any thread: the running state is asked to stop (its
        ``on_cancel`` stops its motion), its ``exit`` runs, and the machine ends
        ``cancelled``."""
        self.request_cancel()

    # ------------------------------------------------------------------ introspection

    def on_enter(self, callback: Callable[[str], None]) -> Callable[[], None]:
        """Call ``callback(state_name)`` whenever a state is entered; returns a function
        that removes the callback."""
        self._enter_listeners.append(callback)
        return lambda: self._enter_listeners.remove(callback)

    def on_transition(self, callback: Callable[[TransitionRecord], None]) -> Callable[[], None]:
        """Call ``callback(record)`` after every transition; returns a remover."""
        self._transition_listeners.append(callback)
        return lambda: self._transition_listeners.remove(callback)

    def to_mermaid(self) -> str:
        """The machine as a Mermaid ``stateDiagram-v2`` (nested machines as composite
        states; final outcomes as end nodes)."""
        lines = ["stateDiagram-v2"]
        lines += self._mermaid_body("", "    ")
        return "\n".join(lines) + "\n"

    def _mermaid_body(self, prefix: str, indent: str) -> list[str]:
        out: list[str] = []
        for name, state in self.states.items():
            node = f"{prefix}{name}"
            if isinstance(state, StateMachine):
                out.append(f"{indent}state {node} {{")  # Mermaid's composite state takes an id
                out += state._mermaid_body(f"{node}__", indent + "    ")
                out.append(f"{indent}}}")
            elif isinstance(state, Concurrence):
                # Concurrent regions of one composite state, split by "--".
                out.append(f"{indent}state {node} {{")
                for k, (child, sub) in enumerate(state.children.items()):
                    if k:
                        out.append(f"{indent}    --")
                    region = f"{node}__{child}"
                    if isinstance(sub, StateMachine):
                        out.append(f"{indent}    state {region} {{")
                        out += sub._mermaid_body(f"{region}__", indent + "        ")
                        out.append(f"{indent}    }}")
                    else:
                        out.append(f'{indent}    state "{child}" as {region}')
                    out.append(f"{indent}    [*] --> {region}")
                out.append(f"{indent}}}")
            else:
                out.append(f'{indent}state "{name}" as {node}')
        for outcome in self.outcomes:
            out.append(f'{indent}state "{outcome}" as {prefix}end_{outcome}')
        out.append(f"{indent}[*] --> {prefix}{self.initial}")
        for name, table in self.transitions.items():
            for outcome, target in table.items():
                dest = f"{prefix}end_{target}" if target in self.outcomes else f"{prefix}{target}"
                out.append(f"{indent}{prefix}{name} --> {dest}: {outcome}")
        for outcome in self.outcomes:
            out.append(f"{indent}{prefix}end_{outcome} --> [*]")
        return out


def _clock_of(ctx: Any) -> Callable[[], float]:
    if isinstance(ctx, TaskContext):
        return ctx.robot.clock.now
    start = time.monotonic()
    return lambda: time.monotonic() - start
