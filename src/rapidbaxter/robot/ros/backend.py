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
import itertools
import json
import socket
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import (
    ClockUntrusted,
    ConfigurationError,
    RobotConnectionLost,
    RobotUnreachable,
    TrajectoryError,
    UnknownName,
)
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES, Kinematics, load_description
from rapidbaxter.robot.handles import PolledActionHandle
from rapidbaxter.robot.ros import messages
from rapidbaxter.robot.ros.env import import_ros
from rapidbaxter.robot.ros.topics import (
    ASSEMBLY_STATE,
    ENABLE,
    GROUND_TRUTH,
    HEAD_NOD,
    HEAD_PAN,
    HEAD_STATE,
    JOINT_STATES,
    XDISPLAY,
    camera_topics,
    gripper_topics,
    head_max_speed,
    image_message,
    image_rgb,
    trajectory_action,
)
from rapidbaxter.robot.trajectory import check_head_pan, check_trajectory
from rapidbaxter.robot.types import (
    ActionResult,
    ActionStatus,
    CameraFrame,
    FixedObject,
    JointTrajectory,
)
from rapidbaxter.scenario import Scenario, load_scenario
from rapidbaxter.scenario.fixed import fixed_objects
from rapidbaxter.screen import fit_to_screen

if TYPE_CHECKING:
    from rapidbaxter.sim.workcell import WorkcellError

STAMP_TOLERANCE = 0.5
"""Largest age (either sign) of a robot time stamp by this computer's clock, s."""
LIVENESS_TIMEOUT = 2.0
"""Wall seconds without a joint state after which the robot is taken as lost (Baxter
publishes them at 100 Hz; a busy workstation may miss a second of them)."""
ACCEPT_TIMEOUT = 2.0
"""Wall seconds a trajectory action server has to accept or reject a goal."""
POLL = 0.005  # s between checks while waiting

_node_lock = threading.Lock()
_node_started = False


def check_master(timeout: float = 3.0) -> str:
    """Return the ROS master's URI, or raise :class:`RobotUnreachable` naming
    ``ROS_MASTER_URI`` when no master answers there."""
    import_ros()
    import rosgraph

    uri = rosgraph.get_master_uri()
    old = socket.getdefaulttimeout()
    socket.setdefaulttimeout(timeout)
    try:
        rosgraph.Master("/rapidbaxter_probe").getPid()
    except (OSError, rosgraph.MasterException):
        raise RobotUnreachable(
            f"no ROS master answers at ROS_MASTER_URI={uri}: start roscore (or the robot), "
            "or set ROS_MASTER_URI to the robot's master (http://<robot>.local:11311)"
        ) from None
    finally:
        socket.setdefaulttimeout(old)
    return uri


def _connected(publisher: Any) -> bool:
    return bool(publisher.get_num_connections() > 0)


def _init_node() -> None:
    """rospy allows one node per process: start it on first use."""
    global _node_started
    rospy = import_ros()
    with _node_lock:
        if not _node_started:
            rospy.init_node("rapidbaxter", anonymous=True, disable_signals=True)
            _node_started = True


class RosClock:
    """ROS time; waits poll and raise :class:`RobotConnectionLost` if the robot goes."""

    def __init__(self, robot: RosRobot) -> None:
        self._robot = robot

    def now(self) -> float:
        return float(self._robot.rospy.get_time())

    def sleep(self, seconds: float) -> None:
        self.wait_until(lambda: False, seconds)

    def wait_until(self, predicate: Callable[[], bool], timeout: float | None) -> bool:
        if timeout is not None and (not np.isfinite(timeout) or timeout < 0):
            raise ConfigurationError(f"timeout must be a finite number ≥ 0 s, got {timeout}")
        end = None if timeout is None else self.now() + timeout
        while not predicate():
            self._robot.check_alive()
            now = self.now()
            if end is not None and now >= end:
                return False
            time.sleep(POLL if end is None else max(0.0, min(POLL, end - now)))
        return True


