"""Pick: pre-grasp, a last look, straight approach, close, check, attach, retreat
(thesis §2.4.4).

The stages run in order and each is checked on the robot's actual state, not only on
the controller's report (the simulator injects false failure reports, as Baxter's
controllers give them): a grasp is a grasp when the gripper is gripping.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager, ExitStack
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from rapidbaxter.errors import (
    ExecutionFailed,
    PlanningError,
    PlanningFailed,
    RobotFailure,
)
from rapidbaxter.geometry import Pose
from rapidbaxter.hri import FaceLogger, Faces
from rapidbaxter.manipulation.aim import AimAcross
from rapidbaxter.manipulation.grasp import (
    TABLE,
    Grasp,
    GraspChoice,
    GraspGenerator,
    TopGrasp,
    approaching,
)
from rapidbaxter.motion import ExecutionReport, MotionPlan, MoveGroup, PlanningScene, TimingOptions
from rapidbaxter.perception import PerceivedObject, PerceptionService, look_until_steady
from rapidbaxter.scenario.layout import FINGER_ROOM

log = logging.getLogger(__name__)


class MissedGrasp(RobotFailure):
    """The gripper closed on nothing, or lost the piece as it lifted it: the object was
    not where it was thought to be. ``high``: m by which the next grasp of it should go
    lower, as the failure shows the fingers too high (see :data:`HIGH_IF_NOTHING`);
    ``lowered``: m the grasp went lower than planned; ``estimate``: the estimate of the
    piece its height came from (the last look's, if any)."""

    def __init__(
        self, message: str, high: float = 0.0, lowered: float = 0.0,
        estimate: PerceivedObject | None = None,
    ) -> None:  # fmt: skip
        super().__init__(message)
        self.high = high
        self.lowered = lowered
        self.estimate = estimate


HIGH_IF_NOTHING = 0.008
"""m lower after the fingers closed on nothing. Planned, their tips end 6.4 mm above the
table, 12.8 mm below the top of a 19.2 mm brick; closing on nothing, the tips were above
its top, so the hand was at least 12.8 mm too high where it closed (if across the piece
it was where the last look saw it): 8 mm lower still holds the piece and clears the
table. Measured, harsh seed 2 (a robot not calibrated for months): the right arm's hand
1.7 to 12.7 mm too high over its half of the boxes table (the encoder bias less the
told table's error), and 19 of crowded seed 2's 30 grasps closed on nothing or lost the
piece on the lift, 9 of them on the same two pieces."""
HIGH_IF_SLIPPED = 0.005
"""m lower after the piece was held as the fingers closed and lost as they lifted it:
held by its top few millimetres (at the planned height the pads hold 11.1 mm)."""


class GraspNotTried(PlanningFailed):
    """The grasp found no way before the fingers went down to the piece: nothing was
    touched, the table is as it was."""


class NoGraspReachable(GraspNotTried):
    """No grasp of the piece is reachable and collision-free. ``other_arm``: with both
    arms at once, whether one would be were the other arm parked (it may be what is in
    the way: waiting for it can help); None with one arm at a time."""

    def __init__(self, message: str, other_arm: bool | None = None) -> None:
        super().__init__(message)
        self.other_arm = other_arm


class ApproachBlocked(GraspNotTried):
    """No straight way down from the pre-grasp (planned, never started): the gripper
    stayed above the piece."""


@dataclass(frozen=True)
class PickResult:
    """Attributes: the object; the grasp used; retries of stages that failed (each
    stage is tried, retried once, then tried once more with its pose changed slightly);
    m the grasp moved across the fingers by what the hand camera showed of the pieces
    held before (:class:`~rapidbaxter.manipulation.aim.AimAcross`), and m the hand moved
    across to centre the piece between the open fingers before they closed; m the
    grasp went lower than planned (see :func:`pick`'s ``lower_for``)."""

    obj: PerceivedObject
    choice: GraspChoice
    retries: int
    across: float = 0.0
    centred: float = 0.0
    lowered: float = 0.0


NUDGE = 0.01
"""m a stage's target moves (up, away from the table) for its last try."""


def pick(
    group: MoveGroup,
    obj: PerceivedObject,
    generator: GraspGenerator | None = None,
    perception: PerceptionService | None = None,
    face: FaceLogger | None = None,
    aim: AimAcross | None = None,
    lower_for: Callable[[PerceivedObject], float] | None = None,
) -> PickResult:
    """Pick ``obj`` with ``group``'s arm; raises a typed :class:`RobotFailure` (no grasp
    reachable, no plan, a missed grasp) with the arm left clear above the table.

    With ``aim`` (and ``perception``), the grasp moves across the fingers by what this
    arm's hand camera showed of the pieces held before (when the piece's estimates are
    that camera's), the hand centres the piece between the open fingers when the camera
    sees it off their centre, and the piece, held, is looked at in turn (see
    :class:`~rapidbaxter.manipulation.aim.AimAcross`).

    ``lower_for(estimate)``: m lower than planned to grasp a piece estimated there (the
    grasp state's, after a miss). Asked again of the last look's estimate, from just
    above the grasp, where the camera's error is nearest the hand's: the grasp then
    goes that much lower than planned instead of the generator's ``lower``. A lowering
    is what the hand is likely off by, not a must: where the straight way down is
    refused that low, the fingers close as high as planned (the grasp's label then ends
    ``not lowered``, and the result's ``lowered`` is 0)."""
    generator = generator or TopGrasp()
    face = face or FaceLogger.get()
    scene, side = group.scene, group.side
    choice = generator.choose(obj, group)
    if choice is None:
        message = (
            f"{side} arm: no reachable, collision-free grasp of the {obj.colour} piece "
            f"{obj.marker_id} at ({', '.join(f'{v:.3f}' for v in obj.position)}) m"
        )
        if group.coordinator is None:
            raise NoGraspReachable(message)
        # Is it the other arm? (measured, parallel dual demo seed 5: a piece beyond the
        # right arm's reach, tried four times, 7.4 s of yielding with the middle held.)
        with group.the_other_arm_away():
            other_arm = generator.choose(obj, group) is not None
        raise NoGraspReachable(
            message + ("" if other_arm else ", even with the other arm parked"), other_arm
        )
    grasp = choice.grasp
    face.show(Faces.CONCENTRATING, f"Picking the {obj.colour} piece")
    face.look_at(obj.position)
    gripper = group.arm.gripper

    def part(name: str) -> AbstractContextManager[None]:
        return group.timeline.part(side, name)

    with part("open"):
        gripper.open().wait(timeout=3.0)
    with part("pregrasp"):
        # Not settled: the last look waits for still images, and the approach is
        # planned from wherever the arm is.
        retries = run_stage(
            group,
            lambda: group.plan_to_joints(choice.q_pregrasp),
            lambda: group.plan_to_pose(_raised(grasp.pregrasp, NUDGE)),
            settle=False,
        )
    with part("last_look"):
        looked, by, last = (
            _looked_again(group, obj, grasp, perception)
            if perception is not None
            else (grasp, "", None)
        )
    lowered, estimate = generator.lower, obj
    if lower_for is not None and last is not None:
        lowered, estimate = lower_for(last), last
    deeper = lowered - generator.lower
    # Where this arm's camera sees the held ones (measured, the realistic profile: the
    # camera's error pushed the pieces 2.4–6.6 mm as the fingers closed) — if the
    # estimates are its own: perception takes the nearer camera's (measured, parallel
    # dual seed 1: a piece the other arm had handed over, aimed by this camera's
    # offset, met the fingers 9.3 mm off).
    own = group.arm.camera.name
    if aim is not None and obj.camera == own and by in (own, ""):
        across = aim.offset(side)
        aimed, checked = aim.aimed(looked, side), aim.aimed(grasp, side)
    else:
        across, aimed, checked = 0.0, looked, grasp
    if deeper:
        # By the last look's estimate, from just above the grasp, not the focused
        # one's (measured, harsh random seed 8: the last look saw the pieces 1.5-5.5
        # mm lower than the focused estimate; at the last look the camera's depth below
        # the table matched the fingers' height error within 1.6 mm).
        aimed, checked = _lowered(aimed, deeper), _lowered(checked, deeper)
    # The last centimetres: the fingers may touch the piece and the table surface, and
    # come nearer its neighbours than elsewhere (the line is straight, checked finely).
    with (
        scene.allow(f"{side}_fingers", obj.name),
        scene.allow(f"{side}_fingers", TABLE),
        approaching(scene, side),
    ):
        started: list[MotionPlan] = []  # approaches planned (and so sent to the arm)
        unlowered = False  # gone down as high as planned: the lower way was refused

        def checked_approach() -> MotionPlan:
            nonlocal unlowered
            pose = checked.pose if looked is not grasp else _raised(checked.pose, 0.002)
            try:
                return group.plan_cartesian([pose], timing=APPROACH_TIMING)
            except PlanningError:
                if lowered <= 0.0:
                    raise
                # The lowering is what the hand is likely off by, not a must: the last
                # millimetres below the height planned may be out of a straight line's
                # reach (measured, realistic centre seed 6 at 4d21924: 4 mm lower, the
                # right forearm met the torso at 95 % of the way down).
                plan = group.plan_cartesian([_raised(pose, lowered)], timing=APPROACH_TIMING)
                unlowered = True
                return plan

        def sent(plan: Callable[[], MotionPlan]) -> Callable[[], MotionPlan]:
            def planned() -> MotionPlan:
                started.append(plan())
                return started[-1]

            return planned

        try:
            with part("approach"):
                retries += run_stage(
                    group,
                    sent(lambda: group.plan_cartesian([aimed.pose], timing=APPROACH_TIMING)),
                    # The grasp checked along its approach, if the looked-at one is not
                    # reachable in a straight line (measured: near the reach limit it
                    # was 90 % possible).
                    sent(checked_approach),
                    # The fingers close while the arm's last millimetre settles
                    # (measured: 1.4 mrad left as the trajectory ends, 0.19 s to come
                    # within 1 mrad; the fingers take 0.4 s to close). Tried: closing
                    # from 0.2 s before the approach ends (rainbow seed 0: 53.2 -> 51.4
                    # robot s), but the first finger then met a piece 5.5 mm off
                    # centre while the arm still settled, and pushed it 4.9 mm (3.9 mm
                    # closing on arrival): disturbed (parallel dual demo, seed 0).
                    settle=False,
                )
        except RobotFailure as exc:
            if exc.fatal:
                raise
            if isinstance(exc, PlanningError) and not started:
                raise ApproachBlocked(str(exc)) from exc  # it never went down
            with part("retreat"):
                back_out(group, grasp.pregrasp, started)
            raise
        if unlowered:
            log.info("%s arm: no straight way %.0f mm lower to the %s piece: as high as planned",
                     side, 1000 * lowered, obj.colour)  # fmt: skip
            aimed, lowered = _lowered(aimed, -lowered), 0.0
        centred = 0.0
        if aim is not None and perception is not None:
            with part("centring"):
                centred = _centred(group, obj, aimed, aim, perception)
        with part("close"):
            # Done when gripping or closed (as Baxter's gripper reports); the report
            # may be false: the state decides.
            gripper.close().wait(timeout=3.0)
            gripping = gripper.is_gripping
            closed = group.robot.clock.now()
        if not gripping:
            with part("retreat"):
                gripper.open().wait(timeout=3.0)
                run_stage(
                    group,
                    lambda: group.plan_cartesian([grasp.pregrasp], min_fraction=0.5),
                    settle=False,
                )
            face.failure(f"Missed the {obj.colour} piece", Faces.CONFUSED)
            raise MissedGrasp(
                f"{side} arm: the gripper closed on nothing at the {obj.colour} piece "
                f"{obj.marker_id}: it is not where perception saw it",
                high=HIGH_IF_NOTHING,
                lowered=lowered,
                estimate=estimate,
            )
        if obj.name in scene.objects():
            scene.attach(obj.name, side)
        if perception is not None:
            perception.exclude(obj.marker_id)
            if aim is not None:
                with part("held_look"):
                    aim.learn(group, obj, perception, closed)

        # The pieces lying beside it: a piece lifted straight off the table cannot
        # touch a neighbour lying on it, whatever their estimates say (measured,
        # crowded boxes seed 4: a neighbour seen from afar 1 cm nearer and 2 cm low
        # blocked the way up at 5 %).
        beside = lying_beside(scene, obj, obj.position)

        def lift() -> int:
            with ExitStack() as allowed, part("lift"):
                allowed.enter_context(scene.allow(obj.name, TABLE))  # it leaves the table
                for name in beside:
                    allowed.enter_context(scene.allow(obj.name, name))
                # Straight up; failing that, back up the joint path the fingers came down
                # (measured: from where the arm stopped, the straight line up crossed a
                # wrist flip at 20 %). Not a free plan back to the pre-grasp posture:
                # measured (the same seed 4), one through 0.8 m up at full speed flung
                # the piece 0.6 m across the table.
                return run_stage(
                    group,
                    lambda: group.plan_cartesian([grasp.postgrasp]),
                    lambda: back_up(group, *started),
                    settle=False,  # the transport starts from wherever it is
                )

        try:
            try:
                retries += lift()
            except RobotFailure as exc:
                # With both arms at once, the way up may cross where the other arm
                # promised to be: once it has moved on, again, the piece still held
                # (measured: the parallel dual demo's seed 2, no way up past the other
                # arm's forearm).
                if exc.fatal or not _after_the_other_arm(group):
                    raise
                retries += lift()
        except RobotFailure as exc:
            if exc.fatal:
                raise
            # No way up with it: let go, so that the scene, perception and the gripper
            # agree again (the piece is where it was), get the fingers off the table
            # (left there, every later plan started in contact with it and failed: the
            # arm was stuck), and report the failure.
            with part("release"):
                gripper.open().wait(timeout=3.0)
            given_back(scene, obj, perception)
            with part("retreat"):
                back_out(group, grasp.pregrasp, started)
            raise
    if not gripper.is_gripping:
        # Held as the fingers closed, not once lifted: the piece stayed on the table
        # or fell back (measured: a finger pressed against a post beside the piece held
        # it at the close and lost it on the lift; the pick had reported success).
        with part("release"):
            gripper.open().wait(timeout=3.0)
        given_back(scene, obj, perception)
        face.failure(f"Missed the {obj.colour} piece", Faces.CONFUSED)
        raise MissedGrasp(
            f"{side} arm: the {obj.colour} piece {obj.marker_id} slipped out of the "
            "fingers as they lifted it: locate it again",
            high=HIGH_IF_SLIPPED,
            lowered=lowered,
            estimate=estimate,
        )
    if unlowered:
        label = f"{grasp.label}, not lowered"
        return PickResult(obj, replace(choice, grasp=replace(grasp, label=label)), retries,
                          across, centred, lowered)  # fmt: skip
    return PickResult(obj, choice, retries, across, centred, lowered)


def given_back(
    scene: PlanningScene, obj: PerceivedObject, perception: PerceptionService | None
) -> None:
    """``obj`` is no longer held: out of the scene's hand (perception reports it again
    where it lies), and its marker perceived again."""
    if obj.name in scene.attached():
        scene.detach(obj.name, keep=False)
    if perception is not None:
        perception.include(obj.marker_id)


APPROACH_TIMING = TimingOptions()
"""The straight approach to the grasp at full speed. Measured (10 cm down, the
realistic profile): without the controller's inverse-dynamics feed-forward the
fingertips dipped 4.9 mm below their goal as the arm stopped (a finger touched the
table), and the approach ran at 30 % (0.95 s, 2.0 mm); with it, 0.9 mm at full speed
(0.52 s)."""


LAST_LOOK = 0.8
"""s at most the hand camera looks at the piece from the pre-grasp pose before the
straight approach (8 frames at 10 Hz); less when the estimate is steady sooner (see
:func:`~rapidbaxter.perception.look_until_steady`). The marker's average starts afresh
with this view (:meth:`PerceptionService.restart`), so it is steady in about four
frames instead of moving off the focused estimate for all eight."""
LAST_LOOK_MAX_SHIFT = 0.02
"""m: a new estimate further than this from the focused one is not the same reading
refined (a misread, or the piece moved): the checked grasp stands."""


def _looked_again(
    group: MoveGroup, obj: PerceivedObject, grasp: Grasp, perception: PerceptionService
) -> tuple[Grasp, str, PerceivedObject | None]:
    """``grasp`` moved across the fingers to the mean of the focused estimate of
    ``obj`` and where the hand camera sees it from above the fingertips; the camera
    whose estimate that was (``""``: the focused estimate stands); and that estimate.

    Two views from different places: their errors — the arm's kinematic error (the
    encoder bias) and the camera mount's, seen from other distances and angles —
    differ and partly cancel. Measured across the fingers at the moment they close,
    the realistic profile, 35 grasps of six seeded rainbow and boxes episodes: the
    focused estimate alone was off by up to 6.8 mm and the last look alone by up to
    6.3 mm (a piece pushed more than 5 mm by the first finger is disturbed); their
    mean by 3.8 mm at most."""
    perception.restart(obj.marker_id)  # this view's estimate, not the focused one's
    seen = look_until_steady(
        perception.world, obj.marker_id, group.robot.clock, LAST_LOOK, stop=group.cancelled
    )
    group.check_cancelled()
    if seen is None:
        return grasp, "", None  # out of sight from here: the focused estimate stands
    shift = np.asarray(seen.position - obj.position, dtype=float)
    if float(np.linalg.norm(shift[:2])) > LAST_LOOK_MAX_SHIFT:
        log.info("%s arm: the last look moved the %s piece %.1f mm: kept the focused estimate",
                 group.side, obj.colour, 1000 * float(np.linalg.norm(shift)))  # fmt: skip
        return grasp, "", None
    # Across the fingers only, where an offset pushes the piece as they close: along
    # them the look from above the fingertips was worse than the focused one (4.5–6.5
    # mm off against 0–4 mm, six grasps), and the height comes from the table.
    closing = grasp.pose.rotation[:, 1]
    across = 0.5 * float(shift @ closing) * closing
    return (
        replace(grasp, pose=Pose(grasp.pose.position + across, grasp.pose.quaternion)),
        seen.camera,
        seen,
    )


CENTRED = 0.002
"""m: a piece seen further than this from the open fingers' centre, across them, is
centred before they close (closing, the first finger to touch it pushes it that far;
the referee counts a push past 5 mm as a disturbance). Measured, the realistic profile
(boxes seed 2, centre and edge): with the grasps aimed by the held pieces, 8 of 10
pieces lay within 1.1 mm; the two grasped with the hand turned the other way, 2.0 and
4.0 mm off."""


def _centred(
    group: MoveGroup, obj: PerceivedObject, aimed: Grasp, aim: AimAcross,
    perception: PerceptionService,
) -> float:  # fmt: skip
    """With the fingers open around ``obj`` at ``aimed``: m the hand moved across them to
    centre it (0: it lay within :data:`CENTRED`, the camera could not tell, or the move
    failed and the fingers close where they are)."""
    off = aim.off_centre(group, obj, perception, group.robot.clock.now(), aimed)
    if off is None or abs(off) <= CENTRED:
        return 0.0
    closing = aimed.pose.rotation[:, 1]
    centre = Pose(aimed.pose.position + off * closing, aimed.pose.quaternion)
    try:
        # At rest before the fingers close.
        run_stage(group, lambda: group.plan_cartesian([centre], timing=APPROACH_TIMING))
    except RobotFailure as exc:
        if exc.fatal:
            raise
        log.info("%s arm: could not centre the %s piece (%s): closing where the fingers are",
                 group.side, obj.colour, exc)  # fmt: skip
        return 0.0
    return off


def lying_beside(scene: PlanningScene, obj: PerceivedObject, at: np.ndarray) -> list[str]:
    """The loose pieces of ``scene`` near enough ``obj``'s footprint centred at ``at``
    to graze it by their estimates (their centres within its length and a finger's
    room), ``obj`` and what a gripper holds aside."""
    reach = max(obj.size[:2]) + FINGER_ROOM + 0.01
    held = scene.attached()
    return [
        name
        for name, o in scene.objects().items()
        if not o.fixed
        and name != obj.name
        and name not in held
        and float(np.linalg.norm(o.pose.position[:2] - np.asarray(at)[:2])) < reach
    ]


def back_up(group: MoveGroup, *approaches: MotionPlan) -> MotionPlan:
    """Back up the joint paths of ``approaches`` (the arm's way down, to a grasp or to
    where it let a piece go, each one sent from where the one before stopped), from
    where the arm is, checked in the scene as it is now (with what the hand holds, if
    anything). Each path is backed up from its configuration nearest the arm's, not from
    its end: a way down that stopped short did not reach its end, and going there first
    would go on down."""
    at = group.sync()
    path = [at[None, :]]
    for approach in reversed(approaches):
        nearest = int(np.argmin(np.linalg.norm(approach.path - at, axis=1)))
        path.append(approach.path[: nearest + 1][::-1])
        at = approach.path[0]
    if not group.planner.path_free(np.vstack(path)):
        raise PlanningFailed(f"{group.side} arm: the way the fingers came down is blocked now")
    return group.timed(np.vstack(path), stage="back up")


def back_out(group: MoveGroup, above: Pose, came_down: Sequence[MotionPlan]) -> None:
    """After a way down that did not end where it should — to a grasp (the arm blocked
    on the way: measured, a finger pressed on the table, and every later plan started in
    contact and failed) or to a place (measured, ``harsh`` crowded seed 5 and random seed
    7 at dc52d4b: the hand stopped on the wall of a box standing 1 cm from where the cell
    says, and the demo ended with 7 and 2 pieces on the table; backing out, all 6 and 9
    of 10) — straight back up to ``above``, or else back up the joint paths of
    ``came_down`` (the ways sent down), what the hand (and what it holds) touches now
    allowed: the way up must touch nothing else. A failure to is logged; the way down's
    is what counts."""
    scene = group.scene
    ways: list[Callable[[], MotionPlan]] = [
        partial(group.plan_cartesian, [above], min_fraction=0.3)
    ]
    if came_down:
        ways.append(partial(back_up, group, *came_down))
    with ExitStack() as stack:
        # What the hand touches where it stopped (a wall of the box, or of the box
        # beside it: measured, crowded seed 5, a fingertip in the yellow box's wall
        # going into the red box).
        for a, b in scene.collisions(group.side, group.sync()):
            stack.enter_context(scene.allow(a, b))
        for way in ways:
            try:
                report = group.execute(way())
                assert isinstance(report, ExecutionReport)
                if report.ok:
                    return
            except RobotFailure as exc:
                if exc.fatal:
                    raise
                log.warning("%s arm: no way back up after the way down failed (%s)",
                            group.side, exc)  # fmt: skip


OTHER_ARM_WAIT = 10.0
"""s of robot time at most a lift blocked by the other arm waits for it to move on."""


def _after_the_other_arm(group: MoveGroup) -> bool:
    """With a coordinator: wait until the other arm has made a motion and come to rest
    (:data:`OTHER_ARM_WAIT` s at most); whether it did. Without one: False at once."""
    coordinator = group.coordinator
    if coordinator is None:
        return False
    return coordinator.wait_for_the_other(group.side, rest=True, timeout=OTHER_ARM_WAIT)


def _raised(pose: Pose, dz: float) -> Pose:
    return Pose(pose.position + np.array([0.0, 0.0, dz]), pose.quaternion)


def _lowered(grasp: Grasp, dz: float) -> Grasp:
    return replace(grasp, pose=_raised(grasp.pose, -dz))


def run_stage(
    group: MoveGroup,
    plan: Callable[[], MotionPlan],
    adjusted: Callable[[], MotionPlan] | None = None,
    settle: bool = True,
) -> int:
    """Plan and execute one stage, transactionally (thesis §4.4): a stage that fails is
    retried once (planning draws new samples); if it fails again, ``adjusted`` (the
    stage with its pose changed slightly) is tried once more. Returns the retries used;
    raises the last failure when every try failed. ``settle``: whether the arm must
    come to rest at the stage's end (see :meth:`MoveGroup.execute`)."""
    tries = [plan, plan] + ([adjusted] if adjusted is not None else [])
    error: RobotFailure | None = None
    for attempt, make in enumerate(tries):
        try:
            report = group.execute(make(), settle=settle)
            assert isinstance(report, ExecutionReport)
            if report.ok:
                return attempt
            error = ExecutionFailed(
                f"{group.side} arm: the stage ended {report.result.status.name.lower()} "
                f"({report.result.message}), {report.final_error:.3f} rad from its goal"
            )
        except (PlanningError, ExecutionFailed) as exc:
            error = exc
        log.info("%s arm: stage try %d failed (%s)", group.side, attempt + 1, error)
    assert error is not None
    raise error
