"""The simulator served as a ROS Baxter (``rapidbaxter sim-server``).

It runs the MuJoCo workcell in real time and serves the interface of Rethink's SDK,
the way Rethink's Gazebo simulator did, so that the ROS backend can be tested end to
end: demo → ROS backend → roscore → sim-server → MuJoCo. What it serves:

- ``/robot/joint_states`` (``sensor_msgs/JointState``, 100 Hz) and ``/robot/state``
  (``baxter_core_msgs/AssemblyState``); ``/robot/set_super_enable`` (``std_msgs/Bool``).
- ``/robot/limb/<side>/follow_joint_trajectory`` (``control_msgs/FollowJointTrajectory``).
- ``/robot/end_effector/<side>_gripper/command`` and ``…/state``.
- ``/robot/head/command_head_pan``, ``…/command_head_nod``, ``…/head_state``.
- ``/robot/xdisplay`` (``sensor_msgs/Image``, shown on the simulated head screen).
- ``/cameras/<name>/image`` and ``camera_info``: rendered while someone subscribes.
- ``/rapidbaxter/sim/ground_truth`` (``std_msgs/String``, JSON): where the pieces
  truly are and which contacts were not allowed — for scoring only, as the simulated
  backend's ``robot.sim``; a real robot has no such topic.

The server drives the simulated robot through the same interface the demos use
(:class:`SimRobot`), so a trajectory is checked and executed exactly as it is
without ROS.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rapidbaxter.errors import RapidBaxterError, TrajectoryError
from rapidbaxter.model import SIDES
from rapidbaxter.robot.protocol import ActionHandle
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
    gripper_id,
    gripper_topics,
    head_max_speed,
    image_message,
    image_rgb,
    trajectory_action,
)
from rapidbaxter.robot.sim_backend import SimRobot
from rapidbaxter.robot.types import ActionStatus, CameraFrame, JointTrajectory, TrajectoryPoint
from rapidbaxter.scenario import Scenario
from rapidbaxter.sim.controllers import MotionStatus

log = logging.getLogger(__name__)

JOINT_STATE_RATE = 100.0  # Hz, as Baxter
STATE_RATE = 50.0  # Hz: gripper and head state
SLOW_RATE = 5.0  # Hz: robot state and ground truth
FEEDBACK_EVERY = 2  # joint-state ticks between trajectory feedbacks (50 Hz)


@dataclass
class _Goal:
    handle: Any  # actionlib ServerGoalHandle
    action: ActionHandle


class SimServer:
    """Serve ``robot`` over ROS until :meth:`shutdown` (or ROS shuts down).

    Args:
        robot: the simulated robot (it must run in real time: ``realtime=True``).
        stamp_offset: seconds added to every time stamp (a robot whose clock is not
            synchronised with the workstation's; for testing clock trust).
        enabled: start enabled (a real Baxter starts disabled until
            ``/robot/set_super_enable``).
    """

    def __init__(self, robot: SimRobot, *, stamp_offset: float = 0.0, enabled: bool = False):
        self.rospy = import_ros()
        import actionlib
        import sensor_msgs.msg
        import std_msgs.msg

        self.baxter, self.control = messages.load()
        self._sensor = sensor_msgs.msg
        self._std = std_msgs.msg
        self.robot = robot
        self.stamp_offset = stamp_offset
        self.enabled = enabled
        self._stop = threading.Event()
        self._lock = threading.Lock()
        rospy = self.rospy
        desc = robot.sim.desc
        self._joint_names = [desc.head_pan] + [j for s in SIDES for j in desc.arm(s).joints]
        self._grip_effort = {
            s: desc.joints[desc.arms[s].gripper.finger_joints[0]].effort for s in SIDES
        }
        self._head_speed = head_max_speed(desc)
        self._js = rospy.Publisher(JOINT_STATES, sensor_msgs.msg.JointState, queue_size=10)
        self._state = rospy.Publisher(
            ASSEMBLY_STATE, self.baxter.AssemblyState, queue_size=1, latch=True
        )
        self._truth = rospy.Publisher(GROUND_TRUTH, std_msgs.msg.String, queue_size=1, latch=True)
        self._subs = [
            rospy.Subscriber(ENABLE, std_msgs.msg.Bool, self._on_enable, queue_size=1),
            rospy.Subscriber(HEAD_PAN, self.baxter.HeadPanCommand, self._on_pan, queue_size=1),
            rospy.Subscriber(HEAD_NOD, std_msgs.msg.Bool, self._on_nod, queue_size=1),
            rospy.Subscriber(XDISPLAY, sensor_msgs.msg.Image, self._on_display, queue_size=1),
        ]
        self._head_state = rospy.Publisher(HEAD_STATE, self.baxter.HeadState, queue_size=1)
        self._pan: ActionHandle | None = None
        self._nod: ActionHandle | None = None
        # Grippers: (handle of the last command, its sequence, its command name).
        self._grip: dict[str, tuple[ActionHandle | None, int, str]] = {
            s: (None, 0, "") for s in SIDES
        }
        self._grip_pub = {}
        for s in SIDES:
            command, state = gripper_topics(s)
            self._grip_pub[s] = rospy.Publisher(state, self.baxter.EndEffectorState, queue_size=1)
            self._subs.append(
                rospy.Subscriber(
                    command,
                    self.baxter.EndEffectorCommand,
                    lambda msg, side=s: self._on_gripper(side, msg),
                    queue_size=10,
                )
            )
        self._goals: dict[str, _Goal | None] = {s: None for s in SIDES}
        self._servers = {
            s: actionlib.ActionServer(
                trajectory_action(s),
                self.control.FollowJointTrajectoryAction,
                goal_cb=lambda gh, side=s: self._on_goal(side, gh),
                cancel_cb=lambda gh, side=s: self._on_cancel(side, gh),
                auto_start=False,
            )
            for s in SIDES
        }
        for server in self._servers.values():
            server.start()
        self._cameras = {name: _CameraStream(self, name) for name in robot.cameras}
        for cam in robot.cameras.values():
            # Render once now: the first render sets up the GL context, a pause of
            # seconds that would otherwise stop the joint states at the first subscriber.
            cam.capture()

    # ------------------------------------------------------------------ time

    def stamp(self) -> Any:
        return self.rospy.Time.from_sec(self.rospy.get_time() + self.stamp_offset)

    # ------------------------------------------------------------------ loop

    def run(self, duration: float | None = None) -> None:
        """Step the simulation in real time, publishing, until :meth:`shutdown`, ROS
        shutdown, or ``duration`` seconds of robot time."""
        robot = self.robot
        dt = 1.0 / JOINT_STATE_RATE
        start = robot.clock.now()
        ticks = 0
        state_every = int(JOINT_STATE_RATE / STATE_RATE)
        slow_every = int(JOINT_STATE_RATE / SLOW_RATE)
        while not (self._stop.is_set() or self.rospy.is_shutdown()):
            if duration is not None and robot.clock.now() - start >= duration:
                break
            robot.clock.sleep(dt)
            self._publish_joints()
            self._poll_goals(feedback=ticks % FEEDBACK_EVERY == 0)
            if ticks % state_every == 0:
                self._publish_grippers()
                self._publish_head()
            if ticks % slow_every == 0:
                self._publish_state()
                self._publish_truth()
            ticks += 1

    def shutdown(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self.shutdown()
        for sub in self._subs:
            sub.unregister()
        for cam in self._cameras.values():
            cam.close()

    # ------------------------------------------------------------------ publishing

    def _publish_joints(self, stamp: Any = None) -> None:
        r = self.robot
        msg = self._sensor.JointState()
        msg.header.stamp = stamp if stamp is not None else self.stamp()
        msg.header.frame_id = "base"
        msg.name = self._joint_names
        pos = [r.head.pan] + [v for s in SIDES for v in r.arm(s).joint_positions]
        vel = [0.0] + [v for s in SIDES for v in r.arm(s).joint_velocities]
        msg.position = [float(v) for v in pos]
        msg.velocity = [float(v) for v in vel]
        msg.effort = [0.0] * len(pos)
        self._js.publish(msg)

    def _publish_state(self) -> None:
        msg = self.baxter.AssemblyState()
        msg.enabled = msg.ready = self.enabled
        self._state.publish(msg)

    def _publish_grippers(self) -> None:
        for side in SIDES:
            g = self.robot.arm(side).gripper
            handle, seq, command = self._grip[side]
            result = handle.result if handle is not None else None
            msg = self.baxter.EndEffectorState()
            msg.timestamp = self.stamp()
            msg.id = gripper_id(side)
            msg.enabled = msg.calibrated = 1
            moving = handle is not None and result is None
            msg.moving = int(moving)
            msg.ready = int(not moving)
            msg.gripping = int(g.is_gripping)
            msg.error = int(result is not None and result.status is ActionStatus.FAILED)
            msg.position = float(g.position)
            msg.force = float(100.0 * g.force / self._grip_effort[side])
            msg.command = command
            msg.command_sequence = seq
            self._grip_pub[side].publish(msg)

    def _publish_head(self) -> None:
        msg = self.baxter.HeadState()
        msg.pan = float(self.robot.head.pan)
        msg.isTurning = self._pan is not None and not self._pan.done
        msg.isNodding = self._nod is not None and not self._nod.done
        msg.isPanEnabled = True
        self._head_state.publish(msg)

    def _publish_truth(self) -> None:
        sim = self.robot.sim
        truth = {
            "time": sim.time,
            "pieces": {
                name: {
                    "colour": sim.layout.piece_colors[name],
                    "position": [float(v) for v in p.position],
                    "quaternion": [float(v) for v in p.quaternion],
                }
                for name, p in sim.piece_poses().items()
            },
            "disallowed_contacts": sim.audit.disallowed(),
            "disturbances": [d.summary() for d in sim.audit.disturbances],
            "workcell_error": sim.workcell_error.summary(),
            "false_reports": self.robot.false_reports,
            "arm_clearance": sim.arm_clearance.summary(),
        }
        self._truth.publish(self._std.String(json.dumps(truth)))

    # ------------------------------------------------------------------ trajectories

    def _on_goal(self, side: str, gh: Any) -> None:
        result = self.control.FollowJointTrajectoryResult()
        if not self.enabled:
            result.error_code = result.INVALID_GOAL
            result.error_string = "the robot is disabled: enable it (/robot/set_super_enable)"
            gh.set_rejected(result, result.error_string)
            return
        goal = gh.get_goal()
        traj = goal.trajectory
        stamp = traj.header.stamp.to_sec()
        if stamp > 0 and self.stamp().to_sec() - stamp > 1.0:
            result.error_code = result.OLD_HEADER_TIMESTAMP
            result.error_string = f"the trajectory's start stamp {stamp:.3f} s is in the past"
            gh.set_rejected(result, result.error_string)
            return
        joints = self.robot.arm(side).joint_names
        if sorted(traj.joint_names) != sorted(joints):
            result.error_code = result.INVALID_JOINTS
            result.error_string = (
                f"the {side} arm's joints are {list(joints)}, the goal names "
                f"{list(traj.joint_names)}"
            )
            gh.set_rejected(result, result.error_string)
            return
        try:
            trajectory = _from_ros(traj)
            with self._lock:
                action = self.robot.arm(side).follow(trajectory)
                previous = self._goals[side]
                self._goals[side] = _Goal(gh, action)
        except (TrajectoryError, ValueError) as exc:
            result.error_code = result.INVALID_GOAL
            result.error_string = str(exc)
            gh.set_rejected(result, result.error_string)
            return
        gh.set_accepted("following")
        if previous is not None:
            previous.handle.set_canceled(None, "preempted by a newer trajectory")

    def _on_cancel(self, side: str, gh: Any) -> None:
        with self._lock:
            current = self._goals[side]
            if current is not None and current.handle == gh:
                current.action.cancel()
                self._goals[side] = None
                gh.set_canceled(None, "cancelled")

    def _poll_goals(self, feedback: bool) -> None:
        with self._lock:
            for side, g in self._goals.items():
                if g is not None and not g.action.done and feedback:
                    self._feedback(side, g)
                if g is None or not g.action.done:
                    continue
                self._goals[side] = None
                res = g.action.result
                assert res is not None
                result = self.control.FollowJointTrajectoryResult()
                result.error_string = res.message
                if res.status is ActionStatus.SUCCEEDED:
                    result.error_code = result.SUCCESSFUL
                    g.handle.set_succeeded(result, res.message)
                elif res.status is ActionStatus.CANCELLED:
                    g.handle.set_canceled(result, res.message)
                else:
                    # FAILED: the controller reports failure (goal tolerance, as Baxter's
                    # action server does even when the arm arrived); ABORTED: stopped.
                    why = self.robot.sim.arms[side].status  # why the controller stopped
                    failed = res.status is ActionStatus.FAILED or (
                        why is MotionStatus.GOAL_TOLERANCE_VIOLATED
                    )
                    result.error_code = (
                        result.GOAL_TOLERANCE_VIOLATED if failed else result.PATH_TOLERANCE_VIOLATED
                    )
                    g.handle.set_aborted(result, res.message)

    def _feedback(self, side: str, g: _Goal) -> None:
        """Desired, actual and error of the motion now, as Baxter's action server."""
        ctrl = self.robot.sim.arms[side]
        ref = ctrl.reference
        if ref is None:
            return
        desired, _ = ref.sample(self.robot.clock.now() - ctrl.start)
        actual = self.robot.arm(side).joint_positions
        fb = self.control.FollowJointTrajectoryFeedback()
        fb.header.stamp = self.stamp()
        fb.joint_names = list(self.robot.arm(side).joint_names)
        fb.desired.positions = [float(v) for v in desired]
        fb.actual.positions = [float(v) for v in actual]
        fb.error.positions = [float(a - d) for a, d in zip(actual, desired, strict=True)]
        g.handle.publish_feedback(fb)

    # ------------------------------------------------------------------ commands

    def _on_enable(self, msg: Any) -> None:
        self.enabled = bool(msg.data)
        if not self.enabled:  # disabled motors hold nothing: stop what moves
            for side in SIDES:
                self.robot.arm(side).stop()
        self._publish_state()

    def _on_gripper(self, side: str, msg: Any) -> None:
        g = self.robot.arm(side).gripper
        handle: ActionHandle | None
        if msg.command == "grip":
            handle = g.close()
        elif msg.command == "release":
            handle = g.open()
        elif msg.command in ("calibrate", "clear_calibration", "no_op", "configure", "reset"):
            handle = None  # always calibrated in simulation
        else:
            log.warning("gripper %s: command %r is not simulated", side, msg.command)
            handle = None
        self._grip[side] = (handle, int(msg.sequence), str(msg.command))

    def _on_pan(self, msg: Any) -> None:
        speed = max(0.01, min(1.0, float(msg.speed_ratio))) * self._head_speed
        self._pan = self.robot.head.set_pan(float(msg.target), speed)

    def _on_nod(self, msg: Any) -> None:
        if msg.data:
            self._nod = self.robot.head.nod()

    def _on_display(self, msg: Any) -> None:
        try:
            self.robot.head.display(image_rgb(msg))
        except RapidBaxterError as exc:
            log.warning("xdisplay: %s", exc)


class _CameraStream:
    """Publishes a camera's frames while the image topic has subscribers."""

    def __init__(self, server: SimServer, name: str) -> None:
        rospy = server.rospy
        self._server = server
        self._camera = server.robot.cameras[name]
        self._sub: Any = None
        image, info = camera_topics(name)
        intr = self._camera.intrinsics
        msg = server._sensor.CameraInfo()
        msg.header.frame_id = name
        msg.width, msg.height = intr.width, intr.height
        msg.distortion_model = "plumb_bob"
        msg.D = list(intr.distortion)
        msg.K = [intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0]
        msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        msg.P = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        self._info = rospy.Publisher(info, server._sensor.CameraInfo, queue_size=1, latch=True)
        self._info.publish(msg)
        listener = _subscribe_listener(self._connect, self._disconnect)
        self._image = rospy.Publisher(
            image, server._sensor.Image, queue_size=2, subscriber_listener=listener
        )

    def _connect(self) -> None:
        if self._sub is None:
            self._sub = self._camera.subscribe(self._publish)

    def _disconnect(self) -> None:
        if self._sub is not None and self._image.get_num_connections() == 0:
            self._sub.cancel()
            self._sub = None

    def _publish(self, frame: CameraFrame) -> None:
        msg = image_message(frame.image, "rgb8")
        # Stamped when it was captured (the realism profile's latency ago), as a camera
        # driver stamps it: the backend poses the camera from the joint states there.
        late = self._server.robot.clock.now() - frame.stamp
        msg.header.stamp = self._server.stamp() - self._server.rospy.Duration.from_sec(late)
        if late <= 0.0:
            # Captured now: the joints as they are, with its stamp (hardware-synchronised
            # stamps), so the backend need not interpolate.
            self._server._publish_joints(msg.header.stamp)
        msg.header.frame_id = frame.camera
        self._image.publish(msg)

    def close(self) -> None:
        if self._sub is not None:
            self._sub.cancel()
            self._sub = None


def _subscribe_listener(on_connect: Callable[[], None], on_disconnect: Callable[[], None]) -> Any:
    import rospy

    class Listener(rospy.SubscribeListener):
        def peer_subscribe(self, topic: str, num: Any, one: Any) -> None:
            on_connect()

        def peer_unsubscribe(self, topic: str, num: int) -> None:
            on_disconnect()

    return Listener()


def _from_ros(traj: Any) -> JointTrajectory:
    """A ``trajectory_msgs/JointTrajectory`` as the robot interface's value."""
    points = []
    for p in traj.points:
        points.append(
            TrajectoryPoint(
                positions=tuple(p.positions),
                velocities=tuple(p.velocities) if len(p.velocities) else None,
                accelerations=tuple(p.accelerations) if len(p.accelerations) else None,
                time_from_start=p.time_from_start.to_sec(),
            )
        )
    return JointTrajectory(tuple(traj.joint_names), tuple(points))


def serve(
    scenario: Scenario | str,
    *,
    seed: int = 0,
    realism: str | None = None,
    host: str = "127.0.0.1",
    stamp_offset: float = 0.0,
    duration: float | None = None,
    ready: Callable[[SimServer], None] | None = None,
) -> None:
    """Run ``rapidbaxter sim-server``: init the ROS node, serve until shut down."""
    os.environ.setdefault("ROS_IP", host)  # bind and advertise on loopback unless told
    rospy = import_ros()
    from rapidbaxter.robot.ros.backend import check_master

    check_master()
    rospy.init_node("baxter_sim", anonymous=False, disable_signals=True)
    robot = SimRobot(scenario, seed=seed, realism=realism, realtime=True)
    server = SimServer(robot, stamp_offset=stamp_offset)
    try:
        if ready is not None:
            ready(server)
        t0 = time.perf_counter()
        server.run(duration)
        wall = time.perf_counter() - t0
        log.info("served %.1f s of robot time in %.1f s", robot.clock.now(), wall)
    finally:
        server.close()
        robot.close()
        rospy.signal_shutdown("sim-server done")
