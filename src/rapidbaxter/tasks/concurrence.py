"""Concurrence: states (usually whole machines) run at the same time, as SMACH's
``Concurrence`` runs them — both arms working at once.

Each child runs on its own thread with its own context (:meth:`TaskContext.fork`:
its own blackboard but for the shared keys, its name on every event it records). On
the simulator the children are the clock's actors, so a seeded run repeats (see
``rapidbaxter.robot.sim_clock``). The container ends when every child has ended; its
outcome comes from the children's outcomes by ``outcome_map``, in order, else
``default``. A child ending with an outcome in ``cancel_on`` (by default
``failure``) cancels the others at once; cancelling the container cancels them all.
A child that raises (a lost robot) cancels the others, and the container raises the
same error once they have stopped.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterable, Mapping
from contextlib import AbstractContextManager, nullcontext
from typing import Any

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.tasks.blackboard import BlackboardKey
from rapidbaxter.tasks.context import TaskContext
from rapidbaxter.tasks.keys import DEFERRED, DONE, SKIPPED
from rapidbaxter.tasks.running import run_state
from rapidbaxter.tasks.state import CANCELLED, FAILURE, SUCCESS, State, check_name, check_outcomes

log = logging.getLogger(__name__)


class Concurrence(State):
    """Runs ``children`` (name → state) at the same time (see the module).

    Args:
        name: the container's name (threads, logs, diagrams).
        children: the states to run, by name (a child's name is its actor's: an arm's
            machine is best named after the arm).
        outcomes: the container's outcomes.
        outcome_map: outcome → {child: the child's outcome}: the first entry all of
            whose children ended so gives the container's outcome. Default: ``success``
            when every child succeeded.
        default: the outcome when no entry of the map matches (default ``failure``).
        cancel_on: child outcomes that cancel the other children at once.
        shared: blackboard keys the children share with the container's context
            (the pieces done and given up on, so no arm looks for them again).
    """

    def __init__(
        self,
        name: str,
        children: Mapping[str, State],
        *,
        outcomes: tuple[str, ...] = (SUCCESS, FAILURE),
        outcome_map: Mapping[str, Mapping[str, str]] | None = None,
        default: str = FAILURE,
        cancel_on: Iterable[str] = (FAILURE,),
        shared: tuple[BlackboardKey[Any], ...] = (DONE, SKIPPED, DEFERRED),
    ) -> None:
        super().__init__()
        self.name = check_name("concurrence", name)
        if len(children) < 1:
            raise ConfigurationError(f"concurrence {name!r} needs at least one child state")
        for child, state in children.items():
            check_name(f"concurrence {name!r} child", child)
            if not isinstance(state, State):
                raise ConfigurationError(
                    f"concurrence {name!r}: child {child!r} is a {type(state).__name__}, not a "
                    "State (pass an instance)"
                )
        self.children: dict[str, State] = dict(children)
        self.outcomes = check_outcomes(f"concurrence {name!r}", tuple(outcomes))
        if outcome_map is None:
            outcome_map = {SUCCESS: {c: SUCCESS for c in children}} if SUCCESS in outcomes else {}
        for outcome, need in outcome_map.items():
            if outcome not in self.outcomes:
                raise ConfigurationError(
                    f"concurrence {name!r}: outcome_map gives {outcome!r}, which is not one of "
                    f"its outcomes {self.outcomes}"
                )
            for child, child_outcome in need.items():
                if child not in self.children:
                    raise ConfigurationError(
                        f"concurrence {name!r}: outcome_map names {child!r}, which is not a "
                        f"child (children: {sorted(self.children)})"
                    )
                if child_outcome not in (*self.children[child].outcomes, CANCELLED):
                    raise ConfigurationError(
                        f"concurrence {name!r}: child {child!r} has no outcome "
                        f"{child_outcome!r} (its outcomes: {self.children[child].outcomes})"
                    )
        if default not in self.outcomes:
            raise ConfigurationError(
                f"concurrence {name!r}: default {default!r} is not one of {self.outcomes}"
            )
        self.outcome_map = {o: dict(need) for o, need in outcome_map.items()}
        self.default = default
        self.cancel_on = frozenset(cancel_on)
        self.shared = shared
        self.child_outcomes: dict[str, str] = {}
        """How each child ended in the last run."""
        self._lock = threading.Lock()

    def handle(self, ctx: Any) -> str:
        self.child_outcomes = {}
        errors: list[BaseException] = []
        finished = threading.Event()
        names = list(self.children)
        clock = ctx.robot.clock if isinstance(ctx, TaskContext) else None
        # The actors are made here, in order: that order is the children's at each
        # instant of simulated time.
        actors: list[AbstractContextManager[object]] = [
            clock.actor(f"{self.name}.{n}") if clock is not None else nullcontext() for n in names
        ]

        def run(child: str, actor: AbstractContextManager[object]) -> None:
            state = self.children[child]
            child_ctx = ctx.fork(child, self.shared) if isinstance(ctx, TaskContext) else ctx
            try:
                with actor:
                    outcome = run_state(self.name, child, state, child_ctx)
                    with self._lock:
                        self.child_outcomes[child] = outcome
                    log.info("%s: %s ended %s", self.name, child, outcome)
                    if outcome in self.cancel_on:
                        self._cancel_others(child)
            except BaseException as exc:
                with self._lock:
                    errors.append(exc)
                    self.child_outcomes[child] = FAILURE
                self._cancel_others(child)
            finally:
                with self._lock:
                    if len(self.child_outcomes) == len(names):
                        finished.set()

        for state in self.children.values():
            state.reset_cancel()
            if self.cancel_requested:
                state.request_cancel()
        threads = [
            threading.Thread(target=run, args=(n, a), name=f"{self.name}.{n}", daemon=True)
            for n, a in zip(names, actors, strict=True)
        ]
        for t in threads:
            t.start()
        if clock is not None:
            clock.wait_until(finished.is_set, None)  # simulated time runs meanwhile
        finished.wait()
        for t in threads:
            t.join()
        if errors:
            raise errors[0]
        if self.cancel_requested:
            return CANCELLED
        return self._outcome()

    def _outcome(self) -> str:
        for outcome, need in self.outcome_map.items():
            if all(self.child_outcomes.get(c) == o for c, o in need.items()):
                return outcome
        return self.default

    def _cancel_others(self, child: str) -> None:
        for name, state in self.children.items():
            if name != child and name not in self.child_outcomes:
                state.request_cancel()

    def on_cancel(self) -> None:
        for state in self.children.values():
            state.request_cancel()

    def active(self) -> dict[str, str | None]:
        """The state each child machine is in now (None: not a machine, or ended)."""
        return {n: getattr(s, "current", None) for n, s in self.children.items()}
