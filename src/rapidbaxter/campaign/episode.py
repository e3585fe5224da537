"""One episode of a campaign: a demo run on one seed, and its record."""

from __future__ import annotations

import json
import shlex
import time
import traceback
from collections import Counter
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from rapidbaxter.campaign.failures import Failure, classify


@dataclass(frozen=True)
class EpisodeSpec:
    """What an episode runs: the demo (``dual_parallel`` for both arms at once), the
    scenario (None: the demo's), the layout family (None: the scenario's own random
    placement), the realism profile, the seed, the number of pieces (None: the
    layout's), the robot-time limit (s), and whether the robot is calibrated first
    (``rapidbaxter calibrate``, on a twin of it: the same encoder and mount errors)."""

    demo: str
    seed: int
    profile: str = "realistic"
    layout: str | None = None
    scenario: str | None = None
    pieces: int | None = None
    time_limit: float = 600.0
    calibrate: bool = False

    @property
    def key(self) -> str:
        """The episode's name in the campaign (its folder)."""
        calibrated = "-calibrated" if self.calibrate else ""
        return f"{self.profile}{calibrated}-{self.layout or 'random'}-{self.seed:05d}"


CALIBRATION = "calibration.json"
"""The calibration file of a calibrated episode, in its folder."""


def replay_command(spec: EpisodeSpec, folder: Path | None = None) -> str:
    """The command that runs the episode again alone, with a video (a calibrated one
    with the calibration in its ``folder``)."""
    args = ["rapidbaxter", "demo", spec.demo, "--seed", str(spec.seed), "--realism", spec.profile]
    if spec.calibrate and folder is not None:
        args += ["--calibration", str(folder / CALIBRATION)]
    if spec.layout is not None:
        args += ["--layout", spec.layout]
    if spec.scenario is not None:
        args += ["--scenario", str(spec.scenario)]
    if spec.pieces is not None:
        args += ["--pieces", str(spec.pieces)]
    args += ["--out", f"runs/replay-{spec.key}"]
    return shlex.join(args)


def run_episode(spec: EpisodeSpec, out: str | Path) -> dict[str, Any]:
    """Run the episode into ``out``/episodes/KEY and return its record. An error
    inside the run is recorded (mode ``crash``, with its traceback), not raised: a
    campaign loses no episode."""
    from rapidbaxter.demos import DemoOptions, run_demo
    from rapidbaxter.demos.calibration import calibrate_twin

    folder = Path(out) / "episodes" / spec.key
    wall0 = time.perf_counter()
    calibration: dict[str, Any] | None = None
    try:
        options = DemoOptions(
            spec.demo, scenario=spec.scenario, seed=spec.seed, pieces=spec.pieces,
            realism=spec.profile, out=folder, time_limit=spec.time_limit, layout=spec.layout,
        )  # fmt: skip
        if spec.calibrate:
            path, calibration = calibrate_twin(
                options.loaded, spec.seed, spec.profile, folder / CALIBRATION
            )
            options = replace(options, calibration=path)
        result = run_demo(options)
        summary = asdict(result)
        events = [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines()]
        failures = classify(events, summary, options.loaded.table.top_z)
    except Exception as exc:  # a bug: recorded with its traceback, the campaign goes on
        return crash_record(spec, out, exc, time.perf_counter() - wall0)
    record = _record(spec, folder, summary, failures, time.perf_counter() - wall0)
    if calibration is not None:
        record["calibration"] = calibration  # its own robot time is not the episode's
    return record


def _record(
    spec: EpisodeSpec,
    folder: Path,
    summary: dict[str, Any],
    failures: list[Failure],
    wall: float,
) -> dict[str, Any]:
    modes = Counter(f.mode for f in failures)
    sorted_all = summary["pieces_sorted"] == summary["pieces_total"] and not summary["unsorted"]
    return {
        **_head(spec, folder),
        "outcome": summary["outcome"],
        # An episode succeeds when the demo says so and every piece is where it belongs.
        "success": summary["outcome"] == "success" and sorted_all and summary["pieces_total"] > 0,
        **{k: summary[k] for k in _TALLY},
        "robot_s": summary["sim_seconds"],
        "wall_s": round(wall, 2),
        "failure_modes": dict(sorted(modes.items())),
        "failures": [f.as_dict() for f in failures],
    }


_TALLY = ("pieces_total", "pieces_sorted", "grasps", "missed", "failed", "skipped",
          "max_retries", "disallowed_contacts", "disturbed_pieces")  # fmt: skip


def _head(spec: EpisodeSpec, folder: Path) -> dict[str, Any]:
    return {
        "key": spec.key,
        **asdict(spec),
        "layout": spec.layout or "random",
        "replay": replay_command(spec, folder),
        "dir": str(folder),
    }


def crash_record(
    spec: EpisodeSpec, out: str | Path, exc: BaseException, wall: float = 0.0
) -> dict[str, Any]:
    """The record of an episode that raised ``exc`` instead of ending: a failed
    episode of mode ``crash``, its traceback kept."""
    detail = "".join(traceback.format_exception(exc))[-2000:]
    nothing = {**dict.fromkeys(_TALLY, 0), "outcome": "error", "sim_seconds": 0.0, "unsorted": []}
    return _record(spec, Path(out) / "episodes" / spec.key, nothing,
                   [Failure("crash", detail=detail)], wall)  # fmt: skip
