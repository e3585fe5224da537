"""The robot interface: what the rest of rapidbaxter programs against.

It is the analogue of Rethink's SDK (``baxter_interface``): arms that follow joint
trajectories, grippers, cameras, the head and its screen, and one clock. The
simulated backend implements it now; a ROS backend will implement the same
protocols. Long actions return an :class:`ActionHandle` — never block without a way
to cancel.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from typing import Protocol, runtime_checkable

import numpy as np

from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import BaxterDescription
from rapidbaxter.robot.types import (
    ActionResult,
    CameraFrame,
    CameraIntrinsics,
    FixedObject,
    JointTrajectory,
)


@runtime_checkable
class Clock(Protocol):
    """The one clock. In simulation, time advances while a caller waits on it."""

    def now(self) -> float:
        """Current robot time, s."""
        ...

    def sleep(self, seconds: float) -> None: ...

    def wait_until(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        """Wait until ``predicate()`` is true (checked every control tick) or ``timeout``
        seconds pass (None: no limit); return whether it became true."""
        ...

    def actor(self, name: str) -> AbstractContextManager[object]:
        """A context for one of several threads that work at the same time (both arms
        at once), made in the thread that starts them, in a fixed order; each thread
        enters its own. In simulation it keeps the threads in step, so that a seeded
        run repeats; on a real robot it does nothing."""
        ...


@runtime_checkable
class ActionHandle(Protocol):
    """A long action under way."""

    @property
    def done(self) -> bool: ...

    @property
    def result(self) -> ActionResult | None:
        """The result once done, else None."""
        ...

    def wait(self, timeout: float | None = None) -> ActionResult:
        """Wait until done and return the result; raises ``ActionTimeout`` after
        ``timeout`` seconds of robot time (the action goes on)."""
        ...

    def cancel(self) -> None:
        """Stop the action; it ends with status ``CANCELLED``."""
        ...


class Subscription(Protocol):
    def cancel(self) -> None: ...


@runtime_checkable
class Camera(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def intrinsics(self) -> CameraIntrinsics: ...

    def latest(self) -> CameraFrame | None:
        """The newest frame streamed (None before the first)."""
        ...

    def subscribe(self, callback: Callable[[CameraFrame], None]) -> Subscription:
        """Call ``callback`` with every new frame (from the backend's thread). The camera
        streams while it has subscribers."""
        ...


@runtime_checkable
class Gripper(Protocol):
    def open(self) -> ActionHandle: ...

    def close(self) -> ActionHandle: ...

    @property
    def position(self) -> float:
        """Opening, percent: 0 closed, 100 fully open (as Rethink's SDK)."""
        ...

    @property
    def force(self) -> float:
        """Squeezing force, N."""
        ...

    @property
    def is_gripping(self) -> bool:
        """Closed on something: stopped short of closed while pressing."""
        ...


@runtime_checkable
class Arm(Protocol):
    @property
    def side(self) -> str: ...

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    def joint_positions(self) -> FloatArray:
        """Reported joint angles, rad, in ``joint_names`` order."""
        ...

    @property
    def joint_velocities(self) -> FloatArray: ...

    @property
    def endpoint_pose(self) -> Pose:
        """World pose of the end-effector frame (between the fingers)."""
        ...

    def follow(self, trajectory: JointTrajectory) -> ActionHandle:
        """Start following ``trajectory`` (validated first: raises ``TrajectoryError``)."""
        ...

    def stop(self) -> None:
        """Stop any motion and hold the current position."""
        ...

    @property
    def gripper(self) -> Gripper: ...

    @property
    def camera(self) -> Camera: ...


@runtime_checkable
class Head(Protocol):
    @property
    def pan(self) -> float:
        """Head pan angle, rad (0 straight ahead, positive to the robot's left)."""
        ...

    def set_pan(self, angle: float, speed: float = 1.0) -> ActionHandle:
        """Turn the head to ``angle`` (rad, clipped to the joint's range) at ``speed``
        rad/s. A newer pan command overrides this one (its handle ends ``CANCELLED``)."""
        ...

    def pan_through(self, angles: Sequence[float], speed: float = 1.0) -> ActionHandle:
        """Turn the head to each angle in turn (a gesture such as a head shake)."""
        ...

    def nod(self) -> ActionHandle: ...

    def display(self, image: np.ndarray) -> None:
        """Show an RGB image on the 1024 × 600 head screen (other sizes are resized)."""
        ...

    @property
    def camera(self) -> Camera: ...


@runtime_checkable
class Robot(Protocol):
    @property
    def left(self) -> Arm: ...

    @property
    def right(self) -> Arm: ...

    def arm(self, side: str) -> Arm: ...

    @property
    def head(self) -> Head: ...

    @property
    def clock(self) -> Clock: ...

    @property
    def description(self) -> BaxterDescription:
        """The robot's kinematic description as the robot knows itself: the URDF with
        the robot's calibration folded in, if it has one. Everything that plans or
        poses from its joint angles should use this one."""
        ...

    @property
    def workcell(self) -> tuple[FixedObject, ...]:
        """The fixed parts of the cell around the robot (table, boxes), as boxes in the
        base frame, for the planning scene. A real robot's backend reads them from the
        cell's description."""
        ...

    def close(self) -> None: ...
