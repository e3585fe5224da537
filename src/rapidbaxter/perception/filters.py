"""The marker filters of thesis §4.2/§5.5, one cache per camera.

Per packet (the markers of one image) and per marker, O(1) work:

- a marker is accepted only once it was seen in more than ``add_after`` consecutive
  packets (false positives appear briefly);
- it is removed once it has been missing from ``remove_after`` packets in a row
  (packets of images in which it could have been seen, when the caller says which);
- it is ignored when seen more than ``max_height`` above the table (false positives,
  and pieces already held);
- it is dropped when it jumps: the mean of its last ``jump_window`` position changes
  (a ring buffer, updated recursively) exceeds ``max_mean_jump`` — the thesis allows
  30 cm of change over 50 packets;
- its pose is smoothed by an exponentially weighted moving average (``alpha``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.perception.detector import MarkerObservation
from rapidbaxter.scenario.parts import TABLE_TOP_Z


@dataclass(frozen=True)
class MarkerFilterOptions:
    """The filters' thresholds (thesis §4.2, §5.5 defaults).

    Attributes:
        add_after: accepted after more than this many consecutive packets.
        remove_after: removed after missing from this many packets in a row.
        max_height: m above the table beyond which a marker is ignored.
        table_z: the table top's height in the base frame, m (None: the robot's table,
            which the perception service reads from its workcell; a cache on its
            own takes the scenarios' default, ``TABLE_TOP_Z``).
        jump_window: position changes averaged by the jump filter.
        max_mean_jump: m; the mean change above which a marker is dropped
            (0.30 m / 50 packets).
        alpha: weight of a new observation in the moving average.
    """

    add_after: int = 5
    remove_after: int = 10
    max_height: float = 0.10
    table_z: float | None = None
    jump_window: int = 30
    max_mean_jump: float = 0.30 / 50
    alpha: float = 0.3

    def __post_init__(self) -> None:
        if self.add_after < 0 or self.remove_after < 1 or self.jump_window < 1:
            raise ConfigurationError("add_after ≥ 0, remove_after ≥ 1 and jump_window ≥ 1")
        if not 0.0 < self.alpha <= 1.0:
            raise ConfigurationError(f"alpha must be in (0, 1], got {self.alpha}")


@dataclass
class Track:
    """What one camera's cache knows of one marker."""

    marker_id: int
    position: np.ndarray
    quaternion: np.ndarray
    last_raw: np.ndarray
    stamp: float
    distance: float
    camera: str
    consecutive: int = 1
    missing: int = 0
    accepted: bool = False
    fresh_since: float | None = None
    deltas: np.ndarray = field(default_factory=lambda: np.zeros(0))
    delta_index: int = 0
    delta_sum: float = 0.0

    @property
    def pose(self) -> Pose:
        return Pose(self.position.copy(), self.quaternion.copy())


class CameraCache:
    """The filtered markers of one camera."""

    def __init__(self, camera: str, options: MarkerFilterOptions | None = None) -> None:
        self.camera = camera
        self.options = options or MarkerFilterOptions()
        self._table_z = TABLE_TOP_Z if self.options.table_z is None else self.options.table_z
        self.tracks: dict[int, Track] = {}
        self.packets = 0
        self.dropped = {"height": 0, "jump": 0, "missing": 0}
        """How many observations or tracks each filter has thrown out."""

    def update(
        self,
        observations: list[MarkerObservation],
        excluded: frozenset[int] = frozenset(),
        in_view: Callable[[np.ndarray], bool] | None = None,
    ) -> None:
        """Take one packet: the markers of one image (``excluded`` ids are ignored).

        ``in_view(position)`` says whether a marker there could have been seen in this
        image; a marker out of view is not counted missing (the cache remembers what
        the camera saw before it looked elsewhere). Without it every marker counts, as
        in the thesis."""
        o = self.options
        self.packets += 1
        seen: set[int] = set()
        for obs in observations:
            mid = obs.marker_id
            if mid in excluded or mid in seen:
                continue
            p = np.asarray(obs.pose.position, dtype=float)
            if p[2] - self._table_z > o.max_height:
                self.dropped["height"] += 1
                continue  # above the table: a false positive or a held piece
            seen.add(mid)
            track = self.tracks.get(mid)
            if track is None:
                self.tracks[mid] = Track(
                    mid, p.copy(), np.array(obs.pose.quaternion), p.copy(), obs.stamp,
                    obs.distance, self.camera, deltas=np.zeros(o.jump_window),
                )  # fmt: skip
                self._maybe_accept(self.tracks[mid])
                continue
            delta = float(np.linalg.norm(p - track.last_raw))
            i = track.delta_index
            track.delta_sum += delta - track.deltas[i]
            track.deltas[i] = delta
            track.delta_index = (i + 1) % o.jump_window
            if track.delta_sum / o.jump_window > o.max_mean_jump:
                del self.tracks[mid]  # it jumps about: not a marker on a resting piece
                self.dropped["jump"] += 1
                continue
            track.last_raw = p
            alpha = o.alpha
            if track.fresh_since is not None and obs.stamp >= track.fresh_since:
                alpha, track.fresh_since = 1.0, None  # a restarted average begins here
            track.position = alpha * p + (1 - alpha) * track.position
            track.quaternion = _blend(track.quaternion, np.asarray(obs.pose.quaternion), alpha)
            track.stamp, track.distance = obs.stamp, obs.distance
            track.consecutive += 1
            track.missing = 0
            self._maybe_accept(track)
        for mid in [m for m in self.tracks if m not in seen]:
            track = self.tracks[mid]
            if in_view is not None and not in_view(track.position):
                continue
            track.consecutive = 0
            track.missing += 1
            if track.missing >= o.remove_after:
                del self.tracks[mid]
                self.dropped["missing"] += 1

    def accepted(self) -> list[Track]:
        """The accepted markers, sorted by id."""
        return sorted((t for t in self.tracks.values() if t.accepted), key=lambda t: t.marker_id)

    def restart(self, marker_id: int, since: float) -> None:
        """Start ``marker_id``'s average again at its first observation in an image
        taken at ``since`` or later (the camera has come to a new view: the earlier
        views' errors are not this one's). The track stays accepted, and keeps its
        estimate until then."""
        track = self.tracks.get(marker_id)
        if track is not None:
            track.fresh_since = since

    def forget(self, marker_id: int) -> None:
        self.tracks.pop(marker_id, None)

    def clear(self) -> None:
        self.tracks.clear()

    def _maybe_accept(self, track: Track) -> None:
        if track.consecutive > self.options.add_after:
            track.accepted = True


def merge_by_distance(a: list[Track], b: list[Track]) -> list[Track]:
    """Merge two id-sorted lists, keeping for each id the track of the camera nearer the
    marker (a linear merge)."""
    out: list[Track] = []
    i = j = 0
    while i < len(a) and j < len(b):
        ta, tb = a[i], b[j]
        if ta.marker_id == tb.marker_id:
            out.append(ta if ta.distance <= tb.distance else tb)
            i += 1
            j += 1
        elif ta.marker_id < tb.marker_id:
            out.append(ta)
            i += 1
        else:
            out.append(tb)
            j += 1
    out.extend(a[i:])
    out.extend(b[j:])
    return out


def _blend(q_old: np.ndarray, q_new: np.ndarray, alpha: float) -> np.ndarray:
    """Normalized linear blend of unit quaternions (the nearer sign of ``q_new``)."""
    if float(q_old @ q_new) < 0:
        q_new = -q_new
    q = (1 - alpha) * q_old + alpha * q_new
    return q / np.linalg.norm(q)
