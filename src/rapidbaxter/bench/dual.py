"""``rapidbaxter bench dual``: both arms in turn against both arms at once.

The same seeded episodes of the ``dual`` scenario run twice: ``sequential`` is the
dual demo as the thesis built it (one arm works, the other waits turned aside);
``parallel`` is ``dual --parallel`` (a loop per arm in a Concurrence, motions
coordinated in time). Everything scored comes from the simulator: pieces sorted,
contacts and disturbed pieces from its audit, the smallest distance between the arms
from its own geometry, and the time each arm stood still while the other moved from
its controllers (an upper bound of "waiting for the other": it includes looking and
closing the gripper).

``path_length_ratio`` compares each joint-space motion the parallel arms made with
the same motion (same start, same goal) planned again afterwards with the other arm
parked, in the workcell alone: the median of actual / alone. ``planning_ms_median``
is the median wall time of planning one motion, coordination included.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rapidbaxter.demos import DemoOptions, DemoResult, run_demo
from rapidbaxter.demos.calibration import calibrate_twin
from rapidbaxter.errors import RobotFailure
from rapidbaxter.model import named_pose
from rapidbaxter.motion import MoveGroup, PlanningScene
from rapidbaxter.motion.plans import MotionRecord
from rapidbaxter.robot import Robot, SimRobot
from rapidbaxter.scenario import load_scenario
from rapidbaxter.tasks import Cell

MODES = ("sequential", "parallel")


@dataclass
class _Episode:
    result: DemoResult
    motion_time: dict[str, float]
    records: dict[str, list[MotionRecord]]
    waited: dict[str, float] = field(default_factory=dict)


def _calibrate(seed: int, scenario: str, realism: str | None, out: Path) -> Path:
    path, _ = calibrate_twin(
        load_scenario(scenario, seed=seed), seed, realism, out / f"calibration-{seed}.json"
    )
    return path


def _episode(
    mode: str,
    seed: int,
    scenario: str,
    realism: str | None,
    out: Path,
    calibration: Path | None = None,
) -> _Episode:
    seen: dict[str, Any] = {}

    def on_end(cell: Cell, robot: Robot) -> None:
        assert isinstance(robot, SimRobot)
        seen["motion_time"] = dict(robot.sim.motion_time)
        seen["records"] = {s: list(g.records) for s, g in cell.ctx.moves.items()}
        c = cell.coordinator
        seen["waited"] = {s: c.stats[s].waited for s in c.stats} if c is not None else {}

    options = DemoOptions(
        "dual", scenario=scenario, seed=seed, realism=realism, out=out / f"{mode}-{seed}",
        parallel=mode == "parallel", calibration=calibration,
    )  # fmt: skip
    result = run_demo(options, on_end=on_end)
    return _Episode(result, seen["motion_time"], seen["records"], seen["waited"])


def _alone_ratio(records: dict[str, list[MotionRecord]], scenario: str, seed: int) -> list[float]:
    """Per joint-space motion: its length / the length of the same motion planned with
    the other arm parked (see the module)."""
    robot = SimRobot(scenario, seed=seed)
    try:
        ratios = []
        for side, recs in records.items():
            other = "right" if side == "left" else "left"
            scene = PlanningScene()
            scene.add_workcell(robot.workcell)
            scene.set_arm(other, np.array(named_pose(scene.desc, "parked", other)))
            group = MoveGroup(robot, side, scene, rng=np.random.default_rng(seed))
            for rec in recs:
                if rec.stage == "cartesian" or rec.length < 1e-3:
                    continue  # a straight line has no other way
                try:
                    alone = group.planner.plan(rec.path[0], [rec.path[-1]]).path
                except RobotFailure:
                    continue  # not plannable without the pieces the run saw: not comparable
                length = float(np.linalg.norm(np.diff(alone, axis=0), axis=1).sum())
                if length > 1e-3:
                    ratios.append(rec.length / length)
        return ratios
    finally:
        robot.close()


def _column(mode: str, episodes: list[_Episode], ratios: list[float]) -> dict[str, Any]:
    results = [e.result for e in episodes]
    sorted_ = sum(r.pieces_sorted for r in results)
    total = sum(r.pieces_total for r in results)
    grasps = sum(r.grasps for r in results)
    missed = sum(r.missed for r in results)
    failed = sum(r.failed for r in results)
    robot_s = sum(r.sim_seconds for r in results)
    still_while_other_moves = {
        side: sum(e.motion_time[other] for e in episodes) / robot_s if robot_s else 0.0
        for side, other in (("left", "right"), ("right", "left"))
    }
    records = [rec for e in episodes for recs in e.records.values() for rec in recs]
    planning = [rec.planning_ms + rec.coordination_ms for rec in records]
    coordination = [rec.coordination_ms for rec in records if mode == "parallel"]
    waited = sum(sum(e.waited.values()) for e in episodes)
    return {
        "pieces_sorted": sorted_,
        "pieces_total": total,
        "grasps": grasps,
        "missed": missed,
        "failed": failed,
        "reliability": round(1.0 - (missed + failed) / grasps, 4) if grasps else 1.0,
        "robot_s_per_piece": round(robot_s / sorted_, 2) if sorted_ else None,
        "pieces_per_minute": round(60.0 * sorted_ / robot_s, 3) if robot_s else 0.0,
        "disallowed_contacts": sum(r.disallowed_contacts for r in results),
        "disturbed_pieces": sum(r.disturbed_pieces for r in results),
        "min_arm_distance_m": round(min(r.min_arm_distance_m for r in results), 4),
        "wait_fraction": {s: round(v, 3) for s, v in still_while_other_moves.items()},
        "coordination_wait_fraction": round(waited / (2 * robot_s), 3) if robot_s else 0.0,
        "planning_ms_median": round(float(np.median(planning)), 2) if planning else None,
        "coordination_ms_median": round(float(np.median(coordination)), 2)
        if coordination
        else None,
        "path_length_ratio": round(float(np.median(ratios)), 3) if ratios else None,
        "path_length_ratio_p90": round(float(np.percentile(ratios, 90)), 3) if ratios else None,
        "outcomes": [r.outcome for r in results],
        "robot_seconds": [r.sim_seconds for r in results],
        "wall_seconds": round(sum(r.wall_seconds for r in results), 1),
    }


def run(
    episodes: int = 10,
    seed: int = 0,
    scenario: str = "dual",
    realism: str | None = "realistic",
    out: Path | None = None,
    workers: int = 1,
    calibrate: bool = False,
) -> dict[str, Any]:
    """Both modes on ``episodes`` seeded episodes (seeds ``seed`` …), ``workers``
    episodes at a time (processes); the JSON of the issue. With ``calibrate``, each
    seed's robot is calibrated first (on a twin), and both modes run with it."""
    loaded = load_scenario(scenario, seed=seed)
    out = out or Path(tempfile.mkdtemp(prefix="bench-dual-"))
    result: dict[str, Any] = {
        "episodes": episodes,
        "scenario": loaded.name,
        "realism": realism or str(loaded.realism),
        "seeds": list(range(seed, seed + episodes)),
        "calibrated": calibrate,
    }
    seeds = result["seeds"]
    jobs = [(mode, s) for mode in MODES for s in seeds]
    if workers > 1:  # episodes are independent and seeded: the same results in any order
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            cal: dict[int, Path] = {}
            if calibrate:
                twins = [(s, scenario, realism, out) for s in seeds]
                cal = dict(zip(seeds, pool.map(_calibrate, *zip(*twins, strict=True)), strict=True))
            args = [(m, s, scenario, realism, out, cal.get(s)) for m, s in jobs]
            done = list(pool.map(_episode, *zip(*args, strict=True)))
    else:
        cal = {s: _calibrate(s, scenario, realism, out) for s in seeds} if calibrate else {}
        done = [_episode(m, s, scenario, realism, out, cal.get(s)) for m, s in jobs]
    by_job = dict(zip(jobs, done, strict=True))
    for mode in MODES:
        runs = [by_job[(mode, s)] for s in result["seeds"]]
        ratios = (
            [x for e, s in zip(runs, result["seeds"], strict=True)
             for x in _alone_ratio(e.records, scenario, s)]
            if mode == "parallel" else []
        )  # fmt: skip
        result[mode] = _column(mode, runs, ratios)
    seq, par = result["sequential"]["pieces_per_minute"], result["parallel"]["pieces_per_minute"]
    result["speedup"] = round(par / seq, 3) if seq else None
    result["out"] = str(out)
    return result
