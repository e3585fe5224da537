"""FaceLogger: one line anywhere shows a face and a status on Baxter's head.

The one deliberate singleton in rapidbaxter, designed like a logging framework
(thesis §4.3): the head and its screen are one shared resource, the calls are spread
through the program, and their output is for people. So ``FaceLogger.get()`` returns
the one instance from anywhere, and showing a face is one line::

    FaceLogger.get().show(Faces.CONCENTRATING, "Picking the red piece")

Until a robot is attached (``FaceLogger.get().attach(robot)``) calls are logged but
shown nowhere, as a logger without a handler. Every call is safe from any thread.
"""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.hri.faces import Face, Faces, render_face, with_status
from rapidbaxter.hri.gestures import HeadGeometry, ShakeOptions
from rapidbaxter.listeners import Listeners
from rapidbaxter.robot import ActionHandle, ActionResult, ActionStatus, Robot

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Shown:
    """What the screen showed.

    Attributes:
        face: the face's name (``"image"`` for a user's own image).
        text: the status text.
        time: robot time when it was shown, s (None without a robot).
        image: the screen's picture (RGB), as the head displayed it.
    """

    face: str
    text: str
    time: float | None
    image: np.ndarray | None = field(default=None, repr=False, compare=False)


class _NoHead:
    """The handle a gesture returns while no robot is attached: already finished."""

    def __init__(self, what: str) -> None:
        self._result = ActionResult(
            ActionStatus.FAILED,
            f"{what}: no robot attached to the FaceLogger (call FaceLogger.get().attach(robot))",
            0.0,
        )

    @property
    def done(self) -> bool:
        return True

    @property
    def result(self) -> ActionResult:
        return self._result

    def wait(self, timeout: float | None = None) -> ActionResult:
        return self._result

    def cancel(self) -> None:
        pass


class FaceLogger:
    """The head screen and head gestures, behind one shared instance.

    Get it with :meth:`get`; constructing it directly is refused.
    """

    _instance: FaceLogger | None = None
    _instance_lock = threading.Lock()
    _token = object()

    def __init__(self, _token: object = None) -> None:
        if _token is not FaceLogger._token:
            raise ConfigurationError(
                "FaceLogger is a singleton: use FaceLogger.get() instead of FaceLogger()"
            )
        self._lock = threading.RLock()
        self._robot: Robot | None = None
        self._geometry: HeadGeometry | None = None
        self._current = Shown(Faces.NEUTRAL.name, "", None)
        self._last: Face | np.ndarray = Faces.NEUTRAL
        self.history: deque[Shown] = deque(maxlen=200)
        self._listeners: Listeners[Shown] = Listeners()
        """The most recent faces shown, oldest first."""

    @classmethod
    def get(cls) -> FaceLogger:
        """The one FaceLogger."""
        if cls._instance is None:
            with cls._instance_lock:
                if cls._instance is None:
                    cls._instance = cls(cls._token)
        return cls._instance

    # ------------------------------------------------------------------ the robot

    def attach(self, robot: Robot, geometry: HeadGeometry | None = None) -> None:
        """Show faces on ``robot``'s head from now on (replacing any robot before)."""
        geometry = geometry or HeadGeometry.from_description()
        with self._lock:
            self._robot = robot
            self._geometry = geometry
            last, text = self._last, self._current.text
        log.debug("FaceLogger attached to %r", robot)
        self.show(last, text)  # the new screen shows the face of the moment

    def detach(self) -> None:
        """Stop using the robot (calls are logged only, until the next attach)."""
        with self._lock:
            self._robot = None

    @property
    def attached(self) -> bool:
        return self._robot is not None

    @property
    def current(self) -> Shown:
        """The face and text on the screen now."""
        return self._current

    # ------------------------------------------------------------------ faces

    def show(self, face: Face | np.ndarray, text: str = "") -> None:
        """Show ``face`` (a :class:`Face`, or a user's own RGB image) with ``text``."""
        if isinstance(face, Face):
            name = face.name
            image = render_face(face, text)
        elif isinstance(face, np.ndarray):
            name = "image"
            image = with_status(face, text)
        else:
            raise ConfigurationError(
                f"show() takes a Face (e.g. Faces.HAPPY) or an RGB image array, "
                f"not {type(face).__name__}"
            )
        with self._lock:
            robot = self._robot
            shown = Shown(name, text, robot.clock.now() if robot is not None else None, image)
            if robot is not None:
                robot.head.display(image)
            self._current = shown
            self._last = face
            self.history.append(replace(shown, image=None))  # one picture kept: the current
        self._listeners.notify(shown)
        log.info("[%s] %s", name, text)

    def subscribe(self, callback: Callable[[Shown], None]) -> Callable[[], None]:
        """Call ``callback`` with every face shown; returns the unsubscribe function."""
        return self._listeners.subscribe(callback)

    def failure(self, what: str | BaseException, face: Face = Faces.CONFUSED) -> None:
        """The hook for exceptional states (thesis §2.5): a missed grasp, no plan.

        Shows ``face`` with what went wrong, so that the people watching a demo see
        it, and logs it as a warning. Does not move the head: a state that gives up
        can add :meth:`shake`.
        """
        message = str(what) if isinstance(what, str) else f"{type(what).__name__}: {what}"
        log.warning("%s", message)
        self.show(face, message)

    # ------------------------------------------------------------------ gestures

    def look_at(
        self, point: np.ndarray | tuple[float, float, float], speed: float = 1.0
    ) -> ActionHandle:
        """Turn the head toward ``point`` (base frame, m), e.g. where an arm goes next."""
        with self._lock:
            if self._robot is None or self._geometry is None:
                return _NoHead("look_at")
            angle = self._geometry.pan_toward(point)
            return self._robot.head.set_pan(angle, speed)

    def nod(self) -> ActionHandle:
        """Nod once: agreement, "done"."""
        with self._lock:
            if self._robot is None:
                return _NoHead("nod")
            return self._robot.head.nod()

    def shake(self, options: ShakeOptions | None = None) -> ActionHandle:
        """Shake the head (pan left and right, then back): refusal or failure."""
        options = options or ShakeOptions()
        with self._lock:
            if self._robot is None or self._geometry is None:
                return _NoHead("shake")
            g = self._geometry
            angles = options.angles(self._robot.head.pan, g.lower, g.upper)
            return self._robot.head.pan_through(angles, options.speed)
