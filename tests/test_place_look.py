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


@pytest.fixture
def holding():
    """The left hand holding a yellow piece, a red piece on the table, and the spot
    8.8 cm along the red piece's long side (as the strip's slots are), the yellow piece
    turned the same way: 2.4 cm between them."""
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
    group, perception = cell.ctx.moves["left"], cell.perception
    t = scenario.table
    area = SearchArea(Pose(np.array([t.center_x - 0.3, -0.05, t.top_z])), 0.6, 0.35)
    BlindSearch([group]).start(area, looked=perception.looked).wait(timeout=60)
    by_colour = {o.colour: o for o in perception.world.objects()}
    red, yellow = by_colour["red"], by_colour["yellow"]
    pick(group, yellow, perception=perception)
    spot = red.position + np.array([0.088, 0.0, 0.0])
    spot[2] = t.top_z + DUPLO_SIZE[2] / 2
    yield robot, cell, red, yellow, spot
    cell.close()
    robot.close()


def _lies_at(robot, piece, spot) -> None:
    names = {m: n for n, m in robot.sim.layout.piece_markers.items()}
    lies = robot.sim.piece_poses()[names[piece.marker_id]].position
    assert np.linalg.norm(lies[:2] - spot[:2]) < 0.01
    assert [r for r in robot.sim.audit.records if not r.allowed] == []
    assert robot.sim.audit.disturbances == []


@pytest.mark.slow
def test_a_neighbour_estimated_in_the_way_is_looked_at_before_the_piece_goes_down(holding):
    robot, cell, red, yellow, spot = holding
    group, perception = cell.ctx.moves["left"], cell.perception
    where = lambda _: Pose.from_rotation(spot, rz(-np.pi / 2))  # noqa: E731
    # As after far views: the red piece's estimate 1.5 cm nearer the spot than it is.
    off = Pose(red.position + [0.015, 0.0, 0.0], red.pose.quaternion)
    cell.scene.add(WorldObject(red.name, Box(red.size), off))
    with pytest.raises(PlanningFailed, match="no way to put the yellow piece down"):
        place(group, yellow, where)  # without perception: nothing to look with
    assert robot.left.gripper.is_gripping  # still held, nothing moved
    place(group, yellow, where, perception)
    assert cell.timeline.totals()["place_look"] > 0
    _lies_at(robot, yellow, spot)


@pytest.mark.slow
def test_a_way_down_blocked_on_arrival_is_looked_at_once_and_tried_again(holding):
    # Checked clear, but blocked on arrival (a neighbour's estimate moved meanwhile,
    # from frames seen on the way): it looks from there, once, and goes down.
    robot, cell, _, yellow, spot = holding
    group, perception = cell.ctx.moves["left"], cell.perception
    plan_cartesian = group.plan_cartesian

    def blocked_until_looked(waypoints, start=None, **kwargs):
        descent = start is None and "min_fraction" not in kwargs
        if descent and not cell.timeline.totals().get("place_look"):
            raise PlanningFailed("left arm: the straight line down is blocked (test)")
        return plan_cartesian(waypoints, start=start, **kwargs)

    group.plan_cartesian = blocked_until_looked
    place(group, yellow, lambda _: Pose.from_rotation(spot, rz(-np.pi / 2)), perception)
    assert cell.timeline.totals()["place_look"] > 0
    _lies_at(robot, yellow, spot)
