"""The two layouts of the campaigns issue that a fair's visitors make and the demos
failed on: a piece too close to its neighbour, and a border with no room for a
hand-over. End to end on the simulated Baxter (realistic profile)."""

import json

import pytest
import yaml

from rapidbaxter.demos import DemoOptions, run_demo

BOXES = [
    {"color": "red", "x": -0.18, "y": -0.40},
    {"color": "yellow", "x": -0.06, "y": -0.40},
    {"color": "green", "x": 0.06, "y": -0.40},
    {"color": "blue", "x": 0.18, "y": -0.40},
]


def _events(result):
    return [json.loads(line) for line in open(result.files["events"])]


@pytest.mark.slow
def test_a_piece_crowded_by_its_neighbour_is_taken_once_the_neighbour_is_gone(tmp_path):
    # The red piece lies 1.2 cm from the blue one's end, across its short side, where
    # the closing fingers go; it is the nearer the robot. Until 3949b70 it was chosen
    # first, found no grasp and was left for later (a failed attempt); now the blue one,
    # with room beside it, is taken first, and the red one after it.
    scenario = {
        "name": "crowded_pair", "arms": ["right"], "realism": "realistic", "boxes": BOXES,
        "pieces": [{"color": "red", "x": 0.0, "y": -0.15, "yaw": 0.0},
                   {"color": "blue", "x": 0.06, "y": -0.15, "yaw": 1.5708}],
    }  # fmt: skip
    path = tmp_path / "crowded_pair.yaml"
    path.write_text(yaml.safe_dump(scenario))
    result = run_demo(DemoOptions("boxes", scenario=path, seed=0, video=None, out=tmp_path / "run"))
    events = _events(result)
    kinds = [(e["kind"], e.get("colour"), e.get("result")) for e in events
             if e["kind"] in ("defer", "skip", "grasp", "place")]  # fmt: skip
    assert kinds == [
        ("grasp", "blue", "success"), ("place", "blue", "success"),
        ("grasp", "red", "success"), ("place", "red", "success"),
    ]  # fmt: skip
    assert result.outcome == "success" and result.pieces_sorted == 2, result.unsorted
    assert result.disallowed_contacts == 0 and result.disturbed_pieces == 0


@pytest.mark.slow
def test_a_hand_over_finds_room_when_the_border_is_taken(tmp_path):
    # Posts stand along the middle line, where hand-overs go down: the red piece on the
    # right arm's side must go to the left arm somewhere else.
    boxes = [{"color": "red", "x": -0.08, "y": 0.40}, {"color": "green", "x": -0.08, "y": -0.40}]
    scenario = {
        "name": "full_border", "arms": ["left", "right"], "realism": "realistic",
        "boxes": boxes,
        "pieces": [{"color": "red", "x": 0.02, "y": -0.16, "yaw": 0.3}],
        "obstacles": [{"x": x, "y": 0.0, "size": [0.02, 0.02, 0.10]}
                      for x in (-0.04, 0.02, 0.08, 0.14)],
    }  # fmt: skip
    path = tmp_path / "full_border.yaml"
    path.write_text(yaml.safe_dump(scenario))
    result = run_demo(DemoOptions("dual", scenario=path, seed=0, video=None, out=tmp_path / "run"))
    places = [e for e in _events(result) if e["kind"] == "place"]
    hand_over = places[0]
    assert (hand_over["arm"], hand_over["result"], hand_over["final"]) == (
        "right",
        "success",
        False,
    )
    assert hand_over["at"][1] > 0.05  # off the posted border, into the left arm's side
    assert places[-1]["arm"] == "left" and places[-1]["final"]
    assert result.outcome == "success" and result.pieces_sorted == 1, result.unsorted
    assert result.disallowed_contacts == 0 and result.disturbed_pieces == 0


@pytest.mark.slow
def test_a_hand_over_in_turn_goes_down_clear_of_a_piece_no_camera_had_seen(tmp_path):
    # Bench dual seed 0's two pieces by the border (in turn, at b37e4d7): the red one on
    # the right arm's side goes to the left arm's box, the green one lies by the border
    # where the red one would go down. The search stopped at the red piece; until the
    # arm looked over the hand-over spots first, the red one went down 5 cm from the
    # green one, pushed it 5.5 mm, and each then stood where the other's fingers go.
    boxes = [{"color": "red", "x": -0.08, "y": 0.40}, {"color": "green", "x": -0.08, "y": -0.40}]
    scenario = {
        "name": "unseen_by_the_border", "arms": ["left", "right"], "realism": "realistic",
        "boxes": boxes,
        "pieces": [{"color": "red", "x": 0.072, "y": -0.122, "yaw": -1.442},
                   {"color": "green", "x": 0.117, "y": 0.013, "yaw": -0.596}],
    }  # fmt: skip
    path = tmp_path / "unseen_by_the_border.yaml"
    path.write_text(yaml.safe_dump(scenario))
    result = run_demo(DemoOptions("dual", scenario=path, seed=0, video=None, out=tmp_path / "run"))
    events = _events(result)
    grasps = [(e["colour"], e["result"]) for e in events if e["kind"] == "grasp"]
    assert all(r == "success" for _, r in grasps), grasps
    assert result.outcome == "success" and result.pieces_sorted == 2, result.unsorted
    assert result.disallowed_contacts == 0 and result.disturbed_pieces == 0
