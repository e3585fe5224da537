"""Blind search over a table rectangle, with one arm or both; cancellation."""

import time

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError, TrajectoryError
from rapidbaxter.geometry import Pose
from rapidbaxter.motion import MoveGroup, PlanningScene
from rapidbaxter.motion.search import BlindSearch, SearchArea, SearchOptions, SweepMemory
from rapidbaxter.robot import ActionStatus, SimRobot


@pytest.fixture(scope="module")
def setup():
    robot = SimRobot("rainbow", seed=1, realism="ideal")
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    groups = {s: MoveGroup(robot, s, scene) for s in ("left", "right")}
    yield robot, groups
    robot.close()


# The working area: 60 × 60 cm, its corner nearest the robot on the right.
AREA = SearchArea(Pose(np.array([0.23, -0.30, -0.19])), 0.60, 0.60)


def test_both_arms_cover_the_rectangle_each_its_own_half(setup):
    robot, groups = setup
    search = BlindSearch([groups["left"], groups["right"]])
    views = search.views(AREA, ("left", "right"))
    assert all(v[1] > 0 for v in views["left"]) and all(v[1] < 0 for v in views["right"])
    t0 = robot.clock.now()
    both0 = robot.sim.motion_time["both"]
    handle = search.start(AREA)
    result = handle.wait(timeout=120)
    assert result.status is ActionStatus.SUCCEEDED, result.message
    assert handle.report.coverage > 0.99
    assert handle.report.visited == handle.report.planned
    assert robot.clock.now() - t0 > sum(handle.report.visited.values()) / 2 * 0.5  # it rested
    # One arm moves at a time, planned against where the other rests (two at once, each
    # planned against the other's start, met forearm to forearm on the rainbow table).
    assert robot.sim.motion_time["both"] == both0
    assert robot.sim.motion_time["left"] > 0 and robot.sim.motion_time["right"] > 0


def test_one_arm_covers_a_smaller_rectangle(setup):
    _, groups = setup
    area = SearchArea(Pose(np.array([0.40, 0.05, -0.19])), 0.30, 0.35)
    report = BlindSearch([groups["left"]]).run(area)
    assert report.coverage > 0.99 and report.skipped == {"left": 0}


def test_a_view_move_the_robot_refuses_is_planned_again_from_where_the_arm_is(setup, monkeypatch):
    """Through ROS under load the robot refused a view's move (its start 0.086 rad from
    the arm, read late) and the whole search failed at 22 % of the table: a refused
    move is planned again from the arm's state now, and the search goes on."""
    _, groups = setup
    arm = groups["left"].arm
    follow, calls = arm.follow, []

    def refusing_once(traj):
        calls.append(traj)
        if len(calls) == 2:
            raise TrajectoryError(
                "the robot rejected the trajectory: point 0 is at t = 0 s but joint "
                "left_e1 is 0.086 rad from where the arm is"
            )
        return follow(traj)

    monkeypatch.setattr(arm, "follow", refusing_once)
    area = SearchArea(Pose(np.array([0.40, 0.05, -0.19])), 0.30, 0.35)
    handle = BlindSearch([groups["left"]]).start(area, ("left",))
    result = handle.wait(timeout=120)
    assert result.status is ActionStatus.SUCCEEDED, result.message
    assert handle.report.coverage > 0.99 and handle.report.visited == handle.report.planned
    assert len(calls) == handle.report.planned["left"] + 1


def test_search_can_be_cancelled_mid_motion(setup):
    robot, groups = setup
    search = BlindSearch([groups["left"]], SearchOptions(velocity_scaling=0.2, dwell=1.0))
    handle = search.start(AREA, ("left",))
    deadline = time.monotonic() + 60
    while np.abs(robot.left.joint_velocities).max() < 0.05:  # wait until the arm moves
        assert time.monotonic() < deadline and not handle.done
        time.sleep(0.005)
    handle.cancel()
    assert handle.result.status is ActionStatus.CANCELLED
    assert handle.report.visited["left"] < handle.report.planned["left"]
    robot.clock.sleep(0.5)
    assert np.abs(robot.left.joint_velocities).max() < 0.02


