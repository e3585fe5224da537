"""Realism profiles: how far the simulated Baxter departs from a perfect one.

A reliability figure measured on a perfect simulator means nothing, so the default
profile is ``realistic``. Every number states where it comes from. None of them is a
datasheet figure for Baxter — Rethink published none of these — so they are reasoned
orders of magnitude, chosen so that ``realistic`` is what a careful lab sees and
``harsh`` is a bad day.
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
            true joint angle, in rad (the controller tracks the reported angle).
        tracking_stiffness_scale: multiplies the joint position gains (Baxter's series
            elastic joints track less stiffly than a rigid servo).
        false_trajectory_failure: probability that a trajectory that finished is
            reported as failed (thesis §4.4: Baxter's controllers "sometimes return a
            failure even though the actual action is still possible").
        false_gripper_failure: the same for a gripper command.
        glare_probability: chance per camera frame of a specular glare: a saturated
            bright patch (20–90 px) somewhere in the image, which can wash out a marker.
    """

    name: str
    image_noise_std: float = 0.0
    exposure_jitter: float = 0.0
    camera_mount_position_error: float = 0.0
    camera_mount_rotation_error: float = 0.0
    joint_encoder_bias: float = 0.0
    tracking_stiffness_scale: float = 1.0
    false_trajectory_failure: float = 0.0
    false_gripper_failure: float = 0.0
    glare_probability: float = 0.0


PROFILES = MappingProxyType(
    {
        "ideal": RealismProfile(name="ideal"),
        # Reasoning for `realistic`: a webcam-class sensor in office light shows ~3 grey
        # levels of noise and ~8 % frame-to-frame exposure drift; a hand-measured camera
        # mount is good to ~2 mm and ~0.6°; Baxter's joint calibration drifts by a few
        # mrad (≈2 mm at the gripper); 3 % of commands falsely reporting failure matches
        # "sometimes" in thesis §4.4 without dominating a 10-grasp benchmark.
        "realistic": RealismProfile(
            name="realistic",
            image_noise_std=3.0,
            exposure_jitter=0.08,
            camera_mount_position_error=0.002,
            camera_mount_rotation_error=0.01,
            joint_encoder_bias=0.003,
            tracking_stiffness_scale=0.7,
            false_trajectory_failure=0.03,
            false_gripper_failure=0.03,
            # Glossy plastic under office lights: a reflection in about 1 frame in 20.
            glare_probability=0.05,
        ),
        # `harsh`: a dim room, a knocked camera, an uncalibrated robot, flaky controllers.
        "harsh": RealismProfile(
            name="harsh",
            image_noise_std=8.0,
            exposure_jitter=0.2,
            camera_mount_position_error=0.005,
            camera_mount_rotation_error=0.02,
            joint_encoder_bias=0.008,
            tracking_stiffness_scale=0.5,
            false_trajectory_failure=0.10,
            false_gripper_failure=0.10,
            glare_probability=0.15,
        ),
    }
)


def realism_profile(name: str) -> RealismProfile:
    if name not in PROFILES:
        raise UnknownName("realism profile", name, list(PROFILES))
    return PROFILES[name]
