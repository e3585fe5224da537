"""rapidbaxter bench: each benchmark prints JSON with its baseline measured in the same run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from rapidbaxter.cli._app import bench_app, console, emit, pairs, table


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
    emit(result, json_file)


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
    table("IK: random reachable poses (1 mm, 0.01 rad, within limits)", rows,
           ["success_rate", "median_ms", "p95_ms", "n"])  # fmt: skip
    emit(result, json_file)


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
        table(f"planning: {title} workcell", rows, keys)
    emit(result, json_file)


@bench_app.command("perception")
def bench_perception(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    views: Annotated[int, typer.Option(min=2, help="camera views (half search, half focus)")] = 24,
    seed: Annotated[int, typer.Option(help="seed of the views")] = 0,
) -> None:
    """Marker detection, filtering and pose error on rendered images with decoys and
    glare; the raw single-frame detections measured beside the filtered ones, with the
    robot calibrated first (on another layout), uncalibrated, and ideal."""
    from rapidbaxter.bench import perception

    with console.status(f"calibrating, then {views} views × 8 frames, three times…"):
        result = perception.run(views=views, seed=seed)
    rows = []
    for label, part in (
        ("calibrated, filtered", result),
        ("calibrated, raw", result["raw"]),
        ("uncalibrated, filtered", result["uncalibrated"]),
        ("ideal, filtered", result["ideal_reference"]),
    ):
        for h in ("search", "focus"):
            e = part["position_error_mm"][h] or {}
            rows.append((f"{label} {h}", {"median_mm": e.get("median"), "p95_mm": e.get("p95"),
                         "orientation_deg": part["orientation_error_deg"][h]}))  # fmt: skip
    table("perception: pose errors", rows, ["median_mm", "p95_mm", "orientation_deg"])
    pairs("the calibration", result["calibration"])
    emit(result, json_file)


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
    calibrate: Annotated[
        bool,
        typer.Option(
            "--calibrate", help="also the framework with each episode's robot calibrated first"
        ),
    ] = False,
    liveness_timeout: Annotated[
        float | None,
        typer.Option(
            help="ros: wall seconds without joint states before the robot counts as lost "
            "(default 2; raise it on a busy machine)"
        ),
    ] = None,
) -> None:
    """The thesis's table 3: the rainbow demo against a naive script (IK-only moves,
    no collision checks, no focus, no marker filtering, no retries) on the same
    episodes."""
    from rapidbaxter.bench import table3

    if backend not in ("sim", "ros"):
        raise typer.BadParameter(f"--backend must be sim or ros, not {backend!r}")
    with console.status(f"sorting {grasps} pieces with the framework, then naively…"):
        result = table3.run(grasps=grasps, seed=seed, scenario=scenario, realism=realism,
                            out=chart.parent / "table3", backend=backend,
                            calibrate=calibrate,
                            liveness_timeout=liveness_timeout)  # fmt: skip
    columns = tuple(table3.columns(result))
    pairs(f"table 3 in simulation ({result['scenario']}, {result['realism']})",
           {k: [result[c][k] for c in columns] for k in result["framework"]
            if k != "breakdown"}, columns)  # fmt: skip
    parts = dict.fromkeys(p for c in columns for p in result[c]["breakdown"])
    pairs("robot seconds per grasp, by part",
           {p: [result[c]["breakdown"].get(p, 0.0) for c in columns] for p in parts},
           columns)  # fmt: skip
    if "start_latency" in result:
        console.print_json(json.dumps({"trajectory start latency": result["start_latency"]}))
    console.print(f"chart: {table3.chart(result, chart)}")
    emit(result, json_file)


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
    calibrate: Annotated[
        bool,
        typer.Option(
            "--calibrate", help="each seed's robot calibrated first (on a twin), for both modes"
        ),
    ] = False,
) -> None:
    """Both arms in turn (the thesis's dual demo) against both at once (--parallel),
    on the same seeded episodes."""
    from rapidbaxter.bench import dual

    with console.status(f"{episodes} episodes in turn, then {episodes} at once…"):
        result = dual.run(episodes=episodes, seed=seed, scenario=scenario, realism=realism,
                          out=out, workers=workers, calibrate=calibrate)  # fmt: skip
    keys = [k for k in result["sequential"] if k not in ("outcomes", "robot_seconds")]
    pairs(f"dual: in turn and at once ({result['scenario']}, {result['realism']}, "
           f"{episodes} episodes)",
           {k: [result[m][k] for m in dual.MODES] for k in keys}, dual.MODES)  # fmt: skip
    emit(result, json_file)
