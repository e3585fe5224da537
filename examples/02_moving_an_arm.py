"""Lesson 2 — moving an arm. A move group plans collision-free motions for one arm
around what the planning scene holds (here the workcell: table, boxes, strip), times
them within Baxter's limits and runs them: a planned move above the table, a
straight line down and back up, the gripper closed and opened, the arm home again."""

import numpy as np

import rapidbaxter as rb


def main(robot: rb.Robot | None = None) -> float:
    """Run the lesson; how far (m) the gripper ended from the point it was sent to."""
    robot = robot or rb.SimRobot("rainbow", realism="ideal")
    scene = rb.PlanningScene()
    scene.add_workcell(robot.workcell)  # the fixed objects the plans keep clear of
    right = rb.MoveGroup(robot, "right", scene)
    above = rb.Pose.from_rotation([0.60, -0.25, 0.0], rb.top_down_rotation(0.0))
    right.execute(right.plan_to_pose(above))  # planned (OMPL), timed (TOPP-RA), run
    down = rb.Pose(above.position - [0.0, 0.0, 0.12], above.quaternion)
    right.execute(right.plan_cartesian([down]))  # a straight line, the hand kept level
    off = float(np.linalg.norm(right.end_effector_pose().position - down.position))
    right.arm.gripper.close().wait(timeout=3.0)
    right.arm.gripper.open().wait(timeout=3.0)
    right.execute(right.plan_cartesian([above]))
    right.move_to_named("untucked")  # a named pose from the robot's description
    return off


if __name__ == "__main__":
    print(f"the gripper reached its point within {main() * 1000:.1f} mm")
