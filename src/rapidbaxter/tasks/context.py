"""What robot states work with: the context and ``TaskState`` (the blackboard is in
:mod:`~rapidbaxter.tasks.blackboard`, the run's events in :mod:`~rapidbaxter.tasks.log`).

The context is passed to every state explicitly (no hidden globals): the robot, the
world model, the move groups, the face logger, a random generator and a small typed
blackboard for what one state hands to the next (the piece chosen by a search, then
grasped by the next state).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator, Mapping
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from rapidbaxter.errors import ActionCancelled
from rapidbaxter.hri import FaceLogger
from rapidbaxter.motion import MoveGroup
from rapidbaxter.robot import ActionHandle, ActionResult, Robot
from rapidbaxter.tasks.blackboard import Blackboard, BlackboardKey
from rapidbaxter.tasks.log import Event, TaskLog
from rapidbaxter.tasks.state import State


@dataclass
class TaskContext:
    """Everything a robot state may use.

    Attributes:
        robot: the robot interface (simulated or real).
        face: the face logger (the singleton; attached to ``robot`` on creation).
        world: the world model (``perception.KnownEnvironment``), when perception runs.
        moves: move groups by arm side (``motion.MoveGroup``), when motion is used.
        perception: the perception service (to exclude a held piece's marker).
        blackboard: data shared between states.
        rng: the random generator states draw from (seeded for repeatable runs).
        log: what the states did (grasp attempts, places, skipped pieces), with robot time.
    """

    robot: Robot
    face: FaceLogger = field(default_factory=FaceLogger.get)
    world: Any = None
    moves: Mapping[str, Any] = field(default_factory=dict)
    perception: Any = None
    blackboard: Blackboard = field(default_factory=Blackboard)
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    attach_face: bool = True
    log: TaskLog = field(default_factory=TaskLog)

    def __post_init__(self) -> None:
        if self.attach_face:
            self.face.attach(self.robot)

    actor: str = ""
    """Which of the machines running at once this context is (``left``…; empty when
    only one runs): every event it records names it."""

    def record(self, kind: str, **data: Any) -> Event:
        """Log an event at the robot's time (naming the actor, when there are several)."""
        if self.actor:
            data.setdefault("actor", self.actor)
        return self.log.record(self.robot.clock.now(), kind, **data)

    def fork(self, actor: str, shared: tuple[BlackboardKey[Any], ...] = ()) -> TaskContext:
        """The context of one of several machines run at once: the same robot, world,
        arms, face and log; its own blackboard (but for ``shared`` keys) and its own
        random generator, drawn from this one's (so the runs repeat)."""
        seed = int(self.rng.integers(2**63))
        return replace(
            self,
            blackboard=self.blackboard.fork(shared),
            rng=np.random.default_rng(seed),
            attach_face=False,
            actor=actor,
        )


class TaskState(State):
    """The base for robot states.

    ``handle(ctx)`` receives a :class:`TaskContext`. Long actions started through
    :meth:`wait` (or registered with :meth:`track`) are cancelled when the machine
    is cancelled, so that cancelling a machine stops the arm it is moving.
    """

    def __init__(self) -> None:
        super().__init__()
        self._handles: list[ActionHandle] = []
        self._handles_lock = threading.Lock()

    def handle(self, ctx: TaskContext) -> str:
        raise NotImplementedError(f"{type(self).__name__} must implement handle(ctx)")

    def track(self, handle: ActionHandle) -> ActionHandle:
        """Register a running action so that cancelling the machine cancels it."""
        with self._handles_lock:
            self._handles = [h for h in self._handles if not h.done]
            self._handles.append(handle)
        if self.cancel_requested:
            handle.cancel()
        return handle

    def wait(self, handle: ActionHandle, timeout: float | None = None) -> ActionResult:
        """Wait for ``handle`` (robot-time ``timeout``); raises ``ActionCancelled`` if
        the machine was cancelled meanwhile (the machine then ends ``cancelled``)."""
        self.track(handle)
        result = handle.wait(timeout)
        if self.cancel_requested:
            raise ActionCancelled(f"{type(self).__name__} was cancelled")
        return result

    @contextmanager
    def moving(self, *groups: MoveGroup) -> Iterator[None]:
        """The plans and motions of ``groups`` in this block stop when the machine is
        cancelled: a blocking ``pick()``, ``place()`` or ``move_to_named()`` raises
        ``ActionCancelled`` with the arm stopped where it was (the machine then ends
        ``cancelled``)."""
        with ExitStack() as stack:
            for g in groups:
                self.track(stack.enter_context(g.scope()))  # type: ignore[arg-type]
            yield

    def sleep(self, ctx: TaskContext, seconds: float) -> None:
        """Let ``seconds`` of robot time pass; cancellable."""
        ctx.robot.clock.wait_until(lambda: self.cancel_requested, seconds)
        if self.cancel_requested:
            raise ActionCancelled(f"{type(self).__name__} was cancelled")

    def on_cancel(self) -> None:
        with self._handles_lock:
            handles = list(self._handles)
        for h in handles:
            h.cancel()

    def exit(self, ctx: TaskContext) -> None:
        with self._handles_lock:
            self._handles = []
