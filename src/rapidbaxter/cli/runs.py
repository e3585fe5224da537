"""The commands that run the robot: scene, demo, sim-server, and view (a replay)."""

from __future__ import annotations

import contextlib
import json
import os
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from rapidbaxter.cli._app import app, console, pairs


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
    calibration: Annotated[
        Path | None,
        typer.Option(help="the robot's calibration file (from `rapidbaxter calibrate`)"),
    ] = None,
    liveness_timeout: Annotated[
        float | None,
        typer.Option(
            help="ros: wall seconds without joint states before the robot counts as lost "
            "(default 2)"
        ),
    ] = None,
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
        calibration=calibration, liveness_timeout=liveness_timeout,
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
    pairs(f"demo {name}", {k: v for k, v in summary.items() if k not in lists})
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
            from rapidbaxter.demos.referee import pieces_truth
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
