"""The command line's application, its console and its tables."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import Any

import typer
from rich.console import Console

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


def table(title: str, rows: list[tuple[str, dict[str, Any]]], keys: list[str]) -> None:
    from rich.table import Table

    table = Table(title=title)
    table.add_column("")
    for k in keys:
        table.add_column(k, justify="right")
    for name, r in rows:
        table.add_row(name, *(str(r.get(k, "")) for k in keys))
    console.print(table)


def pairs(title: str, values: dict[str, Any], columns: tuple[str, ...] = ()) -> None:
    """A table of one figure per row: its value, or with ``columns`` one value each."""
    from rich.table import Table

    table = Table(title=title, show_header=bool(columns))
    table.add_column("", style="bold")
    for c in columns or ("",):
        table.add_column(c, justify="right")
    for k, v in values.items():
        table.add_row(k.replace("_", " "), *(str(x) for x in (v if columns else [v])))
    console.print(table)


def emit(result: dict[str, Any], json_file: Path | None) -> None:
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
