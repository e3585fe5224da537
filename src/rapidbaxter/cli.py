"""The ``rapidbaxter`` command line."""

from __future__ import annotations

import json
import logging
import os
import sys
from pathlib import Path
from typing import Annotated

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
    help="Benchmarks: each prints JSON with a baseline measured in the same run."
)
app.add_typer(bench_app, name="bench")
console = Console(stderr=True)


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


@bench_app.command("sim")
def bench_sim(
    json_file: Annotated[
        Path | None, typer.Option("--json", help="also write the JSON here")
    ] = None,
    seconds: Annotated[float, typer.Option(help="simulated seconds per run")] = 10.0,
    scenario: Annotated[str, typer.Option(help="scenario to simulate")] = "rainbow",
) -> None:
    """Real-time factor with physics only, and with both hand cameras at 10 Hz."""
    from rapidbaxter.bench import sim_rtf

    with console.status("measuring the simulation's real-time factor…"):
        result = sim_rtf.run(seconds=seconds, scenario=scenario)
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
        console.print(f"[bold red]error:[/bold red] {exc}")
        sys.exit(2)


if __name__ == "__main__":
    main()
