"""The sim-server's ground truth (the referee) as the ROS backend reads it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from rapidbaxter.geometry import Pose

if TYPE_CHECKING:
    from rapidbaxter.sim.workcell_error import WorkcellError


class GroundTruth:
    """What the sim-server says is true (``/rapidbaxter/sim/ground_truth``): for scoring
    runs through ROS against the simulator, as the simulated backend's ``robot.sim``."""

    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data

    def piece_poses(self) -> dict[str, Pose]:
        return {
            n: Pose(np.array(p["position"]), np.array(p["quaternion"]))
            for n, p in self.data["pieces"].items()
        }

    def piece_colours(self) -> dict[str, str]:
        return {n: p["colour"] for n, p in self.data["pieces"].items()}

    @property
    def disallowed_contacts(self) -> list[dict[str, Any]]:
        return list(self.data["disallowed_contacts"])

    @property
    def disturbances(self) -> list[dict[str, Any]]:
        return list(self.data["disturbances"])

    @property
    def workcell_error(self) -> WorkcellError:
        from rapidbaxter.sim.workcell_error import WorkcellError

        return WorkcellError.from_summary(self.data.get("workcell_error", {}))

    @property
    def false_reports(self) -> int:
        return int(self.data["false_reports"])

    @property
    def min_arm_distance(self) -> float:
        """m; the smallest distance between the two arms so far."""
        return float(self.data.get("arm_clearance", {}).get("min_arm_distance_m", -1.0))
