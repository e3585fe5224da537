"""The stock states in machines on the simulated robot (realistic profile)."""

import contextlib
import dataclasses
import re
import threading
import time
import types

import numpy as np
import pytest

from rapidbaxter.geometry import Pose
from rapidbaxter.manipulation import BoxPlace
from rapidbaxter.motion import MoveGroup, PlanningScene, SearchArea
from rapidbaxter.perception import KnownEnvironment, PerceivedObject, PerceptionService
from rapidbaxter.robot import SimRobot
from rapidbaxter.tasks import StateMachineBuilder, TaskContext, TaskState
from rapidbaxter.tasks.states import (
    TARGET,
    DecideArmState,
    FocusState,
    GraspState,
    PlaceState,
    SearchState,
)

AREA = SearchArea(Pose(np.array([0.23, -0.30, -0.19])), 0.60, 0.30)  # the right half


def _boxes_cell(robot):
    """Perception into a planning scene, and a context with the right arm."""
    scene = PlanningScene()
    scene.add_workcell(robot.workcell)
    perception = PerceptionService(robot, scene).start()
    moves = {"right": MoveGroup(robot, "right", scene)}
    return perception, TaskContext(
        robot, world=perception.world, moves=moves, perception=perception
    )


@pytest.mark.slow
def test_one_arm_searches_focuses_picks_and_places_a_piece_in_its_box():
    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        perception, ctx = _boxes_cell(robot)
        machine = (
            StateMachineBuilder("sort_one")
            .add(
                "search",
                SearchState(AREA, sides=["right"]),
                found="focus",
                not_found="failure",
                failure="failure",
            )
            .add("focus", FocusState(), success="grasp", failure="search")
            .add("grasp", GraspState(), success="place", missed="search", failure="failure")
            .add(
                "place",
                PlaceState(BoxPlace.from_workcell(robot.workcell)),
                success="success",
                dropped="search",
                failure="failure",
            )
            .initial("search")
            .build()
        )
        outcome = machine.run(ctx)
        path = [(r.source, r.outcome) for r in machine.history]
        assert outcome == "success", path
        placed = [r for r in machine.history if r.source == "place"]
        assert placed
        # Some piece now lies in the box of its colour.
        boxes = BoxPlace.from_workcell(robot.workcell).boxes
        in_box = [
            n
            for n, p in robot.sim.piece_poses().items()
            if np.linalg.norm(
                p.position[:2] - boxes[robot.sim.layout.piece_colors[n]][0].position[:2]
            )
            < 0.03
        ]
        assert len(in_box) == 1, path
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        perception.stop()
    finally:
        robot.close()


def test_decide_arm_by_side_and_near_the_border_by_distance():
    state = DecideArmState(threshold=0.08)

    def obj(y):
        return PerceivedObject(
            1, "p", "red", (0.03, 0.06, 0.02), Pose(np.array([0.5, y, -0.18])), 0.0, "c"
        )

    assert state.decide(obj(0.20), None) == "left"
    assert state.decide(obj(-0.20), None) == "right"

    class Arm:
        def __init__(self, y):
            self.y = y

        def end_effector_pose(self):
            return Pose(np.array([0.5, self.y, 0.0]))

    # Near the border the nearer gripper takes it, even across the line.
    assert state.decide(obj(0.03), {"left": Arm(0.5), "right": Arm(0.0)}) == "right"
    # ... unless an owner says which arm can put it where it belongs.
    owned = DecideArmState(threshold=0.08, owner=lambda o: "left")
    assert owned.decide(obj(0.03), {"left": Arm(0.5), "right": Arm(0.0)}) == "left"
    assert owned.decide(obj(-0.20), {"left": Arm(0.5), "right": Arm(0.0)}) == "right"
    assert TARGET.name == "target"