class _Subscription:
    def __init__(self, cancel: Callable[[], None]) -> None:
        self._cancel = cancel

    def cancel(self) -> None:
        self._cancel()


class RosCamera:
    """A camera's image topic; subscribed while the camera has subscribers."""

    def __init__(self, robot: RosRobot, name: str) -> None:
        self._robot = robot
        self._name = name
        self._image_topic, info = camera_topics(name)
        self._intrinsics: CameraIntrinsics | None = None
        self._callbacks: list[Callable[[CameraFrame], None]] = []
        self._latest: CameraFrame | None = None
        self._sub: Any = None
        self._lock = threading.Lock()
        self._sequence = 0
        self._optical = robot._desc.optical_frame(name)
        self._link = robot._desc.camera_link(name)
        self._info_sub = robot.rospy.Subscriber(
            info, robot._sensor.CameraInfo, self._on_info, queue_size=1
        )

    @property
    def name(self) -> str:
        return self._name

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            deadline = time.monotonic() + self._robot.connect_timeout
            while self._intrinsics is None and time.monotonic() < deadline:
                time.sleep(0.01)
        if self._intrinsics is None:
            raise RobotUnreachable(
                f"no camera_info for {self._name} within {self._robot.connect_timeout} s"
            )
        return self._intrinsics

    def latest(self) -> CameraFrame | None:
        return self._latest

    def subscribe(self, callback: Callable[[CameraFrame], None]) -> _Subscription:
        with self._lock:
            self._callbacks.append(callback)
            if self._sub is None:
                self._sub = self._robot.rospy.Subscriber(
                    self._image_topic,
                    self._robot._sensor.Image,
                    self._on_image,
                    queue_size=1,
                    buff_size=2**24,
                )

        def cancel() -> None:
            with self._lock:
                if callback in self._callbacks:
                    self._callbacks.remove(callback)
                if not self._callbacks and self._sub is not None:
                    self._sub.unregister()
                    self._sub = None

        return _Subscription(cancel)

    def _on_info(self, msg: Any) -> None:
        k = msg.K
        self._intrinsics = CameraIntrinsics(
            width=int(msg.width),
            height=int(msg.height),
            fx=float(k[0]),
            fy=float(k[4]),
            cx=float(k[2]),
            cy=float(k[5]),
            distortion=tuple(float(v) for v in msg.D) or (0.0,) * 5,
        )

    def _on_image(self, msg: Any) -> None:
        stamp = msg.header.stamp.to_sec()
        self._robot._note_stamp(f"{self._name} image", stamp)
        intr = self._intrinsics
        if intr is None:
            return  # no intrinsics yet: the frame cannot be used
        image = image_rgb(msg)
        pose = self._robot._pose_at(self._link, stamp) @ self._optical
        self._sequence += 1
        frame = CameraFrame(self._name, image, stamp, pose, intr, self._sequence)
        self._latest = frame
        with self._lock:
            callbacks = list(self._callbacks)
        for cb in callbacks:
            cb(frame)

    def close(self) -> None:
        with self._lock:
            self._callbacks.clear()
            if self._sub is not None:
                self._sub.unregister()
                self._sub = None
        self._info_sub.unregister()


