"""Trajectory start latency through ROS, against the direct (in-process) backend.

For each of ``n`` short moves: the wall time from ``follow()`` to the robot accepting
the goal, and to the first joint state that shows the arm moving. The baseline is the
same moves on the simulated backend in this process, where ``follow()`` returns with
the motion already under way (its robot time to motion is the control tick).
"""

from __future__ import annotations

import contextlib
import os
import statistics
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from rapidbaxter.robot import JointTrajectory, Robot, SimRobot

MOVING = 0.01  # rad/s: a joint velocity that shows the arm has started


@contextlib.contextmanager
def master() -> Iterator[str]:
    """The ROS master of ``ROS_MASTER_URI`` if one answers, else a roscore of our own."""
    from rapidbaxter.robot.ros.launch import Roscore, master_up

    uri = os.environ.get("ROS_MASTER_URI")
    if uri and master_up(uri):
        os.environ.setdefault("ROS_IP", "127.0.0.1")
        yield uri
        return
    core = Roscore()
    try:
        yield core.uri
    finally:
        core.stop()


def _moves(robot: Robot, n: int) -> dict[str, list[float]]:
    arm = robot.left
    accept, motion = [], []
    for i in range(n):
        q = arm.joint_positions + np.array([0.08 if i % 2 == 0 else -0.08, 0, 0, 0, 0, 0, 0])
        traj = JointTrajectory.from_arrays(arm.joint_names, q[None], np.array([0.6]))
        t0, c0 = time.perf_counter(), robot.clock.now()
        handle = arm.follow(traj)
        accept.append(time.perf_counter() - t0)
        robot.clock.wait_until(lambda: np.abs(arm.joint_velocities).max() > MOVING, 2.0)
        motion.append(robot.clock.now() - c0 if isinstance(robot, SimRobot)
                      else time.perf_counter() - t0)  # fmt: skip
        handle.wait(timeout=5.0)
        robot.clock.sleep(0.2)
    return {"accepted": accept, "moving": motion}


def _summary(values: list[float]) -> dict[str, float]:
    ms = [v * 1000 for v in values]
    return {"median_ms": round(statistics.median(ms), 2), "max_ms": round(max(ms), 2)}


def run(n: int = 20) -> dict[str, Any]:
    from rapidbaxter.robot.ros.backend import RosRobot
    from rapidbaxter.robot.ros.launch import SimServerProcess

    sim = SimRobot("rainbow", seed=0)
    try:
        direct = _moves(sim, n)
    finally:
        sim.close()
    with SimServerProcess("rainbow", seed=0):
        ros = RosRobot("rainbow")
        try:
            through = _moves(ros, n)
        finally:
            ros.close()
    return {
        "moves": n,
        "ros": {k: _summary(v) for k, v in through.items()},
        "direct": {
            "follow_call": _summary(direct["accepted"]),
            "moving_robot_time": _summary(direct["moving"]),
        },
    }
