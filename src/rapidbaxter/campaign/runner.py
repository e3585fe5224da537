"""Running a campaign on Ray: one task per episode, records appended as they finish,
resumable.

By default a local Ray is started for the run with ``workers`` CPUs; with ``address``
the episodes go to an existing cluster (each of its nodes needs rapidbaxter
installed, as the driver has it). Each task runs in a worker process of its own that
ends with it (``max_calls=1``), so no episode inherits anything from another (the
face logger, caches), and MuJoCo renders offscreen there (``MUJOCO_GL=egl``)."""

from __future__ import annotations

import json
import os
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rapidbaxter.campaign.episode import EpisodeSpec, crash_record, run_episode
from rapidbaxter.campaign.report import write_report
from rapidbaxter.errors import ConfigurationError, UnknownName
from rapidbaxter.scenario import LAYOUTS, PROFILES

DEMOS = ("rainbow", "boxes", "dual", "dual_parallel")
RECORDS = "records.jsonl"
CAMPAIGN = "campaign.json"


@dataclass(frozen=True)
class CampaignOptions:
    """A campaign: ``episodes`` seeds (from ``seed_base``) for every realism profile
    and layout family asked for, of one demo (and scenario); with ``calibrate``, each
    episode's robot calibrated first."""

    demo: str
    episodes: int
    out: Path
    profiles: tuple[str, ...] = ("realistic",)
    layouts: tuple[str | None, ...] = (None,)
    scenario: str | None = None
    pieces: int | None = None
    seed_base: int = 0
    workers: int = 2
    address: str | None = None
    time_limit: float = 600.0
    calibrate: bool = False

    def __post_init__(self) -> None:
        if self.demo not in DEMOS:
            raise UnknownName("demo", self.demo, DEMOS)
        if self.episodes < 1:
            raise ConfigurationError(f"--episodes must be at least 1, got {self.episodes}")
        if self.workers < 1:
            raise ConfigurationError(f"--workers must be at least 1, got {self.workers}")
        for p in self.profiles:
            if p not in PROFILES:
                raise UnknownName("realism profile", p, list(PROFILES))
        for layout in self.layouts:
            if layout is not None and layout not in LAYOUTS:
                raise UnknownName("layout", layout, LAYOUTS)

    def specs(self) -> list[EpisodeSpec]:
        return [
            EpisodeSpec(
                self.demo,
                seed,
                profile,
                layout,
                self.scenario,
                self.pieces,
                self.time_limit,
                self.calibrate,
            )
            for profile in self.profiles
            for layout in self.layouts
            for seed in range(self.seed_base, self.seed_base + self.episodes)
        ]

    def identity(self) -> dict[str, Any]:
        """What the episodes of the folder must share to be one campaign."""
        return {"demo": self.demo, "scenario": self.scenario, "pieces": self.pieces,
                "time_limit": self.time_limit,
                **({"calibrate": True} if self.calibrate else {})}  # fmt: skip


def read_records(out: Path) -> list[dict[str, Any]]:
    """The records of a campaign folder (a line cut short by a stop is dropped: its
    episode runs again)."""
    path = out / RECORDS
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def check_folder(options: CampaignOptions) -> None:
    """Raise if ``options.out`` holds another campaign's episodes."""
    meta_path = options.out / CAMPAIGN
    if meta_path.exists():
        before = json.loads(meta_path.read_text())
        if before != options.identity():
            raise ConfigurationError(
                f"{options.out} holds another campaign ({before}); resume it with the same "
                "demo, scenario, pieces, time limit and --calibrate, or give another --out"
            )


def _commit() -> str:
    """The checkout's commit, when run from one (the report names it)."""
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).parent,
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return ""


def run_campaign(
    options: CampaignOptions,
    on_record: Callable[[dict[str, Any], int, int], None] | None = None,
) -> dict[str, Any]:
    """Run the episodes ``options.out`` does not have yet, append each record to its
    ``records.jsonl`` as it finishes (``on_record(record, done, total)``), and write the
    report of all of them. Returns the report."""
    out = options.out
    check_folder(options)
    out.mkdir(parents=True, exist_ok=True)
    ident = options.identity()
    (out / CAMPAIGN).write_text(json.dumps(ident) + "\n")
    specs = options.specs()
    have = {r["key"] for r in read_records(out)}
    todo = [s for s in specs if s.key not in have]
    done = len(specs) - len(todo)
    if todo:
        import ray

        started = not ray.is_initialized()
        if started:
            env = {"env_vars": {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}}
            if options.address is not None:
                ray.init(address=options.address, runtime_env=env, log_to_driver=False)
            else:
                ray.init(num_cpus=options.workers, include_dashboard=False,
                         log_to_driver=False, runtime_env=env)  # fmt: skip
        try:
            task = ray.remote(num_cpus=1, max_calls=1)(run_episode)
            # Absolute: a worker's working directory need not be the driver's.
            specs_of = {task.remote(spec, str(out.resolve())): spec for spec in todo}
            pending = list(specs_of)
            with (out / RECORDS).open("a") as f:
                while pending:
                    ready, pending = ray.wait(pending, num_returns=1)
                    try:
                        record = ray.get(ready[0])
                    except ray.exceptions.RayError as exc:  # the worker died (a crash in C)
                        record = crash_record(specs_of[ready[0]], out, exc)
                    f.write(json.dumps(record) + "\n")
                    f.flush()
                    done += 1
                    if on_record is not None:
                        on_record(record, done, len(specs))
        finally:
            if started:
                ray.shutdown()
    wanted = {s.key for s in specs}
    records = [r for r in read_records(out) if r["key"] in wanted]
    meta = {**ident, "profiles": list(options.profiles),
            "layouts": [lay or "random" for lay in options.layouts],
            "seed_base": options.seed_base, "episodes": options.episodes,
            "episodes_done": len(records), "commit": _commit()}  # fmt: skip
    return write_report(records, meta, out)