class RosGripper:
    """Rethink's electric gripper through ``EndEffectorCommand`` and ``…State``."""

    def __init__(self, robot: RosRobot, side: str) -> None:
        self._robot = robot
        self._side = side
        command, state = gripper_topics(side)
        self._state: Any = None
        self._seq = itertools.count(int(time.time()) % 100000 * 10)
        self._current = 0
        self._effort = robot._desc.joints[robot._desc.arms[side].gripper.finger_joints[0]].effort
        self._pub = robot.rospy.Publisher(command, robot.baxter.EndEffectorCommand, queue_size=10)
        self._sub = robot.rospy.Subscriber(
            state, robot.baxter.EndEffectorState, self._on_state, queue_size=1
        )

    def _on_state(self, msg: Any) -> None:
        self._state = msg

    def wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while self._state is None and time.monotonic() < deadline:
            time.sleep(0.01)
        if self._state is None:
            raise RobotUnreachable(
                f"no {self._side} gripper state on {gripper_topics(self._side)[1]} within "
                f"{timeout} s: is a Rethink electric gripper fitted and the robot enabled?"
            )
        if not self._state.calibrated:
            self._command("calibrate").wait(timeout=10.0)

    def _command(self, command: str) -> PolledActionHandle:
        r = self._robot
        r.check_alive()
        state = self._state
        seq = next(self._seq)
        self._current = seq
        msg = r.baxter.EndEffectorCommand()
        msg.id = state.id if state is not None else 0
        msg.command = command
        msg.sender = "rapidbaxter"
        msg.sequence = seq
        self._pub.publish(msg)

        def poll() -> ActionResult | None:
            if self._current != seq:
                return ActionResult(
                    ActionStatus.CANCELLED, "overridden by a newer gripper command", r.clock.now()
                )
            st = self._state
            if st is None or st.command_sequence != seq or st.moving:
                return None
            if st.error:
                return ActionResult(
                    ActionStatus.FAILED,
                    "the gripper reported an error (check the robot's actual state)",
                    r.clock.now(),
                )
            return ActionResult(ActionStatus.SUCCEEDED, f"gripper {command}", r.clock.now())

        def cancel() -> None:
            self._current = next(self._seq)
            stop = r.baxter.EndEffectorCommand()
            stop.id, stop.command, stop.sequence = msg.id, "stop", self._current
            self._pub.publish(stop)

        return PolledActionHandle(r.clock, poll, cancel)

    def open(self) -> PolledActionHandle:
        return self._command("release")

    def close(self) -> PolledActionHandle:
        return self._command("grip")

    @property
    def position(self) -> float:
        return float(self._state.position) if self._state is not None else 0.0

    @property
    def force(self) -> float:
        return float(self._state.force) / 100.0 * self._effort if self._state is not None else 0.0

    @property
    def is_gripping(self) -> bool:
        return bool(self._state is not None and self._state.gripping)

    def unregister(self) -> None:
        self._sub.unregister()
        self._pub.unregister()


