"""Methods compared across one or more benchmark result directories (``blind compare``).

The episodes of every directory's latest run (what ``blind report`` shows, :func:`select`) are
pooled; a problem is identified by (scenario, seed), so the windows ``--seed 0``, ``--seed 100``,
``--seed 200`` of one scenario pool into 300 problems, and an episode found in two directories
(same scenario, seed and method) counts once. Per method: n, success rate and mean queries, each
± its standard error, a failure counted at its episode's cap as Table I does
(:func:`capped_queries`). Per pair of methods: the paired differences on the problems both
finished (common random numbers make those comparable) and paired tests. The formulas are in
:mod:`blind_cli.benchmark.statistics`. Episodes that crashed are left out, and counted.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

from blind_cli.benchmark.report import select
from blind_cli.benchmark.statistics import (
    Estimate,
    PairedQueries,
    PairedSuccess,
    capped_queries,
    mean_se,
    paired_queries,
    paired_success,
    proportion_se,
)
from blind_cli.benchmark.store import ResultsStore
from blind_cli.errors import BlindError

CONVENTION = (
    "success: accepted and free on the true scene; unsafe: accepted but colliding; "
    "queries: a failure counted at its max_queries; ± one standard error (s/√n; success: "
    "√(p(1−p)/n)); pairs: A − B on the problems both finished, paired t-test and Wilcoxon "
    "signed-rank for queries, exact McNemar for success (two-sided p)"
)

Problem = tuple[str, int]  # (scenario, seed)


@dataclass(frozen=True)
class Outcome:
    """One finished episode, as a comparison reads it."""

    success: bool  # accepted and free on the true scene
    unsafe: bool  # accepted, yet colliding on the true scene
    queries: float  # failures at the cap
    max_queries: int
    config_hash: str


@dataclass
class Pool:
    """Finished episodes of several stores, one per (method, problem)."""

    directories: list[str]
    outcomes: dict[str, dict[Problem, Outcome]] = field(default_factory=dict)  # method -> problem -> outcome
    errors: dict[str, int] = field(default_factory=dict)
    duplicates: int = 0  # episodes met again in a later directory (the first is kept)
    disagreeing: int = 0  # of those, how many had another outcome or configuration

    @property
    def methods(self) -> list[str]:
        return list(self.outcomes)


def pool(directories: Iterable[Path]) -> Pool:
    """The latest run's episodes of each results directory, pooled by (method, scenario, seed)."""
    directories = [Path(d) for d in directories]
    if not directories:
        raise BlindError("compare: give at least one benchmark results directory")
    out = Pool([str(d) for d in directories])
    for directory in directories:
        with ResultsStore.open(directory) as store:
            selection = select(store)
        episodes = selection.episodes
        for method in selection.methods:  # the run's order, not the order its episodes finished in
            out.outcomes.setdefault(method, {})
        for e in episodes:
            out.outcomes.setdefault(e["method"], {})
            out.errors[e["method"]] = out.errors.get(e["method"], 0) + (e["error"] is not None)
        finished = [e for e in episodes if e["error"] is None]
        capped = capped_queries(
            np.array([bool(e["success"]) for e in finished], dtype=bool),
            np.array([e["queries"] for e in finished]),
            np.array([e["max_queries"] for e in finished]),
        )
        for e, queries in zip(finished, capped):
            method, problem = e["method"], (e["scenario"], int(e["seed"]))
            outcome = Outcome(
                bool(e["success"]), bool(e["unsafe"]), float(queries), int(e["max_queries"]), e["config_hash"]
            )
            seen = out.outcomes[method].get(problem)
            if seen is None:
                out.outcomes[method][problem] = outcome
            else:
                out.duplicates += 1
                out.disagreeing += seen != outcome
    return out


@dataclass(frozen=True)
class MethodStats:
    method: str
    n: int
    errors: int
    success: Estimate  # accepted and free on the true scene
    unsafe: Estimate  # accepted but colliding
    queries: Estimate  # failures at the cap
    max_queries: list[int]  # the caps met (one, normally)
    configurations: int  # distinct config hashes pooled


@dataclass(frozen=True)
class PairStats:
    a: str
    b: str
    n: int  # common problems
    queries: PairedQueries  # a − b
    success: PairedSuccess  # a − b
    unsafe: PairedSuccess  # a − b in accepted-but-colliding


@dataclass
class Comparison:
    directories: list[str]
    methods: list[MethodStats]
    pairs: list[PairStats]
    notes: list[str]


def method_stats(pool: Pool, method: str) -> MethodStats:
    """n, success ± s.e. and mean capped queries ± s.e. of one method over the pool."""
    rows = list(pool.outcomes.get(method, {}).values())
    return MethodStats(
        method=method,
        n=len(rows),
        errors=pool.errors.get(method, 0),
        success=proportion_se([r.success for r in rows]),
        unsafe=proportion_se([r.unsafe for r in rows]),
        queries=mean_se([r.queries for r in rows]),
        max_queries=sorted({r.max_queries for r in rows}),
        configurations=len({r.config_hash for r in rows}),
    )


