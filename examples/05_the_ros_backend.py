"""Lesson 5 — the ROS backend. The same code drives Baxter through ROS 1: here a
machine moves the right arm on the simulator served as a ROS Baxter (``rapidbaxter
sim-server``, started for the lesson) on the ROS master of ``ROS_MASTER_URI``, or on
one started for the lesson. With a real Baxter, leave out the sim-server and point
``ROS_MASTER_URI`` at the robot. Needs ROS 1 (``apt-get install python3-rospy
ros-core``; see the README)."""

import rapidbaxter as rb


class Reach(rb.TaskState):
    """Above the table and back: a planned move, and its report from the robot."""

    def handle(self, ctx: rb.TaskContext) -> str:
        right = ctx.moves["right"]
        above = rb.Pose.from_rotation([0.60, -0.25, 0.0], rb.top_down_rotation(0.0))
        report = right.execute(right.plan_to_pose(above))
        ctx.face.show(rb.Faces.HAPPY, f"There, within {report.final_error:.3f} rad")
        right.move_to_named("untucked")
        return rb.SUCCESS


def main() -> str:
    with rb.ensure_master(), rb.SimServerProcess("rainbow"):
        robot = rb.RosRobot("rainbow")  # the scenario says where the table and boxes are
        try:
            scene = rb.PlanningScene()
            scene.add_workcell(robot.workcell)
            ctx = rb.TaskContext(robot, moves={"right": rb.MoveGroup(robot, "right", scene)})
            builder = rb.StateMachineBuilder("reach")
            builder.add("reach", Reach(), success="success", failure="failure")
            return builder.initial("reach").build().run(ctx)
        finally:
            robot.close()


if __name__ == "__main__":
    print(main())
