"""The ROS backend end to end (demo → ROS backend → roscore → sim-server → MuJoCo),
and how it fails: no master, no ROS, a robot that vanishes mid-trajectory, a
trajectory the robot rejects, a robot clock that disagrees with ours."""

import os
import subprocess
import sys

import numpy as np
import pytest

from rapidbaxter.errors import (
    ClockUntrusted,
    ConfigurationError,
    RobotConnectionLost,
    RobotUnreachable,
    TrajectoryError,
)
from rapidbaxter.robot import JointTrajectory
from rapidbaxter.tasks import State, StateMachineBuilder

# The tests that start processes of their own (a sim-server, Chromium, a local Ray) run
# on one xdist worker, one after another (``--dist loadgroup``): two at once on a
# two-core machine starved a sim-server for 25 s (CI at c168f54).
pytestmark = [
    pytest.mark.slow,
    pytest.mark.usefixtures("ros_installed"),
    pytest.mark.xdist_group("processes"),
]


def _connect(**server):
    from rapidbaxter.robot.ros.backend import RosRobot
    from rapidbaxter.robot.ros.launch import SimServerProcess

    srv = SimServerProcess("rainbow", **server)
    try:
        # 10 s, not Baxter's 2 s: a shared CI machine can starve the sim-server that
        # long; the tests that kill it wait 30 s for the loss to be noticed.
        return srv, RosRobot("rainbow", liveness_timeout=10.0)
    except BaseException:
        srv.stop()
        raise


def _long_move(arm, seconds=6.0):
    q = arm.joint_positions + np.array([0.6, 0, 0, 0, 0, 0, 0])
    return JointTrajectory.from_arrays(arm.joint_names, q[None], np.array([seconds]))


