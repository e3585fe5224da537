"""The simulated workcell: MuJoCo physics, the on-board controllers, cameras, the
head screen and the contact audit.

Only the simulated robot backend (``rapidbaxter.robot``) and the benchmarks use this
class; everything above ``robot`` sees the robot interface only. Nothing here writes
joint positions during a run: the robot moves through its actuators alone.
"""

from __future__ import annotations

import logging
from concurrent.futures import Future
from dataclasses import dataclass

import mujoco
import numpy as np

from rapidbaxter.camera_model import CameraIntrinsics
from rapidbaxter.errors import UnknownName
from rapidbaxter.geometry import FloatArray, Pose
from rapidbaxter.model import SIDES, BaxterDescription, load_description, named_pose
from rapidbaxter.scenario import Scenario
from rapidbaxter.scenario.realism import RealismProfile, realism_profile
from rapidbaxter.screen import SCREEN_SIZE, fit_to_screen
from rapidbaxter.sim.bodies import ModelIndex, arm_bodies, fixed_boxes, subtree
from rapidbaxter.sim.cameras import CameraRenderer, FrameFate, FrameFates, intrinsics
from rapidbaxter.sim.clearance import ArmClearance
from rapidbaxter.sim.contacts import ContactAudit
from rapidbaxter.sim.controllers import (
    ArmController,
    ArmControllerOptions,
    JointReference,
    MotionStatus,
    RampedTarget,
)
from rapidbaxter.sim.feedforward import InverseDynamics
from rapidbaxter.sim.gripper import GripperPhysics
from rapidbaxter.sim.workcell import build_workcell
from rapidbaxter.sim.workcell_error import WorkcellError, apply_workcell_error, touch_error
from rapidbaxter.sim.workcell_robot import NOD_RANGE

log = logging.getLogger(__name__)

HEAD_PAN_SPEED_DEFAULT = 1.0  # rad/s
NOD_DURATION = 1.0  # s, down and back up


@dataclass(frozen=True)
class RenderedFrame:
    """An image and when and from where it was taken (the true pose of the URDF camera
    link's optical frame, for benchmarks: the robot reports its own)."""

    image: np.ndarray
    time: float
    camera_pose: Pose
    intrinsics: CameraIntrinsics


