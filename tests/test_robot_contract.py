"""The robot interface's contract, run against both backends: the simulated one in
this process, and the ROS one through roscore and ``rapidbaxter sim-server``."""

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError, TrajectoryError, UnknownName
from rapidbaxter.robot import ActionStatus, JointTrajectory, Robot, SimRobot

# Through ROS, a sim-server of its own: on tests/test_ros.py's worker, in turn.
BACKENDS = [
    "sim",
    pytest.param("ros", marks=[pytest.mark.slow, pytest.mark.xdist_group("processes")]),
]


@pytest.fixture(scope="module", params=BACKENDS)
def robot(request):
    if request.param == "sim":
        r = SimRobot("rainbow", seed=0)
        yield r
        r.close()
        return
    request.getfixturevalue("ros_master")
    from rapidbaxter.robot.ros.backend import RosRobot
    from rapidbaxter.robot.ros.launch import SimServerProcess

    with SimServerProcess("rainbow", seed=0):
        # The contract, not liveness (tests/test_ros.py): on a shared CI machine the
        # sim-server can be starved of the CPU for seconds at a time.
        r = RosRobot("rainbow", seed=0, liveness_timeout=30.0)
        yield r
        r.close()


def _move(robot: Robot, side: str, delta: float, seconds: float) -> JointTrajectory:
    arm = robot.arm(side)
    q = arm.joint_positions + np.array([delta, 0, 0, 0, 0, 0, 0])
    return JointTrajectory.from_arrays(arm.joint_names, q[None], np.array([seconds]))


def test_is_a_robot(robot):
    assert isinstance(robot, Robot)
    assert robot.left.side == "left" and robot.arm("right") is robot.right
    assert len(robot.left.joint_names) == 7 and robot.left.joint_positions.shape == (7,)
    with pytest.raises(UnknownName):
        robot.arm("middle")


def test_workcell_is_the_scenario_table(robot):
    names = [o.name for o in robot.workcell]
    assert any("table" in n for n in names)
    top = next(o for o in robot.workcell if "top" in o.name)
    assert top.size[2] > 0 and 0.3 < top.pose.position[0] < 1.5


def test_follows_a_timed_trajectory_to_its_goal(robot):
    traj = _move(robot, "left", 0.15, 1.0)
    goal = np.array(traj.points[-1].positions)
    handle = robot.left.follow(traj)
    assert not handle.done  # a timed motion is under way, not over at once
    result = handle.wait(timeout=10.0)
    assert result.ok, result.message
    assert 0.0 < result.max_tracking_error < 0.1  # the arm lags its reference a little
    assert np.abs(robot.left.joint_positions - goal).max() < 0.02
    # The endpoint follows from the joints.
    assert np.isfinite(robot.left.endpoint_pose.position).all()


def test_rejects_a_malformed_trajectory_at_once(robot):
    arm = robot.right
    q = arm.joint_positions
    with pytest.raises(TrajectoryError, match="unknown joint"):
        arm.follow(JointTrajectory.from_arrays(["elbow"] + list(arm.joint_names[1:]), q[None]))
    far = q.copy()
    far[1] = 10.0
    with pytest.raises(TrajectoryError, match="outside its limits"):
        arm.follow(JointTrajectory.from_arrays(arm.joint_names, far[None], np.array([2.0])))


def test_a_newer_trajectory_preempts_and_cancel_stops(robot):
    arm = robot.right
    first = arm.follow(_move(robot, "right", 0.3, 4.0))
    robot.clock.sleep(0.3)
    second = arm.follow(_move(robot, "right", -0.1, 2.0))
    assert first.wait(timeout=5.0).status is ActionStatus.CANCELLED
    robot.clock.sleep(0.3)
    second.cancel()
    assert second.wait(timeout=5.0).status is ActionStatus.CANCELLED
    # It comes to rest and holds still (however slowly a loaded sim-server runs).
    assert robot.clock.wait_until(lambda: np.abs(arm.joint_velocities).max() < 0.05, 5.0)
    held = arm.joint_positions
    robot.clock.sleep(0.5)
    assert np.abs(arm.joint_positions - held).max() < 0.02


def test_stop_ends_a_motion_and_holds(robot):
    arm = robot.left
    handle = arm.follow(_move(robot, "left", -0.3, 4.0))
    robot.clock.sleep(0.4)
    arm.stop()
    assert handle.wait(timeout=5.0).status is ActionStatus.CANCELLED
    held = arm.joint_positions
    robot.clock.sleep(0.5)
    assert np.abs(arm.joint_positions - held).max() < 0.02


def test_gripper_closes_and_opens(robot):
    g = robot.left.gripper
    assert g.close().wait(timeout=5.0).ok
    assert g.position < 5.0 and not g.is_gripping  # nothing between the fingers
    assert g.open().wait(timeout=5.0).ok
    assert g.position > 95.0


def test_head_pans_through_angles_and_nods(robot):
    head = robot.head
    assert head.pan_through([0.4, -0.2], speed=1.5).wait(timeout=10.0).ok
    assert abs(head.pan + 0.2) < 0.02
    assert head.set_pan(0.0).wait(timeout=10.0).ok
    assert head.nod().wait(timeout=10.0).ok
    with pytest.raises(ConfigurationError):
        head.set_pan(float("nan"))


def test_screen_takes_images_and_rejects_bad_ones(robot):
    robot.head.display(np.zeros((600, 1024, 3), np.uint8))
    robot.head.display(np.full((100, 200, 3), 255, np.uint8))  # resized
    with pytest.raises(ConfigurationError, match="H×W×3"):
        robot.head.display(np.zeros((10, 10, 7), np.uint8))


def test_camera_streams_stamped_frames_to_subscribers(robot):
    cam = robot.left.camera
    frames = []
    sub = cam.subscribe(frames.append)
    robot.clock.sleep(1.5)
    sub.cancel()
    assert len(frames) >= 5
    f = frames[-1]
    assert f.image.shape == (cam.intrinsics.height, cam.intrinsics.width, 3)
    assert f.intrinsics == cam.intrinsics and f.camera == cam.name
    assert 0.0 <= robot.clock.now() - f.stamp < 1.0
    assert [x.sequence for x in frames] == sorted(x.sequence for x in frames)
    # The optical frame sits near the hand, z (forward) pointing down at the table.
    ee = robot.left.endpoint_pose.position
    assert np.linalg.norm(f.camera_pose.position - ee) < 0.15
    assert cam.latest() is not None


def test_head_camera_looks_from_the_head(robot):
    frames = []
    sub = robot.head.camera.subscribe(frames.append)
    robot.clock.sleep(1.0)
    sub.cancel()
    assert frames and frames[-1].camera == "head_camera"
    assert frames[-1].camera_pose.position[2] > robot.left.endpoint_pose.position[2]


def test_clock_sleeps_and_waits(robot):
    t0 = robot.clock.now()
    robot.clock.sleep(0.5)
    assert robot.clock.now() - t0 >= 0.5 - 1e-6  # sim time is a sum of 2 ms steps
    assert robot.clock.wait_until(lambda: True, 1.0)
    assert not robot.clock.wait_until(lambda: False, 0.2)
    with pytest.raises(ConfigurationError):
        robot.clock.wait_until(lambda: True, -1.0)
