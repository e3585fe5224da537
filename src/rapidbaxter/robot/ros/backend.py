"""The ROS 1 backend of the robot interface: Baxter through Rethink's SDK topics.

It speaks the interface a real Baxter exposes (and ``rapidbaxter sim-server`` serves):
joint states, the FollowJointTrajectory action of each limb, the grippers' end-effector
command and state, the head's pan, nod and state, the head screen and the cameras.
Everything above ``robot`` runs on it unchanged.

Time is ROS time (``rospy.get_time``). Two safeguards a real robot needs:

- **Clock trust** (thesis §3.1, §5.2): the age of every joint-state and camera stamp
  is measured against this computer's clock; when it is beyond
  :data:`STAMP_TOLERANCE`, the arms refuse to move (:class:`ClockUntrusted`), because
  a robot whose clock disagrees with the workstation's starts trajectories at the
  wrong time and pairs images with the wrong arm poses.
- **Liveness**: when no joint state has arrived for :data:`LIVENESS_TIMEOUT` wall
  seconds, every wait and command raises :class:`RobotConnectionLost` — a fatal
  robot failure, so a state machine leaves through ``failure`` instead of hanging.
"""

from __future__ import annotations

import bisect
import collections
import functools
import json
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rapidbaxter.errors import (
    ClockUntrusted,
    ConfigurationError,
    RobotConnectionLost,
    RobotUnreachable,
    UnknownName,
)
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import (
    SIDES,
    BaxterDescription,
    KinematicCalibration,
    Kinematics,
    as_calibration,
    load_description,
)
from rapidbaxter.robot.ros import messages
from rapidbaxter.robot.ros.arm import RosArm
from rapidbaxter.robot.ros.env import import_ros
from rapidbaxter.robot.ros.head import RosHead
from rapidbaxter.robot.ros.node import (
    LIVENESS_GRACE,
    LIVENESS_TIMEOUT,
    STAMP_TOLERANCE,
    RosClock,
    check_master,
    connected,
    init_node,
)
from rapidbaxter.robot.ros.topics import (
    ASSEMBLY_STATE,
    ENABLE,
    GROUND_TRUTH,
    JOINT_STATES,
)
from rapidbaxter.robot.ros.truth import GroundTruth
from rapidbaxter.robot.types import FixedObject
from rapidbaxter.scenario import Scenario, load_scenario
from rapidbaxter.scenario.fixed import fixed_objects, resurveyed

__all__ = ["LIVENESS_TIMEOUT", "STAMP_TOLERANCE", "RosRobot", "check_master"]


