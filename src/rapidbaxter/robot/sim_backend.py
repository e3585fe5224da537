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
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES, Kinematics
from rapidbaxter.robot.handles import PolledActionHandle
from rapidbaxter.robot.sim_clock import SimClock, Turns
from rapidbaxter.robot.trajectory import check_head_pan, check_trajectory
from rapidbaxter.robot.types import (
    ActionResult,
    ActionStatus,
    CameraFrame,
    FixedObject,
    JointTrajectory,
)
from rapidbaxter.scenario import Scenario, load_scenario
from rapidbaxter.scenario.realism import RealismProfile
from rapidbaxter.sim.controllers import JointReference, MotionStatus
from rapidbaxter.sim.physics import FrameFate, Simulation

log = logging.getLogger(__name__)

_MOTION_STATUS = {
    MotionStatus.SUCCEEDED: (ActionStatus.SUCCEEDED, "reached the goal"),
    MotionStatus.PATH_TOLERANCE_VIOLATED: (
        ActionStatus.ABORTED,
        "stopped: the arm fell too far behind the trajectory (blocked or overloaded)",
    ),
    MotionStatus.GOAL_TOLERANCE_VIOLATED: (
        ActionStatus.ABORTED,
        "stopped: the arm did not settle at the goal in time",
    ),
    MotionStatus.PREEMPTED: (ActionStatus.CANCELLED, "cancelled"),
}
FALSE_FAILURE_MESSAGE = "the controller reported a failure (check the robot's actual state)"


class _Subscription:
    def __init__(self, camera: SimCamera, callback: Callable[[CameraFrame], None]) -> None:
        self._camera = camera
        self._callback = callback

    def cancel(self) -> None:
        with self._camera._robot._locked():
            if self._callback in self._camera._subscribers:
                self._camera._subscribers.remove(self._callback)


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


class SimCamera:
    """A camera streaming at its rate, as the realism profile says a real one does:
    each frame arrives ``frame_latency`` s after it was captured (its stamp is the
    capture time, its pose the camera's at that time as the robot's reported joints
    put it), and some frames never arrive or repeat the previous image."""

    def __init__(self, robot: SimRobot, name: str, rate: float, size: tuple[int, int]) -> None:
        self._robot = robot
        self._name = name
        self._period = 1.0 / rate
        self._size = size
        self._subscribers: list[Callable[[CameraFrame], None]] = []
        self._latest: CameraFrame | None = None
        self._next = 0.0
        self._sequence = 0
        self._in_flight: deque[tuple[float, CameraFrame]] = deque()  # (arrival, frame)
        self._last_image: np.ndarray | None = None
        self.streaming = False  # streams while subscribed or when switched on
        self._intrinsics = robot.sim.render_intrinsics(name, *size)

    @property
    def name(self) -> str:
        return self._name

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def latest(self) -> CameraFrame | None:
        return self._latest

    def subscribe(self, callback: Callable[[CameraFrame], None]) -> _Subscription:
        with self._robot._locked():
            if not self.active:
                self._next = self._robot.clock.now()
            self._subscribers.append(callback)
        return _Subscription(self, callback)

    @property
    def active(self) -> bool:
        return self.streaming or bool(self._subscribers)

    def capture(self) -> CameraFrame:
        """Render a frame now, outside the stream (no latency, never dropped): for
        videos and benchmarks."""
        with self._robot._locked():
            frame = self._frame(self._robot.sim.render(self._name, *self._size).image)
            self._latest = frame
            return frame

    def _frame(self, image: np.ndarray) -> CameraFrame:
        self._sequence += 1
        r = self._robot
        return CameraFrame(
            self._name, image, r.sim.time, r._camera_pose(self._name), self._intrinsics,
            self._sequence,
        )  # fmt: skip

    def _tick(self, now: float) -> None:
        if self.active and now + 1e-9 >= self._next:
            self._next = self._next + self._period
            if self._next <= now:  # fell behind (e.g. just switched on): no burst of frames
                self._next = now + self._period
            self._shoot(now)
        while self._in_flight and self._in_flight[0][0] <= now + 1e-9:
            _, frame = self._in_flight.popleft()
            self._latest = frame
            for cb in list(self._subscribers):
                cb(frame)

    def _shoot(self, now: float) -> None:
        sim = self._robot.sim
        fate = sim.frame_fate()
        if fate is FrameFate.DROPPED:
            return
        if fate is FrameFate.FROZEN and self._last_image is not None:
            image = self._last_image  # the driver sent its stale buffer again
        else:
            image = sim.render(self._name, *self._size).image
            self._last_image = image
        self._in_flight.append((now + sim.realism.frame_latency, self._frame(image)))