def test_other_arm_takes_over_once_per_arm_then_skips():
    from rapidbaxter.tasks import ARM, PROBLEM, TaskContext
    from rapidbaxter.tasks.states import OtherArmState

    class Clock:
        def now(self):
            return 0.0

    class Robot:
        clock = Clock()

    class Arm:
        def __init__(self):
            self.moved_to = []

        def move_to_named(self, name):
            self.moved_to.append(name)

        @contextlib.contextmanager
        def scope(self):  # a move group's cancellable block of motions
            yield types.SimpleNamespace(done=False, cancel=lambda: None)

    arms = {"left": Arm(), "right": Arm()}
    ctx = TaskContext(Robot(), moves=arms, attach_face=False)
    state = OtherArmState()
    piece = PerceivedObject(
        1, "p", "red", (0.03, 0.06, 0.02), Pose(np.array([0.3, 0.2, -0.18])), 0.0, "c"
    )
    ctx.blackboard.set(TARGET, piece)
    ctx.blackboard.set(ARM, "left")
    assert state.handle(ctx) == "right"  # the left gave up: the right tries
    assert ctx.blackboard.get(ARM) == "right"
    assert arms["left"].moved_to == ["ready"]  # out of the right arm's way
    assert state.handle(ctx) == "skip"  # the right gave up too
    assert "no arm can take the red piece" in ctx.blackboard.get(PROBLEM)
    ctx.blackboard.set(TARGET, dataclasses.replace(piece, marker_id=2))  # another piece
    ctx.blackboard.set(ARM, "right")
    assert state.handle(ctx) == "left"


class MovePieceOnce(TaskState):
    """Test-only: the first time, someone moves the target piece 4 cm along its length
    just before the grasp, so the grasp closes on air."""

    def __init__(self, robot):
        super().__init__()
        self.robot, self.done = robot, False

    def handle(self, ctx):
        if not self.done:
            self.done = True
            target = ctx.blackboard.get(TARGET)
            names = {m: n for n, m in self.robot.sim.layout.piece_markers.items()}
            name = names[target.marker_id]
            pose = self.robot.sim.piece_poses()[name]
            moved = Pose(pose.position + 0.04 * pose.rotation[:, 1], pose.quaternion)
            self.robot.sim.move_piece(name, moved)
        return "success"


@pytest.mark.slow
def test_a_missed_grasp_goes_back_to_locating_the_piece_and_then_succeeds():
    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        perception, ctx = _boxes_cell(robot)
        machine = (
            StateMachineBuilder("sort_one")
            .add(
                "search",
                SearchState(AREA, sides=["right"]),
                found="focus",
                not_found="failure",
                failure="failure",
            )
            .add("focus", FocusState(), success="nudge", failure="search")
            .add("nudge", MovePieceOnce(robot), success="grasp", failure="failure")
            .add("grasp", GraspState(), success="place", missed="search", failure="failure")
            .add(
                "place",
                PlaceState(BoxPlace.from_workcell(robot.workcell)),
                success="success",
                dropped="search",
                failure="failure",
            )
            .initial("search")
            .build()
        )
        outcome = machine.run(ctx)
        path = [(r.source, r.outcome) for r in machine.history]
        assert outcome == "success", path
        assert ("grasp", "missed") in path and path[-1] == ("place", "success")
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        perception.stop()
    finally:
        robot.close()


def _search_once(slow_watcher: bool):
    """A search that stops when the first piece is seen: robot time and joints then."""
    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        perception, ctx = _boxes_cell(robot)
        objects = KnownEnvironment.objects

        def slowed(self):  # a loaded machine: the state's thread (not the robot's) lags
            if slow_watcher and threading.current_thread() is threading.main_thread():
                time.sleep(0.01)
            return objects(self)

        KnownEnvironment.objects = slowed  # type: ignore[method-assign]
        try:
            assert SearchState(AREA, sides=["right"]).handle(ctx) == "found"
        finally:
            KnownEnvironment.objects = objects  # type: ignore[method-assign]
        perception.stop()
        return robot.clock.now(), robot.right.joint_positions.copy(), ctx.blackboard.get(TARGET)
    finally:
        robot.close()


def test_a_search_stops_at_the_same_robot_time_however_late_its_watcher_looks():
    t_fast, q_fast, found_fast = _search_once(slow_watcher=False)
    t_slow, q_slow, found_slow = _search_once(slow_watcher=True)
    assert t_fast == t_slow and np.array_equal(q_fast, q_slow)
    assert found_fast.marker_id == found_slow.marker_id


def test_a_whole_search_looks_over_all_its_area_though_a_piece_is_already_known():
    robot = SimRobot("boxes", seed=2, realism="realistic")
    try:
        perception, ctx = _boxes_cell(robot)
        assert SearchState(AREA, sides=["right"]).handle(ctx) == "found"
        first = ctx.blackboard.get(TARGET)
        t = robot.clock.now()
        # Found: an ordinary search goes on at once, without a look.
        assert SearchState(AREA, sides=["right"]).handle(ctx) == "found"
        assert robot.clock.now() == t and len(ctx.log.events("search")) == 1
        # A whole one sweeps the rest (not the views the first one rested at).
        known = {o.marker_id for o in perception.world.objects()}
        assert SearchState(AREA, sides=["right"], whole=True).handle(ctx) == "found"
        perception.stop()
        first_look, whole = ctx.log.events("search")
        assert first_look.data["coverage"] < 0.9 and whole.data["coverage"] >= 0.98
        assert whole.data["recalled_views"] >= 1 and robot.clock.now() > t
        assert {o.marker_id for o in perception.world.objects()} > known | {first.marker_id}
    finally:
        robot.close()


