"""Head gestures built from what Baxter's head can do: pan, and nod.

Baxter cannot tilt or shrug (thesis §2.4.5). It nods for agreement, "shakes" by
panning left and right for refusal, and looks toward where an arm is about to move
so that a watcher knows what comes next (thesis §2.4.5, §7.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.model import BaxterDescription, Kinematics, load_description


@dataclass(frozen=True)
class HeadGeometry:
    """Where the head's pan axis is and how far it turns.

    Attributes:
        axis_xy: the pan axis's position in the robot's base frame (x ahead, y to the
            robot's left), m.
        lower, upper: pan limits, rad (positive turns to the robot's left).
    """

    axis_xy: tuple[float, float]
    lower: float
    upper: float

    @classmethod
    def from_description(cls, desc: BaxterDescription | None = None) -> HeadGeometry:
        if desc is None:
            return _baxter_head()
        joint = desc.joint(desc.head_pan)
        frame = Kinematics(desc).frame_pose(joint.child, {})
        return cls((float(frame.position[0]), float(frame.position[1])), joint.lower, joint.upper)

    def pan_toward(self, point: np.ndarray | tuple[float, float, float]) -> float:
        """The pan angle (rad, within the limits) that faces ``point`` (base frame, m)."""
        p = np.asarray(point, dtype=float).reshape(-1)
        if p.shape not in ((2,), (3,)) or not np.all(np.isfinite(p)):
            raise ConfigurationError(
                f"look_at needs a finite point (x, y[, z]) in the base frame, m; got {point!r}"
            )
        dx, dy = p[0] - self.axis_xy[0], p[1] - self.axis_xy[1]
        if math.hypot(dx, dy) < 1e-6:
            raise ConfigurationError(f"look_at point {p.tolist()} is on the head's pan axis")
        return float(np.clip(math.atan2(dy, dx), self.lower, self.upper))


@dataclass(frozen=True)
class ShakeOptions:
    """A head shake: pan ``amplitude`` to each side ``count`` times, then back.

    Attributes:
        amplitude: rad to each side of the current pan (0.3 rad ≈ 17° reads as a "no"
            without looking frantic).
        count: left-right swings.
        speed: pan speed, rad/s.
    """

    amplitude: float = 0.3
    count: int = 2
    speed: float = 1.5

    def angles(self, centre: float, lower: float, upper: float) -> list[float]:
        """Pan targets of the shake around ``centre``, kept inside the limits."""
        if self.amplitude <= 0 or self.count < 1 or self.speed <= 0:
            raise ConfigurationError(
                "a head shake needs amplitude > 0 rad, count ≥ 1 and speed > 0 rad/s"
            )
        # Near a limit, shift the centre so both sides of the shake stay visible.
        c = float(np.clip(centre, lower + self.amplitude, upper - self.amplitude))
        out: list[float] = []
        for _ in range(self.count):
            out += [c + self.amplitude, c - self.amplitude]
        return [*out, float(np.clip(centre, lower, upper))]


@lru_cache(maxsize=1)
def _baxter_head() -> HeadGeometry:
    return HeadGeometry.from_description(load_description())
