"""``validate``, ``scenarios``, ``plugins``: looking at what is there."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from blind_cli import registry
from blind_cli.app import app
from blind_cli.preflight import PROBES
from blind_cli.scenario import bundled_scenarios, read_yaml, resolve_scenario, scenario_errors


def _console() -> Console:
    # piped output (a file, a test runner) gets wide tables rather than truncated module paths
    import sys

    return Console() if sys.stdout.isatty() else Console(width=200)


@app.command()
def validate(
    files: list[Path] = typer.Argument(..., help="scenario YAML files"),
    deep: bool = typer.Option(
        False,
        "--deep",
        help="also sample the first test and training problems: regions no IK "
        "reaches, a camera that senses nothing (seconds per file)",
    ),
) -> None:
    """Check scenario files and report every error found in each."""
    bad = 0
    for f in files:
        scenario, errors = scenario_errors(resolve_scenario(str(f)))
        warnings: list[str] = []
        if deep and not errors:
            errors, warnings = _deep_errors(scenario)
        for line in warnings:
            typer.echo(f"warning: {line}", err=True)
        if errors:
            bad += 1
            for line in errors:
                typer.echo(line, err=True)
        else:
            typer.echo(f"{f}: ok" + (f" (sampled {PROBES} test and {PROBES} training problems)" if deep else ""))
    if bad:
        raise typer.Exit(2)


def _deep_errors(scenario) -> tuple[list[str], list[str]]:
    from blind_cli.errors import BlindError
    from blind_cli.preflight import deep_check
    from blind_cli.world.problems import load_robot

    try:
        return deep_check(scenario, load_robot(scenario))
    except BlindError as exc:  # e.g. a robot whose files are missing, a sensing estimate above the limit
        return [str(exc)], []


@app.command()
def scenarios() -> None:
    """List the bundled scenarios."""
    table = Table("name", "description", "path")
    for name, path in bundled_scenarios().items():
        table.add_row(name, escape(str(read_yaml(path).get("description", "")).strip()), str(path))
    _console().print(table)


@app.command()
def plugins() -> None:
    """List every registered planner, critic, learner and robot, and whether it loads."""
    table = Table("kind", "name", "module:attr", "distribution", "status")
    for kind in registry.KINDS:
        for name, same in sorted(registry.scan(kind).items()):
            for p in same:
                state = registry.status(p) if len(same) == 1 else "error: duplicate name"
                table.add_row(
                    kind[:-1],
                    name,
                    p.value,
                    p.distribution,
                    "[green]ok[/]" if state == "ok" else f"[red]broken[/]: {escape(state)}",
                )
    _console().print(table)
