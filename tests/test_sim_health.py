"""Model health (after mujoco_menagerie's model_test): every shipped scenario steps for
a few simulated seconds under seeded random commands without a MuJoCo warning."""

import mujoco
import numpy as np
import pytest

from rapidbaxter.model import SIDES
from rapidbaxter.robot import JointTrajectory, SimRobot
from rapidbaxter.scenario import builtin_scenarios
from tests.helpers import one_piece_scenario


@pytest.mark.parametrize("name", builtin_scenarios())
def test_scenario_steps_under_random_commands_without_warnings(name):
    robot = SimRobot(name, seed=3)
    rng = np.random.default_rng(3)
    desc = robot.sim.desc
    for _ in range(3):
        handles = []
        for side in SIDES:
            arm = robot.arm(side)
            lo, hi = desc.limits(arm.joint_names)
            goal = np.clip(arm.joint_positions + rng.uniform(-0.3, 0.3, 7), lo, hi)
            traj = JointTrajectory.from_arrays(arm.joint_names, goal[None])  # untimed
            handles.append(arm.follow(traj))
            (arm.gripper.close if rng.random() < 0.5 else arm.gripper.open)()
        robot.head.set_pan(float(rng.uniform(-1, 1)))
        for h in handles:
            h.wait(timeout=5.0)
        robot.clock.sleep(0.5)
    warnings = {
        mujoco.mjtWarning(i).name: int(robot.sim.data.warning[i].number)
        for i in range(len(robot.sim.data.warning))
        if robot.sim.data.warning[i].number
    }
    assert warnings == {}
    assert robot.clock.now() > 3.0
    robot.close()


@pytest.mark.parametrize("pose", ["neutral", "untucked"])
def test_no_self_contact_at_rest_thanks_to_srdf_exclusions(pose):
    from rapidbaxter.sim.physics import Simulation

    sim = Simulation(one_piece_scenario(), realism="ideal", start_pose=pose)
    sim.step(250)
    assert [r for r in sim.audit.records if r.kind == "self"] == []
    assert [r for r in sim.audit.records if not r.allowed] == []
    sim.close()


def test_without_srdf_exclusions_the_robot_touches_itself():
    # The check above means something: with no exclusions the same model collides.
    from rapidbaxter.model import load_description
    from rapidbaxter.model.mujoco_robot import robot_spec

    spec = robot_spec(load_description())
    for ex in list(spec.excludes):
        spec.delete(ex)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert d.ncon > 0
