"""The IK and planning benchmarks run end to end and say what they measured."""

import json
import subprocess
import sys

import pytest

from rapidbaxter.bench import ik, planning

KEYS = {"success_rate", "median_ms", "p95_ms", "n"}


@pytest.mark.slow
def test_bench_ik_reports_ours_and_the_baselines():
    result = ik.run(n=30)
    for side in ("left", "right"):
        assert set(result["arms"][side]) >= KEYS and result["arms"][side]["n"] == 30
        assert result["arms"][side]["success_rate"] >= 0.95
    assert set(result["baselines"]["single_seed_dls"]) >= KEYS
    assert "trac_ik" in result["baselines"] or "trac_ik" in result["baselines_missing"]


@pytest.mark.slow
def test_bench_planning_in_clutter_ours_avoids_what_the_naive_move_hits():
    result = planning._run_workcell("cluttered", scenes=1, seed=0, planning_time=1.0)
    ours, naive = result["ours"], result["naive"]
    for variant in planning.VARIANTS:
        assert {*KEYS, "path_length_ratio", "collisions"} <= set(result[variant])
    assert ours["n"] >= 10 and ours["success_rate"] >= 0.9
    assert ours["collisions"] == 0
    assert naive["collisions"] >= 3  # the straight moves run into the posts and walls


@pytest.mark.slow
def test_bench_cli_prints_json():
    out = subprocess.run(
        [sys.executable, "-m", "rapidbaxter.cli", "bench", "ik", "--n", "10"],
        capture_output=True, text=True, timeout=300, check=True,
    )  # fmt: skip
    data = json.loads(out.stdout)
    assert set(data["arms"]) == {"left", "right"}
    assert "success_rate" in out.stderr  # the table


@pytest.mark.slow
def test_bench_perception_filters_out_the_decoys():
    from rapidbaxter.bench import perception

    robot_free = perception._run(views=4, seed=0, realism="realistic")
    assert robot_free["frames"] == 4 * perception.FRAMES_PER_VIEW
    assert robot_free["false_positives"] == 0  # the decoys never become objects
    assert robot_free["raw"]["false_positives"] > 0  # though the detector sees them
    for key in (
        "detect_ms_median",
        "update_ms_10_markers",
        "position_error_mm",
        "orientation_error_deg",
    ):
        assert key in robot_free


@pytest.mark.slow
def test_bench_table3_measures_both_columns_on_the_same_episodes(tmp_path):
    from rapidbaxter.bench import table3

    result = table3.run(grasps=1, seed=0, out=tmp_path, calibrate=True)
    keys = {"grasps", "missed", "max_retries", "reliability", "sim_s_per_grasp",
            "wall_s_per_grasp", "pieces_sorted", "pieces_total", "disallowed_contacts",
            "disturbed_pieces"}  # fmt: skip
    # The calibrated column: the episode's robot calibrated first, on a twin of it.
    (about,) = result["calibrations"]
    assert about["seed"] == 0 and about["residual_px"] < 1.0 and about["views"] >= 6
    assert (tmp_path / "calibration_0.json").is_file()
    for column in ("framework", "framework_calibrated", "naive"):
        assert keys <= set(result[column])
        assert result[column]["pieces_total"] == 1 and result[column]["episodes"] == 1
        assert result[column]["grasps"] >= 1 and result[column]["sim_s_per_grasp"] > 0
        # Where the time went: the parts add up to the time per grasp, and the motion
        # alone is a part of it.
        parts = result[column]["breakdown"]
        assert {"search", "pregrasp", "approach", "close", "lift", "transport"} <= set(parts)
        assert sum(parts.values()) == pytest.approx(result[column]["sim_s_per_grasp"], abs=0.02)
        assert 0 < result[column]["motion_bound_s_per_grasp"] < result[column]["sim_s_per_grasp"]
    framework = result["framework"]
    assert {"focus_move", "focus_look", "last_look", "park"} <= set(framework["breakdown"])
    assert framework["pieces_sorted"] == 1 and framework["disallowed_contacts"] == 0
    assert framework["disturbed_pieces"] == 0
    assert framework["reliability"] == 1.0 - framework["missed"] / framework["grasps"]
    png = table3.chart(result, tmp_path / "table3.png")
    assert png.stat().st_size > 10_000


def test_table3_splits_the_grasps_into_episodes():
    from rapidbaxter.bench import table3

    assert table3.episodes(40, 6) == [6, 6, 6, 6, 6, 6, 4]
    assert table3.episodes(6, 6) == [6]
    assert table3.episodes(2, 6) == [2]


def test_the_report_flattens_a_benchmark_into_rows():
    from rapidbaxter.bench.report import _flat, machine

    assert _flat({"a": 1, "b": {"c": 2, "d": [3]}}) == [("a", 1), ("b.c", 2)]
    assert "cores" in machine()


def test_bench_with_no_name_writes_one_report_of_every_benchmark(tmp_path, monkeypatch):
    import json as _json

    from rapidbaxter.bench import perception, report, sim_rtf, table3

    # The benchmarks themselves are tested above; here each returns a figure at once.
    column = {"grasps": 1, "reliability": 1.0, "sim_s_per_grasp": 9.0}
    column |= {"pieces_sorted": 1, "pieces_total": 1, "disallowed_contacts": 0}
    column |= {"disturbed_pieces": 0, "motion_bound_s_per_grasp": 5.0}
    column |= {"breakdown": {"search": 2.0, "approach": 3.0, "other": 4.0}}
    for module, result in (
        (sim_rtf, {"physics_rtf": 2.5}),
        (ik, {"arms": {"left": {"success_rate": 1.0}}}),
        (planning, {"ours": {"success_rate": 1.0}}),
        (perception, {"raw": {"false_positives": 3}}),
    ):
        monkeypatch.setattr(module, "run", lambda result=result, **_: result)
    columns = {"scenario": "rainbow", "realism": "realistic", "framework": column}
    monkeypatch.setattr(table3, "run", lambda **_: {**columns, "naive": column})
    path = report.run_all(tmp_path / "report.md", grasps=1)
    text = path.read_text()
    expected = ["## sim", "| physics_rtf | 2.5 |", "| arms.left.success_rate | 1.0 |"]
    expected += ["| raw.false_positives | 3 |", "| framework.grasps | 1 |", "![table 3]"]
    for line in expected:
        assert line in text
    assert "cores" in text.splitlines()[2]
    names = {"sim", "ik", "planning", "perception", "table3"}
    assert set(_json.loads(path.with_suffix(".json").read_text())) == names
    assert (tmp_path / "table3.png").exists()
