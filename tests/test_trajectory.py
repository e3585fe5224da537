import math

import numpy as np
import pytest

from rapidbaxter.errors import TrajectoryError
from rapidbaxter.model import named_pose
from rapidbaxter.robot import JointTrajectory, SimRobot, TrajectoryPoint
from rapidbaxter.sim.controllers import Interpolation, JointReference
from tests.helpers import one_piece_scenario


@pytest.fixture(scope="module")
def robot():
    r = SimRobot(one_piece_scenario(), realism="ideal")
    yield r
    r.close()


def _traj(arm, *points, names=None):
    return JointTrajectory(tuple(names or arm.joint_names), tuple(points))


def test_bad_trajectories_are_rejected_naming_point_and_joint(robot):
    arm = robot.left
    q = tuple(arm.joint_positions)
    far = list(q)
    far[3] -= 1.0
    cases = [
        (
            _traj(
                arm,
                TrajectoryPoint(q, time_from_start=1.0),
                names=[
                    "left_s0",
                    "left_s1",
                    "left_e0",
                    "left_e1",
                    "left_w0",
                    "left_w1",
                    "left_wrist",
                ],
            ),
            r"unknown joint\(s\) \['left_wrist'\]",
        ),
        (
            _traj(
                arm,
                TrajectoryPoint(q, time_from_start=1.0),
                TrajectoryPoint(q, time_from_start=1.0),
            ),
            r"point 1: time_from_start 1.0000 s does not increase",
        ),
        (
            _traj(arm, TrajectoryPoint((math.nan, *q[1:]), time_from_start=1.0)),
            r"point 0: positions of joint left_s0 is nan",
        ),
        (
            _traj(
                arm,
                TrajectoryPoint(q, time_from_start=1.0),
                TrajectoryPoint((*q[:3], 3.0, *q[4:]), time_from_start=9.0),
            ),
            r"point 1: joint left_e1 position 3.0000 rad is outside its limits \[-0.0500, 2.6180\]",
        ),
        (
            _traj(arm, TrajectoryPoint(q, velocities=(2.0,) + (0.0,) * 6, time_from_start=1.0)),
            r"point 0: joint left_s0 velocity 2.000 rad/s exceeds its limit 1.500",
        ),
        (
            _traj(arm, TrajectoryPoint(tuple(far), time_from_start=0.1)),
            r"point 0: joint left_e1 must move at 10.00 rad/s",
        ),
        (
            _traj(arm, TrajectoryPoint(tuple(far), time_from_start=0.0)),
            r"point 0 is at t = 0 s but joint left_e1 is 1.000 rad from where the arm is",
        ),
        (
            _traj(arm, TrajectoryPoint(q, time_from_start=1.0), TrajectoryPoint(q)),
            r"point 1: give time_from_start on all points or on none",
        ),
        (_traj(arm), r"no points"),
        (
            _traj(arm, TrajectoryPoint(q[:6], time_from_start=1.0)),
            r"point 0: 6 positions for 7 joints",
        ),
    ]
    for traj, match in cases:
        with pytest.raises(TrajectoryError, match=match):
            arm.follow(traj)


def test_interpolation_order_follows_the_given_derivatives():
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0], [1.0], [0.0]])
    lin = JointReference(t, q)
    cub = JointReference(t, q, velocities=np.zeros((3, 1)))
    qui = JointReference(t, q, velocities=np.zeros((3, 1)), accelerations=np.zeros((3, 1)))
    assert [r.interpolation for r in (lin, cub, qui)] == [
        Interpolation.LINEAR,
        Interpolation.CUBIC,
        Interpolation.QUINTIC,
    ]
    for ref in (lin, cub, qui):
        for ti, qi in zip(t, q, strict=True):
            assert ref.sample(ti)[0] == pytest.approx(qi)
    # Linear has a constant slope; splines start at rest and are smooth.
    assert lin.sample(0.25)[1] == pytest.approx([1.0])
    assert cub.sample(0.001)[1][0] < 0.01 and qui.sample(0.5)[0][0] == pytest.approx(0.5)
    # The quintic's acceleration vanishes at the knots: its velocity grows as t² near 0.
    assert qui.sample(0.01)[1][0] < cub.sample(0.01)[1][0]


def test_the_reference_acceleration_interpolates_the_points_and_is_zero_outside():
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0], [1.0], [0.0]])
    acc = np.array([[2.0], [-4.0], [0.0]])
    qui = JointReference(t, q, velocities=np.zeros((3, 1)), accelerations=acc)
    assert qui.acceleration(0.25) == pytest.approx([2.0 - 0.25 * 6.0])
    assert qui.acceleration(1.5) == pytest.approx([-2.0])
    assert qui.acceleration(-0.1) == pytest.approx([0.0])
    assert qui.acceleration(2.5) == pytest.approx([0.0])
    # Without accelerations in the points there is none to feed forward.
    cub = JointReference(t, q, velocities=np.zeros((3, 1)))
    assert cub.acceleration(0.5) == pytest.approx([0.0])


