"""Both arms at once, on the simulator with the arms colliding for real: motions
coordinated in time, and an arm that is late stopping the other."""

import itertools
import threading

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError
from rapidbaxter.geometry import Pose
from rapidbaxter.motion import (
    ArmCoordinator,
    CoordinationOptions,
    MoveGroup,
    OtherArmInTheWay,
    SearchArea,
)
from rapidbaxter.motion.coordination import Commitment
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario.parts import TABLE_TOP_Z
from rapidbaxter.tasks import open_cell

DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # the gripper pointing down


def _pose(x: float, y: float) -> Pose:
    return Pose(np.array([x, y, TABLE_TOP_Z + 0.18]), DOWN)


def _through_the_middle(group: MoveGroup):
    """The left arm's motion through the middle of the table and back to where it was."""
    there = group.plan_to_pose(_pose(0.72, -0.02))
    back = group.plan_to_joints(group.joint_positions, start=there.goal)
    return group.timed(np.vstack([there.path, back.path[1:]]))


def _at_once(robot: SimRobot, work: dict) -> dict:
    """Run each side's ``work()`` on its own thread, as actors of the clock."""
    out: dict = {}
    actors = {side: robot.clock.actor(side) for side in work}

    def run(side: str) -> None:
        with actors[side]:
            try:
                out[side] = work[side]()
            except Exception as exc:
                out[side] = exc

    threads = [threading.Thread(target=run, args=(s,)) for s in work]
    for t in threads:
        t.start()
    robot.clock.wait_until(lambda: len(out) == len(work), None)
    for t in threads:
        t.join()
    return out


def _cross(coordinate: bool):
    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=coordinate)
    left, right = cell.ctx.moves["left"], cell.ctx.moves["right"]
    through = _through_the_middle(left)
    to_middle = right.plan_to_pose(_pose(0.72, 0.0))
    out = _at_once(robot, {"left": lambda: left.execute(through),
                           "right": lambda: right.execute(to_middle)})  # fmt: skip
    result = (out, robot.sim.audit.disallowed(), robot.sim.arm_clearance, cell.coordinator)
    cell.close()
    robot.close()
    return result


def test_uncoordinated_arms_crossing_the_middle_meet():
    # The scene the next test coordinates, without coordination: the referee sees
    # the arms collide (so the next test's clean run is not luck).
    _, contacts, clearance, _ = _cross(coordinate=False)
    assert any(c["kind"] == "self" for c in contacts)
    assert clearance.min_distance < 0.0


def test_coordinated_arms_crossing_the_middle_do_not_meet():
    out, contacts, clearance, coordinator = _cross(coordinate=True)
    assert out["left"].ok and out["right"].ok  # both got there
    assert contacts == []
    assert clearance.min_distance >= 0.02  # the referee's own measure
    stats = coordinator.stats
    assert stats["left"].delayed == 0  # first to commit, it went at once
    assert stats["right"].delayed == 1 and stats["right"].waited > 0.5  # it waited its turn
    assert min(stats["left"].min_planned, stats["right"].min_planned) >= 0.03


def test_a_late_arm_is_stopped_for():
    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    left, right, coordinator = cell.ctx.moves["left"], cell.ctx.moves["right"], cell.coordinator
    through = _through_the_middle(left)
    to_middle = right.plan_to_pose(_pose(0.72, 0.0))
    # The left arm promises the motion at full speed, but runs it three times slower
    # (a slow arm): the right arm, scheduled on the promise, must be stopped in time.
    points = through.trajectory.points
    slow = type(through.trajectory).from_arrays(
        through.trajectory.joint_names,
        np.array([p.positions for p in points]),
        np.array([3.0 * (p.time_from_start or 0.0) for p in points]),
    )

    def late_left():
        coordinator.schedule("left", through.trajectory, robot.clock.now())
        return robot.left.follow(slow).wait()

    out = _at_once(robot, {"left": late_left, "right": lambda: right.execute(to_middle)})
    assert isinstance(out["right"], OtherArmInTheWay), out["right"]
    assert "left arm is" in str(out["right"]) and coordinator.stats["right"].stops == 1
    assert robot.sim.audit.disallowed() == []
    assert robot.sim.arm_clearance.min_distance >= 0.01
    cell.close()
    robot.close()


