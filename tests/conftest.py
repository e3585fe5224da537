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
    """A ROS master: CI's (``ROS_MASTER_URI``) when it answers, else a roscore of our
    own on a free loopback port. The ROS tests share one xdist group, so only one
    sim-server is on a master at a time."""
    from rapidbaxter.robot.ros.launch import ensure_master

    with ensure_master() as uri:
        yield uri
