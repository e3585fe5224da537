"""The layout families: seeded, valid, and each what its name says."""

import math

import numpy as np
import pytest

from rapidbaxter.errors import ScenarioError
from rapidbaxter.scenario import LAYOUTS, load_scenario, reachable_by, scenario_from_dict
from rapidbaxter.scenario.checks import piece_rect, rects_overlap
from rapidbaxter.scenario.layout import (
    CENTRE_BAND,
    CROWDED_GAP,
    CROWDED_MAX,
    EDGE_STEP,
    FINGER_REACH,
    FINGER_ROOM,
    _blocks,
    _deadlocked,
)
from rapidbaxter.scenario.parts import PieceSpec
from rapidbaxter.workpieces import DUPLO_SIZE

SEEDS = range(4)


def _pieces(demo, layout, seed):
    return load_scenario(demo, seed=seed, layout=layout).pieces  # validated as it loads


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("demo", ["rainbow", "boxes", "dual"])
def test_every_family_places_a_valid_seeded_scenario(demo, layout):
    a, b = _pieces(demo, layout, 7), _pieces(demo, layout, 7)
    assert a == b
    assert a != _pieces(demo, layout, 8)


def test_random_is_the_scenarios_own_placement():
    assert _pieces("boxes", "random", 3) == _pieces("boxes", None, 3)


def _nearest(pieces):
    return [min(math.hypot(p.x - q.x, p.y - q.y) for q in pieces if q is not p) for p in pieces]


def test_crowded_packs_up_to_twelve_pieces_close_but_takeable_in_some_order():
    counts, nearest = [], []
    for seed in SEEDS:
        pieces = _pieces("boxes", "crowded", seed)
        counts.append(len(pieces))
        for p in pieces:
            others = [q for q in pieces if q is not p]
            assert not any(rects_overlap(piece_rect(p), piece_rect(q), CROWDED_GAP - 1e-6)
                           for q in others)  # fmt: skip
        nearest += _nearest(pieces)
        assert not _deadlocked(pieces)
    assert all(6 <= n <= CROWDED_MAX for n in counts) and max(counts) > 6
    spread = [d for seed in SEEDS for d in _nearest(_pieces("boxes", "random", seed))]
    assert np.median(nearest) < 0.08 < 0.6 * np.median(spread)


def test_two_pieces_side_by_side_block_each_other_both_ways():
    a, b = PieceSpec("red", 0.0, 0.0), PieceSpec("red", 0.045, 0.0)  # 1.3 cm apart, parallel
    assert _blocks(a, b) and _blocks(b, a) and _deadlocked([a, b])
    c = PieceSpec("red", 0.0, 0.075, math.pi / 2)  # end to end: the fingers are free
    assert not _deadlocked([a, c])


def test_the_finger_room_is_what_the_open_fingers_take_beside_a_piece():
    """The open fingers' collision geometry (the URDF's, which the simulator collides),
    centred on a piece from above, reaches FINGER_REACH beyond its long sides; the room
    the layout keeps free there is more (until 3949b70 it was 25 mm: less than the
    fingers, so pieces called takeable in turn were not)."""
    from rapidbaxter.geometry import Pose
    from rapidbaxter.model import load_description, named_pose
    from rapidbaxter.model.reach import top_down_rotation
    from rapidbaxter.motion import ArmIK, Box, PlanningScene, WorldObject

    desc = load_description()
    scene = PlanningScene(padding=0.0)
    ik = ArmIK("left")
    q = ik.solve(Pose.from_rotation(np.array([0.6, 0.3, -0.12]), top_down_rotation(0.0)),
                 np.array(named_pose(desc, "untucked", "left")))  # fmt: skip
    scene.set_arm("left", q, gripper_opening=desc.arms["left"].gripper.opening_range[1])
    ee = scene.ee_pose("left")
    across = ee.rotation[:, 1]  # the closing axis
    half = DUPLO_SIZE[0] / 2  # the held piece's half width across the fingers

    def free_beyond(gap):
        """Whether a neighbour ``gap`` beyond the held piece's long side is clear."""
        if "n" in scene.objects():
            scene.remove("n")
        d = half + gap + DUPLO_SIZE[0] / 2
        scene.add(WorldObject("n", Box((DUPLO_SIZE[1], DUPLO_SIZE[0], DUPLO_SIZE[2])),
                              Pose(ee.position + across * d)))  # fmt: skip
        return scene.is_free("left", q)

    reach = next(g for g in np.arange(0.0, 0.05, 0.0005) if free_beyond(g))
    assert FINGER_REACH - 0.001 <= reach <= FINGER_REACH + 0.0005
    assert reach < FINGER_ROOM
    a, b = PieceSpec("red", 0.0, 0.0), PieceSpec("red", DUPLO_SIZE[0] + 0.03, 0.0)
    assert _deadlocked([a, b])  # 3 cm apart side by side: each in the other's fingers


def test_cross_puts_most_pieces_on_the_side_away_from_their_box():
    boxes_y = {b.color: b.y for b in load_scenario("dual").boxes}
    away = total = 0
    for seed in SEEDS:
        for p in _pieces("dual", "cross", seed):
            total += 1
            away += p.y * boxes_y[p.color] < 0
    assert away / total >= 0.65  # 80 % asked; the rest anywhere


def test_centre_pieces_lie_around_the_middle_line():
    for seed in SEEDS:
        assert all(abs(p.y) <= CENTRE_BAND for p in _pieces("dual", "centre", seed))


def test_edge_pieces_lie_at_the_reach_boundary():
    s = load_scenario("boxes")
    t = s.table
    for seed in SEEDS:
        for p in _pieces("boxes", "edge", seed):
            bx, by = t.center_x + p.x, p.y
            r = math.hypot(bx, by)
            x, y = bx * (r + EDGE_STEP) / r - t.center_x, by * (r + EDGE_STEP) / r
            margin = math.hypot(*DUPLO_SIZE[:2]) / 2  # the whole piece on the area
            inside = abs(x) <= t.work_area[0] / 2 - margin and abs(y) <= t.work_area[1] / 2 - margin
            assert not inside or not reachable_by(t, x, y, p.yaw, s.arms)


def test_rotated_pieces_turn_all_the_way_round():
    yaws = [p.yaw for seed in SEEDS for p in _pieces("rainbow", "rotated", seed)]
    assert max(abs(y) for y in yaws) > math.pi / 2 + 0.3
    random = [p.yaw for seed in SEEDS for p in _pieces("rainbow", "random", seed)]
    assert max(abs(y) for y in random) <= math.pi / 2


def test_a_layout_in_a_scenario_file_and_bad_layouts_are_named():
    data = {"pieces": {"random": {"count": 5, "layout": "centre", "seed": 1}}}
    assert all(abs(p.y) <= CENTRE_BAND for p in scenario_from_dict(data).pieces)
    with pytest.raises(ScenarioError, match=r"pieces\.random\.layout.*crowded"):
        scenario_from_dict({"pieces": {"random": {"count": 2, "layout": "heap"}}})
    with pytest.raises(ScenarioError, match="places its pieces by hand"):
        scenario_from_dict({"pieces": [{"color": "red", "x": 0, "y": 0}]}, layout="crowded")