def test_no_master_is_one_clear_line(tmp_path):
    from rapidbaxter.robot.ros.launch import free_port

    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    p = subprocess.run(
        [sys.executable, "-m", "rapidbaxter.cli", "demo", "rainbow", "--backend", "ros",
         "--out", str(tmp_path)],
        env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 2
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "error" in lines[0] and "ROS_MASTER_URI" in lines[0], p.stderr


def test_without_ros_one_line_names_the_packages(monkeypatch):
    from rapidbaxter.robot.ros import env

    def missing():
        raise ModuleNotFoundError("No module named 'rospy'", name="rospy")

    monkeypatch.setattr(env, "_import", missing)
    with pytest.raises(env.RosUnavailable) as err:
        env.import_ros()
    message = str(err.value)
    assert "\n" not in message and "apt-get install" in message
    assert "python3-rospy" in message and "ros-core" in message


def test_rainbow_demo_sorts_its_piece_through_ros(ros_master, tmp_path):
    from rapidbaxter.demos import DemoOptions, run_demo
    from rapidbaxter.robot.ros.launch import SimServerProcess

    # A busy CI machine may starve the sim-server for seconds (as _connect allows).
    options = DemoOptions(
        "rainbow", seed=2, pieces=1, backend="ros", out=tmp_path, liveness_timeout=10.0
    )
    with SimServerProcess("rainbow", seed=2, pieces=1):
        r = run_demo(options)
    assert r.outcome == "success" and r.backend == "ros", r.error
    assert r.pieces_sorted == r.pieces_total == 1, r.unsorted
    assert r.disallowed_contacts == 0, r.contacts


def test_the_robot_through_ros_is_watched_live_as_is_the_sim_server(ros_master, tmp_path, caplog):
    """``demo --view --backend ros``'s view: the robot as it reports itself, the pieces
    as the sim-server's ground truth has them, nothing to pause, and the recording. And
    ``sim-server --view``: the served robot watched on the server's own page."""
    import time
    import urllib.request

    from rapidbaxter.demos.referee import pieces_truth
    from rapidbaxter.robot.ros.launch import free_port
    from rapidbaxter.scenario import load_scenario
    from rapidbaxter.view import LiveView, ViewOptions
    from rapidbaxter.view.frames import FrameSource, Recorder, load_recording

    server_port = free_port()
    srv, robot = _connect(view_port=server_port)
    source = FrameSource(robot, pieces_truth(robot), robot.clock.now())
    recorder = Recorder(source, tmp_path, robot.workcell, "digraph {}")
    view = LiveView(robot, ViewOptions(port=free_port()), source=source)
    try:
        assert f"live view: http://127.0.0.1:{server_port}" in srv.output()
        for url in (view.url, f"http://127.0.0.1:{server_port}"):  # ours, the server's
            with urllib.request.urlopen(url, timeout=30) as page:
                assert page.status == 200 and b"<html" in page.read().lower()
        assert view.controls is not None and view.controls.sim is None  # nothing to pause
        assert robot.left.follow(_long_move(robot.left, 1.5)).wait(timeout=30).ok
        time.sleep(1.0)  # a few updates of both views after the move
        assert view.ticks > 0
        assert not [m for m in caplog.messages if "live view" in m and "failed" in m]
        assert srv.running and "update failed" not in srv.output()
    finally:
        view.close()
        recorder.close()
        source.close()
        robot.close()
        srv.stop()
    run = load_recording(tmp_path)
    first, last = run.frames[0], run.frames[-1]
    assert abs(last.joints["left_s0"] - first.joints["left_s0"]) > 0.5  # the move, as reported
    pieces = load_scenario("rainbow").pieces  # the sim-server's, from its ground truth:
    assert len(last.truth) == len(pieces) > 0


def test_server_killed_mid_trajectory_is_a_clear_error(ros_master):
    srv, robot = _connect()
    try:
        handle = robot.left.follow(_long_move(robot.left))
        robot.clock.sleep(0.5)
        srv.kill()
        with pytest.raises(RobotConnectionLost, match="no joint states"):
            handle.wait(timeout=30.0)  # raised long before this timeout
        with pytest.raises(RobotConnectionLost):
            robot.right.gripper.close()
    finally:
        robot.close()
        srv.stop()


class _Reach(State):
    def handle(self, ctx):
        arm = ctx.left
        arm.follow(_long_move(arm)).wait(timeout=30.0)
        return "success"


def test_a_machine_leaves_through_failure_when_the_robot_vanishes(ros_master):
    srv, robot = _connect()
    machine = (
        StateMachineBuilder("reach")
        .add("reach", _Reach(), success="success", failure="reach")  # a retry loop
        .initial("reach")
        .build()
    )
    try:
        machine.start(robot)
        robot.clock.sleep(0.5)
        srv.kill()
        assert machine.join(timeout=30.0) == "failure"
        assert isinstance(machine.fatal_error, RobotConnectionLost)
    finally:
        robot.close()
        srv.stop()


def test_a_trajectory_the_robot_rejects_is_a_trajectory_error(ros_master):
    srv, robot = _connect()
    try:
        # Past the backend's own checks (a robot whose joints differ from our model):
        # the server's INVALID_JOINTS comes back as the same typed error.
        goal = robot.control.FollowJointTrajectoryGoal()
        goal.trajectory.joint_names = ["left_s0", "left_s1"]
        with pytest.raises(TrajectoryError, match=r"rejected.*joints are"):
            robot.left._send(goal)
        robot._enable.publish(robot._std.Bool(False))  # disabled: the server rejects goals
        robot.clock.wait_until(lambda: not robot._assembly.enabled, 5.0)
        with pytest.raises(TrajectoryError, match=r"rejected.*disabled"):
            robot.left.follow(_long_move(robot.left, 2.0))
    finally:
        robot.close()
        srv.stop()


def test_an_unsynchronised_robot_clock_refuses_to_move(ros_master):
    srv, robot = _connect(stamp_offset=-3.0)  # the robot's stamps are 3 s behind ours
    try:
        with pytest.raises(ClockUntrusted, match=r"\+3\.\d+ s old.*Synchronise"):
            robot.left.follow(_long_move(robot.left, 2.0))
    finally:
        robot.close()
        srv.stop()


def test_unreachable_robot_topics_name_the_server(ros_master):
    from rapidbaxter.robot.ros.backend import RosRobot

    with pytest.raises(RobotUnreachable, match="sim-server"):
        RosRobot("rainbow", connect_timeout=1.0)


def test_a_liveness_timeout_must_be_positive(ros_master):
    from rapidbaxter.robot.ros.backend import RosRobot

    with pytest.raises(ConfigurationError, match="liveness_timeout"):
        RosRobot("rainbow", liveness_timeout=0.0)


def test_generated_messages_have_the_real_robots_md5_sums():
    """The types are generated from our definitions; a real Baxter accepts them only
    if their MD5 sums match Rethink's (read off published rosserial headers)."""
    from rapidbaxter.robot.ros import messages

    baxter, control = messages.load()
    assert baxter.EndEffectorCommand._md5sum == "c003234e90416f2ca02ac7837c42cbb7"
    assert baxter.EndEffectorState._md5sum == "ade777f069d738595bc19e246b8ec7a0"
    assert baxter.HeadPanCommand._md5sum == "23b8a3f4b7ee9de7099d029e57660a8c"
    assert baxter.HeadState._md5sum == "71c43b264307205358e7e49be5601348"
    assert baxter.AssemblyState._md5sum == "356d9dd237ce73b2667da9235f541933"
    assert control.FollowJointTrajectoryAction._type == "control_msgs/FollowJointTrajectoryAction"
    goal = control.FollowJointTrajectoryActionGoal()
    assert hasattr(goal, "goal_id") and hasattr(goal.goal, "trajectory")
    assert control.FollowJointTrajectoryResult.PATH_TOLERANCE_VIOLATED == -4


def test_bench_table3_through_ros_measures_beside_the_direct_column(ros_master, tmp_path):
    from rapidbaxter.bench import table3

    # A busy CI machine may starve the sim-server for seconds (as _connect allows).
    result = table3.run(grasps=1, seed=2, out=tmp_path, backend="ros", liveness_timeout=10.0)
    assert table3.columns(result) == ["framework", "framework_ros", "naive"]
    direct, ros = result["framework"], result["framework_ros"]
    assert ros["pieces_total"] == direct["pieces_total"] == 1
    assert ros["pieces_sorted"] == 1 and ros["disallowed_contacts"] == 0
    latency = result["start_latency"]
    assert latency["moves"] > 0
    for figures in (latency["ros"]["accepted"], latency["ros"]["moving"],
                    latency["direct"]["moving"]):  # fmt: skip
        assert 0 <= figures["median_ms"] <= figures["max_ms"]
    assert table3.chart(result, tmp_path / "t3.png").stat().st_size > 10_000
