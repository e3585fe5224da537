"""A campaign's report: grasp reliability and episode success with Wilson 95 %
intervals, counts per failure mode (with seeds and the command that replays each),
robot time per grasp; per realism profile and layout family. Written as
``report.json``, ``report.md`` and ``report.png``."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rapidbaxter.campaign.failures import FAILURE_MODES

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
SEEDS_LISTED = 20  # seeds per failure mode in the report (the records have them all)


def wilson(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927; Brown, Cai and
    DasGupta 2001 recommend it over the normal interval for small n or p near 1).
    (0, 1) with no trials."""
    if trials <= 0:
        return (0.0, 1.0)
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be within 0…{trials}, got {successes}")
    p = successes / trials
    d = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / d
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / d
    return (max(0.0, centre - half), min(1.0, centre + half))


def aggregate(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The report's figures of a set of episode records."""
    n = len(records)
    ok = sum(bool(r["success"]) for r in records)
    grasps = sum(int(r["grasps"]) for r in records)
    missed = sum(int(r["missed"]) for r in records)
    bad = missed + sum(int(r["failed"]) for r in records)
    per_grasp = [r["robot_s"] / r["grasps"] for r in records if r["grasps"]]
    modes: dict[str, dict[str, Any]] = {}
    for r in sorted(records, key=lambda r: (r["seed"], r["layout"])):
        for mode, count in r["failure_modes"].items():
            m = modes.setdefault(
                mode, {"count": 0, "episodes": 0, "seeds": [], "layouts": [], "replay": []}
            )
            m["count"] += count
            m["episodes"] += 1
            m["seeds"].append(r["seed"])
            m["layouts"].append(r["layout"])  # the seed's layout, in the same order
            if len(m["replay"]) < 3:
                m["replay"].append(r["replay"])
    return {
        "episodes": n,
        "episodes_succeeded": ok,
        "episode_success": round(ok / n, 4) if n else None,
        "episode_success_wilson95": _rounded(wilson(ok, n)),
        "grasps": grasps,
        "missed": missed,
        "failed": bad - missed,
        "grasp_reliability": round(1 - bad / grasps, 4) if grasps else None,
        "grasp_reliability_wilson95": _rounded(wilson(grasps - bad, grasps)),
        "pieces_total": sum(int(r["pieces_total"]) for r in records),
        "pieces_sorted": sum(max(int(r["pieces_sorted"]), 0) for r in records),
        "disallowed_contacts": sum(int(r["disallowed_contacts"]) for r in records),
        "disturbed_pieces": sum(int(r["disturbed_pieces"]) for r in records),
        "robot_s_per_grasp_median": _q(per_grasp, 50),
        "robot_s_per_grasp_p95": _q(per_grasp, 95),
        "wall_s": round(sum(float(r["wall_s"]) for r in records), 1),
        "failure_modes": dict(sorted(modes.items(), key=lambda kv: -kv[1]["count"])),
    }


def _q(values: list[float], q: float) -> float | None:
    return round(float(np.percentile(values, q)), 2) if values else None


def _rounded(interval: tuple[float, float]) -> list[float]:
    return [round(interval[0], 4), round(interval[1], 4)]


def build_report(records: Iterable[Mapping[str, Any]], meta: Mapping[str, Any]) -> dict[str, Any]:
    """``report.json``: per profile the figures of all its episodes, and per layout
    family under ``layouts``."""
    by_profile: dict[str, list[Mapping[str, Any]]] = {}
    for r in records:
        by_profile.setdefault(r["profile"], []).append(r)
    profiles = {}
    for profile, recs in sorted(by_profile.items()):
        layouts: dict[str, list[Mapping[str, Any]]] = {}
        for r in recs:
            layouts.setdefault(r["layout"], []).append(r)
        profiles[profile] = {
            **aggregate(recs),
            "layouts": {name: aggregate(rs) for name, rs in sorted(layouts.items())},
        }
    return {"campaign": dict(meta), "profiles": profiles}


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def _interval(iv: list[float]) -> str:
    return f"[{100 * iv[0]:.1f}, {100 * iv[1]:.1f}]"


def markdown(report: Mapping[str, Any]) -> str:
    meta = report["campaign"]
    lines = [
        f"# Campaign: {meta.get('demo')} ({meta.get('scenario') or 'its own scenario'})",
        "",
        f"{meta.get('episodes_done')} episodes, seeds from {meta.get('seed_base')}, "
        f"at commit `{meta.get('commit') or 'unknown'}`. Intervals: Wilson 95 %."
        + (
            " Each episode's robot was calibrated first (`rapidbaxter calibrate`, on a "
            "twin with its encoder and mount errors); the calibration's time is not "
            "counted."
            if meta.get("calibrate")
            else ""
        ),
        "",
        "| profile | layout | episodes | all sorted | interval | grasps | reliability "
        "| interval | contacts | disturbed | s/grasp median | p95 |",
        "|---|---|---:|---:|---|---:|---:|---|---:|---:|---:|---:|",
    ]
    for profile, p in report["profiles"].items():
        for name, a in [*p["layouts"].items(), ("**all**", p)]:
            lines.append(
                f"| {profile} | {name} | {a['episodes']} | {_pct(a['episode_success'])} | "
                f"{_interval(a['episode_success_wilson95'])} | {a['grasps']} | "
                f"{_pct(a['grasp_reliability'])} | {_interval(a['grasp_reliability_wilson95'])} | "
                f"{a['disallowed_contacts']} | {a['disturbed_pieces']} | "
                f"{a['robot_s_per_grasp_median']} | {a['robot_s_per_grasp_p95']} |"
            )
    for profile, p in report["profiles"].items():
        lines += ["", f"## Failure modes: {profile}", ""]
        if not p["failure_modes"]:
            lines.append("None.")
            continue
        lines += [
            "Replay an episode with the command given: it writes its video to "
            "`runs/replay-…/demo.mp4`.",
            "",
            "| mode | count | episodes | seeds | replay (the first) |",
            "|---|---:|---:|---|---|",
        ]
        for mode, m in p["failure_modes"].items():
            pairs = zip(m["layouts"], m["seeds"], strict=True)
            seeds = ", ".join(f"{lay} {seed}" for lay, seed in list(pairs)[:SEEDS_LISTED])
            more = " …" if len(m["seeds"]) > SEEDS_LISTED else ""
            lines.append(
                f"| {mode}: {FAILURE_MODES.get(mode, '')} | {m['count']} | {m['episodes']} | "
                f"{seeds}{more} | `{m['replay'][0]}` |"
            )
    return "\n".join(lines) + "\n"


def plot(report: Mapping[str, Any], path: Path) -> None:
    """Grasp reliability and episode success per layout family, with their intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [(f"{prof}\n{name}", a) for prof, p in report["profiles"].items()
            for name, a in p["layouts"].items()]  # fmt: skip
    fig, axes = plt.subplots(1, 2, figsize=(max(6.0, 1.2 * len(rows) + 3), 3.6), sharey=True)
    for ax, key, title in (
        (axes[0], "grasp_reliability", "grasp reliability"),
        (axes[1], "episode_success", "episodes sorting every piece"),
    ):
        x = np.arange(len(rows))
        values = [a[key] if a[key] is not None else 0.0 for _, a in rows]
        lo = [v - a[f"{key}_wilson95"][0] for v, (_, a) in zip(values, rows, strict=True)]
        hi = [a[f"{key}_wilson95"][1] - v for v, (_, a) in zip(values, rows, strict=True)]
        ax.bar(x, values, color="#4c72b0", yerr=[lo, hi], capsize=4)
        ax.set_xticks(x, [label for label, _ in rows], fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{title}\n(Wilson 95 % interval)", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(
    records: Sequence[Mapping[str, Any]], meta: Mapping[str, Any], out: Path
) -> dict[str, Any]:
    """Write ``report.json``, ``report.md`` and ``report.png`` into ``out``; return the JSON."""
    report = build_report(records, meta)
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    (out / "report.md").write_text(markdown(report))
    if report["profiles"]:
        plot(report, out / "report.png")
    return report