def test_the_distance_between_the_arms():
    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    c = cell.coordinator
    q_left, q_right = robot.left.joint_positions, robot.right.joint_positions
    d = c.distance(q_left, q_right)
    assert 0.1 < d < 1.0
    # The same as the planner's exact distance over every pair of arm objects.
    import coal
    import pinocchio as pin

    cell.ctx.moves["left"].sync()  # the robot's joints into the scene
    scene = cell.scene
    model, data = scene.model, scene.model.createData()
    full = scene.configuration()
    pin.forwardKinematics(model, data, full)
    rg = scene.robot
    exact = min(
        coal.distance(
            rg.objects[i].geometry,
            _tf(data.oMi[rg.objects[i].parentJoint] * rg.objects[i].placement),
            rg.objects[j].geometry,
            _tf(data.oMi[rg.objects[j].parentJoint] * rg.objects[j].placement),
            coal.DistanceRequest(),
            coal.DistanceResult(),
        )
        for i in rg.moving["left"]
        for j in rg.moving["right"]
    )
    assert d == pytest.approx(exact, abs=1e-6)
    cell.close()
    robot.close()


def _tf(m):
    import coal

    return coal.Transform3s(m.rotation, m.translation)


def test_commitments_hold_their_ends():
    q0, q1 = np.zeros(7), np.ones(7)
    from rapidbaxter.robot import JointTrajectory

    c = Commitment.of("left", JointTrajectory.from_arrays(
        [f"j{i}" for i in range(7)], np.stack([q0, q1]), np.array([0.0, 2.0])), 10.0)  # fmt: skip
    assert c.end == 12.0
    got = c.at(np.array([5.0, 11.0, 20.0]))
    assert np.allclose(got[0], q0) and np.allclose(got[1], 0.5) and np.allclose(got[2], q1)


def test_an_arm_s_past_promises_say_where_it_was():
    from rapidbaxter.motion import PlanningScene
    from rapidbaxter.robot import JointTrajectory

    class Clock:
        t = 0.0

        def now(self) -> float:
            return self.t

    clock = Clock()
    coordinator = ArmCoordinator(PlanningScene(), clock)
    q0, q1 = np.full(7, 0.1), np.full(7, 0.5)
    clock.t = 1.0
    coordinator.settle("right", q0)  # at rest at q0 from 1 s …
    clock.t = 2.0  # … then a motion to q1 from 2 s to 4 s, promised at 2 s …
    traj = JointTrajectory.from_arrays([f"j{i}" for i in range(7)], np.stack([q0, q1]),
                                       np.array([0.0, 2.0]))  # fmt: skip
    assert coordinator.schedule("right", traj, 2.0) == 2.0
    clock.t = 3.0
    coordinator.settle("right", np.full(7, 0.3))  # … stopped half way, at 3 s
    rows = coordinator.promised("right", 1.0, 4.0, step=0.5)
    assert rows.shape == (7, 7)
    # The promise in force at each time, though a later one replaced it.
    assert np.allclose(rows[:, 0], [0.1, 0.1, 0.1, 0.2, 0.3, 0.3, 0.3])
    # An arm that promised nothing is where the planning scene has it.
    scene_left = coordinator.scene.arm_joints("left")
    assert np.allclose(coordinator.promised("left", 0.0, 1.0), scene_left[None, :])


def test_bad_options_are_clear():
    with pytest.raises(ConfigurationError, match="stop_margin"):
        CoordinationOptions(margin=0.02, stop_margin=0.03)
    with pytest.raises(ConfigurationError, match="step"):
        CoordinationOptions(step=0.0)
    assert isinstance(ArmCoordinator, type)


def test_a_region_is_held_by_one_arm_at_a_time_first_come_first_served():
    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    c, clock = cell.coordinator, robot.clock
    held: list[tuple[str, float, float]] = []

    def work(side: str, times: int, first_wait: float):
        def run():
            clock.sleep(first_wait)
            for _ in range(times):
                with c.reserve(side, "middle"):
                    t0 = clock.now()
                    clock.sleep(1.0)
                    held.append((side, t0, clock.now()))
            return side

        return run

    # The left arm takes the middle twice in a row; the right asks while it holds it.
    _at_once(robot, {"left": work("left", 2, 0.0), "right": work("right", 1, 0.5)})
    assert [h[0] for h in held] == ["left", "right", "left"]  # it queued behind the right
    spans = sorted((a, b) for _, a, b in held)
    assert all(b1 <= a2 + 1e-9 for (_, b1), (a2, _) in itertools.pairwise(spans))  # never both
    assert c.stats["right"].reserve_waits == 1 and c.stats["left"].reserve_waits == 1
    assert c.holder("middle") is None
    cell.close()
    robot.close()


