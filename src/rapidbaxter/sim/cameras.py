"""Offscreen rendering of the workcell's cameras, with the realism profile's noise.

One ``mujoco.Renderer`` per image size, created on first use (needs an OpenGL
context: set ``MUJOCO_GL=egl`` on a machine without a display). The head screen's
texture is uploaded to each renderer before it next draws.
"""

from __future__ import annotations

import enum
import math
import os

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


class CameraRenderer:
    def __init__(self, model: mujoco.MjModel, realism: RealismProfile, rng: np.random.Generator):
        self.model = model
        self.realism = realism
        self.rng = rng
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self.last_glare = False
        self.glare_frames = 0  # frames given a glare (for the perception benchmark)
        self._stale_textures: dict[tuple[int, int], set[int]] = {}
        self.option = mujoco.MjvOption()
        self.option.geomgroup[HEAD_SHELL_GROUP] = 1
        # The head camera looks out through the head's shell: render without it.
        self.head_option = mujoco.MjvOption()
        self.head_option.geomgroup[HEAD_SHELL_GROUP] = 0

    def mark_texture_changed(self, texture_id: int) -> None:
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

    def render(
        self, data: mujoco.MjData, camera: str, width: int, height: int, *, noisy: bool = True
    ) -> np.ndarray:
        r = self._renderer(width, height)
        option = self.head_option if camera == "head_camera" else self.option
        r.update_scene(data, camera=camera, scene_option=option)
        image = r.render()
        _release_context()
        p = self.realism
        self.last_glare = False
        if noisy and p.glare_probability > 0 and self.rng.random() < p.glare_probability:
            image = _glare(image, self.rng)
            self.last_glare = True
            self.glare_frames += 1
        if noisy and (p.image_noise_std > 0 or p.exposure_jitter > 0):
            gain = 1.0 + self.rng.normal(0.0, p.exposure_jitter)
            noise = self.rng.normal(0.0, p.image_noise_std, image.shape)
            image = np.clip(image * gain + noise, 0, 255).astype(np.uint8)
        return image

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()


def _glare(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A specular reflection: a bright, saturating Gaussian patch."""
    h, w = image.shape[:2]
    cx, cy = rng.uniform(0, w), rng.uniform(0, h)
    radius = rng.uniform(20, 90)
    yy, xx = np.ogrid[:h, :w]
    blob = np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * (radius / 2) ** 2))
    out = image.astype(np.float32) + 300.0 * blob[:, :, None]
    return np.clip(out, 0, 255).astype(np.uint8)


def _release_context() -> None:
    """Leave no OpenGL context current on this thread. An EGL context can be current on
    one thread at a time, and the simulation is stepped (and renders) from whichever
    thread waits — the main one, a blind search's, a state machine's."""
    if os.environ.get("MUJOCO_GL") == "egl":
        from OpenGL import EGL

        EGL.eglMakeCurrent(
            EGL.eglGetCurrentDisplay(), EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE, EGL.EGL_NO_CONTEXT
        )