class _Clock:
    def now(self):
        return 0.0


class _Robot:
    clock = _Clock()


def _piece(marker, colour="red", y=-0.1):
    return PerceivedObject(
        marker, f"piece_{marker}", colour, (0.03, 0.06, 0.02),
        Pose(np.array([0.5, y, -0.18])), 0.0, "c",
    )  # fmt: skip


def test_a_piece_left_for_later_is_tried_again_once_another_is_placed_then_given_up():
    from rapidbaxter.tasks import DEFERRED, PROBLEM, SKIPPED
    from rapidbaxter.tasks.states import SkipTargetState

    world = KnownEnvironment()
    world.replace([_piece(1), _piece(2)])
    ctx = TaskContext(_Robot(), world=world, attach_face=False)
    search = SearchState(AREA)
    skip = SkipTargetState(tries=3)
    wanted = search.wanted(ctx)

    def cannot_take(marker):
        ctx.blackboard.set(TARGET, world.get(marker))
        ctx.blackboard.set(PROBLEM, "a neighbour in the fingers' way")
        assert skip.handle(ctx) == "success"

    cannot_take(1)
    assert not wanted(world.get(1)) and wanted(world.get(2))  # the others first
    assert ctx.log.events("defer")[0].data["reason"] == "a neighbour in the fingers' way"
    ctx.record("place", marker=2, colour="red", result="success", final=False, back=True)
    assert not wanted(world.get(1))  # a piece put back where it was is no change
    ctx.record("place", marker=2, colour="red", result="success", final=True)  # the scene changed
    assert wanted(world.get(1))
    cannot_take(1)
    assert not wanted(world.get(1))
    ctx.record("place", marker=3, colour="red", result="success", final=True)
    assert wanted(world.get(1))
    cannot_take(1)  # the third time: for good
    assert ctx.blackboard.get(SKIPPED) == (1,) and len(ctx.blackboard.get(DEFERRED)) == 2
    ctx.record("place", marker=4, colour="red", result="success", final=True)
    assert not wanted(world.get(1))
    assert [e.kind for e in ctx.log.events() if e.kind in ("defer", "skip")] == [
        "defer", "defer", "skip"
    ]  # fmt: skip


def test_a_piece_left_for_later_is_tried_again_once_when_nothing_else_is_left():
    from rapidbaxter.tasks import PROBLEM, SKIPPED
    from rapidbaxter.tasks.states import SkipTargetState

    world = KnownEnvironment()
    world.replace([_piece(1)])
    ctx = TaskContext(_Robot(), world=world, attach_face=False)
    search, skip = SearchState(AREA), SkipTargetState()
    ctx.blackboard.set(TARGET, world.get(1))
    ctx.blackboard.set(PROBLEM, "no reachable, collision-free grasp")
    assert skip.handle(ctx) == "success"  # left for later; nothing placed since
    assert not search.wanted(ctx)(world.get(1))  # the others first (there are none) …
    # … and once a sweep found nothing else, it is taken again (with a new look) …
    assert search.wanted(ctx, later=True)(world.get(1))
    ctx.blackboard.set(TARGET, world.get(1))
    assert skip.handle(ctx) == "success"  # … failed again, the scene unchanged: …
    assert not search.wanted(ctx, later=True)(world.get(1))  # … not a third time
    assert ctx.blackboard.get(SKIPPED, ()) == ()
    ctx.record("place", marker=2, colour="red", result="success", final=True)  # it changed
    assert search.wanted(ctx)(world.get(1))


