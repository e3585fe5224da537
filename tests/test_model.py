import xml.etree.ElementTree as ET

import numpy as np
import pytest

from rapidbaxter.errors import UnknownName
from rapidbaxter.model import Kinematics, load_description, named_pose
from rapidbaxter.sim.physics import Simulation
from tests.helpers import one_piece_scenario


@pytest.fixture(scope="module")
def desc():
    return load_description()


def test_arms_have_seven_joints_with_the_urdf_limits(desc):
    urdf = ET.parse(desc.urdf_path).getroot()
    limits = {
        j.attrib["name"]: j.find("limit").attrib
        for j in urdf.findall("joint")
        if j.find("limit") is not None
    }
    names = set()
    for side in ("left", "right"):
        arm = desc.arm(side)
        assert len(arm.joints) == 7
        names |= set(arm.joints)
        lo, hi = desc.limits(arm.joints)
        v = desc.velocity_limits(arm.joints)
        for k, j in enumerate(arm.joints):
            assert lo[k] == float(limits[j]["lower"]) and hi[k] == float(limits[j]["upper"])
            assert v[k] == float(limits[j]["velocity"])
    assert len(names) == 14
    # DESIGN.md: 1.5 rad/s for s0–e1, 4.0 rad/s for w0–w2.
    assert list(desc.velocity_limits(desc.arm("left").joints)) == [1.5] * 4 + [4.0] * 3


def test_description_names_cameras_gripper_head_and_screen(desc):
    for cam in ("head_camera", "left_hand_camera", "right_hand_camera"):
        assert desc.camera_link(cam) in desc.links
    g = desc.arm("left").gripper
    assert g.opening_range == (0.0, 0.020833)
    assert desc.joints[g.finger_joints[1]].mimic == (g.finger_joints[0], -1.0)
    assert desc.head_pan == "head_pan" and desc.screen_link == "display"
    with pytest.raises(UnknownName, match="valid arms are: left, right"):
        desc.arm("middle")


def test_srdf_disabled_pairs_and_named_poses(desc):
    assert len(desc.disabled_collisions) > 350  # DESIGN.md: about 400
    assert desc.is_collision_disabled("left_upper_shoulder", "left_lower_shoulder") or any(
        "left_upper_shoulder" in p for p in desc.disabled_collisions
    )
    assert named_pose(desc, "neutral", "left") == (0.0,) * 7
    assert named_pose(desc, "ready", "right") == named_pose(desc, "untucked", "right")
    with pytest.raises(UnknownName, match="untucked"):
        named_pose(desc, "dance", "left")


def test_pinocchio_and_mujoco_agree_on_the_gripper_frame(desc):
    sim = Simulation(one_piece_scenario(), realism="ideal")
    kin = Kinematics(desc)
    for side in ("left", "right"):
        arm = desc.arm(side)
        q = dict(zip(arm.joints, sim.arm_positions(side), strict=True))
        p_pin = kin.frame_pose(arm.ee_link, q)
        p_mj = sim.body_pose(arm.ee_link)
        assert np.allclose(p_pin.position, p_mj.position, atol=1e-6)
        assert np.allclose(p_pin.rotation, p_mj.rotation, atol=1e-6)
        # Untucked: the grippers point straight down over the table.
        assert p_pin.rotation[2, 2] < -0.99
    sim.close()
