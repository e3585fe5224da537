"""Trajectory start latency through ROS, against the direct (in-process) backend.

For each of ``n`` short moves (0.08 rad of the shoulder in 0.6 s): the wall time from
``follow()`` to the robot accepting the goal, and the robot time from ``follow()`` to
the first joint state with the joint 0.5 mrad on its way. The baseline is the same
moves on the simulated backend in this process: its time to motion is the
controller's own (the interpolation's first steps), with no transport.
"""

from __future__ import annotations

import functools
import statistics
import time
from typing import Any

import numpy as np

from rapidbaxter.robot import Arm, JointTrajectory, Robot, SimRobot

MOVED = 0.0005  # rad: how far the moving joint goes before the arm counts as started


def _moves(robot: Robot, n: int) -> dict[str, list[float]]:
    arm = robot.left
    accept, motion = [], []
    for i in range(n):
        q0 = arm.joint_positions
        q = q0 + np.array([0.08 if i % 2 == 0 else -0.08, 0, 0, 0, 0, 0, 0])
        traj = JointTrajectory.from_arrays(arm.joint_names, q[None], np.array([0.6]))
        t0, c0 = time.perf_counter(), robot.clock.now()
        handle = arm.follow(traj)
        accept.append(time.perf_counter() - t0)
        robot.clock.wait_until(functools.partial(_moved, arm, float(q0[0])), 2.0)
        motion.append(robot.clock.now() - c0)
        handle.wait(timeout=5.0)
        robot.clock.sleep(0.3)
    return {"accepted": accept, "moving": motion}


def _moved(arm: Arm, start: float) -> bool:
    return abs(float(arm.joint_positions[0]) - start) > MOVED


def _summary(values: list[float]) -> dict[str, float]:
    ms = [v * 1000 for v in values]
    return {"median_ms": round(statistics.median(ms), 2), "max_ms": round(max(ms), 2)}


def run(n: int = 20, liveness_timeout: float | None = None) -> dict[str, Any]:
    from rapidbaxter.robot.ros.backend import LIVENESS_TIMEOUT, RosRobot
    from rapidbaxter.robot.ros.launch import SimServerProcess

    sim = SimRobot("rainbow", seed=0)
    try:
        direct = _moves(sim, n)
    finally:
        sim.close()
    with SimServerProcess("rainbow", seed=0):
        ros = RosRobot("rainbow", liveness_timeout=liveness_timeout or LIVENESS_TIMEOUT)
        try:
            through = _moves(ros, n)
        finally:
            ros.close()
    return {
        "moves": n,
        "ros": {k: _summary(v) for k, v in through.items()},
        "direct": {
            "follow_call": _summary(direct["accepted"]),
            "moving": _summary(direct["moving"]),
        },
    }
