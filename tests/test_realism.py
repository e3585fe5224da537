"""What the realism profiles make the robot know and see: the workcell as measured,
camera poses as the robot reports them, camera frames late, lost or stale."""

import dataclasses
import itertools

import numpy as np
import pytest

from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario.realism import realism_profile
from tests.helpers import one_piece_scenario


def _table_top(objects) -> float:
    """Top of the ``table_top`` box among (name, size, pose) triples or FixedObjects."""
    for o in objects:
        name, size, pose = (o.name, o.size, o.pose) if hasattr(o, "name") else o
        if name == "table_top":
            return float(pose.position[2] + size[2] / 2)
    raise AssertionError("no table_top")


def test_the_robot_is_told_the_workcell_as_measured_not_as_it_is():
    robot = SimRobot("boxes", seed=3, realism="realistic")
    error = robot.sim.workcell_error
    told = _table_top(robot.workcell)
    true = _table_top(robot.sim.fixed_boxes())
    assert told == robot.sim.scenario.table.top_z  # the scenario is the measurement
    assert true - told == pytest.approx(error.table_dz, abs=1e-9) and error.table_dz != 0.0
    # The pieces lie on the true table, the boxes where they truly are.
    name = robot.sim.layout.pieces[0]
    robot.clock.sleep(0.3)
    bottom = robot.sim.piece_poses()[name].position[2] - 0.0096
    assert abs(bottom - true) < 0.001
    body = robot.sim.layout.boxes[0]
    offset = np.array(robot.sim.body_pose(body).position) - np.array(
        robot.sim.scenario.table_to_base(
            robot.sim.scenario.boxes[0].x, robot.sim.scenario.boxes[0].y
        )
    )
    assert np.allclose(offset, error.offset_of(body), atol=1e-9)
    assert np.linalg.norm(offset[:2]) > 0
    robot.close()


def test_camera_poses_are_the_kinematics_of_the_reported_joints():
    """The encoder bias reaches perception: the frame's pose is where the reported
    joints put the camera, as TF says on the real robot, not where it is."""
    robot = SimRobot(one_piece_scenario(), seed=1, realism="realistic")
    frame = robot.left.camera.capture()
    true = robot.sim.render("left_hand_camera", 64, 40).camera_pose  # the true link pose
    gap = np.linalg.norm(frame.camera_pose.position - true.position)
    assert 0.0005 < gap < 0.02, gap  # a few mrad of bias over the arm's length
    ideal = SimRobot(one_piece_scenario(), seed=1, realism="ideal")
    same = ideal.left.camera.capture().camera_pose.position
    assert np.allclose(same, ideal.sim.render("left_hand_camera", 64, 40).camera_pose.position)
    robot.close()
    ideal.close()


def test_frames_arrive_late_stamped_when_they_were_taken():
    robot = SimRobot(one_piece_scenario(), realism="realistic", camera_rate=10.0)
    latency = robot.sim.realism.frame_latency
    arrivals = []
    sub = robot.left.camera.subscribe(lambda f: arrivals.append((robot.clock.now(), f)))
    robot.clock.sleep(1.0)
    sub.cancel()
    assert len(arrivals) >= 9
    for now, frame in arrivals:
        assert abs(now - frame.stamp - latency) < 0.003  # one physics step
    robot.close()


def test_a_harsh_camera_loses_frames_and_resends_stale_ones():
    harsh = dataclasses.replace(realism_profile("harsh"), frame_drop_probability=0.3,
                                frozen_frame_probability=0.3)  # fmt: skip
    robot = SimRobot(one_piece_scenario(), realism=harsh, camera_rate=10.0)
    frames = []
    sub = robot.left.camera.subscribe(frames.append)
    robot.clock.sleep(4.0)
    sub.cancel()
    assert 15 < len(frames) < 35  # of 40 taken, about 30 % lost
    stale = sum(np.array_equal(a.image, b.image) for a, b in itertools.pairwise(frames))
    assert stale >= 3  # noise makes two renders differ: equal images are resent ones
    assert all(b.stamp > a.stamp for a, b in itertools.pairwise(frames))
    robot.close()