def test_a_search_stops_itself_at_the_robot_time_its_condition_holds(setup):
    robot, groups = setup
    # Whatever the wall clock does (a watcher thread waking late on a loaded machine),
    # the stop comes at the same step of robot time: runs repeat exactly.
    search = BlindSearch([groups["left"]], SearchOptions(velocity_scaling=0.2))
    t_stop = robot.clock.now() + 1.0
    handle = search.start(AREA, ("left",), until=lambda: robot.clock.now() >= t_stop)
    time.sleep(0.3)  # this thread is slow to look: no matter
    result = handle.wait(timeout=60)
    assert result.status is ActionStatus.SUCCEEDED and result.message.startswith("stopped")
    assert t_stop <= robot.clock.now() <= t_stop + 2 * robot.sim.timestep
    assert handle.report.visited["left"] < handle.report.planned["left"]
    robot.clock.sleep(0.5)
    assert np.abs(robot.left.joint_velocities).max() < 0.02  # stopped where it was


def test_a_search_with_a_memory_does_not_look_again_where_the_last_one_rested(setup):
    robot, groups = setup
    area = SearchArea(Pose(np.array([0.40, 0.05, -0.19])), 0.30, 0.35)
    search = BlindSearch([groups["left"]])
    memory = SweepMemory()
    planned = len(search.views(area, ("left",))["left"])
    assert planned >= 3
    # The first sweep's condition holds as it comes to rest at its second view: it
    # stops there, after the dwell at that view (so both views are remembered).
    arrived: list[float] = []
    started: list = []  # the handle, once start() has returned it

    def at_second() -> bool:
        # Asked on the search's own thread, which may ask before start() returns.
        if started and started[0].report.visited["left"] >= 2 and not arrived:
            arrived.append(robot.clock.now())
        return bool(arrived)

    first = search.start(area, ("left",), until=at_second, memory=memory)
    started.append(first)
    assert first.wait(timeout=120).message.startswith("stopped")
    assert first.report.visited["left"] == 2
    assert robot.clock.now() >= arrived[0] + search.options.dwell - 1e-6
    assert len(memory) == 2
    t0 = robot.clock.now()
    second = search.start(area, ("left",), memory=memory)
    assert second.wait(timeout=120).status is ActionStatus.SUCCEEDED
    report = second.report
    assert report.recalled == {"left": 2} and report.visited == {"left": planned - 2}
    assert report.coverage > 0.99  # the views recalled count as seen
    assert len(memory) == planned
    t_second = robot.clock.now() - t0
    # Everything is known now: a third sweep moves nowhere and takes no time …
    t0 = robot.clock.now()
    third = search.start(area, ("left",), memory=memory)
    third.wait(timeout=60)
    assert third.report.visited == {"left": 0} and third.report.coverage > 0.99
    assert robot.clock.now() - t0 < 0.05
    # … until the memory is forgotten (the scene changed): then it looks everywhere.
    memory.forget()
    t0 = robot.clock.now()
    fourth = search.start(area, ("left",), memory=memory)
    fourth.wait(timeout=120)
    assert fourth.report.visited == {"left": planned} and fourth.report.recalled == {"left": 0}
    assert robot.clock.now() - t0 > t_second


def test_a_piece_put_down_forgets_only_the_views_that_saw_where_it_went(setup):
    """A piece put down for later (a hand-over, a put-back) leaves the rest of the
    table as the cameras saw it: only the views that saw the spot are forgotten, and
    the next sweep looks only there (the parallel dual demo's sweeps had forgotten
    every view at each hand-over)."""
    _, groups = setup
    assert groups["right"].move_to_named("parked").ok  # wherever an earlier test left it
    search = BlindSearch([groups["left"]])
    area = SearchArea(Pose(np.array([0.40, 0.05, -0.19])), 0.30, 0.35)
    memory = SweepMemory()
    assert search.start(area, ("left",), memory=memory).wait(timeout=120).status is (
        ActionStatus.SUCCEEDED
    )
    held = len(memory)
    spot = np.array([0.45, 0.10, -0.18])  # by the area's corner nearest the robot
    gone = search.forget_around(memory, spot, 0.08)
    assert 1 <= gone < held and len(memory) == held - gone
    assert search.forget_around(memory, spot, 0.08) == 0  # none left that saw it
    # A view of an arm the search cannot tell about is forgotten, to be safe.
    memory.remember("right", np.array([0.6, -0.2, 0.1]), np.zeros(7))
    assert search.forget_around(memory, spot, 0.08) == 1
    again = search.start(area, ("left",), memory=memory)
    assert again.wait(timeout=120).status is ActionStatus.SUCCEEDED
    assert 1 <= again.report.visited["left"] <= gone < planned_views(search, area)
    assert again.report.coverage > 0.99


