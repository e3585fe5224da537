"""``rapidbaxter calibrate``: measure the robot's kinematic calibration and write it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from rapidbaxter.cli._app import app, console, pairs


@app.command()
def calibrate(
    out: Annotated[Path, typer.Option(help="the calibration file to write (JSON)")],
    scenario: Annotated[
        str, typer.Option(help="the cell (scenario YAML or shipped name): its table is surveyed")
    ] = "perception",
    seed: Annotated[int, typer.Option(help="seed of the simulated robot and its pieces")] = 0,
    realism: Annotated[
        str | None, typer.Option(help="ideal, realistic or harsh (the simulated robot's)")
    ] = None,
    backend: Annotated[
        str, typer.Option(help="sim (in this process) or ros (a Baxter on ROS_MASTER_URI)")
    ] = "sim",
    markers: Annotated[int, typer.Option(min=1, help="markers to look at closely")] = 4,
) -> None:
    """Measure the arms' joint offsets and the hand cameras' mounts from views of the
    tagged pieces on the table (a bundle adjustment), and the table's height from the
    pieces' markers, and write them to OUT; give the file to `rapidbaxter demo
    --calibration OUT` (the robot then works on the table surveyed, not the one the
    cell file tells). Put a few pieces where both arms' cameras see them, lying on the
    table, and keep the table still while it runs (a minute or two)."""
    import numpy as np

    from rapidbaxter.errors import ConfigurationError
    from rapidbaxter.model import SIDES
    from rapidbaxter.perception.calibration import CalibrationOptions
    from rapidbaxter.perception.calibration_run import calibrate_robot
    from rapidbaxter.robot import Robot, SimRobot
    from rapidbaxter.scenario import load_scenario
    from rapidbaxter.tasks import table_area

    if backend not in ("sim", "ros"):
        raise ConfigurationError(f"--backend is sim or ros, not {backend!r}")
    cell = load_scenario(scenario, seed=seed)
    robot: Robot
    if backend == "ros":
        if realism is not None:
            raise ConfigurationError("--realism belongs to the simulator, not to --backend ros")
        from rapidbaxter.robot.ros.backend import RosRobot, check_master

        check_master()
        robot = RosRobot(cell, seed=seed)
    else:
        robot = SimRobot(cell, seed=seed, realism=realism)
    try:
        table = cell.table
        area = table_area((table.center_x, 0.0, table.top_z), table.work_area)
        with console.status("surveying the table, then looking at its markers…"):
            result = calibrate_robot(robot, area, CalibrationOptions(markers=markers))
    finally:
        robot.close()
    cal = result.calibration
    before, after = result.residual_px
    pairs("calibration", {
        "views": len(result.views), "views unreached": result.skipped,
        "markers": len(result.markers), "sightings dropped": result.dropped,
        "RMS before (px)": round(before, 2), "RMS after (px)": round(after, 2),
        "table top (mm)": f"{1000 * cal.table_top:.1f} surveyed, {1000 * table.top_z:.1f} told"
        if cal.table_top is not None else "not surveyed",
    })  # fmt: skip
    for side in SIDES:
        arm = robot.description.arm(side)
        offsets = {j: f"{cal.offset(j) * 1000:+.2f} mrad" for j in arm.joints}
        mount = cal.mount(arm.camera)
        if mount is not None:
            shift = " ".join(f"{v * 1000:+.1f}" for v in mount.position)
            turn = np.degrees(np.arccos(np.clip((np.trace(mount.rotation) - 1) / 2, -1, 1)))
            offsets[f"{arm.camera} mount"] = f"({shift}) mm, {turn:.2f}°"
        pairs(f"{side} arm", offsets)
    console.print(f"[green]wrote[/green] {cal.save(out)}")
