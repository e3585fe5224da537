"""MoveGroup on the simulated Baxter: plan, execute, compare with the real motion."""

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError, ExecutionFailed, NoIKSolution
from rapidbaxter.geometry import Pose
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import Box, MoveGroup, PlanningScene, WorldObject
from rapidbaxter.robot import ActionStatus, SimRobot
from rapidbaxter.workpieces import DUPLO_SIZE


@pytest.fixture(scope="module")
def setup():
    robot = SimRobot("rainbow", seed=3, realism="ideal")
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    # Ground truth stands in for perception here (it has its own issue).
    for name, pose in robot.sim.piece_poses().items():
        scene.add(WorldObject(name, Box(DUPLO_SIZE), pose))
    group = MoveGroup(robot, "left", scene)
    yield robot, scene, group
    robot.close()


@pytest.fixture(autouse=True)
def _from_untucked(setup):
    """Each test starts with the arm untucked (tests may run in any order)."""
    setup[2].move_to_named("untucked")


def _unallowed(robot, since):
    return [r for r in robot.sim.audit.records if not r.allowed and r.start >= since]


def test_plan_to_pose_executes_and_lands_on_the_pose(setup):
    robot, _, group = setup
    target = Pose.from_rotation(np.array([0.55, 0.30, -0.08]), top_down_rotation(0.3))
    t0 = robot.clock.now()
    plan = group.plan_to_pose(target)
    for p in plan.trajectory.points:  # what the controller needs for smooth motion
        assert p.velocities is not None and p.accelerations is not None
    report = group.execute(plan)
    assert report.ok and report.result.status is ActionStatus.SUCCEEDED
    assert report.max_deviation < 0.05  # the arm followed the plan
    got = group.end_effector_pose()
    assert np.linalg.norm(got.position - target.position) < 0.003
    assert not _unallowed(robot, t0)


def test_cartesian_descent_and_retreat_are_straight(setup):
    _robot, _, group = setup
    start = group.end_effector_pose()
    down = Pose.from_rotation(start.position - [0, 0, 0.05], start.rotation)
    plan = group.plan_cartesian([down])
    assert plan.fraction == 1.0 and plan.stage == "cartesian"
    group.execute(plan)
    assert np.linalg.norm(group.end_effector_pose().position - down.position) < 0.003
    group.execute(group.plan_cartesian([start]))
    assert np.linalg.norm(group.end_effector_pose().position - start.position) < 0.003


def test_a_plan_through_waypoints_passes_each_and_stops_only_at_the_last(setup):
    robot, _, group = setup
    q0 = group.sync()
    via = [q0 + np.array([0.3, 0, 0, 0, 0, 0, 0]), q0 + np.array([0.3, 0, 0, 0, 0, 0.4, 0])]
    plan = group.plan_through(via)
    assert plan.stage == "through"
    for q in via:  # each waypoint is on the path
        assert min(float(np.max(np.abs(row - q))) for row in plan.path) < 1e-9
    speeds = [np.abs(p.velocities).max() for p in plan.trajectory.points[1:-1]]
    assert min(speeds) > 0  # no stop on the way
    t0 = robot.clock.now()
    assert group.execute(plan).ok and not _unallowed(robot, t0)
    assert float(np.max(np.abs(group.joint_positions - via[-1]))) < 0.01
    with pytest.raises(ConfigurationError, match="at least one waypoint"):
        group.plan_through([])


def test_move_to_named_and_unreachable_goals(setup):
    _robot, _, group = setup
    report = group.move_to_named("untucked")
    assert report.ok and report.final_error < 0.002
    with pytest.raises(NoIKSolution, match="left arm"):
        group.plan_to_pose(Pose(np.array([1.6, 0.3, 0.0])))