def test_a_region_released_early_goes_to_the_arm_waiting_for_it():
    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    c, clock = cell.coordinator, robot.clock
    got: dict[str, float] = {}

    def left():
        with c.reserve("left", "middle"):
            clock.sleep(1.0)
            assert c.release("left", "middle")  # done with it, though the work goes on
            assert not c.release("left", "middle")  # released once
            clock.sleep(2.0)
        return "left"

    def right():
        clock.sleep(0.5)
        t0 = clock.now()
        with c.reserve("right", "middle"):
            got["right"] = clock.now() - t0
            assert not c.release("left", "middle")  # not the left's to free now
            clock.sleep(3.0)  # still holding it as the left's block ends
            assert c.holder("middle") == "right"
        return "right"

    t0 = clock.now()
    _at_once(robot, {"left": left, "right": right})
    assert got["right"] == pytest.approx(0.5, abs=0.06)  # not the left's whole 3 s
    assert c.holder("middle") is None
    assert clock.now() - t0 == pytest.approx(4.0, abs=0.1)  # the right: 1 s + its 3 s
    cell.close()
    robot.close()


def test_two_parts_of_a_region_are_held_at_once_and_the_whole_only_alone():
    """The parallel dual demo's middle: the arms work at once on border pieces in
    stretches of it apart; work that needs all of it (a hand-over) waits for both, and
    in turn holds up either stretch; first come, first served between requests that
    overlap."""
    from rapidbaxter.motion.coordination import overlap, part

    near, far = part("middle", 0.3, 0.5), part("middle", 0.55, 0.75)
    assert overlap("middle", near) and overlap(far, "middle") and not overlap(near, far)
    assert overlap(near, part("middle", 0.45, 0.65)) and not overlap("middle", "middles")
    with pytest.raises(ConfigurationError, match="lo < hi"):
        part("middle", 0.5, 0.3)
    with pytest.raises(ConfigurationError, match=r"middle/0\.35:0\.55"):
        overlap("middle/near", "middle")
    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    c, clock = cell.coordinator, robot.clock
    spans: dict[str, list[tuple[float, float]]] = {"left": [], "right": []}

    def work(side: str, regions: list[tuple[float, str, float]]):
        def run():
            for at, region, hold in regions:
                clock.wait_until(lambda at=at: clock.now() >= t0 + at, None)
                with c.reserve(side, region):
                    a = clock.now() - t0
                    clock.sleep(hold)
                    spans[side].append((round(a, 1), round(clock.now() - t0, 1)))
            return side

        return run

    t0 = clock.now()
    _at_once(robot, {
        # The left: the near stretch at 0 s for 2 s; then all of it, asked at 2.5 s.
        "left": work("left", [(0.0, near, 2.0), (2.5, "middle", 1.0)]),
        # The right: the far stretch at 0.5 s for 3 s (at once with the left's near
        # one); then the near one, asked at 3 s, behind the left's whole middle.
        "right": work("right", [(0.5, far, 3.0), (3.0, near, 1.0)]),
    })  # fmt: skip
    (left_near, whole), (right_far, right_near) = spans["left"], spans["right"]
    assert left_near == pytest.approx((0.0, 2.0), abs=0.06)
    assert right_far == pytest.approx((0.5, 3.5), abs=0.06)  # no wait for the near one
    assert whole == pytest.approx((3.5, 4.5), abs=0.06)  # waited for the far one
    assert right_near == pytest.approx((4.5, 5.5), abs=0.06)  # queued behind the whole
    assert c.stats["right"].reserve_waits == 1 and c.stats["left"].reserve_waits == 1
    assert c.free_for("left", "middle") and c.holder(near) is None
    cell.close()
    robot.close()