def test_done_is_done_only_when_every_piece_seen_is_placed():
    from rapidbaxter.tasks import DONE, PROBLEM, Done

    world = KnownEnvironment()
    world.replace([_piece(1), _piece(20, "yellow"), _piece(30, "green")])
    ctx = TaskContext(_Robot(), world=world, attach_face=False)
    ctx.blackboard.set(DONE, (1,))
    ctx.record("grasp", marker=20, colour="yellow", result="success")
    ctx.record("place", marker=20, colour="yellow", result="dropped", message="slipped")
    ctx.record("skip", marker=40, colour="blue", reason="no reachable grasp")  # no longer seen
    assert Done().handle(ctx) == "failure"
    left = ctx.log.events("left")[0].data["pieces"]
    assert [(p["marker"], p["colour"]) for p in left] == [
        (20, "yellow"),
        (30, "green"),
        (40, "blue"),
    ]
    assert "slipped out of the gripper" in left[0]["why"]
    assert left[1]["why"] == "seen, but not taken"
    assert "no reachable grasp" in left[2]["why"]
    assert ctx.blackboard.get(PROBLEM).startswith("3 pieces not sorted: the yellow piece 20")
    ctx.blackboard.set(DONE, (1, 20, 30, 40))
    assert Done().handle(ctx) == "success"


def test_a_lost_piece_perception_holds_is_taken_where_it_lies_else_looked_for_once():
    from rapidbaxter.tasks import LostPieces
    from rapidbaxter.tasks.states.handling import pieces_left

    world = KnownEnvironment()
    ctx = TaskContext(_Robot(), world=world, attach_face=False)
    lost = LostPieces()
    assert lost.handle(ctx) == "none"  # nothing lost
    ctx.record("place", marker=20, colour="yellow", result="dropped", fell_out=True,
               message="seen at (0.603, -0.502, -0.183) m")  # fmt: skip
    ctx.record("grasp", marker=30, colour="green", result="missed")
    # Seen where no search looks (beside the box it fell out of): go and take it —
    # when it is this arm's (at once, each arm takes its own half's).
    world.replace([_piece(20, "yellow")])
    left_half = LostPieces(predicate=lambda o: o.position[1] > 0, further=False)
    assert left_half.handle(ctx) == "none"  # at y = -0.1: not the left arm's
    assert lost.handle(ctx) == "found"
    assert ctx.blackboard.get(TARGET).marker_id == 20
    # Taken, and missed there: not again; the other one is looked for further, once.
    assert lost.handle(ctx) == "lost"
    assert lost.handle(ctx) == "none"
    why = {p["marker"]: p["why"] for p in pieces_left(ctx)}
    assert why[20] == "it fell out of its place and was not found again"


def test_a_search_forgets_the_views_it_looked_at_once_a_piece_may_have_moved():
    search = SearchState(AREA)
    ctx = TaskContext(_Robot(), world=KnownEnvironment(), attach_face=False)
    swept = search._swept(ctx)
    assert swept is not None and search._swept(ctx) is swept  # one per machine's board

    def looked_then(*events):
        swept.memory.remember("left", np.array([0.5, 0.1, 0.1]), np.zeros(7))
        for kind, data in events:
            ctx.record(kind, **data)
        return len(search._swept(ctx).memory)

    # A piece taken and put where it goes: the rest of the table is as it was seen.
    assert (
        looked_then(
            ("transition", {"source": "search", "outcome": "found"}),
            ("face", {"face": "happy", "text": "Found a red piece"}),
            ("grasp", {"marker": 1, "result": "success"}),
            ("place", {"marker": 1, "result": "success", "final": True}),
            # No grasp reachable (with both arms at once: "blocked"): nothing moved.
            ("blocked", {"marker": 2, "result": "failure", "unmoved": True}),
            ("grasp", {"marker": 2, "result": "failure", "unmoved": True}),
            # No way down found before the arm moved: the piece still in the hand.
            ("place", {"marker": 1, "result": "failure", "unmoved": True}),
        )
        == 1
    )
    # Anything that may have moved or left a piece on the table forgets every view.
    for event in [
        ("grasp", {"marker": 1, "result": "missed"}),
        ("grasp", {"marker": 1, "result": "failure"}),
        ("blocked", {"marker": 1, "result": "failure"}),  # a lift that let go, say
        ("place", {"marker": 1, "result": "dropped"}),
        ("place", {"marker": 1, "result": "failure"}),  # on the way down, say
        ("place", {"marker": 1, "result": "success", "final": False}),  # a hand-over
        ("place", {"marker": 1, "result": "success", "final": False, "back": True}),
        ("defer", {"marker": 1}),
        ("skip", {"marker": 1}),
        ("something_new", {}),
    ]:
        assert looked_then(event) == 0, event
    assert SearchState(AREA, remember=False)._swept(ctx) is None
    # Machines run at once remember each its own arm's views; the run's events are
    # both arms' (a hand-over the other arm puts down forgets them too).
    forked = ctx.fork("left")
    theirs = search._swept(forked)
    assert theirs is not None and theirs is not search._swept(ctx)
    theirs.memory.remember("left", np.array([0.5, 0.1, 0.1]), np.zeros(7))
    ctx.fork("right").record("place", marker=2, result="success", final=False)  # a hand-over
    assert len(search._swept(forked).memory) == 0


