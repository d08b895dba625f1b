"""Table I and Fig. 4 of the paper from a results store: per method queries, success rate, time.

Conventions (the paper's): a problem is a failure when no trajectory was accepted within
``max_queries``, and (ours) when the accepted trajectory collides on the true scene: success is
accepted AND free, and an accepted colliding trajectory is counted apart as "unsafe accepted"
(the oracle never accepts one; a person, or a model of one, can); in the mean and the box plot a failure counts AT THE CAP, as Fig. 4 draws it
(the paper's Table I is consistent with that: P-TrajOpt's 7.88 at 24 % success needs ~1.2
queries on its successes). The mean over solved problems only is printed beside it when the
two differ. ``±`` is the sample standard deviation (ddof = 1). Episodes that crashed (an
exception in the worker) are not counted; the table shows how many there were.
"""

from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from blind_cli.benchmark.statistics import capped_queries, mean_std
from blind_cli.benchmark.store import EPISODE_COLUMNS, ResultsStore
from blind_cli.errors import BlindError

CONVENTION = (
    "success: accepted and free on the true scene; unsafe: accepted but colliding (a failure); "
    "failures counted at max_queries (as Fig. 4 draws them); std is the sample std (ddof=1)"
)


@dataclass(frozen=True)
class MethodSummary:
    method: str
    n: int  # finished episodes (errors excluded)
    n_errors: int
    success_rate: float | None  # accepted and free on the true scene
    unsafe_accepted: int  # accepted, yet colliding on the true scene (failures too)
    unsafe_rate: float | None
    queries_mean: float | None  # failures at the cap
    queries_std: float | None
    queries_mean_solved: float | None  # solved problems only
    queries_std_solved: float | None
    plan_time_median_s: float | None  # one planner call (Alg. 1 line 4)
    episode_time_median_s: float | None
    peak_memory_mb_max: float | None
    max_queries: int | None
    config_hash: str


@dataclass
class Selection:
    """The episodes a report covers: those of the latest benchmark run's configurations."""

    episodes: list[dict[str, Any]]
    methods: list[str]  # report order
    other: int  # episodes in the store under other configurations, not shown
    scenario: str


def select(store: ResultsStore, seeds: list[int] | None = None) -> Selection:
    """The episodes of the latest run's (method, config hash) pairs; ``seeds`` narrows them further."""
    meta = store.meta()
    run = store.get_meta("last_run")
    if run is None:
        raise BlindError(f"{store.path}: no benchmark has run into this store yet")
    configs: dict[str, str] = run["configs"]
    everything = store.episodes()
    chosen = [
        e for e in everything if configs.get(e["method"]) == e["config_hash"] and (seeds is None or e["seed"] in seeds)
    ]
    if not chosen:
        raise BlindError(f"{store.path}: no finished episodes yet (run `blind benchmark` again to resume)")
    present = {e["method"] for e in chosen}
    methods = [m for m in run["methods"] if m in present]
    other = sum(configs.get(e["method"]) != e["config_hash"] for e in everything)
    return Selection(chosen, methods, other, meta.get("scenario", "?"))


def summarize(store: ResultsStore, selection: Selection) -> dict[str, MethodSummary]:
    """Per method: the numbers of Table I, plus times and errors."""
    plan_times = _plan_times(store, [e["id"] for e in selection.episodes if e["error"] is None])
    out = {}
    for method in selection.methods:
        rows = [e for e in selection.episodes if e["method"] == method]
        ok = [e for e in rows if e["error"] is None]
        success = np.array([bool(e["success"]) for e in ok], dtype=bool)
        queries = np.array([e["queries"] for e in ok], dtype=float)
        cap = np.array([e["max_queries"] for e in ok], dtype=float)
        mean, std = mean_std(capped_queries(success, queries, cap))
        mean_s, std_s = mean_std(queries[success])
        plan = np.concatenate([plan_times.get(e["id"], np.zeros(0)) for e in ok]) if ok else np.zeros(0)
        total = np.array([e["total_time"] for e in ok if e["total_time"] is not None])
        memory = [e["peak_memory_mb"] for e in rows if e["peak_memory_mb"] is not None]
        caps = {e["max_queries"] for e in ok}
        out[method] = MethodSummary(
            method=method,
            n=len(ok),
            n_errors=len(rows) - len(ok),
            success_rate=float(success.mean()) if len(ok) else None,
            unsafe_accepted=int(sum(bool(e["unsafe"]) for e in ok)),
            unsafe_rate=float(np.mean([bool(e["unsafe"]) for e in ok])) if len(ok) else None,
            queries_mean=mean,
            queries_std=std,
            queries_mean_solved=mean_s,
            queries_std_solved=std_s,
            plan_time_median_s=float(np.median(plan)) if len(plan) else None,
            episode_time_median_s=float(np.median(total)) if len(total) else None,
            peak_memory_mb_max=max(memory) if memory else None,
            max_queries=caps.pop() if len(caps) == 1 else None,
            config_hash=rows[0]["config_hash"],
        )
    return out


