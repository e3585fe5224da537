"""Calibrating the robot: the views the arms take of the table's markers, and the run
that takes them and fits (:func:`~rapidbaxter.perception.calibration.solve`).

The survey looks over the working area from the search height to find markers; a few
of them, seen by both arms where possible, are then looked at by each arm in turn from
every view of :func:`plan_views` while the other arm parks out of the way (standing
over the markers, it was in collision with 36 of 55 views).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import ConfigurationError, RapidBaxterError
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES
from rapidbaxter.motion import ExecutionReport, MoveGroup, PlanningScene
from rapidbaxter.motion.search import BlindSearch, SearchOptions
from rapidbaxter.motion.search_views import FINGER_ROWS, SearchArea
from rapidbaxter.perception.calibration import (
    CalibrationOptions,
    CalibrationResult,
    CalibrationView,
    initial_markers,
    solve,
)
from rapidbaxter.perception.detector import MarkerDetector
from rapidbaxter.robot import CameraFrame, Robot

log = logging.getLogger(__name__)

SURVEY_HEIGHT = 0.32
"""m: the camera above the table while the survey looks for markers."""


def look_at(
    target: FloatArray,
    down: FloatArray,
    distance: float,
    intrinsics: CameraIntrinsics,
    pixel: tuple[float, float],
) -> Pose:
    """The optical frame that sees ``target`` at ``pixel`` from ``distance`` m, its
    orientation ``down`` (3 × 3, z the viewing direction)."""
    ray = np.linalg.inv(intrinsics.matrix()) @ np.array([pixel[0], pixel[1], 1.0])
    ray = down @ (ray / np.linalg.norm(ray))
    return Pose.from_rotation(np.asarray(target) - distance * ray, down)


def plan_views(
    target: FloatArray,
    base: FloatArray,
    intrinsics: CameraIntrinsics,
    options: CalibrationOptions,
    clear_rows: float,
) -> list[Pose]:
    """Optical frames looking at ``target`` (camera poses, world): from each distance,
    straight down and tilted toward each side of ``base`` (a straight-down optical
    rotation), each turned by each of ``options.turns`` about the vertical. The marker
    is put at the middle of the image's rows below ``clear_rows`` (the part the
    fingers leave clear)."""
    pixel = (intrinsics.cx, intrinsics.height * (1 + clear_rows) / 2)
    out = []
    for d in options.distances:
        for tilt in options.tilts:
            for k, turn in enumerate((0.0, *options.turns)):
                about = (math.pi / 2) * (k % 4)  # tilts toward different sides
                R = (
                    Rotation.from_rotvec([0.0, 0.0, turn]).as_matrix()
                    @ base
                    @ Rotation.from_rotvec(
                        [tilt * math.cos(about), tilt * math.sin(about), 0.0]
                    ).as_matrix()
                )
                out.append(look_at(target, R, d, intrinsics, pixel))
                if tilt == 0.0:
                    break  # straight down: one per distance is enough untilted
    return out


# ---------------------------------------------------------------------- on the robot


def capture(robot: Robot, side: str, frames: int, settle: float = 0.3) -> CalibrationView | None:
    """``frames`` images of ``side``'s hand camera with the arm still, its markers'
    corners and the arm's reported joints; None if the arm moved meanwhile."""
    arm = robot.arm(side)
    camera = arm.camera
    robot.clock.sleep(settle)
    start = robot.clock.now()
    got: list[CameraFrame] = []
    sub = camera.subscribe(got.append)
    try:
        q0 = np.array(arm.joint_positions)
        robot.clock.wait_until(lambda: sum(f.stamp >= start for f in got) >= frames, 5.0)
        q1 = np.array(arm.joint_positions)
    finally:
        sub.cancel()
    if np.max(np.abs(q1 - q0)) > 2e-4:
        return None
    detector = MarkerDetector()
    corners: dict[int, list[np.ndarray]] = {}
    for frame in [f for f in got if f.stamp >= start][:frames]:
        for o in detector.detect(frame):
            corners.setdefault(o.marker_id, []).append(o.corners)
    # One set of corners per marker: the per-corner median over the images.
    return CalibrationView(
        side,
        tuple(float(v) for v in (q0 + q1) / 2),
        camera.intrinsics,
        {mid: np.median(np.array(cs), axis=0) for mid, cs in corners.items() if len(cs) >= 2},
    )