def test_machines_sharing_the_memory_forget_what_the_other_arm_changed_while_one_swept(
    monkeypatch,
):
    """Two machines at once that share ``SWEPT`` hold one memory (the other arm's views
    count). A sweep during which the other arm put a piece down for a hand-over does
    not keep its views: the piece may lie where it had looked."""
    from rapidbaxter.robot import ActionResult, ActionStatus
    from rapidbaxter.tasks import SWEPT
    from rapidbaxter.tasks.states import looking

    ctx = TaskContext(_Robot(), world=KnownEnvironment(), attach_face=False)
    left, right = ctx.fork("left", (SWEPT,)), ctx.fork("right", (SWEPT,))
    search = SearchState(AREA, sides=[])
    assert search._swept(left) is search._swept(right)  # one memory for both

    class Sweep:  # rests at one view; meanwhile the other arm hands a piece over
        report = types.SimpleNamespace(coverage=1.0, skipped={}, recalled={})
        done = True

        def __init__(self, groups, options=None, also=()):
            pass

        def start(self, area, sides, until=None, memory=None):
            memory.remember("left", np.array([0.5, 0.1, 0.1]), np.zeros(7))
            right.record("place", marker=2, result="success", final=False)
            return self

        def wait(self, timeout=None):
            return ActionResult(ActionStatus.SUCCEEDED, "covered 100% of the area", 0.0)

        def cancel(self):
            pass

    monkeypatch.setattr(looking, "BlindSearch", Sweep)
    assert search.handle(left) == "not_found"
    assert len(search._swept(right).memory) == 0  # its view is not trusted
    monkeypatch.setattr(
        Sweep,
        "start",
        lambda self, area, sides, until=None, memory=None: (
            memory.remember("left", np.array([0.5, 0.1, 0.1]), np.zeros(7)),
            self,
        )[1],
    )
    assert search.handle(left) == "not_found"  # nothing happened meanwhile: it holds
    assert len(search._swept(right).memory) == 1


def test_a_look_that_keeps_its_views_through_pieces_put_down_forgets_them_on_a_miss():
    from rapidbaxter.tasks.states import put_down_anywhere

    look = SearchState(AREA, keeps=put_down_anywhere, whole=True)
    ctx = TaskContext(_Robot(), world=KnownEnvironment(), attach_face=False)
    own = look._swept(ctx)
    assert own is not None and own is not SearchState(AREA)._swept(ctx)  # its own memory

    def looked_then(kind, **data):
        own.memory.remember("left", np.array([0.5, 0.1, 0.1]), np.zeros(7))
        ctx.record(kind, **data)
        return len(look._swept(ctx).memory)

    # A hand-over and a put-back lie where the hand let go: the planning scene has them.
    assert looked_then("place", marker=1, result="success", final=False) == 1
    assert looked_then("place", marker=1, result="success", final=False, back=True) == 1
    # A miss or a drop may leave a piece anywhere.
    assert looked_then("grasp", marker=2, result="missed") == 0
    assert looked_then("place", marker=2, result="dropped") == 0


def test_a_piece_put_down_for_later_forgets_the_views_of_its_spot_only(monkeypatch):
    """A hand-over or a put-back whose event says where it went down forgets the views
    that saw there (the search geometry tells which); without a place, or with no arm
    to tell by, every view, as a drop does."""
    from rapidbaxter.tasks.states import looking

    calls: list[tuple[float, ...]] = []

    class Geometry:
        def __init__(self, groups, options=None, also=()):
            pass

        def forget_around(self, memory, point, radius):
            calls.append((*np.round(point, 3), radius))
            return 0

    monkeypatch.setattr(looking, "BlindSearch", Geometry)
    search = SearchState(AREA)
    ctx = TaskContext(_Robot(), world=KnownEnvironment(), moves={"left": object()},
                      attach_face=False)  # fmt: skip
    swept = search._swept(ctx)

    def looked_then(kind, **data):
        swept.memory.remember("left", np.array([0.5, 0.1, 0.1]), np.zeros(7))
        ctx.record(kind, **data)
        return len(search._swept(ctx).memory)

    assert looked_then("place", marker=1, result="success", final=False, at=[0.5, 0.0, -0.18]) == 1
    assert looked_then("place", marker=1, result="success", final=False, back=True,
                       at=[0.6, -0.1, -0.18]) == 1  # fmt: skip
    assert calls == [(0.5, 0.0, -0.18, looking.PUT_DOWN_REACH), (0.6, -0.1, -0.18, 0.08)]
    assert looked_then("place", marker=1, result="success", final=False) == 0  # where?
    assert looked_then("place", marker=1, result="dropped", at=[0.5, 0.0, -0.18]) == 0
    bare = TaskContext(_Robot(), world=KnownEnvironment(), attach_face=False)
    alone = search._swept(bare)
    alone.memory.remember("left", np.array([0.5, 0.1, 0.1]), np.zeros(7))
    bare.record("place", marker=1, result="success", final=False, at=[0.5, 0.0, -0.18])
    assert len(search._swept(bare).memory) == 0  # no arm to tell what its views saw
    assert len(calls) == 2


