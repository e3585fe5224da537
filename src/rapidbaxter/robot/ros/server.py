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
from typing import Any

from rapidbaxter.errors import RapidBaxterError
from rapidbaxter.model import SIDES
from rapidbaxter.robot.protocol import ActionHandle
from rapidbaxter.robot.ros import messages
from rapidbaxter.robot.ros.env import import_ros
from rapidbaxter.robot.ros.server_camera import CameraStream
from rapidbaxter.robot.ros.server_trajectories import TrajectoryServers
from rapidbaxter.robot.ros.topics import (
    ASSEMBLY_STATE,
    ENABLE,
    GROUND_TRUTH,
    HEAD_NOD,
    HEAD_PAN,
    HEAD_STATE,
    JOINT_STATES,
    XDISPLAY,
    gripper_id,
    gripper_topics,
    head_max_speed,
    image_rgb,
)
from rapidbaxter.robot.sim_backend import SimRobot
from rapidbaxter.robot.types import ActionStatus
from rapidbaxter.scenario import Scenario

log = logging.getLogger(__name__)

JOINT_STATE_RATE = 100.0  # Hz, as Baxter
STATE_RATE = 50.0  # Hz: gripper and head state
SLOW_RATE = 5.0  # Hz: robot state and ground truth
FEEDBACK_EVERY = 2  # joint-state ticks between trajectory feedbacks (50 Hz)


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
        import sensor_msgs.msg
        import std_msgs.msg

        self.baxter, self.control = messages.load()
        self._sensor = sensor_msgs.msg
        self._std = std_msgs.msg
        self.robot = robot
        self.stamp_offset = stamp_offset
        self.enabled = enabled
        self._stop = threading.Event()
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
        self._trajectories = TrajectoryServers(self)
        self._cameras = {name: CameraStream(self, name) for name in robot.cameras}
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
            self.publish_joints()
            self._trajectories.poll(feedback=ticks % FEEDBACK_EVERY == 0)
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

    def publish_joints(self, stamp: Any = None) -> None:
        """Publish the joints as they are now, stamped now (or with ``stamp``: an image's)."""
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
