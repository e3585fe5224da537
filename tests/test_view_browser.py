"""The live view in a real browser: Debian's Chromium, headless, driven by Playwright
(WebGL in software through SwiftShader). The page loads and draws the robot where it
is, the active state changes as the machine runs, pause stops the robot's clock,
browsers that come late or leave, the recording and the video change nothing, the
recording replays, and cancel ends the run — from an exposed page only with the token."""

import os
import shutil
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rapidbaxter.demos import DemoOptions, run_demo
from rapidbaxter.view import ViewOptions
from rapidbaxter.view.frames import load_recording
from rapidbaxter.view.replay import Replay

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--no-sandbox"]
VIEWPORT = {"width": 1280, "height": 800}

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("processes")]  # as tests/test_ros.py's


@pytest.fixture(scope="module")
def browser():
    if not os.path.exists(CHROMIUM):
        if os.environ.get("RAPIDBAXTER_REQUIRE_BROWSER"):
            pytest.fail(f"no Chromium at {CHROMIUM}: apt-get install chromium")
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Run:
    """A demo with the live view, on a thread of its own."""

    def __init__(self, options: DemoOptions, speed: float | None) -> None:
        self.ready = threading.Event()
        self.view = None
        self.result = None

        def on_view(view) -> None:
            view.robot.set_speed(speed)
            self.view = view
            self.ready.set()

        def run() -> None:
            self.result = run_demo(options, on_view=on_view)

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()
        assert self.ready.wait(120), "the view did not start"

    def join(self):
        self.thread.join(600)
        assert self.result is not None
        return self.result


def _open(browser, url: str):
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(url)
    page.get_by_text("Connected").wait_for(timeout=60_000)
    return page


def _status(page) -> str:
    """The status line: robot time, pacing, tally, active states."""
    return page.locator("p", has_text="active:").first.inner_text()


def _projected_box(view, client_camera) -> tuple[float, float, float, float]:
    """Where the robot's parts should be on the canvas: the client camera's pinhole
    projection (viser's convention is OpenCV's: +z looks ahead, +y down)."""
    visuals = view.page.visuals
    poses = visuals.poses(view.source.frame().joints)
    points = np.concatenate([
        Rotation.from_quat(p.quaternion, scalar_first=True).apply(part.mesh.vertices[::7])
        + p.position for p, part in zip(poses, visuals.parts, strict=True)
    ])  # fmt: skip
    R = Rotation.from_quat(client_camera.wxyz, scalar_first=True).as_matrix()
    cam = (points - client_camera.position) @ R
    cam = cam[cam[:, 2] > 0.05]
    h, w = client_camera.image_height, client_camera.image_width
    f = (h / 2) / np.tan(client_camera.fov / 2)
    u = f * cam[:, 0] / cam[:, 2] + w / 2
    v = f * cam[:, 1] / cam[:, 2] + h / 2
    return float(u.min()), float(v.min()), float(u.max()), float(v.max())


def _still(page, left_of: float) -> np.ndarray:
    """The 3-D canvas left of the panel, once two pictures 0.5 s apart agree (the scene
    has loaded, faded in and been drawn)."""
    import imageio.v3 as iio

    last = None
    for _ in range(40):
        pixels = iio.imread(page.screenshot()).astype(int)[:, : int(left_of), :3]
        if last is not None and np.abs(pixels - last).max() < 8:
            return pixels
        last = pixels
        page.wait_for_timeout(500)
    raise AssertionError("the page never stood still")


