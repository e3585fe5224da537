"""``rapidbaxter bench planning``: tabletop pick-and-place planning queries.

Seeded random layouts of the ``cluttered`` workcell (eight pieces, four boxes, three
posts among the pieces and a low wall before each row of boxes). For every
piece on an arm's side, two queries: from the ready pose to the pre-grasp pose 10 cm
above the piece (top-down, closing across its short side), and from there to a place
pose 10 cm above a box on that side, with the pieces and boxes in the planning scene.
Each plan is executed on the simulated robot and every executed trajectory during
which the simulation's contact audit saw any contact (robot with anything, or a piece
pushed) is counted as a collision.

Variants measured in the same run on the same queries and IK goals:

- ``ours``: the straight joint line first, then RRTConnect, OMPL simplification and
  greedy shortcutting (the framework's planner);
- ``ompl_default``: RRTConnect with OMPL's default simplification only;
- ``naive``: IK and a straight joint-space move with no collision checking.

Planning time includes the IK for the goal and, for the planners, simplification.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from rapidbaxter.errors import NoIKSolution, PlanningError, RapidBaxterError
from rapidbaxter.geometry import FloatArray, Pose, yaw_of
from rapidbaxter.model import SIDES, named_pose
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import (
    ArmIK,
    Box,
    IKOptions,
    JointPlanner,
    MoveGroup,
    PlannerOptions,
    PlanningScene,
    WorldObject,
    time_parameterize,
)
from rapidbaxter.motion.planner_options import ompl_default
from rapidbaxter.robot import SimRobot
from rapidbaxter.workpieces import DUPLO_SIZE

log = logging.getLogger(__name__)

VARIANTS = ("ours", "ompl_default", "naive")
WORKCELLS = ("dual", "cluttered")  # as the issue asks; and a harder one with obstacles
APPROACH = 0.10  # m above a piece's top / a box's rim
GRASP_IK = IKOptions(tool_axis="half_turn")  # a parallel gripper on a 2x4 brick


@dataclass(frozen=True)
class Query:
    side: str
    kind: str  # "pregrasp" or "place"
    target: Pose


@dataclass
class _Outcome:
    side: str
    ok: bool
    ms: float
    ratio: float | None = None
    collided: bool = False
    stage: str = ""
    free_line: bool = False  # the straight joint line from start to the goal reached is free


def _scene(robot: SimRobot) -> PlanningScene:
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    for name, pose in robot.sim.piece_poses().items():  # ground truth: this is a benchmark
        scene.add(WorldObject(name, Box(DUPLO_SIZE), pose))
    return scene


def _feasible(scene: PlanningScene, ik: ArmIK, pose: Pose, rng: np.random.Generator) -> bool:
    """Whether some collision-free IK solution exists (100 random starts): a query no
    arm can reach without touching something is not a planning problem."""
    single = IKOptions(tool_axis="half_turn", max_attempts=1)
    for _ in range(100):
        try:
            q = ik.solve(pose, rng.uniform(ik.lower, ik.upper), single, rng)
        except NoIKSolution:
            continue
        if scene.is_free(ik.side, q):
            return True
    return False


def _queries(robot: SimRobot, scene: PlanningScene) -> tuple[list[list[Query]], int]:
    """Per piece, the [pregrasp, place] pair for the arm on the piece's side (or the
    other arm when only that one can do both); and how many pieces neither arm can."""
    sim = robot.sim
    rng = np.random.default_rng(0)
    iks = {s: ArmIK(s, scene.desc) for s in SIDES}
    boxes: dict[str, list[Pose]] = {s: [] for s in SIDES}
    for spec in sim.scenario.boxes:
        x, y, z = sim.scenario.table_to_base(spec.x, spec.y, spec.size[2] + APPROACH)
        pose = Pose.from_rotation(np.array([x, y, z]), top_down_rotation(spec.yaw))
        boxes["left" if y > 0 else "right"].append(pose)
    out, dropped = [], 0
    for k, (_, pose) in enumerate(sorted(sim.piece_poses().items())):
        R = pose.rotation
        yaw = yaw_of(R)
        above = pose.position + np.array([0.0, 0.0, DUPLO_SIZE[2] / 2 + APPROACH])
        pre = Pose.from_rotation(above, top_down_rotation(yaw + np.pi / 2))
        own = "left" if pose.position[1] > 0 else "right"
        for side in (own, "right" if own == "left" else "left"):
            place = boxes[side][k % len(boxes[side])]
            if _feasible(scene, iks[side], pre, rng) and _feasible(scene, iks[side], place, rng):
                out.append([Query(side, "pregrasp", pre), Query(side, "place", place)])
                break
        else:
            dropped += 1
    return out, dropped


def _touches(robot: SimRobot, since: float) -> bool:
    audit = robot.sim.audit
    return any(r.start >= since for r in audit.records) or any(
        d.time >= since for d in audit.disturbances
    )


def _execute(robot: SimRobot, group: MoveGroup, path: FloatArray) -> bool:
    """Run ``path`` (timed by toppra); True if anything was touched meanwhile."""
    t0 = robot.clock.now()
    traj = time_parameterize(
        group.joint_names,
        path,
        group._vmax,
        group.options.timing,
        position_limits=(group.ik.lower, group.ik.upper),
    )
    robot.arm(group.side).follow(traj).wait(timeout=(traj.duration or 0.0) + 10)
    robot.clock.sleep(0.3)
    return _touches(robot, t0)


def _reset(robot: SimRobot, group: MoveGroup, q: FloatArray) -> None:
    """Back to ``q`` between queries: planned when possible; straight when a naive move
    has left the arm in something (then the planner cannot start)."""
    try:
        group.move_to_joints(q)
    except RapidBaxterError as exc:
        log.info("reset of the %s arm: %s; moving straight", group.side, exc)
        here = np.clip(group.sync(), group.ik.lower, group.ik.upper)
        _execute(robot, group, np.array([here, q]))


def _run_variant(
    variant: str, workcell: str, seed: int, planning_time: float
) -> tuple[list[_Outcome], int]:
    """The variant's outcomes on one layout, and how many of its pieces were dropped."""
    robot = SimRobot(workcell, seed=seed, realism="ideal")
    try:
        scene = _scene(robot)
        groups = {s: MoveGroup(robot, s, scene) for s in SIDES}
        options = PlannerOptions(planning_time=planning_time)
        planners = {
            s: JointPlanner(
                scene, s, options if variant != "ompl_default" else ompl_default(options)
            )
            for s in SIDES
        }
        ready = {s: np.array(named_pose(scene.desc, "ready", s)) for s in SIDES}
        outcomes = []
        pairs, dropped = _queries(robot, scene)
        for pair in pairs:
            side = pair[0].side
            g, planner = groups[side], planners[side]
            _reset(robot, g, ready[side])
            start = g.sync()
            for q in pair:
                t0 = time.perf_counter()
                try:
                    goals = g.ik_goals(q.target, start, GRASP_IK)
                except NoIKSolution:
                    outcomes.append(_Outcome(side, False, (time.perf_counter() - t0) * 1000))
                    break
                if variant == "naive":
                    path = np.array([start, goals[0]])
                    stage = "naive"
                else:
                    try:
                        res = planner.plan(start, goals)
                    except PlanningError as exc:
                        log.info("%s: %s %s failed: %s", variant, side, q.kind, exc)
                        outcomes.append(_Outcome(side, False, (time.perf_counter() - t0) * 1000))
                        break
                    path, stage = res.path, res.stage
                ms = (time.perf_counter() - t0) * 1000
                length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
                straight = float(np.linalg.norm(path[-1] - path[0]))
                free_line = g.planner.segment_free(path[0], path[-1])
                collided = _execute(robot, g, path)
                outcomes.append(
                    _Outcome(
                        side, True, ms, length / max(straight, 1e-9), collided, stage, free_line
                    )
                )
                start = g.sync()
            _reset(robot, g, ready[side])  # not measured
        return outcomes, dropped
    finally:
        robot.close()


