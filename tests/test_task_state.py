"""Robot states: the context, cancelling a moving arm, failures on the face, the example."""

import time

import numpy as np
import pytest

from rapidbaxter.errors import RobotFailure
from rapidbaxter.robot import ActionStatus, JointTrajectory, SimRobot
from rapidbaxter.tasks import CANCELLED, StateMachineBuilder, TaskContext, TaskState
from tests.helpers import one_piece_scenario


@pytest.fixture(scope="module")
def robot():
    r = SimRobot(one_piece_scenario(), realism="ideal")
    yield r
    r.close()


class SlowSwing(TaskState):
    """Swings the left arm's shoulder over 8 s of robot time."""

    def __init__(self):
        super().__init__()
        self.handle_result = None
        self.exited_at = None

    def handle(self, ctx):
        arm = ctx.robot.left
        q = arm.joint_positions.copy()
        q[0] += 0.6
        traj = JointTrajectory.from_arrays(
            arm.joint_names,
            q[None],
            times=np.array([8.0]),
            velocities=np.zeros((1, 7)),
            accelerations=np.zeros((1, 7)),
        )
        self.handle_result = arm.follow(traj)
        self.wait(self.handle_result, timeout=20)
        return "success"

    def exit(self, ctx):
        super().exit(ctx)
        self.exited_at = ctx.robot.clock.now()


def test_cancel_from_another_thread_stops_the_arm_promptly(robot):
    swing = SlowSwing()
    machine = (
        StateMachineBuilder("swing")
        .add("swing", swing, success="success", failure="failure")
        .initial("swing")
        .build()
    )
    ctx = TaskContext(robot)
    start = robot.clock.now()
    machine.start(ctx)
    deadline = time.monotonic() + 60
    while np.abs(robot.left.joint_velocities).max() < 0.02:  # wait until it moves
        assert time.monotonic() < deadline and machine.running
        time.sleep(0.005)
    machine.cancel()
    assert machine.join(60) == CANCELLED
    assert swing.handle_result.result.status is ActionStatus.CANCELLED
    assert swing.exited_at is not None and swing.exited_at - start < 7.0  # before the goal
    robot.clock.sleep(1.0)
    assert np.abs(robot.left.joint_velocities).max() < 0.01  # holding still
    record = machine.history[-1]
    assert (record.source, record.outcome, record.target) == ("swing", CANCELLED, CANCELLED)
    assert record.time == pytest.approx(swing.exited_at, abs=0.05)  # robot time


def test_a_robot_failure_shows_on_the_face_and_takes_the_failure_transition(robot):
    class Grasp(TaskState):
        def handle(self, ctx):
            raise RobotFailure("missed the grasp: the gripper closed on nothing")

    ctx = TaskContext(robot)
    machine = (
        StateMachineBuilder()
        .add("grasp", Grasp(), success="success", failure="failure")
        .initial("grasp")
        .build()
    )
    assert machine.run(ctx) == "failure"
    assert ctx.face.current.face == "confused"
    assert "missed the grasp" in ctx.face.current.text


def test_the_task_log_tallies_grasps_misses_retries_and_places():
    from rapidbaxter.tasks import TaskLog

    log = TaskLog()
    heard = []
    log.subscribe(heard.append)
    for t, (marker, result) in enumerate(
        [(1, "missed"), (1, "missed"), (1, "success"), (2, "failure"), (3, "success")]
    ):
        log.record(float(t), "grasp", marker=marker, result=result, stage_retries=t % 2)
    log.record(5.0, "place", marker=1, result="success")
    log.record(6.0, "skip", marker=2)
    tally = log.tally()
    assert (tally.grasps, tally.missed, tally.failed) == (5, 2, 1)
    assert tally.max_retries == 2  # piece 1 took two misses before its grasp
    assert tally.stage_retries == 2
    assert (tally.placed, tally.skipped) == (1, 1)
    assert tally.reliability == pytest.approx(2 / 5)
    assert [e.time for e in heard] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert log.events("skip")[0].data == {"marker": 2}