class Simulation:
    """One seeded, deterministic workcell episode.

    Args:
        scenario: the workcell to build.
        seed: seeds the realism profile's random draws (noise, biases, false failures).
        realism: a profile (or its name) overriding the scenario's.
        start_pose: named pose both arms start in.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int = 0,
        realism: str | RealismProfile | None = None,
        start_pose: str = "untucked",
        desc: BaxterDescription | None = None,
    ) -> None:
        self.desc = desc or load_description()
        self.scenario = scenario
        self.realism: RealismProfile = (
            realism
            if isinstance(realism, RealismProfile)
            else realism_profile(realism or scenario.realism)
        )
        self.seed = seed
        root = np.random.default_rng(seed)
        build_rng, self.rng, cam_rng, bias_rng, self._frame_rng, cell_rng = root.spawn(6)
        spec, self.layout = build_workcell(self.desc, scenario, self.realism, build_rng)
        self.encoder_bias = {
            s: bias_rng.normal(0.0, self.realism.joint_encoder_bias, 7) for s in SIDES
        }
        self.workcell_error = WorkcellError.draw(
            scenario, self.realism, cell_rng, touch_error(self.desc, self.encoder_bias)
        )
        """How the true table and boxes differ from the scenario (the robot's measurement)."""
        apply_workcell_error(spec, self.layout, self.workcell_error)
        self.model: mujoco.MjModel = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._ix = ModelIndex.build(m, self.desc, self.layout)

        # Initial state (before time starts: this is setting up the episode, not a run).
        start = {s: np.array(named_pose(self.desc, start_pose, s)) for s in SIDES}
        for s in SIDES:
            self.data.qpos[self._ix.arm_qpos[s]] = start[s]
        grip_open = {s: self.desc.arms[s].gripper.opening_range[1] for s in SIDES}
        for s in SIDES:
            fl, fr = self.desc.arms[s].gripper.finger_joints
            self.data.qpos[m.jnt_qposadr[m.joint(fl).id]] = grip_open[s]
            self.data.qpos[m.jnt_qposadr[m.joint(fr).id]] = -grip_open[s]
        mujoco.mj_forward(m, self.data)

        self.arms = {
            s: ArmController(start[s] + self.encoder_bias[s], ArmControllerOptions()) for s in SIDES
        }
        self.hands = {
            s: GripperPhysics(
                m, self.data, self.desc, s, self._ix.actuators[self.layout.gripper_actuators[s]]
            )
            for s in SIDES
        }
        """Each arm's gripper (its motor's set-point, whether it closes, its fingers)."""
        self._dynamics = InverseDynamics(self.desc, self.realism.feedforward_inertia_scale)
        """The controllers' feed-forward model (the robot's URDF, not MuJoCo's)."""
        self.head = RampedTarget(0.0, 0.0, HEAD_PAN_SPEED_DEFAULT)
        self._nod_start: float | None = None

        robot_bodies = subtree(m, m.body("base").id)
        fingers = {
            m.body(link).id: s
            for s in SIDES
            for link in (
                *self.desc.arms[s].gripper.tip_links,
                *self.desc.arms[s].gripper.finger_links,
            )
        }
        pieces = {m.body(p).id: p for p in self.layout.pieces}
        self.audit = ContactAudit(m, robot_bodies, fingers, pieces)
        self.arm_clearance = ArmClearance(m, {s: arm_bodies(m, self.desc, s) for s in SIDES})
        """How near the two arms have come (the referee's figure)."""
        self.motion_time = dict.fromkeys(("none", "left", "right", "both"), 0.0)
        """s of robot time with neither arm, only one, or both following a trajectory."""
        self.cameras = CameraRenderer(m, self.realism, cam_rng)
        self._fates = FrameFates(self.realism, self._frame_rng)
        self._screen_tex = m.texture(self.layout.screen_texture).id
        self.screen_image: np.ndarray = np.zeros((SCREEN_SIZE[1], SCREEN_SIZE[0], 3), np.uint8)
        self._step_count = 0

    # ------------------------------------------------------------------ structure

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    # ------------------------------------------------------------------ stepping

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps, running the controllers and the audit."""
        m, d, ix = self.model, self.data, self._ix
        grip = {s: ix.actuators[self.layout.gripper_actuators[s]] for s in SIDES}
        dt = self.timestep
        for _ in range(n):
            now = float(d.time)
            for s in SIDES:
                measured = self.arm_positions(s)
                q, qd = self.arms[s].command(now, measured)
                # The controller tracks the *reported* angles; the true target is offset.
                d.ctrl[ix.arm_pos[s]] = q - self.encoder_bias[s]
                d.ctrl[ix.arm_vel[s]] = qd
                qdd = self.arms[s].acceleration(now)
                d.ctrl[ix.arm_ff[s]] = (
                    0.0
                    if qdd is None or not qdd.any()
                    else self._dynamics.torques(s, measured, qdd)
                )
                d.ctrl[grip[s]] = self.hands[s].target.advance(dt)
            d.ctrl[ix.actuators[self.layout.head_actuator]] = self.head.advance(dt)
            d.ctrl[ix.actuators[self.layout.nod_actuator]] = self._nod_target(now)
            mujoco.mj_step(m, d)
            left, right = (self.arms[s].status is MotionStatus.ACTIVE for s in SIDES)
            self.motion_time[("none", "right", "left", "both")[2 * left + right]] += dt
            self.audit.update(d)
            self._step_count += 1
            if self._step_count % 25 == 0:
                self.audit.check_disturbance(d, ix.piece_qpos)
            if self._step_count % 5 == 0:
                self.arm_clearance.update(d)
            if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                raise RuntimeError(f"MuJoCo became unstable at t={d.time:.3f} s (bad qacc)")

    def _nod_target(self, now: float) -> float:
        if self._nod_start is None:
            return 0.0
        phase = (now - self._nod_start) / NOD_DURATION
        if phase >= 1.0:
            self._nod_start = None
            return 0.0
        return NOD_RANGE[0] * np.sin(np.pi * phase)

    # ------------------------------------------------------------------ arms

    def arm_positions(self, side: str) -> FloatArray:
        """Reported joint angles (true angles plus the encoder bias)."""
        return np.array(self.data.qpos[self._ix.arm_qpos[side]]) + self.encoder_bias[side]

    def arm_velocities(self, side: str) -> FloatArray:
        return np.array(self.data.qvel[self._ix.arm_dof[side]])

    def follow(self, side: str, reference: JointReference, start: float) -> int:
        return self.arms[side].follow(reference, start)

    def stop_arm(self, side: str) -> None:
        self.arms[side].stop(self.arm_positions(side), self.time)

    def arm_status(self, side: str) -> MotionStatus:
        return self.arms[side].status

    # ------------------------------------------------------------------ grippers

    def command_gripper(self, side: str, closed: bool) -> None:
        self.hands[side].command(closed)

    def gripper_opening(self, side: str) -> float:
        """Finger travel from closed, m (0 = closed, 0.0208 = open)."""
        return self.hands[side].opening()

    def gripper_force(self, side: str) -> float:
        """Squeezing force of the gripper motor, N (positive when closing on something)."""
        return self.hands[side].force()

    def gripper_settled(self, side: str) -> bool:
        """Whether the gripper's command is done, as Baxter's gripper reports it."""
        return self.hands[side].settled()

    def gripper_gripping(self, side: str) -> bool:
        return self.hands[side].gripping()

    # ------------------------------------------------------------------ head

    def head_pan(self) -> float:
        return float(self.data.qpos[self._ix.pan_qpos])

    def set_head_pan(self, angle: float, speed: float) -> None:
        j = self.desc.joint(self.desc.head_pan)
        self.head.goal = float(np.clip(angle, j.lower, j.upper))
        self.head.speed = speed

    def nod(self) -> None:
        self._nod_start = self.time

    def head_nod(self) -> float:
        """The added nod hinge's angle, rad (0 level)."""
        return float(self.data.qpos[self.model.jnt_qposadr[self.model.joint("head_nod").id]])

    def screen_texture(self) -> np.ndarray:
        """The head screen as the renderer has it (read back from the model's texture)."""
        m = self.model
        adr = int(m.tex_adr[self._screen_tex])
        size = SCREEN_SIZE[0] * SCREEN_SIZE[1] * 3
        return np.array(m.tex_data[adr : adr + size]).reshape(SCREEN_SIZE[1], SCREEN_SIZE[0], 3)

    @property
    def nodding(self) -> bool:
        return self._nod_start is not None

    def set_screen(self, image: np.ndarray) -> None:
        """Show an RGB image (any size; resized to 1024 × 600) on the head screen."""
        img = fit_to_screen(image)
        self.cameras.drain()  # the frames asked for before show the screen as it was
        m = self.model
        adr = int(m.tex_adr[self._screen_tex])
        size = SCREEN_SIZE[0] * SCREEN_SIZE[1] * 3
        m.tex_data[adr : adr + size] = img.reshape(-1)
        self.screen_image = img
        self.cameras.mark_texture_changed(self._screen_tex)

    # ------------------------------------------------------------------ cameras

    def body_pose(self, body: str) -> Pose:
        try:
            b = self.model.body(body)
        except KeyError:
            raise UnknownName(
                "body", body, [self.model.body(i).name for i in range(self.model.nbody)]
            ) from None
        return Pose.from_rotation(
            np.array(self.data.xpos[b.id]), np.array(self.data.xmat[b.id]).reshape(3, 3)
        )

    def render(self, camera: str, width: int, height: int) -> RenderedFrame:
        """Render ``camera`` now, from its true mount (the realism profile's mount error
        included). The frame's pose is the URDF camera link's optical frame where the
        arm truly is; the robot backend stamps frames with the pose it reports."""
        if camera not in self.layout.cameras:
            raise UnknownName("camera", camera, self.layout.cameras)
        image = self.cameras.render(self.data, camera, width, height)
        return RenderedFrame(
            image=image,
            time=self.time,
            camera_pose=self.body_pose(self.desc.camera_link(camera))
            @ self.desc.optical_frame(camera),
            intrinsics=intrinsics(self.model, camera, width, height),
        )

    def render_later(self, camera: str, width: int, height: int) -> Future[np.ndarray]:
        """:meth:`render`'s image of ``camera`` as the world is now, drawn on the render
        thread while the simulation steps on."""
        if camera not in self.layout.cameras:
            raise UnknownName("camera", camera, self.layout.cameras)
        return self.cameras.submit(self.data, camera, width, height)

    def render_view_later(self, camera: str, width: int, height: int) -> Future[np.ndarray]:
        """:meth:`render_view`'s picture as the world is now, drawn on the render thread."""
        return self.cameras.submit(self.data, camera, width, height, noisy=False)

    def frame_fate(self) -> FrameFate:
        """Whether the next streamed frame arrives, is lost, or repeats the last image
        (the realism profile's odds)."""
        return self._fates.draw()

    def render_intrinsics(self, camera: str, width: int, height: int) -> CameraIntrinsics:
        if camera not in self.layout.cameras:
            raise UnknownName("camera", camera, self.layout.cameras)
        return intrinsics(self.model, camera, width, height)

    def render_view(self, camera: str, width: int, height: int) -> np.ndarray:
        """A noiseless picture from any camera, the scene camera included (for people)."""
        return self.cameras.render(self.data, camera, width, height, noisy=False)

    # ------------------------------------------------------------------ ground truth

    def piece_poses(self) -> dict[str, Pose]:
        """True poses of the pieces: for benchmarks and tests only, never for the robot."""
        out = {}
        for body, adr in self._ix.piece_qpos.items():
            q = self.data.qpos[adr : adr + 7]
            out[self.model.body(body).name] = Pose(np.array(q[:3]), np.array(q[3:]))
        return out

    def move_piece(self, name: str, pose: Pose) -> None:
        """Put piece ``name`` at ``pose`` at rest (tests and benchmarks only: what a
        person moving a piece behind the robot's back does)."""
        for body, adr in self._ix.piece_qpos.items():
            if self.model.body(body).name == name:
                self.data.qpos[adr : adr + 3] = pose.position
                self.data.qpos[adr + 3 : adr + 7] = pose.quaternion
                dof = self.model.body_dofadr[body]
                self.data.qvel[dof : dof + 6] = 0.0
                mujoco.mj_forward(self.model, self.data)
                return
        raise UnknownName("piece", name, list(self.layout.pieces))

    def fixed_boxes(self) -> list[tuple[str, tuple[float, float, float], Pose]]:
        """The colliding box geoms of the static workcell (table, legs, box walls) where
        they truly are: (name, full size in m, world pose)."""
        return fixed_boxes(self.model, self.data, self.layout.static_env_bodies)

    def told_boxes(self) -> list[tuple[str, tuple[float, float, float], Pose]]:
        """The same boxes where the scenario says they are: what the robot is told
        (the true ones less :attr:`workcell_error`)."""
        m = self.model
        out = []
        for name, size, pose in self.fixed_boxes():
            body = m.body(int(m.geom_bodyid[m.geom(name).id])).name
            told = pose.position - np.asarray(self.workcell_error.offset_of(body))
            out.append((name, size, Pose(told, pose.quaternion)))
        return out

    def robot_qpos(self) -> FloatArray:
        return np.array(self.data.qpos)

    def close(self) -> None:
        self.cameras.close()