def planned_views(search: BlindSearch, area: SearchArea) -> int:
    return len(search.views(area, ("left",))["left"])


def test_bad_areas_are_refused():
    with pytest.raises(ConfigurationError, match="width, height"):
        SearchArea(Pose(np.zeros(3)), 0.0, 0.5)


def test_a_search_of_another_area_does_not_look_where_earlier_views_saw_all(setup):
    _, groups = setup
    assert groups["right"].move_to_named("parked").ok  # wherever an earlier test left it
    search = BlindSearch([groups["left"]])
    memory = SweepMemory()
    inner = SearchArea(Pose(np.array([0.40, 0.10, -0.19])), 0.30, 0.30)
    wider = SearchArea(Pose(np.array([0.40, -0.02, -0.19])), 0.30, 0.42)  # 12 cm more
    first = search.start(inner, ("left",), memory=memory)
    first.wait(timeout=120)
    held = len(memory)
    planned = len(search.views(wider, ("left",))["left"])
    second = search.start(wider, ("left",), memory=memory)
    second.wait(timeout=120)
    report = second.report
    # The area's own grid would look again where the first sweep did (other views,
    # each partly seen): it looks only over the strip the first did not see.
    assert report.planned["left"] == report.visited["left"] + report.recalled["left"], report
    assert 1 <= report.visited["left"] < planned
    assert report.coverage > 0.99
    assert len(memory) == held + report.visited["left"]


def test_where_the_other_arms_remembered_views_saw_counts_as_seen_when_asked(setup):
    """Both arms at once sharing one memory: the left arm's look over the middle of the
    table need not look where the right camera's views it holds just saw (``also``);
    a search that does not count the right arm's views looks again."""
    _, groups = setup
    left, right = groups["left"], groups["right"]
    assert left.move_to_named("parked").ok  # wherever an earlier test left them
    middle = SearchArea(Pose(np.array([0.40, -0.06, -0.19])), 0.30, 0.12)
    memory = SweepMemory()
    first = BlindSearch([right]).start(middle, ("right",), memory=memory)
    assert first.wait(timeout=120).status is ActionStatus.SUCCEEDED
    assert first.report.coverage > 0.99 and len(memory) == first.report.visited["right"]
    assert right.move_to_named("parked").ok
    shared = BlindSearch([left], also=[right]).start(middle, ("left",), memory=memory)
    assert shared.wait(timeout=120).status is ActionStatus.SUCCEEDED
    assert shared.report.visited["left"] == 0 and shared.report.coverage > 0.99
    own = BlindSearch([left]).start(middle, ("left",), memory=memory)
    assert own.wait(timeout=120).status is ActionStatus.SUCCEEDED
    assert own.report.visited["left"] >= 1 and own.report.coverage > 0.99


def _right_hand_in_the_left_cameras_way(left: MoveGroup, right: MoveGroup) -> SearchArea:
    """The left arm parked, the right hand 4 cm above the table and 10 cm into the
    left's half, under one of the left camera's views over the area returned (and in
    the way of another)."""
    assert left.move_to_named("parked").ok
    reach = Pose(np.array([0.70, 0.10, -0.15]), np.array([0.0, 1.0, 0.0, 0.0]))
    assert right.execute(right.plan_to_pose(reach)).ok
    return SearchArea(Pose(np.array([0.45, -0.034, -0.19])), 0.30, 0.39)


def test_a_view_the_other_arm_stands_in_is_not_remembered():
    from rapidbaxter.tasks import open_cell

    robot = SimRobot("rainbow", seed=0, realism="ideal")
    cell = open_cell(robot, coordinate=True)
    try:
        left, right = cell.ctx.moves["left"], cell.ctx.moves["right"]
        area = _right_hand_in_the_left_cameras_way(left, right)
        search, memory = BlindSearch([left]), SweepMemory()
        planned = len(search.views(area, ("left",))["left"])
        first = search.start(area, ("left",), memory=memory)
        first.wait(timeout=120)
        report = first.report
        # One view the right hand stands under: looked from once more at the end (after
        # the other arm's next motion, or a few seconds), hidden again. One in its way:
        # tried once more too, and skipped.
        assert report.hidden["left"] == 2 and report.skipped["left"] == 1
        assert report.visited["left"] + report.skipped["left"] == planned + 1
        # The views it hid part of are not held, and what it hid is not counted seen.
        assert len(memory) == report.visited["left"] - report.hidden["left"]
        assert report.coverage < 0.99
        held = len(memory)
        assert right.move_to_named("parked").ok  # out of the way …
        second = search.start(area, ("left",), memory=memory)
        second.wait(timeout=120)
        # … the next sweep looks again from every view not held, and sees all.
        assert second.report.visited["left"] == planned - held
        assert second.report.recalled["left"] == held and second.report.hidden["left"] == 0
        assert second.report.coverage > 0.99
    finally:
        cell.close()
        robot.close()


