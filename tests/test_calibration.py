"""Kinematic calibration: the description that folds it in, its file, the fit, and the
robot that reports calibrated camera poses."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.model import SIDES, KinematicCalibration, Kinematics, load_description
from rapidbaxter.motion.ik import ArmIK
from rapidbaxter.motion.search_views import FINGER_ROWS, SearchGeometry
from rapidbaxter.perception.calibration import (
    CalibrationOptions,
    CalibrationView,
    _marker_corners,
    _Model,
    _project,
    solve,
)
from rapidbaxter.perception.calibration_run import plan_views
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario.fixed import table_top_of
from rapidbaxter.workpieces import DUPLO_SIZE
from tests.helpers import true_calibration

DESC = load_description()


def _rotation(rotvec):
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(rotvec).as_matrix()


def test_a_calibrated_description_poses_links_where_the_true_angles_do():
    rng = np.random.default_rng(1)
    arm = DESC.arm("left")
    offsets = dict(zip(arm.joints, rng.normal(0, 0.01, 7), strict=True))
    mount = Pose.from_rotation(np.array([0.002, -0.001, 0.003]), _rotation([0.01, -0.02, 0.005]))
    cal = KinematicCalibration.of(offsets, {"left_hand_camera": mount})
    calibrated = DESC.calibrated(cal)
    assert calibrated is DESC.calibrated(cal)  # one per calibration: the caches hold
    assert calibrated.calibrated(cal) is calibrated and calibrated.calibration == cal
    reported = dict(zip(arm.joints, rng.uniform(-1, 1, 7), strict=True))
    true = {j: q - offsets[j] for j, q in reported.items()}
    for frame in (arm.ee_link, DESC.camera_link("left_hand_camera")):
        a = Kinematics(calibrated).frame_pose(frame, reported)
        b = Kinematics(DESC).frame_pose(frame, true)
        assert np.allclose(a.matrix(), b.matrix(), atol=1e-12)
    optical = calibrated.optical_frame("left_hand_camera")
    assert np.allclose(optical.matrix(), (mount @ DESC.optical_frame("left_hand_camera")).matrix())
    assert calibrated.optical_frame("right_hand_camera") == DESC.optical_frame("right_hand_camera")
    with pytest.raises(ConfigurationError, match="calibrated already"):
        calibrated.calibrated(KinematicCalibration.of({"left_s0": 0.001}))
    with pytest.raises(ConfigurationError, match="does not turn"):
        DESC.calibrated(KinematicCalibration.of({"left_hand_joint": 0.001}))


def test_calibration_files_round_trip_and_bad_ones_say_what_is_wrong(tmp_path):
    cal = KinematicCalibration.of(
        {"left_s0": 0.002, "right_w1": -0.001},
        {"left_hand_camera": Pose(np.array([0.001, 0.0, -0.002]))},
        residual_px=0.4,
        views=30,
        table_top=-0.1975,
    )
    path = cal.save(tmp_path / "cal.json")
    assert KinematicCalibration.load(path) == cal
    assert (
        KinematicCalibration.load(KinematicCalibration().save(tmp_path / "no.json")).table_top
        is None
    )
    with pytest.raises(ConfigurationError, match="table_top_m is nan m"):
        KinematicCalibration.of(table_top=float("nan"))
    assert cal.offset("left_e0") == 0.0 and cal.mount("right_hand_camera") is None
    with pytest.raises(ConfigurationError, match=r"within ±0\.05 rad"):
        KinematicCalibration.of({"left_s0": 0.2})
    with pytest.raises(ConfigurationError, match="is the camera loose"):
        KinematicCalibration.of(camera_mounts={"left_hand_camera": Pose(np.array([0.1, 0, 0]))})
    with pytest.raises(ConfigurationError, match="rapidbaxter calibrate --out"):
        KinematicCalibration.load(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ConfigurationError, match="is not JSON"):
        KinematicCalibration.load(tmp_path / "bad.json")
    (tmp_path / "typo.json").write_text(json.dumps({"joint_offset": {"left_s0": 0.001}}))
    with pytest.raises(ConfigurationError, match=r"unknown key\(s\) \['joint_offset'\]"):
        KinematicCalibration.load(tmp_path / "typo.json")
    (tmp_path / "wrong.json").write_text(json.dumps({"camera_mounts": {"left_hand_camera": 3}}))
    with pytest.raises(ConfigurationError, match="is not a calibration"):
        KinematicCalibration.load(tmp_path / "wrong.json")


def _synthetic_views(offsets, mounts, markers, rng):
    """Views as a robot with ``offsets`` and ``mounts`` would take them: arm poses
    found by IK for the calibration's own view plans, corners projected through the
    true camera and perturbed by 0.3 px."""
    model = _Model(DESC, SIDES)
    k = CameraIntrinsics(640, 400, 400.0, 400.0, 320.0, 200.0)  # a hand camera's order
    geometry = SearchGeometry(DESC, {s: k for s in SIDES}, 0.3, 0.2)
    down = np.diag([1.0, -1.0, -1.0])
    views = []
    for side in SIDES:
        ik = ArmIK(side, DESC)
        for m in markers.values():
            if (m[1] > 0.1 and side == "right") or (m[1] < -0.1 and side == "left"):
                continue
            for optical in plan_views(m[:3], down, k, CalibrationOptions(), FINGER_ROWS):
                try:
                    q_true = ik.solve(geometry.ee_of_camera(side, optical), rng=rng)
                except Exception:
                    continue
                T = model.camera(side, q_true, mounts[side])
                corners = {}
                for other, x in markers.items():
                    uv = _project(T, _marker_corners(x), k)
                    if np.all((uv > 0) & (uv < [640, 400])) and np.all(
                        uv[:, 1] > FINGER_ROWS * 400
                    ):
                        corners[other] = uv + rng.normal(0, 0.3, uv.shape)
                reported = q_true + offsets[side]
                views.append(CalibrationView(side, tuple(reported), k, corners))
    return views


def test_the_fit_finds_the_offsets_and_mounts_the_views_were_taken_with():
    rng = np.random.default_rng(3)
    offsets = {s: rng.normal(0, 0.003, 7) for s in SIDES}
    mounts = {s: np.concatenate([rng.normal(0, 0.002, 3), rng.normal(0, 0.01, 3)]) for s in SIDES}
    z = -0.17
    markers = {
        i: np.array([x, y, z, 0.0, 0.0, yaw])
        for i, (x, y, yaw) in enumerate(
            [
                (0.55, 0.0, 0.3),
                (0.65, 0.05, -0.5),
                (0.5, -0.06, 1.0),
                (0.6, 0.2, 0.0),
                (0.6, -0.2, 0.2),
            ]
        )
    }
    views = _synthetic_views(offsets, mounts, markers, rng)
    assert len(views) >= 20
    result = solve(DESC, views)
    before, after = result.residual_px
    assert after < 0.5 < before
    # What matters: the camera poses the calibrated robot reports, against the true
    # ones, over the views' own arm poses.
    model = _Model(DESC, SIDES)
    calibrated = Kinematics(DESC.calibrated(result.calibration))
    err_before, err_after = [], []
    for v in views:
        arm = DESC.arm(v.side)
        q = dict(zip(arm.joints, v.joints, strict=True))
        true = model.camera(v.side, np.array(v.joints) - offsets[v.side], mounts[v.side])
        link = DESC.camera_link(arm.camera)
        ours = calibrated.frame_pose(link, q) @ DESC.calibrated(result.calibration).optical_frame(
            arm.camera
        )
        plain = Kinematics(DESC).frame_pose(link, q) @ DESC.optical_frame(arm.camera)
        # The error a marker 0.25 m in front of the camera takes from each.
        ahead = np.array([0.0, 0.0, 0.25, 1.0])
        err_after.append(np.linalg.norm((ours.matrix() @ ahead - true @ ahead)[:3]))
        err_before.append(np.linalg.norm((plain.matrix() @ ahead - true @ ahead)[:3]))
    assert np.median(err_after) < 0.3 * np.median(err_before)
    assert np.median(err_after) < 0.0015
    for mid, pose in result.markers.items():
        assert np.linalg.norm(pose.position - markers[mid][:3]) < 0.003
    # The table surveyed: the markers lie on the pieces' tops.
    assert result.calibration.table_top == pytest.approx(z - DUPLO_SIZE[2], abs=0.002)


def test_a_robot_calibrated_with_a_surveyed_table_plans_on_that_table():
    """Harsh seed 9: the cell was measured with the arm before it was calibrated, and
    its told table stands 8.7 mm above the true one; calibrated, the arm went where it
    planned, so every grasp closed that much high, on the pieces' top millimetres. A
    calibration that surveyed the table moves the told cell onto it."""
    from rapidbaxter.manipulation import TopGrasp
    from rapidbaxter.motion import PlanningScene
    from rapidbaxter.perception import PerceivedObject
    from rapidbaxter.scenario.fixed import table_top_of

    told = SimRobot("boxes", seed=9, realism="harsh")
    told_top, dz = table_top_of(told.workcell), told.sim.workcell_error.table_dz
    before = {o.name: o.pose.position for o in told.workcell}
    told.close()
    assert dz < -0.008
    true_top = told_top + dz
    robot = SimRobot("boxes", seed=9, realism="harsh",
                     calibration=KinematicCalibration(table_top=true_top))  # fmt: skip
    try:
        assert table_top_of(robot.workcell) == pytest.approx(true_top, abs=1e-9)
        for o in robot.workcell:  # everything on the table comes down with it
            assert o.pose.position - before[o.name] == pytest.approx([0, 0, dz])
        scene = PlanningScene(robot.description)
        scene.add_workcell(robot.workcell)
        # A piece seen 6 mm above the true table (a camera's depth error) lies on it.
        at = Pose(np.array([0.6, 0.0, true_top + 0.006]))
        seen = PerceivedObject(3, "piece_3", "red", DUPLO_SIZE, at, 0.0, "camera")
        rest = TopGrasp().resting(seen, scene)
        assert rest.position[2] == pytest.approx(true_top + DUPLO_SIZE[2] / 2, abs=1e-6)
    finally:
        robot.close()


def test_the_fit_needs_views_and_says_so():
    with pytest.raises(ConfigurationError, match="at least 6 views"):
        solve(DESC, [])


def _true_camera_pose(robot: SimRobot, camera: str) -> Pose:
    sim = robot.sim
    cid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    R = np.array(sim.data.cam_xmat[cid]).reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    return Pose.from_rotation(np.array(sim.data.cam_xpos[cid]), R)


def test_a_robot_calibrated_with_its_true_errors_reports_the_true_camera_poses():
    plain = SimRobot("perception", seed=0, realism="realistic")
    cal = true_calibration(plain)
    calibrated = SimRobot("perception", seed=0, realism="realistic", calibration=cal)
    try:
        assert calibrated.description.calibration == cal
        assert plain.description.calibration is None
        for robot, expect_close in ((calibrated, True), (plain, False)):
            for side in SIDES:
                cam = robot.arm(side).camera
                frame = cam.latest() or robot.cameras[cam.name].capture()
                true = _true_camera_pose(robot, cam.name)
                off = np.linalg.norm(frame.camera_pose.position - true.position)
                assert (off < 1e-6) == expect_close, (side, off)
                # The end point, too, comes from the calibrated description.
                ee_true = robot.sim.body_pose(robot.description.arm(side).ee_link)
                off_ee = np.linalg.norm(robot.arm(side).endpoint_pose.position - ee_true.position)
                assert (off_ee < 1e-6) == expect_close, (side, off_ee)
    finally:
        plain.close()
        calibrated.close()


@pytest.mark.slow
def test_rapidbaxter_calibrate_measures_a_calibration_that_brings_the_cameras_true(tmp_path):
    out = tmp_path / "cal.json"
    run = subprocess.run(
        [sys.executable, "-m", "rapidbaxter.cli", "calibrate", "--scenario", "perception",
         "--markers", "3", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert "RMS" in run.stderr and str(out) in run.stderr
    cal = KinematicCalibration.load(out)
    assert cal.views >= 10 and cal.residual_px < 1.0
    # The same robot (seed 0) with and without it: where does each say its cameras are?
    plain = SimRobot("perception", seed=0, realism="realistic")
    truth = true_calibration(plain)
    try:
        # And where is the table? Surveyed within 2 mm of where it truly is.
        true_top = table_top_of(plain.workcell) + plain.sim.workcell_error.table_dz
        assert cal.table_top == pytest.approx(true_top, abs=0.002)
        errs = {"plain": [], "calibrated": []}
        desc = {"plain": plain.description, "calibrated": plain.description.calibrated(cal)}
        rng = np.random.default_rng(0)
        for _ in range(20):
            side = SIDES[rng.integers(2)]
            arm = plain.description.arm(side)
            q = dict(
                zip(
                    arm.joints,
                    rng.uniform(*plain.description.limits(arm.joints)) * 0.5,
                    strict=True,
                )
            )
            link = plain.description.camera_link(arm.camera)
            true_desc = plain.description.calibrated(truth)
            true = Kinematics(true_desc).frame_pose(link, q) @ true_desc.optical_frame(arm.camera)
            ahead = np.array([0.0, 0.0, 0.25, 1.0])
            for k, d in desc.items():
                pose = Kinematics(d).frame_pose(link, q) @ d.optical_frame(arm.camera)
                errs[k].append(np.linalg.norm((pose.matrix() @ ahead - true.matrix() @ ahead)[:3]))
        assert np.median(errs["calibrated"]) < 0.5 * np.median(errs["plain"]), errs
    finally:
        plain.close()
