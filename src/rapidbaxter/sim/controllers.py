"""The controllers that run inside the simulated robot, every physics step.

They play the part of Baxter's on-board joint trajectory action server and gripper
firmware: the arm follows a :class:`JointReference` (a spline through the
trajectory's points) and reports how it ended; the gripper ramps its fingers and
reports whether it holds something.

Interpolation (thesis §5.4): a segment is a quintic polynomial when both ends carry
accelerations, a cubic Hermite when they carry velocities, and a straight line
otherwise — so a trajectory without velocities makes the arm move jerkily, as on
the real robot.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from rapidbaxter.geometry import FloatArray


class Interpolation(enum.Enum):
    LINEAR = "linear"
    CUBIC = "cubic"
    QUINTIC = "quintic"


class JointReference:
    """A piecewise-polynomial joint path through timed points.

    Args:
        times: (N,) strictly increasing times from the start, s; ``times[0]`` ≥ 0.
        positions: (N, J) joint positions.
        velocities: (N, J) or None.
        accelerations: (N, J) or None (used only together with velocities).
    """

    def __init__(
        self,
        times: FloatArray,
        positions: FloatArray,
        velocities: FloatArray | None = None,
        accelerations: FloatArray | None = None,
    ) -> None:
        self.times = np.asarray(times, dtype=float)
        self.q = np.asarray(positions, dtype=float)
        n, j = self.q.shape
        if velocities is None:
            self.interpolation = Interpolation.LINEAR
            self.qd = np.zeros((n, j))
            self.qdd = np.zeros((n, j))
        else:
            self.qd = np.asarray(velocities, dtype=float)
            if accelerations is None:
                self.interpolation = Interpolation.CUBIC
                self.qdd = np.zeros((n, j))
            else:
                self.interpolation = Interpolation.QUINTIC
                self.qdd = np.asarray(accelerations, dtype=float)
        self.duration = float(self.times[-1])

    def acceleration(self, t: float) -> FloatArray:
        """Reference acceleration at ``t``: the points' accelerations interpolated
        linearly (zero outside the trajectory, and when its points carry none)."""
        ts = self.times
        if self.interpolation is not Interpolation.QUINTIC or t <= ts[0] or t >= ts[-1]:
            return np.zeros(self.q.shape[1])
        i = int(np.searchsorted(ts, t, side="right")) - 1
        s = (t - ts[i]) / (ts[i + 1] - ts[i])
        return np.asarray((1 - s) * self.qdd[i] + s * self.qdd[i + 1])

    def sample(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Reference position and velocity at time ``t`` (clamped to the ends)."""
        ts = self.times
        if t <= ts[0]:
            # Before the first point: hold it (a trajectory may start later than now).
            return self.q[0].copy(), np.zeros(self.q.shape[1])
        if t >= ts[-1]:
            return self.q[-1].copy(), np.zeros(self.q.shape[1])
        i = int(np.searchsorted(ts, t, side="right")) - 1
        h = ts[i + 1] - ts[i]
        s = (t - ts[i]) / h
        p0, p1 = self.q[i], self.q[i + 1]
        if self.interpolation is Interpolation.LINEAR:
            return p0 + s * (p1 - p0), (p1 - p0) / h
        v0, v1 = self.qd[i] * h, self.qd[i + 1] * h
        if self.interpolation is Interpolation.CUBIC:
            h00, h10, h01, h11 = (
                2 * s**3 - 3 * s**2 + 1,
                s**3 - 2 * s**2 + s,
                -2 * s**3 + 3 * s**2,
                s**3 - s**2,
            )
            d00, d10, d01, d11 = (
                6 * s**2 - 6 * s,
                3 * s**2 - 4 * s + 1,
                -6 * s**2 + 6 * s,
                3 * s**2 - 2 * s,
            )
            q = h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1
            qd = (d00 * p0 + d10 * v0 + d01 * p1 + d11 * v1) / h
            return q, qd
        a0, a1 = self.qdd[i] * h * h, self.qdd[i + 1] * h * h
        # Quintic Hermite basis (position, velocity, acceleration at both ends).
        s2, s3, s4, s5 = s * s, s**3, s**4, s**5
        H = (
            1 - 10 * s3 + 15 * s4 - 6 * s5,
            s - 6 * s3 + 8 * s4 - 3 * s5,
            0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
            0.5 * s3 - s4 + 0.5 * s5,
            -4 * s3 + 7 * s4 - 3 * s5,
            10 * s3 - 15 * s4 + 6 * s5,
        )
        D = (
            -30 * s2 + 60 * s3 - 30 * s4,
            1 - 18 * s2 + 32 * s3 - 15 * s4,
            s - 4.5 * s2 + 6 * s3 - 2.5 * s4,
            1.5 * s2 - 4 * s3 + 2.5 * s4,
            -12 * s2 + 28 * s3 - 15 * s4,
            30 * s2 - 60 * s3 + 30 * s4,
        )
        basis = (p0, v0, a0, a1, v1, p1)
        q = sum(c * b for c, b in zip(H, basis, strict=True))
        qd = sum(c * b for c, b in zip(D, basis, strict=True)) / h
        return np.asarray(q), np.asarray(qd)


