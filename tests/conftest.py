import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest


@pytest.fixture(scope="session")
def ros_installed() -> None:
    """Skip a ROS test where ROS is not installed, unless CI requires it."""
    from rapidbaxter.robot.ros.env import RosUnavailable, import_ros

    try:
        import_ros()
    except RosUnavailable as exc:
        if os.environ.get("RAPIDBAXTER_REQUIRE_ROS"):
            raise
        pytest.skip(str(exc))


@pytest.fixture(scope="session")
def ros_master(ros_installed):
    """A ROS master for this test process: CI's (``ROS_MASTER_URI``) for the first
    xdist worker, a roscore of its own on a free loopback port for any other (two
    sim-servers on one master would serve the same topics)."""
    from rapidbaxter.robot.ros.launch import Roscore, master_up

    uri = os.environ.get("ROS_MASTER_URI")
    if os.environ.get("PYTEST_XDIST_WORKER", "gw0") == "gw0" and uri and master_up(uri):
        os.environ.setdefault("ROS_IP", "127.0.0.1")
        yield uri
        return
    core = Roscore()
    yield core.uri
    core.stop()
