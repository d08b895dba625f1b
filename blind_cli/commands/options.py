"""Options several commands share, range-checked with the scenario schema's own bounds.

A value outside its range is a usage error (one line, exit code 2) before any work starts, and the
same range holds for an option and the scenario setting it overrides (``--demos`` and
``roadmap.demos``), because both read the bound from the schema's field.
"""

from __future__ import annotations

from pathlib import Path
from typing import TypedDict

import typer

from blind_cli.errors import BlindError
from blind_cli.scenario import SEED_MAX, BenchmarkSpec, RoadmapSpec


class IntRange(TypedDict):
    min: int | None
    max: int | None


def field_range(model, name: str) -> IntRange:
    """``{"min": ..., "max": ...}`` of an integer field of a schema model (for ``typer.Option``)."""
    lo = hi = None
    for m in model.model_fields[name].metadata:  # annotated_types' Ge, Gt, Le, Lt (integer bounds)
        if isinstance(ge := getattr(m, "ge", None), int):
            lo = ge
        if isinstance(gt := getattr(m, "gt", None), int):
            lo = gt + 1
        if isinstance(le := getattr(m, "le", None), int):
            hi = le
        if isinstance(lt := getattr(m, "lt", None), int):
            hi = lt - 1
    return {"min": lo, "max": hi}


def seed_option(help: str = "problem seed (default: the scenario's first test seed)"):
    return typer.Option(None, "--seed", "-s", min=0, max=SEED_MAX, help=help)


def max_queries_option():
    return typer.Option(
        None,
        "--max-queries",
        "-q",
        **field_range(BenchmarkSpec, "max_queries"),
        help="max_q of Algorithm 1 (default: the scenario's benchmark.max_queries)",
    )


def demos_option(short: bool = True):
    return typer.Option(
        None,
        "--demos",
        *(["-n"] if short else []),
        **field_range(RoadmapSpec, "demos"),
        help="demonstrations in the task-model roadmap (default: the scenario's roadmap.demos)",
    )


def preset_option():
    return typer.Option(
        None,
        "--preset",
        help="blind (the defaults, measured best) or paper (the paper's protocol: "
        "10 demonstrations as planned, BIRL bound 1); default: the scenario's preset",
    )


def output_directory(path: Path, option: str = "--out", create: bool = True) -> Path:
    """``path`` created as a directory, or one line saying why it cannot be (a file is there, no
    permission). ``create=False``: only the check, before any work (nothing is left behind when the
    command then fails)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise BlindError(f"{option} {path}: is a file, expected a directory (or a path that does not exist yet)")
    missing, ancestor = [], path  # the directories to create, deepest first
    while not ancestor.exists():
        missing.append(ancestor)
        ancestor = ancestor.parent
    made = []
    try:
        for directory in reversed(missing):
            directory.mkdir(exist_ok=True)
            made.append(directory)
    except OSError as exc:
        raise BlindError(f"{option} {path}: cannot create the directory: {exc.strerror or exc}") from None
    finally:
        if not create:  # only the check: made and removed again, so the failure shows before any work
            for directory in reversed(made):
                directory.rmdir()
    return path


def output_file(path: Path, option: str = "--out") -> Path:
    """``path`` to be written as a file: its directory created, and not a directory itself."""
    path = Path(path)
    if path.is_dir():
        raise BlindError(f"{option} {path}: is a directory, expected a file name")
    output_directory(path.parent, option, create=False)
    return path
