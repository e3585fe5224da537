"""Time parameterization of joint paths with toppra (time-optimal under limits).

Every trajectory leaving the motion layer goes through here, so each point carries
positions, velocities and accelerations (thesis §5.4: without them Baxter's
controller interpolates linearly and the joints judder).

The path through the waypoints is a cubic spline over cumulative joint distance,
with the waypoints subdivided first so that the spline stays within a small
deviation of the straight segments the planner checked.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint

from rapidbaxter.errors import ConfigurationError, PlanningFailed
from rapidbaxter.geometry import FloatArray
from rapidbaxter.robot import JointTrajectory

log = logging.getLogger(__name__)
logging.getLogger("toppra").setLevel(logging.WARNING)  # it logs every solve at INFO

ACCELERATION_TIME = 0.5
"""s to reach a joint's velocity limit from rest: the default acceleration limit is the
URDF velocity limit / 0.5 s (the URDF has no acceleration limits and Rethink publishes
none; half a second keeps Baxter's series-elastic joints from ringing)."""


@dataclass(frozen=True)
class TimingOptions:
    """How fast trajectories run.

    Attributes:
        velocity_scaling: share of the velocity limits to use, (0, 1] (thesis ch. 8:
            a demo chooses gentle or brisk motion).
        acceleration_scaling: share of the acceleration limits (None: same as
            ``velocity_scaling``).
        acceleration_limits: rad/s² per joint (None: velocity limit / ``ACCELERATION_TIME``).
        sample_period: s between trajectory points.
        max_segment: rad; path segments are subdivided to at most this before the
            spline is fitted, so the spline keeps close to the checked path.
    """

    velocity_scaling: float = 1.0
    acceleration_scaling: float | None = None
    acceleration_limits: tuple[float, ...] | None = None
    sample_period: float = 0.02
    max_segment: float = 0.05

    def __post_init__(self) -> None:
        for name in ("velocity_scaling", "acceleration_scaling"):
            v = getattr(self, name)
            if v is not None and not 0.0 < v <= 1.0:
                raise ConfigurationError(f"{name} must be in (0, 1], got {v}")
        if not 0.001 <= self.sample_period <= 0.5:
            raise ConfigurationError("sample_period must be in [0.001, 0.5] s")


def shortest_duration(start: FloatArray, goal: FloatArray, velocity_limits: FloatArray) -> float:
    """s at least a move from ``start`` to ``goal`` takes at full speed: the slowest
    joint's rest-to-rest time at its velocity limit and the default acceleration limit
    (a lower bound: the path between may be longer than the straight one)."""
    d = np.abs(np.asarray(goal, dtype=float) - np.asarray(start, dtype=float))
    v = np.asarray(velocity_limits, dtype=float)
    a = v / ACCELERATION_TIME
    triangle = d < v * v / a  # never reaches the velocity limit
    t = np.where(triangle, 2.0 * np.sqrt(d / a), d / v + v / a)
    return float(np.max(t)) if t.size else 0.0


def time_parameterize(
    joint_names: tuple[str, ...],
    waypoints: FloatArray,
    velocity_limits: FloatArray,
    options: TimingOptions | None = None,
    position_limits: tuple[FloatArray, FloatArray] | None = None,
) -> JointTrajectory:
    """A timed trajectory through ``waypoints`` (N × J, rad), starting and ending at
    rest, within the velocity and acceleration limits (and, if given, the position
    limits: the spline's overshoot by rounding near a limit is clipped)."""
    o = options or TimingOptions()
    q = _dense(np.asarray(waypoints, dtype=float), o.max_segment)
    vmax = np.asarray(velocity_limits, dtype=float) * o.velocity_scaling
    amax = (
        np.asarray(o.acceleration_limits, dtype=float)
        if o.acceleration_limits is not None
        else np.asarray(velocity_limits, dtype=float) / ACCELERATION_TIME
    )
    a_scale = o.acceleration_scaling if o.acceleration_scaling is not None else o.velocity_scaling
    amax = amax * a_scale
    if amax.shape != vmax.shape:
        raise ConfigurationError(
            f"acceleration_limits has {amax.size} values for {vmax.size} joints"
        )
    if len(q) == 1:
        z = np.zeros_like(q)
        return JointTrajectory.from_arrays(joint_names, q, np.zeros(1), z, z)
    # The path's own length (rad) as its parameter, not normalized: a short move's
    # path derivative stays near unit length, so toppra's problem stays well conditioned
    # (normalized, a 1 mrad move asks for path speeds of thousands and toppra fails).
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    path = toppra.SplineInterpolator(s, q)  # not-a-knot: "clamped" stalls toppra at the ends
    # toppra meets the limits on its grid; between grid points the spline's curvature
    # can exceed them by a few percent, so the limits shrink until the samples comply.
    shrink = 1.0
    for attempt in range(6):
        times, pos, vel, acc = _solve(path, s, vmax * shrink, amax * shrink**2, o.sample_period)
        excess = max(float(np.max(np.abs(vel) / vmax)), float(np.sqrt(np.max(np.abs(acc) / amax))))
        log.debug("timing: shrink %.4f, excess %.4f", shrink, excess)
        if excess <= 1.0:
            break
        shrink /= excess * (1.001 if attempt == 0 else 1.01)
    else:
        raise PlanningFailed("time parameterization could not meet the limits")
    pos[0], pos[-1] = q[0], q[-1]
    if position_limits is not None:
        pos = np.clip(pos, position_limits[0], position_limits[1])
    vel[0] = vel[-1] = 0.0
    acc[0] = acc[-1] = 0.0
    return JointTrajectory.from_arrays(joint_names, pos, times, vel, acc)


def _solve(
    path: toppra.SplineInterpolator,
    s: np.ndarray,
    vmax: np.ndarray,
    amax: np.ndarray,
    period: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    constraints = [
        toppra.constraint.JointVelocityConstraint(np.stack([-vmax, vmax], axis=1)),
        toppra.constraint.JointAccelerationConstraint(np.stack([-amax, amax], axis=1)),
    ]
    algo = toppra.algorithm.TOPPRA(
        constraints, path, gridpoints=_grid(s), parametrizer="ParametrizeConstAccel"
    )
    traj = algo.compute_trajectory(0.0, 0.0)
    if traj is None:
        raise PlanningFailed(
            "time parameterization failed (toppra found the path infeasible under the "
            "velocity and acceleration limits)"
        )
    duration = float(traj.duration)
    n = max(int(np.ceil(duration / period)), 1)
    times = np.linspace(0.0, duration, n + 1)
    return times, np.asarray(traj(times)), np.asarray(traj(times, 1)), np.asarray(traj(times, 2))


def _dense(q: np.ndarray, max_segment: float) -> np.ndarray:
    """Waypoints with each segment cut into pieces of at most ``max_segment`` rad, and
    repeated points dropped."""
    if q.ndim != 2 or len(q) == 0 or not np.all(np.isfinite(q)):
        raise ConfigurationError(f"waypoints must be a finite N × J array, got shape {q.shape}")
    out = [q[0]]
    for a, b in itertools.pairwise(q):
        d = float(np.max(np.abs(b - a)))
        if d < 1e-9:
            continue
        k = max(int(np.ceil(d / max_segment)), 1)
        for i in range(1, k + 1):
            out.append(a + (b - a) * (i / k))
    return np.array(out)


def _grid(s: np.ndarray) -> np.ndarray:
    """toppra's grid: the waypoints' parameters, with at least 100 points."""
    if len(s) >= 100:
        return s
    return np.unique(np.concatenate([s, np.linspace(0.0, s[-1], 100)]))
