"""The demos end to end on the simulated robot (short seeded episodes), and the
command line's errors."""

import itertools
import json
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import pytest

from rapidbaxter.demos import DEMOS, DemoOptions, run_demo
from rapidbaxter.errors import ConfigurationError, UnknownName

# A short dual episode: a piece on each arm's side, one of them on the side away from its
# box (handed over).
DUAL_SEED, DUAL_PIECES = 0, 2


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,pieces,seed", [("rainbow", 2, 2), ("boxes", 2, 2), ("dual", DUAL_PIECES, DUAL_SEED)]
)
def test_a_demo_sorts_every_piece_and_writes_its_files(tmp_path, name, pieces, seed):
    result = run_demo(DemoOptions(name, seed=seed, pieces=pieces, out=tmp_path))
    assert result.outcome == "success"
    assert result.pieces_total == pieces and result.pieces_sorted == pieces, result.unsorted
    assert result.disallowed_contacts == 0 and result.contacts == []
    assert result.disturbed_pieces == 0 and result.disturbances == []
    assert result.grasps >= pieces
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["disturbed_pieces"] == 0
    assert summary["pieces_sorted"] == result.pieces_sorted
    assert summary["grasps"] == result.grasps
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    kinds = {e["kind"] for e in events}
    assert len([e for e in events if e["kind"] == "grasp"]) == result.grasps
    assert {"transition", "grasp", "place", "face"} <= kinds
    # Each piece is put down where it belongs once; a hand-over is a place, not final.
    places = [e for e in events if e["kind"] == "place" and e["result"] == "success"]
    assert len([e for e in places if e["final"]]) == pieces
    assert all(a["t"] <= b["t"] for a, b in itertools.pairwise(events))
    assert iio.imread(tmp_path / "snapshot.png").shape == (544, 960, 3)


@pytest.mark.slow
def test_both_arms_at_once_sort_every_piece_and_repeat(tmp_path):
    """The parallel dual demo on a short seeded episode (a piece handed over): both
    arms move at the same time, never meet, and the run repeats event for event — in
    one process too (OMPL's generators are reseeded for each plan), with a video or
    without."""
    seen: dict = {}

    def on_end(cell, robot):
        seen["both_moving"] = robot.sim.motion_time["both"]
        seen["stats"] = cell.coordinator.stats

    runs = []
    for k in range(2):
        out = tmp_path / str(k)
        options = DemoOptions("dual", seed=DUAL_SEED, pieces=DUAL_PIECES, out=out, parallel=True,
                              video=out / "demo.mp4" if k == 0 else None)  # fmt: skip
        result = run_demo(options, on_end=on_end)
        assert result.outcome == "success"
        assert result.pieces_sorted == result.pieces_total == DUAL_PIECES, result.unsorted
        assert result.disallowed_contacts == 0 and result.disturbed_pieces == 0
        assert result.min_arm_distance_m >= 0.02
        assert seen["both_moving"] > 2.0  # seconds with both arms moving at once
        runs.append((out / "events.jsonl").read_text())
    events = [json.loads(line) for line in runs[0].splitlines()]
    assert {e.get("actor") for e in events if e["kind"] == "grasp"} == {"left", "right"}
    assert any(e["kind"] == "place" and e.get("final") is False for e in events)  # a hand-over
    assert runs[0] == runs[1]  # seeded: the same run, however the threads were scheduled
    # Done, an arm stays where its last look ended, as the one-arm-at-a-time demo does:
    # it turns aside only for the other arm waiting for it to move on (a "yield").
    ends = [e for e in events if e["kind"] == "transition" and e["source"] == "finished"]
    assert sorted(e["machine"] for e in ends) == ["left_loop", "right_loop"]
    looked = min(e["t"] for e in events
                 if e["kind"] == "transition" and e["target"] == "last_look")  # fmt: skip
    for park in (e for e in events if e["kind"] == "part" and e["part"] == "park"
                 and e["start"] >= looked):  # fmt: skip
        assert any(e["kind"] == "yield" and e["arm"] != park["arm"] and e["t"] >= park["start"]
                   for e in events), park  # fmt: skip
    import imageio.v2 as imageio

    reader = imageio.get_reader(tmp_path / "0" / "demo.mp4")
    assert reader.get_data(0).shape == (544, 960, 3) and reader.count_frames() > 20
    reader.close()


