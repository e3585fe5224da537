"""IK: round trips through FK, limits, the tool axis options, typed failures."""

import numpy as np
import pytest

from rapidbaxter.errors import ConfigurationError, NoIKSolution
from rapidbaxter.geometry import Pose
from rapidbaxter.model import load_description, named_pose
from rapidbaxter.model.reach import top_down_rotation
from rapidbaxter.motion import ArmIK, IKOptions


@pytest.fixture(scope="module", params=["left", "right"])
def ik(request):
    return ArmIK(request.param)


def _rotation_error(a, b):
    return float(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1)))


def test_round_trips_fk_within_tolerance_and_limits(ik):
    rng = np.random.default_rng(3)
    seed = np.array(named_pose(load_description(), "untucked", ik.side))
    for _ in range(60):
        target = ik.fk(rng.uniform(ik.lower, ik.upper))
        q = ik.solve(target, seed, rng=rng)
        got = ik.fk(q)
        assert np.linalg.norm(got.position - target.position) < 1e-3
        assert _rotation_error(got.rotation, target.rotation) < 0.01
        assert np.all(q >= ik.lower) and np.all(q <= ik.upper)


def test_solution_nearest_the_seed(ik):
    q0 = np.array(named_pose(load_description(), "untucked", ik.side))
    target = ik.fk(q0 + 0.05)
    q = ik.solve(target, q0)
    assert np.max(np.abs(q - (q0 + 0.05))) < 0.05  # the nearby solution, not another branch


def test_tool_axis_options(ik):
    y = 0.3 if ik.side == "left" else -0.3
    position = np.array([0.6, y, -0.1])
    seed = np.array(named_pose(load_description(), "untucked", ik.side))
    base = Pose.from_rotation(position, top_down_rotation(0.4))
    q_fixed = ik.solve(base, seed)
    assert _rotation_error(ik.fk(q_fixed).rotation, base.rotation) < 0.01

    # Half turn: either the pose or the pose turned by pi about the tool axis.
    turned = Pose.from_rotation(position, top_down_rotation(0.4 + np.pi))
    q_half = ik.solve(turned, seed, IKOptions(tool_axis="half_turn"))
    R = ik.fk(q_half).rotation
    assert min(_rotation_error(R, base.rotation), _rotation_error(R, turned.rotation)) < 0.01

    # Free: only the tool axis direction and the position count.
    q_free = ik.solve(
        Pose.from_rotation(position, top_down_rotation(2.0)), seed, IKOptions(tool_axis="free")
    )
    got = ik.fk(q_free)
    assert np.linalg.norm(got.position - position) < 1e-3
    assert got.rotation[:, 2] @ np.array([0, 0, -1.0]) > np.cos(0.01)


def test_unreachable_pose_names_the_arm_and_pose(ik):
    far = Pose.from_rotation(np.array([2.5, 0.0, 0.0]), np.eye(3))
    with pytest.raises(NoIKSolution, match=rf"{ik.side} arm to position \(2.500, 0.000, 0.000\)"):
        ik.solve(far, options=IKOptions(time_budget=0.01))


def test_nan_input_is_rejected(ik):
    with pytest.raises(ConfigurationError, match="finite"):
        ik.solve(Pose(np.array([np.nan, 0, 0])))
    with pytest.raises(ConfigurationError, match="7 finite values"):
        ik.solve(Pose(np.array([0.5, 0, 0])), seed=np.zeros(6))
    with pytest.raises(ConfigurationError, match="tool_axis"):
        IKOptions(tool_axis="sideways")  # type: ignore[arg-type]
