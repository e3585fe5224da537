"""Picking a piece on the simulated robot (perception's estimate stood in for by the
ground truth here, or by a deliberately wrong one)."""

import dataclasses
import itertools

import numpy as np
import pytest

from rapidbaxter.geometry import Pose, rz
from rapidbaxter.hri import FaceLogger
from rapidbaxter.manipulation import MissedGrasp, SideGrasp, TopGrasp, pick
from rapidbaxter.motion import MoveGroup
from rapidbaxter.robot import SimRobot
from rapidbaxter.workpieces import DUPLO_SIZE
from tests.helpers import scene_from_truth


def _setup(realism):
    robot = SimRobot("rainbow", seed=1, realism=realism)
    scene, objs = scene_from_truth(robot)
    FaceLogger.get().attach(robot)
    return robot, scene, MoveGroup(robot, "left", scene), objs


def _right_arm_on_the_first_piece(robot):
    """A scene from the ground truth, the right arm's move group, the first piece and
    the simulator's body name of each marker."""
    scene, objs = scene_from_truth(robot)
    return scene, MoveGroup(robot, "right", scene), objs[0], _names(robot)


def _names(robot):
    """The simulator's body name of each marker."""
    return {m: n for n, m in robot.sim.layout.piece_markers.items()}


def _height(robot, marker):
    names = {m: n for n, m in robot.sim.layout.piece_markers.items()}
    return robot.sim.piece_poses()[names[marker]].position[2]


def test_of_interchangeable_grasps_the_one_the_arm_reaches_soonest_is_chosen():
    """A top grasp and the same grasp turned a half turn hold a brick alike: the one
    whose pre-grasp posture the arm reaches sooner is chosen. A side grasp's candidates
    are ranked (the end nearer the robot first): the first feasible one stands."""
    robot, scene, group, objs = _setup("ideal")
    try:
        saved = []  # s the first candidate (the old choice) would have taken longer
        for obj in objs:
            top = TopGrasp()
            feasible = [
                c for g in top.candidates(top.resting(obj, scene))
                if (c := top._feasible(g, obj, group, group.sync())) is not None
            ]  # fmt: skip
            if len(feasible) < 2:
                continue  # out of the left arm's reach
            choice = top.choose(obj, group)
            assert choice is not None
            times = [group.travel_time(c.q_pregrasp) for c in feasible]
            # (IK draws new samples each call: the same posture within a few mrad)
            assert group.travel_time(choice.q_pregrasp) < min(times) + 0.05
            saved.append(times[0] - min(times))
            side = SideGrasp()
            first = next(
                (c for g in side.candidates(side.resting(obj, scene))
                 if (c := side._feasible(g, obj, group, group.sync())) is not None),
                None,
            )  # fmt: skip
            if first is not None:
                assert side.choose(obj, group).grasp.label == first.grasp.label
        assert max(saved) > 0.15  # the layout has a piece where the choice matters
    finally:
        FaceLogger.get().detach()
        robot.close()


@pytest.mark.slow
@pytest.mark.parametrize("generator", [TopGrasp(), SideGrasp()], ids=["top", "side"])
def test_a_grasp_lifts_the_piece_without_touching_anything_else(generator):
    robot, scene, group, objs = _setup("realistic")
    try:
        obj = objs[0]
        result = pick(group, obj, generator)
        assert robot.left.gripper.is_gripping
        assert _height(robot, obj.marker_id) > obj.position[2] + 0.08
        assert obj.name in scene.attached()
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        assert robot.sim.audit.disturbances == []  # neither the piece nor its neighbours
        assert result.choice.grasp.label.startswith(type(generator).__name__[:-5].lower())
        # Held, not creeping: still in the hand after a few seconds up there.
        robot.clock.sleep(3.0)
        assert _height(robot, obj.marker_id) > obj.position[2] + 0.08
    finally:
        FaceLogger.get().detach()
        robot.close()


def _grip_and_clearance(robot, side, piece):
    """Of the piece ``side``'s fingers hold: how far down its side they touch it (from
    its top, m), and how far the fingers' lowest colliding point is above its bottom
    face (where the table was when they closed)."""
    import mujoco

    m, d = robot.sim.model, robot.sim.data
    centre = robot.sim.piece_poses()[piece].position[2]
    half = DUPLO_SIZE[2] / 2
    fingers = {g for g in range(m.ngeom)
               if m.body(m.geom_bodyid[g]).name.startswith(f"{side[0]}_gripper_")
               and (m.geom_contype[g] or m.geom_conaffinity[g])}  # fmt: skip
    touches = [c.pos[2] - centre for c in d.contact[: d.ncon]
               if {m.body(m.geom_bodyid[g]).name for g in (c.geom1, c.geom2)} & {piece}
               and {c.geom1, c.geom2} & fingers]  # fmt: skip
    low = np.inf
    for g in fingers:
        R, size = d.geom_xmat[g].reshape(3, 3), m.geom_size[g]
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            reach = float(np.abs(R[2]) @ size)
        else:  # a cylinder: radius, half-length
            az = abs(R[2, 2])
            reach = az * size[1] + size[0] * np.sqrt(max(0.0, 1 - az * az))
        low = min(low, d.geom_xpos[g][2] - reach)
    return half - min(touches), low - (centre - half)


@pytest.mark.slow
def test_a_top_grasp_holds_the_piece_below_its_middle_and_clears_the_table():
    """The fingers close low enough to hold the brick over more than half its height,
    and high enough to clear the table by more than the arm's height error. Measured
    at 5 mm above the piece's centre (the old height): they held the top 8.1 mm and
    cleared the table by 9.4 mm; the realistic profile's uncalibrated arm puts the hand
    -6.0 to +9.1 mm off the height planned (30 seeds, grasp points over the boxes
    table, the encoder bias less the told table's error), and a piece held by its top
    1.4 mm (crowded boxes seed 8, the far reach: +6.7 mm) slipped out on the lift."""
    robot = SimRobot("boxes", seed=2, realism="ideal")
    try:
        _, group, obj, names = _right_arm_on_the_first_piece(robot)
        pick(group, obj, TopGrasp())
        grip, clearance = _grip_and_clearance(robot, "right", names[obj.marker_id])
        assert grip > DUPLO_SIZE[2] / 2, grip
        assert clearance > 0.006, clearance
    finally:
        robot.close()


@pytest.mark.slow
def test_a_missed_grasp_is_typed_and_shown_and_leaves_the_arm_clear():
    robot, scene, group, objs = _setup("ideal")
    try:
        obj = objs[0]
        # Perception was wrong by 6 cm along the piece's long side: the fingers close on air.
        R = obj.pose.rotation
        wrong = dataclasses.replace(
            obj, pose=Pose(obj.position + 0.06 * R[:, 1], obj.pose.quaternion)
        )
        scene.remove(obj.name)
        with pytest.raises(MissedGrasp, match="closed on nothing"):
            pick(group, wrong, TopGrasp())
        assert not robot.left.gripper.is_gripping
        assert FaceLogger.get().current.face == "confused"
        assert group.end_effector_pose().position[2] > obj.position[2] + 0.05  # backed off
        assert abs(_height(robot, obj.marker_id) - obj.position[2]) < 0.005  # untouched
    finally:
        FaceLogger.get().detach()
        robot.close()


