"""The simulated backend of the robot interface.

Time is the simulator's: whoever waits (``clock.sleep``, ``handle.wait``,
``clock.wait_until``) steps the physics until the wait is over, under one lock, and
camera frames are rendered and delivered to subscribers on that same thread at
their rate. So a run is deterministic: the same scenario and seed give the same
joint states, contacts and frames. With ``realtime=True`` the same run is paced to
the wall clock.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.geometry import Pose
from rapidbaxter.model import (
    SIDES,
    BaxterDescription,
    KinematicCalibration,
    Kinematics,
    as_calibration,
)
from rapidbaxter.robot.sim_camera import SimCamera
from rapidbaxter.robot.sim_clock import SimClock, Turns
from rapidbaxter.robot.sim_parts import SimArm, SimHead
from rapidbaxter.robot.types import (
    FixedObject,
)
from rapidbaxter.scenario import Scenario, load_scenario
from rapidbaxter.scenario.fixed import resurveyed
from rapidbaxter.scenario.realism import RealismProfile
from rapidbaxter.sim.physics import Simulation

log = logging.getLogger(__name__)


class _Timer:
    """A callback every ``period`` robot seconds, from the stepping thread."""

    def __init__(self, robot: SimRobot, period: float, callback: Callable[[float], None]) -> None:
        self._robot, self._period, self._callback = robot, period, callback
        self._next = robot.sim.time

    def _tick(self, now: float) -> None:
        if now + 1e-9 >= self._next:
            self._next += self._period
            if self._next <= now:  # fell behind: no burst of calls
                self._next = now + self._period
            self._callback(now)

    def cancel(self) -> None:
        with self._robot._locked():
            if self in self._robot._timers:
                self._robot._timers.remove(self)


class SimRobot:
    """Baxter in the MuJoCo workcell, behind the robot interface.

    Args:
        scenario: a :class:`Scenario`, a YAML path or a shipped scenario's name.
        seed: seeds the random pieces (if the scenario has any) and the realism draws.
        realism: a profile (or its name) overriding the scenario's.
        realtime: pace the simulation to the wall clock.
        camera_rate: hand and head camera frame rate, Hz (Baxter streams at 10 Hz here).
        camera_size: camera image (width, height), pixels.
        calibration: the robot's kinematic calibration (or its file), folded into the
            description it reports (:attr:`description`) and the camera poses of its
            frames; the simulator itself always runs the true robot.
    """

    def __init__(
        self,
        scenario: Scenario | str | Path = "rainbow",
        *,
        seed: int = 0,
        realism: str | RealismProfile | None = None,
        realtime: bool = False,
        camera_rate: float = 10.0,
        camera_size: tuple[int, int] = (640, 400),
        calibration: KinematicCalibration | Path | str | None = None,
    ) -> None:
        if camera_rate <= 0:
            raise ConfigurationError(f"camera_rate must be > 0 Hz, got {camera_rate}")
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario, seed=seed)
        self.sim = Simulation(scenario, seed=seed, realism=realism)
        self._lock = threading.RLock()
        # Commands from other threads must not wait for a long wait to end: the stepping
        # loop lets them in between steps (see _locked and _advance_until).
        self._turn = threading.Condition(self._lock)
        self._pending = 0
        self._pending_lock = threading.Lock()
        self._turns = Turns(self._lock, self._turn)
        self._desc = self.sim.desc.calibrated(as_calibration(calibration))
        self._kinematics = Kinematics(self._desc)
        self._timers: list[_Timer] = []
        self._speed: float | None = 1.0 if realtime else None
        self._paused = False
        self._wall_anchor: tuple[float, float] | None = None
        self._clock = SimClock(self)
        self.cameras = {
            name: SimCamera(self, name, camera_rate, camera_size)
            for name in self.sim.layout.cameras
        }
        self._arms = {s: SimArm(self, s, self.cameras[f"{s}_hand_camera"]) for s in SIDES}
        self._head = SimHead(self, self.cameras["head_camera"])
        self.false_reports = 0
        """How many false failure reports the realism profile injected (for tests and
        benchmarks: the layers above see only the reports)."""

    # The interface
    @property
    def left(self) -> SimArm:
        return self._arms["left"]

    @property
    def right(self) -> SimArm:
        return self._arms["right"]

    def arm(self, side: str) -> SimArm:
        if side not in self._arms:
            raise UnknownName("arm", side, SIDES)
        return self._arms[side]

    @property
    def head(self) -> SimHead:
        return self._head

    @property
    def clock(self) -> SimClock:
        return self._clock

    @property
    def description(self) -> BaxterDescription:
        return self._desc

    @property
    def workcell(self) -> tuple[FixedObject, ...]:
        """The table and boxes as the scenario says they are (a measurement: the realism
        profile's workcell error is in the true ones), at the table's height as the
        robot's calibration surveyed it, when it did."""
        told = tuple(FixedObject(n, size, pose) for n, size, pose in self.sim.told_boxes())
        calibration = self._desc.calibration
        return resurveyed(told, calibration.table_top if calibration is not None else None)

    def close(self) -> None:
        self.sim.close()

    def every(self, period: float, callback: Callable[[float], None]) -> _Timer:
        """Call ``callback(now)`` every ``period`` robot seconds from the stepping thread
        (for recording: a video's frames at the run's own pace); ``cancel()`` it."""
        if not (np.isfinite(period) and period > 0):
            raise ConfigurationError(f"period must be a finite number > 0 s, got {period}")
        with self._locked():
            timer = _Timer(self, period, callback)
            self._timers.append(timer)
        return timer

    # Pacing (the simulator's alone: a real robot's time does not stop)
    @property
    def speed(self) -> float | None:
        """Robot seconds per wall second the simulation is paced to (None: as fast as
        it computes)."""
        return self._speed

    def set_speed(self, speed: float | None) -> None:
        """Pace the simulation to ``speed`` robot seconds per wall second (1.0: real
        time; None: as fast as it computes). The run's results do not change."""
        if speed is not None and not (np.isfinite(speed) and speed > 0):
            raise ConfigurationError(f"speed must be a finite number > 0 (or None), got {speed}")
        with self._locked():
            self._speed = speed
            self._wall_anchor = None

    @property
    def paused(self) -> bool:
        return self._paused

    def pause(self) -> None:
        """Stop the robot's clock: nothing moves, every wait waits, until :meth:`resume`
        (commands and queries still answer)."""
        with self._locked():
            self._paused = True

    def resume(self) -> None:
        with self._locked():
            self._paused = False
            self._wall_anchor = None

    # Internals
    def _camera_pose(self, camera: str) -> Pose:
        """Where the robot believes ``camera`` is: the forward kinematics of its
        reported joint angles (as TF gives it on the real robot), not the simulator's
        true pose: the encoder bias reaches perception, as it does through ROS."""
        sim = self.sim
        desc = self._desc
        joints = {desc.head_pan: sim.head_pan()}
        for side in SIDES:
            joints.update(zip(desc.arms[side].joints, sim.arm_positions(side), strict=True))
        link = self._kinematics.frame_pose(desc.camera_link(camera), joints)
        return link @ desc.optical_frame(camera)

    def _false_failure(self, probability: float) -> bool:
        fake = bool(probability > 0 and self.sim.rng.random() < probability)
        self.false_reports += fake
        return fake

    @contextmanager
    def _locked(self) -> Iterator[None]:
        """Hold the simulation for a command. A thread that is stepping through a long
        wait sees the pending command and lets it in at the next step."""
        with self._pending_lock:
            self._pending += 1
        with self._lock:
            with self._pending_lock:
                self._pending -= 1
            try:
                yield
            finally:
                self._turn.notify_all()

    def _advance_until(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        """Step until ``predicate()`` or ``timeout`` s of sim time pass (None: no limit).
        An actor's wait lets the other actors run at each instant (see ``sim_clock``)."""
        if timeout is not None and (not np.isfinite(timeout) or timeout < 0):
            raise ConfigurationError(f"timeout must be a finite number ≥ 0 s, got {timeout}")
        with self._lock:
            sim, turns = self.sim, self._turns
            deadline = None if timeout is None else sim.time + timeout - 1e-9
            me = turns.current()
            if predicate():
                return True
            if deadline is not None and sim.time >= deadline:
                return False
            if me is not None:
                turns.wait(me, predicate, deadline)
            while True:
                if me is not None:
                    if turns.resumed(me):
                        return me.result
                elif predicate():
                    return True
                elif deadline is not None and sim.time >= deadline:
                    return False
                if self._pending or self._paused or not turns.may_step():
                    # Another thread's command goes in, or an actor runs: let it.
                    self._turn.wait(0.001 if self._pending else 0.05)
                    continue
                sim.step()
                now = sim.time
                self._head._tick()
                for cam in self.cameras.values():
                    cam._tick(now)
                for timer in list(self._timers):
                    timer._tick(now)
                turns.wake(now)
                if self._speed is not None:
                    self._pace(now, self._speed)

    def _pace(self, now: float, speed: float) -> None:
        wall = time.perf_counter()
        if (
            self._wall_anchor is None
            or wall - self._wall_anchor[1] - (now - self._wall_anchor[0]) / speed > 0.2
        ):
            self._wall_anchor = (now, wall)  # (re)anchor after a stall: do not race to catch up
            return
        ahead = (now - self._wall_anchor[0]) / speed - (wall - self._wall_anchor[1])
        if ahead > 0.002:
            time.sleep(ahead)