def _median(values: list[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return round(float(np.median(v)), 3) if v else None


def run(scenes: int = 8, seed: int = 0, planning_time: float = 1.0) -> dict[str, Any]:
    """Measure the three variants on the queries of ``scenes`` random layouts of each
    workcell: ``dual`` (pieces and boxes) at the top level, ``cluttered`` nested."""
    out: dict[str, Any] = {}
    for workcell in WORKCELLS:
        result = _run_workcell(workcell, scenes, seed, planning_time)
        if workcell == WORKCELLS[0]:
            out.update(result)
        else:
            out[workcell] = result
    return out


def _run_workcell(workcell: str, scenes: int, seed: int, planning_time: float) -> dict[str, Any]:
    out: dict[str, Any] = {"workcell": workcell}
    dropped = 0
    for variant in VARIANTS:
        outcomes: list[_Outcome] = []
        for k in range(scenes):
            got, lost = _run_variant(variant, workcell, seed + k, planning_time)
            outcomes += got
            if variant == "ours":  # the same layouts for every variant: count once
                dropped += lost
        ok = [o for o in outcomes if o.ok]
        ms = np.array([o.ms for o in outcomes])
        entry = {
            "success_rate": round(len(ok) / len(outcomes), 4),
            "median_ms": round(float(np.median(ms)), 2),
            "p95_ms": round(float(np.percentile(ms, 95)), 2),
            "path_length_ratio": round(
                float(np.median([o.ratio for o in ok if o.ratio is not None])), 3
            ),
            # the "within 1.2x of the straight line where that line is free"
            "path_length_ratio_free_line": _median([o.ratio for o in ok if o.free_line]),
            "collisions": sum(o.collided for o in ok),
            "n": len(outcomes),
            "executed": len(ok),
        }
        for side in SIDES:
            entry[f"n_{side}"] = sum(o.side == side for o in outcomes)
        if variant == "ours":
            for stage in ("direct", "lift"):
                entry[f"{stage}_share"] = round(
                    sum(o.stage == stage for o in ok) / max(len(ok), 1), 3
                )
        out[variant] = entry
    out["queries_dropped"] = {
        "pieces": dropped,
        "why": "no collision-free IK solution for either arm (100 random starts)",
    }
    return out
