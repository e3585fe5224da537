"""How the true workcell differs from the one the robot is told (a scenario is a
measurement), and moving a built workcell to where it truly is."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from rapidbaxter.model import BaxterDescription, Kinematics
from rapidbaxter.model.reach import TopDownReach, top_down_rotation
from rapidbaxter.scenario import BOX_WALL, Scenario
from rapidbaxter.scenario.fixed import box_body_name
from rapidbaxter.scenario.realism import RealismProfile

if TYPE_CHECKING:
    from rapidbaxter.sim.workcell import WorkcellLayout


@dataclass(frozen=True)
class WorkcellError:
    """How the true workcell differs from the scenario the robot is told: a scenario
    is a measurement. A lab measures its cell with the robot (the gripper jogged onto
    the table and onto each box's rim, its endpoint pose read off), so what it tells
    the robot carries the robot's own kinematic error there, plus the realism
    profile's ``table_height_error`` and ``box_position_error`` for the touching.
    Pieces, strip and boxes lie on the true table.

    Attributes:
        table_dz: true table height minus the told one, m.
        box_offsets: per box body, its true (x, y) minus the told one, m.
    """

    table_dz: float = 0.0
    box_offsets: dict[str, tuple[float, float]] = field(default_factory=dict)

    @classmethod
    def draw(
        cls,
        scenario: Scenario,
        realism: RealismProfile,
        rng: np.random.Generator,
        reported_minus_true: Callable[[np.ndarray], np.ndarray],
    ) -> WorkcellError:
        """``reported_minus_true(point)``: how far from ``point`` the robot's reported
        kinematics put its gripper when the gripper truly is at ``point``."""
        touch = reported_minus_true(np.array(scenario.table_to_base(0.0, 0.0)))
        dz = -float(touch[2] + rng.normal(0.0, realism.table_height_error))
        offsets = {}
        for i, b in enumerate(scenario.boxes):
            rim = np.array(scenario.table_to_base(b.x, b.y, b.size[2] + BOX_WALL))
            err = reported_minus_true(rim)[:2] + rng.normal(0.0, realism.box_position_error, 2)
            offsets[box_body_name(i, b.color)] = (-float(err[0]), -float(err[1]))
        return cls(dz, offsets)

    def offset_of(self, body: str) -> tuple[float, float, float]:
        """How far ``body`` of the static workcell truly is from where it is told, m."""
        dx, dy = self.box_offsets.get(body, (0.0, 0.0))
        return (dx, dy, self.table_dz)

    def summary(self) -> dict[str, object]:
        """For JSON (the sim-server's ground truth), in m."""
        return {"table_dz": self.table_dz, "box_offsets": {k: list(v) for k, v in self.box_offsets.items()}}  # fmt: skip

    @classmethod
    def from_summary(cls, data: dict[str, object]) -> WorkcellError:
        offsets = data.get("box_offsets", {})
        assert isinstance(offsets, dict)
        dz = data.get("table_dz", 0.0)
        assert isinstance(dz, float | int)
        return cls(float(dz), {k: (float(v[0]), float(v[1])) for k, v in offsets.items()})


def apply_workcell_error(spec: mujoco.MjSpec, layout: WorkcellLayout, error: WorkcellError) -> None:
    """Move the table (with what is drawn on it), the pieces, boxes and obstacles of a
    built workcell to where they truly are."""
    for name in (*layout.static_env_bodies, *layout.pieces):
        body = spec.body(name)
        body.pos = (np.asarray(body.pos) + np.asarray(error.offset_of(name))).tolist()


def touch_error(
    desc: BaxterDescription, encoder_bias: dict[str, np.ndarray]
) -> Callable[[np.ndarray], np.ndarray]:
    """How a lab touching a point with the gripper misplaces it: where the reported
    joint angles put the gripper, less where it truly is, with the gripper truly
    pointing down at the point (by the arm on its side)."""

    def reported_minus_true(point: np.ndarray) -> np.ndarray:
        side = "left" if point[1] >= 0 else "right"
        if not np.any(encoder_bias[side]):
            return np.zeros(3)  # a calibrated arm: no kinematic error (and no IK at start-up)
        q = TopDownReach(desc, side).solve(point, top_down_rotation(0.0))
        if q is None:  # out of reach from above: no touch, no kinematic error added
            return np.zeros(3)
        arm = desc.arm(side)
        kin = Kinematics(desc)
        reported = kin.frame_pose(
            arm.ee_link, dict(zip(arm.joints, q + encoder_bias[side], strict=True))
        )
        true = kin.frame_pose(arm.ee_link, dict(zip(arm.joints, q, strict=True)))
        return reported.position - true.position

    return reported_minus_true
