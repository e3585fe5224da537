"""Human-robot interaction: faces on the head screen, head gestures (thesis §2.4.5, §4.3)."""

from rapidbaxter.hri.face_logger import FaceLogger, Shown
from rapidbaxter.hri.faces import Face, Faces, render_face, with_status
from rapidbaxter.hri.gestures import HeadGeometry, ShakeOptions

__all__ = [
    "Face",
    "FaceLogger",
    "Faces",
    "HeadGeometry",
    "ShakeOptions",
    "Shown",
    "render_face",
    "with_status",
]
