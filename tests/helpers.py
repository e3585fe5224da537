"""Test helpers: a tiny top-down pick without the motion layer (which has its own issue),
and a simulated robot's own errors as a calibration."""

from __future__ import annotations

import mujoco
import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.model import SIDES, KinematicCalibration, load_description
from rapidbaxter.model.reach import TopDownReach, top_down_rotation
from rapidbaxter.robot import ActionResult, JointTrajectory, SimRobot
from rapidbaxter.scenario import Scenario, scenario_from_dict


def one_piece_scenario(x: float = 0.05, y: float = 0.15, yaw: float = 0.3, **extra) -> Scenario:
    data = {
        "name": "one_piece",
        "arms": ["left"],
        "realism": "ideal",
        "pieces": [{"color": "red", "x": x, "y": y, "yaw": yaw}],
    }
    data.update(extra)
    return scenario_from_dict(data)


def move(robot: SimRobot, side: str, q: np.ndarray, duration: float) -> ActionResult:
    arm = robot.arm(side)
    traj = JointTrajectory.from_arrays(
        arm.joint_names,
        np.asarray(q)[None],
        times=np.array([duration]),
        velocities=np.zeros((1, 7)),
        accelerations=np.zeros((1, 7)),
    )
    return arm.follow(traj).wait(timeout=duration + 5)


def top_down_joints(side: str, position: np.ndarray, piece_yaw: float) -> np.ndarray:
    """Joint values putting the gripper straight down at ``position``, closing across
    the short side of a piece with ``piece_yaw``."""
    q = TopDownReach(load_description(), side).solve(
        np.asarray(position, dtype=float), top_down_rotation(piece_yaw + np.pi / 2)
    )
    assert q is not None, f"no IK for {position}"
    return q


def piece_yaw(robot: SimRobot, name: str) -> float:
    R = robot.sim.piece_poses()[name].rotation
    return float(np.arctan2(R[1, 0], R[0, 0]))


def scene_from_truth(robot: SimRobot):
    """A planning scene with the workcell and every piece where it truly is, and the
    pieces as perception would report them: ground truth standing in for perception."""
    from rapidbaxter.motion import Box, PlanningScene, WorldObject
    from rapidbaxter.perception import PerceivedObject
    from rapidbaxter.workpieces import DUPLO_SIZE

    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    objs = []
    for name, pose in robot.sim.piece_poses().items():
        mid = robot.sim.layout.piece_markers[name]
        scene.add(WorldObject(f"piece_{mid}", Box(DUPLO_SIZE), pose))
        colour = robot.sim.layout.piece_colors[name]
        objs.append(PerceivedObject(mid, f"piece_{mid}", colour, DUPLO_SIZE, pose, 0.0, "truth"))
    return scene, objs


def true_calibration(robot: SimRobot) -> KinematicCalibration:
    """The simulated robot's own errors, read from the simulator, as a calibration."""
    sim = robot.sim
    offsets = {
        j: float(b)
        for s in SIDES
        for j, b in zip(sim.desc.arm(s).joints, sim.encoder_bias[s], strict=True)
    }
    mounts = {}
    to_mujoco = np.diag([1.0, -1.0, -1.0])
    for s in SIDES:
        cam = sim.desc.arm(s).camera
        cid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_CAMERA, cam)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, sim.model.cam_quat[cid])
        in_link = Pose.from_rotation(sim.model.cam_pos[cid], R.reshape(3, 3) @ to_mujoco)
        mounts[cam] = in_link @ sim.desc.optical_frame(cam).inverse()
    return KinematicCalibration.of(offsets, mounts)
