"""``rapidbaxter bench perception``: marker detection and filtering on rendered images.

The ``perception`` workcell (eight pieces, three decoy labels with ids no piece uses,
the ``realistic`` profile: image noise, exposure drift, glare in ~5 % of frames,
camera mount and joint encoder errors). A seeded sweep of views, half at the search
height (camera 0.30 m above the table) and half at a focus distance (0.20 m), each
seen for eight frames by a hand camera brought there by the motion layer. Ground
truth comes from the simulator.

Measured in the same run, so that the filters' effect is measured and not assumed:

- *raw*: every single-frame detection — its pose error, and false positives (an id no
  piece in the cell carries, or a piece id more than 5 cm from that piece);
- *filtered*: what the camera cache (thesis rules, registry) holds after each view —
  its pose errors, false positives, and false negatives (a piece in clear view in at
  least six of the view's frames that the cache does not hold).

And each of them three times, on the same robot (the same seed: the same encoder and
mount errors) and the same views:

- *calibrated* (the top-level figures): the robot calibrated first by
  :func:`rapidbaxter.perception.calibration_run.calibrate`, on another layout of pieces
  (:data:`CALIBRATION_LAYOUT`), so that no marker the sweep measures was fitted;
- *uncalibrated*: the URDF as shipped, the errors reaching perception whole;
- *ideal*: no image noise and no calibration errors, the detector's own error.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from rapidbaxter.errors import RapidBaxterError
from rapidbaxter.geometry import Pose
from rapidbaxter.model import SIDES, KinematicCalibration
from rapidbaxter.motion import ExecutionReport, MoveGroup, PlanningScene
from rapidbaxter.motion.search import BlindSearch, SearchArea, SearchOptions
from rapidbaxter.perception import CameraCache, MarkerDetector, MarkerObservation, MarkerRegistry
from rapidbaxter.perception.calibration_run import calibrate_robot
from rapidbaxter.perception.visibility import in_view
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario import load_scenario
from rapidbaxter.tasks import table_area
from rapidbaxter.workpieces import DUPLO_SIZE

log = logging.getLogger(__name__)

HEIGHTS = {
    "search": 0.30,
    "focus": 0.20,
}  # camera above the table, m (at 0.20 m the fingertips clear it by 6 cm)
FRAMES_PER_VIEW = 8
LABEL_TOP = DUPLO_SIZE[2] / 2 + 0.0002  # the label slab's top face above the piece centre
MISREAD = 0.05  # m: a detection this far from its piece is a false positive


def _errors(est: Pose, truth: Pose) -> tuple[float, float]:
    """(position error in mm, orientation error in degrees)."""
    d = float(np.linalg.norm(est.position - truth.position)) * 1000
    R = truth.rotation.T @ est.rotation
    a = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))))
    return d, a


def _update_ms(packets: int = 2000) -> float:
    """Median time of one cache update with ten markers in the packet."""
    rng = np.random.default_rng(0)
    cache = CameraCache("bench")
    base = rng.uniform([0.3, -0.3, -0.18], [0.8, 0.3, -0.18], (10, 3))
    times = []
    for k in range(packets):
        obs = [
            MarkerObservation(
                i, Pose(base[i] + rng.normal(0, 0.001, 3)), "bench", k * 0.1, 0.3, np.zeros((4, 2))
            )
            for i in range(10)
        ]
        t0 = time.perf_counter()
        cache.update(obs)
        times.append(time.perf_counter() - t0)
    return round(float(np.median(times)) * 1000, 4)


CALIBRATION_LAYOUT = 1000
"""The calibration's pieces are the ``perception`` cell's random pieces drawn with the
seed plus this: the same robot, another layout."""
_SUMMARY = ("position_error_mm", "orientation_error_deg", "false_positives", "false_negatives")


def run(views: int = 24, seed: int = 0) -> dict[str, Any]:
    """The sweep under the ``realistic`` profile with the robot calibrated first; the
    same sweep uncalibrated and under ``ideal`` (no image noise, no calibration
    errors) beside it, to tell the detector's own error from the robot's."""
    calibration, about = calibrate(seed)
    result = _run(views, seed, "realistic", calibration)
    result["calibration"] = about
    uncalibrated = _run(views, seed, "realistic")
    result["uncalibrated"] = {k: uncalibrated[k] for k in _SUMMARY}
    result["uncalibrated"]["raw_position_error_mm"] = uncalibrated["raw"]["position_error_mm"]
    ideal = _run(views, seed, "ideal")
    result["ideal_reference"] = {k: ideal[k] for k in _SUMMARY}
    return result


def calibrate(seed: int) -> tuple[KinematicCalibration, dict[str, Any]]:
    """Calibrate the ``realistic`` robot of ``seed`` on the calibration layout; the
    calibration and what it measured (its fit, its cost, and — from the simulator —
    how far its joint offsets and mounts are from the true errors)."""
    scenario = load_scenario("perception", seed=seed + CALIBRATION_LAYOUT)
    robot = SimRobot(scenario, seed=seed, realism="realistic")
    try:
        wall0, t0 = time.perf_counter(), robot.clock.now()
        result = calibrate_robot(robot, _area(robot))
        sim = robot.sim
        bias = np.concatenate([sim.encoder_bias[s] for s in SIDES])
        offset_error = [
            abs(result.calibration.offset(j) - float(b)) * 1000
            for s in SIDES
            for j, b in zip(sim.desc.arm(s).joints, sim.encoder_bias[s], strict=True)
        ]
        return result.calibration, {
            "views": len(result.views),
            "views_unreached": result.skipped,
            "markers": len(result.markers),
            "residual_px_before": _r(result.residual_px[0]),
            "residual_px_after": _r(result.residual_px[1]),
            "robot_s": _r(robot.clock.now() - t0),
            "wall_s": _r(time.perf_counter() - wall0),
            "joint_offset_error_mrad": {
                "median": _r(np.median(offset_error)),
                "max": _r(np.max(offset_error)),
            },
            "encoder_bias_mrad_median": _r(np.median(np.abs(bias)) * 1000),
        }
    finally:
        robot.close()


def _area(robot: SimRobot) -> SearchArea:
    table = robot.sim.scenario.table
    return table_area((table.center_x, 0.0, table.top_z), table.work_area)


def _run(
    views: int, seed: int, realism: str, calibration: KinematicCalibration | None = None
) -> dict[str, Any]:
    robot = SimRobot("perception", seed=seed, realism=realism, calibration=calibration)
    try:
        return _sweep(robot, views, seed)
    finally:
        robot.close()


def _sweep(robot: SimRobot, views: int, seed: int) -> dict[str, Any]:
    sim = robot.sim
    truth = {
        sim.layout.piece_markers[n]: p @ Pose(np.array([0.0, 0.0, LABEL_TOP]))
        for n, p in sim.piece_poses().items()
    }
    scene = PlanningScene(robot.description)
    scene.add_workcell(robot.workcell)
    groups = {s: MoveGroup(robot, s, scene) for s in SIDES}
    searches = {
        h: BlindSearch(list(groups.values()), SearchOptions(height=z)) for h, z in HEIGHTS.items()
    }
    table = sim.scenario.table
    area = _area(robot)
    registry = MarkerRegistry()
    detector = MarkerDetector()
    rng = np.random.default_rng(seed)
    detect_ms: list[float] = []
    raw: dict[str, dict[str, list[float]]] = {h: {"pos": [], "rot": []} for h in HEIGHTS}
    filt: dict[str, dict[str, list[float]]] = {h: {"pos": [], "rot": []} for h in HEIGHTS}
    raw_fp = filt_fp = filt_fn = raw_fn_frames = frames = 0
    glare0 = sim.cameras.glare_frames
    names = list(HEIGHTS)
    done = 0
    attempts = 0
    while done < views and attempts < 4 * views:
        attempts += 1
        height = names[done % 2]
        # A view over a random point of the table, by the arm on that side.
        target = np.array([rng.uniform(0.35, 0.72), rng.uniform(-0.22, 0.22), table.top_z])
        side = "left" if target[1] > 0 else "right"
        cam_at = target + np.array([0.0, 0.0, HEIGHTS[height]])
        group = groups[side]
        try:
            plan = None
            for ee in searches[height].ee_targets(side, cam_at, area):
                try:
                    plan = group.plan_to_pose(ee)
                    break
                except RapidBaxterError as exc:
                    log.info("view %s at %s: %s", height, np.round(cam_at, 3), exc)
            if plan is None:
                continue
            report = group.execute(plan)
            if not isinstance(report, ExecutionReport) or not report.ok:
                continue
        except RapidBaxterError as exc:
            log.info("view %s at %s: %s", height, np.round(cam_at, 3), exc)
            continue
        done += 1
        robot.clock.sleep(0.2)
        cache = CameraCache(group.arm.camera.name)
        frames_in_view = {mid: 0 for mid in truth}
        for _ in range(FRAMES_PER_VIEW):
            frame = robot.cameras[group.arm.camera.name].capture()
            frames += 1
            t0 = time.perf_counter()
            obs = detector.detect(frame)
            detect_ms.append((time.perf_counter() - t0) * 1000)
            visible = in_view(frame, margin=20.0)
            for mid, pose in truth.items():
                if visible(pose.position):
                    frames_in_view[mid] += 1
            seen = {o.marker_id for o in obs}
            raw_fn_frames += sum(
                1 for mid, pose in truth.items() if visible(pose.position) and mid not in seen
            )
            for o in obs:
                if (
                    o.marker_id not in truth
                    or np.linalg.norm(o.pose.position - truth[o.marker_id].position) > MISREAD
                ):
                    raw_fp += 1
                    continue
                d, a = _errors(o.pose, truth[o.marker_id])
                raw[height]["pos"].append(d)
                raw[height]["rot"].append(a)
            cache.update([o for o in obs if registry.lookup(o.marker_id) is not None])
            robot.clock.sleep(0.1)
        accepted = {t.marker_id: t for t in cache.accepted()}
        for mid, t in accepted.items():
            if mid not in truth or np.linalg.norm(t.position - truth[mid].position) > MISREAD:
                filt_fp += 1
                continue
            d, a = _errors(t.pose, truth[mid])
            filt[height]["pos"].append(d)
            filt[height]["rot"].append(a)
        filt_fn += sum(1 for mid, n in frames_in_view.items() if n >= 6 and mid not in accepted)

    def stats(errs: dict[str, dict[str, list[float]]]) -> tuple[dict[str, Any], dict[str, Any]]:
        pos = {
            h: {
                "median": _r(np.median(e["pos"])),
                "p95": _r(np.percentile(e["pos"], 95)),
                "n": len(e["pos"]),
            }
            if e["pos"]
            else None
            for h, e in errs.items()
        }
        rot = {h: _r(np.median(e["rot"])) if e["rot"] else None for h, e in errs.items()}
        return pos, rot

    pos, rot = stats(filt)
    raw_pos, raw_rot = stats(raw)
    return {
        "detect_ms_median": _r(np.median(detect_ms)),
        "update_ms_10_markers": _update_ms(),
        "position_error_mm": pos,
        "orientation_error_deg": rot,
        "false_positives": filt_fp,
        "false_negatives": filt_fn,
        "frames": frames,
        "views": done,
        "glare_frames": sim.cameras.glare_frames - glare0,
        "raw": {
            "position_error_mm": raw_pos,
            "orientation_error_deg": raw_rot,
            "false_positives": raw_fp,
            "false_negatives_per_frame": raw_fn_frames,
            "detections": sum(len(e["pos"]) for e in raw.values()) + raw_fp,
        },
        "decoys_in_cell": len(sim.scenario.decoys),
    }


def _r(x: Any) -> float:
    return round(float(x), 3)
