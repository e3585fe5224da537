"""What the pieces are: Lego Duplo 2×4 bricks, each with a fiducial marker.

Shared knowledge of the world, below every layer: the simulator renders these
markers and the perception layer decodes them, and both must agree on the
dictionary, the marker size and how an id encodes a colour.

Marker ids: ``id = 10 * colour_index + k`` for the k-th piece of a colour (k < 10), in
the ArUco ``DICT_4X4_100`` dictionary (4×4 bits decode robustly at the ~30 px a marker
spans in a hand-camera image at 40 cm).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import cv2
import numpy as np

from rapidbaxter.errors import ConfigurationError, UnknownName

# Lego Duplo 2×4 brick, without studs (DESIGN.md: 31.8 × 63.6 × 19.2 mm).
DUPLO_SIZE = (0.0318, 0.0636, 0.0192)  # (short side, long side, height), m
# A Duplo 2×4 weighs about 12 g (kitchen-scale reasoning; not a datasheet figure).
DUPLO_MASS = 0.012

ARUCO_DICTIONARY = cv2.aruco.DICT_4X4_100
IDS_PER_COLOUR = 10
# The marker (black outer edge to edge) on the piece's top face; a one-cell white quiet
# zone surrounds it: 6 cells of 3.75 mm = 22.5 mm marker, 30 mm with the quiet zone.
MARKER_SIZE = 0.0225
MARKER_LABEL_SIZE = 0.030

# Spectrum order (the rainbow demo sorts by this order). RGB of Duplo plastic, approximate.
COLOURS = MappingProxyType(
    {
        "red": (0.80, 0.07, 0.07),
        "orange": (0.95, 0.45, 0.05),
        "yellow": (0.98, 0.80, 0.05),
        "green": (0.10, 0.55, 0.15),
        "blue": (0.05, 0.25, 0.75),
        "purple": (0.45, 0.15, 0.60),
    }
)
COLOUR_NAMES: tuple[str, ...] = tuple(COLOURS)


def check_colour(name: str) -> str:
    if name not in COLOURS:
        raise UnknownName("colour", name, COLOUR_NAMES)
    return name


def marker_id(colour: str, index: int) -> int:
    """Marker id of the ``index``-th piece of ``colour``."""
    c = COLOUR_NAMES.index(check_colour(colour))
    if not 0 <= index < IDS_PER_COLOUR:
        raise ConfigurationError(
            f"at most {IDS_PER_COLOUR} pieces of one colour have markers; "
            f"'{colour}' piece number {index + 1} has none"
        )
    return c * IDS_PER_COLOUR + index


def colour_of_marker(marker: int) -> str | None:
    """The colour a marker id encodes, or None for an id no piece carries."""
    c = marker // IDS_PER_COLOUR
    return COLOUR_NAMES[c] if marker >= 0 and c < len(COLOUR_NAMES) else None


@dataclass(frozen=True)
class PieceType:
    """Geometry of a piece kind. Attributes: size (x, y, z) in m, mass in kg."""

    size: tuple[float, float, float] = DUPLO_SIZE
    mass: float = DUPLO_MASS


def marker_label_image(marker: int, pixels: int = 96) -> np.ndarray:
    """RGB image (uint8) of the label: the ArUco marker with a one-cell white quiet zone."""
    dictionary = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY)
    cells = 8  # 4 data + 2 border + 2 quiet zone
    cell = pixels // cells
    inner = cv2.aruco.generateImageMarker(dictionary, marker, cell * 6)
    label = np.full((cell * cells, cell * cells), 255, np.uint8)
    label[cell : cell * 7, cell : cell * 7] = inner
    return np.repeat(label[:, :, None], 3, axis=2)
