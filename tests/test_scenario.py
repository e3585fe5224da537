import dataclasses
from pathlib import Path

import numpy as np
import pytest

from rapidbaxter.errors import ScenarioError
from rapidbaxter.scenario import (
    builtin_scenarios,
    load_scenario,
    reachable_by,
    scenario_from_dict,
)


def test_shipped_scenarios_load():
    assert {"rainbow", "boxes", "dual"} <= set(builtin_scenarios())
    rainbow = load_scenario("rainbow")
    assert len(rainbow.pieces) == 6 and rainbow.strip is not None and rainbow.arms == ("left",)
    assert len(load_scenario("boxes").boxes) == 4
    markers = [p.marker for p in load_scenario("dual").pieces]
    assert len(set(markers)) == len(markers)


def test_random_pieces_are_seeded_reachable_and_apart():
    a = load_scenario("rainbow", seed=5)
    b = load_scenario("rainbow", seed=5)
    c = load_scenario("rainbow", seed=6)
    assert a.pieces == b.pieces and a.pieces != c.pieces
    for s in (a, c, load_scenario("dual", seed=11)):
        for p in s.pieces:
            assert reachable_by(s.table, p.x, p.y, p.yaw, s.arms)


def test_every_point_of_the_work_area_reachable_by_one_arm_or_refused():
    # The far corners of the 60 × 60 cm area lie beyond Baxter's reach from above
    # (x > 0.8 m): a piece there is refused with a message, not spawned.
    with pytest.raises(ScenarioError, match=r"pieces\[0\]': no arm of \['left'\]"):
        scenario_from_dict({"arms": ["left"], "pieces": [{"color": "red", "x": 0.25, "y": -0.25}]})


def _bad(**kw):
    base = {"arms": ["left", "right"], "pieces": [{"color": "red", "x": 0.0, "y": 0.0}]}
    base.update(kw)
    return base


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (
            _bad(pieces=[{"color": "pink", "x": 0, "y": 0}]),
            r"pieces\[0\]\.color.*unknown colour 'pink'.*red",
        ),
        (
            _bad(
                pieces=[{"color": "red", "x": 0, "y": 0}, {"color": "blue", "x": 0.01, "y": 0.02}]
            ),
            r"pieces\[1\].*overlaps pieces\[0\]",
        ),
        (
            _bad(pieces=[{"color": "red", "x": 0.5, "y": 0}]),
            r"pieces\[0\].*off the 0.60 × 0.60 m working area",
        ),
        (
            _bad(
                pieces=[
                    {"color": "red", "x": 0, "y": 0, "marker": 3},
                    {"color": "red", "x": 0.1, "y": 0, "marker": 3},
                ]
            ),
            r"pieces\[1\]\.marker.*already used by pieces\[0\]",
        ),
        (_bad(pieces=[{"color": "red", "x": 0, "y": 0, "marker": 25}]), r"does not encode 'red'"),
        (_bad(pieces=[{"color": "red", "x": "left", "y": 0}]), r"pieces\[0\]\.x.*expected float"),
        (
            _bad(pieces=[{"color": "red", "x": 0, "y": 0, "colour": "x"}]),
            r"pieces\[0\]\.colour.*unknown field",
        ),
        (_bad(realism="perfect"), r"realism.*ideal, realistic, harsh"),
        (_bad(arms=["middle"]), r"arms\[0\]"),
        (_bad(boxes=[{"color": "red", "x": 0.0, "y": 0.0}]), r"boxes\[0\].*overlaps pieces\[0\]"),
        (_bad(boxes=[{"color": "red", "x": 0.0, "y": 0.9}]), r"boxes\[0\].*off the table"),
        ({"pieces": {"random": {"count": 80}}}, r"pieces.random.count"),
        ({"tabel": {}}, r"'tabel'.*unknown field"),
        (
            _bad(pieces=[{"color": "red", "x": 0, "y": 0, "marker": True}]),
            r"pieces\[0\]\.marker.*expected int",
        ),
        (_bad(pieces=[{"color": "red", "x": 0}]), r"'pieces\[0\]\.y'.*missing field"),
        ({"table": 3}, r"'table'.*expected a mapping, got int"),
        ({"boxes": [3]}, r"'boxes\[0\]'.*expected a mapping, got int"),
        (
            {"pieces": {"random": {"count": 2}, "extra": 1}},
            r"'pieces.extra'.*unknown field.*random, fixed",
        ),
        (
            _bad(boxes=[{"color": "red", "x": 0, "y": 0.3, "size": [1, 2]}]),
            r"boxes\[0\]\.size.*expected tuple\[float, float, float\]",
        ),
        ({"arms": "left"}, r"'arms'.*expected tuple\[str, \.\.\.\], got 'left'"),
        (_bad(strip={"x_from": -0.2, "x_to": 0.2}), r"strip.*too short.*8.5 cm"),
        (
            _bad(arms=["left"], strip={"x_from": -0.30, "x_to": 0.30}),
            r"strip.*no arm of \['left'\] reaches the red slot at x=-0.250",
        ),
    ],
)
def test_malformed_scenarios_name_the_field(data, match):
    with pytest.raises(ScenarioError, match=match):
        scenario_from_dict(data)


def test_yaml_errors(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("pieces: [ {color: red, x: 0, y: 0\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)
    with pytest.raises(
        ScenarioError, match="shipped ones: boxes, cluttered, dual, perception, rainbow"
    ):
        load_scenario("nope")
    ok = tmp_path / "ok.yaml"
    ok.write_text("arms: [right]\npieces:\n  - {color: blue, x: 0.0, y: -0.1, yaw: 0.5}\n")
    s = load_scenario(ok)
    assert s.name == "ok" and s.pieces[0].marker == 40
    assert dataclasses.replace(s, name="x").name == "x"


@pytest.mark.parametrize("name", builtin_scenarios())
def test_the_fixed_objects_are_the_simulators_without_building_one(name):
    from rapidbaxter.scenario.fixed import fixed_objects
    from rapidbaxter.sim import Simulation

    scenario = load_scenario(name)
    ours = fixed_objects(scenario)
    sim = Simulation(scenario, realism="ideal")
    try:
        built = sim.fixed_boxes()
        told = sim.told_boxes()
    finally:
        sim.close()
    assert [o.name for o in ours] == [n for n, _, _ in built]
    for o, (_, size, pose), (_, _, told_pose) in zip(ours, built, told, strict=True):
        assert np.allclose(o.size, size, atol=1e-12)
        assert np.allclose(o.pose.matrix(), pose.matrix(), atol=1e-9)
        assert np.allclose(o.pose.matrix(), told_pose.matrix(), atol=1e-9)
