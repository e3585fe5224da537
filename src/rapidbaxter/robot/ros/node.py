"""The ROS node, the master check and the robot's clock, with the timing limits a real
robot needs (see :mod:`rapidbaxter.robot.ros.backend`)."""

from __future__ import annotations

import contextlib
import socket
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from rapidbaxter.errors import ConfigurationError, RobotUnreachable
from rapidbaxter.robot.ros.env import import_ros

if TYPE_CHECKING:
    from rapidbaxter.robot.ros.backend import RosRobot


STAMP_TOLERANCE = 0.5
"""Largest age (either sign) of a robot time stamp by this computer's clock, s."""
LIVENESS_TIMEOUT = 2.0
"""Wall seconds without a joint state after which the robot is taken as lost (Baxter
publishes them at 100 Hz; a busy workstation may miss a second of them)."""
LIVENESS_GRACE = 0.25
"""Share of :data:`LIVENESS_TIMEOUT` that a stale robot is given, this process idle,
before it counts as lost: states that arrived while this process was busy are read."""
ACCEPT_TIMEOUT = 2.0
"""Least wall seconds a trajectory action server has to accept or reject a goal; a robot
given a longer liveness timeout (a simulator on a loaded machine) is given as long."""

_node_lock = threading.Lock()
_node_started = False


def check_master(timeout: float = 3.0) -> str:
    """Return the ROS master's URI, or raise :class:`RobotUnreachable` naming
    ``ROS_MASTER_URI`` when no master answers there."""
    import_ros()
    import rosgraph

    uri = rosgraph.get_master_uri()
    old = socket.getdefaulttimeout()
    socket.setdefaulttimeout(timeout)
    try:
        rosgraph.Master("/rapidbaxter_probe").getPid()
    except (OSError, rosgraph.MasterException):
        raise RobotUnreachable(
            f"no ROS master answers at ROS_MASTER_URI={uri}: start roscore (or the robot), "
            "or set ROS_MASTER_URI to the robot's master (http://<robot>.local:11311)"
        ) from None
    finally:
        socket.setdefaulttimeout(old)
    return uri


def connected(publisher: Any) -> bool:
    return bool(publisher.get_num_connections() > 0)


def init_node() -> None:
    """rospy allows one node per process: start it on first use."""
    global _node_started
    rospy = import_ros()
    with _node_lock:
        if not _node_started:
            rospy.init_node("rapidbaxter", anonymous=True, disable_signals=True)
            _node_started = True


class RosClock:
    """ROS time. A wait re-checks its predicate at each report from the robot (joint
    states come at 100 Hz) and raises :class:`RobotConnectionLost` if the robot goes."""

    def __init__(self, robot: RosRobot) -> None:
        self._robot = robot

    def now(self) -> float:
        return float(self._robot.rospy.get_time())

    def sleep(self, seconds: float) -> None:
        self.wait_until(lambda: False, seconds)

    def wait_until(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        if timeout is not None and (not np.isfinite(timeout) or timeout < 0):
            raise ConfigurationError(f"timeout must be a finite number ≥ 0 s, got {timeout}")
        robot = self._robot
        end = None if timeout is None else self.now() + timeout
        seen = robot._changes
        while not predicate():
            robot.check_alive()
            now = self.now()
            if end is not None and now >= end:
                return False
            # ROS time and wall time run together here (no simulated time through ROS).
            slice_ = robot.liveness_timeout / 4
            left = slice_ if end is None else min(slice_, end - now)
            seen = robot.wait_for_change(seen, left)
        return True

    def actor(self, name: str) -> contextlib.nullcontext[None]:
        """Nothing to keep in step: the threads run at once, on the wall clock."""
        return contextlib.nullcontext()


class Subscription:
    def __init__(self, cancel: Callable[[], None]) -> None:
        self._cancel = cancel

    def cancel(self) -> None:
        self._cancel()
