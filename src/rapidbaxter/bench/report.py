"""``rapidbaxter bench`` with no name: every benchmark, one markdown report.

Each benchmark runs with its defaults (``table3`` with the grasps asked for) and its
JSON goes into the report as a table of its figures, under the date and the machine
it was measured on; the raw JSON is written beside the report.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _flat(d: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += _flat(v, key + ".")
        elif not isinstance(v, list):
            out.append((key, v))
    return out


def machine() -> str:
    """One line about the machine: CPU model, cores, memory, Python."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (OSError, ValueError):
        mem = float("nan")
    return f"{cpu}, {os.cpu_count()} cores, {mem:.0f} GB, Python {platform.python_version()}"


def run_all(out: Path, grasps: int = 40, progress: Callable[[str], None] | None = None) -> Path:
    """Run every benchmark; write ``out`` (markdown), ``out``.json and the table-3 chart."""
    from rapidbaxter.bench import ik, perception, planning, sim_rtf, table3

    benches: list[tuple[str, str, Callable[[], dict[str, Any]]]] = [
        ("sim", "simulation real-time factor", sim_rtf.run),
        ("ik", "inverse kinematics", ik.run),
        ("planning", "planning and execution", planning.run),
        ("perception", "marker perception", perception.run),
        ("table3", f"table 3: {grasps} grasps, framework and naive",
         lambda: table3.run(grasps=grasps, out=out.parent / "table3")),
    ]  # fmt: skip
    results: dict[str, Any] = {}
    lines = [
        "# rapidbaxter benchmarks",
        "",
        f"Measured {dt.date.today().isoformat()} on {machine()}.",
        "",
    ]
    for name, title, bench in benches:
        if progress is not None:
            progress(name)
        results[name] = r = bench()
        lines += [f"## {name}: {title}", "", "| figure | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in _flat(r)]
        lines.append("")
        if name == "table3":
            png = table3.chart(r, out.with_name("table3.png"))
            lines += [f"![table 3]({png.name})", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines))
    out.with_suffix(".json").write_text(json.dumps(results, indent=2) + "\n")
    return out