def test_the_feed_forward_model_is_the_simulated_arms_inertia():
    """The controller's model (the URDF's inertia plus the motors', from pinocchio) is
    the simulated arm's (MuJoCo's mass matrix of the same joints), so the realism
    profile's scale alone says how wrong the robot's model is."""
    import mujoco

    from rapidbaxter.sim.feedforward import InverseDynamics

    robot = SimRobot(one_piece_scenario(), realism="ideal", seed=0)
    try:
        sim = robot.sim
        m, d = sim.model, sim.data
        model = InverseDynamics(sim.desc)
        for side in ("left", "right"):
            dof = sim._ix.arm_dof[side]
            qdd = np.linspace(-1.0, 1.0, 7)
            vec, res = np.zeros(m.nv), np.zeros(m.nv)
            vec[dof] = qdd
            mujoco.mj_mulM(m, d, res, vec)
            expected = res[dof]
            got = model.torques(side, sim.arm_positions(side) - sim.encoder_bias[side], qdd)
            assert got == pytest.approx(expected, rel=0.02, abs=1e-3)
        assert InverseDynamics(sim.desc, 0.8).torques("left", np.zeros(7), qdd) == pytest.approx(
            0.8 * model.torques("left", np.zeros(7), qdd)
        )
    finally:
        robot.close()


def test_tracking_stays_within_tolerance():
    """A 2 s quintic move of every joint of both arms: the tracking error (reported vs
    commanded) stays under 0.03 rad during the motion and 0.02 rad at the goal."""
    robot = SimRobot(one_piece_scenario(), realism="realistic", seed=1)
    handles = []
    for side in ("left", "right"):
        arm = robot.arm(side)
        start = np.array(named_pose(robot.sim.desc, "untucked", side))
        goal = start + np.array([0.3, 0.2, -0.2, -0.4, 0.3, 0.3, 0.6]) * (
            1 if side == "left" else -1
        )
        ts = np.linspace(0, 2.0, 21)[1:]
        s = ts / 2.0
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / 2.0
        ddblend = (60 * s - 180 * s**2 + 120 * s**3) / 4.0
        d = goal - start
        traj = JointTrajectory.from_arrays(
            arm.joint_names,
            start + blend[:, None] * d,
            times=ts,
            velocities=dblend[:, None] * d,
            accelerations=ddblend[:, None] * d,
        )
        handles.append((arm, goal, arm.follow(traj)))
    for arm, goal, h in handles:
        result = h.wait(timeout=5.0)
        assert result.status.name in ("SUCCEEDED", "FAILED")  # FAILED: a false report
        assert result.max_tracking_error < 0.03
        assert np.max(np.abs(arm.joint_positions - goal)) < 0.02
    robot.close()


def test_untimed_trajectory_is_timed_by_velocity_limits(robot):
    arm = robot.left
    goal = arm.joint_positions.copy()
    goal[0] += 0.3  # s0 at 1.5 rad/s: 0.2 s
    t0 = robot.clock.now()
    result = arm.follow(JointTrajectory.from_arrays(arm.joint_names, goal[None])).wait(timeout=3)
    assert result.ok
    assert 0.2 <= robot.clock.now() - t0 < 1.5


def test_cancel_stops_the_arm_and_a_new_goal_preempts(robot):
    arm = robot.left
    goal = arm.joint_positions.copy()
    goal[0] -= 0.6
    h = arm.follow(JointTrajectory.from_arrays(arm.joint_names, goal[None], times=np.array([3.0])))
    robot.clock.sleep(0.5)
    h.cancel()
    assert h.result is not None and h.result.status.name == "CANCELLED"
    held = arm.joint_positions.copy()
    robot.clock.sleep(0.5)
    assert np.max(np.abs(arm.joint_positions - held)) < 0.02
    h1 = arm.follow(JointTrajectory.from_arrays(arm.joint_names, goal[None], times=np.array([2.0])))
    h2 = arm.follow(JointTrajectory.from_arrays(arm.joint_names, held[None], times=np.array([2.0])))
    assert h1.result is not None and h1.result.status.name == "CANCELLED"
    assert h2.wait(timeout=4).ok


@pytest.mark.parametrize("scale,deepest", [(None, 0.0015), (0.0, None)], ids=["realistic", "no-ff"])
def test_a_full_speed_approach_stops_at_its_goal_with_the_feed_forward(scale, deepest):
    """A straight 10 cm approach at full speed, realistic profile: the controller's
    inverse-dynamics feed-forward stops the fingertips within 1.5 mm of where they
    end (without it, scale 0, they dipped 4.9 mm below and a finger met the table)."""
    import dataclasses

    from rapidbaxter.geometry import Pose
    from rapidbaxter.manipulation.grasp import TopGrasp
    from rapidbaxter.motion import MoveGroup
    from rapidbaxter.scenario.realism import realism_profile
    from tests.helpers import scene_from_truth

    realism = realism_profile("realistic")
    if scale is not None:
        realism = dataclasses.replace(realism, feedforward_inertia_scale=scale)
    robot = SimRobot("rainbow", seed=1, realism=realism)
    try:
        scene, objs = scene_from_truth(robot)
        group = MoveGroup(robot, "left", scene)
        grasp = TopGrasp().choose(objs[0], group).grasp
        goal = Pose(grasp.pose.position + np.array([0.0, 0.0, 0.02]), grasp.pose.quaternion)
        group.execute(group.plan_to_pose(Pose(goal.position + [0.0, 0.0, 0.10], goal.quaternion)))
        tips = robot.description.arms["left"].gripper.tip_links
        handle = group.arm.follow(group.plan_cartesian([goal]).trajectory)
        heights = []
        while not handle.done or len(heights) < 400:
            robot.clock.sleep(0.004)
            heights.append(min(robot.sim.body_pose(t).position[2] for t in tips))
        dip = heights[-1] - min(heights)
        if deepest is not None:
            assert dip < deepest
        else:
            assert dip > 0.003  # the old controller: the test fails on it
    finally:
        robot.close()
