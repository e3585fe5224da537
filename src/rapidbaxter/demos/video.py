"""The demo video: the scene camera, the working arm's hand camera with the markers
perception detects drawn on it, the head screen, and the current state."""

from __future__ import annotations

import threading
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np

from rapidbaxter.perception.detector import MarkerDetector
from rapidbaxter.robot import CameraFrame, SimRobot
from rapidbaxter.tasks import ARM, Event, GraspTally, TaskContext

SIZE = (960, 544)  # frame (width, height): macro-block aligned for H.264
FPS = 15.0  # frames per robot second: the video plays at the run's own speed


BACKLOG = 8
"""Video frames asked for and not yet written at most; one more holds the run up."""


class Recorder:
    """Writes a frame every 1/``FPS`` robot seconds (the scene camera, the active arm's
    newest hand-camera frame with its markers, the head screen, the state).

    The frame is taken on the stepping thread at its instant (the scene captured, the
    hand frame, the screen, the state and the tally) and drawn, composed and encoded on
    a thread of its own: the video shows the same frames and the run does not wait
    for it, unless :data:`BACKLOG` frames are not written yet."""

    def __init__(self, robot: SimRobot, path: Path, ctx: TaskContext, arms: list[str]) -> None:
        self.robot, self.ctx, self.arms = robot, ctx, arms
        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(
            path, fps=FPS, codec="libx264", quality=7, macro_block_size=16
        )
        self._detector = MarkerDetector()  # the writing thread's
        self._state = "starting"
        self._lock = threading.Lock()
        self._closed = False
        self.frames = 0
        self._writing = ThreadPoolExecutor(max_workers=1, thread_name_prefix="video")
        self._backlog = threading.BoundedSemaphore(BACKLOG)
        self._written: list[Future[None]] = []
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
            self._backlog.acquire()
            taken = _Taken.now(self.robot, self.ctx, hand, self._state, later=True)
            self._written = [f for f in self._written if not f.done()]
            self._written.append(self._writing.submit(self._write, taken))
            self.frames += 1

    def _write(self, taken: _Taken) -> None:
        try:
            self._writer.append_data(taken.compose(self._detector))
        finally:
            self._backlog.release()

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
        try:
            for f in self._written:
                f.result()  # a frame that failed to write says so here
        finally:
            self._writing.shutdown()
            self._writer.close()


@dataclass(frozen=True)
class _Taken:
    """What a video frame shows, taken at its instant."""

    scene: Future[np.ndarray] | np.ndarray
    hand: CameraFrame
    screen: np.ndarray
    state: str
    tally: GraspTally
    t: float

    @classmethod
    def now(
        cls, robot: SimRobot, ctx: TaskContext, hand: CameraFrame, state: str, *, later: bool
    ) -> _Taken:
        sim = robot.sim
        camera = sim.layout.scene_camera
        render = sim.render_view_later if later else sim.render_view
        scene = render(camera, 640, 480)
        # The screen's image is replaced, never written into, when the face changes.
        return cls(scene, hand, sim.screen_image, state, ctx.log.tally(), robot.clock.now())

    def compose(self, detector: MarkerDetector) -> np.ndarray:
        scene = self.scene.result() if isinstance(self.scene, Future) else self.scene
        return compose_frame(scene, self.hand, detector, self.screen, self.state, self.tally,
                             self.t)  # fmt: skip


def active_arm(ctx: TaskContext, arms: list[str]) -> str:
    side = ctx.blackboard.get(ARM, "")
    return side if side in arms else arms[0]


def compose_frame(
    scene: np.ndarray,
    hand: CameraFrame,
    detector: MarkerDetector,
    screen: np.ndarray,
    state: str,
    t: GraspTally,
    now: float,
) -> np.ndarray:
    W, H = SIZE
    canvas = np.zeros((H, W, 3), np.uint8)
    canvas[:480, :640] = scene
    image = hand.image.copy()  # the robot's frame is read-only: draw on a copy
    for obs in detector.detect(hand):
        pts = obs.corners.astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(image, [pts], True, (0, 255, 0), 2)
        x, y = obs.corners[0]
        cv2.putText(image, str(obs.marker_id), (int(x), int(y) - 4),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 255, 0), 2)  # fmt: skip
    canvas[:200, 640:] = cv2.resize(image, (320, 200), interpolation=cv2.INTER_AREA)
    canvas[200:388, 640:] = cv2.resize(screen, (320, 188), interpolation=cv2.INTER_AREA)
    lines = [
        f"t = {now:6.1f} s   {state}",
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
    image = _Taken.now(robot, ctx, frame, state, later=False).compose(MarkerDetector())
    iio.imwrite(path, image)
    return image