def test_a_look_while_waiting_sweeps_until_told_and_leaves_the_target(monkeypatch):
    from rapidbaxter.robot import ActionResult, ActionStatus
    from rapidbaxter.tasks import TARGET
    from rapidbaxter.tasks.states import LookWhileWaiting, looking

    started: list[dict] = []

    class Sweep:
        report = types.SimpleNamespace(coverage=0.5, skipped={}, recalled={})
        done = True

        def __init__(self, groups, options=None, also=()):
            pass

        def start(self, area, sides, until=None, memory=None):
            started.append({"until": until, "memory": memory})
            return self

        def wait(self, timeout=None):
            return ActionResult(ActionStatus.SUCCEEDED, "stopped: the condition was met", 0.0)

        def cancel(self):
            pass

    monkeypatch.setattr(looking, "BlindSearch", Sweep)
    world = KnownEnvironment()
    world.replace([_piece(1)])
    ctx = TaskContext(_Robot(), world=world, moves={"right": object()}, attach_face=False)
    ctx.blackboard.set(TARGET, _piece(20, "yellow"))
    turn = [False]
    look = LookWhileWaiting(AREA, lambda: turn[0], sides=["right"])
    assert look.handle(ctx) == "success"
    (sweep,) = started
    assert sweep["memory"] is not None  # what it sees, later sweeps need not see again
    assert not sweep["until"]()  # a piece in the world does not stop it …
    turn[0] = True
    assert sweep["until"]()  # … its turn does
    assert ctx.blackboard.get(TARGET).marker_id == 20
    assert look.handle(ctx) == "success" and len(started) == 1  # its turn came: no sweep


def test_parking_a_parked_arm_does_not_move_it():
    from rapidbaxter.model import named_pose
    from rapidbaxter.tasks.states import ParkArm

    robot = SimRobot("boxes", seed=0)
    try:
        _, ctx = _boxes_cell(robot)
        group = ctx.moves["right"]
        assert ParkArm("right").handle(ctx) == "success"
        parked = np.array(named_pose(robot.description, "parked", "right"))
        assert np.max(np.abs(group.joint_positions - parked)) < 0.01
        moves, t = len(group.records), robot.clock.now()
        assert ParkArm("right").handle(ctx) == "success"
        assert len(group.records) == moves and robot.clock.now() == t
    finally:
        robot.close()


def test_a_search_that_could_not_look_does_not_report_an_empty_table():
    """Views it could not get to (here the whole area, out of reach): "nothing found"
    would be a guess, so the state ends ``failure`` and says how much it saw — an
    outcome, not an error, so the demo around it ends with its summary (it raised)."""
    from rapidbaxter.tasks import PROBLEM

    robot = SimRobot("boxes", seed=0)
    try:
        _, ctx = _boxes_cell(robot)
        beyond = SearchArea(Pose(np.array([1.6, -0.3, -0.19])), 0.3, 0.3)
        machine = (
            StateMachineBuilder("look")
            .add(
                "search",
                SearchState(beyond, sides=["right"]),
                found="success",
                not_found="success",
                failure="failure",
            )
            .initial("search")
            .build()
        )
        assert machine.run(ctx) == "failure"
        assert re.search(r"saw only 0% of the table.*unreachable", ctx.blackboard.get(PROBLEM))
        assert "saw only 0% of the table" in ctx.face.current.text
    finally:
        robot.close()


