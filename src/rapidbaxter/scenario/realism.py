"""Realism profiles: how far the simulated Baxter departs from a perfect one.

A reliability figure measured on a perfect simulator means nothing, so the default
profile is ``realistic``. Rethink published none of these figures for Baxter, so
every number says where it comes from: a paper or datasheet where one exists, a
measurement of ours, or "assumed, because …" with the reasoning. ``realistic`` is what
a careful lab sees; ``harsh`` is a bad day (a dim room, a knocked camera, an
uncalibrated robot, flaky controllers, a loaded robot computer).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

from rapidbaxter.errors import UnknownName


@dataclass(frozen=True)
class RealismProfile:
    """What the simulator adds to a perfect robot.

    Attributes:
        name: profile name.
        image_noise_std: per-pixel Gaussian noise, in 8-bit grey levels.
        exposure_jitter: standard deviation of a per-frame brightness gain (0.1 = ±10 %).
        camera_mount_position_error: std of the fixed offset of each camera from its URDF
            mount, per axis, in m (the camera renders from the true mount; frames report
            the URDF pose, as an uncalibrated robot does).
        camera_mount_rotation_error: std of that offset's rotation, per axis, in rad.
        joint_encoder_bias: std of a fixed per-joint offset between the reported and the
            true joint angle, in rad (the controller tracks the reported angle, and the
            camera poses the robot reports are computed from it).
        tracking_stiffness_scale: multiplies the joint position gains (Baxter's series
            elastic joints track less stiffly than a rigid servo).
        feedforward_inertia_scale: how much of the arm's true inertia the controller's
            inverse-dynamics feed-forward knows (``sim/feedforward.py``): 1 is an exact
            model; below 1 the arm still lags as it speeds up and overshoots as it
            stops, by the share the model misses.
        false_trajectory_failure: probability that a trajectory that finished is
            reported as failed (thesis §4.4: Baxter's controllers "sometimes return a
            failure even though the actual action is still possible").
        false_gripper_failure: the same for a gripper command.
        glare_probability: chance per camera frame of a specular glare: a saturated
            bright patch (20–90 px) somewhere in the image, which can wash out a marker.
        frame_latency: s from a frame's capture (its stamp) to its arrival at the
            robot's computer.
        frame_drop_probability: chance that a streamed frame never arrives.
        frozen_frame_probability: chance that a streamed frame repeats the previous
            image under a new stamp (a camera driver resending its stale buffer).
        table_height_error: std of the error of touching the table with the gripper
            to measure its height, m: the scenario the robot is told is that
            measurement, which also carries the robot's own kinematic error where it
            touched (:class:`rapidbaxter.sim.workcell.WorkcellError`).
        box_position_error: the same for each box's position (per horizontal axis,
            its rim touched), m.
    """

    name: str
    image_noise_std: float = 0.0
    exposure_jitter: float = 0.0
    camera_mount_position_error: float = 0.0
    camera_mount_rotation_error: float = 0.0
    joint_encoder_bias: float = 0.0
    tracking_stiffness_scale: float = 1.0
    feedforward_inertia_scale: float = 1.0
    false_trajectory_failure: float = 0.0
    false_gripper_failure: float = 0.0
    glare_probability: float = 0.0
    frame_latency: float = 0.0
    frame_drop_probability: float = 0.0
    frozen_frame_probability: float = 0.0
    table_height_error: float = 0.0
    box_position_error: float = 0.0


PROFILES = MappingProxyType(
    {
        "ideal": RealismProfile(name="ideal"),
        "realistic": RealismProfile(
            name="realistic",
            # Assumed: a webcam-class sensor (Baxter's hand cameras are small 1280 × 800
            # modules) in office light, about 1 % of full scale of sensor noise.
            image_noise_std=3.0,
            # Assumed: auto-exposure drifting by ~8 % frame to frame as the arm turns
            # toward and away from ceiling lights.
            exposure_jitter=0.08,
            # Assumed: a camera mount measured by hand, good to ~2 mm and ~0.6°.
            camera_mount_position_error=0.002,
            camera_mount_rotation_error=0.01,
            # Assumed: joint calibration drifting by a few mrad between calibrations
            # (≈ 2 mm at the gripper at 0.7 m reach), the order Rethink's calibration
            # routine is there to correct.
            joint_encoder_bias=0.003,
            # Assumed: series elastic joints track about a third less stiffly than the
            # rigid servo of the ideal profile.
            tracking_stiffness_scale=0.7,
            # Assumed: the robot's dynamic model (URDF link inertias, nominal motor
            # inertia) misses a fifth of the moving arm's inertia: cables, covers,
            # gearbox spread.
            feedforward_inertia_scale=0.8,
            # Thesis §4.4 says "sometimes"; 3 % of commands is "sometimes" without
            # dominating a 10-grasp benchmark (assumed).
            false_trajectory_failure=0.03,
            false_gripper_failure=0.03,
            # Assumed: glossy Duplo plastic under office lights, a reflection in about
            # 1 frame in 20.
            glare_probability=0.05,
            # Assumed: a USB camera exposes and transfers a frame in one to two frame
            # periods at 30 fps (33–67 ms) before the driver stamps and publishes it.
            frame_latency=0.05,
            # Assumed: the gripper jogged down until its fingertips touch the table,
            # judged by eye: ~1 mm.
            table_height_error=0.001,
            # Assumed: a box's rim found by eye between the open fingers: ~3 mm.
            box_position_error=0.003,
        ),
        "harsh": RealismProfile(
            name="harsh",
            # Assumed: a dim room: the sensor's gain up, noise about 3 % of full scale.
            image_noise_std=8.0,
            # Assumed: flickering light and a struggling auto-exposure, ±20 %.
            exposure_jitter=0.2,
            # Assumed: a camera knocked after it was measured, 5 mm and ~1.1° off.
            camera_mount_position_error=0.005,
            camera_mount_rotation_error=0.02,
            # Assumed: a robot not calibrated for months, ~8 mrad (≈ 5 mm at reach).
            joint_encoder_bias=0.008,
            # Assumed: worn series elastic springs, half the ideal stiffness.
            tracking_stiffness_scale=0.5,
            # Assumed: a model that misses 40 %: a robot rebuilt with other parts.
            feedforward_inertia_scale=0.6,
            # Assumed: one command in ten falsely reported failed, thesis §4.4's
            # "sometimes" on a bad day.
            false_trajectory_failure=0.10,
            false_gripper_failure=0.10,
            # Assumed: a sunny window beside the table, glare in 15 % of frames.
            glare_probability=0.15,
            # Assumed: a loaded robot computer streaming two cameras (the real robot
            # streams at most two at once): 150 ms to arrive, 5 % of frames lost and
            # 2 % resent stale.
            frame_latency=0.15,
            frame_drop_probability=0.05,
            frozen_frame_probability=0.02,
            # Assumed: the cell measured in a hurry: the table touched to ±3 mm, the
            # boxes placed on marks by hand to ±1 cm after they were measured.
            table_height_error=0.003,
            box_position_error=0.01,
        ),
    }
)


def realism_profile(name: str) -> RealismProfile:
    if name not in PROFILES:
        raise UnknownName("realism profile", name, list(PROFILES))
    return PROFILES[name]
