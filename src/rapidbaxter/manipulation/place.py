"""Place: the pick's stages in reverse, with a strategy for where (thesis §4.4; the
strategies are in :mod:`~rapidbaxter.manipulation.place_strategies`). The place itself:
above the spot (into a box, on a calibrated robot: a look at where the box truly
stands, :mod:`~rapidbaxter.perception.box_rim`), straight down, open, let the scene and
perception have the piece back, straight up; where the piece belongs (a box, a strip
slot), a still image that shows it stayed there.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import replace
from functools import partial

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from rapidbaxter.errors import NoIKSolution, PlanningError, PlanningFailed, RobotFailure
from rapidbaxter.geometry import Pose, yaw_of
from rapidbaxter.hri import FaceLogger, Faces
from rapidbaxter.manipulation.grasp import PRE_POSTURES, TABLE, TopGrasp
from rapidbaxter.manipulation.pick import back_out, back_up, given_back, lying_beside, run_stage
from rapidbaxter.manipulation.place_strategies import PlaceGenerator
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import (
    MotionPlan,
    MoveGroup,
    PlanningScene,
    TimingOptions,
)
from rapidbaxter.perception import PerceivedObject, PerceptionService, look_until_steady
from rapidbaxter.perception.box_rim import look_at_box
from rapidbaxter.scenario.fixed import FixedObject

log = logging.getLogger(__name__)


class DroppedPiece(RobotFailure):
    """The held piece is no longer in the gripper: it lies somewhere, to be found again."""


class FellOutOfPlace(DroppedPiece):
    """The piece let go did not stay where it was put: the hand camera saw it outside
    its box or strip slot after the arm rose (it slipped in the fingers on the way and
    was let go over the wall, say). It lies near there, to be found again."""


class PlaceNotTried(PlanningFailed):
    """No way down to the spot was found before the arm moved: nothing was touched,
    the table is as it was (the piece still in the hand)."""


RELEASE_GAP = 0.01  # m between the piece's bottom and the surface when the gripper opens

CARRY_SWING = 1.5
"""rad: a joint turning further than this on the way to the spot (the arm turning
round to reach it, when no posture near its own can go straight down there) carries
the piece at :data:`CARRY_TIMING`. Measured (crowded boxes, seed 3, the red box by the
robot's body): a transport whose elbow and wrist turned 2.2 and 2.3 rad at full speed
(4.8 s) swung the brick round in the fingers by 80° and threw it 0.5 m; transports of
up to 1.24 rad held."""

CARRY_TIMING = TimingOptions(velocity_scaling=0.5)
"""Half the velocity and acceleration limits, for a transport that turns the arm round."""

CARRY_LEAN = np.radians(30.0)
"""rad the hand may lean from the vertical on the way to the spot, beyond how it leans
at either end. A friction grasp holds a brick hanging below the fingers; leant over, the
brick slides along the pads. Measured (realistic rotated boxes, seed 6, the red box by
the robot's body): a transport the planner took round the table (the elbow turning
round 2.1 rad, at half speed) leant the hand 62°, and the brick crept 11 mm towards
the fingertips and then shot out, thrown off the table; transports leaning up to 21°
held. Such a way is passed for another way above the spot that does not lean so, else
goes over the table, the piece raised first (:data:`CARRY_RAISE`; there, 25°, and the
brick went into its box): see :func:`_carry`."""

_LEAN_STEP = 0.05  # rad of joint travel between the points where a path's lean is computed


def place(
    group: MoveGroup,
    obj: PerceivedObject,
    where: PlaceGenerator | Callable[[PerceivedObject], Pose],
    perception: PerceptionService | None = None,
    face: FaceLogger | None = None,
    approach: float = 0.10,
) -> Pose:
    """Put the held ``obj`` down where the strategy says; returns the piece's pose."""
    face = face or FaceLogger.get()
    scene, side = group.scene, group.side
    target = where.pose_in(obj, scene) if isinstance(where, PlaceGenerator) else where(obj)
    yaw = yaw_of(target) + np.pi / 2
    held = scene.attached().get(obj.name)
    lift = np.array([0.0, 0.0, RELEASE_GAP])

    def release_pose(gripper_yaw: float) -> Pose:
        R = top_down_rotation(gripper_yaw)
        # Where the hand must be for the piece (held as grasped) to be over the spot.
        offset = (
            R @ held.in_hand.position
            if held is not None
            else np.array([0.0, 0.0, -TopGrasp().height])
        )
        return Pose.from_rotation(target.position - offset + lift, R)

    face.show(Faces.CONCENTRATING, f"Placing the {obj.colour} piece")
    face.look_at(target.position)
    generator = where if isinstance(where, PlaceGenerator) else None
    touch = [TABLE, *(generator.contacts(obj) if generator is not None else [])]
    # What it is put on or beside: pieces already in that spot (a stack in a box).
    touch += [
        name
        for name, o in scene.objects().items()
        if not o.fixed
        and name != obj.name
        and float(np.linalg.norm(o.pose.position[:2] - target.position[:2])) < max(obj.size[:2])
    ]

    def allowances(also: Sequence[str] = ()) -> ExitStack:
        """What may touch in the last centimetres: the fingers and the piece, the
        piece and what it goes on or beside (and ``also``), the fingers and those."""
        stack = ExitStack()
        stack.enter_context(scene.allow(f"{side}_fingers", obj.name))
        for name in (*touch, *also):
            stack.enter_context(scene.allow(obj.name, name))
            stack.enter_context(scene.allow(f"{side}_fingers", name))
        return stack

    # Both ways round hold the piece (a parallel gripper), each from several arm
    # postures above the spot (IK samples; near the head or the other arm few fit). A
    # way is possible when a collision-free posture above has a straight way down.
    q_now = group.sync()
    error: RobotFailure | None = None

    def ways_down(also: Sequence[str] = ()) -> list[tuple[float, Pose, Pose, np.ndarray]]:
        nonlocal error
        ways = []
        for gripper_yaw in (yaw, yaw + np.pi):
            down = release_pose(gripper_yaw)
            above = Pose(down.position + np.array([0.0, 0.0, approach]), down.quaternion)
            try:
                postures = group.ik_goals(above, q_now)[:PRE_POSTURES]
            except RobotFailure as exc:
                if exc.fatal:
                    raise
                error = exc
                continue
            for q_above in postures:
                if not scene.is_free(side, q_above):
                    break  # the free ones come first
                with allowances(also):
                    try:
                        group.plan_cartesian([down], start=q_above)
                    except RobotFailure as exc:
                        if exc.fatal:
                            raise
                        error = exc
                        continue
                # The smallest swing of the arm first: a wrist turned round at speed
                # flings the piece out of the fingers.
                ways.append((float(np.max(np.abs(q_above - q_now))), down, above, q_above))
                break
        return ways

    ways = ways_down()
    # Blocked by a piece beside the spot (one placed before, its estimate from far
    # views: measured, a neighbour in the colour strip ~1 cm off made the way down
    # collide): go above the spot anyway, look at the neighbours from there, and check
    # the way down again with what the camera sees.
    beside = _beside(scene, obj, target, touch) if perception is not None else []
    look_first = not ways and bool(beside)
    if look_first:
        ways = ways_down(also=beside)
    if not ways:
        raise PlaceNotTried(
            f"{side} arm: no way to put the {obj.colour} piece down at "
            f"({', '.join(f'{v:.3f}' for v in target.position)}) m ({error})"
        )
    down, above, carry, planned = _carry(group, q_now, ways, obj.colour)

    def first_carry() -> MotionPlan:
        return planned.pop() if planned else carry()

    parts = group.timeline
    walls = _box_walls(group, generator, obj) if perception is not None else []
    with parts.part(side, "transport"):
        # Not settled above the spot (unless it looks): the descent starts from there.
        run_stage(group, first_carry, settle=look_first or bool(walls))
    if walls and group.arm.gripper.is_gripping:
        # Where the box truly stands (``harsh``: put down by hand to ±1 cm after the cell
        # was measured), from above it: the piece goes into the box's middle as seen.
        with parts.part(side, "place_look"):
            moved = look_at_box(group.arm.camera, group.robot.clock, walls, obj.colour,
                                stop=group.cancelled)  # fmt: skip
        group.check_cancelled()
        if moved is not None:
            shift = _way_down_shifted(group, down, np.array([*moved, 0.0]), allowances)
            log.info("%s arm: the %s box seen %.1f, %.1f mm from where it was told; the "
                     "spot moved %.1f, %.1f mm", side, obj.colour, 1000 * moved[0],
                     1000 * moved[1], 1000 * shift[0], 1000 * shift[1])  # fmt: skip
            target = Pose(target.position + shift, target.quaternion)
            down = Pose(down.position + shift, down.quaternion)
            above = Pose(above.position + shift, above.quaternion)

    def look_beside() -> None:
        """Look at the pieces beside the spot from above it, still, until their
        estimates are steady, and let the scene take them."""
        assert perception is not None
        with parts.part(side, "place_look"):
            for name in _beside(scene, obj, target, touch):
                marker = _marker_of(name, perception)
                if marker is not None:
                    look_until_steady(perception.world, marker, group.robot.clock,
                                      PLACE_LOOK, stop=group.cancelled)  # fmt: skip
            group.check_cancelled()
            group.robot.clock.sleep(0.1)  # the scene takes the estimates (10 Hz)

    def slipped_out(where: str) -> Pose:
        """The piece is no longer in the gripper (it slipped out ``where``): it may lie
        in its place (measured, harsh crowded boxes seed 2: a red piece slipped out
        over the red box, and the demo ended saying it was lost, with every piece
        sorted), which the hand camera's next still image tells; else it is dropped."""
        given_back(scene, obj, perception)
        if generator is not None and generator.final(obj) and perception is not None:
            with parts.part(side, "place_check"):
                seen = _seen_after(group, perception, obj)
            if seen is not None and generator.holds(obj, seen):
                log.info("%s arm: the %s piece %d slipped out %s and lies in its place",
                         side, obj.colour, obj.marker_id, where)  # fmt: skip
                face.show(Faces.HAPPY, f"The {obj.colour} piece fell into its place")
                return Pose(seen, target.quaternion)
        face.failure(f"I dropped the {obj.colour} piece", Faces.SURPRISED)
        raise DroppedPiece(
            f"{side} arm: the {obj.colour} piece {obj.marker_id} slipped out of the "
            f"gripper {where}: locate it again"
        )

    if look_first:
        look_beside()
    if not _still_held(group):
        return slipped_out("on the way to its place")
    descents: list[MotionPlan] = []  # ways down planned (and so sent to the arm)

    def descent() -> MotionPlan:
        descents.append(group.plan_cartesian([down]))
        return descents[-1]

    with allowances():
        with parts.part(side, "place_descent"):
            # Not settled: the piece stands on its place; the last millimetre of the
            # arm settles while the gripper opens.
            try:
                try:
                    run_stage(group, descent, settle=False)
                except PlanningFailed:
                    # Blocked now by a neighbour's estimate, new since the check (frames
                    # seen on the way): look at it from here, once, and try again.
                    if look_first or perception is None or not _beside(scene, obj, target, touch):
                        raise
                    log.info("%s arm: the way down is blocked by a piece beside it: looking",
                             side)  # fmt: skip
                    look_beside()
                    run_stage(group, descent, settle=False)
            except RobotFailure as exc:
                if exc.fatal or not descents:
                    raise
                back_out(group, above, descents)
                raise
        # Out of the fingers on the way down (measured, harsh crowded boxes seed 9,
        # calibrated: a green piece held 2 s over its box shot out sideways as the
        # descent began and fell on its side on the table; the gripper, closed on
        # nothing, was opened there, and the place counted the piece as put).
        held_down = _still_held(group)
        if held_down:
            with parts.part(side, "release"):
                _let_go(group)
        if held_down and obj.name in scene.attached():
            # Put down for later (a hand-over, back where it was): it stays in the scene
            # where the hand let go until perception reports it, so that the next piece
            # put down keeps clear of it (measured: the dual demo's second hand-over, the
            # first piece not seen again yet, went 6 cm from it, and neither arm could
            # then take either). In a box, perception's word is awaited as before.
            keep = generator is not None and not generator.final(obj)
            let_go = scene.detach(obj.name, keep=keep)
            if let_go is not None:  # where the hand let go of it, down on the table
                at = np.array([*let_go.pose.position[:2], target.position[2]])
                scene.add(replace(let_go, pose=Pose(at, let_go.pose.quaternion)))
        if not held_down:
            given_back(scene, obj, perception)
        elif perception is not None:
            perception.include(obj.marker_id)
        with parts.part(side, "retreat"):
            # Straight up; failing that, back up the joint path it came down (measured,
            # harsh crowded boxes seed 0: from where the soft arm stopped in the red
            # box, the straight line up was 43 % possible, a joint jumping 0.16 rad;
            # the place failed with the piece let go in its box, and the demo ended).
            run_stage(
                group,
                partial(group.plan_cartesian, [above], min_fraction=0.5),
                lambda: back_up(group, *descents),
                settle=False,
            )
    if not held_down:
        return slipped_out("on the way down")
    if generator is not None and generator.final(obj) and perception is not None:
        with parts.part(side, "place_check"):
            seen = _seen_after(group, perception, obj)
        if seen is None:
            log.info("%s arm: the %s piece %d not seen after it was let go: taken as put",
                     side, obj.colour, obj.marker_id)  # fmt: skip
        if seen is not None and generator.holds(obj, seen) is False:
            generator.fell_out(obj)
            face.failure(f"The {obj.colour} piece fell out of its place", Faces.SURPRISED)
            # Looked at until perception holds it, where it lies (beside a box,
            # where no search looks), to be taken again from there.
            with parts.part(side, "place_check"):
                look_until_steady(perception.world, obj.marker_id, group.robot.clock,
                                  FELL_LOOK, stop=group.cancelled)  # fmt: skip
            raise FellOutOfPlace(
                f"{side} arm: the {obj.colour} piece {obj.marker_id} was seen at "
                f"({', '.join(f'{v:.3f}' for v in seen)}) m after it was let go, not "
                f"where it was put ({', '.join(f'{v:.3f}' for v in target.position)}): "
                "locate it again"
            )
    face.show(Faces.HAPPY, f"The {obj.colour} piece is in place")
    return target


def _carry(
    group: MoveGroup,
    start: np.ndarray,
    ways: Sequence[tuple[float, Pose, Pose, np.ndarray]],
    colour: str,
) -> tuple[Pose, Pose, Callable[[], MotionPlan], list[MotionPlan]]:
    """Which of ``ways`` (swing, way down, above it, the posture above) to take, and how
    the piece goes there: the smallest swing's, if its planned transport leans the hand
    no more than :data:`CARRY_LEAN`; else the next way's that does not lean so (measured,
    realistic crowded boxes seed 6: the red piece's way of a 2.2 rad swing, planned
    round the table, leant the hand 80°; the other way round, a 2.5 rad turn of the
    wrist, does not lean it); else the smallest swing's raised over the table
    (:func:`_raised_carry`); else as planned. Returns the way down, above it, what plans
    the transport (again, on a retry) and its first plan (none: its planning failed,
    and the stage tries again, as any stage does)."""
    leaning: tuple[Pose, Pose, Callable[[], MotionPlan], MotionPlan, np.ndarray] | None = None
    timing: TimingOptions | None = None
    for i, (swing, down, above, q_above) in enumerate(sorted(ways, key=lambda w: w[0])):
        how = CARRY_TIMING if swing > CARRY_SWING else None
        carry: Callable[[], MotionPlan] = partial(group.plan_to_joints, q_above, timing=how)
        try:
            plan = carry()
        except PlanningError:
            if i == 0:
                return down, above, carry, []
            continue
        if _lean_on(group, plan.path) <= CARRY_LEAN:
            if leaning is not None:
                log.info("%s arm: the %s piece goes the other way round (the planned way "
                         "leans the hand over)", group.side, colour)  # fmt: skip
            return down, above, carry, [plan]
        if leaning is None:
            leaning, timing = (down, above, carry, plan, q_above), how
    assert leaning is not None
    down, above, planned_carry, plan, q_above = leaning
    raised = _raised_carry(group, start, q_above, timing)
    if raised is not None:
        log.info("%s arm: the %s piece is raised %.0f cm to go over (the planned way "
                 "leans the hand over)", group.side, colour, 100 * raised[0])  # fmt: skip
        return down, above, partial(group.plan_through, raised[1], timing=timing), [raised[2]]
    log.warning("%s arm: the %s piece goes a way that leans the hand %.0f° over (no "
                "upright way found)", group.side, colour, np.degrees(_lean_on(group, plan.path)))  # fmt: skip
    return down, above, planned_carry, [plan]


def _lean_on(group: MoveGroup, path: np.ndarray) -> float:
    """rad the hand leans from the vertical along the joint ``path`` (its rows joined by
    straight joint lines), beyond how it leans at either end."""
    points = [path[0]]
    for a, b in itertools.pairwise(path):
        steps = max(1, int(np.ceil(np.max(np.abs(b - a)) / _LEAN_STEP)))
        points += list(np.linspace(a, b, steps + 1)[1:])
    leans = [float(np.arccos(np.clip(-group.ik.fk(q).rotation[2, 2], -1.0, 1.0))) for q in points]
    return max(leans) - max(leans[0], leans[-1])


CARRY_RAISE = (0.15, 0.3)
"""m the hand may raise a piece, straight up, before a transport that would otherwise
lean it over, and lower it again over the spot: a joint line between two postures far
apart dips (measured, the seed-6 transport of :data:`CARRY_LEAN`: by 11 cm, into the
table), and the planner's way round leans the hand."""


UPRIGHT_SPLITS = 3
"""Times a leaning joint line is split at most (:func:`_upright_between`): up to seven
postures between its ends."""


def _raised_carry(
    group: MoveGroup, start: np.ndarray, goal: np.ndarray, timing: TimingOptions | None
) -> tuple[float, list[np.ndarray], MotionPlan] | None:
    """A way from ``start`` to ``goal`` through the postures with the hand raised
    :data:`CARRY_RAISE` above each, and between them where their joint line leans the
    hand over, postures holding the hand upright on the way (the lowest height whose
    way leans the hand no more than :data:`CARRY_LEAN`): the height, the via postures,
    the plan; None: none does."""
    for height in CARRY_RAISE:
        up = np.array([0.0, 0.0, height])
        ends = [
            _posture_at(group, Pose(hand.position + up, hand.quaternion), q)
            for q, hand in ((q, group.ik.fk(q)) for q in (start, goal))
        ]
        if ends[0] is None or ends[1] is None:
            continue
        between = _upright_between(group, ends[0], ends[1], UPRIGHT_SPLITS)
        if between is None:
            continue
        waypoints = [ends[0], *between, ends[1], goal]
        try:
            plan = group.plan_through(waypoints, start=start, timing=timing)
        except PlanningError:
            continue
        if _lean_on(group, plan.path) <= CARRY_LEAN:
            return height, waypoints, plan
    return None


def _posture_at(group: MoveGroup, pose: Pose, near: np.ndarray) -> np.ndarray | None:
    """A collision-free posture of the hand at ``pose``, solved from ``near``; None:
    none found there."""
    try:
        q = group.ik.solve(pose, near, group.options.ik, group.rng)
    except NoIKSolution:
        return None
    return q if group.scene.is_free(group.side, q) else None


def _upright_between(
    group: MoveGroup, a: np.ndarray, b: np.ndarray, splits: int
) -> list[np.ndarray] | None:
    """Postures between ``a`` and ``b`` whose joint lines, in turn, are free and lean
    the hand no more than :data:`CARRY_LEAN`: none when the line a–b is so; else the
    posture with the hand halfway between (its orientation halfway round), solved from
    the joints halfway, and what each half needs, split at most ``splits`` times. None:
    no such postures (no free posture halfway, or a line still leaning or blocked)."""
    if _lean_on(group, np.stack([a, b])) <= CARRY_LEAN and group.planner.segment_free(a, b):
        return []
    if splits == 0:
        return None
    ha, hb = group.ik.fk(a), group.ik.fk(b)
    turn = Slerp([0.0, 1.0], Rotation.from_matrix([ha.rotation, hb.rotation]))(0.5)
    halfway = Pose.from_rotation((ha.position + hb.position) / 2, turn.as_matrix())
    m = _posture_at(group, halfway, (a + b) / 2)
    if m is None:
        return None
    first = _upright_between(group, a, m, splits - 1)
    second = _upright_between(group, m, b, splits - 1) if first is not None else None
    if first is None or second is None:
        return None
    return [*first, m, *second]


def _way_down_shifted(
    group: MoveGroup, down: Pose, shift: np.ndarray, allowances: Callable[[], ExitStack]
) -> np.ndarray:
    """``shift``, or half of it, or none: the most of it with a straight way down from
    where the arm is. The neighbouring boxes stand where they are told in the planning
    scene, though the hand that measured the cell moved them alike (measured: ``harsh``
    random seed 8, calibrated: the red box seen 2–4 cm off, its piece's way down ran
    into the yellow box's told walls, and the piece, never put in, was dropped later)."""
    for share in (1.0, 0.5):
        with allowances():
            try:
                group.plan_cartesian([Pose(down.position + share * shift, down.quaternion)])
            except RobotFailure as exc:
                if exc.fatal:
                    raise
                continue
        return share * shift
    return np.zeros(3)


def _box_walls(
    group: MoveGroup, generator: PlaceGenerator | None, obj: PerceivedObject
) -> list[FixedObject]:
    """The told walls of the box ``obj`` goes into, where a look at it is worth its time
    (none: not into a box, or a robot not calibrated). The look measures the box from
    the camera's reported pose, which only a calibrated robot knows to a millimetre:
    measured (boxes seed 5, ``harsh`` without calibration), the fits were 20–30 mm off
    across the hand, worse than the box's ±1 cm; from the camera's true pose, within
    3 mm in ``harsh``'s images."""
    if generator is None or not generator.final(obj) or group.scene.desc.calibration is None:
        return []
    names = set(generator.contacts(obj))
    walls = [o for o in group.robot.workcell if o.name in names]
    return walls if any(w.name.endswith("_wall0") for w in walls) else []


PLACE_CHECK = 0.5
"""s at most the arm waits above a piece it has put where it belongs for a still image
that shows it (the hand camera's next frames, 10 Hz), to check it stayed there: a
piece that slid in the fingers on the way (measured: crowded boxes, seed 8, 27 mm
and 44°) can be let go over a box's wall and fall beside the box."""


FELL_LOOK = 1.5
"""s at most the hand camera looks at a piece seen outside its place, still, for
perception to take it in (accepted after six images in a row at 10 Hz, then steady)."""


def _seen_after(
    group: MoveGroup, perception: PerceptionService, obj: PerceivedObject
) -> np.ndarray | None:
    """Where a still image of the arm's own camera, right above the spot, taken from
    now on shows ``obj`` (its centre; None: none in :data:`PLACE_CHECK` s did). Not
    the other arm's: one image from afar is centimetres off in depth."""
    clock, side = group.robot.clock, group.side
    since = clock.now()
    clock.wait_until(
        lambda: group.cancelled() or perception.sighting(obj.marker_id, since, side) is not None,
        PLACE_CHECK,
    )
    group.check_cancelled()
    return perception.sighting(obj.marker_id, since, side)


GRIP_SETTLE = 0.5
"""s at most a grip check waits for the gripper to tell: its gripping flag is off while
the fingers move, and they move when the arm stops (measured, ``harsh`` crowded boxes
seed 8, calibrated: at the bottom of a way down the flag was off with the piece in the
fingers; the place took it as slipped out, the arm rose holding it and planned from
inside it for the rest of the run). A piece truly gone lets the fingers close on
nothing (from a brick's width, 0.35 s)."""

CLOSED_ON_NOTHING = 10.0
"""% open: the fingers nearer than this to closed have nothing between them (a brick
across them holds them 76 % open; the simulated gripper grips nothing under 2 mm a
finger, 9.6 %)."""


def _still_held(group: MoveGroup) -> bool:
    """Whether the piece is still in the gripper: gripping, or, its flag off, gripping
    again before the fingers close on nothing (within :data:`GRIP_SETTLE`)."""
    gripper = group.arm.gripper
    if gripper.is_gripping:
        return True
    group.robot.clock.wait_until(
        lambda: gripper.is_gripping or gripper.position < CLOSED_ON_NOTHING, GRIP_SETTLE
    )
    return gripper.is_gripping


RELEASE_CLEARANCE = 0.01
"""m the fingers open beyond the piece before the arm leaves: 5 mm each side (the
gripper goes on opening on the way up)."""


def _let_go(group: MoveGroup) -> None:
    """Open the gripper until the fingers are clear of the piece (or it is open)."""
    gripper = group.arm.gripper
    upper = group.scene.desc.arm(group.side).gripper.opening_range[1]
    holding = gripper.position
    handle = gripper.open()
    clear = min(100.0, holding + 100.0 * RELEASE_CLEARANCE / upper)
    group.robot.clock.wait_until(lambda: handle.done or gripper.position >= clear, 3.0)


PLACE_LOOK = 0.8
"""s at most the hand camera looks at the pieces beside the spot from above it, when
their estimates block the way down (see :func:`place`)."""


def _beside(
    scene: PlanningScene, obj: PerceivedObject, target: Pose, touch: list[str]
) -> list[str]:
    """The loose pieces near enough the spot to block the way down (within the held
    piece's length and a finger's room of it) that it may not already touch."""
    return [name for name in lying_beside(scene, obj, target.position) if name not in touch]


def _marker_of(name: str, perception: PerceptionService) -> int | None:
    """The marker of the perceived piece ``name`` (None: not one perception has)."""
    for o in perception.world.objects():
        if o.name == name:
            return o.marker_id
    return None
