"""Offscreen rendering of the workcell's cameras, with the realism profile's noise.

One ``mujoco.Renderer`` per image size, created on first use (needs an OpenGL
context: set ``MUJOCO_GL=egl`` on a machine without a display), all on one render
thread. The head screen's texture is uploaded to each renderer before it next draws.
"""

from __future__ import annotations

import enum
import math
import queue
import threading
from concurrent.futures import Future, ThreadPoolExecutor

import mujoco
import numpy as np

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.scenario.realism import RealismProfile
from rapidbaxter.sim.workcell_robot import HEAD_SHELL_GROUP


class FrameFate(enum.Enum):
    """What becomes of a camera frame on its way to the robot's computer."""

    DELIVERED = "delivered"
    DROPPED = "dropped"
    FROZEN = "frozen"  # the previous image again, with a new stamp


class FrameFates:
    """Draws each streamed frame's fate with the realism profile's odds."""

    def __init__(self, realism: RealismProfile, rng: np.random.Generator) -> None:
        self._realism = realism
        self._rng = rng

    def draw(self) -> FrameFate:
        r = self._realism
        if not (r.frame_drop_probability or r.frozen_frame_probability):
            return FrameFate.DELIVERED
        u = float(self._rng.random())
        if u < r.frame_drop_probability:
            return FrameFate.DROPPED
        if u < r.frame_drop_probability + r.frozen_frame_probability:
            return FrameFate.FROZEN
        return FrameFate.DELIVERED


def intrinsics(model: mujoco.MjModel, camera: str, width: int, height: int) -> CameraIntrinsics:
    fovy = math.radians(float(model.cam_fovy[model.camera(camera).id]))
    f = (height / 2) / math.tan(fovy / 2)
    # MuJoCo renders a symmetric frustum: the principal point is the image centre.
    return CameraIntrinsics(width, height, f, f, (width - 1) / 2, (height - 1) / 2)


SCENES = 3
"""Scenes captured and not yet drawn at most (each holds MAX_GEOM geoms); a capture
beyond them waits for the render thread."""
MAX_GEOM = 10000