def test_a_view_sees_only_where_a_whole_marker_fits_in_its_image():
    from rapidbaxter.camera_model import CameraIntrinsics
    from rapidbaxter.model import SIDES, load_description
    from rapidbaxter.motion.search_views import FINGER_ROWS, MARKER_REACH, SearchGeometry

    k = CameraIntrinsics(640, 400, 400.0, 400.0, 320.0, 200.0)  # a hand camera's
    geometry = SearchGeometry(load_description(), {s: k for s in SIDES}, 0.3, 0.15)
    cam = np.array([0.6, -0.2, -0.18 + 0.3])  # 30 cm above the table, looking down
    optical = Pose.from_rotation(cam, np.diag([1.0, -1.0, -1.0]))
    ee = geometry.ee_of_camera("right", optical)

    def at(u: float, v: float) -> np.ndarray:  # the table point imaged at pixel (u, v)
        x, y = (u - k.cx) * 0.3 / k.fx, (v - k.cy) * 0.3 / k.fy
        return cam + np.array([x, -y, -0.3])

    reach = k.fx * MARKER_REACH / 0.3  # px: a marker's half-diagonal, 30 cm away
    below_fingers = FINGER_ROWS * k.height + reach
    points = {
        "middle": (at(320, 300), True),
        # A marker centred 10 px in from the image's right edge is cut by it.
        "by the edge": (at(k.width - 10, 300), False),
        "a marker in": (at(k.width - reach - 2, 300), True),
        # A marker just below the fingers' band is partly under them.
        "under the fingers": (at(320, FINGER_ROWS * k.height + 10), False),
        "clear of them": (at(320, below_fingers + 2), True),
    }
    seen = geometry.seen("right", ee, np.array([p for p, _ in points.values()]))
    assert dict(zip(points, seen.tolist(), strict=True)) == {n: s for n, (_, s) in points.items()}
    # The views are laid out with the footprint where whole markers fit.
    width, height = geometry.footprint("right")
    assert width == pytest.approx(k.width / k.fx * 0.3 - 2 * MARKER_REACH)
    assert height == pytest.approx(k.height / k.fy * 0.3 * (1 - FINGER_ROWS) - 2 * MARKER_REACH)


def test_a_search_the_other_arm_blocked_sweeps_again_once_that_arm_has_moved_on():
    """Both arms at once: a search whose views the other arm's hand stood in the way of
    (93 % seen in the parallel dual demo, and the demo ended) waits for that arm to move
    on and sweeps again, looking only where it has not seen, instead of failing."""
    import threading

    from rapidbaxter.tasks import SearchState, open_cell

    robot = SimRobot("rainbow", seed=0, realism="ideal")
    cell = open_cell(robot, coordinate=True)
    try:
        left, right = cell.ctx.moves["left"], cell.ctx.moves["right"]
        area = _right_hand_in_the_left_cameras_way(left, right)
        ctx = cell.ctx
        swept = threading.Event()
        unsubscribe = ctx.log.subscribe(lambda e: swept.set() if e.kind == "search" else None)
        clock = robot.clock
        actors = clock.actor("left"), clock.actor("right")

        def other_arm() -> None:  # moves on once the first sweep is over
            with actors[1]:
                clock.wait_until(swept.is_set, 300.0)
                right.move_to_named("parked")

        mover = threading.Thread(target=other_arm, daemon=True)
        mover.start()
        with actors[0]:
            outcome = SearchState(area, predicate=lambda o: False, sides=["left"]).handle(ctx)
        mover.join(timeout=60)
        unsubscribe()
        searches = ctx.log.events("search")
        assert searches[0].data["coverage"] < 0.98  # the hand was in the way …
        assert [e.data.get("to") for e in ctx.log.events("yield")] == ["search"]
        assert searches[-1].data["coverage"] > 0.98  # … and the sweep again saw the rest
        assert outcome == "not_found"
    finally:
        cell.close()
        robot.close()
