"""The paper's whole experiment: ``blind benchmark --methods all`` on fetch_box (100 problems).

Prints the wall time, Table I (per method) and the peak memory of each worker process.
Long: 100 problems × 4 methods × up to 10 queries. It resumes like the command does, so an
interrupted run can be continued; ``--fresh`` starts the results over (the roadmap is kept).

    python benchmarks/bench_benchmark.py [--problems 100] [--jobs J] [-o out/bench/benchmark] [--fresh]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from blind_cli.benchmark.report import select, summarize, table
from blind_cli.benchmark.store import DB_NAME, ResultsStore


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fetch_box")
    ap.add_argument("--problems", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("-o", "--output", type=Path, default=Path("out/bench/benchmark"))
    ap.add_argument("--fresh", action="store_true", help="delete the results store first (keeps the roadmap)")
    args = ap.parse_args()
    console = Console()

    if args.fresh:
        for suffix in ("", "-wal", "-shm"):
            (args.output / (DB_NAME + suffix)).unlink(missing_ok=True)
    before = 0
    if (args.output / DB_NAME).exists():
        with ResultsStore.open(args.output) as store:
            before = len(store.episodes("error IS NULL"))

    cmd = [
        sys.executable,
        "-m",
        "blind_cli.cli",
        "benchmark",
        args.scenario,
        "--methods",
        "all",
        "--problems",
        str(args.problems),
        "-o",
        str(args.output),
    ]
    if args.jobs:
        cmd += ["--jobs", str(args.jobs)]
    console.print("$ " + " ".join(cmd))
    t0 = time.perf_counter()
    rc = subprocess.call(cmd)
    wall = time.perf_counter() - t0
    if rc != 0:
        sys.exit(rc)

    with ResultsStore.open(args.output) as store:
        selection = select(store)
        summary = summarize(store, selection)
        ran = len(store.episodes("error IS NULL")) - before
        console.print()
        console.print(table(summary, selection.scenario))
        console.print(
            f"wall time {wall:.1f} s for the {ran} episodes run now (roadmap build included; "
            f"{wall / max(ran, 1):.1f} s of wall time per episode)"
        )

        workers = Table(
            "worker",
            "episodes",
            "peak memory (MiB)",
            "episode time median (s)",
            title="per-worker peak memory (getrusage ru_maxrss)",
        )
        rows = store.conn.execute(
            "SELECT worker, COUNT(*), MAX(peak_memory_mb) FROM episodes WHERE worker IS NOT NULL GROUP BY worker "
            "ORDER BY worker"
        ).fetchall()
        for worker, n, peak in rows:
            times = sorted(
                t
                for (t,) in store.conn.execute(
                    "SELECT total_time FROM episodes WHERE worker = ? AND total_time IS NOT NULL", (worker,)
                )
            )
            median = times[len(times) // 2] if times else float("nan")
            workers.add_row(worker, str(n), f"{peak:.0f}", f"{median:.1f}")
        console.print(workers)


if __name__ == "__main__":
    main()