def test_an_approach_with_no_straight_way_down_is_typed_as_not_tried():
    """No straight way down from the pre-grasp (stood in for by a planner that finds
    none for the approach): ``ApproachBlocked``, a grasp not tried — the gripper stayed
    above the piece, which did not move."""
    from rapidbaxter.errors import PlanningFailed
    from rapidbaxter.manipulation import ApproachBlocked, GraspNotTried

    robot, _, group, objs = _setup("ideal")
    try:
        obj = objs[0]
        plan_cartesian = group.plan_cartesian

        def no_way_down(waypoints, *args, **kwargs):
            if "timing" in kwargs:  # the approach (the choice of grasp checks it from a start)
                raise PlanningFailed("left arm: the straight line down is only 0% possible")
            return plan_cartesian(waypoints, *args, **kwargs)

        group.plan_cartesian = no_way_down  # type: ignore[method-assign]
        with pytest.raises(ApproachBlocked, match="only 0% possible") as exc:
            pick(group, obj, TopGrasp())
        assert isinstance(exc.value, GraspNotTried)
        assert group.end_effector_pose().position[2] > obj.position[2] + 0.05  # above it
        assert abs(_height(robot, obj.marker_id) - obj.position[2]) < 0.001  # untouched
    finally:
        FaceLogger.get().detach()
        robot.close()


@pytest.mark.slow
def test_pick_and_place_into_the_box_of_the_colour():
    from rapidbaxter.manipulation import BoxPlace, place

    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        scene, objs = scene_from_truth(robot)
        names = {m: n for n, m in robot.sim.layout.piece_markers.items()}
        group = MoveGroup(robot, "right", scene)
        boxes = BoxPlace.from_workcell(robot.workcell)
        assert set(boxes.boxes) == {"red", "yellow", "green", "blue"}
        for obj in objs[:2]:
            pick(group, obj)
            target = place(group, obj, boxes)
            now = robot.sim.piece_poses()[names[obj.marker_id]].position
            floor = boxes.boxes[obj.colour][0].position
            assert np.linalg.norm(now[:2] - floor[:2]) < 0.02  # in its box
            assert abs(now[2] - target.position[2]) < 0.01
            assert not robot.right.gripper.is_gripping and obj.name not in scene.attached()
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        assert robot.sim.audit.disturbances == []
    finally:
        robot.close()


def test_a_retreat_with_no_straight_way_up_backs_up_the_way_down():
    """Once the piece is let go in its box, an arm with no straight way up backs up the
    joint path it came down. Before, the place failed with the piece in its box (harsh
    crowded boxes, seed 0: 43 % of the straight line possible from where the soft arm
    stopped), put-back found no way out of the box, and the demo ended."""
    from rapidbaxter.errors import PlanningFailed
    from rapidbaxter.manipulation import BoxPlace, place

    robot = SimRobot("boxes", seed=2, realism="ideal")
    try:
        scene, objs = scene_from_truth(robot)
        group, obj, names = MoveGroup(robot, "right", scene), objs[0], _names(robot)
        boxes = BoxPlace.from_workcell(robot.workcell)
        pick(group, obj)
        straight = group.plan_cartesian
        refused = []

        def no_straight_way_up(waypoints, *args, min_fraction=1.0, **kwargs):
            if min_fraction < 1.0 and not robot.right.gripper.is_gripping:  # the retreat
                refused.append(waypoints[0])
                raise PlanningFailed("right arm: the straight line up is 43% possible")
            return straight(waypoints, *args, min_fraction=min_fraction, **kwargs)

        group.plan_cartesian = no_straight_way_up
        place(group, obj, boxes)
        assert len(refused) == 2  # the stage's two tries, then the way back up
        hand = group.end_effector_pose().position
        assert hand == pytest.approx(refused[0].position, abs=0.01)  # above its spot
        now = robot.sim.piece_poses()[names[obj.marker_id]].position
        assert np.linalg.norm(now[:2] - boxes.boxes[obj.colour][0].position[:2]) < 0.02
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        robot.close()


def test_a_lowered_grasp_with_no_straight_way_that_low_goes_down_as_high_as_planned():
    """The lowering is what the hand is likely off by, not a must: where the last
    millimetres below the planned height are out of a straight line's reach (stood in
    for by a planner that refuses them; realistic centre boxes seed 6: 4 mm lower, the
    forearm met the torso at 95 % of the way down), the fingers close as high as
    planned, and the grasp says so."""
    from rapidbaxter.errors import PlanningFailed

    robot, _, group, objs = _setup("ideal")
    try:
        obj = objs[0]
        plan_cartesian = group.plan_cartesian
        floor = obj.position[2] + 0.001  # the planned grasp: 2 mm above the centre

        def not_so_low(waypoints, *args, **kwargs):
            if "timing" in kwargs and waypoints[-1].position[2] < floor:
                raise PlanningFailed("left arm: the straight line down is only 95% possible")
            return plan_cartesian(waypoints, *args, **kwargs)

        group.plan_cartesian = not_so_low  # type: ignore[method-assign]
        result = pick(group, obj, TopGrasp().lowered(0.004))
        assert result.lowered == 0.0 and result.choice.grasp.label.endswith(", not lowered")
        assert robot.left.gripper.is_gripping
    finally:
        FaceLogger.get().detach()
        robot.close()


