"""The progress display of every long run (demonstrations, benchmarks): what, a bar, done of
total, live figures (``stats``), time elapsed and the estimated time left."""

from __future__ import annotations


def progress_bar(console=None):
    """A rich ``Progress`` with the standard columns; each task carries a ``stats`` field (text)."""
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                               TimeRemainingColumn)

    return Progress(TextColumn("{task.description:>14}"), BarColumn(bar_width=30), MofNCompleteColumn(),
                    TextColumn("{task.fields[stats]}"), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                    console=console)