class RosRobot:
    """Baxter over ROS 1, behind the robot interface.

    Args:
        scenario: the workcell's description (a :class:`Scenario`, YAML path or shipped
            name): its fixed parts are the robot's ``workcell``.
        seed: seeds a scenario's random pieces (only its fixed parts are used here).
        connect_timeout: wall seconds to wait for the robot's topics and servers.
        enable: enable the robot (``/robot/set_super_enable``) on connecting.
        liveness_timeout: wall seconds without a joint state before the robot counts
            as lost (Baxter publishes them at 100 Hz; a simulator on a loaded machine
            may pause for longer); when longer than
            :data:`~rapidbaxter.robot.ros.node.ACCEPT_TIMEOUT`, also how long an arm's
            trajectory server may take to answer a goal.
        calibration: the robot's kinematic calibration (or its file), folded into
            its :attr:`description`: the poses computed from the reported joints (the
            cameras', the end point's) and everything planned from it.
    """

    def __init__(
        self,
        scenario: Any = "rainbow",
        *,
        seed: int = 0,
        connect_timeout: float = 10.0,
        enable: bool = True,
        liveness_timeout: float = LIVENESS_TIMEOUT,
        calibration: KinematicCalibration | Path | str | None = None,
    ) -> None:
        if not (np.isfinite(liveness_timeout) and liveness_timeout > 0):
            raise ConfigurationError(
                f"liveness_timeout must be a finite number > 0 s, got {liveness_timeout}"
            )
        self.rospy = import_ros()
        import sensor_msgs.msg
        import std_msgs.msg

        check_master()
        init_node()
        self.baxter, self.control = messages.load()
        self._sensor = sensor_msgs.msg
        self._std = std_msgs.msg
        self.connect_timeout = connect_timeout
        self.liveness_timeout = liveness_timeout
        """Wall seconds without a joint state before the robot counts as lost."""
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario, seed=seed)
        self._desc = load_description().calibrated(as_calibration(calibration))
        self._kinematics = Kinematics(self._desc)
        self._kin_lock = threading.Lock()
        # Where the scenario puts them, at the table's height as the calibration
        # surveyed it (when it did).
        calibrated = self._desc.calibration
        self._workcell = resurveyed(
            fixed_objects(scenario), calibrated.table_top if calibrated is not None else None
        )
        self._joints: dict[str, tuple[float, float]] = {}
        self._history: collections.deque[tuple[float, dict[str, float]]] = collections.deque(
            maxlen=300
        )
        self._last_state_wall: float | None = None
        self._stamp_issues: dict[str, str | None] = {}
        self._closed = False
        self._assembly: Any = None
        self._truth: dict[str, Any] | None = None
        self._truth_count = 0
        # Every callback counts here and wakes the waits: waits are events, not polls.
        self._changed = threading.Condition()
        self._changes = 0
        rospy = self.rospy
        self._subs = [
            rospy.Subscriber(JOINT_STATES, self._sensor.JointState, self._on_joints, queue_size=1),
            rospy.Subscriber(ASSEMBLY_STATE, self.baxter.AssemblyState, self._on_assembly),
            rospy.Subscriber(GROUND_TRUTH, self._std.String, self._on_truth, queue_size=1),
        ]
        self._enable = rospy.Publisher(ENABLE, self._std.Bool, queue_size=1, latch=True)
        self._clock = RosClock(self)
        self._arms: dict[str, RosArm] = {}
        self._head: RosHead | None = None
        try:
            self._connect(enable)
        except BaseException:
            self.close()  # nothing left subscribed by a robot that never came up
            raise

    def _connect(self, enable: bool) -> None:
        self._wait_for(lambda: self._last_state_wall is not None, f"joint states on {JOINT_STATES}")
        self._arms = {s: RosArm(self, s) for s in SIDES}
        self._head = RosHead(self)
        if enable:
            self._enable.publish(self._std.Bool(True))
            self._wait_for(
                lambda: self._assembly is not None and self._assembly.enabled,
                f"the robot to enable ({ASSEMBLY_STATE}); is the e-stop released?",
            )
        # A message published before the robot's subscriber has connected is lost:
        # wait for each command topic's subscriber.
        commands = [self._head._pan_pub, self._head._nod_pub, self._head._screen]
        commands += [arm.gripper._pub for arm in self._arms.values()]
        for pub in commands:
            self._wait_for(functools.partial(connected, pub), f"subscriber of {pub.resolved_name}")
        for arm in self._arms.values():
            arm.wait_for_server(self.connect_timeout)
            arm.gripper.wait_ready(self.connect_timeout)

    # The interface
    @property
    def left(self) -> RosArm:
        return self._arms["left"]

    @property
    def right(self) -> RosArm:
        return self._arms["right"]

    def arm(self, side: str) -> RosArm:
        if side not in self._arms:
            raise UnknownName("arm", side, SIDES)
        return self._arms[side]

    @property
    def head(self) -> RosHead:
        assert self._head is not None  # set once connected
        return self._head

    @property
    def clock(self) -> RosClock:
        return self._clock

    @property
    def description(self) -> BaxterDescription:
        return self._desc

    @property
    def workcell(self) -> tuple[FixedObject, ...]:
        return self._workcell

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for arm in self._arms.values():
            arm.unregister()
        if self._head is not None:
            self._head.unregister()
        for s in self._subs:
            s.unregister()
        self._enable.unregister()

    # Beyond the interface
    @property
    def ground_truth(self) -> GroundTruth | None:
        """The sim-server's ground truth (None on a real robot)."""
        return GroundTruth(self._truth) if self._truth is not None else None

    def fresh_ground_truth(self, timeout: float = 2.0) -> GroundTruth | None:
        """The sim-server's ground truth as published after this call (None when no
        sim-server publishes it within ``timeout`` wall seconds: a real robot)."""
        n = self._truth_count
        self.wait_wall(lambda: self._truth_count != n, timeout, alive=False)
        return self.ground_truth if self._truth_count != n else None

    def check_alive(self) -> None:
        """Raise :class:`RobotConnectionLost` when joint states have stopped.

        A stale last state may be this process's silence, not the robot's: a long
        computation holding the interpreter (a plan, an IK solve) keeps the subscriber
        from reading states that did arrive. So before declaring the robot lost, wait
        up to :data:`LIVENESS_GRACE` of the timeout, the interpreter free, for the
        subscriber to take in what is waiting."""
        last = self._last_state_wall
        if last is None or time.monotonic() - last <= self.liveness_timeout:
            return
        deadline = time.monotonic() + LIVENESS_GRACE * self.liveness_timeout
        seen = self._changes
        while self._last_state_wall == last and (left := deadline - time.monotonic()) > 0:
            seen = self.wait_for_change(seen, left)
        last = self._last_state_wall
        if last is not None and time.monotonic() - last > self.liveness_timeout:
            raise RobotConnectionLost(
                f"lost the robot: no joint states on {JOINT_STATES} for "
                f"{time.monotonic() - last:.1f} s (more than {self.liveness_timeout} s); check the "
                "robot, the network and ROS_MASTER_URI"
            )

    def check_clock(self) -> None:
        """Raise :class:`ClockUntrusted` when the robot's stamps are too old or new."""
        for issue in list(self._stamp_issues.values()):
            if issue is not None:
                raise ClockUntrusted(issue)

    # Internals
    def _wait_for(self, predicate: Callable[[], bool], what: str) -> None:
        if not self.wait_wall(predicate, self.connect_timeout, alive=False):
            raise RobotUnreachable(
                f"no {what} within {self.connect_timeout} s: is the robot (or "
                "`rapidbaxter sim-server`) running on this ROS master?"
            )

    def _note_stamp(self, what: str, stamp: float) -> None:
        age = float(self.rospy.get_time()) - stamp
        self._stamp_issues[what] = (
            f"the robot's {what} stamps are {age:+.2f} s old by this computer's clock "
            f"(tolerance {STAMP_TOLERANCE} s): refusing to move. Synchronise the "
            "workstation's clock with the robot's (thesis §5.2: run an NTP server such as "
            "chrony on the workstation and point the robot at it), then reconnect"
            if abs(age) > STAMP_TOLERANCE
            else None
        )

    def _on_joints(self, msg: Any) -> None:
        stamp = msg.header.stamp.to_sec()
        self._note_stamp("joint state", stamp)
        vel = list(msg.velocity) if len(msg.velocity) == len(msg.name) else [0.0] * len(msg.name)
        joints = dict(self._joints)
        for n, p, v in zip(msg.name, msg.position, vel, strict=True):
            joints[n] = (float(p), float(v))
        self._joints = joints
        self._history.append((stamp, {n: pv[0] for n, pv in joints.items()}))
        self._last_state_wall = time.monotonic()
        self.notify()

    def _on_assembly(self, msg: Any) -> None:
        self._assembly = msg
        self.notify()

    def _on_truth(self, msg: Any) -> None:
        self._truth = json.loads(msg.data)
        self._truth_count += 1
        self.notify()

    def notify(self) -> None:
        """Something the robot reported changed (every subscriber callback ends here,
        holding no other lock): wake the waits."""
        with self._changed:
            self._changes += 1
            self._changed.notify_all()

    def wait_for_change(self, seen: int, timeout: float) -> int:
        """Wait until a report after change number ``seen`` arrives, or ``timeout``
        wall seconds; returns the latest change number."""
        with self._changed:
            self._changed.wait_for(lambda: self._changes != seen, max(0.0, timeout))
            return self._changes

    def wait_wall(
        self, predicate: Callable[[], bool], timeout: float, *, alive: bool = True
    ) -> bool:
        """Wait until ``predicate()`` (re-checked at each report from the robot) or
        ``timeout`` wall seconds; with ``alive``, raise :class:`RobotConnectionLost`
        when the joint states stop meanwhile."""
        deadline = time.monotonic() + timeout
        seen = self._changes
        while not predicate():
            if alive:
                self.check_alive()
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            seen = self.wait_for_change(seen, min(left, self.liveness_timeout / 4))
        return True

    def _joint_array(self, names: Sequence[str], which: int) -> FloatArray:
        joints = self._joints
        missing = [n for n in names if n not in joints]
        if missing:
            raise RobotUnreachable(f"the robot's joint states lack {missing}")
        return np.array([joints[n][which] for n in names])

    def _frame_pose(self, frame: str, q: dict[str, float]) -> Pose:
        with self._kin_lock:
            return self._kinematics.frame_pose(frame, q)

    def _pose_at(self, frame: str, stamp: float) -> Pose:
        """Pose of ``frame`` at ``stamp``, from the joint states interpolated there (as
        TF does), or the nearest one outside the history."""
        return self._frame_pose(frame, self._joints_at(stamp))

    def _joints_at(self, stamp: float) -> dict[str, float]:
        history = sorted(self._history, key=lambda h: h[0])
        if not history:
            raise RobotUnreachable("no joint states yet")
        times = [h[0] for h in history]
        i = bisect.bisect_left(times, stamp)
        if i == 0 or i == len(history):
            return history[min(i, len(history) - 1)][1]
        (t0, q0), (t1, q1) = history[i - 1], history[i]
        w = 0.0 if t1 <= t0 else (stamp - t0) / (t1 - t0)
        return {n: q0[n] + w * (q1.get(n, q0[n]) - q0[n]) for n in q0}