def _plan_times(store: ResultsStore, ids: list[int]) -> dict[int, np.ndarray]:
    out: dict[int, list[float]] = {}
    for chunk in range(0, len(ids), 500):  # SQLite's limit on bound parameters
        part = ids[chunk : chunk + 500]
        cur = store.conn.execute(
            f"SELECT episode_id, timings FROM queries WHERE episode_id IN ({', '.join('?' * len(part))})", part
        )
        for eid, timings in cur:
            t = json.loads(timings or "{}").get("plan")
            if t is not None:
                out.setdefault(eid, []).append(float(t))
    return {k: np.array(v) for k, v in out.items()}


def _fmt(mean: float | None, std: float | None) -> str:
    return "—" if mean is None else f"{mean:.2f} ± {std:.2f}"


def table(summary: dict[str, MethodSummary], scenario: str):
    """A rich table shaped like the paper's Table I."""
    from rich import box
    from rich.table import Table

    both = any(s.queries_mean_solved is not None and s.queries_mean != s.queries_mean_solved for s in summary.values())
    caps = {s.max_queries for s in summary.values()}
    cap = caps.pop() if len(caps) == 1 else None
    t = Table(
        title=f"{scenario}: human queries and success rate (Table I)",
        box=box.SIMPLE_HEAD,
        collapse_padding=True,
        pad_edge=False,
        caption="success: accepted and free on the true scene; unsafe: accepted but colliding (a failure); "
        f"queries: mean ± sample std, a failure counted at the cap{f' ({cap})' if cap else ''}"
        + ("; solved only: over accepted problems" if both else "")
        + "; times: median per planner call and per episode; memory: largest worker peak resident set",
        caption_justify="left",
    )
    t.add_column("method", style="bold", no_wrap=True)
    t.add_column("n", justify="right")
    t.add_column("queries", justify="right", no_wrap=True)
    if both:
        t.add_column("solved only", justify="right", no_wrap=True)
    t.add_column("success", justify="right")
    t.add_column("unsafe", justify="right")
    t.add_column("plan", justify="right", no_wrap=True)
    t.add_column("episode", justify="right", no_wrap=True)
    t.add_column("errors", justify="right")
    t.add_column("memory", justify="right", no_wrap=True)
    for s in summary.values():
        cells = [s.method, str(s.n), _fmt(s.queries_mean, s.queries_std)]
        if both:
            cells.append(_fmt(s.queries_mean_solved, s.queries_std_solved))
        cells += [
            "—" if s.success_rate is None else f"{s.success_rate:.2f}",
            f"[red]{s.unsafe_accepted}[/]" if s.unsafe_accepted else "0",
            "—" if s.plan_time_median_s is None else f"{s.plan_time_median_s:.2f} s",
            "—" if s.episode_time_median_s is None else f"{s.episode_time_median_s:.1f} s",
            f"[red]{s.n_errors}[/]" if s.n_errors else "0",
            "—" if s.peak_memory_mb_max is None else f"{s.peak_memory_mb_max:.0f} MB",
        ]
        t.add_row(*cells)
    return t


def summary_json(summary: dict[str, MethodSummary], scenario: str) -> dict[str, Any]:
    return {
        "scenario": scenario,
        "convention": CONVENTION,
        "methods": {m: {k: v for k, v in asdict(s).items() if k != "method"} for m, s in summary.items()},
    }


def write_report(store: ResultsStore, directory: Path, seeds: list[int] | None = None, console=None) -> dict[str, Any]:
    """Table I on the console; ``summary.json``, ``episodes.csv`` and ``queries.png`` (Fig. 4) in ``directory``."""
    from blind_cli.viz.benchmark import queries_boxplot

    selection = select(store, seeds)
    summary = summarize(store, selection)
    out = summary_json(summary, selection.scenario)
    directory = Path(directory)
    (directory / "summary.json").write_text(json.dumps(out, indent=2) + "\n")
    with open(directory / "episodes.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["id", *EPISODE_COLUMNS])
        writer.writeheader()
        writer.writerows(selection.episodes)
    queries_boxplot(
        selection.episodes,
        selection.methods,
        directory / "queries.png",
        title=f"{selection.scenario}: human queries until a safe path (Fig. 4)",
    )
    if console is not None:
        console.print(table(summary, selection.scenario))
        if selection.other:
            console.print(f"({selection.other} episodes of other configurations in {store.path} not shown)")
        console.print(f"wrote {directory / 'summary.json'}, {directory / 'episodes.csv'}, {directory / 'queries.png'}")
    return out
