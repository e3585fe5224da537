"""Faces for Baxter's head screen: simple drawn faces with a status line below.

The thesis (§2.4.5) keeps the face deliberately artificial — big round eyes, brows
and a mouth line — to stay out of the uncanny valley. A :class:`Face` is a handful of
parameters (how open the eyes are, where they look, how the brows tilt, how the
mouth curves), so a user makes a new expression with ``dataclasses.replace`` rather
than by drawing; :func:`render_face` draws one at the screen's 1024 × 600.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from rapidbaxter.errors import ConfigurationError

SCREEN_WIDTH, SCREEN_HEIGHT = 1024, 600  # Baxter's head display, px
STATUS_BAND = 150  # px at the bottom of the screen for the status text
_FACE_CENTRE_Y = (SCREEN_HEIGHT - STATUS_BAND) // 2 + 10
_EYE_DX, _EYE_Y, _EYE_R = 190, _FACE_CENTRE_Y - 25, 72
_MOUTH_Y, _MOUTH_HALF_WIDTH = _FACE_CENTRE_Y + 125, 120
_FEATURE = (24, 32, 48)  # eyes' outline, brows, mouth: dark ink
_EYE_WHITE = (250, 250, 250)
_PUPIL = (30, 40, 60)
_STATUS_BG = (24, 32, 48)
_STATUS_TEXT = (245, 245, 245)


@dataclass(frozen=True)
class Face:
    """An expression, as drawing parameters (left/right are as seen on the screen).

    Attributes:
        name: what the face is called (shown in logs).
        eye_open: eye height over width: 0 closed, 1 round, up to 1.4 wide open.
        gaze: pupil offset (x right, y down), as a fraction of the eye radius, -1..1.
        brow_lift: height of each brow above its resting place, fraction of the eye
            radius (negative lowers it).
        brow_tilt: tilt of each brow, rad; positive raises its inner end (worry,
            sadness), negative lowers it (concentration).
        mouth_curve: mouth curvature, fraction of its half-width: positive smiles,
            negative frowns.
        mouth_open: 0 a line, 1 a round open mouth (surprise).
        mouth_wave: amplitude of a wavy mouth (confusion), fraction of its half-width.
        background: screen colour behind the face, RGB.
    """

    name: str
    eye_open: float = 1.0
    gaze: tuple[float, float] = (0.0, 0.0)
    brow_lift: tuple[float, float] = (0.0, 0.0)
    brow_tilt: tuple[float, float] = (0.0, 0.0)
    mouth_curve: float = 0.15
    mouth_open: float = 0.0
    mouth_wave: float = 0.0
    background: tuple[int, int, int] = (205, 225, 240)

    def __post_init__(self) -> None:
        if not 0.0 <= self.eye_open <= 1.4:
            raise ConfigurationError(f"face {self.name!r}: eye_open must be in 0..1.4")
        if not all(-1.0 <= g <= 1.0 for g in self.gaze):
            raise ConfigurationError(f"face {self.name!r}: gaze components must be in -1..1")
        if not 0.0 <= self.mouth_open <= 1.0:
            raise ConfigurationError(f"face {self.name!r}: mouth_open must be in 0..1")


class Faces:
    """The standard faces, used like logging levels: ``Faces.HAPPY``."""

    NEUTRAL = Face("neutral")
    HAPPY = Face(
        "happy", eye_open=0.85, brow_lift=(0.15, 0.15), mouth_curve=0.45, background=(210, 240, 210)
    )
    CONCENTRATING = Face(
        "concentrating",
        eye_open=0.55,
        gaze=(0.0, 0.35),
        brow_lift=(-0.2, -0.2),
        brow_tilt=(-0.2, -0.2),
        mouth_curve=0.0,
    )
    SEARCHING = Face(
        "searching",
        gaze=(0.7, 0.2),
        brow_lift=(0.25, 0.05),
        mouth_curve=0.05,
        background=(215, 225, 245),
    )
    CONFUSED = Face(
        "confused",
        gaze=(-0.4, -0.4),
        brow_lift=(0.45, -0.15),
        brow_tilt=(0.2, -0.25),
        mouth_curve=0.0,
        mouth_wave=0.12,
        background=(245, 230, 200),
    )
    SAD = Face(
        "sad",
        eye_open=0.8,
        gaze=(0.0, 0.5),
        brow_tilt=(0.4, 0.4),
        mouth_curve=-0.35,
        background=(200, 210, 230),
    )
    SURPRISED = Face(
        "surprised",
        eye_open=1.3,
        brow_lift=(0.35, 0.35),
        mouth_curve=0.0,
        mouth_open=0.8,
        background=(245, 235, 205),
    )
    SLEEPING = Face("sleeping", eye_open=0.0, mouth_curve=0.05, background=(170, 180, 200))

    @classmethod
    def all(cls) -> tuple[Face, ...]:
        """Every standard face, in a stable order."""
        return tuple(v for v in vars(cls).values() if isinstance(v, Face))


def render_face(face: Face, text: str = "") -> np.ndarray:
    """Draw ``face`` with ``text`` below it: an RGB uint8 image, 600 × 1024."""
    img = np.empty((SCREEN_HEIGHT, SCREEN_WIDTH, 3), np.uint8)
    img[:] = face.background
    cx = SCREEN_WIDTH // 2
    for side in (0, 1):  # 0: the eye on the screen's left
        _draw_eye(img, cx + (-1 if side == 0 else 1) * _EYE_DX, face, side)
    _draw_mouth(img, cx, face)
    return with_status(img, text)


def with_status(image: np.ndarray, text: str) -> np.ndarray:
    """``image`` resized to the screen with ``text`` written in the status band."""
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or img.shape[0] < 2 or img.shape[1] < 2:
        raise ConfigurationError(
            f"a screen image must be an H×W×3 RGB array, got shape {img.shape}"
        )
    img = np.ascontiguousarray(img[:, :, :3], dtype=np.uint8)
    if img.shape[:2] != (SCREEN_HEIGHT, SCREEN_WIDTH):
        img = cv2.resize(img, (SCREEN_WIDTH, SCREEN_HEIGHT), interpolation=cv2.INTER_AREA)
    else:
        img = img.copy()
    if not text:
        return img
    band = img[SCREEN_HEIGHT - STATUS_BAND :]
    band[:] = _STATUS_BG
    canvas = Image.fromarray(band)
    draw = ImageDraw.Draw(canvas)
    lines, font = _fit(text, draw)
    heights = [draw.textbbox((0, 0), line, font=font) for line in lines]
    total = sum(b[3] - b[1] for b in heights) + 10 * (len(lines) - 1)
    y = (STATUS_BAND - total) // 2
    for line, box in zip(lines, heights, strict=True):
        w = box[2] - box[0]
        draw.text(
            ((SCREEN_WIDTH - w) // 2 - box[0], y - box[1]), line, font=font, fill=_STATUS_TEXT
        )
        y += box[3] - box[1] + 10
    band[:] = np.asarray(canvas)
    return img


@lru_cache(maxsize=8)
def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    # Pillow's bundled scalable font: no font files to find on the robot's computer.
    return ImageFont.load_default(size=size)


def _fit(
    text: str, draw: ImageDraw.ImageDraw
) -> tuple[list[str], ImageFont.FreeTypeFont | ImageFont.ImageFont]:
    """The largest font (and wrapping into at most two lines) that fits the band."""
    text = " ".join(text.split())
    for size in (56, 48, 42, 36, 30):
        font = _font(size)
        for width in (len(text), *range(len(text) // 2 + 8, 10, -4)):
            lines = textwrap.wrap(text, width=max(width, 1)) or [""]
            if len(lines) <= 2 and all(
                draw.textlength(line, font=font) <= SCREEN_WIDTH - 60 for line in lines
            ):
                return lines, font
    font = _font(30)
    lines = textwrap.wrap(text, width=56, max_lines=2, placeholder=" …")
    return lines, font


def _draw_eye(img: np.ndarray, x: int, face: Face, side: int) -> None:
    y = _EYE_Y
    ry = max(int(_EYE_R * min(face.eye_open, 1.4)), 0)
    if ry < 6:  # closed: a lid line, slightly curved
        cv2.ellipse(img, (x, y), (_EYE_R, 18), 0, 10, 170, _FEATURE, 9, cv2.LINE_AA)
    else:
        cv2.ellipse(img, (x, y), (_EYE_R, ry), 0, 0, 360, _EYE_WHITE, -1, cv2.LINE_AA)
        px = x + int(face.gaze[0] * (_EYE_R - 34))
        py = y + int(face.gaze[1] * max(ry - 34, 0))
        cv2.circle(img, (px, py), min(32, ry - 4), _PUPIL, -1, cv2.LINE_AA)
        cv2.circle(img, (px - 10, py - 10), 8, _EYE_WHITE, -1, cv2.LINE_AA)  # highlight
        cv2.ellipse(img, (x, y), (_EYE_R, ry), 0, 0, 360, _FEATURE, 6, cv2.LINE_AA)
    # The brow: a thick line above the eye, lifted and tilted.
    inner = 1 if side == 0 else -1  # direction from this eye towards the nose
    lift = face.brow_lift[side] * _EYE_R
    base_y = y - max(ry, 40) - 38 - lift
    half = 70
    tilt = face.brow_tilt[side]
    dy = np.tan(tilt) * half
    p_inner = (x + inner * half, int(base_y - dy))
    p_outer = (x - inner * half, int(base_y + dy))
    cv2.line(img, p_outer, p_inner, _FEATURE, 16, cv2.LINE_AA)


def _draw_mouth(img: np.ndarray, cx: int, face: Face) -> None:
    y0, hw = _MOUTH_Y, _MOUTH_HALF_WIDTH
    if face.mouth_open > 0:
        rx = int(hw * (0.55 - 0.2 * face.mouth_open))
        ry = int(hw * 0.5 * face.mouth_open)
        cv2.ellipse(img, (cx, y0), (rx, max(ry, 4)), 0, 0, 360, _FEATURE, -1, cv2.LINE_AA)
        return
    u = np.linspace(-1.0, 1.0, 60)
    # A parabola through the corners: the middle sits lower for a smile (image y down).
    y = y0 + face.mouth_curve * hw * (1 - u**2) - face.mouth_curve * hw * 0.5
    y = y + face.mouth_wave * hw * np.sin(u * 3 * np.pi)
    pts = np.stack([cx + u * hw, y], axis=1).round().astype(np.int32)
    cv2.polylines(img, [pts], False, _FEATURE, 12, cv2.LINE_AA)
