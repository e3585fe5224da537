"""The ROS backend's waits are events: a wait re-checks its condition when the robot
reports something (a callback), not in a polling loop; no ROS needed to check that."""

import threading
import time
import types

import pytest

from rapidbaxter.errors import RobotConnectionLost
from rapidbaxter.robot.ros.backend import RosRobot
from rapidbaxter.robot.ros.node import LIVENESS_GRACE, LIVENESS_TIMEOUT, RosClock


def _robot_without_ros() -> RosRobot:
    robot = object.__new__(RosRobot)  # just the reporting and waiting parts
    robot._changed = threading.Condition()
    robot._changes = 0
    robot._last_state_wall = None
    robot.liveness_timeout = LIVENESS_TIMEOUT
    robot.rospy = types.SimpleNamespace(get_time=time.monotonic)
    return robot


def test_a_wait_wakes_at_the_report_that_makes_it_true_and_does_not_poll():
    robot = _robot_without_ros()
    flag = threading.Event()
    checks = []

    def condition() -> bool:
        checks.append(time.monotonic())
        return flag.is_set()

    def report_later() -> None:  # a callback: the state it brings makes the wait true
        time.sleep(0.3)
        flag.set()
        robot.notify()

    threading.Thread(target=report_later).start()
    t0 = time.monotonic()
    assert RosClock(robot).wait_until(condition, 5.0)
    waited = time.monotonic() - t0
    assert 0.25 < waited < 1.0
    assert len(checks) <= 3  # once at the start, once at the report: no polling loop


def test_a_wait_with_no_report_ends_at_its_timeout():
    robot = _robot_without_ros()
    t0 = time.monotonic()
    assert not robot.wait_wall(lambda: False, 0.2, alive=False)
    assert 0.15 < time.monotonic() - t0 < 1.0


def _state_arrives(robot: RosRobot, after: float) -> threading.Thread:
    def arrive() -> None:  # what ``_on_joints`` does once the subscriber runs
        time.sleep(after)
        robot._last_state_wall = time.monotonic()
        robot.notify()

    thread = threading.Thread(target=arrive)
    thread.start()
    return thread


def test_states_this_process_was_too_busy_to_read_do_not_lose_the_robot():
    # The CI failure this guards against: a plan held the interpreter for over the
    # liveness timeout, the states queued unread, and the robot was declared lost.
    robot = _robot_without_ros()
    robot._last_state_wall = time.monotonic() - LIVENESS_TIMEOUT - 0.1
    thread = _state_arrives(robot, 0.05)  # read as soon as this process waits
    robot.check_alive()
    thread.join()


def test_a_robot_silent_past_the_grace_is_lost():
    robot = _robot_without_ros()
    robot._last_state_wall = time.monotonic() - LIVENESS_TIMEOUT - 0.1
    with pytest.raises(RobotConnectionLost, match="no joint states"):
        robot.check_alive()
    # and a state that comes only after the grace does not save it
    robot._last_state_wall = time.monotonic() - LIVENESS_TIMEOUT - 0.1
    thread = _state_arrives(robot, LIVENESS_GRACE * LIVENESS_TIMEOUT + 0.3)
    with pytest.raises(RobotConnectionLost):
        robot.check_alive()
    thread.join()
