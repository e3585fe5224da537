"""A simulated camera: frames captured on the stepping thread at its rate (drawn on the
simulator's render thread meanwhile), delivered to subscribers after the realism
profile's latency, some lost or resent stale as the profile says, each stamped at
capture."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.geometry import Pose
from rapidbaxter.robot.types import CameraFrame
from rapidbaxter.sim.cameras import FrameFate

if TYPE_CHECKING:
    from rapidbaxter.robot.sim_backend import SimRobot


class _Subscription:
    def __init__(self, camera: SimCamera, callback: Callable[[CameraFrame], None]) -> None:
        self._camera = camera
        self._callback = callback

    def cancel(self) -> None:
        with self._camera._robot._locked():
            if self._callback in self._camera._subscribers:
                self._camera._subscribers.remove(self._callback)


class _InFlight(NamedTuple):
    """A frame on its way: it arrives at ``arrival`` s, its image drawn by then."""

    arrival: float
    stamp: float
    pose: Pose
    sequence: int
    image: Future[np.ndarray] | np.ndarray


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
        self._in_flight: deque[_InFlight] = deque()
        self._last_image: Future[np.ndarray] | np.ndarray | None = None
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
        while self._in_flight and self._in_flight[0].arrival <= now + 1e-9:
            f = self._in_flight.popleft()
            image = f.image.result() if isinstance(f.image, Future) else f.image
            frame = CameraFrame(self._name, image, f.stamp, f.pose, self._intrinsics, f.sequence)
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
            image = sim.render_later(self._name, *self._size)
            self._last_image = image
        self._sequence += 1
        r = self._robot
        self._in_flight.append(_InFlight(
            now + sim.realism.frame_latency, sim.time, r._camera_pose(self._name),
            self._sequence, image,
        ))  # fmt: skip