def test_an_obstacle_in_the_scene_is_avoided_in_the_world(setup):
    _robot, scene, group = setup
    # A real wall on the table would need the sim; a planning-scene wall is enough to
    # show the plan goes round: the executed path never enters it.
    scene.add(WorldObject("wall", Box((0.5, 0.02, 0.24)), Pose(np.array([0.55, 0.30, -0.07]))))
    try:
        goal = Pose.from_rotation(np.array([0.50, 0.42, -0.10]), top_down_rotation(0.0))
        start = group.joint_positions
        assert not group.planner.segment_free(start, group.ik.solve(goal, start))
        plan = group.plan_to_pose(goal)
        report = group.execute(plan)
        assert report.ok
        assert group.planner.path_free(plan.path)
        for p in plan.trajectory.points:  # the timed trajectory too, not only its corners
            assert scene.is_free("left", np.array(p.positions))
    finally:
        scene.remove("wall")
    group.move_to_named("untucked")


def test_stop_mid_motion_holds_the_arm_and_reports_it(setup):
    robot, _, group = setup
    target = Pose.from_rotation(np.array([0.5, 0.45, -0.05]), top_down_rotation(0.0))
    plan = group.plan_to_pose(target)
    handle = group.execute(plan, wait=False)
    robot.clock.sleep(plan.trajectory.duration * 0.4)
    group.stop()
    assert handle.result.status is ActionStatus.CANCELLED
    robot.clock.sleep(0.5)
    assert np.abs(robot.left.joint_velocities).max() < 0.02
    assert np.linalg.norm(group.end_effector_pose().position - target.position) > 0.02
    group.move_to_named("untucked")


def test_a_blocked_motion_is_reported_as_an_execution_failure(setup):
    """The scene does not know the table: the plan goes into it, the real arm is stopped
    by it, and the move group says so."""
    _robot, scene, group = setup
    table = scene.remove("table_top")
    try:
        q = group.ik.solve(
            Pose.from_rotation(np.array([0.6, 0.3, -0.30]), top_down_rotation(0.0)),
            group.joint_positions,
        )
        with pytest.raises(
            ExecutionFailed, match=r"left arm: the motion ended aborted .*final joint error"
        ):
            group.move_to_joints(q)
        group.move_to_named("untucked")  # recovers (the arm is in the table the scene lacks)
    finally:
        scene.add(table)
    assert scene.collisions("left") == []


def test_a_motion_that_need_not_settle_ends_when_the_controller_reports(setup):
    _, _, group = setup
    target = Pose.from_rotation(np.array([0.60, 0.25, -0.05]), top_down_rotation(0.0))
    back = group.sync()
    settled_before = group.timeline.totals().get("settle", 0.0)
    report = group.execute(group.plan_to_pose(target), settle=False)
    assert report.ok
    assert group.timeline.totals().get("settle", 0.0) == settled_before  # no wait to rest
    report = group.execute(group.plan_to_joints(back))  # settle: the default
    assert report.ok and report.final_error < 0.002  # at rest within ~1 mrad of its goal
    assert group.timeline.totals()["settle"] > settled_before


def test_of_poses_that_serve_alike_the_nearer_is_planned_to(setup):
    """A view and the hand turned a half turn: the plan goes to the one nearer in joint
    space; a pose out of reach among them is passed over; all out of reach is an error."""
    _, _, group = setup
    here = group.ik.fk(group.sync())
    near = Pose(here.position + np.array([0.02, 0.0, -0.03]), here.quaternion)
    turned = Pose.from_rotation(near.position, near.rotation @ np.diag([-1.0, -1.0, 1.0]))
    far_away = Pose.from_rotation(np.array([2.5, 0.0, 0.0]), top_down_rotation(0.0))
    for poses in ([turned, near], [near, turned], [far_away, near]):
        plan = group.plan_to_any_pose(poses)
        assert np.max(np.abs(plan.goal - group.sync())) < 0.3  # not the wrist turned round
        assert np.linalg.norm(group.ik.fk(plan.goal).position - near.position) < 0.002
    with pytest.raises(NoIKSolution):
        group.plan_to_any_pose([far_away])
