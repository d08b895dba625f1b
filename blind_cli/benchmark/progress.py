"""The benchmark's live progress: a rich bar with ETA (:class:`LiveBar`) and one line per method with its
success count (:class:`ProgressBar`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.benchmark.runner import BenchmarkRun


class LiveBar:
    """A rich progress bar with ETA over ``todo`` jobs, lines added by the caller (``add``); silent
    without a console. A context manager: the bar shows while inside."""

    def __init__(self, todo: int, console):
        self.progress = None
        if console is None:
            return
        from blind_cli.progress import progress

        self.progress = progress(console)  # a rich bar in a terminal, plain lines in a log or a pipe
        self.total = self.progress.add_task("this run", total=todo, stats="")

    def __enter__(self):
        if self.progress is not None:
            self.progress.start()
        return self

    def __exit__(self, *exc):
        if self.progress is not None:
            self.progress.stop()


class ProgressBar(LiveBar):
    """A rich progress bar with ETA, and one line per method with its live success count."""

    def __init__(
        self, run: BenchmarkRun, counts: dict[str, dict[str, int]], crashed: set[tuple[int, str]], todo: int, console
    ):
        super().__init__(todo, console)
        self.run, self.counts, self.crashed = run, counts, set(crashed)
        if self.progress is None:
            return
        n = len(run.seeds)
        self.tasks = {
            m: self.progress.add_task(m, total=n, completed=counts[m]["done"], stats=self._stats(m))
            for m in run.methods
        }

    def _stats(self, m: str) -> str:
        c = self.counts[m]
        finished = c["done"] - c["err"]
        rate = f" ({c['ok'] / finished:.0%})" if finished else ""
        err = f" [red]{c['err']} errors[/]" if c["err"] else ""
        return f"[green]{c['ok']} accepted[/]{rate}{err}"

    def advance(self, row: dict[str, Any]) -> None:
        c = self.counts[row["method"]]
        if (row["seed"], row["method"]) in self.crashed:  # its old error row was just replaced
            self.crashed.discard((row["seed"], row["method"]))
            c["done"] -= 1
            c["err"] -= 1
        c["done"] += 1
        c["ok"] += int(bool(row["success"]) and row["error"] is None)
        c["err"] += int(row["error"] is not None)
        if self.progress is None:
            return
        self.progress.update(
            self.tasks[row["method"]], completed=min(c["done"], len(self.run.seeds)), stats=self._stats(row["method"])
        )
        self.progress.advance(self.total)