class CameraRenderer:
    """Renders the workcell's cameras on a thread of its own.

    A frame's scene is captured (``mjv_updateScene``: where every geom is) on the
    caller's thread the instant it is asked for; it is drawn, read back and given the
    realism profile's noise on the render thread, in the order asked, while the
    simulation steps on (MuJoCo's renderer and NumPy's big loops let go of the GIL).
    The images, and the noise drawn for them, are the same as rendering on the spot:
    only the wall time changes. Every OpenGL context lives on the render thread.
    """

    def __init__(self, model: mujoco.MjModel, realism: RealismProfile, rng: np.random.Generator):
        self.model = model
        self.realism = realism
        self.rng = rng
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}  # render thread only
        self.glare_frames = 0  # frames given a glare (for the perception benchmark)
        self._stale_textures: dict[tuple[int, int], set[int]] = {}  # render thread only
        self.option = mujoco.MjvOption()
        self.option.geomgroup[HEAD_SHELL_GROUP] = 1
        # The head camera looks out through the head's shell: render without it.
        self.head_option = mujoco.MjvOption()
        self.head_option.geomgroup[HEAD_SHELL_GROUP] = 0
        self._cameras: dict[str, mujoco.MjvCamera] = {}
        self._shells: dict[str, frozenset[int]] = {}
        self._scenes: queue.Queue[mujoco.MjvScene] = queue.Queue()
        self._scenes_made = 0
        self._made_lock = threading.Lock()
        self._thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="camera-render")
        self._closed = False

    # ------------------------------------------------------------------ any thread

    def render(
        self, data: mujoco.MjData, camera: str, width: int, height: int, *, noisy: bool = True
    ) -> np.ndarray:
        """``camera``'s image of ``data`` now (waits for it)."""
        return self.submit(data, camera, width, height, noisy=noisy).result()

    def submit(
        self, data: mujoco.MjData, camera: str, width: int, height: int, *, noisy: bool = True
    ) -> Future[np.ndarray]:
        """``camera``'s image of ``data`` as it is now, drawn on the render thread: the
        scene is captured before this returns, so ``data`` may step on."""
        if self._closed:
            raise RuntimeError("the simulation is closed: no camera renders after close()")
        scene = self._free_scene()
        option = self.head_option if camera == "head_camera" else self.option
        mujoco.mjv_updateScene(
            self.model, data, option, None, self._camera(camera),
            mujoco.mjtCatBit.mjCAT_ALL.value, scene,
        )  # fmt: skip
        _hide(scene, self._shell(camera))
        return self._thread.submit(self._draw, scene, width, height, noisy)

    def mark_texture_changed(self, texture_id: int) -> None:
        """The model's texture ``texture_id`` was written: upload it before the next
        frame (frames asked for before it, drawn after :meth:`drain`, keep the old)."""
        if not self._closed:
            self._thread.submit(self._mark_stale, texture_id)

    def drain(self) -> None:
        """Wait until every frame asked for so far is drawn (before writing a texture
        that those frames must not see)."""
        if not self._closed:
            self._thread.submit(lambda: None).result()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._thread.submit(self._close_renderers).result()
        self._thread.shutdown()

    def _camera(self, name: str) -> mujoco.MjvCamera:
        cam = self._cameras.get(name)
        if cam is None:
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = self.model.camera(name).id
            self._cameras[name] = cam
        return cam

    def _shell(self, name: str) -> frozenset[int]:
        """The geoms of what a hand camera sits in, which it does not draw (the head
        camera's shell is a geom group of its own, the scene camera has none)."""
        shell = self._shells.get(name)
        if shell is None:
            body = int(self.model.cam_bodyid[self.model.camera(name).id])
            shell = (
                frozenset() if name == "head_camera" or body == 0 else rigid_geoms(self.model, body)
            )
            self._shells[name] = shell
        return shell

    def _free_scene(self) -> mujoco.MjvScene:
        with self._made_lock:
            if self._scenes.empty() and self._scenes_made < SCENES:
                self._scenes_made += 1
                return mujoco.MjvScene(self.model, maxgeom=MAX_GEOM)
        return self._scenes.get()

    # ------------------------------------------------------------------ render thread

    def _mark_stale(self, texture_id: int) -> None:
        for stale in self._stale_textures.values():
            stale.add(texture_id)

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        key = (width, height)
        if key not in self._renderers:
            self._renderers[key] = mujoco.Renderer(self.model, height=height, width=width)
            self._stale_textures[key] = set(range(self.model.ntex))
        r = self._renderers[key]
        r._gl_context.make_current()
        for tex in self._stale_textures[key]:
            mujoco.mjr_uploadTexture(self.model, r._mjr_context, tex)
        self._stale_textures[key].clear()
        return r

    def _draw(self, scene: mujoco.MjvScene, width: int, height: int, noisy: bool) -> np.ndarray:
        try:
            r = self._renderer(width, height)
            image = np.empty((height, width, 3), np.uint8)
            mujoco.mjr_render(r._rect, scene, r._mjr_context)
            mujoco.mjr_readPixels(image, None, r._rect, r._mjr_context)
        finally:
            self._scenes.put(scene)
        image = np.ascontiguousarray(image[::-1])  # OpenGL's rows run bottom-up
        p = self.realism
        if noisy and p.glare_probability > 0 and self.rng.random() < p.glare_probability:
            image = _glare(image, self.rng)
            self.glare_frames += 1
        if noisy and (p.image_noise_std > 0 or p.exposure_jitter > 0):
            gain = 1.0 + self.rng.normal(0.0, p.exposure_jitter)
            # In place: one temporary array fewer than image * gain + noise, the same bytes.
            noisy_image = image * gain
            noisy_image += self.rng.normal(0.0, p.image_noise_std, image.shape)
            image = np.clip(noisy_image, 0, 255, out=noisy_image).astype(np.uint8)
        return image

    def _close_renderers(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()


def rigid_geoms(model: mujoco.MjModel, body: int) -> frozenset[int]:
    """The geoms of the bodies rigidly fixed to ``body`` (no joint between them): for a
    hand camera, the wrist, hand, gripper base and the camera's own housing, but not
    the fingers.

    A camera's mount error (the realism profile's) moves the rendering camera a few
    millimetres from its URDF mount, and it can then sit inside these meshes: measured,
    ``harsh`` seed 4's right hand camera, 17 mm back, saw the inside of its wrist as a
    black ring and edges across the image, 31 % of its pixels its own hand (6 % at the
    URDF mount, where none of these geoms shows), and a marker crossed by such an edge
    went unseen. A real camera is never inside the metal around it: its mount error
    moves what it sees, not the view into its housing."""
    root = body
    while model.body_jntnum[root] == 0 and model.body_parentid[root] != 0:
        root = int(model.body_parentid[root])
    rigid = {root}
    for b in range(root + 1, model.nbody):  # a body's children come after it
        if model.body_parentid[b] in rigid and model.body_jntnum[b] == 0:
            rigid.add(b)
    return frozenset(g for g in range(model.ngeom) if model.geom_bodyid[g] in rigid)


def _hide(scene: mujoco.MjvScene, geoms: frozenset[int]) -> None:
    """Make the model's ``geoms`` in ``scene`` fully transparent (not drawn)."""
    if not geoms:
        return
    for i in range(scene.ngeom):
        g = scene.geoms[i]
        if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid in geoms:
            g.rgba[3] = 0.0


def _glare(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A specular reflection: a bright, saturating Gaussian patch."""
    h, w = image.shape[:2]
    cx, cy = rng.uniform(0, w), rng.uniform(0, h)
    radius = rng.uniform(20, 90)
    yy, xx = np.ogrid[:h, :w]
    blob = np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * (radius / 2) ** 2))
    out = image.astype(np.float32) + 300.0 * blob[:, :, None]
    return np.clip(out, 0, 255).astype(np.uint8)
