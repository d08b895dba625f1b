"""``blind compare``: methods compared across benchmark result directories, with standard errors
and paired tests (the statistics are in :mod:`blind_cli.benchmark.statistics`)."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console

from blind_cli.app import app


@app.command()
def compare(
    directories: list[Path] = typer.Argument(..., help="benchmark results directories (or their results.sqlite)"),
    methods: str = typer.Option(
        None, "--methods", "-m", help="comma-separated methods, in this order (default: every method found)"
    ),
    as_json: bool = typer.Option(False, "--json", help="print the comparison as JSON instead of tables"),
) -> None:
    """Pooled success and queries per method (± standard error) and paired differences with tests."""
    from blind_cli.benchmark.compare import compare as compare_methods, comparison_json, pool, tables

    wanted = [m.strip() for m in methods.split(",") if m.strip()] if methods else None
    result = compare_methods(pool(directories), wanted)
    if as_json:
        print(json.dumps(comparison_json(result), indent=2))
        return
    console = Console()  # made here, so it takes the terminal's width at the time of the call
    console.print("pooled: " + ", ".join(result.directories))
    for t in tables(result):
        console.print(t)
    for note in result.notes:
        console.print(f"note: {note}")
