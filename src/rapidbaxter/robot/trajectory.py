"""Checking a command before it is sent — a joint trajectory against an arm, a head pan
(thesis §2.5: misuse fails at once, naming the bad point and joint)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rapidbaxter.errors import ConfigurationError, TrajectoryError
from rapidbaxter.geometry import FloatArray
from rapidbaxter.robot.types import JointTrajectory

# A first point at t = 0 may differ from the arm's position by this much (rad).
START_TOLERANCE = 0.05
# Velocities implied between points may exceed the limit by this share (rounding).
VELOCITY_SLACK = 1.05


@dataclass(frozen=True)
class CheckedTrajectory:
    """A validated trajectory in the arm's joint order, ready for a controller.

    Attributes: times (N,), positions (N, 7), velocities and accelerations (N, 7) or None.
    """

    times: FloatArray
    positions: FloatArray
    velocities: FloatArray | None
    accelerations: FloatArray | None


def check_trajectory(
    traj: JointTrajectory,
    joints: tuple[str, ...],
    lower: FloatArray,
    upper: FloatArray,
    vmax: FloatArray,
    current: FloatArray,
) -> CheckedTrajectory:
    """Validate ``traj`` for an arm with ``joints`` (limits in the same order) that is
    now at ``current``; return it reordered and timed. Raises :class:`TrajectoryError`."""
    names = list(traj.joint_names)
    unknown = [n for n in names if n not in joints]
    if unknown:
        raise TrajectoryError(
            f"unknown joint(s) {unknown} for this arm; its joints are {list(joints)}"
        )
    missing = [j for j in joints if j not in names]
    if missing or len(set(names)) != len(names):
        raise TrajectoryError(
            f"a trajectory must name each of the arm's joints once; missing {missing}, "
            f"given {names}"
        )
    if not traj.points:
        raise TrajectoryError("the trajectory has no points")
    order = [names.index(j) for j in joints]
    n = len(traj.points)
    q = np.empty((n, len(joints)))
    timed = [p.time_from_start is not None for p in traj.points]
    if any(timed) and not all(timed):
        first = timed.index(False) if timed[0] else timed.index(True)
        raise TrajectoryError(f"point {first}: give time_from_start on all points or on none")
    has_v = [p.velocities is not None for p in traj.points]
    has_a = [p.accelerations is not None for p in traj.points]
    for i, p in enumerate(traj.points):
        for label, values in (
            ("positions", p.positions),
            ("velocities", p.velocities),
            ("accelerations", p.accelerations),
        ):
            if values is None:
                continue
            if len(values) != len(names):
                raise TrajectoryError(f"point {i}: {len(values)} {label} for {len(names)} joints")
            for k, v in enumerate(values):
                if not math.isfinite(v):
                    raise TrajectoryError(f"point {i}: {label} of joint {names[k]} is {v}")
        if p.accelerations is not None and p.velocities is None:
            raise TrajectoryError(f"point {i}: accelerations need velocities too")
        q[i] = np.asarray(p.positions, dtype=float)[order]
        for k, j in enumerate(joints):
            if not lower[k] - 1e-9 <= q[i, k] <= upper[k] + 1e-9:
                raise TrajectoryError(
                    f"point {i}: joint {j} position {q[i, k]:.4f} rad is outside its limits "
                    f"[{lower[k]:.4f}, {upper[k]:.4f}]"
                )
        if p.velocities is not None:
            vi = np.asarray(p.velocities, dtype=float)[order]
            for k, j in enumerate(joints):
                if abs(vi[k]) > vmax[k] * VELOCITY_SLACK:
                    raise TrajectoryError(
                        f"point {i}: joint {j} velocity {vi[k]:.3f} rad/s exceeds its limit "
                        f"{vmax[k]:.3f} rad/s"
                    )
    vel = (
        np.array([np.asarray(p.velocities, dtype=float)[order] for p in traj.points])
        if all(has_v)
        else None
    )
    acc = (
        np.array([np.asarray(p.accelerations, dtype=float)[order] for p in traj.points])
        if vel is not None and all(has_a)
        else None
    )

    if all(timed):
        t = np.array([float(p.time_from_start) for p in traj.points])  # type: ignore[arg-type]
        if t[0] < 0:
            raise TrajectoryError(f"point 0: time_from_start {t[0]} s is negative")
        for i in range(1, n):
            if t[i] <= t[i - 1]:
                raise TrajectoryError(
                    f"point {i}: time_from_start {t[i]:.4f} s does not increase "
                    f"(point {i - 1} is at {t[i - 1]:.4f} s)"
                )
    else:
        # Untimed: each segment takes as long as its slowest joint needs at full speed.
        steps = np.abs(np.diff(np.vstack([current, q]), axis=0)) / vmax
        t = np.cumsum(np.maximum(steps.max(axis=1), 1e-3))
    # Prepend where the arm is now, as Baxter's trajectory action server does.
    prepended = bool(t[0] > 0)
    if prepended:
        t = np.concatenate([[0.0], t])
        q = np.vstack([current, q])
        if vel is not None:
            vel = np.vstack([np.zeros(len(joints)), vel])
        if acc is not None:
            acc = np.vstack([np.zeros(len(joints)), acc])
    else:
        jump = np.abs(q[0] - current)
        k = int(np.argmax(jump))
        if jump[k] > START_TOLERANCE:
            raise TrajectoryError(
                f"point 0 is at t = 0 s but joint {joints[k]} is {jump[k]:.3f} rad from where "
                "the arm is; start at the current position or give point 0 a later time"
            )
    # Implied speeds between points (catches untimed-looking jumps in timed input).
    dt = np.diff(t)
    speed = np.abs(np.diff(q, axis=0)) / dt[:, None]
    over = speed > vmax * VELOCITY_SLACK
    if over.any():
        i, k = np.argwhere(over)[0]
        raise TrajectoryError(
            f"point {i if prepended else i + 1}: joint {joints[k]} must move at "
            f"{speed[i, k]:.2f} rad/s to arrive on time, over its {vmax[k]:.2f} rad/s limit; "
            "slow the trajectory down (time-parameterise it)"
        )
    return CheckedTrajectory(times=t, positions=q, velocities=vel, accelerations=acc)


def check_head_pan(angles: Sequence[float], speed: float) -> list[float]:
    """The pan angles of a head command, checked (at least one, all finite, a speed
    > 0); raises :class:`ConfigurationError` naming what is wrong."""
    goals = [float(a) for a in angles]
    if not goals or not all(np.isfinite(goals)) or not (np.isfinite(speed) and speed > 0):
        raise ConfigurationError(
            f"head pan through {goals} rad at {speed} rad/s: give at least one finite "
            "angle and a speed > 0"
        )
    return goals
