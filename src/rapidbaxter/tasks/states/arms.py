"""The states that choose and move the arms: which arm takes a piece, the other arm
when one gave up, keeping the shared middle of the table clear (thesis §2.4.2)."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping

import numpy as np

from rapidbaxter.hri import Faces
from rapidbaxter.model import Kinematics, named_pose
from rapidbaxter.motion import MoveGroup
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.tasks.context import TaskContext, TaskState
from rapidbaxter.tasks.keys import ARM, LAST_ARM, PROBLEM, TARGET

log = logging.getLogger(__name__)


PARKED = 0.01
"""rad from the parked pose (every joint) within which an arm counts as parked."""


class UseArm(TaskState):
    """Puts ``side`` on the blackboard as the arm the next states use."""

    def __init__(self, side: str) -> None:
        super().__init__()
        self.side = side

    def handle(self, ctx: TaskContext) -> str:
        ctx.blackboard.set(ARM, self.side)
        return "success"


class ParkArm(TaskState):
    """Turns the ``side`` arm aside (named pose ``parked``), out of the other's way (at
    once, when it is there already)."""

    def __init__(self, side: str) -> None:
        super().__init__()
        self.side = side

    def handle(self, ctx: TaskContext) -> str:
        group = ctx.moves[self.side]
        if is_parked(group):
            return "success"
        with self.moving(group), group.timeline.part(self.side, "park"):
            group.move_to_named("parked")
        return "success"


class DecideArmState(TaskState):
    """Chooses the arm for ``TARGET`` (thesis §4.4): each arm owns its side of the
    table (``y`` > ``border`` is the left arm's); a target within ``threshold`` of the
    border goes to the arm whose gripper is nearer, or, given ``owner`` (the arm that
    can put the piece where it belongs, e.g. ``BoxPlace.arm_for``), to that arm: both
    reach the shared area. Sets ``ARM``; the outcome is the arm (``left``/``right``),
    so a machine can route to each arm's own states."""

    outcomes = ("left", "right", "failure")

    def __init__(
        self,
        border: float = 0.0,
        threshold: float = 0.08,
        owner: Callable[[PerceivedObject], str | None] | None = None,
    ) -> None:
        super().__init__()
        self.border, self.threshold, self.owner = border, threshold, owner

    def handle(self, ctx: TaskContext) -> str:
        target = ctx.blackboard.get(TARGET)
        side = self.decide(target, ctx.moves)
        ctx.blackboard.set(ARM, side)
        return side

    def decide(self, target: PerceivedObject, moves: Mapping[str, MoveGroup] | None) -> str:
        """The arm for ``target``; ``moves`` gives the grippers' positions near the border
        (None: by side only)."""
        y = float(target.position[1])
        if abs(y - self.border) > self.threshold or not moves:
            return "left" if y > self.border else "right"
        owner = self.owner(target) if self.owner is not None else None
        if owner in moves:
            return str(owner)
        dist = {
            s: float(np.linalg.norm(g.end_effector_pose().position - target.position))
            for s, g in moves.items()
        }
        return min(dist, key=dist.__getitem__)


class OtherArmState(TaskState):
    """After the ``ARM`` arm gave up on ``TARGET`` (no grasp it can reach, missed too
    often), hands the piece to an arm that has not given up on it (first in
    ``ctx.moves`` order); the arm that gave up first moves to ``home``, out of the
    other's way (measured: the arm left hovering over the piece was what blocked every
    grasp of the other). Outcomes: the arm (``left``/``right``; sets ``ARM``), or
    ``skip`` when every arm has given up on it (the reason is in ``PROBLEM``)."""

    outcomes = ("left", "right", "skip", "failure")

    def __init__(self, home: str = "ready") -> None:
        super().__init__()
        self.home = home
        self._gave_up: dict[int, set[str]] = {}  # marker → arms that gave up on it

    def handle(self, ctx: TaskContext) -> str:
        target = ctx.blackboard.get(TARGET)
        gave_up = self._gave_up.setdefault(target.marker_id, set())
        last = ctx.blackboard.get(ARM)
        gave_up.add(last)
        others = [s for s in ctx.moves if s not in gave_up]
        if not others:
            ctx.blackboard.set(PROBLEM, f"no arm can take the {target.colour} piece")
            return "skip"
        with self.moving(ctx.moves[last]):
            ctx.moves[last].move_to_named(self.home)
        ctx.blackboard.set(ARM, others[0])
        ctx.face.show(
            Faces.CONCENTRATING, f"Trying the {others[0]} arm on the {target.colour} piece"
        )
        return others[0]


class LeaveSharedAreaState(TaskState):
    """If the arm that worked last has its gripper within ``half_width`` of the border,
    it moves to the middle of its own side, so the other arm finds the shared area
    free (thesis §2.4.2, figure 10)."""

    def __init__(self, border: float = 0.0, half_width: float = 0.10, home: str = "ready") -> None:
        super().__init__()
        self.border, self.half_width, self.home = border, half_width, home

    def handle(self, ctx: TaskContext) -> str:
        side = ctx.blackboard.get(LAST_ARM, "")
        if not side or side not in ctx.moves:
            return "success"
        group = ctx.moves[side]
        if abs(float(group.end_effector_pose().position[1]) - self.border) < self.half_width:
            with self.moving(group):
                group.move_to_named(self.home)
        return "success"


def is_parked(group: MoveGroup) -> bool:
    """Whether the arm is at its ``parked`` pose (within :data:`PARKED` per joint)."""
    parked = np.array(named_pose(group.scene.desc, "parked", group.side))
    return float(np.max(np.abs(group.joint_positions - parked))) < PARKED


def reaches_into(group: MoveGroup, border: float, half_width: float) -> bool:
    """Whether any of the arm's forearm, wrist or gripper is within ``half_width`` of
    the border (``y = border``), where the other arm may have to go."""
    desc = group.scene.desc
    arm = desc.arm(group.side)
    q = dict(zip(arm.joints, group.arm.joint_positions, strict=True))
    kin = Kinematics(desc)
    links = (f"{group.side}_lower_forearm", f"{group.side}_wrist", arm.ee_link)
    return any(
        abs(float(kin.frame_pose(link, q).position[1]) - border) < half_width for link in links
    )


class ClearTheWayState(TaskState):
    """Before the ``ARM`` arm works, every other arm reaching into the middle band
    (within ``half_width`` of the border; the untucked pose does, its forearm 18 cm from
    the middle) turns aside to ``home``: with the two arms colliding, the untucked
    right forearm blocked the left arm's hand-over at the border (measured in the dual
    demo)."""

    def __init__(self, border: float = 0.0, half_width: float = 0.25, home: str = "parked") -> None:
        super().__init__()
        self.border, self.half_width, self.home = border, half_width, home

    def handle(self, ctx: TaskContext) -> str:
        side = ctx.blackboard.get(ARM)
        for other, group in ctx.moves.items():
            if other != side and reaches_into(group, self.border, self.half_width):
                with self.moving(group):
                    group.move_to_named(self.home)
        return "success"