class SimGripper:
    def __init__(self, robot: SimRobot, side: str) -> None:
        self._robot = robot
        self._side = side
        self._upper = robot.sim.desc.arms[side].gripper.opening_range[1]

    def _command(self, closed: bool) -> PolledActionHandle:
        r = self._robot
        with r._locked():
            r.sim.command_gripper(self._side, closed)
            fake = r._false_failure(r.sim.realism.false_gripper_failure)
        verb = "closed" if closed else "opened"

        def poll() -> ActionResult | None:
            if r.sim.gripper_closing[self._side] != closed:
                return ActionResult(
                    ActionStatus.CANCELLED, "overridden by a newer gripper command", r.clock.now()
                )
            if not r.sim.gripper_settled(self._side):
                return None
            if fake:
                return ActionResult(ActionStatus.FAILED, FALSE_FAILURE_MESSAGE, r.clock.now())
            return ActionResult(ActionStatus.SUCCEEDED, f"gripper {verb}", r.clock.now())

        def cancel() -> None:
            # Stop where the fingers are.
            g = r.sim.grippers[self._side]
            g.goal = g.value

        return PolledActionHandle(r.clock, poll, cancel, r._locked)

    def open(self) -> PolledActionHandle:
        return self._command(False)

    def close(self) -> PolledActionHandle:
        return self._command(True)

    @property
    def position(self) -> float:
        return 100.0 * self._robot.sim.gripper_opening(self._side) / self._upper

    @property
    def force(self) -> float:
        return max(0.0, self._robot.sim.gripper_force(self._side))

    @property
    def is_gripping(self) -> bool:
        return self._robot.sim.gripper_gripping(self._side)


class SimArm:
    def __init__(self, robot: SimRobot, side: str, camera: SimCamera) -> None:
        self._robot = robot
        self._side = side
        group = robot.sim.desc.arm(side)
        self._group = group
        self._lower, self._upper = robot.sim.desc.limits(group.joints)
        self._vmax = robot.sim.desc.velocity_limits(group.joints)
        self._gripper = SimGripper(robot, side)
        self._camera = camera

    @property
    def side(self) -> str:
        return self._side

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._group.joints

    @property
    def joint_positions(self) -> FloatArray:
        return self._robot.sim.arm_positions(self._side)

    @property
    def joint_velocities(self) -> FloatArray:
        return self._robot.sim.arm_velocities(self._side)

    @property
    def endpoint_pose(self) -> Pose:
        """From the reported joint angles, as the real robot computes it."""
        with self._robot._locked():
            q = dict(zip(self._group.joints, self.joint_positions, strict=True))
            return self._robot._kinematics.frame_pose(self._group.ee_link, q)

    def follow(self, trajectory: JointTrajectory) -> PolledActionHandle:
        r = self._robot
        with r._locked():
            checked = check_trajectory(
                trajectory,
                self._group.joints,
                self._lower,
                self._upper,
                self._vmax,
                self.joint_positions,
            )
            ref = JointReference(
                checked.times, checked.positions, checked.velocities, checked.accelerations
            )
            gen = r.sim.follow(self._side, ref, r.clock.now())
            fake = r._false_failure(r.sim.realism.false_trajectory_failure)
        ctrl = r.sim.arms[self._side]

        def poll() -> ActionResult | None:
            if ctrl.generation != gen:
                return ActionResult(
                    ActionStatus.CANCELLED, "preempted by a newer trajectory", r.clock.now()
                )
            if ctrl.status is MotionStatus.ACTIVE:
                return None
            status, message = _MOTION_STATUS[ctrl.status]
            if status is ActionStatus.SUCCEEDED and fake:
                status, message = ActionStatus.FAILED, FALSE_FAILURE_MESSAGE
            return ActionResult(status, message, float(ctrl.ended_at or 0.0), ctrl.max_error)

        return PolledActionHandle(r.clock, poll, lambda: r.sim.stop_arm(self._side), r._locked)

    def stop(self) -> None:
        with self._robot._locked():
            self._robot.sim.stop_arm(self._side)

    @property
    def gripper(self) -> SimGripper:
        return self._gripper

    @property
    def camera(self) -> SimCamera:
        return self._camera


