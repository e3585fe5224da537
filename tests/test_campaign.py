"""Campaigns: the failure modes named from a run's log, the report's figures and
intervals, resuming, and a small campaign on a local Ray."""

import dataclasses
import json
import shlex

import pytest

from rapidbaxter.campaign import (
    CampaignOptions,
    EpisodeSpec,
    build_report,
    classify,
    replay_command,
    run_campaign,
    run_episode,
    wilson,
)
from rapidbaxter.campaign.runner import RECORDS
from rapidbaxter.errors import ConfigurationError, UnknownName


def test_wilson_interval_matches_the_textbook_values():
    # Brown, Cai & DasGupta (2001) / any statistics table, z = 1.96.
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson(50, 100) == pytest.approx((0.4038, 0.5962), abs=1e-4)
    assert wilson(297, 300)[0] == pytest.approx(0.9710, abs=1e-3)
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="within 0…3"):
        wilson(4, 3)


EVENTS = [
    {"t": 1.0, "kind": "grasp", "marker": 0, "result": "missed", "message": "closed on nothing"},
    {"t": 2.0, "kind": "grasp", "marker": 0, "result": "success"},
    {"t": 3.0, "kind": "place", "marker": 0, "result": "dropped", "message": "slipped"},
    {"t": 3.5, "kind": "place", "marker": 5, "result": "dropped", "fell_out": True,
     "message": "seen at (0.603, -0.502, -0.183) m"},
    {"t": 4.0, "kind": "grasp", "marker": 10, "result": "failure", "message": "no reachable grasp"},
    {"t": 5.0, "kind": "skip", "marker": 10, "reason": "Cannot grasp"},
    {"t": 6.0, "kind": "place", "marker": 20, "result": "failure",
     "message": "no room on the border (y=0.00 m)"},
    {"t": 7.0, "kind": "contact", "bodies": ["r_gripper", "table"], "contact": "robot-world"},
    {"t": 8.0, "kind": "disturbed", "piece": "piece_30", "moved_mm": 12.0, "by": "r_finger"},
    {"t": 9.0, "kind": "transition", "machine": "m", "source": "a", "target": "b"},
]  # fmt: skip


def test_every_failure_of_a_log_is_named():
    summary = {"outcome": "success", "unsorted": [
        {"piece": "piece_10", "colour": "red", "at": [0.5, -0.1, -0.18]},
        {"piece": "piece_20", "colour": "blue", "at": [0.5, 0.0, 0.05]},  # in the air
    ]}  # fmt: skip
    modes = [f.mode for f in classify(EVENTS, summary, table_z=-0.19)]
    assert modes == [
        "failed_grasp", "dropped_piece", "fell_out", "planning_failure", "gave_up",
        "place_without_room",
        "contact", "disturbance", "unsorted_piece", "held_at_end", "false_success",
    ]  # fmt: skip
    assert classify([], {"outcome": "cancelled", "unsorted": []}, -0.19)[0].mode == "timeout"
    interrupted = {"outcome": "cancelled", "interrupted": True, "unsorted": []}
    assert classify([], interrupted, -0.19) == []
    failed = classify([], {"outcome": "failure", "error": "lost", "unsorted": []}, -0.19)
    assert [(f.mode, f.detail) for f in failed] == [("demo_failure", "lost")]


def test_a_piece_left_that_the_demo_did_not_name_is_unreported():
    """The demo's end names the pieces it knows are left; the referee finds every one.
    Harsh crowded boxes seed 9, calibrated: the face said 1 left, but a piece the place
    had taken as put lay on the table too."""
    said = [
        {
            "t": 106.1,
            "kind": "left",
            "pieces": [{"marker": 30, "colour": "green", "what": "dropped", "why": "..."}],
        }
    ]
    summary = {"outcome": "failure", "error": "1 pieces not sorted", "unsorted": [
        {"piece": "piece2_green_30", "colour": "green", "at": [0.582, -0.101, -0.183],
         "marker": 30},
        {"piece": "piece6_green_31", "colour": "green", "at": [0.623, -0.258, -0.183],
         "marker": 31},
    ]}  # fmt: skip
    failures = classify(said, summary, table_z=-0.198)
    assert [f.mode for f in failures] == [
        "demo_failure",
        "unsorted_piece",
        "unsorted_piece",
        "unreported_piece",
    ]
    assert failures[-1].marker == 31 and "piece6_green_31" in failures[-1].detail
    # Named, every one: nothing unreported.
    both = [{**said[0], "pieces": [*said[0]["pieces"], {"marker": 31, "colour": "green"}]}]
    assert "unreported_piece" not in [f.mode for f in classify(both, summary, -0.198)]


