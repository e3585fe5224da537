import numpy as np

from rapidbaxter.robot import SimRobot
from tests.helpers import move, one_piece_scenario, piece_yaw, top_down_joints


def _episode(seed: int, realism: str = "realistic"):
    robot = SimRobot(one_piece_scenario(realism=realism), seed=seed, realism=realism)
    frames = []
    robot.left.camera.subscribe(lambda f: frames.append((f.stamp, f.image.sum())))
    name = robot.sim.layout.pieces[0]
    p = robot.sim.piece_poses()[name].position
    yaw = piece_yaw(robot, name)
    results = [move(robot, "left", top_down_joints("left", p + [0, 0, 0.1], yaw), 2.0).status]
    results.append(
        move(robot, "left", top_down_joints("left", p + [0, 0, -0.002], yaw), 1.0).status
    )
    results.append(robot.left.gripper.close().wait(timeout=3).status)
    state = robot.sim.robot_qpos()
    contacts = [(r.body1, r.body2, r.start, r.end, r.max_depth) for r in robot.sim.audit.records]
    robot.close()
    return state, contacts, results, frames


def test_same_seed_same_run():
    a, b = _episode(7), _episode(7)
    assert np.array_equal(a[0], b[0])
    assert a[1] == b[1] and len(a[1]) > 0
    assert a[2] == b[2]
    assert a[3] == b[3] and len(a[3]) >= 30  # 10 Hz for > 3 s


def test_another_seed_another_run():
    a, b = _episode(7), _episode(8)
    assert not np.array_equal(a[0], b[0])
