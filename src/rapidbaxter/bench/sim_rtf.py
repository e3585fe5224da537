"""``rapidbaxter bench sim``: the simulation's real-time factor.

Three runs of the same seeded episode (both arms sweeping between the untucked
pose and a reach over the table): physics only — the baseline — then with both hand
cameras rendering at 10 Hz through the robot interface, and the bare MuJoCo step
of the same model without controllers or audit (what the framework costs).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from rapidbaxter.model import SIDES, named_pose
from rapidbaxter.robot import CameraFrame, JointTrajectory, SimRobot


def _sweep(robot: SimRobot, seconds: float) -> None:
    """Both arms move back and forth for ``seconds`` of sim time."""
    end = robot.clock.now() + seconds
    home = {s: np.array(named_pose(robot.sim.desc, "untucked", s)) for s in SIDES}
    flip = 1.0
    while robot.clock.now() < end:
        handles = []
        for s in SIDES:
            arm = robot.arm(s)
            goal = home[s] + flip * np.array([0.25, 0.15, 0.0, -0.3, 0.0, 0.3, 0.5])
            traj = JointTrajectory.from_arrays(
                arm.joint_names,
                goal[None],
                times=np.array([1.5]),
                velocities=np.zeros((1, 7)),
                accelerations=np.zeros((1, 7)),
            )
            handles.append(arm.follow(traj))
        for h in handles:
            h.wait(timeout=3.0)
        flip = -flip


def _timed(robot: SimRobot, seconds: float) -> tuple[float, float]:
    """(real-time factor, simulated seconds) of a sweep of at least ``seconds``."""
    t0, s0 = time.perf_counter(), robot.clock.now()
    _sweep(robot, seconds)
    simulated = robot.clock.now() - s0
    return simulated / (time.perf_counter() - t0), simulated


def run(seconds: float = 10.0, scenario: str = "rainbow", seed: int = 0) -> dict[str, Any]:
    robot = SimRobot(scenario, seed=seed)
    _sweep(robot, 1.0)  # warm-up (mesh cache, first steps)
    physics, physics_seconds = _timed(robot, seconds)
    robot.close()

    robot = SimRobot(scenario, seed=seed)
    frames = {"left": 0, "right": 0}

    def counter(side: str) -> Callable[[CameraFrame], None]:
        def count(_: CameraFrame) -> None:
            frames[side] += 1

        return count

    subs = [robot.arm(s).camera.subscribe(counter(s)) for s in SIDES]
    _sweep(robot, 1.0)
    frames.update(left=0, right=0)
    with_cameras, camera_seconds = _timed(robot, seconds)
    for sub in subs:
        sub.cancel()
    intr = robot.left.camera.intrinsics
    model, data = robot.sim.model, mujoco.MjData(robot.sim.model)
    robot.close()

    n = int(seconds / model.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    bare = seconds / (time.perf_counter() - t0)
    return {
        "physics_rtf": round(physics, 3),
        "rtf_with_cameras": round(with_cameras, 3),
        "bare_mujoco_rtf": round(bare, 3),
        "camera_frames": frames,
        "camera_size": [intr.width, intr.height],
        "sim_seconds": {
            "physics": round(physics_seconds, 3),
            "with_cameras": round(camera_seconds, 3),
        },
        "timestep": model.opt.timestep,
        "scenario": scenario,
    }
