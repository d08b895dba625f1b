"""Table I under an imperfect person: BLIND and P-BLIND on fetch_box with each person model.

One benchmark directory per model (``OUT/<model>``), every one on the same roadmap (vetted by the
scenario's own oracle) and the same test problems; then one table: per model and method, success
(accepted AND free on the true scene), unsafe accepted (accepted but colliding), mean queries
(a failure at the cap), each ± its standard error, and the paired BLIND − P-BLIND difference in
success with its z and exact McNemar p (:mod:`blind_cli.benchmark.compare`). Nothing is tuned per
model: every method runs the scenario's settings. ``--second-look``: the robot asks the person
again where an answer decides (``blind benchmark --second-look``, :mod:`blind_cli.second_look`);
the table then also gives her reviews per problem (looks at a proposal, the first included).
Resumes like ``blind benchmark``.

    python benchmarks/bench_noisy_person.py [--problems 100] [--jobs 2] [--models oracle,flip-0.1,...] [-o out/noisy]
    python benchmarks/bench_noisy_person.py --second-look -o out/look
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from blind_cli.benchmark.compare import Outcome, Pool, compare
from blind_cli.benchmark.runner import BenchmarkRun, plan_benchmark, run_benchmark
from blind_cli.benchmark.statistics import capped_queries
from blind_cli.benchmark.store import ResultsStore
from blind_cli.scenario import resolve_scenario

MODELS: dict[str, tuple[str, dict]] = {  # name -> (critic, its options)
    "oracle": ("oracle", {}),
    "flip-0.05": ("noisy-oracle", {"flip_probability": 0.05}),
    "flip-0.1": ("noisy-oracle", {"flip_probability": 0.1}),
    "flip-0.2": ("noisy-oracle", {"flip_probability": 0.2}),
    "psychometric": ("psychometric-oracle", {}),
    "first-bad": ("first-bad-oracle", {}),
}


def stored_pool(run: BenchmarkRun) -> Pool:
    """The run's finished episodes (its config hashes, its seeds) on the problems EVERY method
    finished, so each row of a model is over the same problems and the pairs are paired. Read from
    the store, not its latest run: the methods of a model may have been run by separate commands."""
    wanted = set(run.seeds)
    with ResultsStore.open(run.directory) as store:
        rows = [
            e
            for e in store.episodes()
            if e["error"] is None and run.configs.get(e["method"]) == e["config_hash"] and e["seed"] in wanted
        ]
    seeds = set.intersection(*({e["seed"] for e in rows if e["method"] == m} for m in run.methods))
    rows = [e for e in rows if e["seed"] in seeds]
    queries = capped_queries(
        np.array([bool(e["success"]) for e in rows], dtype=bool),
        np.array([e["queries"] for e in rows]),
        np.array([e["max_queries"] for e in rows]),
    )
    out = Pool([str(run.directory)])
    for e, q in zip(rows, queries):
        outcome = Outcome(bool(e["success"]), bool(e["unsafe"]), float(q), int(e["max_queries"]), e["config_hash"])
        out.outcomes.setdefault(e["method"], {})[(e["scenario"], int(e["seed"]))] = outcome
    return out


def reviews_per_problem(directory: Path, method: str, config: str, seeds: list[int]) -> float:
    """Mean over the run's problems of how often the person looked at a proposal (queries without a
    second look; the store keeps each query's count beside its timings)."""
    with sqlite3.connect(directory / "results.sqlite") as con:
        rows = con.execute(
            "SELECT e.seed, q.timings FROM queries q JOIN episodes e ON e.id = q.episode_id "
            "WHERE e.method = ? AND e.config_hash = ? AND e.error IS NULL",
            (method, config),
        ).fetchall()
    wanted = set(seeds)
    per: dict[int, int] = {}
    for seed, timings in rows:
        if seed in wanted:
            per[seed] = per.get(seed, 0) + int((json.loads(timings) or {}).get("reviews", 1))
    return sum(per.values()) / len(per) if per else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fetch_box")
    ap.add_argument("--methods", default="blind,p-blind")
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--problems", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("-o", "--output", type=Path, default=Path("out/noisy"))
    ap.add_argument("--second-look", action="store_true", help="ask the person again where an answer decides")
    ap.add_argument("--table-only", action="store_true", help="run nothing: the table of what is stored")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown (README's)")
    ap.add_argument("-r", "--roadmap", type=Path, default=None, help="the roadmap (default: built into each directory)")
    args = ap.parse_args()
    console = Console(width=200)
    methods = [m.strip() for m in args.methods.split(",")]
    models = [m.strip() for m in args.models.split(",")]
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise SystemExit(f"--models: unknown {', '.join(unknown)}; available: {', '.join(MODELS)}")

    protocol = "second look" if args.second_look else "first answer taken"
    out = Table(title=f"{args.scenario}: Table I under an imperfect person ({args.problems} problems, {protocol})")
    columns = ("person", "method", "n", "success", "unsafe accepted", "queries", "reviews", "vs " + methods[-1], "wall")
    rows: list[tuple[str, ...]] = []
    for name in columns:
        out.add_column(name, justify="left" if name in ("person", "method") else "right")
    for model in models:
        critic, options = MODELS[model]
        tic = time.perf_counter()
        run = plan_benchmark(
            resolve_scenario(args.scenario),
            ",".join(methods),
            args.problems,
            0,
            None,
            critic,
            args.roadmap,
            args.output / model,
            console=console,
            critic_options=options or None,
            second_look=args.second_look,
        )
        if not args.table_only:
            run_benchmark(run, jobs=args.jobs, console=console)
        wall = time.perf_counter() - tic
        c = compare(stored_pool(run), methods)
        pairs = {p.a: p for p in c.pairs if p.b == methods[-1]}
        for s in c.methods:
            pair = pairs.get(s.method)
            versus = (
                "—"
                if pair is None or not pair.success.diff.se
                else (
                    f"{pair.success.diff.mean:+.3f} ± {pair.success.diff.se:.3f} (z {pair.success.diff.mean / pair.success.diff.se:+.1f}"
                    + (f", p {pair.success.mcnemar_p:.3g})" if pair.success.mcnemar_p is not None else ")")
                )
            )
            row = (
                model,
                s.method,
                str(s.n),
                f"{s.success.mean:.3f} ± {s.success.se:.3f}",
                f"{s.unsafe.mean:.3f} ± {s.unsafe.se:.3f}",
                f"{s.queries.mean:.2f} ± {s.queries.se:.2f}",
                f"{reviews_per_problem(args.output / model, s.method, run.configs[s.method], run.seeds):.1f}",
                versus,
                f"{wall / 60:.1f} min",
            )
            out.add_row(*row, end_section=s is c.methods[-1])
            rows.append(row)
    if args.markdown:  # README's table
        print("| " + " | ".join(columns[:-1]) + " |")
        print("|" + "---|" * (len(columns) - 1))
        for row in rows:
            print("| " + " | ".join(row[:-1]) + " |")
    else:
        console.print(out)


if __name__ == "__main__":
    main()
