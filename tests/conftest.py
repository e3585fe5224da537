import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest


def _ros_or_skip() -> None:
    """Skip a ROS test where ROS is not installed, unless CI requires it."""
    from rapidbaxter.robot.ros.env import RosUnavailable, import_ros

    try:
        import_ros()
    except RosUnavailable as exc:
        if os.environ.get("RAPIDBAXTER_REQUIRE_ROS"):
            raise
        pytest.skip(str(exc))


@pytest.fixture(scope="session")
def ros_master():
    """A ROS master: CI's (``ROS_MASTER_URI``) when it answers, else a roscore of our
    own on a free loopback port. The ROS tests share one xdist group, so only one
    sim-server is on a master at a time."""
    _ros_or_skip()
    from rapidbaxter.robot.ros.launch import Roscore, master_up

    uri = os.environ.get("ROS_MASTER_URI")
    if uri and master_up(uri):
        os.environ.setdefault("ROS_IP", "127.0.0.1")
        yield uri
        return
    core = Roscore()
    yield core.uri
    core.stop()
