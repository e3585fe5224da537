"""Sorting loops of stock states on the simulated robot (realistic profile): surviving
false failure reports, giving up on a piece that cannot be taken, and both arms in turn."""

import dataclasses

import numpy as np
import pytest

from rapidbaxter.geometry import Pose
from rapidbaxter.manipulation import BoxPlace
from rapidbaxter.motion import MoveGroup, PlanningScene, SearchArea
from rapidbaxter.perception import PerceptionService
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario import scenario_from_dict
from rapidbaxter.tasks import (
    ARM,
    DEFERRED,
    SKIPPED,
    StateMachineBuilder,
    TaskContext,
)
from rapidbaxter.tasks.states import (
    DecideArmState,
    FocusState,
    GraspState,
    LeaveSharedAreaState,
    PlaceState,
    SearchState,
    SkipTargetState,
)

TABLE = SearchArea(Pose(np.array([0.23, -0.30, -0.19])), 0.60, 0.60)
RIGHT_HALF = SearchArea(Pose(np.array([0.23, -0.30, -0.19])), 0.60, 0.30)
BOXES = [
    {"color": "red", "x": -0.08, "y": 0.40},
    {"color": "yellow", "x": 0.06, "y": 0.40},
    {"color": "green", "x": -0.08, "y": -0.40},
    {"color": "blue", "x": 0.06, "y": -0.40},
]


def _cell(robot, sides):
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    perception = PerceptionService(robot, scene).start()
    moves = {s: MoveGroup(robot, s, scene) for s in sides}
    ctx = TaskContext(robot, world=perception.world, moves=moves, perception=perception)
    return perception, ctx


def _sorting(area, sides, where, dual=False):
    """Search → (decide arm) → focus → grasp → place → (leave the shared area) → search,
    until nothing is left; a piece that cannot be grasped is skipped."""
    b = StateMachineBuilder("sort")
    b.add("search", SearchState(area, sides=sides), found="decide" if dual else "focus",
          not_found="success", failure="failure")  # fmt: skip
    if dual:
        b.add("decide", DecideArmState(owner=where.arm_for), left="focus", right="focus",
              failure="failure")  # fmt: skip
    b.add("focus", FocusState(), success="grasp", failure="skip")
    b.add("grasp", GraspState(), success="place", missed="search", failure="skip")
    b.add("place", PlaceState(where), success="leave" if dual else "search", dropped="search",
          failure="failure")  # fmt: skip
    if dual:
        b.add("leave", LeaveSharedAreaState(), success="search", failure="failure")
    b.add("skip", SkipTargetState(), success="search", failure="failure")
    return b.initial("search").build()


def _in_own_box(robot, boxes):
    """Names of the pieces lying in the box of their colour (ground truth)."""
    out = []
    for name, pose in robot.sim.piece_poses().items():
        floor = boxes[robot.sim.layout.piece_colors[name]][0]
        if np.linalg.norm(pose.position[:2] - floor.position[:2]) < 0.04:
            out.append(name)
    return out


def _disallowed(robot):
    return [r for r in robot.sim.audit.records if not r.allowed]


@pytest.mark.slow
def test_false_failure_reports_are_survived_by_checking_the_actual_state():
    scenario = scenario_from_dict(
        {
            "name": "false_reports",
            "arms": ["right"],
            "realism": "realistic",
            "pieces": [{"color": "green", "x": 0.05, "y": -0.15, "yaw": 0.4}],
            "boxes": BOXES[2:],
        }
    )
    robot = SimRobot(scenario, seed=4)
    # Every other controller report is a false failure (realistic: 3 %).
    robot.sim.realism = dataclasses.replace(
        robot.sim.realism, false_trajectory_failure=0.5, false_gripper_failure=0.5
    )
    try:
        perception, ctx = _cell(robot, ["right"])
        boxes = BoxPlace.from_workcell(robot.workcell)
        machine = _sorting(RIGHT_HALF, ["right"], boxes)
        outcome = machine.run(ctx)
        path = [(r.source, r.outcome) for r in machine.history]
        assert outcome == "success", path
        assert robot.false_reports >= 3  # a few were injected and none stopped the run
        assert ("skip", "success") not in path and ("focus", "failure") not in path
        assert len(_in_own_box(robot, boxes.boxes)) == 1
        tally = ctx.log.tally()
        assert (tally.grasps, tally.missed, tally.placed) == (1, 0, 1)
        assert _disallowed(robot) == []
        perception.stop()
    finally:
        robot.close()


