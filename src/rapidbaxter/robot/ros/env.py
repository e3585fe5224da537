"""Finding ROS 1 (``rospy``) when the ROS backend or the sim-server is chosen.

ROS comes from Debian's packages, which install into the system Python's
``dist-packages``; a virtual environment does not see them, so that folder is
appended to ``sys.path`` (after the environment's own packages, which keep
precedence). Nothing here runs unless ``--backend ros`` or ``sim-server`` is used.
"""

from __future__ import annotations

import importlib
import os
import sys
from types import ModuleType

from rapidbaxter.errors import ConfigurationError

DEBIAN_PACKAGES = (
    "ros-core python3-rospy python3-actionlib python3-sensor-msgs "
    "python3-trajectory-msgs python3-geometry-msgs python3-genpy python3-genmsg"
)
SYSTEM_PATHS = ("/usr/lib/python3/dist-packages",)


class RosUnavailable(ConfigurationError):
    """ROS 1's Python packages are not installed (the message names them)."""


def import_ros() -> ModuleType:
    """Import and return ``rospy`` (with actionlib and the message packages), or raise
    :class:`RosUnavailable` with one line naming the packages to install."""
    try:
        return _import()
    except ImportError:
        pass
    for path in SYSTEM_PATHS:
        if os.path.isdir(path) and path not in sys.path:
            sys.path.append(path)
    try:
        return _import()
    except ImportError as exc:
        raise RosUnavailable(
            f"the ROS backend needs ROS 1 ({exc.name} is missing): "
            f"sudo apt-get install {DEBIAN_PACKAGES}"
        ) from None


def _import() -> ModuleType:
    for name in (
        "genpy",
        "genmsg",
        "actionlib",
        "actionlib_msgs.msg",
        "sensor_msgs.msg",
        "std_msgs.msg",
        "trajectory_msgs.msg",
    ):
        importlib.import_module(name)
    return importlib.import_module("rospy")