def test_a_way_down_to_the_box_that_stops_short_backs_out_holding_the_piece():
    """A way down into the box that stops short (the hand on the wall of a box standing
    1 cm from where the cell says: harsh crowded seed 5 and random seed 7) goes back up
    above the spot, the piece still held, before the place fails. Before, the arm stayed
    where it stopped, every next plan started in the told wall, the put-back failed
    too, and the demo ended with pieces on the table."""
    from rapidbaxter.errors import ExecutionFailed
    from rapidbaxter.manipulation import BoxPlace, place

    robot = SimRobot("boxes", seed=2, realism="ideal")
    try:
        scene, objs = scene_from_truth(robot)
        group, obj = MoveGroup(robot, "right", scene), objs[0]
        boxes = BoxPlace.from_workcell(robot.workcell)
        pick(group, obj)
        straight, execute = group.plan_cartesian, group.execute
        downs = []  # the plans themselves: an id alone is reused once its plan is freed
        stopped = []

        def marked(waypoints, *args, **kwargs):
            plan = straight(waypoints, *args, **kwargs)
            if waypoints[0].position[2] < group.end_effector_pose().position[2] - 0.05:
                downs.append(plan)  # a way down to the spot
            return plan

        def stopping_short(plan, *args, **kwargs):
            if not any(plan is down for down in downs):
                return execute(plan, *args, **kwargs)
            half = group.timed(plan.path[: max(2, len(plan.path) // 2)], stage="cartesian")
            execute(half, settle=False)
            stopped.append(group.end_effector_pose().position)
            raise ExecutionFailed("right arm: the stage ended aborted (the arm did not settle)")

        group.plan_cartesian, group.execute = marked, stopping_short
        with pytest.raises(ExecutionFailed):
            place(group, obj, boxes)
        assert len(stopped) == 2  # the stage's two tries
        hand = group.end_effector_pose().position
        assert hand[2] > stopped[-1][2] + 0.03  # back up above the box
        assert robot.right.gripper.is_gripping and obj.name in scene.attached()
        group.plan_cartesian, group.execute = straight, execute
        place(group, obj, boxes)  # from there, as a put-back would
        assert not robot.right.gripper.is_gripping
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        robot.close()


@pytest.mark.slow
def test_a_grasp_that_found_the_fingers_too_high_goes_lower_there_next_time():
    """The fingers closing on nothing, or losing the piece on the lift, show the hand
    was too high there (an uncalibrated arm's height error): the next grasps by that
    arm near that place go lower, until they hold. Here the estimate is 15 mm high, as
    the hand is where an uncalibrated arm reaches high (harsh seed 2: 19 of crowded seed
    2's 30 grasps, 9 on the same two pieces, each at the same height as the last)."""
    from rapidbaxter.tasks import ARM, TARGET, GraspState, TaskContext

    robot = SimRobot("boxes", seed=2, realism="ideal")
    try:
        scene, objs = scene_from_truth(robot)
        group = MoveGroup(robot, "right", scene)
        ctx = TaskContext(robot, moves={"right": group})
        piece = objs[0]
        up = np.array([0.0, 0.0, 0.015])
        high = dataclasses.replace(piece, pose=Pose(piece.position + up, piece.pose.quaternion))
        state = GraspState(max_misses=5)
        outcomes = []
        for _ in range(4):
            # Found again, 15 mm high as before, by a look since the miss.
            ctx.blackboard.set(TARGET, dataclasses.replace(high, last_seen=robot.clock.now()))
            ctx.blackboard.set(ARM, "right")
            outcomes.append(state.handle(ctx))
            if outcomes[-1] == "success":
                break
        grasps = ctx.log.events("grasp")
        assert outcomes == ["missed", "success"] and robot.right.gripper.is_gripping
        assert "closed on nothing" in grasps[0].data["message"]
        assert grasps[1].data["grasp"].endswith(", 8 mm lower")  # 7 mm too high: held
        # Near there, that arm only; less further away.
        assert state.lower_at("right", piece.position + np.array([0.05, 0.0, 0.0])) >= 0.008
        further = state.lower_at("right", piece.position + np.array([0.15, 0.0, 0.0]))
        assert 0.0 < further < state.lower_at("right", piece.position)
        assert state.lower_at("right", piece.position + np.array([0.45, 0.0, 0.0])) == 0.0
        assert state.lower_at("left", piece.position) == 0.0
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        robot.close()


@pytest.mark.slow
def test_a_lowered_first_of_says_how_much_lower_its_grasps_go():
    """The pick reads a generator's ``lower`` to know how far its grasps already go
    below plan. ``FirstOf`` lowered its strategies but said 0 (3acca54-e9820dd: the
    pick then lowered the grasp again by as much, and the fingers pressed on the table)."""
    from rapidbaxter.manipulation import default_grasp
    from rapidbaxter.perception import PerceivedObject

    obj = PerceivedObject(3, "piece_3", "red", DUPLO_SIZE, Pose(np.array([0.6, -0.1, -0.17])), 0.0, "c")  # fmt: skip
    plain, lower = default_grasp(), default_grasp().lowered(0.004).lowered(0.006)
    assert lower.lower == pytest.approx(0.010)
    for a, b in zip(plain.candidates(obj), lower.candidates(obj), strict=True):
        assert b.pose.position[2] == pytest.approx(a.pose.position[2] - 0.010)
    low_top = lower.strategies[0].candidates(obj)[0]  # what its choose() uses
    assert low_top.pose.position[2] == pytest.approx(
        plain.candidates(obj)[0].pose.position[2] - 0.010
    )


def test_a_piece_no_upright_grasp_reaches_is_taken_leaning():
    """The grasp states' strategy tries the top grasp, then the same leaning 15° away
    from the robot, before a piece is given up. The edge layout's seed 1 puts a green
    piece at the right arm's far corner (0.70, 0.20) m: no upright grasp reaches it,
    and the campaigns gave it up (realistic and harsh)."""
    from rapidbaxter.errors import ConfigurationError
    from rapidbaxter.manipulation import BoxPlace, FirstOf, default_grasp, place
    from rapidbaxter.scenario.files import load_scenario

    robot = SimRobot(load_scenario("boxes", seed=1, layout="edge"), seed=1, realism="ideal")
    try:
        scene, objs = scene_from_truth(robot)
        group, names = MoveGroup(robot, "right", scene), _names(robot)
        piece = next(o for o in objs if o.marker_id == 30)
        assert TopGrasp().choose(piece, group) is None
        result = pick(group, piece, default_grasp())
        assert result.choice.grasp.label.startswith("side") and robot.right.gripper.is_gripping
        boxes = BoxPlace.from_workcell(robot.workcell)
        place(group, piece, boxes)
        now = robot.sim.piece_poses()[names[30]].position
        assert boxes.holds(piece, now) is True
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        assert robot.sim.audit.disturbances == []
        with pytest.raises(ConfigurationError, match="at least one grasp strategy"):
            FirstOf()
    finally:
        robot.close()


def test_a_piece_seen_below_the_table_lies_on_it_and_one_well_above_lies_on_something():
    from rapidbaxter.manipulation.grasp import REST_SNAP, TABLE
    from rapidbaxter.motion import PlanningScene
    from rapidbaxter.perception import PerceivedObject

    robot = SimRobot("boxes", seed=2, realism="ideal")
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    robot.close()
    lying = scene.objects()[TABLE].top + DUPLO_SIZE[2] / 2

    def seen_at(dz):
        obj = PerceivedObject(3, "piece_3", "red", DUPLO_SIZE,
                              Pose(np.array([0.6, -0.1, lying + dz])), 0.0, "c")  # fmt: skip
        return TopGrasp().resting(obj, scene).position[2] - lying

    assert seen_at(0.005) == pytest.approx(0.0)  # the camera's height error
    assert seen_at(-0.0102) == pytest.approx(0.0)  # crowded seed 4: 1 cm low, grasped low
    assert seen_at(-0.03) == pytest.approx(0.0)  # nothing lies below the table
    assert seen_at(REST_SNAP + DUPLO_SIZE[2]) == pytest.approx(REST_SNAP + DUPLO_SIZE[2])


def test_spectrum_place_lays_pieces_along_the_strip_and_stacks_a_colour():
    from rapidbaxter.errors import ConfigurationError
    from rapidbaxter.manipulation import SpectrumPlace
    from rapidbaxter.perception import PerceivedObject
    from rapidbaxter.workpieces import DUPLO_SIZE

    def piece(mid, colour):
        return PerceivedObject(mid, f"piece_{mid}", colour, DUPLO_SIZE, Pose(), 0.0, "truth")

    strip = SpectrumPlace(0.36, 0.32, 0.83, ["red", "green", "blue"], table_z=-0.19)
    first, second = strip(piece(0, "green")), strip(piece(1, "green"))
    assert first.position[:2] == pytest.approx([0.575, 0.36])  # the middle slot
    # The piece's long side (its y) along the strip (base x): fingers close across it.
    assert abs(first.rotation[:, 1] @ [1.0, 0.0, 0.0]) == pytest.approx(1.0)
    assert second.position[:2] == pytest.approx(first.position[:2])  # stacked on it
    assert second.position[2] - first.position[2] == pytest.approx(DUPLO_SIZE[2])
    with pytest.raises(ConfigurationError, match="no slot for purple"):
        strip(piece(50, "purple"))
    with pytest.raises(ConfigurationError, match="too short"):
        SpectrumPlace(0.36, 0.3, 0.4, ["red", "green"])(piece(0, "red"))
    # Seen after it was let go: in its slot (with 2 cm for the estimate), or not; a
    # piece that fell out frees its spot in the stack.
    green = piece(1, "green")
    assert strip.holds(green, np.array([0.575, 0.36, -0.18])) is True
    assert strip.holds(green, np.array([0.50, 0.37, -0.18])) is True  # the slot's end
    assert strip.holds(green, np.array([0.45, 0.36, -0.18])) is False  # in the red slot
    assert strip.holds(green, np.array([0.575, 0.42, -0.18])) is False  # off the strip
    assert strip.holds(piece(2, "purple"), np.zeros(3)) is None  # no slot: cannot tell
    strip.fell_out(green)
    assert strip(piece(3, "green")).position[2] == pytest.approx(second.position[2])


def test_a_box_place_tells_a_piece_in_its_box_from_one_beside_it():
    from rapidbaxter.manipulation import BoxPlace, HandOver
    from rapidbaxter.perception import PerceivedObject
    from rapidbaxter.workpieces import DUPLO_SIZE

    red = PerceivedObject(4, "piece_4", "red", DUPLO_SIZE, Pose(), 0.0, "truth")
    floor = Pose.from_rotation(np.array([0.6, -0.4, -0.18]), np.eye(3))
    boxes = BoxPlace({"red": (floor, (0.10, 0.12))})
    inside, by_the_wall = np.array([0.61, -0.38, -0.17]), np.array([0.6, -0.475, -0.17])
    # Seed 8 of the crowded boxes campaign: 10 cm from the middle, beyond the 12 cm box.
    beside = np.array([0.603, -0.502, -0.183])
    assert boxes.holds(red, inside) and boxes.holds(red, by_the_wall)
    assert boxes.holds(red, beside) is False
    turned = BoxPlace({"red": (Pose.from_rotation(floor.position, rz(np.pi / 2)), (0.10, 0.12))})
    assert turned.holds(red, np.array([0.675, -0.4, -0.17])) is True  # along its 12 cm
    assert turned.holds(red, np.array([0.6, -0.475, -0.17])) is False  # across its 10
    blue = dataclasses.replace(red, colour="blue")
    assert boxes.holds(blue, inside) is None  # no box for it: cannot tell
    # The box's stack: a piece that fell out leaves its height free for the next.
    first = boxes.pose(red)
    boxes.fell_out(red)
    assert boxes.pose(red).position[2] == pytest.approx(first.position[2])
    # A hand-over tells only for the pieces it puts in a box of its own side.
    on_the_left = Pose(np.array([0.6, 0.4, -0.18]))
    right = HandOver(BoxPlace({"red": (floor, (0.1, 0.12)), "blue": (on_the_left, (0.1, 0.12))}),
                     "right")  # fmt: skip
    assert right.holds(red, beside) is False and right.holds(blue, beside) is None


@pytest.mark.slow
def test_spectrum_place_lines_pieces_up_by_colour_along_the_strip():
    from rapidbaxter.manipulation import SpectrumPlace, place

    robot = SimRobot("rainbow", seed=1, realism="realistic")
    try:
        scene, objs = scene_from_truth(robot)
        strip, table = robot.sim.scenario.strip, robot.sim.scenario.table
        spectrum = SpectrumPlace(
            strip.y, table.center_x + strip.x_from, table.center_x + strip.x_to,
            strip.colors, table.top_z, strip.width,
        )  # fmt: skip
        group = MoveGroup(robot, "left", scene)
        names = {m: n for n, m in robot.sim.layout.piece_markers.items()}
        slot = (strip.x_to - strip.x_from) / len(strip.colors)
        for obj in objs[:2]:
            pick(group, obj)
            place(group, obj, spectrum)
            now = robot.sim.piece_poses()[names[obj.marker_id]].position
            k = strip.colors.index(obj.colour)
            x0 = table.center_x + strip.x_from + k * slot
            assert x0 <= now[0] <= x0 + slot  # in its colour's slot
            assert abs(now[1] - strip.y) < strip.width / 2
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        robot.close()


@pytest.mark.slow
def test_a_piece_that_slips_out_on_the_way_is_reported_dropped_and_given_back():
    from rapidbaxter.manipulation import BoxPlace, DroppedPiece, place

    robot = SimRobot("boxes", seed=2, realism="ideal")
    try:
        scene, group, obj, names = _right_arm_on_the_first_piece(robot)
        pick(group, obj)
        # Someone takes it out of the hand and puts it back on the table.
        robot.sim.move_piece(names[obj.marker_id], obj.pose)
        with pytest.raises(DroppedPiece, match="slipped out"):
            place(group, obj, BoxPlace.from_workcell(robot.workcell))
        assert obj.name not in scene.attached()
        assert FaceLogger.get().current.face == "surprised"
    finally:
        robot.close()


@pytest.mark.slow
def test_a_piece_that_slips_out_on_the_way_down_is_not_taken_as_put():
    """The grip is checked at the bottom of the way down, before the gripper opens: a
    piece gone from the fingers by then is dropped, not put (harsh crowded boxes seed
    9, calibrated: a green piece shot out of the fingers as the descent into its box
    began and fell on the table, and the place counted it as put)."""
    from contextlib import contextmanager

    from rapidbaxter.manipulation import BoxPlace, DroppedPiece, place
    from rapidbaxter.perception import PerceptionService

    robot = SimRobot("boxes", seed=2, realism="ideal")
    perception = PerceptionService(robot).start()
    try:
        scene, group, obj, names = _right_arm_on_the_first_piece(robot)
        pick(group, obj)
        timeline, part = group.timeline, group.timeline.part

        @contextmanager
        def slipping(arm, name):
            if name == "place_descent":  # out of the hand, back on the table
                robot.sim.move_piece(names[obj.marker_id], obj.pose)
            with part(arm, name):
                yield

        timeline.part = slipping
        with pytest.raises(DroppedPiece, match="on the way down"):
            place(group, obj, BoxPlace.from_workcell(robot.workcell), perception)
        del timeline.part
        assert obj.name not in scene.attached() and not robot.right.gripper.is_gripping
        assert FaceLogger.get().current.face == "surprised"
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        perception.stop()
        robot.close()


@pytest.mark.slow
def test_a_grip_flag_off_for_a_moment_at_the_bottom_is_not_a_slip(monkeypatch):
    """The gripping flag is off while the fingers move (the arm stopping shakes them):
    the grip check waits for the gripper to tell (harsh crowded boxes seed 8,
    calibrated: the flag off at the bottom of the way down with the piece held, the
    place took it as slipped out, and the arm rose holding it)."""
    from contextlib import contextmanager

    from rapidbaxter.manipulation import BoxPlace, place
    from rapidbaxter.perception import PerceptionService
    from rapidbaxter.robot.sim_parts import SimGripper

    robot = SimRobot("boxes", seed=2, realism="ideal")
    perception = PerceptionService(robot).start()
    try:
        scene, group, obj, names = _right_arm_on_the_first_piece(robot)
        boxes = BoxPlace.from_workcell(robot.workcell)
        pick(group, obj)
        flicker = {"on": False}
        real = SimGripper.is_gripping

        def gripping(self):
            if flicker["on"]:
                flicker["on"] = False
                return False
            return real.fget(self)

        monkeypatch.setattr(SimGripper, "is_gripping", property(gripping))
        timeline, part = group.timeline, group.timeline.part

        @contextmanager
        def shaking(arm, name):
            with part(arm, name):
                yield
            flicker["on"] = name == "place_descent"  # off once, at the bottom

        timeline.part = shaking
        place(group, obj, boxes, perception)
        del timeline.part
        truth = robot.sim.piece_poses()[names[obj.marker_id]].position
        assert boxes.holds(obj, truth) is True  # let go in its box
        assert not robot.right.gripper.is_gripping and obj.name not in scene.attached()
    finally:
        perception.stop()
        robot.close()


@pytest.mark.slow
def test_a_piece_that_slips_out_over_its_box_and_lies_in_it_is_placed():
    """A piece lost from the fingers on the way may fall into its box: the hand camera
    above the box looks, and one seen in it is placed (harsh crowded boxes seed 2: the
    demo ended saying a red piece that had fallen into the red box was lost)."""
    from rapidbaxter.manipulation import BoxPlace, place
    from rapidbaxter.perception import PerceptionService

    robot = SimRobot("boxes", seed=2, realism="ideal")
    perception = PerceptionService(robot).start()
    try:
        scene, group, obj, names = _right_arm_on_the_first_piece(robot)
        boxes = BoxPlace.from_workcell(robot.workcell)
        pick(group, obj)
        # It slips out and lands in its box.
        floor = boxes.boxes[obj.colour][0].position
        inside = Pose(floor + np.array([0.0, 0.0, obj.size[2] / 2]), obj.pose.quaternion)
        robot.sim.move_piece(names[obj.marker_id], inside)
        pose = place(group, obj, boxes, perception)
        assert boxes.holds(obj, pose.position) is True
        assert obj.name not in scene.attached() and not robot.right.gripper.is_gripping
        assert FaceLogger.get().current.text == f"The {obj.colour} piece fell into its place"
    finally:
        perception.stop()
        robot.close()


@pytest.mark.slow
def test_a_piece_seen_outside_its_box_once_let_go_is_reported_fallen_out():
    """After the retreat the hand camera looks at the piece let go: one that lies
    outside its box (here let go beside it, as a piece slid in the fingers is let go
    over the wall) is not in place. It fails on the place that took every release as
    made (crowded boxes, seed 8: "All done!" with a piece beside its box)."""
    from rapidbaxter.manipulation import BoxPlace, FellOutOfPlace, place
    from rapidbaxter.perception import PerceptionService

    class BesideTheBox(BoxPlace):
        def pose(self, obj):  # 11 cm from the box's middle, toward the table's
            spot = super().pose(obj)
            floor = self.boxes[obj.colour][0].position
            at = spot.position + np.array(
                [0.0, 0.11, obj.size[2] / 2 - (spot.position[2] - floor[2])]
            )
            return Pose(at, spot.quaternion)

    robot = SimRobot("boxes", seed=2, realism="ideal")
    perception = PerceptionService(robot).start()
    try:
        scene, objs = scene_from_truth(robot)
        group, obj, names = MoveGroup(robot, "right", scene), objs[0], _names(robot)
        boxes = BesideTheBox.from_workcell(robot.workcell)
        pick(group, obj)
        with pytest.raises(FellOutOfPlace, match="not where it was put"):
            place(group, obj, boxes, perception)
        truth = robot.sim.piece_poses()[names[obj.marker_id]].position
        assert boxes.holds(obj, truth) is False  # it truly lies beside the box
        assert FaceLogger.get().current.face == "surprised"
        assert boxes._stacks._count[obj.colour] == 0  # its spot in the box is free again
        # The next piece put in its box is in place: seen there, no error.
        since = robot.clock.now()
        pick(group, objs[1])
        place(group, objs[1], BoxPlace.from_workcell(robot.workcell), perception)
        assert perception.sighting(objs[1].marker_id, since, "right") is not None
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        perception.stop()
        robot.close()


@pytest.mark.slow
def test_a_piece_lifts_straight_up_past_a_neighbour_whose_estimate_overlaps_it():
    """A piece lifted straight off the table cannot touch a neighbour lying on it,
    whatever the neighbour's estimate says: the lift goes straight up at once. Before,
    the straight line failed on the estimate (crowded boxes, seed 4: a neighbour seen
    from afar 1 cm nearer and 2 cm low) and a free plan back to the pre-grasp posture
    swung the piece through 0.8 m up and flung it; here it found no way up at all."""
    from rapidbaxter.manipulation.pick import lying_beside
    from rapidbaxter.motion import Box, WorldObject

    robot = SimRobot("boxes", seed=2, realism="ideal")
    try:
        scene, objs = scene_from_truth(robot)
        group, obj = MoveGroup(robot, "right", scene), objs[0]
        # An estimate 5.5 cm along the piece's long side: 9 mm into its footprint.
        along = obj.pose.rotation[:, 1] * 0.055
        scene.add(
            WorldObject(
                "piece_98", Box(DUPLO_SIZE), Pose(obj.position + along, obj.pose.quaternion)
            )
        )
        assert "piece_98" in lying_beside(scene, obj, obj.position)
        assert lying_beside(scene, obj, obj.position + np.array([0.5, 0.0, 0.0])) == []
        result = pick(group, obj)
        assert result.retries == 0 and robot.right.gripper.is_gripping
        hand = group.end_effector_pose().position
        assert hand[:2] == pytest.approx(result.choice.grasp.postgrasp.position[:2], abs=0.01)
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        robot.close()


@pytest.mark.slow
def test_a_piece_put_down_for_later_stays_in_the_scene_until_perception_sees_it():
    """A hand-over or a put-back leaves the piece in the planning scene where the hand
    let go (the next piece put down keeps clear of it even before a camera has seen it
    again); a piece put in its box leaves it, for perception to report."""
    from rapidbaxter.manipulation import BoxPlace, PutBack, place

    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        scene, group, obj, names = _right_arm_on_the_first_piece(robot)
        pick(group, obj)
        place(group, obj, PutBack())
        kept = scene.objects().get(obj.name)
        truth = robot.sim.piece_poses()[names[obj.marker_id]].position
        assert kept is not None and not kept.fixed
        assert np.linalg.norm(kept.pose.position - truth) < 0.005  # where it truly lies
        pick(group, obj)
        place(group, obj, BoxPlace.from_workcell(robot.workcell))
        assert obj.name not in scene.objects() and obj.name not in scene.attached()
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        robot.close()


def test_a_hand_over_finds_room_off_a_crowded_border_and_else_puts_the_piece_back():
    from rapidbaxter.errors import PlanningFailed
    from rapidbaxter.manipulation import BoxPlace, HandOver
    from rapidbaxter.motion import PlanningScene
    from rapidbaxter.perception import PerceivedObject
    from rapidbaxter.workpieces import DUPLO_SIZE

    boxes = BoxPlace({"green": (Pose(np.array([0.45, -0.40, -0.19])), (0.09, 0.15))})
    hand_over = HandOver(boxes, "left", x=0.53)  # green's box is on the right
    found = Pose.from_rotation(np.array([0.44, 0.15, -0.18]), np.eye(3))
    green = PerceivedObject(30, "piece_30", "green", DUPLO_SIZE, found, 0.0, "truth")
    scene = PlanningScene()
    # The seed that failed before: two pieces on the border leave no room on its line.
    scene.add_box("piece_1", DUPLO_SIZE, Pose(np.array([0.524, -0.001, -0.18])))
    scene.add_box("piece_41", DUPLO_SIZE, Pose(np.array([0.676, 0.06, -0.18])))
    spot = hand_over.pose_in(green, scene)
    assert 0 < abs(spot.position[1]) <= 0.05 + 1e-9
    for name in ("piece_1", "piece_41"):
        assert np.linalg.norm(scene.get(name).pose.position[:2] - spot.position[:2]) >= 0.10
    assert not hand_over.final(green)
    # Pieces all along the middle: back where it was found, twice, then a typed failure.
    for k, x in enumerate(np.arange(0.43, 0.74, 0.06)):
        for dy in (-0.06, 0.06):
            scene.add_box(f"wall_{k}_{dy}", DUPLO_SIZE, Pose(np.array([x, dy, -0.18])))
    assert np.allclose(hand_over.pose_in(green, scene).position, found.position)
    assert np.allclose(hand_over.pose_in(green, scene).position, found.position)
    with pytest.raises(PlanningFailed, match="put back 2 times"):
        hand_over.pose_in(green, scene)


def test_a_hand_over_goes_further_into_the_other_arms_side_when_the_border_is_taken():
    from rapidbaxter.manipulation import BoxPlace, HandOver
    from rapidbaxter.manipulation.place_strategies import HANDOVER_REACH, HANDOVER_SPREAD
    from rapidbaxter.motion import Box, PlanningScene, WorldObject
    from rapidbaxter.perception import PerceivedObject
    from rapidbaxter.scenario import TableSpec, reachable_by
    from rapidbaxter.workpieces import DUPLO_SIZE

    boxes = BoxPlace({"red": (Pose(np.array([0.45, 0.40, -0.19])), (0.09, 0.15))})
    hand_over = HandOver(boxes, "right", x=0.53)  # red's box is on the left
    found = Pose.from_rotation(np.array([0.50, -0.20, -0.18]), np.eye(3))
    red = PerceivedObject(0, "piece_0", "red", DUPLO_SIZE, found, 0.0, "truth")
    scene = PlanningScene()
    # Pieces lying along the middle line, and posts standing on it between them: the
    # band along the border is taken (the "no room on the border").
    for k, x in enumerate(np.arange(0.43, 0.74, 0.06)):
        scene.add_box(f"piece_{10 + k}", DUPLO_SIZE, Pose(np.array([x, 0.0, -0.18])))
        post = Pose(np.array([x + 0.03, -0.04, -0.14]))
        scene.add(WorldObject(f"post_{k}", Box((0.02, 0.02, 0.10)), post, fixed=True))
    spot = hand_over.pose_in(red, scene).position
    assert HANDOVER_SPREAD < spot[1] <= HANDOVER_REACH + 1e-9  # into the left arm's side
    t = TableSpec()
    for side in ("left", "right"):  # the giver puts it there, the receiver takes it up
        assert reachable_by(t, spot[0] - t.center_x, spot[1], 0.0, [side])
    for name, o in scene.objects().items():
        assert np.linalg.norm(o.pose.position[:2] - spot[:2]) >= 0.06, name
    assert hand_over.put_backs == {}
    # Posts alone along the middle (fixed: not pieces): the piece keeps off them too.
    posts = PlanningScene()
    for k, x in enumerate(np.arange(0.43, 0.74, 0.06)):
        posts.add(WorldObject(f"post_{k}", Box((0.02, 0.02, 0.10)),
                              Pose(np.array([x, 0.0, -0.14])), fixed=True))  # fmt: skip
    spot = hand_over.pose_in(red, posts).position
    assert spot[1] > 0.06  # piece (3.2 cm half-length) + finger room + post off every post


@pytest.mark.slow
def _beside_an_unknown_post(offset, width):
    """The one-piece cell with a post ``offset`` m from the piece's centre, ``width`` m
    wide, where a finger comes down, that the robot does not know of (taken out of its
    planning scene): the robot, the scene, the pieces and the left arm's move group."""
    from tests.helpers import one_piece_scenario

    c, s = np.cos(0.3), np.sin(0.3)
    post = {
        "x": 0.05 + offset * c,
        "y": 0.15 + offset * s,
        "yaw": 0.3,
        "size": [width, width, 0.05],
    }
    robot = SimRobot(one_piece_scenario(obstacles=[post]), seed=0, realism="ideal")
    scene, objs = scene_from_truth(robot)
    unknown = [n for n in scene.objects() if "obstacle" in n]
    assert len(unknown) == 1
    scene.remove(unknown[0])
    return robot, scene, objs, MoveGroup(robot, "left", scene)


def test_a_piece_lost_as_it_is_lifted_is_a_missed_grasp():
    """A post the robot does not know of, just beside the piece where a finger comes
    down: the finger presses on it, the fingers hold the piece as they close and lose it
    on the lift. The pick says so (it had returned as if it held the piece)."""
    robot, scene, objs, group = _beside_an_unknown_post(0.030, 0.012)
    try:
        with pytest.raises(MissedGrasp, match="as they lifted it"):
            pick(group, objs[0], TopGrasp())
        assert not robot.left.gripper.is_gripping
        assert objs[0].name not in scene.attached()
    finally:
        robot.close()


@pytest.mark.slow
def test_an_approach_blocked_on_the_way_down_backs_off_so_the_arm_can_plan_again():
    from rapidbaxter.errors import RobotFailure

    # A post beside the piece that the robot does not know of: the approach is blocked
    # on the way. (16 mm wide: a 12 mm one let the retried approach, 2 mm above the
    # piece's centre, slide past its edge.)
    robot, scene, objs, group = _beside_an_unknown_post(0.034, 0.016)
    try:
        with pytest.raises(RobotFailure, match="stage ended"):
            pick(group, objs[0], TopGrasp())
        # Backed off straight up: the arm is clear of what it ran into and plans again.
        q = group.sync()
        assert scene.is_free("left", q)
        assert group.end_effector_pose().position[2] > objs[0].position[2] + 0.07
        assert not robot.left.gripper.is_gripping
    finally:
        robot.close()


def test_an_approach_blocked_with_no_straight_way_up_backs_up_the_way_it_came_down():
    """The back-out after a blocked approach is the place's (``back_out``): with no
    straight line up to the pre-grasp (refused here), the arm backs up the joint path
    of the approach it was sent, what the fingers touch where they stopped allowed.
    Before, the pick only tried the straight line, and the arm stayed down on the post."""
    from rapidbaxter.errors import PlanningFailed, RobotFailure

    robot, scene, objs, group = _beside_an_unknown_post(0.034, 0.016)
    try:
        straight = group.plan_cartesian
        refused = []

        def no_way_up(waypoints, *args, min_fraction=1.0, **kwargs):
            if min_fraction == 0.3:  # the back-out's straight line up
                refused.append(waypoints[0])
                raise PlanningFailed("left arm: the straight way up is 0% possible")
            return straight(waypoints, *args, min_fraction=min_fraction, **kwargs)

        group.plan_cartesian = no_way_up
        with pytest.raises(RobotFailure, match="stage ended"):
            pick(group, objs[0], TopGrasp())
        assert len(refused) == 1
        # Backed up the way down: clear of the post, up where the approach began.
        assert scene.is_free("left", group.sync())
        assert group.end_effector_pose().position[2] > objs[0].position[2] + 0.07
        assert not robot.left.gripper.is_gripping
    finally:
        robot.close()


@pytest.mark.slow
def test_a_lift_the_other_arm_is_in_the_way_of_waits_for_it_with_the_piece_held():
    """Both arms at once: the way up is where the other arm promised to be (stood in
    for by a lift that cannot plan until the other arm moves). The pick waits for the
    other arm's next motion and lifts the piece, instead of letting go at the table."""
    import threading

    from rapidbaxter.errors import PlanningFailed
    from rapidbaxter.model import named_pose
    from rapidbaxter.motion import Box, WorldObject
    from rapidbaxter.robot import JointTrajectory
    from rapidbaxter.tasks import open_cell
    from tests.helpers import one_piece_scenario

    robot = SimRobot(one_piece_scenario(), seed=0, realism="ideal")
    cell = open_cell(robot, coordinate=True)
    try:
        left = cell.ctx.moves["left"]
        coordinator, clock = cell.coordinator, robot.clock
        _, objs = scene_from_truth(robot)
        piece = objs[0]
        left.scene.add(WorldObject(piece.name, Box(DUPLO_SIZE), piece.pose))
        closed = threading.Event()
        plan_cartesian, plan_to_joints = left.plan_cartesian, left.plan_to_joints
        close = robot.left.gripper.close
        blocked = {"lifts": 0}

        def in_the_way(plan):
            def planned(*args, **kwargs):
                if closed.is_set() and coordinator.stats["right"].moves == 0:
                    blocked["lifts"] += 1
                    raise PlanningFailed("left arm: the other arm's promise is in the way")
                return plan(*args, **kwargs)

            return planned

        def moves_on() -> None:  # the other arm, a second after the close: a motion
            clock.sleep(1.0)
            q = np.array(named_pose(left.scene.desc, "parked", "right"))
            traj = JointTrajectory.from_arrays(
                robot.right.joint_names, np.stack([q, q]), np.array([0.0, 0.5])
            )
            coordinator.schedule("right", traj, clock.now())

        def closing():
            closed.set()
            actor = clock.actor("right")

            def run():
                with actor:
                    moves_on()

            threading.Thread(target=run, daemon=True).start()
            return close()

        left.plan_cartesian = in_the_way(plan_cartesian)  # type: ignore[method-assign]
        left.plan_to_joints = in_the_way(plan_to_joints)  # type: ignore[method-assign]
        robot.left.gripper.close = closing  # type: ignore[method-assign]
        with clock.actor("left"):
            result = pick(left, piece, TopGrasp())
        assert blocked["lifts"] >= 1  # it was in the way …
        assert result.obj.marker_id == piece.marker_id and robot.left.gripper.is_gripping
        assert piece.name in left.scene.attached()  # … and the piece came up with the arm
        assert _height(robot, piece.marker_id) > piece.position[2] + 0.05
    finally:
        cell.close()
        robot.close()


@pytest.mark.parametrize("in_the_way", [True, False], ids=["other-arm-in-the-way", "beyond-reach"])
def test_with_both_arms_at_once_a_grasp_waits_for_the_other_arm_only_if_it_may_be_in_the_way(
    in_the_way,
):
    """Both arms at once, a grasp that finds no way: with the other arm promised right
    over the piece, there would be one were it parked — the arm yields to it and tries
    again (three times); a piece beyond the arm's reach has none either way — a failed
    grasp at once, no yielding (measured, parallel dual demo seed 5: such a piece
    tried four times, 7.4 s of yields with the middle of the table held)."""
    from rapidbaxter.manipulation import NoGraspReachable
    from rapidbaxter.motion import Box, WorldObject
    from rapidbaxter.tasks import (
        ARM,
        TARGET,
        GraspState,
        StateMachineBuilder,
        YieldToTheOtherArm,
        open_cell,
    )
    from tests.helpers import one_piece_scenario, top_down_joints

    # At the table's centre both arms reach; 24 cm further and 25 cm to the left, the
    # right arm does not.
    x, y = (0.0, 0.0) if in_the_way else (0.24, 0.25)
    robot = SimRobot(one_piece_scenario(x=x, y=y), seed=0, realism="ideal")
    cell = open_cell(robot, coordinate=True)
    try:
        right = cell.ctx.moves["right"]
        _, objs = scene_from_truth(robot)
        piece = objs[0]
        right.scene.add(WorldObject(piece.name, Box(DUPLO_SIZE), piece.pose))
        if in_the_way:  # the left hand, promised to stay 6 cm above the piece
            hover = top_down_joints("left", piece.position + np.array([0.0, 0.0, 0.06]), 0.3)
            cell.coordinator.settle("left", hover)
        with robot.clock.actor("right"), pytest.raises(NoGraspReachable) as exc:
            pick(right, piece, TopGrasp())
        assert exc.value.other_arm is in_the_way
        assert ("even with the other arm parked" in str(exc.value)) is not in_the_way

        machine = (
            StateMachineBuilder("right_grasp", outcomes=("success", "lost", "skip", "failure"))
            .add("grasp", GraspState(), success="success", missed="lost", failure="yield")
            .add(
                "yield", YieldToTheOtherArm("right"), again="grasp", stuck="skip", failure="failure"
            )
            .initial("grasp")
            .build()
        )
        ctx = cell.ctx
        ctx.blackboard.set(TARGET, piece)
        ctx.blackboard.set(ARM, "right")
        with robot.clock.actor("right"):
            assert machine.run(ctx) == "skip"
        yields = ctx.log.events("yield")
        failed = [e for e in ctx.log.events("grasp") if e.data["result"] == "failure"]
        assert len(yields) == (3 if in_the_way else 0)
        assert len(failed) == 1  # one failed grasp either way, logged once
        assert len(ctx.log.events("blocked")) == (4 if in_the_way else 0)
    finally:
        cell.close()
        robot.close()


@pytest.mark.slow
def test_the_hand_camera_sees_a_held_piece_off_the_fingers_centre_by_its_mount_error():
    """A camera mounted 4 mm off where the robot believes sees the piece its fingers
    hold (centred by their closing) off the fingers' centre by as much, and the next
    grasps of that arm move the other way (the realistic profile's camera errors pushed
    pieces 2.4–6.6 mm as the fingers closed, disturbing some)."""
    import mujoco

    from rapidbaxter.manipulation import AimAcross
    from rapidbaxter.model import Kinematics
    from rapidbaxter.perception import PerceptionService
    from rapidbaxter.scenario.realism import RealismProfile

    off = RealismProfile(name="camera-off", camera_mount_position_error=0.004)
    robot = SimRobot("boxes", seed=5, realism=off)
    perception = PerceptionService(robot).start()
    try:
        scene, objs = scene_from_truth(robot)
        group = MoveGroup(robot, "right", scene)
        obj = min(objs, key=lambda o: o.position[1])  # the right arm's side
        # Where the mount truly is: the camera sits err (its link's frame) from the
        # URDF's, so it sees everything err nearer the other way.
        desc = robot.description
        camera = desc.arm("right").camera
        err = robot.sim.model.cam_pos[mujoco.mj_name2id(
            robot.sim.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)]  # fmt: skip
        k = Kinematics(desc)
        link = k.frame_pose(desc.arm("right").ee_link, {}).inverse() @ k.frame_pose(
            desc.camera_link(camera), {}
        )
        expected = -float((link.rotation @ err)[1])
        assert abs(expected) > 0.002  # across the fingers, this seed's camera is well off

        aim = AimAcross()
        result = pick(group, obj, TopGrasp(), perception, aim=aim)
        assert result.across == 0.0  # nothing held before: aimed as seen
        assert aim.views("right") == 1 and aim.views("left") == 0
        assert aim.offset("right") == pytest.approx(expected, abs=0.0007)
        grasp = result.choice.grasp
        moved = aim.aimed(grasp, "right").pose.position - grasp.pose.position
        assert moved == pytest.approx(-aim.offset("right") * grasp.pose.rotation[:, 1])
    finally:
        perception.stop()
        robot.close()


@pytest.mark.parametrize("leaning", ["every way", "the nearest way"])
def test_a_transport_planned_round_the_table_leaning_the_hand_is_not_taken(leaning):
    """A friction grasp holds a brick hanging below the fingers: a transport that leans
    the hand over lets it slide out (realistic rotated boxes, seed 6: the planner's way
    round the table to the red box leant the hand 62°, and the brick shot out). Such a
    way is not taken: the other way round is, where it does not lean; else the piece is
    raised and goes over. Either way it goes into its box. (Taken, the way below lets
    this piece slip out of the fingers: a DroppedPiece.)"""
    import importlib

    from rapidbaxter.manipulation import BoxPlace, place

    module = importlib.import_module("rapidbaxter.manipulation.place")
    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        _, group, obj, names = _right_arm_on_the_first_piece(robot)
        pick(group, obj)
        plan_to_joints, executed, goals = group.plan_to_joints, [], []

        def bent(start, goal, timing=None):
            # The wrist bent 1.2 rad halfway: the hand leant ~70° from the vertical.
            halfway = (start + goal) / 2 + np.array([0, 0, 0, 0, 0, 1.2, 0])
            return group.timed(np.stack([start, halfway, goal]), timing=timing)

        def round_the_table(goal, start=None, timing=None):
            goals.append(goal)
            if leaning == "the nearest way" and len(goals) > 1:
                return plan_to_joints(goal, start, timing)
            return bent(group.sync() if start is None else start, goal, timing)

        group.plan_to_joints = round_the_table
        execute = group.execute
        group.execute = lambda plan, **kw: executed.append(plan) or execute(plan, **kw)
        place(group, obj, BoxPlace.from_workcell(robot.workcell))
        group.plan_to_joints = plan_to_joints
        transport = executed[0]
        if leaning == "every way":
            assert transport.stage == "through"
        else:  # to the other way's posture above the box
            assert transport.stage != "through" and len(goals) == 2
            assert np.allclose(transport.path[-1], goals[1])
        way_round = bent(transport.path[0], transport.path[-1])
        assert module._lean_on(group, way_round.path) > module.CARRY_LEAN
        assert module._lean_on(group, transport.path) <= module.CARRY_LEAN
        now = robot.sim.piece_poses()[names[obj.marker_id]].position
        floor = BoxPlace.from_workcell(robot.workcell).boxes[obj.colour][0].position
        assert np.linalg.norm(now[:2] - floor[:2]) < 0.02  # in its box
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        assert robot.sim.audit.disturbances == []
    finally:
        robot.close()


def test_a_joint_line_between_far_postures_is_split_where_the_hand_stays_upright():
    """Between two postures far apart (the red box by the body of realistic crowded
    boxes seed 6, from a pick across the table, both raised 20 cm), the straight joint
    line is blocked or leans the hand over; the postures with the hand halfway between
    split it into lines that are free and lean it no more than the carry allows."""
    import importlib

    from rapidbaxter.scenario import load_scenario

    module = importlib.import_module("rapidbaxter.manipulation.place")
    robot = SimRobot(load_scenario("boxes", seed=6, layout="crowded"), seed=6, realism="ideal")
    try:
        scene, _ = scene_from_truth(robot)
        group = MoveGroup(robot, "right", scene)
        picked = np.array([0.43, -0.79, 0.8, 2.24, -1.13, 0.6, 0.2])
        over_box = np.array([1.49, 0.13, -1.4, 2.49, -1.35, -1.57, 1.34])

        def raised(q):
            hand = group.ik.fk(q)
            return module._posture_at(group, Pose(hand.position + [0, 0, 0.2], hand.quaternion), q)

        a, b = raised(picked), raised(over_box)
        line = np.stack([a, b])
        assert (
            not group.planner.segment_free(a, b) or module._lean_on(group, line) > module.CARRY_LEAN
        )
        between = module._upright_between(group, a, b, module.UPRIGHT_SPLITS)
        assert between
        for p, q in itertools.pairwise([a, *between, b]):
            assert group.planner.segment_free(p, q)
            assert module._lean_on(group, np.stack([p, q])) <= module.CARRY_LEAN
            assert scene.is_free("right", q)
    finally:
        robot.close()
