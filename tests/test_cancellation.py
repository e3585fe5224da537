"""Cancelling a machine in the middle of a long action: the arm stops within 0.2 s of
robot time and the machine ends ``cancelled``; Ctrl-C during a demo does the same and
still writes the run's summary."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from rapidbaxter.manipulation import BoxPlace
from rapidbaxter.motion import MoveGroup
from rapidbaxter.robot import SimRobot
from rapidbaxter.tasks import CANCELLED, HELD, TARGET, StateMachineBuilder, TaskContext
from rapidbaxter.tasks.states import GraspState, PlaceState
from tests.helpers import scene_from_truth


def _cancel_in(stage: str) -> tuple[float, float, float, list]:
    """Run grasp → place, cancel while ``stage`` moves the arm; (robot time of the
    cancel, robot time the machine ended, arm speed 0.2 s after the cancel, history)."""
    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        scene, objs = scene_from_truth(robot)
        group = MoveGroup(robot, "right", scene)
        ctx = TaskContext(robot, moves={"right": group})
        ctx.blackboard.set(TARGET, objs[0])
        machine = (
            StateMachineBuilder("pick_place")
            .add("grasp", GraspState(), success="place", missed="failure", failure="failure")
            .add("place", PlaceState(BoxPlace.from_workcell(robot.workcell)),
                 success="success", dropped="failure", failure="failure")
            .initial("grasp")
            .build()
        )  # fmt: skip
        machine.start(ctx)
        deadline = time.monotonic() + 120
        while machine.current != stage or np.abs(robot.right.joint_velocities).max() < 0.1:
            assert time.monotonic() < deadline and machine.running, machine.history
            time.sleep(0.002)
        t_cancel = robot.clock.now()
        machine.cancel()
        assert machine.join(60) == CANCELLED
        t_end = robot.clock.now()
        robot.clock.sleep(max(0.0, t_cancel + 0.2 - t_end))
        speed = float(np.abs(robot.right.joint_velocities).max())
        if stage == "place":
            assert HELD in ctx.blackboard  # it still holds the piece: nothing half-done hidden
        return t_cancel, t_end, speed, machine.history
    finally:
        robot.close()


@pytest.mark.parametrize("stage", ["grasp", "place"])
def test_cancelling_stops_the_arm_in_the_middle_of_a_pick_or_a_place(stage):
    t_cancel, t_end, speed, history = _cancel_in(stage)
    assert t_end - t_cancel < 0.2, "the machine ended promptly, in robot time"
    assert speed < 0.05, "the arm had stopped 0.2 s after the cancel"
    last = history[-1]
    assert (last.source, last.outcome) == (stage, CANCELLED)


@pytest.mark.slow
def test_ctrl_c_during_a_demo_stops_the_robot_writes_the_summary_and_exits_130(tmp_path):
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "rapidbaxter.cli", "demo", "rainbow", "--pieces", "1",
         "--no-video", "--out", str(tmp_path)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        # As a terminal's foreground program: a test run started in the background by
        # a shell ignores SIGINT, and its children would inherit that.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    events = tmp_path / "events.jsonl"
    deadline = time.monotonic() + 300
    while not (events.exists() and '"Picking the' in events.read_text()):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "cancelled" and summary["interrupted"] is True
    # The piece, not sorted, with its marker (the campaign tells the pieces the demo named).
    [left] = summary["unsorted"]
    assert isinstance(left["marker"], int) and left["piece"].endswith(f"_{left['marker']}")
    assert "leaked" not in err and "Traceback" not in err, err
