"""``rapidbaxter view runs/<run>/``: a finished run replayed in the live view's page
from its recording, with a time slider to scrub and a play button. What was not
recorded (the camera images, the head screen) is not shown."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from rapidbaxter.view.controls import ViewOptions
from rapidbaxter.view.diagram import Diagram
from rapidbaxter.view.frames import Recording, load_recording
from rapidbaxter.view.live import EVENTS_SHOWN, event_line
from rapidbaxter.view.page import Page


class Replay:
    """Serve the replay of the run in ``run`` until :meth:`close`."""

    def __init__(self, run: Path, options: ViewOptions | None = None) -> None:
        self.recording: Recording = load_recording(run)
        self.options = options or ViewOptions()
        rec = self.recording
        self.page = Page(self.options, rec.workcell, truth=any(f.truth for f in rec.frames))
        self.url = self.page.url
        self._diagram = Diagram(rec.dot)
        gui = self.page.server.gui
        start, end = rec.frames[0].t, rec.frames[-1].t
        with gui.add_folder("Replay", order=-1):
            self.slider = gui.add_slider("robot time (s)", min=start, max=max(end, start + 0.1),
                                         step=0.1, initial_value=start)  # fmt: skip
            self.play = gui.add_button("Play")
            self.pause = gui.add_button("Pause")
        self.playing = False
        self.slider.on_update(lambda _: self.show(float(self.slider.value)))

        @self.play.on_click
        def _(_: Any) -> None:
            self.playing = True

        @self.pause.on_click
        def _(_: Any) -> None:
            self.playing = False

        self.show(start)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="replay", daemon=True)
        self._thread.start()

    def show(self, t: float) -> None:
        """Draw the run as it was at robot time ``t``."""
        rec, page = self.recording, self.page
        frame = rec.at(t)
        with page.server.atomic():
            page.draw(frame)
            for side, tips in rec.paths_at(t).items():
                page.draw_path(side, tips)
            page.set_diagram(self._diagram.html(frame.active))
            past = [e for e in rec.events if e.get("t", 0.0) <= t][-EVENTS_SHOWN:]
            page.set_events([event_line(e["t"], e["kind"], e) for e in past])
            tally = f" · {frame.tally}" if frame.tally else ""
            running = " · ".join(frame.active) or "—"
            page.set_status(f"**t = {frame.t:.1f} s** · replay{tally}  \nactive: `{running}`")

    def _loop(self) -> None:
        period = 1.0 / self.options.rate
        while not self._stop.wait(period):
            if not self.playing:
                continue
            t = min(float(self.slider.value) + period, float(self.slider.max))
            self.slider.value = t  # type: ignore[misc]  # (viser: settable) its update draws
            if t >= float(self.slider.max):
                self.playing = False

    def serve_forever(self) -> None:
        try:
            while not self._stop.is_set():
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        self._stop.set()
        self.page.close()
