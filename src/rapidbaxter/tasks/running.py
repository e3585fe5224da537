"""Running one state: enter, handle, exit, and what its outcome is — the one rule for
a machine's states, a concurrence's children and a reservation's work."""

from __future__ import annotations

import logging
from typing import Any

from rapidbaxter.errors import ActionCancelled, RapidBaxterError, RobotFailure
from rapidbaxter.tasks.context import TaskContext
from rapidbaxter.tasks.state import CANCELLED, FAILURE, State

log = logging.getLogger(__name__)


class InvalidOutcome(RapidBaxterError):
    """A state returned an outcome it does not declare."""


def run_state(owner: str, name: str, state: State, ctx: Any) -> str:
    """Run ``state`` (called ``name`` in ``owner``) once and return its outcome. An
    expected robot failure (no plan, missed grasp) is its ``failure`` outcome, shown on
    the face (thesis §2.5); a fatal one, or one it has no ``failure`` for, is raised. A
    cancelled action ends it ``cancelled``."""
    try:
        state.enter(ctx)
        try:
            outcome = state.handle(ctx)
        except ActionCancelled:
            return CANCELLED
        except RobotFailure as exc:
            if FAILURE not in state.outcomes:
                raise
            log.warning("%s: state %r failed: %s", owner, name, exc)
            if isinstance(ctx, TaskContext):
                ctx.face.failure(exc)
            if exc.fatal:
                raise  # no state can mend it: every machine up to start() leaves
            return FAILURE
    finally:
        state.exit(ctx)
    if outcome == CANCELLED and state.cancel_requested:
        return CANCELLED
    if outcome not in state.outcomes:
        raise InvalidOutcome(
            f"state {name!r} ({type(state).__name__}) returned {outcome!r}, which is not "
            f"one of its outcomes {state.outcomes}: return one of them, or declare it in "
            f"{type(state).__name__}.outcomes"
        )
    return outcome