class SimHead:
    def __init__(self, robot: SimRobot, camera: SimCamera) -> None:
        self._robot = robot
        self._camera = camera
        self._queue: tuple[object | None, list[float]] = (None, [])

    @property
    def pan(self) -> float:
        return self._robot.sim.head_pan()

    def set_pan(self, angle: float, speed: float = 1.0) -> PolledActionHandle:
        return self.pan_through([angle], speed)

    def pan_through(self, angles: Sequence[float], speed: float = 1.0) -> PolledActionHandle:
        goals = check_head_pan(angles, speed)
        r = self._robot
        with r._locked():
            token = object()  # identifies this command; a newer one overrides it
            self._queue = (token, goals[1:])
            r.sim.set_head_pan(goals[0], speed)
            j = r.sim.desc.joint(r.sim.desc.head_pan)
            final = float(np.clip(goals[-1], j.lower, j.upper))

        def poll() -> ActionResult | None:
            owner, rest = self._queue
            if owner is not token:
                return ActionResult(ActionStatus.CANCELLED, "overridden", r.clock.now())
            if not rest and r.sim.head.arrived and abs(r.sim.head_pan() - final) < 0.01:
                return ActionResult(ActionStatus.SUCCEEDED, "head turned", r.clock.now())
            return None

        def cancel() -> None:
            if self._queue[0] is token:
                self._queue = (None, [])
                r.sim.head.goal = r.sim.head.value

        return PolledActionHandle(r.clock, poll, cancel, r._locked)

    def _tick(self) -> None:
        """Start the next pan of a sequence once the head has reached the last one."""
        owner, rest = self._queue
        sim = self._robot.sim
        if rest and sim.head.arrived and abs(sim.head_pan() - sim.head.goal) < 0.03:
            sim.set_head_pan(rest[0], sim.head.speed)
            self._queue = (owner, rest[1:])

    def nod(self) -> PolledActionHandle:
        r = self._robot
        with r._locked():
            r.sim.nod()

        def poll() -> ActionResult | None:
            if r.sim.nodding or abs(r.sim.head_nod()) > 0.02:  # done once back up
                return None
            return ActionResult(ActionStatus.SUCCEEDED, "nodded", r.clock.now())

        return PolledActionHandle(r.clock, poll, lambda: None, r._locked)

    def display(self, image: np.ndarray) -> None:
        with self._robot._locked():
            try:
                self._robot.sim.set_screen(image)
            except ValueError as exc:
                raise ConfigurationError(str(exc)) from None

    @property
    def camera(self) -> SimCamera:
        return self._camera


class SimRobot:
    """Baxter in the MuJoCo workcell, behind the robot interface.

    Args:
        scenario: a :class:`Scenario`, a YAML path or a shipped scenario's name.
        seed: seeds the random pieces (if the scenario has any) and the realism draws.
        realism: a profile (or its name) overriding the scenario's.
        realtime: pace the simulation to the wall clock.
        camera_rate: hand and head camera frame rate, Hz (Baxter streams at 10 Hz here).
        camera_size: camera image (width, height), pixels.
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
        self._kinematics = Kinematics(self.sim.desc)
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
    def workcell(self) -> tuple[FixedObject, ...]:
        """The table and boxes as the scenario says they are (a measurement: the realism
        profile's workcell error is in the true ones)."""
        return tuple(FixedObject(n, size, pose) for n, size, pose in self.sim.told_boxes())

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
        desc = sim.desc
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