def _record(seed, layout="random", profile="realistic", success=True, grasps=4, missed=0,
            modes=None):  # fmt: skip
    spec = EpisodeSpec("boxes", seed, profile, None if layout == "random" else layout)
    return {"key": spec.key, "seed": seed, "profile": profile, "layout": layout,
            "success": success, "grasps": grasps, "missed": missed, "failed": 0,
            "pieces_total": 4, "pieces_sorted": 4 if success else 3, "disallowed_contacts": 0,
            "disturbed_pieces": 0, "robot_s": 20.0 * grasps, "wall_s": 30.0,
            "failure_modes": modes or {}, "replay": replay_command(spec)}  # fmt: skip


def test_the_report_has_the_issues_figures_per_profile_and_layout():
    records = [_record(s) for s in range(8)]
    records += [_record(8, success=False, grasps=5, missed=1,
                        modes={"failed_grasp": 1, "unsorted_piece": 1})]  # fmt: skip
    records += [_record(s, layout="crowded") for s in range(3)]
    records += [_record(0, profile="harsh", success=False, modes={"timeout": 1})]
    report = build_report(records, {"demo": "boxes"})
    real = report["profiles"]["realistic"]
    assert {"episodes", "episodes_succeeded", "episode_success", "episode_success_wilson95",
            "grasps", "missed", "grasp_reliability", "grasp_reliability_wilson95",
            "disallowed_contacts", "disturbed_pieces", "robot_s_per_grasp_median",
            "failure_modes"} <= set(real)  # fmt: skip
    assert (real["episodes"], real["episodes_succeeded"]) == (12, 11)
    assert real["episode_success_wilson95"] == pytest.approx(wilson(11, 12), abs=1e-4)
    assert (real["grasps"], real["missed"]) == (49, 1)
    assert real["grasp_reliability"] == pytest.approx(48 / 49, abs=1e-4)
    assert real["robot_s_per_grasp_median"] == 20.0
    assert real["failure_modes"]["failed_grasp"]["seeds"] == [8]
    assert real["failure_modes"]["failed_grasp"]["layouts"] == ["random"]
    assert "--seed 8" in real["failure_modes"]["failed_grasp"]["replay"][0]
    assert set(real["layouts"]) == {"random", "crowded"}
    assert real["layouts"]["crowded"]["episodes"] == 3
    assert report["profiles"]["harsh"]["failure_modes"]["timeout"]["count"] == 1


def test_the_replay_command_is_a_demo_command_that_runs_that_episode():
    import typer.main

    from rapidbaxter.cli import app

    spec = EpisodeSpec("dual_parallel", 17, "harsh", "cross", pieces=5)
    args = shlex.split(replay_command(spec))
    assert args[:3] == ["rapidbaxter", "demo", "dual_parallel"]
    demo = typer.main.get_command(app).commands["demo"]  # type: ignore[attr-defined]
    ctx = demo.make_context("demo", args[2:])
    assert (ctx.params["seed"], ctx.params["realism"], ctx.params["layout"]) == (
        17,
        "harsh",
        "cross",
    )
    assert (ctx.params["name"], ctx.params["pieces"]) == ("dual_parallel", 5)


