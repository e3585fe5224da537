"""FaceLogger, faces and head gestures on the simulated head."""

import threading

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.hri import Face, FaceLogger, Faces, HeadGeometry, ShakeOptions, render_face
from rapidbaxter.robot import ActionStatus, SimRobot
from tests.helpers import one_piece_scenario


@pytest.fixture(scope="module")
def robot():
    r = SimRobot(one_piece_scenario(), realism="ideal")
    yield r
    r.close()


@pytest.fixture
def face(robot):
    logger = FaceLogger.get()
    logger.attach(robot)
    yield logger
    logger.detach()


def test_face_logger_is_a_singleton():
    assert FaceLogger.get() is FaceLogger.get()
    with pytest.raises(ConfigurationError, match=r"use FaceLogger\.get\(\)"):
        FaceLogger()


def test_the_head_screen_shows_the_chosen_face_with_its_text(robot, face):
    face.show(Faces.CONCENTRATING, "Picking the red piece")
    screen = robot.sim.screen_texture()
    assert np.array_equal(screen, render_face(Faces.CONCENTRATING, "Picking the red piece"))
    assert not np.array_equal(screen, render_face(Faces.HAPPY, "Picking the red piece"))
    assert not np.array_equal(screen, render_face(Faces.CONCENTRATING, "Picking the blue piece"))
    assert face.current.face == "concentrating" and face.current.time == robot.clock.now()


def test_every_standard_face_is_distinct_and_has_its_text_band():
    faces = Faces.all()
    names = {f.name for f in faces}
    assert {
        "neutral",
        "happy",
        "concentrating",
        "searching",
        "confused",
        "sad",
        "surprised",
    } <= names
    images = [render_face(f) for f in faces]
    for i in range(len(images)):
        assert images[i].shape == (600, 1024, 3) and images[i].dtype == np.uint8
        for j in range(i):
            assert np.abs(images[i].astype(int) - images[j]).sum() > 1000, (faces[i], faces[j])
    # The status text is drawn below the face, not over it.
    plain, texted = render_face(Faces.HAPPY), render_face(Faces.HAPPY, "Done!")
    changed = np.argwhere(np.any(plain != texted, axis=2))
    assert changed[:, 0].min() >= 450


def test_a_users_own_image_and_face_can_be_shown(robot, face):
    own = np.zeros((300, 512, 3), np.uint8)
    own[:, :, 1] = 200
    face.show(own, "my own picture")
    screen = robot.sim.screen_texture()
    assert screen[100, 100].tolist() == [0, 200, 0]
    assert face.current.face == "image"
    wink = Face("wink", eye_open=0.3, mouth_curve=0.4)
    face.show(wink, "custom face")
    assert face.current.face == "wink"
    with pytest.raises(ConfigurationError, match=r"a Face .* or an RGB image"):
        face.show("happy")  # type: ignore[arg-type]
    with pytest.raises(ConfigurationError, match="eye_open"):
        Face("bad", eye_open=3)


def test_face_logger_is_safe_under_concurrent_calls(robot, face):
    errors = []

    def worker(k):
        try:
            for i in range(5):
                f = Faces.all()[(k + i) % len(Faces.all())]
                face.show(f, f"thread {k} call {i}")
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    robot.clock.sleep(0.2)  # the simulation steps meanwhile
    for t in threads:
        t.join(30)
    assert not errors
    # Every call recorded once (the history keeps the last 200: compare the newest 30).
    newest = sorted(s.text for s in list(face.history)[-30:])
    assert newest == sorted(f"thread {k} call {i}" for k in range(6) for i in range(5))
    # The screen holds exactly the last face recorded: show and display are one step.
    last = face.current
    by_name = {f.name: f for f in Faces.all()}
    assert np.array_equal(robot.sim.screen_texture(), render_face(by_name[last.face], last.text))


def test_failure_hook_shows_a_confused_face_with_the_reason(robot, face):
    face.failure(RuntimeError("missed the grasp"))
    assert face.current.face == "confused"
    assert face.current.text == "RuntimeError: missed the grasp"


def test_look_at_pans_toward_the_target(robot, face):
    assert face.look_at((0.6, 0.5, -0.19)).wait(timeout=5).ok
    left = robot.head.pan
    assert left > 0.5  # positive pan is toward the robot's left
    assert face.look_at((0.6, -0.5, -0.19)).wait(timeout=5).ok
    assert robot.head.pan < -0.5
    assert robot.head.pan == pytest.approx(-left, abs=0.02)
    with pytest.raises(ConfigurationError, match="finite point"):
        face.look_at((np.nan, 0, 0))


def test_nod_and_shake_move_the_head(robot, face):
    assert face.look_at((1.0, 0.0, 0.0)).wait(timeout=5).ok
    nods, pans = [], []
    handle = face.nod()
    while not handle.done:
        robot.clock.sleep(0.02)
        nods.append(robot.sim.head_nod())
    assert handle.result.ok and max(abs(n) for n in nods) > 0.1
    assert abs(robot.sim.head_nod()) < 0.02

    centre = robot.head.pan
    handle = face.shake(ShakeOptions(amplitude=0.3, count=2))
    while not handle.done:
        robot.clock.sleep(0.02)
        pans.append(robot.head.pan)
    assert handle.result.ok
    pans = np.array(pans) - centre
    assert pans.max() > 0.26 and pans.min() < -0.26  # the turn is done within 0.03 rad
    swings = np.sum(np.diff(np.sign(pans[np.abs(pans) > 0.1])) != 0)
    assert swings >= 3  # left, right, left, right
    assert robot.head.pan == pytest.approx(centre, abs=0.01)


def test_a_new_pan_overrides_a_shake(robot, face):
    shake = face.shake()
    robot.clock.sleep(0.1)
    turn = robot.head.set_pan(0.2)
    assert turn.wait(timeout=5).ok
    assert shake.result.status is ActionStatus.CANCELLED


def test_without_a_robot_calls_are_logged_not_shown(caplog):
    logger = FaceLogger.get()
    logger.detach()
    with caplog.at_level("INFO", logger="rapidbaxter.hri.face_logger"):
        logger.show(Faces.HAPPY, "nobody is watching")
    assert "nobody is watching" in caplog.text
    assert logger.current.time is None
    result = logger.nod().wait()
    assert result.status is ActionStatus.FAILED and "attach(robot)" in result.message


def test_shake_stays_inside_the_pan_limits():
    g = HeadGeometry.from_description()
    angles = ShakeOptions(amplitude=0.3, count=2).angles(g.upper, g.lower, g.upper)
    assert max(angles) <= g.upper and min(angles) >= g.lower
    assert angles[-1] == pytest.approx(g.upper)
    with pytest.raises(ConfigurationError, match="amplitude > 0"):
        ShakeOptions(amplitude=0).angles(0, g.lower, g.upper)
