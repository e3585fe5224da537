"""Straight-line end-effector paths for approach and retreat (thesis §2.4.4).

The end effector is interpolated along the line (positions linearly, orientations by
slerp) in steps of at most ``max_step``; each step is solved by IK from the previous
one and refused if any joint jumps more than ``jump_threshold`` (the arm would swing
round rather than go straight) or if the step is in collision. A step that jumps is
first halved (``splits`` times at most): near a wrist singularity the joints turn fast
but smoothly along the line, and each half then turns half as far, while a jump to
another IK branch stays whole in one half. The path stops at the first refusal and
reports the fraction of the line achieved, as MoveIt's ``computeCartesianPath`` does.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from rapidbaxter.errors import ConfigurationError, NoIKSolution
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.motion.ik import ArmIK, IKOptions
from rapidbaxter.motion.planner import JointPlanner


@dataclass(frozen=True)
class CartesianOptions:
    """How Cartesian paths are made.

    Attributes:
        max_step: m of end-effector travel between IK solutions.
        jump_threshold: rad; a step whose largest joint change exceeds it ends the path.
        ik: options of each step's IK (no restarts: a step must follow the last).
        splits: how many times a step that jumps is halved before the path stops
            there (measured, realistic centre boxes seed 6 at 4d21924: a way down
            into the red box refused at 25 %, a joint turning 0.16 rad in a 5 mm step).
    """

    max_step: float = 0.005
    jump_threshold: float = 0.15
    ik: IKOptions = field(default_factory=lambda: IKOptions(max_attempts=2, iterations=25))
    splits: int = 2

    def __post_init__(self) -> None:
        if not 1e-4 <= self.max_step <= 0.1 or self.jump_threshold <= 0:
            raise ConfigurationError("max_step must be in [0.1 mm, 10 cm]; jump_threshold > 0")
        if self.splits < 0:
            raise ConfigurationError(f"splits must be ≥ 0, got {self.splits}")


@dataclass(frozen=True)
class CartesianPath:
    """The joint path of a straight-line motion.

    Attributes:
        path: (N, 7) joint waypoints, the start first.
        fraction: share of the requested line achieved, 0..1.
        stopped_because: why it stopped short ("" when complete).
    """

    path: FloatArray
    fraction: float
    stopped_because: str = ""


def cartesian_path(
    ik: ArmIK,
    planner: JointPlanner,
    start: FloatArray,
    waypoints: Sequence[Pose],
    options: CartesianOptions | None = None,
) -> CartesianPath:
    """Joint path moving the end effector along straight lines through ``waypoints``
    (from where ``start`` puts it), collision-checked against the planner's scene."""
    o = options or CartesianOptions()
    if not waypoints:
        raise ConfigurationError("a Cartesian path needs at least one waypoint")
    q = np.asarray(start, dtype=float)
    poses = [ik.fk(q), *waypoints]
    lengths = [float(np.linalg.norm(b.position - a.position)) for a, b in itertools.pairwise(poses)]
    angles = [
        float(
            (Rotation.from_matrix(a.rotation).inv() * Rotation.from_matrix(b.rotation)).magnitude()
        )
        for a, b in itertools.pairwise(poses)
    ]
    # 0.1 m of travel per radian of turn: a pure rotation is also cut into steps.
    total = sum(max(ln, 0.1 * an) for ln, an in zip(lengths, angles, strict=False)) or 1e-12
    done = 0.0
    out = [q]
    with planner.checking():
        for a, b, ln, an in zip(poses, poses[1:], lengths, angles, strict=False):
            seg = max(ln, 0.1 * an)
            n = max(int(np.ceil(seg / o.max_step)), 1)
            slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([a.rotation, b.rotation])))

            def at(s: float, a: Pose = a, b: Pose = b, slerp: Slerp = slerp) -> Pose:
                return Pose.from_rotation(
                    a.position + s * (b.position - a.position), slerp([s]).as_matrix()[0]
                )

            for k in range(1, n + 1):
                steps, why = _step(ik, q, at, (k - 1) / n, k / n, o, o.splits)
                for q_next in steps:
                    pairs = planner.segment_blocked(q, q_next)
                    if pairs is not None:
                        what = ", ".join(f"{a} with {b}" for a, b in pairs[:3]) or "between steps"
                        return CartesianPath(
                            np.array(out), done / total, f"collision on the line: {what}"
                        )
                    q = q_next
                    out.append(q)
                if why:
                    return CartesianPath(np.array(out), done / total, why)
                done += seg / n
    return CartesianPath(np.array(out), 1.0)


def _step(
    ik: ArmIK,
    q: FloatArray,
    at: Callable[[float], Pose],
    s0: float,
    s1: float,
    o: CartesianOptions,
    splits: int,
) -> tuple[list[FloatArray], str]:
    """The joint values from ``q`` (at ``at(s0)``) to ``at(s1)``: one IK step, or, if a
    joint jumps, the two halves' (``splits`` more times at most); and why it stopped
    short ("" if it did not)."""
    try:
        q_next = ik.solve(at(s1), q, o.ik)
    except NoIKSolution:
        return [], "no IK solution on the line"
    jump = float(np.max(np.abs(q_next - q)))
    if jump <= o.jump_threshold:
        return [q_next], ""
    if splits == 0:
        return [], f"a joint would jump {jump:.2f} rad"
    mid = 0.5 * (s0 + s1)
    first, why = _step(ik, q, at, s0, mid, o, splits - 1)
    if why:
        return first, why
    second, why = _step(ik, first[-1], at, mid, s1, o, splits - 1)
    return first + second, why
