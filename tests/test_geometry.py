"""The rotation helpers every layer uses, checked against SciPy's rotations."""

import numpy as np
from scipy.spatial.transform import Rotation

from rapidbaxter.geometry import Pose, rpy_to_matrix, rz, yaw_of


def test_rz_is_scipys_turn_about_z_and_yaw_of_undoes_it():
    for yaw in np.linspace(-3.0, 3.0, 13):
        assert np.allclose(rz(yaw), Rotation.from_euler("z", yaw).as_matrix())
        assert np.isclose(yaw_of(rz(yaw)), yaw)
    assert np.isclose(yaw_of(rz(3.5)), 3.5 - 2 * np.pi)  # wrapped into (-π, π]


def test_yaw_of_a_tilted_pose_is_the_heading_of_its_x_axis():
    R = Rotation.from_euler("ZYX", [0.7, 0.2, -0.1]).as_matrix()
    pose = Pose.from_rotation(np.zeros(3), R)
    assert np.isclose(yaw_of(pose), 0.7)
    assert np.isclose(yaw_of(pose), np.arctan2(R[1, 0], R[0, 0]))


def test_urdf_rpy_is_fixed_axis_x_then_y_then_z():
    r, p, y = 0.3, -0.4, 1.2
    assert np.allclose(rpy_to_matrix(r, p, y), Rotation.from_euler("xyz", [r, p, y]).as_matrix())