class RosArm:
    def __init__(self, robot: RosRobot, side: str) -> None:
        import actionlib

        self._robot = robot
        self._side = side
        group = robot._desc.arm(side)
        self._group = group
        self._lower, self._upper = robot._desc.limits(group.joints)
        self._vmax = robot._desc.velocity_limits(group.joints)
        self._client = actionlib.ActionClient(
            trajectory_action(side), robot.control.FollowJointTrajectoryAction
        )
        self._gripper = RosGripper(robot, side)
        self._camera = RosCamera(robot, f"{side}_hand_camera")
        self.start_latencies: list[float] = []
        """Wall seconds from :meth:`follow` to the robot accepting each trajectory."""

    def wait_for_server(self, timeout: float) -> None:
        rospy = self._robot.rospy
        if not self._client.wait_for_server(rospy.Duration(timeout)):
            raise RobotUnreachable(
                f"no trajectory action server at {trajectory_action(self._side)} within "
                f"{timeout} s: on a real Baxter, run baxter_interface's "
                "joint_trajectory_action_server.py"
            )

    @property
    def side(self) -> str:
        return self._side

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._group.joints

    @property
    def joint_positions(self) -> FloatArray:
        return self._robot._joint_array(self._group.joints, 0)

    @property
    def joint_velocities(self) -> FloatArray:
        return self._robot._joint_array(self._group.joints, 1)

    @property
    def endpoint_pose(self) -> Pose:
        q = dict(zip(self._group.joints, self.joint_positions, strict=True))
        return self._robot._frame_pose(self._group.ee_link, q)

    def follow(self, trajectory: JointTrajectory) -> PolledActionHandle:
        r = self._robot
        r.check_alive()
        r.check_clock()
        checked = check_trajectory(
            trajectory, self._group.joints, self._lower, self._upper, self._vmax,
            self.joint_positions,
        )  # fmt: skip
        goal = r.control.FollowJointTrajectoryGoal()
        traj = goal.trajectory
        traj.joint_names = list(self._group.joints)
        from trajectory_msgs.msg import JointTrajectoryPoint

        for i, t in enumerate(checked.times):
            p = JointTrajectoryPoint()
            p.positions = [float(v) for v in checked.positions[i]]
            if checked.velocities is not None:
                p.velocities = [float(v) for v in checked.velocities[i]]
            if checked.accelerations is not None:
                p.accelerations = [float(v) for v in checked.accelerations[i]]
            p.time_from_start = r.rospy.Duration.from_sec(float(t))
            traj.points.append(p)
        return self._send(goal)

    def _send(self, goal: Any) -> PolledActionHandle:
        """Send a goal and wait until the robot accepts it (or raise what it rejects)."""
        import actionlib

        r = self._robot
        t0 = time.perf_counter()
        worst = [0.0]  # largest joint error the robot's feedback reported

        def on_feedback(_: Any, fb: Any) -> None:
            if len(fb.error.positions):
                worst[0] = max(worst[0], float(np.max(np.abs(fb.error.positions))))

        gh = self._client.send_goal(goal, feedback_cb=on_feedback)
        comm, status = actionlib.CommState, actionlib.GoalStatus
        waiting = (comm.WAITING_FOR_GOAL_ACK, comm.PENDING)

        def answered() -> bool:  # accepted, or rejected with its result (the reason)
            state = gh.get_comm_state()
            if state in waiting:
                return False
            return gh.get_goal_status() != status.REJECTED or state == comm.DONE

        deadline = t0 + ACCEPT_TIMEOUT
        while not answered() and time.perf_counter() < deadline:
            r.check_alive()
            time.sleep(0.001)
        if not answered():
            gh.cancel()
            raise RobotConnectionLost(
                f"the {self._side} arm's trajectory server did not answer the goal within "
                f"{ACCEPT_TIMEOUT} s"
            )
        self.start_latencies.append(time.perf_counter() - t0)
        if gh.get_goal_status() == status.REJECTED:
            res = gh.get_result()
            text = (res.error_string if res is not None else "") or gh.get_goal_status_text()
            raise TrajectoryError(f"the robot rejected the trajectory: {text}")

        def poll() -> ActionResult | None:
            if gh.get_comm_state() != comm.DONE:
                return None
            code = gh.get_goal_status()
            res = gh.get_result()
            text = (res.error_string if res is not None else "") or gh.get_goal_status_text()
            now, err = r.clock.now(), worst[0]
            if code == status.SUCCEEDED:
                return ActionResult(ActionStatus.SUCCEEDED, text or "reached the goal", now, err)
            if code in (status.PREEMPTED, status.RECALLED):
                why = "preempted by a newer trajectory" if code == status.PREEMPTED else "cancelled"
                return ActionResult(ActionStatus.CANCELLED, text or why, now, err)
            error = res.error_code if res is not None else None
            if error == r.control.FollowJointTrajectoryResult.GOAL_TOLERANCE_VIOLATED:
                return ActionResult(ActionStatus.FAILED, text, now, err)
            return ActionResult(ActionStatus.ABORTED, text or "aborted by the robot", now, err)

        return PolledActionHandle(r.clock, poll, gh.cancel)

    def stop(self) -> None:
        self._client.cancel_all_goals()

    def unregister(self) -> None:
        self._client.stop()
        self._gripper.unregister()
        self._camera.close()

    @property
    def gripper(self) -> RosGripper:
        return self._gripper

    @property
    def camera(self) -> RosCamera:
        return self._camera


