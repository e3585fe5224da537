"""Pick: pre-grasp, straight approach, close, check, attach, retreat (thesis §2.4.4).

The stages run in order and each is checked on the robot's actual state, not only on
the controller's report (the simulator injects false failure reports, as Baxter's
controllers give them): a grasp is a grasp when the gripper is gripping.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

from rapidbaxter.errors import ExecutionFailed, PlanningFailed, RobotFailure
from rapidbaxter.hri import FaceLogger, Faces
from rapidbaxter.manipulation.grasp import GraspChoice, GraspGenerator, TopGrasp
from rapidbaxter.motion import ExecutionReport, MotionPlan, MoveGroup
from rapidbaxter.perception import PerceivedObject, PerceptionService

log = logging.getLogger(__name__)

TABLE = "table_top"


class MissedGrasp(RobotFailure):
    """The gripper closed on nothing: the object was not where it was thought to be."""


@dataclass(frozen=True)
class PickResult:
    """Attributes: the object; the grasp used; retries of stages that failed once."""

    obj: PerceivedObject
    choice: GraspChoice
    retries: int


def pick(
    group: MoveGroup,
    obj: PerceivedObject,
    generator: GraspGenerator | None = None,
    perception: PerceptionService | None = None,
    face: FaceLogger | None = None,
) -> PickResult:
    """Pick ``obj`` with ``group``'s arm; raises a typed :class:`RobotFailure` (no grasp
    reachable, no plan, a missed grasp) with the arm left clear above the table."""
    generator = generator or TopGrasp()
    face = face or FaceLogger.get()
    scene, side = group.scene, group.side
    choice = generator.choose(obj, group)
    if choice is None:
        raise PlanningFailed(
            f"{side} arm: no reachable, collision-free grasp of the {obj.colour} piece "
            f"{obj.marker_id} at ({', '.join(f'{v:.3f}' for v in obj.position)}) m"
        )
    face.show(Faces.CONCENTRATING, f"Picking the {obj.colour} piece")
    face.look_at(obj.position)
    gripper = group.arm.gripper
    gripper.open().wait(timeout=3.0)
    retries = 0
    retries += run_stage(group, lambda: group.plan_to_joints(choice.q_pregrasp))
    # The last centimetres: the fingers may touch the piece and the table surface.
    with scene.allow(f"{side}_fingers", obj.name), scene.allow(f"{side}_fingers", TABLE):
        retries += run_stage(group, lambda: group.plan_cartesian([choice.grasp.pose]))
        gripper.close().wait(timeout=3.0)  # its report may be false: check the state
        group.robot.clock.sleep(0.2)
        if not gripper.is_gripping:
            gripper.open().wait(timeout=3.0)
            run_stage(
                group, lambda: group.plan_cartesian([choice.grasp.pregrasp], min_fraction=0.5)
            )
            face.failure(f"Missed the {obj.colour} piece", Faces.CONFUSED)
            raise MissedGrasp(
                f"{side} arm: the gripper closed on nothing at the {obj.colour} piece "
                f"{obj.marker_id}: it is not where perception saw it"
            )
        if obj.name in scene.objects():
            scene.attach(obj.name, side)
        if perception is not None:
            perception.exclude(obj.marker_id)
        with scene.allow(obj.name, TABLE):  # the held piece leaves the table
            retries += run_stage(group, lambda: group.plan_cartesian([choice.grasp.postgrasp]))
    return PickResult(obj, choice, retries)


def run_stage(group: MoveGroup, plan: Callable[[], MotionPlan]) -> int:
    """Plan and execute one stage; a failure is retried once (thesis §4.4). Returns the
    number of retries used."""
    for attempt in range(2):
        try:
            motion: MotionPlan = plan()
            report = group.execute(motion)
            assert isinstance(report, ExecutionReport)
            if report.ok:
                return attempt
            # A false failure report: the arm may be where it should anyway.
            if report.final_error <= group.options.goal_tolerance:
                return attempt
            log.info("%s arm: stage failed (%s), retrying", group.side, report.result.message)
        except (PlanningFailed, ExecutionFailed) as exc:
            if attempt == 1:
                raise
            log.info("%s arm: stage failed (%s), retrying", group.side, exc)
    raise ExecutionFailed(f"{group.side} arm: a pick stage failed twice")
