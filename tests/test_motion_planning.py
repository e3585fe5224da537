"""Planning scene, planner, Cartesian paths and time parameterization (no physics)."""

import contextlib
import itertools
import threading

import numpy as np
import pytest
import trimesh

from rapidbaxter.errors import (
    ConfigurationError,
    GoalInCollision,
    PlanningTimeout,
    StartInCollision,
    UnknownName,
)
from rapidbaxter.geometry import Pose
from rapidbaxter.model import load_description, named_pose
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import (
    ArmIK,
    Box,
    CartesianOptions,
    JointPlanner,
    PlannerOptions,
    PlanningScene,
    TimingOptions,
    WorldObject,
    cartesian_path,
    time_parameterize,
)
from rapidbaxter.robot import FixedObject

DESC = load_description()
TABLE = FixedObject("table_top", (0.75, 1.4, 0.03), Pose(np.array([0.605, 0.0, -0.205])))
UNTUCKED = {s: np.array(named_pose(DESC, "untucked", s)) for s in ("left", "right")}


@pytest.fixture
def scene():
    sc = PlanningScene()
    sc.add_workcell([TABLE])
    for side, q in UNTUCKED.items():
        sc.set_arm(side, q)
    return sc


@pytest.fixture(scope="module")
def ik():
    return ArmIK("left")


def _top_down(ik, x, y, z, seed=None):
    return ik.solve(
        Pose.from_rotation(np.array([x, y, z]), top_down_rotation(0.0)),
        seed if seed is not None else UNTUCKED["left"],
    )


def _dense_free(scene, side, path, step=0.002):
    for a, b in itertools.pairwise(path):
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        for k in range(n + 1):
            if not scene.is_free(side, a + (b - a) * k / n):
                return False
    return True


def test_the_untucked_robot_is_free_and_the_table_is_checked(scene, ik):
    assert scene.collisions("both") == []
    into_table = _top_down(ik, 0.6, 0.3, -0.22)
    pairs = scene.collisions("left", into_table)
    assert any("table_top" in p for p in pairs)


def test_the_planner_collides_the_body_as_the_simulator_does():
    """Both collide the torso and pedestal as the same convex parts, and every pair
    the SRDF calls ``Never``/``User`` between an arm and the body or the other arm."""
    import mujoco

    from rapidbaxter.model.mujoco_robot import robot_spec

    desc = load_description()
    model = robot_spec(desc).compile()
    data = mujoco.MjData(model)
    scene = PlanningScene(padding=0.0)
    arm = desc.arm("left")
    adr = [model.joint(j).qposadr[0] for j in arm.joints]
    lo, hi = desc.limits(arm.joints)
    body = {"torso", "pedestal"}
    rng = np.random.default_rng(0)
    agree = hits = 0
    for _ in range(300):
        q = rng.uniform(lo, hi)
        data.qpos[:] = model.qpos0
        data.qpos[adr] = q
        mujoco.mj_forward(model, data)
        sim = {
            model.body(model.geom_bodyid[c.geom1]).name in body
            or model.body(model.geom_bodyid[c.geom2]).name in body
            for c in data.contact[: data.ncon]
        }
        planner = any(set(p) & body for p in scene.collisions("left", q))
        hits += planner
        agree += planner == (True in sim)
    assert hits > 30 and agree >= 0.97 * 300, (hits, agree)
    # Measured in the rainbow demo: the left gripper touched the torso's single convex
    # hull here, 17 cm from its mesh. The parts are the torso: no contact.
    q = np.array([-0.4407, -0.4126, -0.4808, 2.5512, -1.764, -0.5415, 1.8379])
    assert not any("torso" in p for p in scene.collisions("left", q))


