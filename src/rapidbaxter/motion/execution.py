"""Following a trajectory: a move group's hold on its motions (cancellable from any
thread), and the monitor that compares the arm with its plan while it moves, keeps the
other arm to its promise, lets the arm settle and judges the motion on the arm's
actual state."""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import numpy as np

from rapidbaxter.errors import ActionCancelled
from rapidbaxter.motion.coordination import OtherArmInTheWay
from rapidbaxter.motion.plans import ExecutionReport
from rapidbaxter.robot import ActionHandle, ActionStatus, JointTrajectory

if TYPE_CHECKING:
    from rapidbaxter.motion.move_group import MoveGroup

log = logging.getLogger("rapidbaxter.motion.move_group")

SETTLED = 0.001  # rad (≈ 1 mm at the gripper): close enough to its goal for a grasp


class MotionScope:
    """A hold on a move group's motions (:meth:`MoveGroup.scope`): :meth:`cancel`, from
    any thread, stops the motion running now, and every later plan or motion in the
    scope raises :class:`ActionCancelled`. Tracked by a state like an action handle,
    so that cancelling a machine stops a pick or a place in the middle."""

    def __init__(self, group: MoveGroup) -> None:
        self._group = group
        self._cancelled = threading.Event()
        self.done = False

    @property
    def cancelled(self) -> bool:
        return self._cancelled.is_set()

    def cancel(self) -> None:
        self._cancelled.set()
        if not self.done:
            self._group.stop()


def monitor(
    group: MoveGroup, handle: ActionHandle, traj: JointTrajectory, settle: bool = True
) -> ExecutionReport:
    """Wait for ``handle`` while comparing the arm with ``traj`` every 0.1 s (and,
    with a coordinator, checking every 0.05 s that the other arm keeps its promise)."""
    times = np.array([p.time_from_start or 0.0 for p in traj.points])
    pos = np.array([p.positions for p in traj.points])
    clock = group.robot.clock
    t_start = clock.now()
    deviation = 0.0
    duration = float(times[-1])
    scope = group.current_scope
    stopped = (lambda: scope.cancelled) if scope is not None else (lambda: False)
    coordinator = group.coordinator
    period = 0.1 if coordinator is None else coordinator.options.step
    while not handle.done and not stopped():
        clock.wait_until(lambda: handle.done or stopped(), period)
        t = min(clock.now() - t_start, duration)
        ref = np.array([np.interp(t, times, pos[:, j]) for j in range(pos.shape[1])])
        deviation = max(deviation, float(np.max(np.abs(group.joint_positions - ref))))
        if coordinator is not None and not handle.done:
            other = group.robot.arm("right" if group.side == "left" else "left")
            why = coordinator.check(group.side, group.joint_positions, other.joint_positions)
            if why is not None:
                group.stop()
                group.sync()
                coordinator.settle(group.side, group.joint_positions)
                log.warning("%s", why)
                raise OtherArmInTheWay(why)
    if stopped():
        group.stop()
        group.sync()
        if coordinator is not None:
            coordinator.settle(group.side, group.joint_positions)
        raise ActionCancelled(f"{group.side} arm: cancelled mid-motion")
    result = handle.result
    assert result is not None
    reported = result.status in (ActionStatus.SUCCEEDED, ActionStatus.FAILED)
    there = result.status is ActionStatus.SUCCEEDED and (
        float(np.max(np.abs(group.joint_positions - pos[-1]))) <= group.options.goal_tolerance
    )
    if reported and group.options.settle_time > 0 and (settle or not there):
        # The controller reports the motion over; let the arm come to rest before
        # judging (a grasp needs the last millimetres). A reported failure may be
        # false: the arm's actual state decides.
        goal = pos[-1]
        with group.timeline.part(group.side, "settle"):
            clock.wait_until(
                lambda: stopped() or float(np.max(np.abs(group.joint_positions - goal))) < SETTLED,
                group.options.settle_time,
            )
        group.check_cancelled()
    final = float(np.max(np.abs(group.joint_positions - pos[-1])))
    ok = reported and final <= group.options.goal_tolerance
    false_report = ok and result.status is ActionStatus.FAILED
    if false_report:
        log.info(
            "%s arm: %r, but the arm is at the goal (error %.4f rad): carrying on",
            group.side, result.message, final,
        )  # fmt: skip
    if not ok:
        log.warning(
            "%s arm: execution %s (%s), final error %.3f rad, max deviation %.3f rad",
            group.side, result.status.name, result.message, final, deviation,
        )  # fmt: skip
    group.sync()
    if coordinator is not None:
        coordinator.settle(group.side, group.joint_positions)
    return ExecutionReport(result, final, deviation, ok, false_report)
