"""Dense collision checks of one arm's joint paths, for a planner: no point of the arm
moves more than ``check_step`` between two checked configurations."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin

from rapidbaxter.motion.scene import PlanningScene

REACH_MARGIN = 0.12
"""m of margin added to each joint's reach."""


class DenseCheck:
    """``side``'s arm checked in ``scene``, the rest of the robot as the scene has it
    at :meth:`begin` (call it with the scene held unchanged, before a run of checks).

    Not thread-safe: one per thread (each gets its own collision data from the scene).
    """

    def __init__(self, scene: PlanningScene, side: str, check_step: float) -> None:
        self.scene, self.side, self.check_step = scene, side, check_step
        self.reach = distal_reach(scene, side) + REACH_MARGIN
        """Per joint, m a point of the arm moves at most per rad of that joint."""
        self.index = scene.state.arm_index[side]
        self.full: np.ndarray | None = None
        self.checker = scene.checker(side)

    def begin(self) -> None:
        """Take this thread's checker and the robot's configuration as the scene has them."""
        self.checker = self.scene.checker(self.side)
        self.full = self.scene.configuration()

    def config(self, q: np.ndarray) -> np.ndarray:
        assert self.full is not None
        full = self.full.copy()
        full[self.index] = q
        return full

    def is_free(self, q: np.ndarray) -> bool:
        full = self.full
        assert full is not None
        full[self.index] = q
        return self.checker.is_free(full)

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The segment a → b checked in ``check_step`` steps, middle first (a blocked
        segment fails fast); ``a`` is taken as checked."""
        n = int(np.ceil(float(np.abs(b - a) @ self.reach) / self.check_step))
        if n <= 2:
            return all(self.is_free(a + (b - a) * (k / n)) for k in range(n, 0, -1))
        t = np.array(bisection_order(n)) / n
        assert self.full is not None
        Q = np.repeat(self.full[:, None], len(t), axis=1)
        Q[self.index, :] = a[:, None] + np.outer(b - a, t)
        return self.checker.all_free(Q)

    def path_free(self, path: np.ndarray) -> bool:
        if not self.is_free(path[0]):
            return False
        return all(self.segment_free(a, b) for a, b in itertools.pairwise(path))

    def shortcut(self, path: np.ndarray) -> np.ndarray:
        """Greedy shortcutting: from each vertex, jump to the farthest visible one."""
        out = [path[0]]
        i = 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not self.segment_free(path[i], path[j]):
                j -= 1
            out.append(path[j])
            i = j
        return np.array(out)


def distal_reach(scene: PlanningScene, side: str) -> np.ndarray:
    """Per arm joint, an upper bound of how far from it the arm's chain reaches: the
    summed lengths of the links after it (from the URDF joint origins), m. A joint
    change of d rad then moves no chain point more than d times this."""
    model = scene.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    arm = scene.desc.arm(side)
    o = [data.oMi[model.getJointId(j)].translation for j in arm.joints]
    o.append(data.oMf[model.getFrameId(arm.ee_link)].translation)
    seg = [float(np.linalg.norm(o[k + 1] - o[k])) for k in range(len(arm.joints))]
    return np.array([sum(seg[i:]) for i in range(len(seg))])


def bisection_order(n: int) -> list[int]:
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
