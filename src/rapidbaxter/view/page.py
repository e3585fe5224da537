"""The page the live view and the replay both draw: the 3-D scene (workcell, robot
meshes, perceived and true pieces, planned paths) and the panels (status, machine
diagram, cameras and head screen, events, what to show). It knows nothing of where
what it draws comes from."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
import trimesh

from rapidbaxter.model import SIDES, load_description
from rapidbaxter.model.visuals import RobotVisuals
from rapidbaxter.scenario.fixed import FixedObject
from rapidbaxter.view.controls import ViewOptions
from rapidbaxter.view.frames import Frame, PieceView
from rapidbaxter.workpieces import COLOURS

ARM_COLOURS = {"left": (66, 133, 244), "right": (234, 67, 53)}
CAMERA_SIZE = (320, 200)
SCREEN_SIZE = (320, 188)


def _rgb255(rgb: Sequence[float]) -> tuple[int, int, int]:
    return int(255 * rgb[0]), int(255 * rgb[1]), int(255 * rgb[2])


def _rgb(colour: str) -> tuple[int, int, int]:
    return _rgb255(COLOURS.get(colour, (0.6, 0.6, 0.6)))


PAGE_FACES = 1500
"""Triangles a robot part keeps on the page (35 000 in all instead of the simulator's
137 000): a browser without a GPU draws in software. Measured in headless Chromium
(SwiftShader) beside a moving simulation on this 2-core machine, 1280 × 800: the page
showed 0.8 updates a second with the simulator's meshes, 1.4 with these."""


MOVED = 1e-4
"""m (and quaternion components, ≈ 0.01°): a part moved less than this since the page
last placed it is not sent again."""