def test_a_calibrated_episode_is_named_so_and_replays_with_its_calibration(tmp_path):
    import typer.main

    from rapidbaxter.cli import app

    spec = EpisodeSpec("boxes", 8, layout="crowded", calibrate=True)
    assert spec.key == "realistic-calibrated-crowded-00008"
    assert EpisodeSpec("boxes", 8, layout="crowded").key == "realistic-crowded-00008"
    folder = tmp_path / "episodes" / spec.key
    folder.mkdir(parents=True)
    (folder / "calibration.json").write_text("{}")  # the replay names it; not read here
    args = shlex.split(replay_command(spec, folder))
    demo = typer.main.get_command(app).commands["demo"]  # type: ignore[attr-defined]
    ctx = demo.make_context("demo", args[2:])
    assert ctx.params["calibration"] == folder / "calibration.json"
    # Calibrated and not are two campaigns: one folder does not mix them.
    options = CampaignOptions("boxes", 1, tmp_path, calibrate=True)
    assert all(s.calibrate for s in options.specs())
    (tmp_path / RECORDS).write_text(json.dumps(_record(0)) + "\n")
    run_campaign(CampaignOptions("boxes", 1, tmp_path))
    with pytest.raises(ConfigurationError, match=r"another campaign.*--calibrate"):
        run_campaign(options)
    calibrated = {**_record(0), "key": options.specs()[0].key}
    (tmp_path / "cal").mkdir()
    (tmp_path / "cal" / RECORDS).write_text(json.dumps(calibrated) + "\n")
    run_campaign(dataclasses.replace(options, out=tmp_path / "cal"))
    assert "calibrated first" in (tmp_path / "cal" / "report.md").read_text()


def test_a_campaign_resumes_and_refuses_another_campaigns_folder(tmp_path):
    options = CampaignOptions("boxes", 2, tmp_path, pieces=1)
    done = [_record(s) for s in range(2)]
    (tmp_path / RECORDS).write_text("".join(json.dumps(r) + "\n" for r in done) + '{"cut')
    # Every episode is there: nothing runs (no Ray is started), the report is written.
    report = run_campaign(options)
    assert report["profiles"]["realistic"]["episodes"] == 2
    assert (tmp_path / "report.md").read_text().startswith("# Campaign: boxes")
    assert (tmp_path / "report.png").stat().st_size > 0
    with pytest.raises(ConfigurationError, match="another campaign"):
        run_campaign(CampaignOptions("rainbow", 2, tmp_path))


def test_campaign_options_name_what_is_wrong(tmp_path):
    with pytest.raises(UnknownName, match="layout"):
        CampaignOptions("boxes", 1, tmp_path, layouts=("heap",))
    with pytest.raises(UnknownName, match="realism"):
        CampaignOptions("boxes", 1, tmp_path, profiles=("sloppy",))
    with pytest.raises(UnknownName, match="demo"):
        CampaignOptions("juggling", 1, tmp_path)
    with pytest.raises(ConfigurationError, match="--episodes"):
        CampaignOptions("boxes", 0, tmp_path)


@pytest.mark.slow
@pytest.mark.xdist_group("processes")  # as tests/test_ros.py's
def test_a_small_campaign_on_a_local_ray_and_each_episode_alone(tmp_path):
    options = CampaignOptions("rainbow", 2, tmp_path, pieces=1, workers=2, time_limit=120)
    seen = []
    report = run_campaign(options, lambda r, done, total: seen.append((r["key"], done, total)))
    assert sorted(k for k, _, _ in seen) == ["realistic-random-00000", "realistic-random-00001"]
    assert [d for _, d, _ in seen] == [1, 2] and seen[0][2] == 2
    real = report["profiles"]["realistic"]
    assert real["episodes"] == 2 and real["grasps"] >= 2
    assert real["grasp_reliability_wilson95"][1] <= 1.0
    records = {r["key"]: r for r in map(json.loads, (tmp_path / RECORDS).read_text().splitlines())}
    # Reproducible alone from its seed, in this process: the same run.
    alone = run_episode(EpisodeSpec("rainbow", 1, pieces=1, time_limit=120), tmp_path / "alone")
    ray_run = records["realistic-random-00001"]
    for key in ("outcome", "grasps", "missed", "pieces_sorted", "robot_s", "failure_modes"):
        assert alone[key] == ray_run[key], key
    # Resumed: nothing runs again.
    again = []
    run_campaign(options, lambda r, d, t: again.append(r))
    assert again == [] and len((tmp_path / RECORDS).read_text().splitlines()) == 2


def test_an_episode_that_raised_is_a_failed_crash_record(tmp_path):
    from rapidbaxter.campaign.episode import crash_record

    spec = EpisodeSpec("boxes", 3, layout="edge")
    record = crash_record(spec, tmp_path, ValueError("a bug"), wall=1.5)
    assert (record["key"], record["outcome"], record["success"]) == (
        "realistic-edge-00003",
        "error",
        False,
    )
    assert record["failure_modes"] == {"crash": 1} and record["grasps"] == 0
    assert "ValueError: a bug" in record["failures"][0]["detail"]
