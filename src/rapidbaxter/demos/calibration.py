"""Calibrating a simulated robot before it runs a demo, as a lab does before a fair."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rapidbaxter.perception.calibration_run import calibrate_robot
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario import Scenario
from rapidbaxter.tasks import table_area


def calibrate_twin(
    scenario: Scenario, seed: int, realism: str | None, path: Path
) -> tuple[Path, dict[str, Any]]:
    """Calibrate the robot of an episode — a twin of it: the same seed, so the same
    encoder and mount errors, on the same table and pieces (``rapidbaxter
    calibrate``) — and write the calibration to ``path``; with what it measured (views
    reached, the fit's RMS residual in px, robot s it took). The episode's own robot
    starts afresh, its clock at 0, and runs with ``DemoOptions(calibration=path)``."""
    robot = SimRobot(scenario, seed=seed, realism=realism)
    try:
        t0 = robot.clock.now()
        table = scenario.table
        result = calibrate_robot(
            robot, table_area((table.center_x, 0.0, table.top_z), table.work_area)
        )
        about = {
            "seed": seed,
            "views": len(result.views),
            "residual_px": round(result.residual_px[1], 3),
            "robot_s": round(robot.clock.now() - t0, 2),
        }
    finally:
        robot.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    return result.calibration.save(path), about
