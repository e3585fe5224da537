"""What OMPL needs from us and we from it: the planners by name, the process-wide
seed that makes runs repeat, the validity and motion checks answered by the planning
scene, and a termination condition that counts work instead of wall time."""

from __future__ import annotations

import itertools
import weakref
from collections.abc import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

ou.setLogLevel(ou.LOG_ERROR)  # OMPL prints every planner run at INFO
# OMPL seeds each new generator (a planner's sampler, a path simplifier's) from one
# process-wide sequence. Set here, so a program's first run repeats; reseeded before
# each plan (:func:`reseed`), so that every run does, whatever ran before it in the
# process (another run, other tests).
PROCESS_SEED = 20260
ou.RNG.setSeed(PROCESS_SEED)


def reseed(seed: int) -> None:
    """Restart OMPL's process-wide seed sequence at ``seed`` (> 0): the generators it
    makes from now on draw the same numbers for the same seed. (OMPL warns that
    generators already exist; the new ones are what this is for.)"""
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(ou.LOG_ERROR)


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


class Validity(ob.StateValidityChecker):
    """OMPL's question "is this state valid?", answered by the planning scene."""

    def __init__(self, si: ob.SpaceInformation, is_free: Callable[[np.ndarray], bool]) -> None:
        super().__init__(si)
        # Weakly: OMPL holds this object from C++, where Python's collector cannot see a
        # cycle back to the planner (it would outlive the program and be reported leaked).
        self._is_free = weakref.WeakMethod(is_free)

    def isValid(self, state: ob.State) -> bool:  # noqa: N802 (OMPL's name)
        fn = self._is_free()
        return fn is not None and fn(np.array([state[i] for i in range(7)]))


class MotionCheck(ob.MotionValidator):
    """OMPL's question "is the motion s1 → s2 valid?", answered with the planner's
    reach-weighted steps (far fewer checks than a uniform joint-space resolution when
    the wrist moves most)."""

    def __init__(
        self, si: ob.SpaceInformation, segment_free: Callable[[np.ndarray, np.ndarray], bool]
    ) -> None:
        super().__init__(si)
        self._segment_free = weakref.WeakMethod(segment_free)

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802 (OMPL's name)
        fn = self._segment_free()
        a = np.array([s1[i] for i in range(7)])
        b = np.array([s2[i] for i in range(7)])
        return fn is not None and fn(a, b)


# Planners known to ask only "is s1 → s2 valid?" get the reach-weighted validator; the
# others (which also ask where a motion stops being valid) keep OMPL's own.
OWN_MOTION_VALIDATOR = {"RRTConnect", "RRT", "PRM", "PRMstar", "FMT", "BITstar"}
# m added to each joint's distal chain length: the hand, the fingers and a held piece.


def work_budget(n: int) -> ob.PlannerTerminationCondition:
    """A termination condition that holds from its ``n``-th check on."""
    count = itertools.count(1)
    return ob.PlannerTerminationCondition(lambda: next(count) > n)