def test_demo_options_refuse_what_a_user_can_get_wrong():
    assert set(DEMOS) == {"rainbow", "boxes", "dual"}
    assert DemoOptions("dual_parallel").parallel and DemoOptions("dual_parallel").demo == "dual"
    with pytest.raises(ConfigurationError, match="--parallel is for the dual demo"):
        DemoOptions("rainbow", parallel=True)
    with pytest.raises(UnknownName, match="rainbow, boxes, dual"):
        DemoOptions("rainbw")
    with pytest.raises(ConfigurationError, match="dual uses both arms"):
        DemoOptions("dual", arm="left")
    with pytest.raises(UnknownName, match="sim, ros"):
        DemoOptions("rainbow", backend="gazebo")
    with pytest.raises(ConfigurationError, match="--no-video"):
        DemoOptions("rainbow", backend="ros", video=Path("x.mp4"))
    with pytest.raises(ConfigurationError, match="sim-server --realism"):
        DemoOptions("rainbow", backend="ros", realism="harsh")
    with pytest.raises(UnknownName, match="left, right"):
        DemoOptions("boxes", arm="middle")
    with pytest.raises(ConfigurationError, match="give --backend ros"):
        DemoOptions("rainbow", liveness_timeout=5.0)
    with pytest.raises(ConfigurationError, match="> 0, got -1"):
        DemoOptions("rainbow", backend="ros", liveness_timeout=-1.0)
    assert DemoOptions("rainbow", backend="ros", liveness_timeout=5.0).liveness_timeout == 5.0


@pytest.mark.parametrize(
    "args,message",
    [
        (["demo", "nope"], "unknown demo 'nope'"),
        (["demo", "dual", "--arm", "left"], "dual uses both arms"),
        (["demo", "rainbow", "--scenario", "missing.yaml"], "no such file"),
        (["demo", "boxes", "--scenario", "rainbow", "--no-video"], "needs boxes"),
    ],
)
def test_the_cli_prints_one_clear_line_for_a_users_mistake(args, message):
    run = subprocess.run(
        [sys.executable, "-m", "rapidbaxter.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 2
    assert message in run.stderr and "Traceback" not in run.stderr


def test_a_run_going_round_without_moving_the_robot_is_cancelled_by_the_wall_clock():
    from rapidbaxter.demos.runner import _join
    from rapidbaxter.errors import ActionTimeout

    class Machine:  # never ends by itself; the robot's clock stands still
        cancelled = False

        def join(self, timeout=None):
            if self.cancelled:
                return "cancelled"
            raise ActionTimeout("still running")

        def cancel(self):
            self.cancelled = True

    class Robot:
        class clock:  # noqa: N801
            now = staticmethod(lambda: 0.0)

    machine = Machine()
    assert _join(machine, Robot(), deadline=100.0, wall_limit=0.1) == ("cancelled", False)
    assert machine.cancelled


def test_what_the_referee_saw_goes_into_the_event_log_in_time_order(tmp_path):
    from rapidbaxter.demos.referee import merge_referee_events

    log = tmp_path / "events.jsonl"
    log.write_text('{"t": 1.0, "kind": "grasp"}\n{"t": 3.0, "kind": "place"}\n')
    contact = {"t": 2.0, "bodies": ["left_wrist", "right_wrist"], "kind": "self", "depth_mm": 1.5}
    knock = {"t": 2.5, "piece": "piece1_red_0", "moved_mm": 7.0, "turned_deg": 0.4,
             "by": "l_gripper_l_finger_tip"}  # fmt: skip
    merge_referee_events(log, [contact], [knock])
    events = [json.loads(line) for line in log.read_text().splitlines()]
    assert [e["kind"] for e in events] == ["grasp", "contact", "disturbed", "place"]
    assert events[1]["contact"] == "self" and events[1]["bodies"] == contact["bodies"]
    assert events[2]["by"] == "l_gripper_l_finger_tip" and events[2]["moved_mm"] == 7.0