def test_an_arm_works_meanwhile_while_it_waits_for_a_region_and_keeps_its_turn():
    """An arm waiting for the middle sweeps its own half meanwhile (the parallel dual
    demo): its place in the queue is kept, so the arm that lets the middle go and asks
    for it again at once goes behind it; the work is not counted as waiting, and work
    that fails leaves the queue."""
    from rapidbaxter.errors import ActionCancelled

    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    c, clock = cell.coordinator, robot.clock
    order: list[str] = []
    worked: list[tuple[float, float]] = []

    def left():
        for _ in range(2):  # it asks again at once after letting the middle go
            with c.reserve("left", "middle"):
                order.append("left")
                clock.sleep(2.0)
        return "left"

    def right():
        clock.sleep(0.5)

        def meanwhile():
            t0 = clock.now()
            clock.wait_until(lambda: c.turn("right", "middle"), None)
            worked.append((t0, clock.now()))

        with c.reserve("right", "middle", meanwhile=meanwhile):
            order.append("right")
            clock.sleep(1.0)
        return "right"

    t0 = clock.now()
    _at_once(robot, {"left": left, "right": right})
    assert order == ["left", "right", "left"]
    ((a, b),) = worked
    assert a - t0 == pytest.approx(0.5, abs=0.06) and b - t0 == pytest.approx(2.0, abs=0.06)
    assert c.stats["right"].waited == pytest.approx(0.0, abs=0.06)  # it worked, 1.5 s
    assert c.stats["right"].reserve_waits == 0

    def fails():
        raise ActionCancelled("the sweep was cancelled")

    with c.reserve("left", "middle"):
        with pytest.raises(ActionCancelled), c.reserve("right", "middle", meanwhile=fails):
            pass
        assert c.free_for("left", "middle")  # the right is no longer queued
    assert c.free_for("right", "middle") and c.holder("middle") is None
    cell.close()
    robot.close()


def test_an_arm_waits_for_the_other_s_motions_and_rest_or_gives_up_when_it_makes_none():
    from rapidbaxter.robot import JointTrajectory

    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    c, clock = cell.coordinator, robot.clock
    q0 = robot.left.joint_positions.copy()
    names = list(robot.left.joint_names)
    waited: dict[str, tuple[bool, float]] = {}

    def left():
        for start in (1.0, 3.0):  # two 1-s motions, scheduled at 1 s and at 3 s
            clock.sleep(start - clock.now())
            traj = JointTrajectory.from_arrays(names, np.stack([q0, q0 + 0.05]),
                                               np.array([0.0, 1.0]))  # fmt: skip
            c.schedule("left", traj, clock.now())
        return "left"

    def right():
        t0 = clock.now()
        # Nothing started within 0.5 s: the left arm is not about to move away.
        waited["idle"] = (c.wait_for_the_other("right", idle=0.5, timeout=10.0), clock.now() - t0)
        t0 = clock.now()
        moved = c.wait_for_the_other("right", motions=2, rest=True, timeout=10.0)
        waited["two"] = (moved, clock.now() - t0)
        return "right"

    _at_once(robot, {"left": left, "right": right})
    assert waited["idle"][0] is False and waited["idle"][1] == pytest.approx(0.5, abs=0.05)
    # Its second motion started at 3 s and ended at 4 s: 3.5 s after the second wait began.
    assert waited["two"][0] is True and waited["two"][1] == pytest.approx(3.5, abs=0.1)
    assert c.motions("left") == 2 and c.motions("right") == 0
    t0 = clock.now()
    assert not c.wait_for_the_other("right", timeout=1.0)  # it moves no more
    assert clock.now() - t0 == pytest.approx(1.0, abs=0.05)

    # One motion, then none: with ``idle``, the arm has moved on once it has rested that
    # long after it (it stays there), not after the whole timeout for a second one.
    def once():
        clock.sleep(0.2)
        traj = JointTrajectory.from_arrays(names, np.stack([q0 + 0.05, q0]), np.array([0.0, 1.0]))
        c.schedule("left", traj, clock.now())
        return "left"

    def patient():
        t0 = clock.now()
        moved = c.wait_for_the_other("right", motions=2, idle=0.5, timeout=10.0)
        waited["settled"] = (moved, clock.now() - t0)
        return "right"

    _at_once(robot, {"left": once, "right": patient})
    assert waited["settled"][0] is True  # it moved, and rests: 0.2 + 1 + 0.5 s
    assert waited["settled"][1] == pytest.approx(1.7, abs=0.1)

    # A long motion under way when the wait begins: the arm is moving on, though it
    # starts no new motion within ``idle`` (a 3-s focus motion, say); the wait ends
    # once it has rested ``idle`` after it (before, it gave up at 0.5 s).
    def long():
        traj = JointTrajectory.from_arrays(names, np.stack([q0, q0 + 0.05]), np.array([0.0, 3.0]))
        c.schedule("left", traj, clock.now())
        return "left"

    def later():
        clock.sleep(0.5)
        t0 = clock.now()
        moved = c.wait_for_the_other("right", motions=2, idle=0.5, timeout=10.0)
        waited["under_way"] = (moved, clock.now() - t0)
        return "right"

    _at_once(robot, {"left": long, "right": later})
    assert waited["under_way"][0] is True  # 2.5 s of it left, then 0.5 s at rest
    assert waited["under_way"][1] == pytest.approx(3.0, abs=0.1)
    cell.close()
    robot.close()


