"""The grasp is physics (friction between the pads and the piece), so test it as such."""

import numpy as np
import pytest

from rapidbaxter.robot import SimRobot
from tests.helpers import move, one_piece_scenario, piece_yaw, top_down_joints


def _pick(robot: SimRobot, offset=(0.0, 0.0)):
    name = robot.sim.layout.pieces[0]
    p = robot.sim.piece_poses()[name].position
    yaw = piece_yaw(robot, name)
    at = p + np.array([offset[0], offset[1], -0.002])
    above = top_down_joints("left", at + [0, 0, 0.12], yaw)
    grasp = top_down_joints("left", at, yaw)
    assert move(robot, "left", above, 2.5).ok
    assert move(robot, "left", grasp, 1.5).ok
    robot.left.gripper.close().wait(timeout=3)
    return name, above, yaw


def test_lifts_holds_through_a_fast_motion_and_reports_gripping():
    robot = SimRobot(one_piece_scenario(), realism="ideal")
    name, above, yaw = _pick(robot)
    g = robot.left.gripper
    assert g.is_gripping
    assert 20 < g.position < 45  # 31.8 mm brick: 7.9 mm of 20.8 mm travel = 38 %
    assert g.force > 10
    assert move(robot, "left", above, 0.8).ok

    def in_gripper():
        ee = robot.left.endpoint_pose
        return ee.inverse().transform_point(robot.sim.piece_poses()[name].position)

    held_at = in_gripper()
    # A fast swing at the edge of the joint speed limits, then back.
    far = top_down_joints("left", robot.sim.piece_poses()[name].position + [0.12, 0.15, 0.15], yaw)
    assert move(robot, "left", far, 1.2).ok
    assert move(robot, "left", above, 1.2).ok
    slip = np.linalg.norm(in_gripper() - held_at)
    assert slip < 0.003, f"the piece slipped {slip * 1000:.1f} mm in the gripper"
    assert robot.sim.piece_poses()[name].position[2] > robot.sim.scenario.table.top_z + 0.08
    assert g.is_gripping
    assert robot.sim.audit.held_pieces() == {name: "left"}
    # Opening drops it: no weld, no attachment.
    g.open().wait(timeout=3)
    robot.clock.sleep(1.0)
    assert not g.is_gripping
    assert robot.sim.piece_poses()[name].position[2] < robot.sim.scenario.table.top_z + 0.03
    robot.close()


def test_closing_on_nothing_is_not_gripping():
    robot = SimRobot(one_piece_scenario(), realism="ideal")
    g = robot.right.gripper
    result = g.close().wait(timeout=3)
    assert result.ok
    assert g.position < 5 and not g.is_gripping
    robot.close()


@pytest.mark.parametrize("offset", [(0.04, 0.0), (0.0, 0.07)])
def test_a_grasp_far_off_the_piece_does_not_lift_it(offset):
    robot = SimRobot(one_piece_scenario(), realism="ideal")
    name, above, _ = _pick(robot, offset=offset)
    assert not robot.left.gripper.is_gripping
    move(robot, "left", above, 1.0)
    assert robot.sim.piece_poses()[name].position[2] < robot.sim.scenario.table.top_z + 0.03
    robot.close()


def test_closing_on_a_piece_is_done_when_it_grips_as_baxters_gripper_reports():
    # baxter_interface's blocking close ends when the gripper reports gripping (or
    # the fingers are within the dead zone of closed), not when the motor's set-point
    # has run to its end: the set-point is still closing when the command is done.
    robot = SimRobot(one_piece_scenario(), realism="ideal")
    name = robot.sim.layout.pieces[0]
    p = robot.sim.piece_poses()[name].position
    yaw = piece_yaw(robot, name)
    above = top_down_joints("left", p + [0, 0, 0.12], yaw)
    assert move(robot, "left", above, 2.5).ok
    assert move(robot, "left", top_down_joints("left", p + [0, 0, -0.002], yaw), 1.5).ok
    result = robot.left.gripper.close().wait(timeout=3)
    assert result.ok and robot.left.gripper.is_gripping
    ramp = robot.sim.hands["left"].target
    assert ramp.value > ramp.goal  # still squeezing harder
    # A gripper just told to close is not gripping yet (the last step's force is stale).
    robot.left.gripper.open().wait(timeout=3)
    robot.left.gripper.close()
    assert not robot.left.gripper.is_gripping
    robot.close()


def test_opening_after_a_squeeze_moves_the_fingers_at_once():
    # The squeeze's set-point lies past the fingers; opening starts from the fingers.
    robot = SimRobot(one_piece_scenario(), realism="ideal")
    _pick(robot)
    g = robot.left.gripper
    assert g.is_gripping
    held = g.position
    g.open()
    robot.clock.sleep(0.05)
    assert g.position > held + 5.0  # % of the travel: a millimetre or more each side
    robot.close()
