"""Lesson 3 — perception. The hand cameras stream images; the perception service
finds the pieces' fiducial markers in them, filters the detections (the thesis's
rules) and keeps a world model of the pieces, which it also puts into the planning
scene. A blind search sweeps both cameras over the table's working area."""

import rapidbaxter as rb


def main(robot: rb.SimRobot | None = None) -> list[rb.PerceivedObject]:
    """Run the lesson; the pieces the robot believes lie on the table."""
    robot = robot or rb.SimRobot("rainbow", realism="realistic")
    table = robot.sim.scenario.table
    cell = rb.open_cell(robot)  # planning scene, perception, one move group per arm
    try:
        area = rb.table_area((table.center_x, 0.0, table.top_z), table.work_area)
        report = rb.BlindSearch(list(cell.ctx.moves.values())).run(area)
        print(f"the cameras saw {report.coverage:.0%} of the table")
        pieces = cell.perception.world.objects()
        for p in sorted(pieces, key=lambda p: p.marker_id):
            x, y, z = p.position
            print(f"{p.colour:>7} piece {p.marker_id:3d} at ({x:.3f}, {y:.3f}, {z:.3f}) m")
        return pieces
    finally:
        cell.close()


if __name__ == "__main__":
    main()
