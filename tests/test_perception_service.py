"""Perception on the simulated robot: a sweep of the table finds every piece, and only them."""

import numpy as np
import pytest

from rapidbaxter.geometry import Pose
from rapidbaxter.motion import BlindSearch, MoveGroup, PlanningScene, SearchArea
from rapidbaxter.perception import PerceptionService, piece_name
from rapidbaxter.robot import SimRobot


def _sweep(looked: bool = False):
    """Both hand cameras swept over the dual cell's table (``looked``: a view is left
    once its camera has looked enough)."""
    robot = SimRobot("dual", seed=4, realism="realistic")
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    perception = PerceptionService(robot, scene).start()
    groups = [MoveGroup(robot, s, scene) for s in ("left", "right")]
    area = SearchArea(Pose(np.array([0.23, -0.30, -0.19])), 0.60, 0.60)
    search = BlindSearch(groups).start(area, looked=perception.looked if looked else None)
    return robot, scene, perception, search.wait(timeout=120)


@pytest.fixture(scope="module")
def run():
    robot, scene, perception, result = _sweep()
    yield robot, scene, perception, result
    perception.stop()
    robot.close()


@pytest.mark.slow
def test_a_sweep_finds_every_piece_and_nothing_else(run):
    """Within 15 mm at search height under the realistic profile (its camera mount and
    joint encoder errors are ~1 cm there; ideal gives ~2 mm): what focusing refines."""
    robot, _, perception, result = run
    assert result.ok, result.message
    truth = robot.sim.piece_poses()
    markers = robot.sim.layout.piece_markers
    found = {o.marker_id: o for o in perception.world.objects()}
    assert set(found) == {markers[name] for name in truth}  # every piece, no others
    for name, pose in truth.items():
        o = found[markers[name]]
        assert np.linalg.norm(o.position - pose.position) < 0.015, name
        assert o.colour == robot.sim.layout.piece_colors[name]
    assert perception.stats["frames"] > 20


@pytest.mark.slow
def test_perceived_pieces_are_in_the_planning_scene(run):
    _, scene, perception, _ = run
    names = {n for n in scene.objects() if n.startswith("piece_")}
    assert names == {piece_name(o.marker_id) for o in perception.world.objects()}


@pytest.mark.slow
def test_pause_and_exclude(run):
    robot, scene, perception, _ = run
    some = perception.world.objects()[0]
    perception.exclude(some.marker_id)
    assert some.marker_id not in {o.marker_id for o in perception.world.objects()}
    assert piece_name(some.marker_id) not in scene.objects()
    perception.pause()
    frames = perception.stats["frames"]
    robot.clock.sleep(0.5)
    assert perception.stats["frames"] == frames  # paused: frames are not handled
    perception.resume()
    perception.include(some.marker_id)
    robot.clock.sleep(1.5)
    assert perception.stats["frames"] > frames


@pytest.mark.slow
def test_stale_frames_are_dropped(run):
    import dataclasses

    robot, _, perception, _ = run
    frame = robot.cameras["left_hand_camera"].capture()
    stale = dataclasses.replace(frame, stamp=frame.stamp - 1.0)  # a second old: its pose is stale
    before = perception.stats["dropped_stale"]
    perception.handle(stale)
    assert perception.stats["dropped_stale"] == before + 1


def test_the_height_filter_measures_from_the_table_the_robot_works_at():
    from rapidbaxter.scenario import scenario_from_dict
    from rapidbaxter.scenario.parts import TABLE_TOP_Z

    lower = scenario_from_dict(
        {"table": {"top_z": -0.25}, "pieces": [{"color": "red", "x": 0.0, "y": -0.1}]}
    )
    robot = SimRobot(lower, realism="ideal")
    try:
        service = PerceptionService(robot)
        assert [c.options.table_z for c in service.caches.values()] == [pytest.approx(-0.25)] * 2
    finally:
        robot.close()
    from rapidbaxter.perception import CameraCache

    assert CameraCache("c")._table_z == TABLE_TOP_Z  # on its own: the scenarios' default


@pytest.mark.slow
def test_a_sweep_that_moves_on_when_a_view_is_looked_at_enough_finds_as_much_sooner(run):
    _, _, _, full = run
    robot, _, perception, result = _sweep(looked=True)  # both start at robot time 0
    assert result.ok, result.message
    markers = robot.sim.layout.piece_markers
    assert {o.marker_id for o in perception.world.objects()} == set(markers.values())
    assert result.time < full.time  # the dwell ended early where nothing was pending
    # Nothing to look at yet: a camera that has not had its three images has not looked.
    assert not perception.looked("left", robot.clock.now())
    robot.clock.sleep(0.5)
    assert perception.looked("left", robot.clock.now() - 0.45)
    perception.stop()
    robot.close()


def test_a_frame_taken_while_the_camera_moves_fast_is_not_looked_at():
    import dataclasses

    robot = SimRobot("rainbow", seed=0, realism="ideal")
    perception = PerceptionService(robot)  # not subscribed: the frames are fed here
    frame = robot.left.camera.capture()
    perception.handle(frame)

    def later(dx: float, dt: float = 0.1):
        moved = Pose(frame.camera_pose.position + [dx, 0.0, 0.0], frame.camera_pose.quaternion)
        return dataclasses.replace(frame, stamp=frame.stamp + dt, camera_pose=moved)

    robot.clock.sleep(0.2)
    perception.handle(later(0.02))  # 0.2 m/s: blurred on a real camera
    assert perception.stats["dropped_moving"] == 1
    perception.handle(later(0.021, dt=0.2))  # 1 mm in 0.1 s since the one before: still
    assert perception.stats["dropped_moving"] == 1
    assert perception.stats["frames"] == 2
    robot.close()


def test_a_single_still_image_tells_where_a_piece_lies_before_the_filters_accept_it():
    """``sighting``: the check after a place, a marker's piece where one image of a
    camera shows it (not yet accepted: the filters want six in a row), only from that
    camera's images taken since the time asked, and never a held (excluded) piece."""
    robot = SimRobot("rainbow", seed=0, realism="ideal")
    perception = PerceptionService(robot)  # not subscribed: the frames are fed here
    try:
        truth = {m: robot.sim.piece_poses()[n].position for n, m in
                 robot.sim.layout.piece_markers.items()}  # fmt: skip
        frame = robot.left.camera.capture()
        perception.handle(frame)
        seen = [m for m in truth if perception.sighting(m, frame.stamp, "left") is not None]
        assert len(seen) >= 2 and perception.world.objects() == []  # once: not accepted yet
        for m in seen:  # the piece's centre; one image from 0.4 m is ~2 cm off in depth
            assert np.linalg.norm(perception.sighting(m, frame.stamp, "left") - truth[m]) < 0.03
        assert perception.sighting(seen[0], frame.stamp, "right") is None  # not its images
        assert perception.sighting(seen[0], frame.stamp + 0.01, "left") is None  # older
        perception.exclude(seen[1])
        robot.clock.sleep(0.2)
        perception.handle(robot.left.camera.capture())
        assert perception.sighting(seen[0], frame.stamp + 0.01, "left") is not None
        assert perception.sighting(seen[1], frame.stamp + 0.01, "left") is None  # held
    finally:
        robot.close()
