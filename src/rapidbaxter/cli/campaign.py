"""rapidbaxter campaign: seeded episodes on Ray, and their report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from rapidbaxter.cli._app import app, console, table


@app.command()
def campaign(
    demo: Annotated[str, typer.Argument(help="rainbow, boxes, dual or dual_parallel")],
    episodes: Annotated[int, typer.Option(min=1, help="seeded episodes per profile and layout")],
    out: Annotated[Path, typer.Option(help="the campaign's folder (an existing one resumes)")],
    realism: Annotated[
        list[str] | None, typer.Option(help="ideal, realistic or harsh (repeat for several)")
    ] = None,
    layout: Annotated[
        list[str] | None,
        typer.Option(
            help="random, crowded, cross, centre, edge or rotated (repeat for several; "
            "default: the scenario's own random placement)"
        ),
    ] = None,
    scenario: Annotated[
        str | None, typer.Option(help="scenario YAML file or shipped name (default: the demo's)")
    ] = None,
    pieces: Annotated[int | None, typer.Option(help="number of random pieces")] = None,
    seed_base: Annotated[int, typer.Option(help="seed of the first episode")] = 0,
    workers: Annotated[
        int, typer.Option(min=1, help="CPUs of the local Ray started for the run")
    ] = 2,
    address: Annotated[
        str | None, typer.Option(help="an existing Ray cluster's address (ray://… or host:port)")
    ] = None,
    time_limit: Annotated[float, typer.Option(help="robot seconds per episode")] = 600.0,
    calibrate: Annotated[
        bool,
        typer.Option(
            "--calibrate",
            help="calibrate each episode's robot first (`rapidbaxter calibrate`, on a twin "
            "with the same encoder and mount errors), as a lab does before a fair",
        ),
    ] = False,
) -> None:
    """Many seeded episodes of a demo on Ray, each recorded as it ends (records.jsonl),
    and a report of reliability with Wilson intervals and the failure modes, each with
    the seeds and command that replay it (report.md, report.json, report.png)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    from rapidbaxter.campaign import CampaignOptions, run_campaign
    from rapidbaxter.campaign.runner import check_folder, read_records

    options = CampaignOptions(
        demo, episodes, out, tuple(realism or ["realistic"]), tuple(layout or [None]),
        scenario, pieces, seed_base, workers, address, time_limit, calibrate,
    )  # fmt: skip
    check_folder(options)  # before the progress bar: a mistake is one line
    with Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("sorted all {task.fields[ok]} · not {task.fields[failed]} · {task.fields[last]}"),
        TimeRemainingColumn(), console=console,
    ) as progress:  # fmt: skip
        specs = options.specs()
        wanted = {sp.key for sp in specs}
        have = [r for r in read_records(out) if r["key"] in wanted]  # a resumed campaign's
        counts = {
            "ok": sum(r["success"] for r in have),
            "failed": sum(not r["success"] for r in have),
        }
        task = progress.add_task(f"campaign {demo}", total=len(specs), completed=len(have),
                                 ok=counts["ok"], failed=counts["failed"], last="")  # fmt: skip

        def on_record(record: dict[str, Any], done: int, total: int) -> None:
            counts["ok" if record["success"] else "failed"] += 1
            modes = ", ".join(record["failure_modes"]) or "clean"
            progress.update(task, completed=done, ok=counts["ok"], failed=counts["failed"],
                            last=f"{record['key']}: {record['outcome']} ({modes})")  # fmt: skip

        report = run_campaign(options, on_record)

    def pct(x: float | None, iv: list[float]) -> str:
        return "–" if x is None else f"{100 * x:.1f} % [{100 * iv[0]:.0f}–{100 * iv[1]:.0f}]"

    rows = [
        (f"{prof} {name}", {
            "n": a["episodes"],
            "all sorted": pct(a["episode_success"], a["episode_success_wilson95"]),
            "grasps": a["grasps"],
            "reliability": pct(a["grasp_reliability"], a["grasp_reliability_wilson95"]),
            "contacts": a["disallowed_contacts"],
            "disturbed": a["disturbed_pieces"],
            "s/grasp": a["robot_s_per_grasp_median"],
        })
        for prof, p in report["profiles"].items()
        for name, a in [*p["layouts"].items(), ("all", p)]
    ]  # fmt: skip
    table(f"campaign {demo} (Wilson 95 %)", rows,
           ["n", "all sorted", "grasps", "reliability", "contacts", "disturbed", "s/grasp"])  # fmt: skip
    for prof, p in report["profiles"].items():
        for mode, m in p["failure_modes"].items():
            console.print(f"[yellow]{prof} {mode}[/yellow]: {m['count']} in {m['episodes']} "
                          f"episodes; replay: {m['replay'][0]}")  # fmt: skip
    console.print(f"report: {out / 'report.md'}")
