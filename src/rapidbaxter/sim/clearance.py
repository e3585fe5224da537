"""The referee's measure of how near the two arms come to each other.

A contact between the arms is in the contact audit; this is the margin before one:
the smallest distance between any geom of one arm and any geom of the other
(MuJoCo's own geometry, ``mj_geomDistance``), checked every few steps over the run.
Geoms whose bounding spheres are further apart than ``cutoff`` are not measured, so
the figure is exact below ``cutoff`` and "at least ``cutoff``" above it.
"""

from __future__ import annotations

import mujoco
import numpy as np

CUTOFF = 0.10  # m


class ArmClearance:
    """Tracks the smallest distance between the arms (see the module).

    Attributes:
        min_distance: m, the smallest seen (``cutoff`` when never nearer).
        when: robot time of it (None when never nearer than ``cutoff``).
        bodies: the two bodies nearest then.
    """

    def __init__(
        self, model: mujoco.MjModel, arm_bodies: dict[str, set[int]], cutoff: float = CUTOFF
    ) -> None:
        self.model = model
        self.cutoff = cutoff
        collidable = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        left, right = (
            np.flatnonzero(np.isin(model.geom_bodyid, list(arm_bodies[s])) & collidable)
            for s in ("left", "right")
        )
        self._left, self._right = left, right
        self._reach = model.geom_rbound[left][:, None] + model.geom_rbound[right][None, :]
        self.min_distance = cutoff
        self.when: float | None = None
        self.bodies: tuple[str, str] | None = None

    def update(self, data: mujoco.MjData) -> None:
        pl, pr = data.geom_xpos[self._left], data.geom_xpos[self._right]
        gap = np.linalg.norm(pl[:, None, :] - pr[None, :, :], axis=-1) - self._reach
        near = np.argwhere(gap < self.min_distance)
        if not len(near):
            return
        m = self.model
        for i, j in near:
            g1, g2 = int(self._left[i]), int(self._right[j])
            d = float(mujoco.mj_geomDistance(m, data, g1, g2, self.min_distance, None))
            if d < self.min_distance:
                self.min_distance = d
                self.when = float(data.time)
                self.bodies = (
                    mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g1])),
                    mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g2])),
                )

    def reset(self) -> None:
        """Forget the minimum so far (to measure one part of a run)."""
        self.min_distance, self.when, self.bodies = self.cutoff, None, None

    def summary(self) -> dict[str, object]:
        return {
            "min_arm_distance_m": round(self.min_distance, 4),
            "at": None if self.when is None else round(self.when, 3),
            "bodies": list(self.bodies) if self.bodies else None,
        }
