"""The progress display of every long run (demonstrations, benchmarks), visible in every setting:
what, done of total, live figures (``stats``), time elapsed and the estimated time left.

A rich bar redraws itself in place, which a terminal shows and a CI log, ``nohup`` or a pipe does
not (rich then prints nothing until the end). :func:`progress` picks by the console: in a terminal
the rich bar (:func:`progress_bar`); otherwise :class:`PlainProgress`, which prints one line when
the work starts, one every ``interval`` seconds while it runs, and one when it ends.

Both have the interface of ``rich.progress.Progress`` where the code uses it: ``add_task``
(with a ``stats`` field), ``update`` (``completed``, ``advance``, ``stats``), ``advance``,
``start``/``stop`` and use as a context manager.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

INTERVAL = 15.0  # seconds between plain progress lines


def progress_bar(console=None):
    """A rich ``Progress`` with the standard columns; each task carries a ``stats`` field (text)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description:>14}"),
        BarColumn(bar_width=30),
        MofNCompleteColumn(),
        TextColumn("{task.fields[stats]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        console=console,
    )


def progress(console=None, interval: float = INTERVAL):
    """The rich bar on a terminal console, plain lines every ``interval`` seconds on any other
    (``None``: rich's default console, standard output)."""
    if console is None:
        from rich import get_console

        console = get_console()
    if console.is_terminal:
        return progress_bar(console)
    return PlainProgress(console, interval)


def duration(seconds: float) -> str:
    """``3725`` -> ``1 h 02 min``; ``75`` -> ``1 min 15 s``; ``8.2`` -> ``8 s``."""
    s = int(round(max(0.0, seconds)))
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60:02d} min"
    if s >= 60:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s} s"


def eta(elapsed: float, done: float, total: float | None) -> float | None:
    """Seconds left at the mean rate so far (None before the first completion or without a total)."""
    if not total or done <= 0:
        return None
    return elapsed / done * max(0.0, total - done)


@dataclass
class _Task:
    description: str
    total: float | None
    completed: float = 0.0
    stats: str = ""


class PlainProgress:
    """Progress as plain lines on ``console`` (a rich Console), for logs and pipes."""

    def __init__(self, console, interval: float = INTERVAL):
        self.console, self.interval = console, interval
        self.tasks: list[_Task] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = time.monotonic()

    def add_task(
        self, description: str, total: float | None = None, completed: float = 0.0, stats: str = "", **_fields
    ) -> int:
        with self._lock:
            self.tasks.append(_Task(description, total, completed, stats))
            return len(self.tasks) - 1

    def update(
        self,
        task: int,
        completed: float | None = None,
        advance: float | None = None,
        stats: str | None = None,
        **_fields,
    ) -> None:
        with self._lock:
            t = self.tasks[task]
            if completed is not None:
                t.completed = completed
            if advance is not None:
                t.completed += advance
            if stats is not None:
                t.stats = stats

    def advance(self, task: int, advance: float = 1.0) -> None:
        self.update(task, advance=advance)

    def line(self, final: bool = False) -> str:
        """One line: every task's count and figures; elapsed time and the first task's ETA."""
        with self._lock:
            elapsed = time.monotonic() - self._t0
            parts = []
            for t in self.tasks:
                count = f"{t.completed:g}/{t.total:g}" if t.total else f"{t.completed:g}"
                pct = f" ({t.completed / t.total:.0%})" if t.total else ""
                parts.append(f"{t.description} {count}{pct}" + (f" {_plain(t.stats)}" if t.stats else ""))
            left = eta(elapsed, self.tasks[0].completed, self.tasks[0].total) if self.tasks else None
        when = f"{duration(elapsed)} elapsed" + ("" if final or left is None else f", ETA {duration(left)}")
        return " · ".join(parts + [when + (" (done)" if final else "")])

    def _print(self, final: bool = False) -> None:
        self.console.print(self.line(final), markup=False, highlight=False, soft_wrap=True)

    def _tick(self) -> None:
        while not self._stop.wait(self.interval):
            self._print()

    def start(self) -> None:
        self._t0 = time.monotonic()
        self._print()
        self._thread = threading.Thread(target=self._tick, name="blind-progress", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
            self._print(final=True)

    def __enter__(self) -> PlainProgress:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _plain(text: str) -> str:
    """Figures without their rich markup (``[green]3 accepted[/]`` -> ``3 accepted``)."""
    from rich.text import Text

    return Text.from_markup(text).plain