class RosHead:
    def __init__(self, robot: RosRobot) -> None:
        self._robot = robot
        self._state: Any = None
        self._queue: tuple[object | None, list[float], float] = (None, [], 1.0)
        self._target: float | None = None
        self._nodding_seen = False
        self._max_speed = head_max_speed(robot._desc)
        j = robot._desc.joint(robot._desc.head_pan)
        self._range = (j.lower, j.upper)
        self._pan_pub = robot.rospy.Publisher(HEAD_PAN, robot.baxter.HeadPanCommand, queue_size=1)
        self._nod_pub = robot.rospy.Publisher(HEAD_NOD, robot._std.Bool, queue_size=1)
        self._screen = robot.rospy.Publisher(
            XDISPLAY, robot._sensor.Image, queue_size=1, latch=True
        )
        self._sub = robot.rospy.Subscriber(
            HEAD_STATE, robot.baxter.HeadState, self._on_state, queue_size=1
        )
        self._camera = RosCamera(robot, "head_camera")

    @property
    def pan(self) -> float:
        return float(self._robot._joint_array((self._robot._desc.head_pan,), 0)[0])

    def _on_state(self, msg: Any) -> None:
        self._state = msg
        if msg.isNodding:
            self._nodding_seen = True
        owner, rest, speed = self._queue
        if rest and self._target is not None and self._arrived(self._target, 0.03):
            self._queue = (owner, rest[1:], speed)
            self._command(rest[0], speed)

    def _arrived(self, target: float, tol: float) -> bool:
        st = self._state
        return st is not None and not st.isTurning and abs(float(st.pan) - target) < tol

    def _command(self, angle: float, speed: float) -> None:
        self._target = float(np.clip(angle, *self._range))
        msg = self._robot.baxter.HeadPanCommand()
        msg.target = self._target
        msg.speed_ratio = float(np.clip(speed / self._max_speed, 0.0, 1.0))
        msg.enable_pan_request = msg.REQUEST_PAN_ENABLE
        self._pan_pub.publish(msg)

    def set_pan(self, angle: float, speed: float = 1.0) -> PolledActionHandle:
        return self.pan_through([angle], speed)

    def pan_through(self, angles: Sequence[float], speed: float = 1.0) -> PolledActionHandle:
        goals = check_head_pan(angles, speed)
        r = self._robot
        r.check_alive()
        token = object()
        self._queue = (token, goals[1:], speed)
        self._command(goals[0], speed)
        final = float(np.clip(goals[-1], *self._range))

        def poll() -> ActionResult | None:
            owner, rest, _ = self._queue
            if owner is not token:
                return ActionResult(ActionStatus.CANCELLED, "overridden", r.clock.now())
            if not rest and self._arrived(final, 0.01) and abs(self.pan - final) < 0.01:
                return ActionResult(ActionStatus.SUCCEEDED, "head turned", r.clock.now())
            return None

        def cancel() -> None:
            if self._queue[0] is token:
                self._queue = (None, [], speed)
                self._command(self.pan, speed)

        return PolledActionHandle(r.clock, poll, cancel)

    def nod(self) -> PolledActionHandle:
        r = self._robot
        r.check_alive()
        self._nodding_seen = False
        self._nod_pub.publish(r._std.Bool(True))
        start = r.clock.now()

        def poll() -> ActionResult | None:
            st = self._state
            if self._nodding_seen and st is not None and not st.isNodding:
                return ActionResult(ActionStatus.SUCCEEDED, "nodded", r.clock.now())
            if r.clock.now() - start > 5.0:
                return ActionResult(ActionStatus.FAILED, "the head did not nod", r.clock.now())
            return None

        return PolledActionHandle(r.clock, poll, lambda: None)

    def display(self, image: np.ndarray) -> None:
        try:
            img = fit_to_screen(image)
        except ValueError as exc:
            raise ConfigurationError(str(exc)) from None
        self._screen.publish(image_message(img, "bgr8"))

    @property
    def camera(self) -> RosCamera:
        return self._camera

    def unregister(self) -> None:
        self._sub.unregister()
        for p in (self._pan_pub, self._nod_pub, self._screen):
            p.unregister()
        self._camera.close()


