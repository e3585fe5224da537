"""Collision-aware joint-space planning for one arm with OMPL (thesis §2.4.1, §4.1).

The query goes in stages, each cheaper than the next:

1. the straight joint-space line from the start to each goal, checked densely — on a
   tabletop most queries end here, with the shortest possible path;
2. an OMPL planner (RRTConnect unless another is named) within a time budget, its
   path shortcut and simplified by OMPL's ``PathSimplifier`` and then by a greedy
   pass that joins every vertex to the farthest one it can see;
3. on failure, fresh attempts with new random samples (thesis §2.4.1: the sampling
   planner may succeed on a second try) before the typed failure is raised.

Every segment of the returned path is checked at ``resolution`` rad — OMPL's own
motion validator while planning, and once more on the final path.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from rapidbaxter.errors import (
    ConfigurationError,
    GoalInCollision,
    PlanningTimeout,
    StartInCollision,
    UnknownName,
)
from rapidbaxter.geometry import FloatArray
from rapidbaxter.motion.scene import PlanningScene

log = logging.getLogger(__name__)
ou.setLogLevel(ou.LOG_ERROR)  # OMPL prints every planner run at INFO
# OMPL seeds each planner's generator from one process-wide seed, which can only be set
# before the first generator exists: set it here, so runs of a program repeat exactly.
PROCESS_SEED = 20260
ou.RNG.setSeed(PROCESS_SEED)

PLANNERS: dict[str, Callable[[ob.SpaceInformation], ob.Planner]] = {
    "RRTConnect": og.RRTConnect,
    "RRT": og.RRT,
    "RRTstar": og.RRTstar,
    "PRM": og.PRM,
    "PRMstar": og.PRMstar,
    "KPIECE1": og.KPIECE1,
    "BKPIECE1": og.BKPIECE1,
    "LBKPIECE1": og.LBKPIECE1,
    "BITstar": og.BITstar,
    "FMT": og.FMT,
}


@dataclass(frozen=True)
class PlannerOptions:
    """How :class:`JointPlanner` plans.

    Attributes:
        planner: OMPL planner name (one of ``PLANNERS``).
        planning_time: s budget of one OMPL attempt.
        attempts: OMPL attempts with fresh samples before giving up.
        resolution: rad of joint-space distance between collision checks along a
            segment (≈ 1 cm at the gripper at full reach; the scene pads objects by 1 cm).
        try_direct: first try the straight joint-space line to each goal.
        simplify: simplify OMPL's path with OMPL's ``PathSimplifier``.
        simplify_time: s budget of OMPL's simplification.
        shortcut: then join each vertex to the farthest one it sees (greedy).
    """

    planner: str = "RRTConnect"
    planning_time: float = 1.0
    attempts: int = 3
    resolution: float = 0.01
    try_direct: bool = True
    simplify: bool = True
    simplify_time: float = 0.05
    shortcut: bool = True

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise UnknownName("OMPL planner", self.planner, sorted(PLANNERS))
        if self.planning_time <= 0 or self.attempts < 1 or not 1e-4 <= self.resolution <= 0.2:
            raise ConfigurationError(
                "planning_time must be > 0 s, attempts ≥ 1 and resolution in [1e-4, 0.2] rad"
            )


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


class _Validity(ob.StateValidityChecker):
    """OMPL's question "is this state valid?", answered by the planning scene."""

    def __init__(self, si: ob.SpaceInformation, is_free: Callable[[np.ndarray], bool]) -> None:
        super().__init__(si)
        self._is_free = is_free

    def isValid(self, state: ob.State) -> bool:  # noqa: N802 (OMPL's name)
        return self._is_free(np.array([state[i] for i in range(7)]))


