"""Collision-aware joint-space planning for one arm with OMPL (thesis §2.4.1, §4.1).

The query goes in stages, each cheaper than the next:

1. the straight joint-space line from the start to each goal, checked densely — on a
   tabletop most queries end here, with the shortest possible path;
2. the tabletop detour: lift the end effector above the highest object, cross, lower
   it (three straight joint segments through IK solutions, then shortcut);
3. an OMPL planner (RRTConnect unless another is named) within a time budget, its
   path shortcut and simplified by OMPL's ``PathSimplifier`` and then by a greedy
   pass that joins every vertex to the farthest one it can see;
4. on failure, fresh attempts with new random samples (thesis §2.4.1: the sampling
   planner may succeed on a second try) before the typed failure is raised.

Every segment of the returned path is checked densely — no point of the arm moves more
than ``check_step`` between two checks — while planning, and once more on the final
path.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from rapidbaxter.errors import (
    ConfigurationError,
    GoalInCollision,
    NoIKSolution,
    PlanningTimeout,
    StartInCollision,
)
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.motion.dense_check import DenseCheck
from rapidbaxter.motion.ik import ArmIK, IKOptions
from rapidbaxter.motion.ompl_bridge import (
    OWN_MOTION_VALIDATOR,
    PLANNERS,
    PROCESS_SEED,
    MotionCheck,
    Validity,
    reseed,
    work_budget,
)
from rapidbaxter.motion.planner_options import PlannerOptions, PlanResult
from rapidbaxter.motion.scene import PlanningScene

log = logging.getLogger(__name__)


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
        self._dense = DenseCheck(scene, side, self.options.check_step)
        self._ik = ArmIK(side, scene.desc)
        self._clear: tuple[int, float | None] = (-1, None)
        self._si = ob.SpaceInformation(self._space)
        self._validity = Validity(self._si, self._dense.is_free)
        self._si.setStateValidityChecker(self._validity)
        # OMPL's own validator (for planners that need it) steps uniformly in joint
        # space: small enough for the shoulder, whose reach is the longest.
        resolution = self.options.check_step / float(self._dense.reach.max())
        self._si.setStateValidityCheckingResolution(resolution / self._space.getMaximumExtent())
        if self.options.planner in OWN_MOTION_VALIDATOR:
            self._motion = MotionCheck(self._si, self._dense.segment_free)
            self._si.setMotionValidator(self._motion)
        self._si.setup()
        self._ompl_plans = 0  # OMPL plans made (each seeds its own samples)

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
            self._dense.begin()
            checks0 = self._dense.checker.checks
            prefix: np.ndarray | None = None
            if not self._dense.is_free(start):
                repaired = self._repair(start)
                if repaired is None:
                    pairs = self._dense.checker.colliding(self._dense.config(start))
                    raise StartInCollision(
                        f"{self.side} arm: the start configuration is in collision "
                        f"({_pairs(pairs)}; nothing free within {o.start_repair} rad); move "
                        "the arm clear or allow the contact"
                    )
                prefix, start = start, repaired
            free_goals = [i for i, g in enumerate(goals) if self._dense.is_free(g)]
            if not free_goals:
                pairs = self._dense.checker.colliding(self._dense.config(goals[0]))
                raise GoalInCollision(
                    f"{self.side} arm: every configuration for {goal_label} is in collision "
                    f"({len(goals)} tried; first: {_pairs(pairs)})"
                )
            order = sorted(free_goals, key=lambda i: float(np.linalg.norm(goals[i] - start)))
            if o.try_direct:
                for i in order:
                    if self._dense.segment_free(start, goals[i]):
                        path = _prepend(prefix, np.array([start, goals[i]]))
                        return PlanResult(
                            path, i, time.perf_counter() - t0, "direct", 0,
                            self._dense.checker.checks - checks0,
                        )  # fmt: skip
            if o.lift_via:
                for i in order[:2]:
                    via = self._lift(start, goals[i])
                    if via is not None:
                        return PlanResult(
                            _prepend(prefix, via), i, time.perf_counter() - t0, "lift", 0,
                            self._dense.checker.checks - checks0,
                        )  # fmt: skip
            for attempt in range(1, o.attempts + 1):
                found, index = self._ompl(start, [goals[i] for i in order], attempt)
                if found is None:
                    continue
                path = self._dense.shortcut(found) if o.shortcut else found
                if not self._dense.path_free(path):  # dense re-check of what leaves the planner
                    log.warning("%s: a simplified path failed the dense check", self.side)
                    continue
                return PlanResult(
                    _prepend(prefix, path), order[index], time.perf_counter() - t0, o.planner, attempt,
                    self._dense.checker.checks - checks0,
                )  # fmt: skip
        raise PlanningTimeout(
            f"{self.side} arm: no collision-free path to {goal_label} "
            f"({len(free_goals)} free goal configuration(s); "
            f"{'straight line blocked; ' if o.try_direct else ''}"
            f"{'tabletop detour blocked; ' if o.lift_via else ''}"
            f"{o.planner} {o.attempts} attempt(s) of {o.planning_checks} collision checks, "
            f"{o.planning_time:.2f} s at most)"
        )

    def segment_free(self, a: FloatArray, b: FloatArray) -> bool:
        """Whether the straight joint-space segment a → b is free (in the scene as it
        is now), checked every ``resolution`` rad."""
        with self.scene.reading():
            self._dense.begin()
            return self._dense.segment_free(np.asarray(a, dtype=float), np.asarray(b, dtype=float))

    def path_free(self, path: FloatArray) -> bool:
        """Whether every segment of ``path`` is free (in the scene as it is now)."""
        with self.scene.reading():
            self._dense.begin()
            return self._dense.path_free(np.asarray(path, dtype=float))

    @contextmanager
    def checking(self) -> Iterator[JointPlanner]:
        """Hold the scene unchanged for a run of :meth:`segment_blocked` checks."""
        with self.scene.reading():
            self._dense.begin()
            yield self

    def segment_blocked(self, a: np.ndarray, b: np.ndarray) -> list[tuple[str, str]] | None:
        """None if the segment a → b is free; else the pairs colliding at ``b`` (empty
        when the collision lies between). Call inside :meth:`checking`."""
        if self._dense.segment_free(a, b):
            return None
        return self._dense.checker.colliding(self._dense.config(b))

    def _repair(self, start: np.ndarray) -> np.ndarray | None:
        """A free configuration near a start that collides (an arm that stopped a
        millimetre into an object's padding): random nudges of growing size, up to
        ``start_repair`` rad per joint. The move to it is within the padding."""
        o = self.options
        if o.start_repair <= 0:
            return None
        rng = np.random.default_rng(0)
        for k in range(60):
            radius = o.start_repair * (k + 1) / 60
            q = np.clip(start + rng.uniform(-radius, radius, 7), self.lower, self.upper)
            if self._dense.is_free(q):
                log.info("%s arm: start in collision, repaired by %.3f rad", self.side, radius)
                return q
        return None

    def _lift(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """The tabletop detour: up from the start, across above everything on the
        table, down to the goal — straight joint segments between IK solutions of the
        end effector raised to a clear height (keeping its orientation). None if that
        path is blocked."""
        clear = self._clear_height()
        if clear is None:
            return None
        a, b = self._ik.fk(start), self._ik.fk(goal)
        for extra in (0.05, 0.15):
            z = max(clear + extra, a.position[2], b.position[2])
            try:
                up_a = self._ik.solve(Pose(np.r_[a.position[:2], z], a.quaternion), start, _VIA_IK)
                up_b = self._ik.solve(Pose(np.r_[b.position[:2], z], b.quaternion), goal, _VIA_IK)
            except NoIKSolution:
                continue
            path = np.array([start, up_a, up_b, goal])
            if all(self._dense.is_free(q) for q in path[1:3]) and self._dense.path_free(path):
                if self.options.simplify:
                    path = self._simplify(path)
                return self._dense.shortcut(path) if self.options.shortcut else path
        return None

    def _simplify(self, path: np.ndarray) -> np.ndarray:
        """OMPL's path simplifier (shortcuts between points along the segments, vertex
        reduction) on a path found elsewhere; the ends are kept."""
        si = self._si
        geometric = og.PathGeometric(si)
        for q in path:
            geometric.append(self._state(q))
        simplifier = og.PathSimplifier(si)
        geometric.subdivide()  # more vertices to shortcut between
        simplifier.partialShortcutPath(geometric, LIFT_SHORTCUT_STEPS, LIFT_SHORTCUT_STEPS // 3)
        simplifier.reduceVertices(geometric)
        out = np.array([[st[k] for k in range(7)] for st in geometric.getStates()])
        out[0], out[-1] = path[0], path[-1]
        return out if self._dense.path_free(out) else path

    def _clear_height(self) -> float | None:
        """m: the top of the highest world object the arm can reach over (None: none)."""
        version = self.scene.version
        if self._clear[0] != version:
            self._clear = (version, self.scene.highest_top(within=1.3))
        return self._clear[1]

    # ------------------------------------------------------------------ internals

    def _ompl(
        self, start: np.ndarray, goals: list[np.ndarray], attempt: int
    ) -> tuple[np.ndarray | None, int]:
        o = self.options
        si = self._si
        # The samples of this plan depend on this planner's plans before it, not on
        # what else the process planned (see ompl_bridge.reseed).
        self._ompl_plans += 1
        reseed(PROCESS_SEED + 2 * self._ompl_plans + (self.side == "right"))
        pdef = ob.ProblemDefinition(si)
        pdef.addStartState(self._state(start))
        goal = ob.GoalStates(si)
        for g in goals:
            goal.addState(self._state(g))
        pdef.setGoal(goal)
        planner = PLANNERS[o.planner](si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        checker = self._dense.checker
        budget = checker.checks + o.planning_checks
        status = planner.solve(
            ob.plannerOrTerminationCondition(
                ob.PlannerTerminationCondition(lambda: checker.checks >= budget),
                ob.timedPlannerTerminationCondition(o.planning_time),
            )
        )
        if not pdef.hasExactSolution():
            log.info(
                "%s: %s attempt %d: %s (%d collision checks)", self.side, o.planner, attempt,
                status, checker.checks - budget + o.planning_checks,
            )  # fmt: skip
            return None, -1
        path = pdef.getSolutionPath()
        if o.simplify:
            og.PathSimplifier(si).simplify(path, work_budget(o.simplify_rounds))
        q = np.array([[st[k] for k in range(7)] for st in path.getStates()])
        end = q[-1]
        index = int(np.argmin([np.linalg.norm(end - g) for g in goals]))
        q[-1] = goals[index]
        return q, index

    def _state(self, q: np.ndarray) -> ob.State:
        """An OMPL state holding joint values ``q``."""
        st = self._si.allocState()
        for k in range(7):
            st[k] = float(q[k])
        return st

    def _arm(self, q: FloatArray, what: str) -> np.ndarray:
        a = np.asarray(q, dtype=float).reshape(-1)
        if a.shape != (7,) or not np.all(np.isfinite(a)):
            raise ConfigurationError(f"{self.side} arm {what}: expected 7 finite joint values")
        # A start read from the robot may lie a little past a limit (a joint pushed
        # against its stop, encoder noise); it is clipped. A goal must be inside.
        tol = START_LIMIT_TOLERANCE if what == "start" else 1e-6
        if np.any(a < self.lower - tol) or np.any(a > self.upper + tol):
            bad = [
                f"{self.joints[i]} ({a[i]:.3f} not in [{self.lower[i]:.3f}, {self.upper[i]:.3f}])"
                for i in range(7)
                if not self.lower[i] - tol <= a[i] <= self.upper[i] + tol
            ]
            raise ConfigurationError(
                f"{self.side} arm {what} is outside the joint limits: {', '.join(bad)}"
            )
        return np.clip(a, self.lower, self.upper)


_VIA_IK = IKOptions(max_attempts=10)
START_LIMIT_TOLERANCE = 0.05  # rad a start may lie past a joint limit (then clipped)
LIFT_SHORTCUT_STEPS = 20  # OMPL partial-shortcut attempts on a tabletop detour


def _prepend(prefix: np.ndarray | None, path: np.ndarray) -> np.ndarray:
    """``path`` starting from the real start when the planning start was repaired."""
    return path if prefix is None else np.vstack([prefix[None], path])


def _pairs(pairs: list[tuple[str, str]]) -> str:
    if not pairs:
        return "no pair reported"
    shown = ", ".join(f"{a} with {b}" for a, b in pairs[:3])
    return shown + (f" and {len(pairs) - 3} more" if len(pairs) > 3 else "")
