import cv2
import pytest

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.workpieces import (
    ARUCO_DICTIONARY,
    COLOUR_NAMES,
    colour_of_marker,
    marker_id,
    marker_label_image,
)


def test_marker_ids_encode_colours():
    for c in COLOUR_NAMES:
        for k in (0, 9):
            assert colour_of_marker(marker_id(c, k)) == c
    assert colour_of_marker(99) is None
    with pytest.raises(ConfigurationError, match="at most 10"):
        marker_id("red", 10)


def test_label_decodes_with_cv2_aruco():
    img = cv2.copyMakeBorder(
        marker_label_image(37), 16, 16, 16, 16, cv2.BORDER_CONSTANT, value=(255,) * 3
    )
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY))
    _, ids, _ = detector.detectMarkers(img)
    assert ids is not None and ids.ravel().tolist() == [37]