def pair_stats(pool: Pool, a: str, b: str) -> PairStats:
    """Paired differences a − b on the problems both methods finished, in a fixed (scenario, seed) order."""
    ra, rb = pool.outcomes.get(a, {}), pool.outcomes.get(b, {})
    common = sorted(set(ra) & set(rb))
    return PairStats(
        a=a,
        b=b,
        n=len(common),
        queries=paired_queries([ra[p].queries for p in common], [rb[p].queries for p in common]),
        success=paired_success([ra[p].success for p in common], [rb[p].success for p in common]),
        unsafe=paired_success([ra[p].unsafe for p in common], [rb[p].unsafe for p in common]),
    )


def compare(pool: Pool, methods: list[str] | None = None) -> Comparison:
    """Every method's pooled figures and every pair's paired differences (pairs in the given order)."""
    methods = list(pool.methods) if not methods else methods
    unknown = [m for m in methods if m not in pool.outcomes]
    if unknown:
        raise BlindError(
            f"compare: no episodes of {', '.join(unknown)} in {', '.join(pool.directories)} "
            f"(methods there: {', '.join(pool.methods) or 'none'})"
        )
    stats = [method_stats(pool, m) for m in methods]
    notes = []
    for s in stats:
        if s.configurations > 1:
            notes.append(f"{s.method}: episodes of {s.configurations} different configurations pooled")
        if len(s.max_queries) > 1:
            notes.append(
                f"{s.method}: episodes with different max_queries pooled ({', '.join(map(str, s.max_queries))})"
            )
    if pool.duplicates:
        notes.append(
            f"{pool.duplicates} episodes found in more than one directory were counted once"
            + (f" ({pool.disagreeing} of them differed: another outcome or configuration)" if pool.disagreeing else "")
        )
    pairs = [pair_stats(pool, a, b) for a, b in combinations(methods, 2)]
    return Comparison(pool.directories, stats, pairs, notes)


def comparison_json(c: Comparison) -> dict[str, Any]:
    """The comparison as plain JSON-able data."""
    return {
        "directories": c.directories,
        "convention": CONVENTION,
        "methods": {s.method: {k: v for k, v in asdict(s).items() if k != "method"} for s in c.methods},
        "pairs": [asdict(p) for p in c.pairs],
        "notes": c.notes,
    }


def _pm(e: Estimate, digits: int = 2) -> str:
    return "—" if e.mean is None else f"{e.mean:+.{digits}f} ± {e.se:.{digits}f}"


def _p(p: float | None) -> str:
    return "—" if p is None else f"{p:.2g}" if p < 0.001 else f"{p:.3f}"


def tables(c: Comparison):
    """Two rich tables: per method, and per pair of methods (the two query tests, success, and unsafe when they differ)."""
    from rich import box
    from rich.console import JustifyMethod
    from rich.table import Table

    per = Table(
        title=f"pooled over {len(c.directories)} result director{'y' if len(c.directories) == 1 else 'ies'}",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        caption="± one standard error; success: accepted and free on the true scene; unsafe: accepted "
        "but colliding; queries: a failure counted at its cap",
        caption_justify="left",
    )
    columns: tuple[tuple[str, JustifyMethod], ...] = (
        ("method", "left"),
        ("n", "right"),
        ("errors", "right"),
        ("success", "right"),
        ("unsafe", "right"),
        ("queries", "right"),
    )
    for name, justify in columns:
        per.add_column(name, justify=justify, no_wrap=True)
    for m in c.methods:
        per.add_row(
            m.method,
            str(m.n),
            str(m.errors),
            _pm(m.success).lstrip("+"),
            _pm(m.unsafe, 3).lstrip("+"),
            _pm(m.queries).lstrip("+"),
        )
    pairs = Table(
        title="paired differences A − B on the problems both finished",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        caption="z = difference / its standard error; p two-sided; McNemar b/c: problems solved by A only / by B only",
        caption_justify="left",
    )
    columns = (
        ("A − B", "left"),
        ("n", "right"),
        ("", "left"),
        ("difference", "right"),
        ("z", "right"),
        ("test", "left"),
        ("p", "right"),
    )
    for name, justify in columns:
        pairs.add_column(name, justify=justify, no_wrap=True)
    for p in c.pairs:
        q, s = p.queries, p.success
        pairs.add_row(f"{p.a} − {p.b}", str(p.n), "queries", _pm(q.diff), _z(q.diff), "paired t", _p(q.t_p))
        pairs.add_row("", "", "", "", "", "Wilcoxon", _p(q.wilcoxon_p))
        pairs.add_row(
            "",
            "",
            "success",
            _pm(s.diff, 3),
            _z(s.diff),
            f"McNemar {s.only_a}/{s.only_b}",
            _p(s.mcnemar_p),
            end_section=not (p.unsafe.only_a or p.unsafe.only_b),
        )
        u = p.unsafe
        if u.only_a or u.only_b:  # only where a person (model) accepted a colliding trajectory
            pairs.add_row(
                "",
                "",
                "unsafe",
                _pm(u.diff, 3),
                _z(u.diff),
                f"McNemar {u.only_a}/{u.only_b}",
                _p(u.mcnemar_p),
                end_section=True,
            )
    return per, pairs


def _z(e: Estimate) -> str:
    return "—" if e.mean is None or not e.se else f"{e.mean / e.se:+.1f}"