def test_the_torso_parts_are_padded_like_the_world(scene):
    gm = scene.checker("left").geom_model
    torso = gm.geometryObjects[gm.getGeometryId("torso_0_part0")].geometry
    raw = next(o for o in scene.robot.objects if o.name == "torso_0_part0").geometry
    grown, hull = np.array(torso.points()), np.array(raw.points())
    # Each face of the part moved out by the padding (the edges bevelled).
    normals = trimesh.convex.convex_hull(hull).face_normals
    moved = (grown @ normals.T).max(axis=0) - (hull @ normals.T).max(axis=0)
    assert moved == pytest.approx([scene.padding] * len(normals), abs=1e-4)


def test_planned_path_avoids_an_obstacle_across_the_straight_line(scene, ik):
    start, goal = UNTUCKED["left"], _top_down(ik, 0.50, 0.42, -0.10)
    planner = JointPlanner(scene, "left")
    direct = planner.plan(start, [goal])
    assert direct.stage == "direct" and len(direct.path) == 2
    scene.add_box("wall", (0.5, 0.02, 0.24), Pose(np.array([0.55, 0.30, -0.07])))
    assert not planner.segment_free(start, goal)  # the wall is across the straight line
    for options in (PlannerOptions(), PlannerOptions(lift_via=False)):
        result = JointPlanner(scene, "left", options).plan(start, [goal])
        assert result.stage == ("lift" if options.lift_via else "RRTConnect")
        assert len(result.path) > 2
        assert np.allclose(result.path[0], start) and np.allclose(result.path[-1], goal)
        assert _dense_free(scene, "left", result.path)  # 2 mm joint steps: finer than the planner's


def test_other_planners_are_selectable_by_name(scene, ik):
    goal = _top_down(ik, 0.50, 0.42, -0.10)
    scene.add_box("wall", (0.5, 0.02, 0.24), Pose(np.array([0.55, 0.30, -0.07])))
    result = JointPlanner(
        scene, "left", PlannerOptions(planner="BKPIECE1", planning_time=3.0, lift_via=False)
    ).plan(UNTUCKED["left"], [goal])
    assert result.stage == "BKPIECE1"
    with pytest.raises(UnknownName, match="RRTConnect"):
        PlannerOptions(planner="Dijkstra")


def test_typed_failures_say_which_arm_what_goal_and_what_was_tried(scene, ik):
    planner = JointPlanner(scene, "left", PlannerOptions(planning_time=0.2, attempts=2))
    into_table = _top_down(ik, 0.6, 0.3, -0.22)
    with pytest.raises(
        GoalInCollision,
        match=r"left arm: every configuration for the joint goal is in collision \(1 tried; first: .*table_top",
    ):
        planner.plan(UNTUCKED["left"], [into_table])
    with pytest.raises(StartInCollision, match="left arm: the start configuration is in collision"):
        planner.plan(into_table, [UNTUCKED["left"]])
    # Around a wall with no time to search: the planner gives up, typed.
    goal = _top_down(ik, 0.50, 0.42, -0.10)
    scene.add_box("wall", (0.5, 0.02, 0.24), Pose(np.array([0.55, 0.30, -0.07])))
    hurried = JointPlanner(
        scene, "left", PlannerOptions(planning_time=1e-9, attempts=2, lift_via=False)
    )
    with pytest.raises(
        PlanningTimeout,
        match=r"left arm: no collision-free path to the joint goal .*straight line blocked; RRTConnect 2 attempt\(s\) of 100000 collision checks, 0.00 s at most",
    ):
        hurried.plan(UNTUCKED["left"], [goal])
    with pytest.raises(ConfigurationError, match="outside the joint limits"):
        planner.plan(UNTUCKED["left"] + 10, [goal])


