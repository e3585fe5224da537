"""The simulated clock, and how it keeps threads that run at the same time in step.

Simulated time advances only while someone waits on the clock: the waiting thread
steps the physics. One thread (a state machine) is all the old demos need. Two
machines at once (both arms working) are two threads, and the order in which their
commands reach the simulator must not depend on the operating system's scheduler, or
a seeded run would not repeat. So the threads that run together are *actors*
(:meth:`SimClock.actor`), and the clock treats them as a discrete-event simulation
treats its processes:

- time advances only when every actor is waiting on the clock;
- an actor whose wait is over (its predicate came true, or its timeout) resumes at
  that instant of simulated time, and the actors resume one at a time, in the order
  they were registered; the next resumes when the one before waits again or leaves.

So actors never run Python at the same time, and each sees the same simulated
instants in the same order on every run. (On a real robot, through ROS, time is the
wall clock's and the threads truly run at once; ``actor`` does nothing there.)

Threads that are not actors (a test's main thread, a late command from a GUI) wait
and step as before; they never hold simulated time back.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

from rapidbaxter.errors import ConfigurationError

if TYPE_CHECKING:
    from rapidbaxter.robot.sim_backend import SimRobot

STARTING, RUNNING, WAITING, READY = "starting", "running", "waiting", "ready"


class Actor:
    """A thread the simulated clock keeps in step with the others (see the module).

    Made by :meth:`SimClock.actor` in the thread that starts the actors, in a fixed
    order; the actor's own thread enters it (``with actor:``) before its work and
    leaves it after. Until its thread enters, an actor counts as running: time does
    not advance past a thread that has not started yet.
    """

    def __init__(self, turns: Turns, name: str, order: int) -> None:
        self.name = name
        self.order = order
        self._turns = turns
        self.thread: int | None = None
        self.state = STARTING
        self.predicate: Callable[[], bool] = lambda: False
        self.deadline: float | None = None
        self.result = False

    def __enter__(self) -> Actor:
        self._turns.bind(self)
        return self

    def __exit__(self, *exc: object) -> None:
        self._turns.leave(self)

    def __repr__(self) -> str:
        return f"Actor({self.name!r}, {self.state})"


class Turns:
    """The actors of one simulated robot and whose turn it is (see the module). Every
    method is called with the robot's lock held, except :meth:`bind` and :meth:`leave`,
    which take it."""

    def __init__(self, lock: threading.RLock, cond: threading.Condition) -> None:
        self._lock = lock
        self._cond = cond
        self._actors: list[Actor] = []
        self._running: Actor | None = None
        self._count = 0

    def register(self, name: str) -> Actor:
        with self._lock:
            actor = Actor(self, name, self._count)
            self._count += 1
            self._actors.append(actor)
            self._grant()
            return actor

    def bind(self, actor: Actor) -> None:
        with self._lock:
            if actor not in self._actors:
                raise ConfigurationError(f"actor {actor.name!r} has left; make a new one")
            if actor.thread is not None:
                raise ConfigurationError(f"actor {actor.name!r} is already in use by a thread")
            actor.thread = threading.get_ident()
            while self._running is not actor:  # its turn to start
                self._grant()
                if self._running is actor:
                    break
                self._cond.wait(0.05)
            actor.state = RUNNING

    def leave(self, actor: Actor) -> None:
        with self._lock:
            if actor in self._actors:
                self._actors.remove(actor)
            if self._running is actor:
                self._running = None
            self.wake(None)
            self._grant()
            self._cond.notify_all()

    def current(self) -> Actor | None:
        """The actor of the calling thread (None: not an actor)."""
        if not self._actors:
            return None
        me = threading.get_ident()
        return next((a for a in self._actors if a.thread == me), None)

    def may_step(self) -> bool:
        """Whether time may advance: every actor waits (or there are none)."""
        return self._running is None and all(a.state == WAITING for a in self._actors)

    def wait(self, actor: Actor, predicate: Callable[[], bool], deadline: float | None) -> None:
        """``actor`` starts waiting: its turn passes to the next actor ready to run."""
        actor.state, actor.predicate, actor.deadline = WAITING, predicate, deadline
        if self._running is actor:
            self._running = None
        self.wake(None)
        self._grant()
        self._cond.notify_all()

    def wake(self, now: float | None) -> None:
        """After a step (at ``now``), or when an actor stops running (None: no time
        passed): the waiting actors whose waits are over become ready, and the first
        of them in order gets the turn."""
        woke = False
        for a in self._actors:
            if a.state != WAITING:
                continue
            if a.predicate():
                a.state, a.result, woke = READY, True, True
            elif now is not None and a.deadline is not None and now >= a.deadline:
                a.state, a.result, woke = READY, False, True
        if woke:
            self._grant()
            self._cond.notify_all()

    def resumed(self, actor: Actor) -> bool:
        """Whether ``actor``'s wait is over and it is its turn (it then runs)."""
        return self._running is actor and actor.state == RUNNING

    def _grant(self) -> None:
        if self._running is not None:
            return
        for a in self._actors:  # in registration order
            if a.state == READY or (a.state == STARTING and a.thread is not None):
                a.state = RUNNING
                self._running = a
                self._cond.notify_all()
                return
            if a.state == STARTING:
                # Not started yet: nobody after it may run first (the order is fixed).
                return


class SimClock:
    """The simulator's clock (see the module)."""

    def __init__(self, robot: SimRobot) -> None:
        self._robot = robot

    def now(self) -> float:
        return self._robot.sim.time

    def sleep(self, seconds: float) -> None:
        self._robot._advance_until(lambda: False, seconds)

    def wait_until(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        return self._robot._advance_until(predicate, timeout)

    def actor(self, name: str) -> Actor:
        """A new actor, to be entered by the thread that will run ``name``. Make the
        actors of threads that start together in one thread, in a fixed order: that
        order is the order in which they run at each instant."""
        return self._robot._turns.register(name)
