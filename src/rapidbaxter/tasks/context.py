"""What robot states work with: the context, its blackboard, and ``TaskState``.

The context is passed to every state explicitly (no hidden globals): the robot, the
world model, the move groups, the face logger, a random generator and a small typed
blackboard for what one state hands to the next (the piece chosen by a search, then
grasped by the next state).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator, Mapping
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Generic, TypeVar

import numpy as np

from rapidbaxter.errors import ActionCancelled, ConfigurationError, UnknownName
from rapidbaxter.hri import FaceLogger
from rapidbaxter.listeners import Listeners
from rapidbaxter.motion import MoveGroup
from rapidbaxter.robot import ActionHandle, ActionResult, Robot
from rapidbaxter.tasks.state import State, check_name

T = TypeVar("T")
_MISSING: Any = object()


@dataclass(frozen=True)
class BlackboardKey(Generic[T]):
    """A typed slot on the blackboard: ``TARGET = BlackboardKey("target", Piece)``.

    Attributes:
        name: the slot's name.
        type: the type its values must have.
    """

    name: str
    type: type[T]

    def __post_init__(self) -> None:
        check_name("blackboard key", self.name)


class Blackboard:
    """Data shared between states, under typed keys; safe from any thread.

    A concurrent container gives each of its machines a :meth:`fork`: its own slots
    (the piece it works on), with the ``shared`` keys (the pieces done) read and
    written through to this one."""

    def __init__(self) -> None:
        self._values: dict[str, tuple[BlackboardKey[Any], Any]] = {}
        self._lock = threading.Lock()
        self._updates = threading.Lock()  # for read-modify-write; not held by get/set
        self._parent: Blackboard | None = None
        self._shared: frozenset[str] = frozenset()

    def fork(self, shared: tuple[BlackboardKey[Any], ...] = ()) -> Blackboard:
        """A blackboard of its own, but for the ``shared`` keys, which stay this one's."""
        child = Blackboard()
        child._parent, child._shared = self, frozenset(k.name for k in shared)
        return child

    def _owner(self, key: BlackboardKey[Any]) -> Blackboard:
        if self._parent is not None and key.name in self._shared:
            return self._parent._owner(key)
        return self

    def update(self, key: BlackboardKey[T], change: Callable[[T | None], T]) -> T:
        """Set ``key`` to ``change(old)`` (``old`` None when unset), atomically: two
        machines adding to a shared tuple at once both get in."""
        board = self._owner(key)
        with board._updates:
            value = change(board.get(key) if key in board else None)
            board.set(key, value)
            return value

    def set(self, key: BlackboardKey[T], value: T) -> None:
        owner = self._owner(key)
        if owner is not self:
            owner.set(key, value)
            return
        if not isinstance(value, key.type):
            raise ConfigurationError(
                f"blackboard key {key.name!r} holds {key.type.__name__}, not {type(value).__name__}"
            )
        with self._lock:
            old = self._values.get(key.name)
            if old is not None and old[0] != key:
                raise ConfigurationError(
                    f"blackboard key {key.name!r} is already used with type "
                    f"{old[0].type.__name__}; give the new key another name"
                )
            self._values[key.name] = (key, value)

    def get(self, key: BlackboardKey[T], default: T = _MISSING) -> T:
        """The value under ``key``; without a default, a missing key is an error that
        lists the keys that are set."""
        owner = self._owner(key)
        if owner is not self:
            return owner.get(key, default)
        with self._lock:
            entry = self._values.get(key.name)
            if entry is None or entry[0] != key:
                if default is not _MISSING:
                    return default
                raise UnknownName("blackboard key", key.name, sorted(self._values))
            value: T = entry[1]
            return value

    def pop(self, key: BlackboardKey[T], default: T = _MISSING) -> T:
        owner = self._owner(key)
        if owner is not self:
            return owner.pop(key, default)
        value = self.get(key, default)
        with self._lock:
            self._values.pop(key.name, None)
        return value

    def __contains__(self, key: BlackboardKey[Any]) -> bool:
        owner = self._owner(key)
        if owner is not self:
            return key in owner
        with self._lock:
            entry = self._values.get(key.name)
            return entry is not None and entry[0] == key

    def clear(self) -> None:
        with self._lock:
            self._values.clear()


@dataclass(frozen=True)
class Event:
    """One thing that happened in a run: robot time, a kind (``grasp``, ``place``,
    ``skip``…) and what the state that recorded it said about it."""

    time: float
    kind: str
    data: Mapping[str, Any]


@dataclass(frozen=True)
class GraspTally:
    """The grasp figures of a run (thesis table 3).

    Attributes:
        grasps: grasp attempts (each closing of a gripper on a piece, and each attempt
            that found no way to the piece).
        missed: attempts that closed on nothing.
        failed: attempts without a reachable grasp or a plan.
        max_retries: most failed attempts on one piece before it was grasped.
        stage_retries: motion stages retried inside the attempts (planning again,
            or with the pose changed slightly).
        placed: pieces put down where the place strategy said.
        skipped: pieces given up on.
    """

    grasps: int
    missed: int
    failed: int
    max_retries: int
    stage_retries: int
    placed: int
    skipped: int

    @property
    def reliability(self) -> float:
        """Successful grasps / attempts (1.0 with no attempts)."""
        return 1.0 - (self.missed + self.failed) / self.grasps if self.grasps else 1.0


class TaskLog:
    """The events of a run, in order; listeners hear each one as it is recorded
    (a progress bar, an ``events.jsonl`` writer). Safe from any thread."""

    def __init__(self) -> None:
        self._events: list[Event] = []
        self._listeners: Listeners[Event] = Listeners()
        self._lock = threading.Lock()

    def record(self, time: float, kind: str, **data: Any) -> Event:
        event = Event(time, kind, data)
        with self._lock:
            self._events.append(event)
        self._listeners.notify(event)
        return event

    def subscribe(self, callback: Callable[[Event], None]) -> Callable[[], None]:
        """Call ``callback`` with every new event; returns the unsubscribe function."""
        return self._listeners.subscribe(callback)

    def events(self, kind: str | None = None) -> list[Event]:
        with self._lock:
            return [e for e in self._events if kind is None or e.kind == kind]

    def tally(self) -> GraspTally:
        grasps = self.events("grasp")
        results = [str(e.data.get("result")) for e in grasps]
        per_piece: dict[Any, int] = {}
        max_retries = 0
        for e in grasps:
            piece = e.data.get("marker")
            if e.data.get("result") == "success":
                max_retries = max(max_retries, per_piece.pop(piece, 0))
            else:
                per_piece[piece] = per_piece.get(piece, 0) + 1
        return GraspTally(
            grasps=len(grasps),
            missed=results.count("missed"),
            failed=results.count("failure"),
            max_retries=max_retries,
            stage_retries=sum(int(e.data.get("stage_retries", 0)) for e in grasps),
            placed=len([e for e in self.events("place") if e.data.get("result") == "success"]),
            skipped=len(self.events("skip")),
        )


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