def _go(group: MoveGroup, ee: Pose) -> bool:
    try:
        report = group.execute(group.plan_to_pose(ee))
    except RapidBaxterError as exc:
        log.info("calibration view skipped: %s", exc)
        return False
    return isinstance(report, ExecutionReport) and report.ok


def _park(group: MoveGroup) -> None:
    try:
        group.move_to_named("parked")
    except RapidBaxterError as exc:
        log.info("calibration: the %s arm could not park (%s); it stays", group.side, exc)


def _go_any(group: MoveGroup, poses: Sequence[Pose]) -> bool:
    return any(_go(group, ee) for ee in poses)


def calibrate(
    robot: Robot,
    groups: Mapping[str, MoveGroup],
    area: SearchArea,
    options: CalibrationOptions | None = None,
) -> CalibrationResult:
    """Calibrate ``groups``' arms on ``robot``: survey ``area`` from the search height
    to find the markers, choose ``options.markers`` of them (those seen by both arms
    first, then spread out), look at each from every view of :func:`plan_views` with
    each arm that reaches it, and :func:`solve`. The robot must run without a
    calibration (its description the URDF's)."""
    options = options or CalibrationOptions()
    desc = robot.description
    if desc.calibration is not None:
        raise ConfigurationError(
            "this robot runs with a calibration already; calibrate it without one"
        )
    search = BlindSearch(list(groups.values()), SearchOptions(height=SURVEY_HEIGHT))
    geometry = search.geometry
    x, z = area.corner.rotation[:, 0], -area.corner.rotation[:, 2]
    down = np.stack([x, np.cross(z, x), z], axis=1)  # as the search looks
    views: list[CalibrationView] = []
    skipped = 0

    def visit(side: str, poses: Sequence[Pose]) -> None:
        nonlocal skipped
        if not _go_any(groups[side], poses):
            skipped += 1
            return
        v = capture(robot, side, options.frames)
        if v is not None:
            views.append(v)

    for side, cams in search.views(area, tuple(groups)).items():
        for cam_at in cams:
            visit(side, search.ee_targets(side, cam_at, area))
    seen = initial_markers(desc, views) if views else {}
    by: dict[int, set[str]] = {}
    for v in views:
        for mid in v.corners:
            by.setdefault(mid, set()).add(v.side)
    chosen: list[int] = []
    for mid in sorted(seen, key=lambda m: (-len(by[m]), abs(seen[m][1]), m)):
        if len(chosen) == options.markers:
            break
        if all(np.linalg.norm(seen[mid][:2] - seen[c][:2]) > 0.08 for c in chosen):
            chosen.append(mid)
    if not chosen:
        raise ConfigurationError(
            "the survey saw no marker: put a few tagged pieces on the table where the "
            "hand cameras can see them"
        )
    log.info("calibration: looking at markers %s", chosen)
    for side in groups:
        for other in groups:  # out of the way: the arm near the markers is this one
            if other != side:
                _park(groups[other])
        k = robot.arm(side).camera.intrinsics
        for mid in chosen:
            for optical in plan_views(seen[mid][:3], down, k, options, FINGER_ROWS):
                visit(side, [geometry.ee_of_camera(side, optical)])
    result = solve(desc, views, options)
    result.skipped = skipped
    return result


def calibrate_robot(
    robot: Robot, area: SearchArea, options: CalibrationOptions | None = None
) -> CalibrationResult:
    """:func:`calibrate` both arms of ``robot`` over ``area``, with a planning scene of
    the robot's workcell and a move group per arm of its own."""
    scene = PlanningScene(robot.description)
    scene.add_workcell(robot.workcell)
    groups = {s: MoveGroup(robot, s, scene) for s in SIDES}
    return calibrate(robot, groups, area, options)
