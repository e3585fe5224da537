"""State: one unit of work in a state machine (thesis §2.5, §4.4).

A state is entered, handled and exited. ``handle`` does the work and returns the
name of an outcome; the machine follows the transition for that outcome. Every state
has ``success`` and ``failure`` unless it declares its own outcomes, and every state
can end ``cancelled`` when its machine is cancelled.
"""

from __future__ import annotations

import re
import threading
from typing import Any

from rapidbaxter.errors import ConfigurationError

SUCCESS = "success"
FAILURE = "failure"
CANCELLED = "cancelled"
"""The outcome of a state or machine stopped by ``cancel()``; it needs no transition."""

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def check_name(kind: str, name: object) -> str:
    """``name`` if it is a valid state or outcome name, else a clear error."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigurationError(
            f"{kind} name {name!r} is not valid: use letters, digits and underscores, "
            "starting with a letter (e.g. 'pick_red')"
        )
    return name


class State:
    """The base of every state.

    Subclasses override :meth:`handle` (and optionally :meth:`enter`, :meth:`exit` and
    :meth:`on_cancel`) and may declare ``outcomes``::

        class Wait(State):
            outcomes = ("done", "timeout")

            def handle(self, ctx):
                ...
                return "done"

    ``ctx`` is what the machine was run with (for robot states, a ``TaskContext``).
    """

    outcomes: tuple[str, ...] = (SUCCESS, FAILURE)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        outcomes = cls.__dict__.get("outcomes")
        if outcomes is not None:
            check_outcomes(cls.__name__, outcomes)

    def __init__(self) -> None:
        self._cancel_event = threading.Event()

    # The lifecycle ---------------------------------------------------------------

    def enter(self, ctx: Any) -> None:
        """Called when the machine enters the state, before :meth:`handle`."""

    def handle(self, ctx: Any) -> str:
        """Do the work; return one of :attr:`outcomes`."""
        raise NotImplementedError(f"{type(self).__name__} must implement handle(ctx)")

    def exit(self, ctx: Any) -> None:
        """Called when the state is left, whatever happened: after :meth:`handle`
        returned, raised or was cancelled."""

    # Cancellation ----------------------------------------------------------------

    @property
    def cancel_requested(self) -> bool:
        """True once the machine running this state has been cancelled."""
        return self._event.is_set()

    def request_cancel(self) -> None:
        """Ask the running state to stop (from any thread): sets
        :attr:`cancel_requested` and calls :meth:`on_cancel`."""
        self._event.set()
        self.on_cancel()

    def on_cancel(self) -> None:
        """Stop what the state is doing (for example, cancel its motion). Called from
        the cancelling thread; :meth:`handle` should then return soon."""

    def reset_cancel(self) -> None:
        """Clear a previous cancellation (the machine does this before entering)."""
        self._event.clear()

    @property
    def _event(self) -> threading.Event:
        # A subclass that forgot super().__init__() still gets its event.
        try:
            return self._cancel_event
        except AttributeError:
            self._cancel_event = threading.Event()
            return self._cancel_event


def check_outcomes(owner: str, outcomes: object) -> tuple[str, ...]:
    if isinstance(outcomes, str) or not isinstance(outcomes, tuple | list) or not outcomes:
        raise ConfigurationError(
            f"{owner}.outcomes must be a non-empty tuple of names, e.g. ('found', 'not_found')"
        )
    for o in outcomes:
        check_name(f"{owner} outcome", o)
    if CANCELLED in outcomes:
        raise ConfigurationError(
            f"{owner}.outcomes: {CANCELLED!r} is implicit (every state can be cancelled); "
            "do not declare it"
        )
    if len(set(outcomes)) != len(outcomes):
        raise ConfigurationError(f"{owner}.outcomes {tuple(outcomes)} lists a name twice")
    return tuple(outcomes)
