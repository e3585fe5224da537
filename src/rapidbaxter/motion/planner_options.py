"""How a joint planner plans (its options, and the baseline's), and what it returns."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from rapidbaxter.errors import (
    ConfigurationError,
    UnknownName,
)
from rapidbaxter.geometry import FloatArray
from rapidbaxter.motion.ompl_bridge import PLANNERS


@dataclass(frozen=True)
class PlannerOptions:
    """How :class:`JointPlanner` plans.

    Attributes:
        planner: OMPL planner name (one of ``PLANNERS``).
        planning_checks: budget of one OMPL attempt, in collision checks: a budget of
            work, not of time, so that a hard query that fails (or succeeds) does so
            whatever the machine's load, and a seeded run repeats exactly (with a
            wall-clock limit, a loaded machine failed queries that succeed alone, and
            two arms' runs diverged). 100 000 checks are what the former 1 s gave:
            measured, 95 000 to 105 000 checks in a 1 s RRTConnect attempt at a query
            it cannot solve on this machine idle, 55 000 to 74 000 beside two
            campaign episodes.
        planning_time: s of one OMPL attempt at most regardless: a safety cap far above
            what ``planning_checks`` take, so that the checks, not the clock, end an
            attempt (as IK's ``max_attempts`` and ``time_budget``).
        attempts: OMPL attempts with fresh samples before giving up.
        check_step: m; along a segment, configurations are checked so that no point of
            the arm (or what it holds) moves more than this between two checks. With
            the scene's 1 cm padding, a 2 cm step cannot step over an obstacle: a point
            inside it halfway between two checks is within 1 cm of both.
        try_direct: first try the straight joint-space line to each goal.
        start_repair: rad; a start in collision (e.g. just inside an object's padding)
            is nudged to a free configuration at most this far per joint (0: never).
        lift_via: then try the tabletop detour: lift the end effector above the highest
            object on the table, cross, and lower it (three straight segments).
        simplify: simplify OMPL's path with OMPL's ``PathSimplifier``.
        simplify_rounds: budget of OMPL's simplification of an OMPL path, in the
            checks its simplifier makes between its rounds (vertex reduction,
            shortcutting, smoothing): a budget of work, not of time, so that a run
            repeats exactly on a loaded machine (measured on the planning benchmark:
            12 checks cost what the former 0.05 s did, median 29 ms a plan).
        shortcut: then join each vertex to the farthest one it sees (greedy).
    """

    planner: str = "RRTConnect"
    planning_checks: int = 100_000
    planning_time: float = 5.0
    attempts: int = 3
    check_step: float = 0.02
    try_direct: bool = True
    start_repair: float = 0.03
    lift_via: bool = True
    simplify: bool = True
    simplify_rounds: int = 12
    shortcut: bool = True

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise UnknownName("OMPL planner", self.planner, sorted(PLANNERS))
        if self.planning_time <= 0 or self.attempts < 1 or not 1e-3 <= self.check_step <= 0.1:
            raise ConfigurationError(
                "planning_time must be > 0 s, attempts ≥ 1 and check_step in [1 mm, 10 cm]"
            )
        if self.planning_checks < 1:
            raise ConfigurationError(f"planning_checks must be ≥ 1, got {self.planning_checks}")
        if self.simplify_rounds < 1:
            raise ConfigurationError(f"simplify_rounds must be ≥ 1, got {self.simplify_rounds}")


@dataclass(frozen=True)
class PlanResult:
    """A collision-free joint path.

    Attributes:
        path: (N, 7) joint waypoints, start first.
        goal_index: which of the goals it reaches.
        planning_time: s spent, simplification included.
        stage: ``direct`` (the straight line was free) or the OMPL planner's name.
        attempts: OMPL attempts made (0 for ``direct``).
        checks: collision checks made.
    """

    path: FloatArray
    goal_index: int
    planning_time: float
    stage: str
    attempts: int
    checks: int

    @property
    def length(self) -> float:
        """Joint-space length of the path, rad."""
        return float(np.sum(np.linalg.norm(np.diff(self.path, axis=0), axis=1)))


def ompl_default(options: PlannerOptions | None = None) -> PlannerOptions:
    """The baseline: OMPL's planner with OMPL's own simplification only (no direct
    line first, no greedy shortcut)."""
    return dataclasses.replace(
        options or PlannerOptions(),
        try_direct=False,
        lift_via=False,
        simplify=True,
        shortcut=False,
    )
