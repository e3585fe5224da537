import threading

import cv2
import mujoco
import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.robot import SimRobot
from rapidbaxter.sim.cameras import rigid_geoms
from rapidbaxter.sim.physics import Simulation
from rapidbaxter.workpieces import ARUCO_DICTIONARY
from tests.helpers import one_piece_scenario


@pytest.fixture(scope="module")
def robot():
    r = SimRobot(one_piece_scenario(), realism="ideal")
    yield r
    r.close()


def test_frames_stream_at_ten_hz_with_capture_time_and_pose(robot):
    frames = []
    sub = robot.left.camera.subscribe(frames.append)
    robot.clock.sleep(1.0)
    sub.cancel()
    robot.clock.sleep(0.5)
    assert 10 <= len(frames) <= 11
    stamps = np.array([f.stamp for f in frames])
    assert np.allclose(np.diff(stamps), 0.1, atol=0.003)
    f = frames[-1]
    assert f.image.shape == (400, 640, 3) and f.image.dtype == np.uint8
    assert f.intrinsics.width == 640 and f.intrinsics.fx == pytest.approx(405, rel=0.01)
    assert f.camera_pose.rotation[2, 2] < -0.95  # untucked: looking straight down
    assert robot.left.camera.latest() is f  # no new frames after unsubscribing


def test_the_marker_projects_where_it_is_seen(robot):
    """Reported camera pose and intrinsics are consistent with the image: the true piece
    centre, projected with them, lands on the detected marker (ideal realism)."""
    frame = robot.left.camera.capture()
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY))
    corners, ids, _ = detector.detectMarkers(cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY))
    assert ids is not None and ids.ravel().tolist() == [0]
    seen = corners[0].reshape(4, 2).mean(axis=0)
    top = robot.sim.piece_poses()[robot.sim.layout.pieces[0]]
    centre = top.transform_point([0, 0, 0.0096])
    p_cam = frame.camera_pose.inverse().transform_point(centre)
    uv = frame.intrinsics.matrix() @ (p_cam / p_cam[2])
    assert np.linalg.norm(uv[:2] - seen) < 2.0


def test_head_pans_nods_and_displays(robot):
    h = robot.head.set_pan(0.5, speed=1.0)
    assert h.wait(timeout=3).ok
    assert robot.head.pan == pytest.approx(0.5, abs=0.01)
    assert robot.head.nod().wait(timeout=3).ok
    image = np.zeros((600, 1024, 3), np.uint8)
    image[:, :512] = (255, 0, 0)
    robot.head.display(image)
    assert robot.sim.screen_image[10, 10].tolist() == [255, 0, 0]
    robot.head.display(np.zeros((60, 100, 3), np.uint8))  # other sizes are resized
    with pytest.raises(ConfigurationError, match="H×W×3"):
        robot.head.display(np.zeros((5, 5, 7), np.uint8))
    with pytest.raises(ConfigurationError, match="speed > 0"):
        robot.head.set_pan(0.1, speed=0)


def test_realtime_mode_paces_to_the_wall_clock():
    import time

    r = SimRobot(one_piece_scenario(), realism="ideal", realtime=True)
    t0 = time.perf_counter()
    r.clock.sleep(0.3)
    elapsed = time.perf_counter() - t0
    r.close()
    # Behaviour, not a timing claim: the run was held back to (at least) wall time.
    assert elapsed >= 0.25


def test_a_frame_shows_the_world_as_it_was_when_asked_for():
    """Frames are drawn on the render thread while the simulation steps on: a frame
    shows the head where it was and the screen as it was when the frame was asked
    for, not when it was drawn."""
    r = SimRobot(one_piece_scenario(), realism="ideal")
    try:
        sim, cam = r.sim, r.sim.layout.scene_camera
        before = sim.render_view(cam, 320, 240)
        busy = threading.Event()
        sim.cameras._thread.submit(busy.wait, 10.0)  # the render thread is held up
        asked = sim.cameras.submit(sim.data, cam, 320, 240, noisy=False)
        assert r.head.set_pan(0.6, speed=2.0).wait(timeout=3).ok
        busy.set()
        red = np.zeros((600, 1024, 3), np.uint8)
        red[:] = (255, 0, 0)
        r.head.display(red)
        after = sim.render_view(cam, 320, 240)
        assert np.array_equal(asked.result(), before)
        assert not np.array_equal(after, before)  # the head turned and its screen is red
    finally:
        r.close()


def test_after_close_the_screen_may_be_written_and_a_render_says_the_sim_is_closed():
    """The face logger outlives a run and may still show a face on its closed robot."""
    r = SimRobot(one_piece_scenario(), realism="ideal")
    r.close()
    r.head.display(np.zeros((600, 1024, 3), np.uint8))
    with pytest.raises(RuntimeError, match="the simulation is closed"):
        r.sim.render("left_hand_camera", 64, 40)


def test_a_hand_camera_off_its_mount_does_not_see_the_inside_of_its_wrist():
    # harsh seed 4's right hand camera was drawn 17 mm back into its wrist (its mount
    # error, 3.4 sigma): it saw the wrist's inside as a black ring and edges across
    # the image, and a marker crossed by one went unseen.
    sim = Simulation(one_piece_scenario(), realism="ideal")
    try:
        m = sim.model
        cam = m.camera("right_hand_camera").id
        shell = sorted(rigid_geoms(m, int(m.cam_bodyid[cam])))
        bodies = {m.body(m.geom_bodyid[g]).name for g in shell}
        assert {"right_wrist", "right_gripper_base_link"} <= bodies
        assert not any("finger" in b for b in bodies)  # the fingers show, as on the robot

        def render():
            return sim.cameras.render(sim.data, "right_hand_camera", 320, 200, noisy=False)

        def without_the_shell():
            group = m.geom_group[shell].copy()
            m.geom_group[shell] = 5  # a group no camera draws
            try:
                return render()
            finally:
                m.geom_group[shell] = group

        assert np.array_equal(render(), without_the_shell())  # from its mount none shows
        m.cam_pos[cam] = (0.0031, -0.0077, -0.0168)
        mujoco.mj_forward(m, sim.data)
        inside = render()
        assert np.array_equal(inside, without_the_shell())
        sim.cameras._shells["right_hand_camera"] = frozenset()  # as drawn before
        drawn = render()
        changed = np.abs(drawn.astype(int) - inside.astype(int)).sum(axis=2) > 30
        assert changed.mean() > 0.05  # the ring and edges the camera saw from inside
    finally:
        sim.close()
