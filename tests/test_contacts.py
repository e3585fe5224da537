import numpy as np

from rapidbaxter.robot import SimRobot
from tests.helpers import move, one_piece_scenario, piece_yaw, top_down_joints


def test_pushing_into_the_table_and_knocking_a_piece_are_recorded():
    robot = SimRobot(one_piece_scenario(), realism="ideal")
    name = robot.sim.layout.pieces[0]
    p = robot.sim.piece_poses()[name].position
    yaw = piece_yaw(robot, name)
    # Down beside the piece (fingers closed), then sweep through it.
    robot.left.gripper.close().wait(timeout=3)
    beside = p + np.array([0.0, 0.08, 0.0])
    move(robot, "left", top_down_joints("left", beside + [0, 0, 0.1], yaw), 2.0)
    move(robot, "left", top_down_joints("left", beside + [0, 0, -0.005], yaw), 1.0)
    move(robot, "left", top_down_joints("left", beside + [0, -0.16, -0.005], yaw), 1.5)
    robot.clock.sleep(1.0)
    bad = [r for r in robot.sim.audit.records if not r.allowed]
    assert any(r.body2 == "table" for r in bad), bad
    assert any(d.piece == name for d in robot.sim.audit.disturbances)
    robot.close()
