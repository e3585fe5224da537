import json
import subprocess
import sys

import imageio.v3 as iio
import pytest


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "rapidbaxter.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.slow
def test_scene_writes_a_png(tmp_path):
    out = tmp_path / "scene.png"
    r = _cli("scene", "--scenario", "boxes", "--out", str(out))
    assert r.returncode == 0, r.stderr
    img = iio.imread(out)
    assert img.shape == (600, 1120, 3)
    assert img.std() > 20  # a picture, not a blank


def test_bad_scenario_is_one_clear_line():
    r = _cli("scene", "--scenario", "nope")
    assert r.returncode == 2
    assert "error: scenario field 'scenario': no scenario file 'nope'" in r.stderr.replace("\n", "")


@pytest.mark.slow
def test_bench_sim_prints_json(tmp_path):
    out = tmp_path / "sim.json"
    r = _cli("bench", "sim", "--seconds", "1", "--json", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["physics_rtf"] > 0 and data["rtf_with_cameras"] > 0
    assert data["camera_frames"]["left"] >= 9
