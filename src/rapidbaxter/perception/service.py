"""The perception service: hand cameras → filtered markers → world model and scene.

It subscribes to both hand cameras through the robot interface and handles each frame
as it arrives (at the cameras' rate, while the arms move): detect the markers, update
that camera's cache, merge the caches (the nearer camera's estimate wins), replace the
:class:`KnownEnvironment` and — at most ``publish_rate`` times a second — the
perceived pieces in the planning scene. Perception pauses per camera or as a whole,
and an id can be excluded while it is held (thesis §4.2: the camera beside the
gripper sees the held piece; the planner would otherwise see two copies).
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.geometry import Pose
from rapidbaxter.model import SIDES
from rapidbaxter.motion import Box, PlanningScene, WorldObject
from rapidbaxter.perception.detector import DetectorOptions, MarkerDetector, MarkerObservation
from rapidbaxter.perception.filters import (
    CameraCache,
    MarkerFilterOptions,
    Track,
    merge_by_distance,
)
from rapidbaxter.perception.visibility import in_view
from rapidbaxter.perception.world import KnownEnvironment, MarkerRegistry, PerceivedObject
from rapidbaxter.robot import CameraFrame, Robot, Subscription
from rapidbaxter.scenario.fixed import table_top_of

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PerceptionOptions:
    """Attributes:
    filters: the marker filters (thesis defaults).
    detector: marker size and detection.
    max_age: s; a frame older than this when it is handled is dropped (stale pose).
    publish_rate: Hz at most of planning-scene updates (each locks the scene).
    still_speed: m/s and rad/s; a frame whose camera moved faster than this since the
        camera's frame before (by their poses) is not looked at: a real hand camera's
        image blurs in motion (at 0.05 m/s and a 10–30 ms exposure, 0.5–1.5 mm at the
        table), and the pose of a moving camera is as uncertain as the joint states'
        timing. ``None``: every frame is used.
    """

    filters: MarkerFilterOptions = field(default_factory=MarkerFilterOptions)
    detector: DetectorOptions = field(default_factory=DetectorOptions)
    max_age: float = 0.5
    publish_rate: float = 10.0
    still_speed: tuple[float, float] | None = (0.05, 0.15)

    def __post_init__(self) -> None:
        if self.max_age <= 0 or self.publish_rate <= 0:
            raise ConfigurationError("max_age and publish_rate must be > 0")
        if self.still_speed is not None and min(self.still_speed) <= 0:
            raise ConfigurationError(
                f"still_speed must be > 0 m/s and rad/s, got {self.still_speed}"
            )


def piece_name(marker_id: int) -> str:
    """The planning-scene name of the piece with marker ``marker_id``."""
    return f"piece_{marker_id}"


class PerceptionService:
    """Runs perception on ``robot``'s hand cameras into ``world`` (and ``scene``)."""

    def __init__(
        self,
        robot: Robot,
        scene: PlanningScene | None = None,
        world: KnownEnvironment | None = None,
        registry: MarkerRegistry | None = None,
        options: PerceptionOptions | None = None,
        cameras: Sequence[str] = SIDES,
    ) -> None:
        self.robot = robot
        self.scene = scene
        self.world = world or KnownEnvironment()
        self.registry = registry or MarkerRegistry()
        self.options = options or PerceptionOptions()
        self._cameras = {side: robot.arm(side).camera for side in cameras}
        filters = self.options.filters
        if filters.table_z is None:  # the table the robot works at
            filters = dataclasses.replace(filters, table_z=table_top_of(robot.workcell))
        self.caches = {c.name: CameraCache(c.name, filters) for c in self._cameras.values()}
        self._detectors = {name: MarkerDetector(self.options.detector) for name in self.caches}
        self._subs: list[Subscription] = []
        self._paused: set[str] = set()
        self._excluded: frozenset[int] = frozenset()
        self._lock = threading.Lock()
        self._last_publish = -np.inf
        self._published: set[str] = set()
        self.stats = {"frames": 0, "dropped_stale": 0, "dropped_moving": 0, "handle_ms": 0.0}
        self._last_pose: dict[str, tuple[float, Pose]] = {}
        self._stamps: dict[str, deque[float]] = {n: deque(maxlen=64) for n in self.caches}
        self._sightings: dict[tuple[str, int], MarkerObservation] = {}
        self._in_camera: dict[tuple[str, int], tuple[float, Pose]] = {}

    # ------------------------------------------------------------------ control

    def start(self) -> PerceptionService:
        """Subscribe to the cameras (frames are handled from the robot's thread)."""
        if not self._subs:
            self._subs = [cam.subscribe(self.handle) for cam in self._cameras.values()]
        return self

    def stop(self) -> None:
        for s in self._subs:
            s.cancel()
        self._subs = []

    def pause(self, camera: str | None = None) -> None:
        """Ignore frames of ``camera`` (a camera name or arm side), or of all cameras."""
        with self._lock:
            self._paused |= set(self.caches) if camera is None else {self._camera(camera)}

    def resume(self, camera: str | None = None) -> None:
        with self._lock:
            self._paused -= set(self.caches) if camera is None else {self._camera(camera)}

    def exclude(self, marker_id: int) -> None:
        """Ignore ``marker_id`` (a held piece) until :meth:`include`; it leaves the world
        model and the scene at once."""
        with self._lock:
            self._excluded = self._excluded | {marker_id}
            for cache in self.caches.values():
                cache.forget(marker_id)
        self._refresh(force_publish=True)

    def restart(self, marker_id: int) -> None:
        """Average ``marker_id`` afresh from the images taken from now on, in every
        camera (see :meth:`CameraCache.restart`): a look from a new view then settles
        on what this view sees within a few images, instead of moving off the old
        views' estimate by a share of the gap at each."""
        now = self.robot.clock.now()
        with self._lock:
            for cache in self.caches.values():
                cache.restart(marker_id, now)

    def include(self, marker_id: int) -> None:
        with self._lock:
            self._excluded = self._excluded - {marker_id}

    @property
    def excluded(self) -> frozenset[int]:
        return self._excluded

    # ------------------------------------------------------------------ frames

    def handle(self, frame: CameraFrame) -> None:
        """One frame: detect, filter, merge, publish."""
        t0 = time.perf_counter()
        with self._lock:
            if frame.camera in self._paused or frame.camera not in self.caches:
                return
            if self.robot.clock.now() - frame.stamp > self.options.max_age:
                self.stats["dropped_stale"] += 1
                return
            if self._moving(frame):
                self.stats["dropped_moving"] += 1
                return
            observations = self._known(self._detectors[frame.camera].detect(frame))
            self.caches[frame.camera].update(observations, self._excluded, in_view(frame))
            to_camera = frame.camera_pose.inverse()
            for obs in observations:
                if obs.marker_id not in self._excluded:
                    self._sightings[frame.camera, obs.marker_id] = obs
                # Held ones too, in the camera's own frame.
                self._in_camera[frame.camera, obs.marker_id] = (obs.stamp, to_camera @ obs.pose)
            self._stamps[frame.camera].append(frame.stamp)
            self.stats["frames"] += 1
        self._refresh()
        with self._lock:  # both camera threads count here
            self.stats["handle_ms"] += (time.perf_counter() - t0) * 1000

    def _moving(self, frame: CameraFrame) -> bool:
        """Whether the camera moved faster than ``still_speed`` since its last frame
        (compared within half a second; the first frame after a gap counts as still)."""
        previous = self._last_pose.get(frame.camera)
        self._last_pose[frame.camera] = (frame.stamp, frame.camera_pose)
        limit = self.options.still_speed
        if limit is None or previous is None:
            return False
        dt = frame.stamp - previous[0]
        if not 0.0 < dt < 0.5:
            return False
        moved = previous[1].inverse() @ frame.camera_pose
        turned = float(np.arccos(np.clip((np.trace(moved.rotation) - 1) / 2, -1.0, 1.0)))
        return float(np.linalg.norm(moved.position)) / dt > limit[0] or turned / dt > limit[1]

    def looked(self, camera: str, since: float, frames: int = 3) -> bool:
        """Whether looking longer from where ``camera`` (a name or arm side) has been
        since ``since`` (robot time) would find nothing more: it has handled ``frames``
        images taken since then, and no marker they showed is waiting to be accepted
        (seen, but in fewer consecutive images than the filter wants)."""
        name = self._camera(camera)
        with self._lock:
            images = sum(1 for stamp in self._stamps[name] if stamp >= since)
            waiting = any(
                not t.accepted and t.stamp >= since for t in self.caches[name].tracks.values()
            )
        return images >= frames and not waiting

    def sighting(self, marker_id: int, since: float, camera: str) -> np.ndarray | None:
        """Where ``camera`` (a name or arm side) last saw the piece with ``marker_id``
        (its centre, m), in one still image taken at ``since`` (robot time) or later,
        before the filters: a quick check of where a piece just put down lies, which
        the filters would accept only after several images. None: no such image of
        that camera has shown it (or the piece is held)."""
        name = self._camera(camera)
        with self._lock:
            obs = self._sightings.get((name, marker_id))
        kind = self.registry.lookup(marker_id)
        if obs is None or obs.stamp < since or kind is None:
            return None
        return (obs.pose @ Pose(np.array([0.0, 0.0, -kind.size[2] / 2]))).position

    def seen_from(self, marker_id: int, camera: str, since: float) -> Pose | None:
        """Where ``camera`` (a name or arm side) saw marker ``marker_id``, in the
        camera's own optical frame, in one still image taken at ``since`` (robot time)
        or later, before the filters; held pieces' markers (excluded, see
        :meth:`exclude`) too. The camera beside the fingers sees the piece they hold,
        which tells how far off its view is, and the piece between them before they
        close (:class:`~rapidbaxter.manipulation.AimAcross`). None: no such image has
        shown it."""
        name = self._camera(camera)
        with self._lock:
            seen = self._in_camera.get((name, marker_id))
        if seen is None or seen[0] < since:
            return None
        return seen[1]

    def _known(self, observations: list[MarkerObservation]) -> list[MarkerObservation]:
        return [o for o in observations if self.registry.lookup(o.marker_id) is not None]

    def _refresh(self, force_publish: bool = False) -> None:
        with self._lock:
            caches = list(self.caches.values())
            merged: list[Track] = caches[0].accepted()
            for cache in caches[1:]:
                merged = merge_by_distance(merged, cache.accepted())
            objects = []
            for t in merged:
                kind = self.registry.lookup(t.marker_id)
                if kind is None or t.marker_id in self._excluded:
                    continue
                # The marker is on the top face: the piece's centre is half its height below.
                centre = t.pose @ Pose(np.array([0.0, 0.0, -kind.size[2] / 2]))
                objects.append(
                    PerceivedObject(
                        t.marker_id, piece_name(t.marker_id), kind.colour, kind.size, centre,
                        t.stamp, t.camera,
                    )
                )  # fmt: skip
        self.world.replace(objects)
        now = self.robot.clock.now()
        if self.scene is not None and (
            force_publish or now - self._last_publish >= 1.0 / self.options.publish_rate
        ):
            self._last_publish = now
            self._publish(objects)

    def _publish(self, objects: list[PerceivedObject]) -> None:
        """Perceived pieces into the planning scene: add or move them, remove the gone
        (but never touch a piece the scene holds as attached)."""
        assert self.scene is not None
        attached = set(self.scene.attached())
        current = self.scene.objects()
        names = set()
        for o in objects:
            if o.name in attached:
                continue
            names.add(o.name)
            old = current.get(o.name)
            if old is not None and _same_place(old.pose, o.pose):
                continue  # each change recompiles the planner's collision data
            self.scene.add(WorldObject(o.name, Box(o.size), o.pose))
        for gone in self._published - names:
            if gone in self.scene.objects():
                self.scene.remove(gone)
        self._published = names

    def _camera(self, name: str) -> str:
        if name in SIDES:
            name = self._cameras[name].name if name in self._cameras else name
        if name not in self.caches:
            raise UnknownName("perception camera", name, sorted(self.caches))
        return name


def _same_place(a: Pose, b: Pose, position: float = 0.001, angle: float = 0.01) -> bool:
    """Within 1 mm and 0.01 rad."""
    if float(np.linalg.norm(a.position - b.position)) > position:
        return False
    return abs(float(a.quaternion @ b.quaternion)) > np.cos(angle / 2)
