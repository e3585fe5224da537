"""Aiming across the fingers by what the hand camera saw of the pieces they held."""

from types import SimpleNamespace

import numpy as np
import pytest

from rapidbaxter.geometry import Pose, rz
from rapidbaxter.manipulation import AimAcross, Grasp
from rapidbaxter.manipulation.aim import LEARN
from rapidbaxter.model import camera_in_hand, load_description
from rapidbaxter.perception import PerceivedObject
from rapidbaxter.workpieces import DUPLO_SIZE

DESC = load_description()


class _Clock:
    def __init__(self) -> None:
        self.waits = 0

    def wait_until(self, predicate, timeout):
        self.waits += 1
        return predicate()


class _HandCamera:
    """Perception as seen by :class:`AimAcross`: each held piece seen ``across`` m
    along the end-effector's y axis (in the camera's optical frame), a piece on the
    table ``at`` (world)."""

    def __init__(self, side: str) -> None:
        self.in_hand = camera_in_hand(DESC, side)
        self.across: float | None = None
        self.at: np.ndarray | None = None  # where a piece on the table is seen (world)

    def seen_from(self, marker_id, camera, since):
        if self.across is None:
            return None
        return self.in_hand.inverse() @ Pose(np.array([0.001, self.across, -0.0075]))

    def sighting(self, marker_id, since, camera):
        return self.at


def _piece() -> PerceivedObject:
    return PerceivedObject(
        3, "piece_3", "red", DUPLO_SIZE, Pose(np.array([0.7, -0.3, 0.0])), 0.0, ""
    )


def test_grasps_move_across_the_fingers_by_the_median_of_what_held_pieces_showed():
    clock = _Clock()
    group = SimpleNamespace(side="right", robot=SimpleNamespace(clock=clock, description=DESC))
    camera = _HandCamera("right")
    aim = AimAcross()
    grasp = Grasp(Pose.from_rotation([0.7, -0.3, 0.01], rz(0.6) @ np.diag([1.0, -1.0, -1.0])))
    assert aim.offset("right") == 0.0 and aim.aimed(grasp, "right") is grasp

    assert aim.learn(group, _piece(), camera, since=1.0) is None  # no image came
    for across in (0.0030, 0.0034, 0.0250, 0.0028):  # 25 mm: a misread, not the camera
        camera.across = across
        seen = aim.learn(group, _piece(), camera, since=1.0)
        assert seen == (pytest.approx(across) if across < 0.02 else None)
    assert aim.views("right") == LEARN == 3 and aim.views("left") == 0
    assert aim.offset("right") == pytest.approx(0.0030)
    assert aim.offset("left") == 0.0  # each arm its own camera

    # The piece is truly 3 mm the other way from where this camera sees it.
    moved = aim.aimed(grasp, "right").pose.position - grasp.pose.position
    assert moved == pytest.approx(-0.0030 * grasp.pose.rotation[:, 1])
    assert aim.aimed(grasp, "right").pose.quaternion == pytest.approx(grasp.pose.quaternion)

    # Learnt: later grasps do not wait for a view of what they hold.
    waits = clock.waits
    assert aim.learn(group, _piece(), camera, since=2.0) is None
    assert clock.waits == waits


def test_the_piece_between_the_open_fingers_is_centred_by_where_it_is_seen_less_the_offset():
    clock = _Clock()
    group = SimpleNamespace(side="left", robot=SimpleNamespace(clock=clock, description=DESC))
    camera = _HandCamera("left")
    aim = AimAcross()
    grasp = Grasp(Pose.from_rotation([0.7, 0.3, 0.01], rz(-0.4) @ np.diag([1.0, -1.0, -1.0])))
    closing = grasp.pose.rotation[:, 1]
    camera.at = grasp.pose.position + 0.003 * closing  # seen 3 mm across the fingers
    assert aim.off_centre(group, _piece(), camera, 0.0, grasp) is None  # offset not learnt
    assert clock.waits == 0
    camera.across = -0.004
    aim.learn(group, _piece(), camera, since=0.0)  # a held piece seen 4 mm the other way
    # So the piece lies 7 mm across from the fingers' centre; along them it does not
    # matter (the fingers close across).
    camera.at = camera.at + 0.01 * grasp.pose.rotation[:, 0]
    assert aim.off_centre(group, _piece(), camera, 1.0, grasp) == pytest.approx(0.007)
    camera.at = None  # no image
    assert aim.off_centre(group, _piece(), camera, 2.0, grasp) is None
