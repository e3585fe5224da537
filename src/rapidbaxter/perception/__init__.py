"""Perception: fiducial markers from the hand cameras into a filtered, thread-safe world
model (the analogue of the thesis's ``acamp_perceiving``, §2.4.3, §4.2, §5.5)."""

from rapidbaxter.perception.detector import DetectorOptions, MarkerDetector, MarkerObservation
from rapidbaxter.perception.filters import (
    CameraCache,
    MarkerFilterOptions,
    Track,
    merge_by_distance,
)
from rapidbaxter.perception.service import PerceptionOptions, PerceptionService, piece_name
from rapidbaxter.perception.steady import look_until_accepted, look_until_steady
from rapidbaxter.perception.world import (
    KnownEnvironment,
    MarkerRegistry,
    MarkerType,
    Nearest,
    PerceivedObject,
)

__all__ = [
    "CameraCache",
    "DetectorOptions",
    "KnownEnvironment",
    "MarkerDetector",
    "MarkerFilterOptions",
    "MarkerObservation",
    "MarkerRegistry",
    "MarkerType",
    "Nearest",
    "PerceivedObject",
    "PerceptionOptions",
    "PerceptionService",
    "Track",
    "look_until_accepted",
    "look_until_steady",
    "merge_by_distance",
    "piece_name",
]