def test_an_ompl_attempt_ends_at_its_check_budget_not_at_the_clock(scene, ik):
    # Around the wall RRTConnect needs a few hundred collision checks. With a budget
    # of fewer it gives up, however long the clock would let it run, after the same
    # checks each time; with enough it finds the same path each time. (Bounded by
    # wall-clock time, the checks an attempt got depended on the machine's load.)
    goal = _top_down(ik, 0.50, 0.42, -0.10)
    scene.add_box("wall", (0.5, 0.02, 0.24), Pose(np.array([0.55, 0.30, -0.07])))

    def plan(checks):
        planner = JointPlanner(
            scene,
            "left",
            PlannerOptions(planning_checks=checks, planning_time=60.0, attempts=1, lift_via=False),
        )
        before = planner._dense.checker.checks
        try:
            return planner.plan(UNTUCKED["left"], [goal]).path
        except PlanningTimeout:
            return planner._dense.checker.checks - before

    spent = plan(300)
    assert isinstance(spent, int) and spent == plan(300) and spent < 1000
    path = plan(2000)
    assert isinstance(path, np.ndarray) and np.array_equal(path, plan(2000))
    with pytest.raises(ConfigurationError, match="planning_checks must be ≥ 1"):
        PlannerOptions(planning_checks=0)


def test_an_attached_piece_is_checked_against_the_world(scene, ik):
    grasp = _top_down(ik, 0.55, 0.30, -0.12)  # a piece held 6 cm above the table
    scene.set_arm("left", grasp)
    ee = scene.ee_pose("left")
    scene.add(
        WorldObject("piece", Box((0.03, 0.06, 0.02)), Pose(ee.position + np.array([0, 0, -0.01])))
    )
    scene.attach("piece", "left")
    assert "piece" in scene.attached() and "piece" not in scene.objects()
    assert scene.collisions("left", grasp) == []  # held by the fingers: allowed
    # A post next to the hand: the arm clears it, the held piece does not.
    scene.add_box("post", (0.03, 0.03, 0.3), Pose(ee.position + np.array([0.075, 0, 0.0])))
    sideways = _top_down(ik, 0.58, 0.30, -0.12, seed=grasp)
    pairs = scene.collisions("left", sideways)
    assert ("post", "piece") in pairs or ("piece", "post") in pairs
    # ... and against the table when lowered into it.
    low = _top_down(ik, 0.55, 0.30, -0.165, seed=grasp)
    assert any("piece" in p and "table_top" in p for p in scene.collisions("left", low))
    scene.detach("piece")
    assert "piece" in scene.objects()
    assert ("post", "piece") not in scene.collisions("left", sideways)  # no longer in hand
    moved = scene.get("piece").pose.position
    assert np.linalg.norm(moved - (ee.position + np.array([0, 0, -0.01]))) < 1e-6


def test_allowed_contacts_work_and_are_scoped(scene, ik):
    touching = _top_down(ik, 0.6, 0.3, -0.175)  # fingertips in the table's padding
    assert not scene.is_free("left", touching)
    with scene.allow("left_fingers", "table_top"):
        assert scene.is_free("left", touching)
        assert scene.is_free("left", touching)
    assert not scene.is_free("left", touching)  # revoked on leaving the block
    a = scene.allow("left_fingers", "table_top")
    b = scene.allow("left_fingers", "table_top")
    a.revoke()
    assert scene.is_free("left", touching)  # the other allowance still holds
    b.revoke()
    assert not scene.is_free("left", touching)
    # Allowing the fingers does not allow the rest of the hand.
    deeper = _top_down(ik, 0.6, 0.3, -0.31)
    with scene.allow("left_fingers", "table_top"):
        pairs = scene.collisions("left", deeper)
    assert pairs and all("finger" not in a and "finger" not in b for a, b in pairs)


