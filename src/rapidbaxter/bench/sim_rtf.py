"""``rapidbaxter bench sim``: the simulation's real-time factor.

Three runs of the same seeded episode (both arms sweeping between the untucked
pose and a reach over the table): physics only — the baseline — then with both hand
cameras rendering at 10 Hz through the robot interface, and the bare MuJoCo step
of the same model without controllers or audit (what the framework costs).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from rapidbaxter.model import SIDES, named_pose
from rapidbaxter.robot import CameraFrame, JointTrajectory, SimRobot


def _sweep(robot: SimRobot, seconds: float) -> None:
    """Both arms move back and forth for ``seconds`` of sim time."""
    end = robot.clock.now() + seconds
    home = {s: np.array(named_pose(robot.sim.desc, "untucked", s)) for s in SIDES}
    flip = 1.0
    while robot.clock.now() < end:
        handles = []
        for s in SIDES:
            arm = robot.arm(s)
            goal = home[s] + flip * np.array([0.25, 0.15, 0.0, -0.3, 0.0, 0.3, 0.5])
            traj = JointTrajectory.from_arrays(
                arm.joint_names,
                goal[None],
                times=np.array([1.5]),
                velocities=np.zeros((1, 7)),
                accelerations=np.zeros((1, 7)),
            )
            handles.append(arm.follow(traj))
        for h in handles:
            h.wait(timeout=3.0)
        flip = -flip


def _timed(robot: SimRobot, seconds: float) -> tuple[float, float]:
    """(real-time factor, simulated seconds) of a sweep of at least ``seconds``."""
    t0, s0 = time.perf_counter(), robot.clock.now()
    _sweep(robot, seconds)
    simulated = robot.clock.now() - s0
    return simulated / (time.perf_counter() - t0), simulated


def run(
    seconds: float = 10.0, scenario: str = "rainbow", seed: int = 0, view: bool = False
) -> dict[str, Any]:
    robot = SimRobot(scenario, seed=seed)
    _sweep(robot, 1.0)  # warm-up (mesh cache, first steps)
    physics, physics_seconds = _timed(robot, seconds)
    robot.close()

    robot = SimRobot(scenario, seed=seed)
    frames = {"left": 0, "right": 0}

    def counter(side: str) -> Callable[[CameraFrame], None]:
        def count(_: CameraFrame) -> None:
            frames[side] += 1

        return count

    subs = [robot.arm(s).camera.subscribe(counter(s)) for s in SIDES]
    _sweep(robot, 1.0)
    frames.update(left=0, right=0)
    with_cameras, camera_seconds = _timed(robot, seconds)
    for sub in subs:
        sub.cancel()
    intr = robot.left.camera.intrinsics
    model, data = robot.sim.model, mujoco.MjData(robot.sim.model)
    robot.close()

    n = int(seconds / model.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    bare = seconds / (time.perf_counter() - t0)
    watched = _with_view(scenario, seed, seconds) if view else {}
    return {
        "physics_rtf": round(physics, 3),
        "rtf_with_cameras": round(with_cameras, 3),
        "bare_mujoco_rtf": round(bare, 3),
        "camera_frames": frames,
        "camera_size": [intr.width, intr.height],
        "sim_seconds": {
            "physics": round(physics_seconds, 3),
            "with_cameras": round(camera_seconds, 3),
        },
        "timestep": model.opt.timestep,
        "scenario": scenario,
        **watched,
    }


PAGE_COUNTER = """() => {
  window.__updates = 0;
  let last = null;
  setInterval(() => {
    const p = [...document.querySelectorAll('p')].find(e => e.innerText.includes('active:'));
    const text = p ? p.innerText : '';
    if (text !== last) { window.__updates += 1; last = text; }
  }, 10);
}"""
"""Counts the changes of the status line the page shows (its robot time changes at
each update), read every 10 ms."""


def _with_view(scenario: str, seed: int, seconds: float) -> dict[str, Any]:
    """The cameras' run again, with the live view serving it — and, when Chromium is
    installed, a headless browser drawing it: the simulation's real-time factor, the
    view's updates per wall second and the page's, counted in the page."""
    import shutil
    import socket

    from rapidbaxter.view import LiveView, ViewOptions

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    robot = SimRobot(scenario, seed=seed)
    subs = [robot.arm(s).camera.subscribe(lambda _: None) for s in SIDES]
    view = LiveView(robot, ViewOptions(port=port))
    chromium = shutil.which("chromium")
    out: dict[str, Any] = {}
    try:
        _sweep(robot, 1.0)
        ticks, t0 = view.ticks, time.perf_counter()
        out["rtf_with_cameras_and_view"] = round(_timed(robot, seconds)[0], 3)
        out["view_rate_hz"] = round((view.ticks - ticks) / (time.perf_counter() - t0), 2)
        if chromium is None:
            out["page"] = "no browser: apt-get install chromium to measure the page"
            return out
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=[
                "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--no-sandbox"])  # fmt: skip
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(view.url)
            page.get_by_text("active:").wait_for(timeout=60_000)
            page.wait_for_timeout(2000)  # loaded and drawn
            page.evaluate(PAGE_COUNTER)
            t0 = time.perf_counter()
            rtf = _timed(robot, seconds)[0]
            updates = page.evaluate("window.__updates")
            out["rtf_with_cameras_view_and_browser"] = round(rtf, 3)
            out["page_rate_hz"] = round(updates / (time.perf_counter() - t0), 2)
            out["page"] = "headless Chromium, WebGL in software (SwiftShader), same 2 cores"
            browser.close()
        return out
    finally:
        view.close()
        for sub in subs:
            sub.cancel()
        robot.close()
