"""The live view: a browser page (served by ``viser``) showing the robot as it reports
itself, what perception believes beside what is true, the trajectory about to run, the
hand cameras with their markers, the head screen, the state machine and its events —
with controls to pause, resume, cancel and pace the run.

The view only reads: the robot's reported joints, the cameras' newest frames (no frame
is rendered for it), perception's world model, the move groups' trajectories as they
are sent. It runs on its own thread at :attr:`ViewOptions.rate` and never holds up the
run: what it has not drawn by the next tick it skips.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable

import cv2
import numpy as np

from rapidbaxter.hri import FaceLogger
from rapidbaxter.hri.face_logger import Shown
from rapidbaxter.model import SIDES
from rapidbaxter.perception.detector import MarkerDetector
from rapidbaxter.robot import Robot
from rapidbaxter.tasks import Cell, Event, StateMachine
from rapidbaxter.view.controls import Controls, ViewOptions
from rapidbaxter.view.diagram import Diagram, to_dot
from rapidbaxter.view.frames import FrameSource, Truth
from rapidbaxter.view.page import Page

log = logging.getLogger(__name__)

CAMERA_EVERY = 0.2
"""Wall s between two redraws of a hand camera (markers detected on each)."""
SCREEN_EVERY = 0.5
"""Wall s between two redraws of the head screen."""
EVENTS_SHOWN = 14


def event_line(t: float, kind: str, data: dict[str, object]) -> str:
    """One line of the event log as the page shows it."""
    text = ", ".join(f"{k}={v}" for k, v in data.items() if k not in ("t", "kind", "start"))
    return f"{t:7.2f}  {kind:<10} {text}"[:110]


class LiveView:
    """Serve the live view of ``robot`` on ``options.host:options.port`` until
    :meth:`close`. :meth:`watch` adds a running cell and its machine."""

    def __init__(
        self,
        robot: Robot,
        options: ViewOptions | None = None,
        truth: Truth | None = None,
        source: FrameSource | None = None,
        controls: bool = True,
    ) -> None:
        self.robot, self.options = robot, options or ViewOptions()
        self.source = source or FrameSource(robot, truth)
        self.page = Page(self.options, robot.workcell, truth=self.source.truth is not None)
        self.server, self.url = self.page.server, self.page.url
        self.ticks = 0
        """Page updates so far."""
        self._diagram: Diagram | None = None
        self._events: collections.deque[str] = collections.deque(maxlen=EVENTS_SHOWN)
        self._events_changed = False
        self._screen: Shown | None = None
        self._lock = threading.Lock()
        self._unsubscribe: list[Callable[[], None]] = []
        self.controls = Controls(self.server, robot, self.options) if controls else None
        """The control panels (None for a view that only watches, as the sim-server's:
        its clock is the served robot's, which must not stop)."""
        self._camera_seen: dict[str, float] = {s: -1.0 for s in SIDES}
        self._camera_next = self._screen_next = 0.0
        self._detector = MarkerDetector()
        self._shown_active: list[str] | None = None
        self._paths_seen = 0
        self._stop = threading.Event()
        self.started = time.perf_counter()
        self._thread = threading.Thread(target=self._loop, name="live-view", daemon=True)
        self._thread.start()
        log.info("live view at %s", self.url)

    def watch(self, cell: Cell, machine: StateMachine) -> None:
        """Follow ``cell`` (its perception, move groups and event log) and ``machine``."""
        if self.source.cell is None:
            self.source.watch(cell, machine)
        self._diagram = Diagram(to_dot(machine))
        if self.controls is not None:
            self.controls.machine = machine
        self._unsubscribe.append(cell.ctx.log.subscribe(self._on_event))
        self._unsubscribe.append(FaceLogger.get().subscribe(self._on_face))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        for u in self._unsubscribe:
            u()
        self.page.close()

    @property
    def rate(self) -> float:
        """Page updates per wall second so far."""
        return self.ticks / max(time.perf_counter() - self.started, 1e-9)

    def _on_event(self, event: Event) -> None:
        with self._lock:
            self._events.append(event_line(event.time, event.kind, dict(event.data)))
            self._events_changed = True

    def _on_face(self, shown: Shown) -> None:
        with self._lock:
            self._screen = shown

    # ------------------------------------------------------------------ the loop

    def _loop(self) -> None:
        period = 1.0 / self.options.rate
        next_tick = time.perf_counter()
        while not self._stop.is_set():
            try:
                with self.server.atomic():
                    self._tick()
            except Exception:  # a view never takes the run down with it
                log.exception("live view: an update failed (the run goes on)")
            self.ticks += 1
            next_tick = max(next_tick + period, time.perf_counter())
            self._stop.wait(max(0.0, next_tick - time.perf_counter()))

    def _tick(self) -> None:
        page = self.page
        frame = self.source.frame()
        page.draw(frame)
        paths, self._paths_seen = self.source.paths_since(self._paths_seen)
        for _, side, tips in paths:
            page.draw_path(side, tips)
        page.show_paths()
        now = time.perf_counter()
        if now >= self._camera_next:
            self._camera_next = now + CAMERA_EVERY
            self._draw_cameras()
        if now >= self._screen_next:
            self._screen_next = now + SCREEN_EVERY
            with self._lock:
                shown, self._screen = self._screen, None
            if shown is not None and shown.image is not None:
                page.draw_screen(shown.image)
        if self._diagram is not None and frame.active != self._shown_active:
            self._shown_active = frame.active
            page.set_diagram(self._diagram.html(frame.active))
        with self._lock:
            changed, self._events_changed = self._events_changed, False
            lines = list(self._events)
        if changed:
            page.set_events(lines)
        tally = f" · {frame.tally}" if frame.tally else ""
        running = " · ".join(frame.active) or "—"
        pacing = self.controls.pacing() if self.controls is not None else "served in real time"
        page.set_status(f"**t = {frame.t:.1f} s** · {pacing}{tally}  \n"
                        f"active: `{running}`")  # fmt: skip

    def _draw_cameras(self) -> None:
        for side in SIDES:
            frame = self.robot.arm(side).camera.latest()
            if frame is None or frame.stamp == self._camera_seen[side]:
                continue
            self._camera_seen[side] = frame.stamp
            image = frame.image.copy()  # the robot's frame is read-only: draw on a copy
            for obs in self._detector.detect(frame):
                pts = obs.corners.astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(image, [pts], True, (0, 255, 0), 2)
                x, y = obs.corners[0]
                cv2.putText(image, str(obs.marker_id), (int(x), int(y) - 4),
                            cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 255, 0), 2)  # fmt: skip
            self.page.draw_camera(side, image)