def test_a_search_takes_first_a_piece_with_room_for_the_fingers_beside_it():
    """Of two pieces side by side (2 cm apart across their short sides, where the
    fingers close) and one with room, the one with room is taken first though it lies
    further from the table's edge; with only the two left, the nearer. A piece higher
    up (held, in a box) takes no room on the table."""
    from rapidbaxter.manipulation.grasp import crowded

    def at(marker, x, y, z=-0.18):
        return dataclasses.replace(_piece(marker), pose=Pose(np.array([x, y, z])))

    a, b, free = at(1, 0.30, -0.25), at(2, 0.35, -0.25), at(3, 0.45, -0.30)
    world = KnownEnvironment()
    world.replace([a, b, free])
    ctx = TaskContext(_Robot(), world=world, attach_face=False)
    assert crowded(a, [b]) and crowded(b, [a]) and not crowded(free, [a, b])
    assert not crowded(a, [at(2, 0.35, -0.25, z=-0.08)])  # above it: held, or in a box
    assert not crowded(a, [at(2, 0.30, -0.18)])  # end to end: the fingers close across
    assert SearchState(AREA).handle(ctx) == "found"
    assert ctx.blackboard.get(TARGET).marker_id == 3
    world.replace([a, b])
    assert SearchState(AREA).handle(ctx) == "found"
    assert ctx.blackboard.get(TARGET).marker_id == 1


def test_a_focus_that_sees_a_neighbour_where_the_fingers_go_takes_that_one_first():
    """Crowded boxes, seed 3: the search chose the green piece 31 with room, before the
    yellow 20 beside it was seen; the focus view shows it where the fingers go, so the
    focus fails (the piece is left for later) instead of a grasp attempt that cannot
    plan. Chosen without room (no other piece had it), the focus goes on."""
    from rapidbaxter.scenario import load_scenario
    from rapidbaxter.tasks import PROBLEM
    from rapidbaxter.tasks.keys import TARGET_ROOM

    robot = SimRobot(load_scenario("boxes", seed=3, layout="crowded"), seed=3, realism="ideal")
    try:
        perception, ctx = _boxes_cell(robot)
        world = perception.world
        robot.clock.wait_until(lambda: 31 in world.snapshot(), 5.0)
        for room, outcome in ((True, "failure"), (False, "success")):
            ctx.blackboard.set(TARGET, world.get(31))
            ctx.blackboard.set(TARGET_ROOM, room)
            assert FocusState().handle(ctx) == outcome
        assert 20 in world.snapshot()
        assert "yellow piece beside the green one" in ctx.blackboard.get(PROBLEM)
    finally:
        robot.close()


def test_a_missed_piece_seen_again_within_its_estimate_s_error_lowers_the_next_grasps():
    """After a miss that showed the fingers too high, a piece seen again 16-23 mm from
    where it was missed was there (harsh random seed 2: truly 0-7 mm away, its
    estimates differing that much from one view to the next), so that arm's grasps
    near it go lower, whichever piece it grasps next; one seen 4 cm away was moved, and
    they do not, nor when the estimate is the one from before the miss (not seen
    since: it is where the fingers were sent)."""
    from rapidbaxter.tasks.states import handling

    for moved, seen_at, lower in ((0.020, 5.0, 0.008), (0.040, 5.0, 0.0), (0.0, 1.0, 0.0)):
        grasp = handling.GraspState()
        miss = handling._TooHigh("right", 1, np.array([0.5, -0.1]), 0.008, since=2.0)
        grasp._too_high.append(miss)
        found = dataclasses.replace(
            _piece(1), pose=Pose(np.array([0.5 + moved, -0.1, -0.18])), last_seen=seen_at
        )
        grasp._found_again("right", [found, dataclasses.replace(_piece(2), last_seen=5.0)])
        assert grasp.lower_at("right", np.array([0.5, -0.12])) == lower  # beside it
        assert grasp.lower_at("left", found.position) == 0.0  # the other arm's own error


