"""Goals for a pose: distinct IK solutions, collision-free ones first."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from rapidbaxter.errors import NoIKSolution
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.motion.ik import ArmIK, IKOptions

MAX_GOAL_STARTS = 150  # random IK starts at most when looking for a free goal posture


def ik_goals(
    arm_ik: ArmIK,
    is_free: Callable[[FloatArray], bool],
    pose: Pose,
    seed: FloatArray,
    ik: IKOptions,
    wanted: int,
    rng: np.random.Generator,
) -> list[FloatArray]:
    """Distinct IK solutions for ``pose``, the ones ``is_free`` accepts first: from
    ``seed``, then from random starts until ``wanted`` free ones are found (after twelve
    starts per wanted goal it settles for fewer; with none free it keeps going up to
    :data:`MAX_GOAL_STARTS`: near an obstacle few arm postures fit). Raises
    :class:`NoIKSolution` if there is no solution at all."""
    free: list[FloatArray] = []
    blocked: list[FloatArray] = []
    lo, hi = arm_ik.lower, arm_ik.upper
    error: NoIKSolution | None = None
    # After the first solve, one attempt from each random start and no restarts:
    # restarts from the IK's seed library would find the same solution every time.
    single = replace(ik, max_attempts=1)
    for k in range(1 + MAX_GOAL_STARTS):
        if len(free) >= wanted or (free and k > 12 * wanted):
            break
        start = seed if k == 0 else rng.uniform(lo, hi)
        try:
            q = arm_ik.solve(pose, start, ik if k == 0 else single, rng)
        except NoIKSolution as exc:
            if k == 0:
                error = exc
            continue
        if any(float(np.max(np.abs(q - g))) < 0.1 for g in (*free, *blocked)):
            continue
        (free if is_free(q) else blocked).append(q)
    if not free and not blocked:
        raise error or NoIKSolution(f"{arm_ik.side} arm: no IK solution for {pose}")
    return [*free, *blocked]
