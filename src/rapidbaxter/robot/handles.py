"""The action handle both backends return: a long action whose end is found by
polling (the simulator's controllers, or the robot's reports)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable

from rapidbaxter.errors import ActionTimeout
from rapidbaxter.robot.protocol import Clock
from rapidbaxter.robot.types import ActionResult, ActionStatus


class PolledActionHandle:
    """A long action under way.

    Args:
        clock: the robot's clock (waits go through it: in simulation they step it).
        poll: the result once the action has ended, else None.
        on_cancel: stops the action.
        guard: held while cancelling (the simulator's lock).
    """

    def __init__(
        self,
        clock: Clock,
        poll: Callable[[], ActionResult | None],
        on_cancel: Callable[[], None],
        guard: Callable[[], contextlib.AbstractContextManager[object]] = contextlib.nullcontext,
    ) -> None:
        self._clock = clock
        self._poll = poll
        self._on_cancel = on_cancel
        self._guard = guard
        self._result: ActionResult | None = None

    @property
    def done(self) -> bool:
        return self.result is not None

    @property
    def result(self) -> ActionResult | None:
        if self._result is None:
            self._result = self._poll()
        return self._result

    def wait(self, timeout: float | None = None) -> ActionResult:
        self._clock.wait_until(lambda: self.done, timeout)
        result = self.result
        if result is None:
            raise ActionTimeout(f"the action did not finish within {timeout} s of robot time")
        return result

    def cancel(self) -> None:
        if self.result is None:
            with self._guard():
                self._on_cancel()
                self._result = ActionResult(ActionStatus.CANCELLED, "cancelled", self._clock.now())