class MotionStatus(enum.Enum):
    """How a trajectory ended (names follow control_msgs/FollowJointTrajectory)."""

    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    PATH_TOLERANCE_VIOLATED = "path_tolerance_violated"
    GOAL_TOLERANCE_VIOLATED = "goal_tolerance_violated"
    PREEMPTED = "preempted"
    IDLE = "idle"


@dataclass(frozen=True)
class ArmControllerOptions:
    """Tolerances of the trajectory controller (Baxter's JTAS defaults are similar).

    Attributes:
        path_tolerance: largest tracking error during the motion before it aborts, rad.
        goal_tolerance: largest error at the end for success, rad.
        goal_time: how long after the last point the arm may take to settle, s.
    """

    path_tolerance: float = 0.25
    goal_tolerance: float = 0.02
    goal_time: float = 1.0


class ArmController:
    """Follows one reference at a time; holds the last commanded position otherwise."""

    def __init__(self, hold: FloatArray, options: ArmControllerOptions | None = None) -> None:
        self.options = options or ArmControllerOptions()
        self.hold = np.asarray(hold, dtype=float).copy()
        self.reference: JointReference | None = None
        self.start = 0.0
        self.status = MotionStatus.IDLE
        self.max_error = 0.0
        self.ended_at: float | None = None
        self.generation = 0  # increments with every new reference, so handles know theirs

    def follow(self, reference: JointReference, start: float) -> int:
        if self.status is MotionStatus.ACTIVE:
            self.status = MotionStatus.PREEMPTED
        self.reference = reference
        self.start = start
        self.status = MotionStatus.ACTIVE
        self.max_error = 0.0
        self.ended_at = None
        self.generation += 1
        return self.generation

    def stop(self, measured: FloatArray, now: float) -> None:
        """Cancel: hold where the arm is now."""
        if self.status is MotionStatus.ACTIVE:
            self.status = MotionStatus.PREEMPTED
            self.ended_at = now
        self.reference = None
        self.hold = np.asarray(measured, dtype=float).copy()

    def command(self, now: float, measured: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Reference (position, velocity) for this step; updates the status."""
        ref = self.reference
        if ref is None:
            return self.hold, np.zeros_like(self.hold)
        t = now - self.start
        q, qd = ref.sample(t)
        error = float(np.max(np.abs(measured - q)))
        self.max_error = max(self.max_error, error)
        if error > self.options.path_tolerance:
            self._end(MotionStatus.PATH_TOLERANCE_VIOLATED, measured, now)
            return self.hold, np.zeros_like(self.hold)
        if t >= ref.duration:
            if error <= self.options.goal_tolerance:
                self._end(MotionStatus.SUCCEEDED, ref.q[-1], now)
            elif t >= ref.duration + self.options.goal_time:
                self._end(MotionStatus.GOAL_TOLERANCE_VIOLATED, ref.q[-1], now)
        return q, qd

    def acceleration(self, now: float) -> FloatArray | None:
        """The reference's acceleration now (None: no trajectory is running)."""
        ref = self.reference
        return None if ref is None else ref.acceleration(now - self.start)

    def _end(self, status: MotionStatus, hold: FloatArray, now: float) -> None:
        self.status = status
        self.hold = np.asarray(hold, dtype=float).copy()
        self.reference = None
        self.ended_at = now


@dataclass
class RampedTarget:
    """A set-point that moves towards its goal at a limited speed (gripper, head)."""

    value: float
    goal: float
    speed: float

    def advance(self, dt: float) -> float:
        step = self.speed * dt
        delta = self.goal - self.value
        self.value = self.goal if abs(delta) <= step else self.value + np.sign(delta) * step
        return self.value

    @property
    def arrived(self) -> bool:
        return self.value == self.goal
