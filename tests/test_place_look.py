"""A piece put down beside another whose estimate blocks the way down: the hand looks
at the neighbour from above the spot, and the way down is checked with what it sees."""

import numpy as np
import pytest

from rapidbaxter.errors import PlanningFailed
from rapidbaxter.geometry import Pose, rz
from rapidbaxter.manipulation import pick, place
from rapidbaxter.motion import Box, SearchArea, WorldObject
from rapidbaxter.motion.search import BlindSearch
from rapidbaxter.robot import SimRobot
from rapidbaxter.scenario.files import scenario_from_dict
from rapidbaxter.tasks import open_cell
from rapidbaxter.workpieces import DUPLO_SIZE


@pytest.mark.slow
def test_a_neighbour_estimated_in_the_way_is_looked_at_before_the_piece_goes_down():
    scenario = scenario_from_dict(
        {
            "name": "beside",
            "arms": ["left"],
            "realism": "ideal",
            "pieces": [
                {"color": "red", "x": -0.10, "y": 0.20, "yaw": float(np.pi / 2)},
                {"color": "yellow", "x": 0.12, "y": 0.05, "yaw": 0.0},
            ],
        }
    )
    robot = SimRobot(scenario, seed=0)
    cell = open_cell(robot, sides=["left"])
    try:
        group, perception, scene = cell.ctx.moves["left"], cell.perception, cell.scene
        t = scenario.table
        area = SearchArea(Pose(np.array([t.center_x - 0.3, -0.05, t.top_z])), 0.6, 0.35)
        BlindSearch([group]).start(area, looked=perception.looked).wait(timeout=60)
        by_colour = {o.colour: o for o in perception.world.objects()}
        red, yellow = by_colour["red"], by_colour["yellow"]
        pick(group, yellow, perception=perception)
        # The spot: 8.8 cm along the red piece's long side (as the strip's slots are),
        # the yellow piece turned the same way — 2.4 cm between them.
        spot = red.position + np.array([0.088, 0.0, 0.0])
        spot[2] = t.top_z + DUPLO_SIZE[2] / 2
        where = lambda _: Pose.from_rotation(spot, rz(-np.pi / 2))  # noqa: E731
        # As after far views: the red piece's estimate 1.5 cm nearer the spot than it is.
        off = Pose(red.position + [0.015, 0.0, 0.0], red.pose.quaternion)
        scene.add(WorldObject(red.name, Box(red.size), off))
        with pytest.raises(PlanningFailed, match="no way to put the yellow piece down"):
            place(group, yellow, where)  # without perception: nothing to look with
        assert robot.left.gripper.is_gripping  # still held, nothing moved
        place(group, yellow, where, perception)
        assert cell.timeline.totals()["place_look"] > 0
        names = {m: n for n, m in robot.sim.layout.piece_markers.items()}
        lies = robot.sim.piece_poses()[names[yellow.marker_id]].position
        assert np.linalg.norm(lies[:2] - spot[:2]) < 0.01
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
        assert robot.sim.audit.disturbances == []

        # Checked clear, but blocked on arrival (a neighbour's estimate moved meanwhile,
        # from frames seen on the way): it looks from there, once, and goes down.
        robot.clock.sleep(1.0)  # the hand, still above it, sees where it lies
        yellow = perception.world.get(yellow.marker_id)
        pick(group, yellow, perception=perception)
        spot2 = red.position - np.array([0.088, 0.0, 0.0])
        spot2[2] = spot[2]
        looked = cell.timeline.totals()["place_look"]
        plan_cartesian = group.plan_cartesian

        def blocked_until_looked(waypoints, start=None, **kwargs):
            descent = start is None and "min_fraction" not in kwargs
            if descent and cell.timeline.totals()["place_look"] == looked:
                raise PlanningFailed("left arm: the straight line down is blocked (test)")
            return plan_cartesian(waypoints, start=start, **kwargs)

        group.plan_cartesian = blocked_until_looked
        place(group, yellow, lambda _: Pose.from_rotation(spot2, rz(-np.pi / 2)), perception)
        assert cell.timeline.totals()["place_look"] > looked
        lies = robot.sim.piece_poses()[names[yellow.marker_id]].position
        # Grasped from a glance (no focus), so held less exactly than the first time.
        assert np.linalg.norm(lies[:2] - spot2[:2]) < 0.02
        assert lies[2] < t.top_z + DUPLO_SIZE[2]  # on the table, not on the red piece
        assert [r for r in robot.sim.audit.records if not r.allowed] == []
    finally:
        cell.close()
        robot.close()