class GroundTruth:
    """What the sim-server says is true (``/rapidbaxter/sim/ground_truth``): for scoring
    runs through ROS against the simulator, as the simulated backend's ``robot.sim``."""

    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data

    def piece_poses(self) -> dict[str, Pose]:
        return {
            n: Pose(np.array(p["position"]), np.array(p["quaternion"]))
            for n, p in self.data["pieces"].items()
        }

    def piece_colours(self) -> dict[str, str]:
        return {n: p["colour"] for n, p in self.data["pieces"].items()}

    @property
    def disallowed_contacts(self) -> list[dict[str, Any]]:
        return list(self.data["disallowed_contacts"])

    @property
    def disturbances(self) -> list[dict[str, Any]]:
        return list(self.data["disturbances"])

    @property
    def workcell_error(self) -> WorkcellError:
        from rapidbaxter.sim.workcell import WorkcellError

        return WorkcellError.from_summary(self.data.get("workcell_error", {}))

    @property
    def false_reports(self) -> int:
        return int(self.data["false_reports"])


class RosRobot:
    """Baxter over ROS 1, behind the robot interface.

    Args:
        scenario: the workcell's description (a :class:`Scenario`, YAML path or shipped
            name): its fixed parts are the robot's ``workcell``.
        seed: seeds a scenario's random pieces (only its fixed parts are used here).
        connect_timeout: wall seconds to wait for the robot's topics and servers.
        enable: enable the robot (``/robot/set_super_enable``) on connecting.
    """

    def __init__(
        self,
        scenario: Any = "rainbow",
        *,
        seed: int = 0,
        connect_timeout: float = 10.0,
        enable: bool = True,
    ) -> None:
        self.rospy = import_ros()
        import sensor_msgs.msg
        import std_msgs.msg

        check_master()
        _init_node()
        self.baxter, self.control = messages.load()
        self._sensor = sensor_msgs.msg
        self._std = std_msgs.msg
        self.connect_timeout = connect_timeout
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario, seed=seed)
        self._desc = load_description()
        self._kinematics = Kinematics(self._desc)
        self._kin_lock = threading.Lock()
        self._workcell = fixed_objects(scenario)  # where the scenario puts them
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
            self._wait_for(functools.partial(_connected, pub), f"subscriber of {pub.resolved_name}")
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
        deadline = time.monotonic() + timeout
        while self._truth_count == n and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.ground_truth if self._truth_count != n else None

    def check_alive(self) -> None:
        """Raise :class:`RobotConnectionLost` when joint states have stopped."""
        last = self._last_state_wall
        if last is not None and time.monotonic() - last > LIVENESS_TIMEOUT:
            raise RobotConnectionLost(
                f"lost the robot: no joint states on {JOINT_STATES} for "
                f"{time.monotonic() - last:.1f} s (more than {LIVENESS_TIMEOUT} s); check the "
                "robot, the network and ROS_MASTER_URI"
            )

    def check_clock(self) -> None:
        """Raise :class:`ClockUntrusted` when the robot's stamps are too old or new."""
        for issue in list(self._stamp_issues.values()):
            if issue is not None:
                raise ClockUntrusted(issue)

    # Internals
    def _wait_for(self, predicate: Callable[[], bool], what: str) -> None:
        deadline = time.monotonic() + self.connect_timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise RobotUnreachable(
                    f"no {what} within {self.connect_timeout} s: is the robot (or "
                    "`rapidbaxter sim-server`) running on this ROS master?"
                )
            time.sleep(0.01)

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

    def _on_assembly(self, msg: Any) -> None:
        self._assembly = msg

    def _on_truth(self, msg: Any) -> None:
        self._truth = json.loads(msg.data)
        self._truth_count += 1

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