class JointPlanner:
    """Plans one arm's joint paths in a :class:`PlanningScene`.

    Not thread-safe: one per thread (each gets its own collision data from the scene).
    """

    def __init__(
        self, scene: PlanningScene, side: str, options: PlannerOptions | None = None
    ) -> None:
        self.scene = scene
        self.side = side
        self.options = options or PlannerOptions()
        arm = scene.desc.arm(side)
        self.joints = arm.joints
        self.lower, self.upper = scene.desc.limits(arm.joints)
        self._space = ob.RealVectorStateSpace(7)
        bounds = ob.RealVectorBounds(7)
        for i in range(7):
            bounds.setLow(i, float(self.lower[i]))
            bounds.setHigh(i, float(self.upper[i]))
        self._space.setBounds(bounds)
        self._si = ob.SpaceInformation(self._space)
        self._validity = _Validity(self._si, self._is_free)
        self._si.setStateValidityChecker(self._validity)
        self._si.setStateValidityCheckingResolution(
            self.options.resolution / self._space.getMaximumExtent()
        )
        self._si.setup()
        self._full: np.ndarray | None = None
        self._index = scene._q_index[side]
        self._checker = scene.checker(side)

    # ------------------------------------------------------------------ queries

    def plan(
        self,
        start: FloatArray,
        goals: Sequence[FloatArray],
        goal_label: str = "the joint goal",
    ) -> PlanResult:
        """A collision-free path from ``start`` to the nearest reachable of ``goals``."""
        o = self.options
        t0 = time.perf_counter()
        start = self._arm(start, "start")
        goals = [self._arm(g, "goal") for g in goals]
        if not goals:
            raise ConfigurationError("plan() needs at least one goal configuration")
        with self.scene.reading():
            self._begin()
            checks0 = self._checker.checks
            if not self._is_free(start):
                pairs = self._checker.colliding(self._config(start))
                raise StartInCollision(
                    f"{self.side} arm: the start configuration is in collision "
                    f"({_pairs(pairs)}); move the arm clear or allow the contact"
                )
            free_goals = [i for i, g in enumerate(goals) if self._is_free(g)]
            if not free_goals:
                pairs = self._checker.colliding(self._config(goals[0]))
                raise GoalInCollision(
                    f"{self.side} arm: every configuration for {goal_label} is in collision "
                    f"({len(goals)} tried; first: {_pairs(pairs)})"
                )
            order = sorted(free_goals, key=lambda i: float(np.linalg.norm(goals[i] - start)))
            if o.try_direct:
                for i in order:
                    if self._segment_free(start, goals[i]):
                        path = np.array([start, goals[i]])
                        return PlanResult(
                            path, i, time.perf_counter() - t0, "direct", 0,
                            self._checker.checks - checks0,
                        )  # fmt: skip
            for attempt in range(1, o.attempts + 1):
                found, index = self._ompl(start, [goals[i] for i in order], attempt)
                if found is None:
                    continue
                path = self._shortcut(found) if o.shortcut else found
                if not self._path_free(path):  # dense re-check of what leaves the planner
                    log.warning("%s: a simplified path failed the dense check", self.side)
                    continue
                return PlanResult(
                    path, order[index], time.perf_counter() - t0, o.planner, attempt,
                    self._checker.checks - checks0,
                )  # fmt: skip
        raise PlanningTimeout(
            f"{self.side} arm: no collision-free path to {goal_label} "
            f"({len(free_goals)} free goal configuration(s); straight line blocked; "
            f"{o.planner} {o.attempts} attempt(s) × {o.planning_time:.2f} s)"
        )

    def segment_free(self, a: FloatArray, b: FloatArray) -> bool:
        """Whether the straight joint-space segment a → b is free (in the scene as it
        is now), checked every ``resolution`` rad."""
        with self.scene.reading():
            self._begin()
            return self._segment_free(np.asarray(a, dtype=float), np.asarray(b, dtype=float))

    def path_free(self, path: FloatArray) -> bool:
        """Whether every segment of ``path`` is free (in the scene as it is now)."""
        with self.scene.reading():
            self._begin()
            return self._path_free(np.asarray(path, dtype=float))

    def _segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The segment a → b checked every ``resolution`` rad, middle first (a blocked
        segment fails fast)."""
        n = int(np.ceil(float(np.linalg.norm(b - a)) / self.options.resolution))
        if n <= 1:
            return self._is_free(b)
        return all(self._is_free(a + (b - a) * (k / n)) for k in _bisection_order(n))

    def _path_free(self, path: np.ndarray) -> bool:
        if not self._is_free(path[0]):
            return False
        return all(self._segment_free(a, b) for a, b in itertools.pairwise(path))

    def _shortcut(self, path: np.ndarray) -> np.ndarray:
        """Greedy shortcutting: from each vertex, jump to the farthest visible one."""
        out = [path[0]]
        i = 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not self._segment_free(path[i], path[j]):
                j -= 1
            out.append(path[j])
            i = j
        return np.array(out)

    # ------------------------------------------------------------------ internals

    def _begin(self) -> None:
        self._checker = self.scene.checker(self.side)
        self._full = self.scene.configuration()

    def _config(self, q: np.ndarray) -> np.ndarray:
        assert self._full is not None
        full = self._full.copy()
        full[self._index] = q
        return full

    def _is_free(self, q: np.ndarray) -> bool:
        full = self._full
        assert full is not None
        full[self._index] = q
        return self._checker.is_free(full)

    def _ompl(
        self, start: np.ndarray, goals: list[np.ndarray], attempt: int
    ) -> tuple[np.ndarray | None, int]:
        o = self.options
        si = self._si
        pdef = ob.ProblemDefinition(si)
        s = si.allocState()
        for k in range(7):
            s[k] = float(start[k])
        pdef.addStartState(s)
        goal = ob.GoalStates(si)
        for g in goals:
            st = si.allocState()
            for k in range(7):
                st[k] = float(g[k])
            goal.addState(st)
        pdef.setGoal(goal)
        planner = PLANNERS[o.planner](si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        status = planner.solve(o.planning_time)
        if not pdef.hasExactSolution():
            log.info("%s: %s attempt %d: %s", self.side, o.planner, attempt, status)
            return None, -1
        path = pdef.getSolutionPath()
        if o.simplify:
            og.PathSimplifier(si).simplify(path, o.simplify_time)
        q = np.array([[st[k] for k in range(7)] for st in path.getStates()])
        end = q[-1]
        index = int(np.argmin([np.linalg.norm(end - g) for g in goals]))
        q[-1] = goals[index]
        return q, index

    def _arm(self, q: FloatArray, what: str) -> np.ndarray:
        a = np.asarray(q, dtype=float).reshape(-1)
        if a.shape != (7,) or not np.all(np.isfinite(a)):
            raise ConfigurationError(f"{self.side} arm {what}: expected 7 finite joint values")
        if np.any(a < self.lower - 1e-6) or np.any(a > self.upper + 1e-6):
            bad = [
                self.joints[i]
                for i in range(7)
                if not self.lower[i] - 1e-6 <= a[i] <= self.upper[i] + 1e-6
            ]
            raise ConfigurationError(f"{self.side} arm {what} is outside the joint limits of {bad}")
        return np.clip(a, self.lower, self.upper)


def ompl_default(options: PlannerOptions | None = None) -> PlannerOptions:
    """The baseline: OMPL's planner with OMPL's own simplification only (no direct
    line first, no greedy shortcut)."""
    o = options or PlannerOptions()
    return PlannerOptions(
        planner=o.planner,
        planning_time=o.planning_time,
        attempts=o.attempts,
        resolution=o.resolution,
        try_direct=False,
        simplify=True,
        simplify_time=o.simplify_time,
        shortcut=False,
    )


def _bisection_order(n: int) -> list[int]:
    """1..n with the middle points first (n itself last but one)."""
    order = [n]
    seen = {0, n}
    step = n
    while step > 1:
        step = max(step // 2, 1)
        for k in range(step, n, step):
            if k not in seen:
                seen.add(k)
                order.append(k)
    return order


def _pairs(pairs: list[tuple[str, str]]) -> str:
    if not pairs:
        return "no pair reported"
    shown = ", ".join(f"{a} with {b}" for a, b in pairs[:3])
    return shown + (f" and {len(pairs) - 3} more" if len(pairs) > 3 else "")