def test_scene_is_safe_for_many_readers_and_one_writer(scene):
    errors = []

    def reader():
        try:
            for _ in range(200):
                assert scene.is_free("left", UNTUCKED["left"])
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    def writer():
        for k in range(50):
            scene.add_box(
                f"piece{k % 5}", (0.03, 0.06, 0.02), Pose(np.array([0.5, -0.2 + 0.01 * k, -0.18]))
            )

    threads = [threading.Thread(target=reader) for _ in range(3)] + [
        threading.Thread(target=writer)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors and len([n for n in scene.objects() if n.startswith("piece")]) == 5


def test_cartesian_path_is_straight_and_timed(scene, ik):
    start = _top_down(ik, 0.55, 0.30, -0.05)
    scene.set_arm("left", start)
    planner = JointPlanner(scene, "left")
    a = ik.fk(start)
    b = Pose.from_rotation(a.position + np.array([0.0, 0.0, -0.10]), a.rotation)
    cp = cartesian_path(ik, planner, start, [b])
    assert cp.fraction == pytest.approx(1.0) and len(cp.path) >= 20
    traj = time_parameterize(
        DESC.arms["left"].joints, cp.path, DESC.velocity_limits(DESC.arms["left"].joints)
    )
    for p in traj.points:
        assert p.velocities is not None and p.accelerations is not None
        x = ik.fk(np.array(p.positions)).position
        off_line = np.linalg.norm((x - a.position)[:2])
        assert off_line < 1e-3 and b.position[2] - 1e-3 <= x[2] <= a.position[2] + 1e-3
    # Into the table: only part of the line is possible, and the fraction says how much.
    into = Pose.from_rotation(a.position + np.array([0.0, 0.0, -0.30]), a.rotation)
    part = cartesian_path(ik, planner, start, [into], CartesianOptions())
    assert 0.2 < part.fraction < 0.6 and part.stopped_because.startswith("collision on the line")


def test_a_straight_line_whose_joints_turn_fast_but_smoothly_is_halved_not_refused():
    """Near a wrist singularity a joint turns fast along a straight line, but smoothly:
    a 5 mm step turning it 0.16 rad (the way down into realistic centre boxes seed 6's
    red box, refused at 25 %) goes in halves of 0.08 rad. A jump to another IK branch
    stays whole in one half, and the path stops before it."""

    class Line:
        """A joint turning 32 rad per m of the hand's travel along x; with ``flip``,
        another joint on another branch beyond 6 cm."""

        def __init__(self, flip: bool) -> None:
            self.flip = flip

        def fk(self, q):
            return Pose(np.array([q[0] / 32.0, 0.0, 0.0]))

        def solve(self, target, seed, options):
            x = float(target.position[0])
            return np.array([32.0 * x, 1.0 if self.flip and x > 0.06 else 0.0, 0, 0, 0, 0, 0])

    class Free:
        @contextlib.contextmanager
        def checking(self):
            yield

        def segment_blocked(self, a, b):
            return None

    end = [Pose(np.array([0.1, 0.0, 0.0]))]
    smooth = cartesian_path(Line(False), Free(), np.zeros(7), end)
    assert smooth.fraction == pytest.approx(1.0) and smooth.stopped_because == ""
    assert np.abs(np.diff(smooth.path, axis=0)).max() == pytest.approx(0.08)
    unsplit = cartesian_path(Line(False), Free(), np.zeros(7), end, CartesianOptions(splits=0))
    assert unsplit.fraction == 0.0 and unsplit.stopped_because == "a joint would jump 0.16 rad"
    flipped = cartesian_path(Line(True), Free(), np.zeros(7), end)
    assert flipped.fraction == pytest.approx(0.6)
    assert flipped.stopped_because.startswith("a joint would jump 1.0")
    assert flipped.path[-1][0] / 32.0 <= 0.06 and flipped.path[:, 1].max() == 0.0


def test_time_parameterization_respects_the_limits():
    names = DESC.arms["left"].joints
    vmax = DESC.velocity_limits(names)
    q0 = UNTUCKED["left"]
    path = np.array(
        [q0, q0 + [0.6, -0.3, 0.4, 0.5, 1.0, -0.8, 1.5], q0 + [1.0, 0.2, 0.0, 0.8, -0.5, 0.3, 0.0]]
    )
    for scale in (1.0, 0.3):
        traj = time_parameterize(names, path, vmax, TimingOptions(velocity_scaling=scale))
        v = np.array([p.velocities for p in traj.points])
        a = np.array([p.accelerations for p in traj.points])
        t = np.array([p.time_from_start for p in traj.points])
        assert np.all(np.abs(v) <= vmax * scale + 1e-9)
        assert np.all(np.abs(a) <= vmax / 0.5 * scale + 1e-9)  # acceleration scales alike
        assert (
            np.all(np.diff(t) > 0)
            and np.allclose(v[[0, -1]], 0)
            and np.allclose(traj.points[-1].positions, path[-1])
        )
        assert np.max(np.abs(v), axis=0).max() > 0.8 * scale * vmax.min()  # not a crawl
    slow = time_parameterize(names, path, vmax, TimingOptions(velocity_scaling=0.3)).duration
    fast = time_parameterize(names, path, vmax).duration
    assert slow > 1.8 * fast
    with pytest.raises(ConfigurationError, match="velocity_scaling"):
        TimingOptions(velocity_scaling=1.5)


def test_a_move_of_a_fraction_of_a_milliradian_is_timed_not_refused():
    """An arm that stands almost where it is sent (a named pose it nearly holds): the
    move is tiny, and timing it must not fail (toppra did on a normalized path)."""
    names = DESC.arms["left"].joints
    vmax = DESC.velocity_limits(names)
    q0 = UNTUCKED["left"]
    rng = np.random.default_rng(0)
    for size in (1e-3, 1e-4, 1e-6):
        for _ in range(5):
            step = rng.normal(size=7) * size
            bend = rng.normal(size=7) * size * 0.1
            path = np.array([q0, q0 + step / 2 + bend, q0 + step])
            traj = time_parameterize(names, path, vmax)
            v = np.array([p.velocities for p in traj.points])
            assert np.allclose(traj.points[-1].positions, path[-1], atol=1e-12)
            assert np.all(np.abs(v) <= vmax + 1e-9) and traj.duration < 0.2


def test_allow_near_checks_a_pair_at_a_smaller_padding_and_is_scoped(scene, ik):
    """The fingers' straight approach between pieces: a piece beside the open fingers,
    inside its 1 cm padding but clear of them, is allowed near (5 mm), for the fingers
    only and until revoked; a piece that the fingers truly touch is still a collision."""
    q = _top_down(ik, 0.6, 0.3, -0.12)
    scene.set_arm("left", q, gripper_opening=DESC.arms["left"].gripper.opening_range[1])
    ee = scene.ee_pose("left")
    across = ee.rotation[:, 1]  # the fingers' closing axis

    def beside(d):
        """A piece lying along the jaws, ``d`` from the hand's centre across them;
        whether the arm is free of it."""
        if "n" in scene.objects():
            scene.remove("n")
        scene.add(WorldObject("n", Box((0.0636, 0.0318, 0.0192)), Pose(ee.position + across * d)))
        return scene.is_free("left", q)

    free_at = next(d for d in np.arange(0.04, 0.1, 0.001) if beside(d))
    beside(free_at - 0.004)  # the fingers 6-7 mm from it: inside its padding only
    assert {a for a, _ in scene.collisions("left", q)} == {"l_gripper_l_finger"}
    with scene.allow_near("left_fingers", "world", 0.005):
        assert scene.is_free("left", q)
    assert not scene.is_free("left", q)  # revoked on leaving the block
    with (
        scene.allow_near("right_fingers", "world", 0.005),
        scene.allow_near("left_fingers", "table_top", 0.0),
    ):
        assert not scene.is_free("left", q)  # another arm's fingers, another object
    with scene.allow_near("left_fingers", "n", 0.005):
        assert scene.is_free("left", q)
    beside(free_at - 0.014)  # the finger 3-4 mm into it
    with scene.allow_near("left_fingers", "world", 0.0):
        assert ("l_gripper_l_finger", "n") in scene.collisions("left", q)
    with pytest.raises(ConfigurationError, match="padding"):
        scene.allow_near("left_fingers", "world", -0.001)
    with pytest.raises(ConfigurationError, match="'world'"):
        scene.add_box("world", (0.1, 0.1, 0.1), Pose(np.zeros(3)))
