"""A box put down by hand off where the cell says it is: the hand camera finds it from
above, and a calibrated robot puts its piece into the box's middle as seen."""

import dataclasses

import numpy as np
import pytest

from rapidbaxter.geometry import Pose
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.perception.box_rim import BOX_LOOK_MAX, box_offset, look_at_box
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario import load_scenario
from rapidbaxter.scenario.realism import realism_profile
from rapidbaxter.tasks import open_cell
from rapidbaxter.workpieces import DUPLO_SIZE
from tests.helpers import true_calibration

# ``harsh``'s images (noise, flicker, glare) and its boxes put down by hand, seen from
# the camera's true pose (its mount and the arm's encoders as told: what a calibration
# brings).
HARSH_IMAGES = dataclasses.replace(
    realism_profile("ideal"),
    image_noise_std=8.0,
    exposure_jitter=0.2,
    glare_probability=0.15,
    box_position_error=0.012,
)


def _boxes(robot: SimRobot) -> dict[str, list]:
    boxes: dict[str, list] = {}
    for o in robot.workcell:
        if "_wall" in o.name:
            boxes.setdefault(o.name.rsplit("_wall", 1)[0], []).append(o)
    return boxes


def test_each_box_is_found_where_it_truly_stands():
    robot = SimRobot(load_scenario("boxes", seed=5, pieces=1), seed=5, realism=HARSH_IMAGES)
    cell = open_cell(robot, sides=["right"])
    try:
        group = cell.ctx.moves["right"]
        moved = robot.sim.workcell_error.box_offsets
        assert max(np.hypot(*v) for v in moved.values()) > 0.02  # one 2.8 cm off
        for body, walls in _boxes(robot).items():
            floor = next(w for w in walls if w.name.endswith("_wall0"))
            # Above its middle as told, as high as a place's way down starts.
            above = floor.pose.position + np.array([0.0, 0.0, 0.14])
            group.move_to_pose(Pose.from_rotation(above, top_down_rotation(0.0)))
            colour = body.split("_")[1]
            seen = look_at_box(robot.right.camera, robot.clock, walls, colour)
            assert seen is not None, body
            assert np.linalg.norm(seen - np.array(moved[body])) < 0.004, (body, seen, moved[body])
            # Nothing of another colour there (no purple piece or box): no box seen.
            assert box_offset(robot.right.camera.latest(), walls, "purple") is None
    finally:
        cell.close()
        robot.close()


def test_a_fit_beyond_a_box_moved_by_hand_is_not_taken(monkeypatch):
    import rapidbaxter.perception.box_rim as box_rim

    robot = SimRobot(load_scenario("boxes", seed=5, pieces=1), seed=5, realism="ideal")
    try:
        walls = next(iter(_boxes(robot).values()))
        far = np.array([BOX_LOOK_MAX + 0.01, 0.0])
        monkeypatch.setattr(box_rim, "box_offset", lambda *_: far)
        assert look_at_box(robot.right.camera, robot.clock, walls, "red") is None
        monkeypatch.setattr(box_rim, "box_offset", lambda *_: far / 10)
        assert look_at_box(robot.right.camera, robot.clock, walls, "red") == pytest.approx(far / 10)
    finally:
        robot.close()


@pytest.mark.slow
def test_a_calibrated_robot_puts_its_piece_in_the_middle_of_the_box_as_it_stands(tmp_path):
    """``harsh``'s seed 5: the red box stands 17 mm from where the cell says (put down
    by hand, and measured by the uncalibrated arm). The calibrated arm goes where it is
    told; its look from above puts the piece in the box's middle as the box stands."""
    from rapidbaxter.demos import DemoOptions, run_demo

    scenario = load_scenario("boxes", seed=5, pieces=1)
    twin = SimRobot(scenario, seed=5, realism="harsh")
    calibration = true_calibration(twin).save(tmp_path / "calibration.json")
    moved = np.array(twin.sim.workcell_error.box_offsets["box0_red"])
    twin.close()
    assert np.linalg.norm(moved) > 0.015
    seen: dict = {}

    def on_end(cell, robot):
        (piece,) = robot.sim.piece_poses().values()
        seen["off"] = piece.position[:2] - robot.sim.body_pose("box0_red").position[:2]
        seen["looked"] = cell.timeline.totals().get("place_look", 0.0)

    result = run_demo(
        DemoOptions("boxes", seed=5, pieces=1, realism="harsh", calibration=calibration,
                    out=tmp_path / "run"),
        on_end=on_end,
    )  # fmt: skip
    assert result.outcome == "success" and result.pieces_sorted == 1
    assert result.disallowed_contacts == 0
    assert seen["looked"] > 0
    assert np.linalg.norm(seen["off"]) < 0.006, seen["off"]


def test_only_a_calibrated_robot_looks_at_the_box(tmp_path):
    """Uncalibrated, the camera's reported pose is centimetres off (the fits were 20–30
    mm off across the hand in ``harsh``): the box is taken as told."""
    import importlib

    from rapidbaxter.manipulation import BoxPlace
    from rapidbaxter.perception import PerceivedObject

    place = importlib.import_module("rapidbaxter.manipulation.place")
    scenario = load_scenario("boxes", seed=5, pieces=1)
    plain = SimRobot(scenario, seed=5, realism="harsh")
    calibrated = SimRobot(scenario, seed=5, realism="harsh", calibration=true_calibration(plain))
    try:
        for robot, looks in ((plain, False), (calibrated, True)):
            cell = open_cell(robot, sides=["right"])
            try:
                group = cell.ctx.moves["right"]
                where = BoxPlace.from_workcell(robot.workcell)
                red = PerceivedObject(0, "piece_0", "red", DUPLO_SIZE, Pose(np.zeros(3)), 0.0, "")
                walls = place._box_walls(group, where, red)
                assert bool(walls) == looks
                assert not looks or {w.name for w in walls} == set(where.contacts(red))
            finally:
                cell.close()
    finally:
        plain.close()
        calibrated.close()


def test_the_spot_moves_only_as_far_as_a_straight_way_down_goes():
    """The other boxes stand where they are told in the planning scene: a spot moved
    into one of them is moved less, or not at all."""
    import importlib
    from contextlib import ExitStack

    place = importlib.import_module("rapidbaxter.manipulation.place")
    robot = SimRobot(load_scenario("boxes", seed=5, pieces=1), seed=5, realism="ideal")
    cell = open_cell(robot, sides=["right"])
    try:
        group = cell.ctx.moves["right"]
        floor = next(o for o in robot.workcell if o.name == "box0_red_wall0")
        # Where the hand lets a piece go on the floor (its centre 2 cm up).
        down = Pose.from_rotation(floor.pose.position + [0, 0, 0.022], top_down_rotation(0.0))
        group.move_to_pose(Pose(down.position + [0, 0, 0.10], down.quaternion))
        small = np.array([0.01, -0.005, 0.0])
        assert place._way_down_shifted(group, down, small, ExitStack) == pytest.approx(small)
        # Onto the nearest wall of the next box.
        walls = [o for o in robot.workcell if "_wall" in o.name and "red" not in o.name]
        wall = min(walls, key=lambda o: np.linalg.norm(o.pose.position[:2] - down.position[:2]))
        onto = np.array([*(wall.pose.position[:2] - down.position[:2]), 0.0])
        moved = place._way_down_shifted(group, down, onto, ExitStack)
        assert np.linalg.norm(moved) <= 0.5 * np.linalg.norm(onto) + 1e-9, (wall.name, moved)
    finally:
        cell.close()
        robot.close()