def test_a_search_the_other_arm_is_in_the_way_of_waits_for_it_out_of_the_middle():
    """An arm whose views the other arm blocks waits for it to move on at its parked
    pose when it reaches into the middle: the other may be waiting for it (the parallel
    dual demo, seed 2 on a loaded machine: each arm waited for the other, and the
    search ended the demo). Before, it waited where it stood."""
    from rapidbaxter.model import named_pose
    from rapidbaxter.tasks.states import SearchState
    from rapidbaxter.tasks.states.arms import reaches_into
    from rapidbaxter.tasks.states.looking import MAKE_WAY_BAND, MAKE_WAY_HOME

    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    right = cell.ctx.moves["right"]
    try:
        right.execute(right.plan_to_pose(_pose(0.72, 0.0)))  # its hand over the middle
        assert reaches_into(right, 0.0, MAKE_WAY_BAND)
        search = SearchState(SearchArea(Pose(np.array([0.3, -0.3, -0.19])), 0.5, 0.3),
                             sides=["right"])  # fmt: skip
        t0 = robot.clock.now()
        assert search._other_arm_moved_on(cell.ctx) is False  # the left arm stays put
        parked = np.array(named_pose(right.scene.desc, MAKE_WAY_HOME, "right"))
        assert np.abs(robot.right.joint_positions - parked).max() < 0.02
        assert not reaches_into(right, 0.0, MAKE_WAY_BAND)
        yields = cell.ctx.log.events("yield")
        assert yields[-1].data["waited"] == pytest.approx(robot.clock.now() - t0, abs=1e-3)
        assert robot.sim.audit.disallowed() == []
    finally:
        cell.close()
        robot.close()


def test_a_finished_arm_stands_by_and_turns_aside_only_for_an_arm_that_waits_for_it():
    """The parallel dual demo's arm that is done stays where its last look left it,
    until the other arm waits for it to move on (a last view, a grasp in its way):
    then it turns aside. Before, it turned aside as it ended, in case (measured, bench
    dual at 54415c4: every run at once ended with a park, 1.6 s, that no look needed)."""
    from rapidbaxter.tasks import Team
    from rapidbaxter.tasks.states import Finished
    from rapidbaxter.tasks.states.arms import is_parked, reaches_into

    robot = SimRobot("rainbow", seed=0)
    cell = open_cell(robot, coordinate=True)
    ctx, right, coordinator = cell.ctx, cell.ctx.moves["right"], cell.coordinator
    assert coordinator is not None
    try:
        right.execute(right.plan_to_pose(_pose(0.72, 0.0)))  # its last view, by the middle
        team = Team(("left", "right"), owner=lambda o: "right")

        def left_ends(team: Team) -> None:
            robot.clock.sleep(1.0)
            team.finish("left")

        # The other arm, with no work left either (idle), ends needing no room: the
        # right arm ends where it was.
        team.set_idle("left", True)
        moves = coordinator.motions("right")
        out = _at_once(robot, {"right": lambda: Finished(team, "right", poll=0.1).handle(ctx),
                               "left": lambda: left_ends(team)})  # fmt: skip
        assert out["right"] == "success" and coordinator.motions("right") == moves
        assert reaches_into(right, 0.0, 0.25)
        # The other arm waits for it to move on: it turns aside, and the wait ends.
        team = Team(("left", "right"), owner=lambda o: "right")
        team.set_idle("left", True)

        def left_waits() -> bool:
            moved = coordinator.wait_for_the_other("left", motions=1, idle=2.0, timeout=10.0)
            team.finish("left")
            return moved

        out = _at_once(robot, {"right": lambda: Finished(team, "right", poll=0.1).handle(ctx),
                               "left": left_waits})  # fmt: skip
        assert out == {"right": "success", "left": True}
        assert is_parked(right) and not coordinator.waits_for_the_other("left")
        assert robot.sim.audit.disallowed() == []
    finally:
        cell.close()
        robot.close()
