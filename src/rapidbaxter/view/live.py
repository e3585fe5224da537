"""The live view: a browser page (served by ``viser``) showing the robot as it reports
itself, what perception believes beside what is true, the trajectory about to run, the
hand cameras with their markers, the head screen, the state machine and its events —
with controls to pause, resume, cancel and pace the run.

The view only reads: the robot's reported joints, cameras' newest frames (no frame is
rendered for it), perception's world model, the move groups' trajectories as they are
sent. It runs on its own thread at :attr:`ViewOptions.rate` and never holds up the run:
what it has not drawn by the next tick it skips.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from rapidbaxter.geometry import Pose
from rapidbaxter.hri import FaceLogger
from rapidbaxter.hri.face_logger import Shown
from rapidbaxter.model import SIDES, Kinematics, load_description
from rapidbaxter.model.visuals import RobotVisuals
from rapidbaxter.perception.detector import MarkerDetector
from rapidbaxter.robot import JointTrajectory, Robot
from rapidbaxter.tasks import Cell, Event, StateMachine
from rapidbaxter.view.controls import Controls, ViewOptions
from rapidbaxter.view.diagram import Diagram, active_nodes
from rapidbaxter.workpieces import COLOURS, DUPLO_SIZE

log = logging.getLogger(__name__)

Truth = Callable[[], dict[str, tuple[Pose, str]]]
"""Where the pieces truly are and their colours (the simulator's referee)."""

CAMERA_EVERY = 0.2
"""Wall s between two redraws of a hand camera (markers detected on each)."""
SCREEN_EVERY = 0.5
"""Wall s between two redraws of the head screen."""
EVENTS_SHOWN = 14
PATH_SAMPLES = 40
ARM_COLOURS = {"left": (66, 133, 244), "right": (234, 67, 53)}


def _rgb255(rgb: tuple[float, ...]) -> tuple[int, int, int]:
    return int(255 * rgb[0]), int(255 * rgb[1]), int(255 * rgb[2])


def _rgb(colour: str) -> tuple[int, int, int]:
    return _rgb255(COLOURS.get(colour, (0.6, 0.6, 0.6)))


class LiveView:
    """Serve the live view of ``robot`` on ``options.host:options.port`` until
    :meth:`close`. :meth:`watch` adds a running cell and its machine."""

    def __init__(
        self, robot: Robot, options: ViewOptions | None = None, truth: Truth | None = None
    ) -> None:
        import viser  # the view's own dependency: imported only when a view is asked for

        self.robot, self.options, self._truth = robot, options or ViewOptions(), truth
        o = self.options
        self.server = viser.ViserServer(host=o.host, port=o.port, verbose=False)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.url = f"http://{o.host}:{self.server.get_port()}"
        self.ticks = 0
        """Page updates so far (the view's rate is ticks over its wall time)."""
        self._machine: StateMachine | None = None
        self._cell: Cell | None = None
        self._diagram: Diagram | None = None
        self._events: collections.deque[str] = collections.deque(maxlen=EVENTS_SHOWN)
        self._events_changed = False
        self._plans: dict[str, tuple[tuple[str, ...], np.ndarray]] = {}
        self._screen: Shown | None = None
        self._lock = threading.Lock()
        self._unsubscribe: list[Callable[[], None]] = []
        self._build_scene()
        self._build_panels()
        self.controls = Controls(self.server, robot, o, self._status_line)
        self._stop = threading.Event()
        self.started = time.perf_counter()
        self._thread = threading.Thread(target=self._loop, name="live-view", daemon=True)
        self._thread.start()
        log.info("live view at %s", self.url)

    # ------------------------------------------------------------------ wiring

    def watch(self, cell: Cell, machine: StateMachine) -> None:
        """Follow ``cell`` (its perception, move groups and event log) and ``machine``."""
        self._cell, self._machine = cell, machine
        self._diagram = Diagram(machine)
        self.controls.machine = machine
        self._unsubscribe.append(cell.ctx.log.subscribe(self._on_event))
        for side, group in cell.ctx.moves.items():
            self._unsubscribe.append(group.sending.subscribe(self._sent_by(side)))
        self._unsubscribe.append(FaceLogger.get().subscribe(self._on_face))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        for u in self._unsubscribe:
            u()
        self.server.stop()

    @property
    def rate(self) -> float:
        """Page updates per wall second so far."""
        return self.ticks / max(time.perf_counter() - self.started, 1e-9)

    def _on_event(self, event: Event) -> None:
        data = ", ".join(f"{k}={v}" for k, v in event.data.items() if k not in ("start",))
        with self._lock:
            self._events.append(f"{event.time:7.2f}  {event.kind:<10} {data}"[:110])
            self._events_changed = True

    def _sent_by(self, side: str) -> Callable[[JointTrajectory], None]:
        def sent(traj: JointTrajectory) -> None:
            q = np.array([p.positions for p in traj.points], dtype=float)
            with self._lock:
                self._plans[side] = (tuple(traj.joint_names), q)

        return sent

    def _on_face(self, shown: Shown) -> None:
        with self._lock:
            self._screen = shown

    # ------------------------------------------------------------------ building

    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        camera = self.server.initial_camera
        camera.position, camera.look_at = (2.3, -1.5, 0.9), (0.5, 0.0, -0.2)
        scene.add_grid("/grid", width=3.0, height=3.0, position=(0.5, 0.0, -0.93))
        for obj in self.robot.workcell:
            tone = (181, 136, 99) if obj.name.startswith("table") else (150, 160, 170)
            scene.add_box(f"/workcell/{obj.name}", color=tone, dimensions=obj.size,
                          position=obj.pose.position, wxyz=obj.pose.quaternion)  # fmt: skip
        self._visuals = RobotVisuals(load_description())
        self._kinematics = Kinematics(self._visuals.desc)
        self._parts = [
            scene.add_mesh_simple(
                f"/robot/{p.name}",
                p.mesh.vertices,
                p.mesh.faces,
                color=_rgb255(p.rgba),
                opacity=p.rgba[3] if p.rgba[3] < 1.0 else None,
                cast_shadow=False,  # drawn at 15 Hz, in software where there is no GPU
                receive_shadow=False,
            )
            for p in self._visuals.parts
        ]
        self._pieces: dict[str, Any] = {}
        self._true: dict[str, Any] = {}
        self._paths: dict[str, Any] = {}

    def _build_panels(self) -> None:
        gui = self.server.gui
        self._status = gui.add_markdown("starting…")
        with gui.add_folder("State machine"):
            self._diagram_html = gui.add_html("<i>no machine yet</i>")
        with gui.add_folder("Cameras and screen"):
            blank = np.zeros((200, 320, 3), np.uint8)
            self._camera_images = {
                s: gui.add_image(blank, label=f"{s} hand camera", format="jpeg") for s in SIDES
            }
            self._screen_image = gui.add_image(blank, label="head screen", format="jpeg")
        with gui.add_folder("Events"):
            self._event_log = gui.add_markdown("")
        with gui.add_folder("Show"):
            self._show_truth = gui.add_checkbox(
                "true pieces (simulator)", initial_value=self._truth is not None,
                disabled=self._truth is None,
            )  # fmt: skip
            self._show_plans = gui.add_checkbox("planned paths", initial_value=True)
            self._show_robot = gui.add_checkbox("the robot", initial_value=True)

            @self._show_robot.on_update
            def _(_: Any) -> None:
                for handle in self._parts:
                    handle.visible = self._show_robot.value

        self._camera_seen: dict[str, float] = {s: -1.0 for s in SIDES}
        self._camera_next = 0.0
        self._screen_next = 0.0
        self._detector = MarkerDetector()
        self._shown_active: list[str] | None = None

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
        self._draw_robot()
        self._draw_pieces()
        self._draw_plans()
        now = time.perf_counter()
        if now >= self._camera_next:
            self._camera_next = now + CAMERA_EVERY
            self._draw_cameras()
        if now >= self._screen_next:
            self._screen_next = now + SCREEN_EVERY
            self._draw_screen()
        self._draw_machine()
        self._status.content = self._status_line()

    def _joints(self) -> dict[str, float]:
        robot, desc = self.robot, self._visuals.desc
        joints = {desc.head_pan: float(robot.head.pan)}
        for side in SIDES:
            arm = robot.arm(side)
            joints.update(zip(arm.joint_names, (float(v) for v in arm.joint_positions),
                              strict=True))  # fmt: skip
            grip = desc.arms[side].gripper
            lo, hi = grip.opening_range
            driver = lo + (hi - lo) * float(arm.gripper.position) / 100.0
            joints[grip.finger_joints[0]] = driver
            mimic = desc.joint(grip.finger_joints[1]).mimic
            joints[grip.finger_joints[1]] = driver * (mimic[1] if mimic else -1.0)
        return joints

    def _draw_robot(self) -> None:
        for handle, pose in zip(self._parts, self._visuals.poses(self._joints()), strict=True):
            handle.position = pose.position
            handle.wxyz = pose.quaternion

    def _draw_pieces(self) -> None:
        scene = self.server.scene
        seen = set()
        if self._cell is not None:
            for obj in self._cell.perception.world.objects():
                seen.add(obj.name)
                handle = self._pieces.get(obj.name)
                if handle is None:
                    handle = self._pieces[obj.name] = scene.add_box(
                        f"/perceived/{obj.name}", color=_rgb(obj.colour), dimensions=obj.size
                    )
                    scene.add_label(f"/perceived/{obj.name}/id", f"{obj.marker_id}",
                                    position=(0.0, 0.0, 0.03))  # fmt: skip
                handle.position, handle.wxyz = obj.pose.position, obj.pose.quaternion
        for name in set(self._pieces) - seen:
            self._pieces.pop(name).remove()
        truth = self._truth() if self._truth is not None and self._show_truth.value else {}
        for name, (pose, colour) in truth.items():
            handle = self._true.get(name)
            if handle is None:
                handle = self._true[name] = scene.add_box(
                    f"/true/{name}", color=_rgb(colour), dimensions=DUPLO_SIZE, wireframe=True
                )
            handle.position, handle.wxyz = pose.position, pose.quaternion
        for name in set(self._true) - set(truth):
            self._true.pop(name).remove()

    def _draw_plans(self) -> None:
        with self._lock:
            plans, self._plans = self._plans, {}
        for side, (names, q) in plans.items():
            idx = np.linspace(0, len(q) - 1, min(PATH_SAMPLES, len(q))).round().astype(int)
            tips = np.array([
                self._kinematics.frame_pose(f"{side}_gripper", dict(zip(names, q[i], strict=True)))
                .position for i in idx
            ])  # fmt: skip
            if len(tips) < 2:
                continue
            old = self._paths.pop(side, None)
            if old is not None:
                old.remove()
            self._paths[side] = self.server.scene.add_line_segments(
                f"/plans/{side}", np.stack([tips[:-1], tips[1:]], axis=1),
                colors=ARM_COLOURS[side], thickness=0.006,
            )  # fmt: skip
        for handle in self._paths.values():
            handle.visible = self._show_plans.value

    def _draw_cameras(self) -> None:
        for side in SIDES:
            frame = self.robot.arm(side).camera.latest()
            if frame is None or frame.stamp == self._camera_seen[side]:
                continue
            self._camera_seen[side] = frame.stamp
            image = np.ascontiguousarray(frame.image)
            for obs in self._detector.detect(frame):
                pts = obs.corners.astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(image, [pts], True, (0, 255, 0), 2)
                x, y = obs.corners[0]
                cv2.putText(image, str(obs.marker_id), (int(x), int(y) - 4),
                            cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 255, 0), 2)  # fmt: skip
            self._camera_images[side].image = cv2.resize(image, (320, 200))

    def _draw_screen(self) -> None:
        with self._lock:
            shown, self._screen = self._screen, None
        if shown is not None and shown.image is not None:
            self._screen_image.image = cv2.resize(shown.image, (320, 188))

    def _draw_machine(self) -> None:
        if self._diagram is not None:
            active = active_nodes(self._diagram.machine)
            if active != self._shown_active:
                self._shown_active = active
                self._diagram_html.content = self._diagram.html()
        with self._lock:
            changed, self._events_changed = self._events_changed, False
            lines = list(self._events)
        if changed:
            self._event_log.content = "```\n" + "\n".join(lines) + "\n```"

    def _status_line(self) -> str:
        t = self.robot.clock.now()
        machine = self._diagram.machine if self._diagram is not None else None
        state = " · ".join(active_nodes(machine)) if machine is not None else "—"
        pacing = self.controls.pacing() if hasattr(self, "controls") else ""
        tally = ""
        if self._cell is not None:
            k = self._cell.ctx.log.tally()
            tally = f" · grasps {k.grasps}, placed {k.placed}, missed {k.missed}"
        return f"**t = {t:.1f} s** · {pacing}{tally}  \nactive: `{state}`"