@pytest.mark.slow
def test_a_hand_camera_seeing_the_pieces_below_the_table_lowers_the_first_grasp():
    """The hand camera rides on the hand: one that sees the pieces below the table sees
    from higher than the arm's model says, and the fingers there are likely as high
    (realistic centre seed 8's right arm: seen 5.9-9.9 mm low, the hand 4.6-7.6 mm too
    high, a piece held by its top 3.5 mm slipped out on its transport). The first grasp
    goes half of it lower, 4 mm at most. Here the camera's mount alone is 10 mm off,
    along its view, the arm exact: the fingertips still clear the table."""
    import mujoco

    robot = SimRobot("boxes", seed=2, realism="ideal")
    desc = robot.description
    camera = desc.arm("right").camera
    cid = mujoco.mj_name2id(robot.sim.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    robot.sim.model.cam_pos[cid] = -0.010 * desc.optical_frame(camera).rotation[:, 2]
    try:
        perception, ctx = _boxes_cell(robot)
        grasp = GraspState()
        machine = (
            StateMachineBuilder("take_one")
            .add(
                "search",
                SearchState(AREA, sides=["right"]),
                found="focus",
                not_found="failure",
                failure="failure",
            )
            .add("focus", FocusState(), success="grasp", failure="failure")
            .add("grasp", grasp, success="success", missed="failure", failure="failure")
            .initial("search")
            .build()
        )
        outcome = machine.run(ctx)
        assert outcome == "success", [(r.source, r.outcome) for r in machine.history]
        (event,) = ctx.log.events("grasp")
        assert event.data["grasp"].endswith(", 4 mm lower")
        assert robot.right.gripper.is_gripping
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        perception.stop()
    finally:
        robot.close()


def test_a_miss_s_lowering_is_carried_over_by_how_much_lower_the_arm_s_camera_sees_a_piece():
    """The hand camera rides on the hand: how much lower it sees one piece than another
    (below the table, where nothing lies) is how much higher the hand is there, wherever
    they are (harsh seed 8's right arm: within 1.6 mm over 7 pieces, its height error
    11.3-23.7 mm, and one piece closed on nothing 9 times, the lowering at its 12 mm
    most). So a miss's lowering is carried over by that, instead of fading with
    distance, up to 25 mm; without a miss, a camera seeing pieces low lowers the grasps
    by half of it, 4 mm at most (harsh seed 4's, its mount 17 mm off, sees them 25 mm
    low, its hand 4-6 mm too high)."""
    from types import SimpleNamespace

    from rapidbaxter.manipulation.grasp import TABLE
    from rapidbaxter.motion import Box, PlanningScene, WorldObject
    from rapidbaxter.tasks.states import handling

    grasp = handling.GraspState()
    far = np.array([0.5, 0.25])  # 35 cm from the miss
    # No miss yet: half of what the camera sees below the table, 4 mm at most.
    lower = [grasp.lower_at("right", far, seen=s) for s in (0.025, 0.006, -0.003)]
    assert lower == pytest.approx([0.004, 0.003, 0.0])
    assert grasp.lower_at("right", far) == 0.0  # another camera's
    grasp._too_high.append(
        handling._TooHigh("right", 1, np.array([0.5, -0.1]), 0.008, confirmed=True, seen=0.010)
    )
    lower = [grasp.lower_at("right", far, seen=s) for s in (0.022, 0.004, -0.003, 0.05)]
    assert lower == pytest.approx([0.020, 0.002, 0.0, 0.025])
    assert grasp.lower_at("right", far) == pytest.approx(0.0005)  # another camera's: faded
    assert grasp.lower_at("left", far, seen=0.022) == 0.004  # the other arm's: no miss

    scene = PlanningScene()
    scene.add(WorldObject(TABLE, Box((1.0, 1.6, 0.02)), Pose(np.array([0.6, 0.0, -0.2]))))
    right = SimpleNamespace(arm=SimpleNamespace(camera=SimpleNamespace(name="right_hand_camera")), scene=scene)  # fmt: skip

    def seen(below, camera="right_hand_camera"):
        at = Pose(np.array([0.5, -0.1, -0.18 - below]))  # -0.18: lying on the table
        return dataclasses.replace(_piece(1), pose=at, camera=camera)

    assert grasp._seen(right, seen(0.012)) == pytest.approx(0.012)
    assert grasp._seen(right, seen(-0.004)) == pytest.approx(-0.004)  # seen above it
    assert grasp._seen(right, seen(0.012, "left_hand_camera")) is None


def test_the_lowering_after_a_miss_fades_with_distance_beyond_its_radius():
    """Within 10 cm of where the fingers were found too high the next grasps go the
    whole lowering lower; beyond, 3 mm less per 10 cm (the height error of an
    uncalibrated arm changes by about that much over the table), none 37 cm away."""
    from rapidbaxter.tasks.states import handling

    grasp = handling.GraspState()
    grasp._too_high.append(
        handling._TooHigh("right", 1, np.array([0.5, -0.1]), 0.008, confirmed=True)
    )
    lower = [grasp.lower_at("right", np.array([0.5, -0.1 + d])) for d in (0.09, 0.15, 0.25, 0.40)]
    assert lower == pytest.approx([0.008, 0.0065, 0.0035, 0.0])