def _lighter(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    if len(mesh.faces) <= PAGE_FACES:
        return mesh
    return mesh.simplify_quadric_decimation(face_count=PAGE_FACES)


class Page:
    """A viser server drawing :class:`Frame` s."""

    def __init__(
        self, options: ViewOptions, workcell: Sequence[FixedObject], *, truth: bool
    ) -> None:
        import viser  # the view's own dependency: imported only when a view is asked for

        self.options = options
        # viser prints its banner (and "Server stopped") to stdout whatever ``verbose``
        # says: to stderr, so that a command printing JSON (``bench sim --view``)
        # prints only that; the CLI prints the view's address itself.
        with contextlib.redirect_stdout(sys.stderr):
            self.server = viser.ViserServer(host=options.host, port=options.port, verbose=False)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.url = f"http://{options.host}:{self.server.get_port()}"
        self.visuals = RobotVisuals(load_description())
        self._build_scene(workcell)
        self._build_panels(truth)
        self._pieces: dict[str, Any] = {}
        self._true: dict[str, Any] = {}
        self._paths: dict[str, Any] = {}

    def close(self) -> None:
        with contextlib.redirect_stdout(sys.stderr):
            self.server.stop()

    # ------------------------------------------------------------------ building

    def _build_scene(self, workcell: Sequence[FixedObject]) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        # No shadow pass and no environment map: the page must keep up (at 15 Hz) in a
        # browser without a GPU (measured beside a moving simulation, headless Chromium
        # in software: 1.4 page updates a second with the map, 4.1 without).
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(hdri=None)
        camera = self.server.initial_camera
        camera.position, camera.look_at = (2.3, -1.5, 0.9), (0.5, 0.0, -0.2)
        scene.add_grid("/grid", width=3.0, height=3.0, position=(0.5, 0.0, -0.93))
        for obj in workcell:
            tone = (181, 136, 99) if obj.name.startswith("table") else (150, 160, 170)
            scene.add_box(f"/workcell/{obj.name}", color=tone, dimensions=obj.size,
                          position=obj.pose.position, wxyz=obj.pose.quaternion)  # fmt: skip
        meshes = [_lighter(p.mesh) for p in self.visuals.parts]
        # Where the page has each part (infinitely far: not placed yet).
        self._positions = np.full((len(meshes), 3), np.inf)
        self._wxyz = np.full((len(meshes), 4), np.inf)
        self._joints_drawn: dict[str, float] | None = None
        self.parts = [
            scene.add_mesh_simple(
                f"/robot/{p.name}",
                mesh.vertices,
                mesh.faces,
                color=_rgb255(p.rgba),
                opacity=p.rgba[3] if p.rgba[3] < 1.0 else None,
                cast_shadow=False,  # drawn at 15 Hz, in software where there is no GPU
                receive_shadow=False,
            )
            for p, mesh in zip(self.visuals.parts, meshes, strict=True)
        ]

    def _build_panels(self, truth: bool) -> None:
        gui = self.server.gui
        self._status = gui.add_markdown("starting…")
        with gui.add_folder("State machine"):
            self._diagram = gui.add_html("<i>no machine yet</i>")
        with gui.add_folder("Cameras and screen"):
            blank = np.zeros((CAMERA_SIZE[1], CAMERA_SIZE[0], 3), np.uint8)
            self._cameras = {
                s: gui.add_image(blank, label=f"{s} hand camera", format="jpeg") for s in SIDES
            }
            self._screen = gui.add_image(blank, label="head screen", format="jpeg")
        with gui.add_folder("Events"):
            self._events = gui.add_markdown("")
        with gui.add_folder("Show"):
            self.show_truth = gui.add_checkbox(
                "true pieces (simulator)", initial_value=truth, disabled=not truth
            )
            self.show_plans = gui.add_checkbox("planned paths", initial_value=True)
            self.show_robot = gui.add_checkbox("the robot", initial_value=True)

            @self.show_robot.on_update
            def _(_: Any) -> None:
                for handle in self.parts:
                    handle.visible = self.show_robot.value

    # ------------------------------------------------------------------ drawing

    def draw(self, frame: Frame) -> None:
        """The robot and the pieces as ``frame`` has them."""
        if frame.joints != self._joints_drawn:
            self._joints_drawn = dict(frame.joints)
            positions, wxyz = self.visuals.placements(frame.joints)
            # Only the parts that moved: an arm at rest, the torso and the head send
            # nothing (one message per part and pose otherwise, 15 times a second).
            moved = np.flatnonzero(
                (np.abs(positions - self._positions) > MOVED).any(axis=1)
                | (np.abs(wxyz - self._wxyz) > MOVED).any(axis=1)
            )
            for i in moved:
                handle = self.parts[i]
                handle.position, handle.wxyz = positions[i], wxyz[i]
                self._positions[i], self._wxyz[i] = positions[i], wxyz[i]
        self._draw_pieces("perceived", self._pieces, frame.perceived, wireframe=False)
        truth = frame.truth if self.show_truth.value else []
        self._draw_pieces("true", self._true, truth, wireframe=True)

    def _draw_pieces(
        self, root: str, handles: dict[str, Any], pieces: Sequence[PieceView], *, wireframe: bool
    ) -> None:
        scene = self.server.scene
        for piece in pieces:
            handle = handles.get(piece.name)
            if handle is None:
                handle = handles[piece.name] = scene.add_box(
                    f"/{root}/{piece.name}", color=_rgb(piece.colour), dimensions=piece.size,
                    wireframe=wireframe,
                )  # fmt: skip
                if piece.label:
                    scene.add_label(f"/{root}/{piece.name}/id", piece.label,
                                    position=(0.0, 0.0, 0.03))  # fmt: skip
            handle.position, handle.wxyz = piece.pose.position, piece.pose.quaternion
        for name in set(handles) - {p.name for p in pieces}:
            handles.pop(name).remove()

    def draw_path(self, side: str, tips: np.ndarray) -> None:
        """The gripper's path of the trajectory ``side`` runs now ((n, 3) points)."""
        old = self._paths.pop(side, None)
        if old is not None:
            old.remove()
        if len(tips) < 2:
            return
        self._paths[side] = self.server.scene.add_line_segments(
            f"/plans/{side}", np.stack([tips[:-1], tips[1:]], axis=1),
            colors=ARM_COLOURS[side], thickness=0.006, visible=self.show_plans.value,
        )  # fmt: skip

    def show_paths(self) -> None:
        for handle in self._paths.values():
            handle.visible = self.show_plans.value

    def draw_camera(self, side: str, image: np.ndarray) -> None:
        self._cameras[side].image = cv2.resize(image, CAMERA_SIZE)

    def draw_screen(self, image: np.ndarray) -> None:
        self._screen.image = cv2.resize(image, SCREEN_SIZE)

    def set_diagram(self, html: str) -> None:
        self._diagram.content = html

    def set_events(self, lines: Sequence[str]) -> None:
        self._events.content = "```\n" + "\n".join(lines) + "\n```"

    def set_status(self, markdown: str) -> None:
        self._status.content = markdown
