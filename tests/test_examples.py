"""The course in ``examples/``: each lesson runs, and does what it says it teaches."""

import ast
import runpy
from pathlib import Path

import numpy as np
import pytest

import rapidbaxter as rb

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LESSONS = sorted(EXAMPLES.glob("[0-9][0-9]_*.py"))


def _lesson(number: int) -> dict:
    (path,) = [p for p in LESSONS if p.name.startswith(f"{number:02d}_")]
    return runpy.run_path(str(path))


@pytest.mark.parametrize("path", LESSONS, ids=lambda p: p.name)
def test_each_lesson_says_what_it_teaches_and_uses_rapidbaxter_alone(path):
    tree = ast.parse(path.read_text())
    doc = ast.get_docstring(tree)
    assert doc and doc.startswith(f"Lesson {int(path.name[:2])} — ")
    imported = {
        alias.name.split(".")[0] if isinstance(node, ast.Import) else (node.module or "")
        for node in ast.walk(tree)
        if isinstance(node, ast.Import | ast.ImportFrom)
        for alias in node.names
    }
    assert {m for m in imported if m.startswith("rapidbaxter")} == {"rapidbaxter"}, imported
    assert len(LESSONS) == 5 and [int(p.name[:2]) for p in LESSONS] == [1, 2, 3, 4, 5]


def test_lesson_1_a_machine_looks_around_then_greets():
    robot = rb.SimRobot("rainbow")
    try:
        assert _lesson(1)["main"](robot) == "success"
        assert abs(robot.head.pan) > 0.3  # it looked around (last to the right)
        assert rb.FaceLogger.get().current.face == "happy"
    finally:
        robot.close()


def test_lesson_2_moving_an_arm_reaches_its_point_and_goes_home():
    robot = rb.SimRobot("rainbow", realism="ideal")
    try:
        assert _lesson(2)["main"](robot) < 0.005
        assert not robot.right.gripper.is_gripping
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        robot.close()


def test_lesson_3_perception_finds_every_piece_near_where_it_lies():
    robot = rb.SimRobot("rainbow", realism="realistic")
    try:
        truth = {
            robot.sim.layout.piece_markers[n]: p.position
            for n, p in robot.sim.piece_poses().items()
        }
        pieces = _lesson(3)["main"](robot)
        assert {p.marker_id for p in pieces} == set(truth)
        for p in pieces:
            assert np.linalg.norm(p.position - truth[p.marker_id]) < 0.02
    finally:
        robot.close()


@pytest.mark.slow
def test_lesson_4_a_custom_demo_sorts_only_the_warm_pieces():
    outcome, in_place = _lesson(4)["main"](pieces=3, seed=0)
    # The boxes scenario's colours cycle red, yellow, green: two warm, one left alone.
    assert outcome == "success"
    assert sorted(n.split("_")[1] for n in in_place) == ["red", "yellow"]


@pytest.mark.slow
@pytest.mark.usefixtures("ros_installed", "ros_master")
def test_lesson_5_the_ros_backend_moves_the_arm_through_ros():
    assert _lesson(5)["main"]() == "success"
