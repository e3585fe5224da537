"""What a move group plans and reports: a timed plan, the record of a motion sent, the
report of how the arm followed it, and the group's options."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rapidbaxter.geometry import FloatArray
from rapidbaxter.motion.cartesian import CartesianOptions
from rapidbaxter.motion.ik import IKOptions
from rapidbaxter.motion.planner_options import PlannerOptions
from rapidbaxter.motion.timing import TimingOptions
from rapidbaxter.robot import ActionResult, JointTrajectory


@dataclass(frozen=True)
class MotionPlan:
    """A planned, timed motion of one arm.

    Attributes:
        side: the arm.
        path: (N, 7) the collision-checked joint waypoints.
        trajectory: the timed trajectory (positions, velocities, accelerations).
        planning_time: s of planning (IK and simplification included).
        stage: how it was found (``direct``, an OMPL planner's name, ``cartesian``).
        fraction: share of a Cartesian path achieved (1 for other plans).
    """

    side: str
    path: FloatArray
    trajectory: JointTrajectory
    planning_time: float
    stage: str
    fraction: float = 1.0

    @property
    def goal(self) -> FloatArray:
        return self.path[-1]


@dataclass(frozen=True)
class MotionRecord:
    """One planned motion sent to the arm (for benchmarks: :attr:`MoveGroup.records`).

    Attributes:
        stage: how it was planned (``direct``, an OMPL planner, ``cartesian``).
        path: (N, 7) its joint waypoints.
        planning_ms: wall ms of planning.
        coordination_ms: wall ms of checking it against the other arm (0 alone).
    """

    stage: str
    path: FloatArray
    planning_ms: float
    coordination_ms: float

    @property
    def length(self) -> float:
        """Joint-space path length, rad."""
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())


@dataclass(frozen=True)
class ExecutionReport:
    """What the arm did with a plan.

    Attributes:
        result: the controller's result.
        final_error: largest joint error at the end, rad.
        max_deviation: largest joint deviation from the plan seen while moving, rad.
        ok: the arm ended within the goal tolerance and the motion was not stopped.
        false_report: the controller reported a failure, but the arm is at the goal
            (Baxter's controllers do this, thesis §4.4; the actual state decides).
    """

    result: ActionResult
    final_error: float
    max_deviation: float
    ok: bool
    false_report: bool = False


@dataclass(frozen=True)
class MoveGroupOptions:
    """Options of a move group (each part has its own options object).

    Attributes:
        planner: joint-space planning.
        timing: velocity and acceleration scaling, sampling.
        ik: IK for pose goals.
        cartesian: straight-line paths.
        goal_tolerance: rad; the arm must end this close to the plan's goal.
        settle_time: s to wait at most, after the controller reports success, for the
            arm to come within ``SETTLED`` of the goal.
        ik_goals: distinct IK solutions tried as goals of a pose goal.
    """

    planner: PlannerOptions = field(default_factory=PlannerOptions)
    timing: TimingOptions = field(default_factory=TimingOptions)
    ik: IKOptions = field(default_factory=lambda: IKOptions(tool_axis="fixed"))
    cartesian: CartesianOptions = field(default_factory=CartesianOptions)
    goal_tolerance: float = 0.02
    settle_time: float = 0.75
    ik_goals: int = 4