def test_the_page_draws_the_run_and_pausing_watching_or_filming_changes_nothing(browser, tmp_path):
    # Each draws on the camera frames it shows; in place, they changed what perception
    # saw (this run watched diverged from the same run alone at 14.7 s, 2 pieces).
    plain = run_demo(DemoOptions("rainbow", pieces=1, seed=5, out=tmp_path / "plain"))
    options = DemoOptions("rainbow", pieces=1, seed=5, out=tmp_path / "watched",
                          view=ViewOptions(port=_free_port()), record=True,
                          video=tmp_path / "watched.mp4")  # fmt: skip
    run = _Run(options, speed=1.0)
    view = run.view
    page = _open(browser, view.url)

    # The robot is drawn where it is: the pixels that change when it is hidden lie in
    # its projection through the browser's own camera.
    view.robot.pause()  # hold it still for the two pictures
    panel = page.get_by_text("Controls").first.bounding_box()
    assert panel is not None
    left_of = panel["x"] - 24
    with_robot = _still(page, left_of)
    page.get_by_text("the robot", exact=True).click()
    without = _still(page, left_of)
    page.get_by_text("the robot", exact=True).click()
    client = next(iter(view.server.get_clients().values()))
    u0, v0, u1, v1 = _projected_box(view, client.camera)
    changed = np.abs(with_robot - without).sum(axis=2) > 40
    ys, xs = np.nonzero(changed)
    assert len(xs) > 0.01 * changed.size, "hiding the robot changed almost nothing"
    margin = 0.1 * max(u1 - u0, v1 - v0)
    inside = (xs > u0 - margin) & (xs < u1 + margin) & (ys > v0 - margin) & (ys < v1 + margin)
    assert inside.mean() > 0.9, ((u0, v0, u1, v1), xs.min(), xs.max(), ys.min(), ys.max())

    # Pause stops the robot's clock (the page says so); resume starts it again.
    t0 = view.robot.clock.now()
    page.wait_for_timeout(1500)
    assert view.robot.clock.now() == t0
    assert "paused" in _status(page)
    page.get_by_role("button", name="Resume").click()
    page.wait_for_timeout(1500)
    assert view.robot.clock.now() > t0
    page.get_by_role("button", name="Pause").click()
    page.wait_for_timeout(1000)
    t1 = view.robot.clock.now()
    page.wait_for_timeout(1000)
    assert view.robot.clock.now() == t1 and view.controls.commands[-1] == "pause"
    page.get_by_role("button", name="Resume").click()

    # The active state changes on the page as the machine runs; a browser that comes
    # late and one that leaves disturb nothing.
    seen = {_status(page)}
    deadline = time.monotonic() + 60
    while len(seen) < 3 and time.monotonic() < deadline:
        page.wait_for_timeout(300)
        seen.add(_status(page))
    assert len(seen) >= 3, seen
    page.get_by_role("button", name="Pause").click()  # the run waits for the late browser
    late = _open(browser, view.url)  # (headless, a tab behind another does not draw)
    assert "active:" in _status(late)
    late.close()
    page.bring_to_front()
    page.get_by_role("button", name="max", exact=True).click()  # the rest as fast as it computes
    page.get_by_role("button", name="Resume").click()
    deadline = time.monotonic() + 10
    while view.robot.paused and time.monotonic() < deadline:
        page.wait_for_timeout(100)
    assert view.robot.speed is None and view.controls.commands[-2:] == ["speed None", "resume"]
    watched = run.join()
    page.close()
    assert watched.outcome == plain.outcome == "success"
    assert watched.sim_seconds == plain.sim_seconds
    events = [(tmp_path / d / "events.jsonl").read_text() for d in ("plain", "watched")]
    assert events[0] == events[1]

    # The video plays at the run's own pace, 15 frames a robot second.
    import imageio_ffmpeg

    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "watched.mp4"))
    assert frames / seconds == pytest.approx(15.0, abs=0.1)
    assert seconds == pytest.approx(watched.sim_seconds, abs=0.5)

    # What it recorded replays: frames through the run, the gripper paths, the states —
    # in the page, where the time slider takes the run back.
    recording = load_recording(tmp_path / "watched")
    times = [f.t for f in recording.frames]
    assert times == sorted(times) and times[-1] == pytest.approx(watched.sim_seconds, abs=0.2)
    assert len(times) > 5 * watched.sim_seconds  # about ten a robot second, at least five
    assert len(recording.paths) >= 4 and {s for _, s, _ in recording.paths} <= {"left", "right"}
    assert any("focus" in a for f in recording.frames for a in f.active)
    seen = [f for f in recording.frames if f.perceived]
    assert seen and seen[0].truth and seen[0].perceived[0].colour == "red"
    replay = Replay(tmp_path / "watched", ViewOptions(port=_free_port()))
    try:
        page = _open(browser, replay.url)
        assert "replay" in _status(page) and "t = 0.0 s" in _status(page)
        middle = times[len(times) // 2]
        replay.slider.value = middle
        page.get_by_text(f"t = {middle:.1f} s").wait_for(timeout=10_000)
        assert "active:" in _status(page)
        page.close()
    finally:
        replay.close()


def test_an_exposed_page_cancels_the_run_only_with_the_token(browser, tmp_path: Path):
    options = DemoOptions("rainbow", pieces=3, seed=2, out=tmp_path / "run",
                          view=ViewOptions(host="0.0.0.0", port=_free_port(), token="t0k3n"))  # fmt: skip
    run = _Run(options, speed=1.0)
    page = _open(browser, run.view.url.replace("0.0.0.0", "127.0.0.1"))
    page.get_by_role("button", name="Cancel the run").click()
    page.get_by_text("the token is wrong").first.wait_for(timeout=10_000)
    assert run.thread.is_alive() and "cancel" not in run.view.controls.commands
    page.get_by_role("textbox").first.fill("t0k3n")  # the panel's one text field
    page.wait_for_timeout(500)
    page.get_by_role("button", name="Cancel the run").click()
    result = run.join()
    page.close()
    assert result.outcome == "cancelled"
    assert result.grasps <= 1 and result.disallowed_contacts == 0
