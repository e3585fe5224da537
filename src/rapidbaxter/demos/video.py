"""The demo video: the scene camera, the working arm's hand camera with the markers
perception detects drawn on it, the head screen, and the current state."""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import cv2
import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np

from rapidbaxter.perception.detector import MarkerDetector
from rapidbaxter.robot import CameraFrame, SimRobot
from rapidbaxter.tasks import ARM, Event, TaskContext

SIZE = (960, 544)  # frame (width, height): macro-block aligned for H.264
FPS = 15.0  # frames per robot second: the video plays at the run's own speed


class Recorder:
    """Writes a frame every 1/``FPS`` robot seconds (the scene camera, the active arm's
    newest hand-camera frame with its markers, the head screen, the state)."""

    def __init__(self, robot: SimRobot, path: Path, ctx: TaskContext, arms: list[str]) -> None:
        self.robot, self.ctx, self.arms = robot, ctx, arms
        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(
            path, fps=FPS, codec="libx264", quality=7, macro_block_size=16
        )
        self._detector = MarkerDetector()
        self._state = "starting"
        self._lock = threading.Lock()
        self._closed = False
        self.frames = 0
        self._unsub = [ctx.log.subscribe(self._on_event)]
        # The hand cameras stream while someone listens: keep the active one streaming.
        self._subs = [robot.arm(s).camera.subscribe(lambda _: None) for s in arms]
        self._timer = robot.every(1.0 / FPS, self._on_tick)

    def _on_event(self, event: Event) -> None:
        if event.kind == "transition":
            self._state = f"{event.data['machine']}: {event.data['target']}"

    def _on_tick(self, now: float) -> None:
        hand = self.robot.arm(active_arm(self.ctx, self.arms)).camera.latest()
        if hand is None:
            return
        with self._lock:
            if self._closed:
                return
            image = compose_frame(self.robot, self.ctx, hand, self._detector, self._state)
            self._writer.append_data(image)
            self.frames += 1

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._timer.cancel()
        for s in self._subs:
            s.cancel()
        for u in self._unsub:
            u()
        self._writer.close()


def active_arm(ctx: TaskContext, arms: list[str]) -> str:
    side = ctx.blackboard.get(ARM, "")
    return side if side in arms else arms[0]


def compose_frame(
    robot: SimRobot, ctx: TaskContext, hand: CameraFrame, detector: MarkerDetector, state: str
) -> np.ndarray:
    W, H = SIZE
    canvas = np.zeros((H, W, 3), np.uint8)
    scene = robot.sim.render_view(robot.sim.layout.scene_camera, 640, 480)
    canvas[:480, :640] = scene
    image = hand.image.copy()  # the robot's frame is read-only: draw on a copy
    for obs in detector.detect(hand):
        pts = obs.corners.astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(image, [pts], True, (0, 255, 0), 2)
        x, y = obs.corners[0]
        cv2.putText(image, str(obs.marker_id), (int(x), int(y) - 4),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 255, 0), 2)  # fmt: skip
    canvas[:200, 640:] = cv2.resize(image, (320, 200), interpolation=cv2.INTER_AREA)
    canvas[200:388, 640:] = cv2.resize(
        robot.sim.screen_image, (320, 188), interpolation=cv2.INTER_AREA
    )
    t = ctx.log.tally()
    lines = [
        f"t = {robot.clock.now():6.1f} s   {state}",
        f"grasps {t.grasps}   missed {t.missed}   placed {t.placed}   skipped {t.skipped}",
    ]
    for i, text in enumerate(lines):
        cv2.putText(canvas, text, (10, 505 + 26 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.65,
                    (255, 255, 255), 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(canvas, hand.camera.replace("_", " "), (648, 20), cv2.FONT_HERSHEY_SIMPLEX,
                0.5, (255, 255, 0), 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(canvas, "head screen", (648, 218), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (255, 255, 0), 1, cv2.LINE_AA)  # fmt: skip
    return canvas


def snapshot(
    robot: SimRobot, path: Path, ctx: TaskContext, arms: list[str], state: str = "done"
) -> Any:
    """The final picture of a run, as a video frame (PNG)."""
    frame = robot.arm(active_arm(ctx, arms)).camera.capture()
    image = compose_frame(robot, ctx, frame, MarkerDetector(), state)
    iio.imwrite(path, image)
    return image