@pytest.mark.slow
def test_a_piece_that_cannot_be_grasped_is_left_for_later_with_a_message_and_the_next_is_sorted():
    scenario = scenario_from_dict(
        {
            "name": "walled_in",
            "arms": ["right"],
            "realism": "realistic",
            # The green piece stands between two posts closer than the open fingers;
            # the blue ones are free.
            "pieces": [
                {"color": "green", "x": -0.10, "y": -0.14, "yaw": 0.0},
                {"color": "blue", "x": 0.10, "y": -0.16, "yaw": 0.3},
                {"color": "blue", "x": 0.02, "y": -0.04, "yaw": -0.2},
            ],
            "obstacles": [
                {"x": -0.135, "y": -0.14, "size": [0.02, 0.06, 0.10]},
                {"x": -0.065, "y": -0.14, "size": [0.02, 0.06, 0.10]},
            ],
            "boxes": BOXES[2:],
        }
    )
    robot = SimRobot(scenario, seed=5)
    try:
        perception, ctx = _cell(robot, ["right"])
        boxes = BoxPlace.from_workcell(robot.workcell)
        machine = _sorting(RIGHT_HALF, ["right"], boxes)
        outcome = machine.run(ctx)
        path = [(r.source, r.outcome) for r in machine.history]
        assert outcome == "success", path
        i = path.index(("grasp", "failure"))
        assert path[i + 1] == ("skip", "success") and path[i + 2][0] == "search"
        assert path.count(("place", "success")) == 2
        # Left for later (tried again once another piece has been placed since, and
        # once more when the search finds nothing else, in the scene as it is).
        defer = ctx.log.events("defer")
        assert [d.data["colour"] for d in defer] == ["green"] * len(defer)
        assert "no reachable, collision-free grasp" in defer[0].data["reason"]
        marker = defer[0].data["marker"]
        counts = [placed for m, placed in ctx.blackboard.get(DEFERRED) if m == marker]
        assert len(counts) >= 2 and counts[-1] == counts[-2]  # the last try: nothing changed
        assert ctx.blackboard.get(SKIPPED, ()) == ()
        assert [robot.sim.layout.piece_colors[n] for n in _in_own_box(robot, boxes.boxes)] == [
            "blue", "blue"
        ]  # fmt: skip
        assert _disallowed(robot) == []
        perception.stop()
    finally:
        robot.close()


@pytest.mark.slow
def test_both_arms_sort_in_turn_and_keep_out_of_each_others_way():
    scenario = scenario_from_dict(
        {
            "name": "dual_three",
            "arms": ["left", "right"],
            "realism": "realistic",
            "pieces": [
                {"color": "red", "x": -0.02, "y": 0.18, "yaw": 0.2},
                {"color": "green", "x": 0.02, "y": -0.18, "yaw": -0.3},
                {"color": "yellow", "x": 0.12, "y": 0.04, "yaw": 0.5},  # near the border
            ],
            "boxes": BOXES,
        }
    )
    robot = SimRobot(scenario, seed=6)
    try:
        perception, ctx = _cell(robot, ["left", "right"])
        leave = LeaveSharedAreaState()
        arms_at_grasp = []

        def watch(event):  # where the other arm is while one grasps
            if event.kind == "grasp":
                other = ctx.moves["right" if event.data["arm"] == "left" else "left"]
                arms_at_grasp.append((event.data["arm"], other.end_effector_pose().position[1]))

        ctx.log.subscribe(watch)
        boxes = BoxPlace.from_workcell(robot.workcell)
        machine = _sorting(TABLE, ["left", "right"], boxes, dual=True)
        outcome = machine.run(ctx)
        path = [(r.source, r.outcome) for r in machine.history]
        assert outcome == "success", path
        assert sorted(robot.sim.layout.piece_colors[n] for n in _in_own_box(robot, boxes.boxes)) == [
            "green", "red", "yellow"
        ]  # fmt: skip
        grasps = [e for e in ctx.log.events("grasp") if e.data["result"] == "success"]
        # Each by the arm of its side (the order is the search's: what it saw first).
        assert sorted((e.data["colour"], e.data["arm"]) for e in grasps) == [
            ("green", "right"), ("red", "left"), ("yellow", "left")
        ]  # fmt: skip
        # While one arm grasped, the other was out of the shared area.
        assert all(abs(y) >= leave.half_width for _, y in arms_at_grasp), arms_at_grasp
        assert ARM in ctx.blackboard
        assert _disallowed(robot) == []
        perception.stop()
    finally:
        robot.close()
