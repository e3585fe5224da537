"""The ``rapidbaxter`` command line."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

# MuJoCo picks its OpenGL backend at import: default to EGL (headless) unless the user chose.
os.environ.setdefault("MUJOCO_GL", "egl")

from rapidbaxter.errors import RapidBaxterError

app = typer.Typer(
    help="Rapid prototyping of demo scenarios on a (simulated) Rethink Baxter.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
bench_app = typer.Typer(
    help="Benchmarks: each prints JSON with a baseline measured in the same run. "
    "With no name: all of them, into one markdown report."
)
app.add_typer(bench_app, name="bench")


console = Console(stderr=True)


@bench_app.callback(invoke_without_command=True)
def bench_all(
    ctx: typer.Context,
    out: Annotated[Path, typer.Option(help="markdown report to write")] = Path(
        "runs/bench/report.md"
    ),
    grasps: Annotated[int, typer.Option(min=1, help="grasps for table3")] = 40,
) -> None:
    """Every benchmark with its defaults, one markdown report (and its JSON)."""
    if ctx.invoked_subcommand is not None:
        return
    from rapidbaxter.bench import report

    with console.status("benchmarks…") as status:
        path = report.run_all(out, grasps, lambda n: status.update(f"benchmark {n}…"))
    console.print(f"report: {path}")
    print(path.read_text())


@app.command()
def scene(
    scenario: Annotated[
        str, typer.Option(help="scenario YAML file, or a shipped name")
    ] = "rainbow",
    out: Annotated[Path, typer.Option(help="PNG to write")] = Path("runs/scene.png"),
    seed: Annotated[
        int | None,
        typer.Option(help="seed for random pieces and realism (default: the scenario's)"),
    ] = None,
    realism: Annotated[str | None, typer.Option(help="ideal, realistic or harsh")] = None,
) -> None:
    """Build a scenario, settle its physics and write one PNG: the scene camera, both hand
    cameras and the head screen side by side."""
    from rapidbaxter.sim.snapshot import render_scene_png

    with console.status("building the workcell and settling the physics…"):
        info = render_scene_png(scenario, out, seed=seed, realism=realism)
    console.print(f"[green]wrote[/green] {out}")
    console.print_json(json.dumps(info))


@app.command()
def demo(
    name: Annotated[str, typer.Argument(help="rainbow, boxes, dual or dual_parallel")],
    scenario: Annotated[
        str | None, typer.Option(help="scenario YAML file or shipped name (default: the demo's)")
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the random pieces and realism draws")] = 0,
    pieces: Annotated[int | None, typer.Option(help="number of random pieces")] = None,
    arm: Annotated[str | None, typer.Option(help="left or right (single-arm demos)")] = None,
    realism: Annotated[str | None, typer.Option(help="ideal, realistic or harsh")] = None,
    realtime: Annotated[bool, typer.Option(help="pace the simulation to the wall clock")] = False,
    video: Annotated[Path | None, typer.Option(help="MP4 to write (default: OUT/demo.mp4)")] = None,
    no_video: Annotated[bool, typer.Option("--no-video", help="write no video")] = False,
    out: Annotated[
        Path | None, typer.Option(help="folder for the run's files (default: a new one in runs/)")
    ] = None,
    backend: Annotated[
        str,
        typer.Option(
            help="sim (in this process) or ros (a Baxter or sim-server on ROS_MASTER_URI)"
        ),
    ] = "sim",
    parallel: Annotated[
        bool, typer.Option("--parallel", help="dual: both arms at once (as dual_parallel)")
    ] = False,
    layout: Annotated[
        str | None,
        typer.Option(
            help="how the random pieces lie: random, crowded, cross, centre, edge, rotated"
        ),
    ] = None,
    view: Annotated[
        bool, typer.Option("--view", help="watch it live in a browser (paced to real time)")
    ] = False,
    port: Annotated[int, typer.Option(help="the live view's port")] = 8080,
    host: Annotated[
        str,
        typer.Option(help="the live view's address; beyond loopback its commands need a token"),
    ] = "127.0.0.1",
) -> None:
    """Run a demo on the simulated Baxter (or through ROS): progress while it runs, a
    summary at the end, and summary.json, events.jsonl, snapshot.png and a video in the
    output folder."""
    import time as _time

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from rapidbaxter.demos import DemoOptions, run_demo
    from rapidbaxter.view import ViewOptions

    out = out or Path("runs") / f"{name}-{_time.strftime('%Y%m%d-%H%M%S')}"
    options = DemoOptions(
        name, scenario, seed, pieces, arm, realism, realtime,
        None if no_video or (backend == "ros" and video is None) else (video or out / "demo.mp4"),
        out, backend=backend, parallel=parallel, layout=layout,
        view=ViewOptions(port=port, host=host) if view else None, record=True,
    )  # fmt: skip
    if backend == "ros":  # before the progress bar: no master is one line
        from rapidbaxter.robot.ros.backend import check_master

        check_master()
    total = len(options.loaded.pieces)
    counts = {"grasps": 0, "missed": 0, "placed": 0}
    with Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("grasps {task.fields[grasps]} · missed {task.fields[missed]} · {task.fields[state]}"),
        console=console,
    ) as progress:  # fmt: skip
        task = progress.add_task(f"{name}: pieces", total=total, grasps=0, missed=0, state="")

        def on_event(e: Any) -> None:
            if e.kind == "grasp":
                counts["grasps"] += 1
                counts["missed"] += e.data.get("result") == "missed"
            elif e.kind == "place" and e.data.get("result") == "success":
                counts["placed"] += bool(e.data.get("final", True))  # not a hand-over
            elif e.kind == "transition":
                progress.update(task, state=f"{e.data['machine']}: {e.data['target']}")
            progress.update(
                task, completed=counts["placed"], grasps=counts["grasps"], missed=counts["missed"]
            )

        def on_view(live: Any) -> None:
            progress.console.print(f"live view: [bold]{live.url}[/bold]")
            if live.options.guarded:
                progress.console.print(
                    f"the view is reachable beyond this computer: its commands need the "
                    f"token [bold]{live.options.token}[/bold]"
                )

        result = run_demo(options, on_event=on_event, on_view=on_view)
    from dataclasses import asdict

    summary = asdict(result)
    files = summary.pop("files")
    lists = ("contacts", "disturbances", "unsorted", "breakdown")
    _pairs(f"demo {name}", {k: v for k, v in summary.items() if k not in lists})
    if result.breakdown:
        parts = sorted(result.breakdown.items(), key=lambda kv: -kv[1])
        console.print("robot time by part: " + ", ".join(f"{k} {v:.1f} s" for k, v in parts))
    for c in summary["contacts"]:
        console.print(f"[yellow]contact[/yellow] at {c['t']} s: {' – '.join(c['bodies'])} "
                      f"({c['depth_mm']} mm)")  # fmt: skip
    for d in summary["disturbances"]:
        console.print(f"[yellow]disturbed[/yellow] at {d['t']} s: {d['piece']} moved "
                      f"{d['moved_mm']} mm, turned {d['turned_deg']}° by {d['by'] or 'nothing seen'}")  # fmt: skip
    for u in summary["unsorted"]:
        console.print(f"[yellow]not sorted[/yellow]: {u['colour']} {u['piece']} at {u['at']} m")
    for k, v in files.items():
        console.print(f"{k}: {v}")
    console.print(f"summary: {out / 'summary.json'}")
    if result.interrupted:
        raise typer.Exit(130)  # as an interrupted program does, after a clean stop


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
        scenario, pieces, seed_base, workers, address, time_limit,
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
    _table(f"campaign {demo} (Wilson 95 %)", rows,
           ["n", "all sorted", "grasps", "reliability", "contacts", "disturbed", "s/grasp"])  # fmt: skip
    for prof, p in report["profiles"].items():
        for mode, m in p["failure_modes"].items():
            console.print(f"[yellow]{prof} {mode}[/yellow]: {m['count']} in {m['episodes']} "
                          f"episodes; replay: {m['replay'][0]}")  # fmt: skip
    console.print(f"report: {out / 'report.md'}")


@app.command("sim-server")
def sim_server(
    scenario: Annotated[
        str, typer.Option(help="scenario YAML file, or a shipped name")
    ] = "rainbow",
    seed: Annotated[int, typer.Option(help="seed of the random pieces and realism draws")] = 0,
    pieces: Annotated[int | None, typer.Option(help="number of random pieces")] = None,
    realism: Annotated[str | None, typer.Option(help="ideal, realistic or harsh")] = None,
    host: Annotated[
        str, typer.Option(help="address to bind and advertise (ROS_IP); loopback by default")
    ] = "127.0.0.1",
    stamp_offset: Annotated[
        float, typer.Option(help="seconds added to every stamp (an unsynchronised robot clock)")
    ] = 0.0,
    duration: Annotated[
        float | None, typer.Option(help="stop after this many seconds (default: until Ctrl-C)")
    ] = None,
    view: Annotated[
        bool, typer.Option("--view", help="watch the served robot live in a browser")
    ] = False,
    view_port: Annotated[int, typer.Option(help="the live view's port")] = 8080,
) -> None:
    """Serve the simulated workcell as a ROS Baxter (Rethink's SDK topics and actions) on
    ROS_MASTER_URI, in real time, for `demo --backend ros`."""
    from rapidbaxter.robot.ros import launch, server
    from rapidbaxter.scenario import load_scenario

    loaded = load_scenario(scenario, seed=seed, pieces=pieces)
    views: list[Any] = []

    def ready(s: Any) -> None:
        uri = os.environ.get("ROS_MASTER_URI", "http://localhost:11311")
        if view:  # watching only: the served robot's clock must not stop
            from rapidbaxter.demos.runner import pieces_truth
            from rapidbaxter.view import LiveView, ViewOptions

            live = LiveView(s.robot, ViewOptions(port=view_port, host=host),
                            truth=pieces_truth(s.robot), controls=False)  # fmt: skip
            views.append(live)
            print(f"live view: {live.url}", file=sys.stderr, flush=True)
        print(f"{launch.READY}: {loaded.name} on ROS_MASTER_URI={uri}", file=sys.stderr,
              flush=True)  # fmt: skip

    try:
        with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C: a clean stop
            server.serve(loaded, seed=seed, realism=realism, host=host,
                         stamp_offset=stamp_offset, duration=duration, ready=ready)  # fmt: skip
    finally:
        for live in views:
            live.close()


@app.command("view")
def view_run(
    run: Annotated[Path, typer.Argument(help="a run's folder (runs/<run>/), as demo wrote it")],
    port: Annotated[int, typer.Option(help="the page's port")] = 8080,
    host: Annotated[str, typer.Option(help="the page's address")] = "127.0.0.1",
) -> None:
    """Replay a finished run in the browser from what it recorded (view.jsonl): scrub
    through its robot time, play it."""
    from rapidbaxter.view import ViewOptions
    from rapidbaxter.view.replay import Replay

    replay = Replay(run, ViewOptions(port=port, host=host))
    rec = replay.recording
    console.print(f"replaying {run} ({rec.frames[-1].t:.1f} s of robot time, "
                  f"{len(rec.frames)} frames): [bold]{replay.url}[/bold] — Ctrl-C to stop")  # fmt: skip
    replay.serve_forever()


@bench_app.command("sim")
def bench_sim(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    seconds: Annotated[float, typer.Option(help="simulated seconds per run")] = 10.0,
    scenario: Annotated[str, typer.Option(help="scenario to simulate")] = "rainbow",
    view: Annotated[
        bool, typer.Option("--view", help="also with the live view serving (and a browser)")
    ] = False,
) -> None:
    """Real-time factor with physics only, and with both hand cameras at 10 Hz (and
    with the live view serving them, and a headless browser drawing it)."""
    from rapidbaxter.bench import sim_rtf

    with console.status("measuring the simulation's real-time factor…"):
        result = sim_rtf.run(seconds=seconds, scenario=scenario, view=view)
    _emit(result, json_file)


@bench_app.command("ik")
def bench_ik(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    n: Annotated[int, typer.Option(min=10, help="random reachable poses per arm")] = 1000,
    seed: Annotated[int, typer.Option(help="seed of the random poses")] = 0,
) -> None:
    """IK success rate and time per arm, against a single-seed solve and TRAC-IK."""
    from rapidbaxter.bench import ik

    with console.status(f"solving {n} random poses per arm with each solver…"):
        result = ik.run(n=n, seed=seed)
    rows = [(f"ours ({side})", r) for side, r in result["arms"].items()]
    rows += list(result["baselines"].items())
    _table("IK: random reachable poses (1 mm, 0.01 rad, within limits)", rows,
           ["success_rate", "median_ms", "p95_ms", "n"])  # fmt: skip
    _emit(result, json_file)


@bench_app.command("planning")
def bench_planning(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    scenes: Annotated[int, typer.Option(min=1, help="random layouts per workcell")] = 8,
    seed: Annotated[int, typer.Option(help="seed of the first layout")] = 0,
) -> None:
    """Tabletop pick-and-place planning: ours against OMPL's defaults and a naive move,
    every plan executed in the simulation and checked for contacts."""
    from rapidbaxter.bench import planning

    with console.status(f"planning and executing {scenes} layouts per workcell…"):
        result = planning.run(scenes=scenes, seed=seed)
    keys = ["success_rate", "median_ms", "p95_ms", "path_length_ratio", "collisions", "n"]
    for title, part in (("dual", result), ("cluttered", result["cluttered"])):
        rows = [(v, part[v]) for v in planning.VARIANTS]
        _table(f"planning: {title} workcell", rows, keys)
    _emit(result, json_file)


@bench_app.command("perception")
def bench_perception(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    views: Annotated[int, typer.Option(min=2, help="camera views (half search, half focus)")] = 24,
    seed: Annotated[int, typer.Option(help="seed of the views")] = 0,
) -> None:
    """Marker detection, filtering and pose error on rendered images with decoys and
    glare; the raw single-frame detections measured beside the filtered ones."""
    from rapidbaxter.bench import perception

    with console.status(f"rendering and detecting {views} views × 8 frames…"):
        result = perception.run(views=views, seed=seed)
    rows = []
    for label, part in (("filtered", result), ("raw", result["raw"])):
        for h in ("search", "focus"):
            e = part["position_error_mm"][h] or {}
            rows.append((f"{label} {h}", {"median_mm": e.get("median"), "p95_mm": e.get("p95"),
                         "orientation_deg": part["orientation_error_deg"][h]}))  # fmt: skip
    _table("perception: pose errors", rows, ["median_mm", "p95_mm", "orientation_deg"])
    _emit(result, json_file)


@bench_app.command("table3")
def bench_table3(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    grasps: Annotated[int, typer.Option(min=1, help="grasps to make (pieces in all)")] = 40,
    seed: Annotated[int, typer.Option(help="seed of the first episode")] = 0,
    scenario: Annotated[
        str, typer.Option(help="scenario YAML file, or a shipped name (with a strip)")
    ] = "rainbow",
    realism: Annotated[
        str | None, typer.Option(help="ideal, realistic or harsh (default: the scenario's)")
    ] = None,
    chart: Annotated[Path, typer.Option(help="bar chart PNG to write")] = Path("runs/table3.png"),
    backend: Annotated[
        str, typer.Option(help="sim, or ros: also the framework through ROS (sim-servers)")
    ] = "sim",
) -> None:
    """The thesis's table 3: the rainbow demo against a naive script (IK-only moves,
    no collision checks, no focus, no marker filtering, no retries) on the same
    episodes."""
    from rapidbaxter.bench import table3

    if backend not in ("sim", "ros"):
        raise typer.BadParameter(f"--backend must be sim or ros, not {backend!r}")
    with console.status(f"sorting {grasps} pieces with the framework, then naively…"):
        result = table3.run(grasps=grasps, seed=seed, scenario=scenario, realism=realism,
                            out=chart.parent / "table3", backend=backend)  # fmt: skip
    columns = tuple(table3.columns(result))
    _pairs(f"table 3 in simulation ({result['scenario']}, {result['realism']})",
           {k: [result[c][k] for c in columns] for k in result["framework"]
            if k != "breakdown"}, columns)  # fmt: skip
    parts = dict.fromkeys(p for c in columns for p in result[c]["breakdown"])
    _pairs("robot seconds per grasp, by part",
           {p: [result[c]["breakdown"].get(p, 0.0) for c in columns] for p in parts},
           columns)  # fmt: skip
    if "start_latency" in result:
        console.print_json(json.dumps({"trajectory start latency": result["start_latency"]}))
    console.print(f"chart: {table3.chart(result, chart)}")
    _emit(result, json_file)


@bench_app.command("dual")
def bench_dual(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    episodes: Annotated[int, typer.Option(min=1, help="seeded episodes per mode")] = 10,
    seed: Annotated[int, typer.Option(help="seed of the first episode")] = 0,
    scenario: Annotated[str, typer.Option(help="scenario YAML file, or a shipped name")] = "dual",
    realism: Annotated[str, typer.Option(help="ideal, realistic or harsh")] = "realistic",
    out: Annotated[
        Path | None, typer.Option(help="folder for the episodes' runs (default: a temporary one)")
    ] = None,
    workers: Annotated[int, typer.Option(min=1, help="episodes run at a time (processes)")] = 1,
) -> None:
    """Both arms in turn (the thesis's dual demo) against both at once (--parallel),
    on the same seeded episodes."""
    from rapidbaxter.bench import dual

    with console.status(f"{episodes} episodes in turn, then {episodes} at once…"):
        result = dual.run(episodes=episodes, seed=seed, scenario=scenario, realism=realism,
                          out=out, workers=workers)  # fmt: skip
    keys = [k for k in result["sequential"] if k not in ("outcomes", "robot_seconds")]
    _pairs(f"dual: in turn and at once ({result['scenario']}, {result['realism']}, "
           f"{episodes} episodes)",
           {k: [result[m][k] for m in dual.MODES] for k in keys}, dual.MODES)  # fmt: skip
    _emit(result, json_file)


def _table(title: str, rows: list[tuple[str, dict[str, Any]]], keys: list[str]) -> None:
    from rich.table import Table

    table = Table(title=title)
    table.add_column("")
    for k in keys:
        table.add_column(k, justify="right")
    for name, r in rows:
        table.add_row(name, *(str(r.get(k, "")) for k in keys))
    console.print(table)


def _pairs(title: str, values: dict[str, Any], columns: tuple[str, ...] = ()) -> None:
    """A table of one figure per row: its value, or with ``columns`` one value each."""
    from rich.table import Table

    table = Table(title=title, show_header=bool(columns))
    table.add_column("", style="bold")
    for c in columns or ("",):
        table.add_column(c, justify="right")
    for k, v in values.items():
        table.add_row(k.replace("_", " "), *(str(x) for x in (v if columns else [v])))
    console.print(table)


def _emit(result: dict[str, Any], json_file: Path | None) -> None:
    """Print the benchmark's JSON on stdout (and write it to ``json_file``)."""
    text = json.dumps(result, indent=2)
    print(text)
    if json_file is not None:
        json_file.parent.mkdir(parents=True, exist_ok=True)
        json_file.write_text(text + "\n")


def main() -> None:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        app()
    except RapidBaxterError as exc:
        console.print(f"[bold red]error:[/bold red] {exc}", soft_wrap=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
