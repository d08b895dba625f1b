"""Why a method needs the queries it needs on a scenario: per-query figures from a benchmark store.

For each method of ``DIR/results.sqlite`` (``blind benchmark ... -o DIR``), over its episodes:
the queries a problem took (a failure at its cap), the share of first queries accepted, the
acceptance of the later ones, and of every guided query: how many guidance poses it had (a route
along one demonstration has all of its key poses; fewer is a shortcut through a cross edge or a
start/goal edge deep into a demonstration), how many of its edges the critic called bad, and
whether it repeated a route the same episode had already proposed. Medians and means, from the
stored rows only (nothing is re-planned).

    python benchmarks/why_variant.py out/panda_box [--methods blind,p-blind,r-blind]
"""

from __future__ import annotations

import argparse
import json
import sqlite3
from collections import defaultdict
from pathlib import Path

import numpy as np


def episodes(store: Path, methods: list[str] | None) -> dict[str, list[dict]]:
    """method → its episodes, each with its queries in order (accepted, poses, bad units, route)."""
    db = sqlite3.connect(store)
    out: dict[str, list[dict]] = defaultdict(list)
    rows = db.execute(
        "select id, seed, method, success, queries, max_queries from episodes where error is null order by seed"
    ).fetchall()
    for eid, seed, method, success, queries, cap in rows:
        if methods and method not in methods:
            continue
        qs = []
        for accepted, guidance, labels in db.execute(
            "select accepted, guidance, labels from queries where episode_id = ? order by query_index", (eid,)
        ):
            poses = json.loads(guidance) if guidance else []
            route = tuple(tuple(np.round(p["position"], 4)) for p in poses)
            qs.append({"accepted": bool(accepted), "poses": len(poses), "bad": _bad_runs(labels), "route": route})
        out[method].append({"seed": seed, "success": bool(success), "queries": queries if success else cap, "q": qs})
    return dict(out)


def _bad_runs(labels: str | None) -> int:
    """Runs of consecutive bad trajectory segments (one per guidance edge called bad, about)."""
    if not labels:
        return 0
    bad = [not v for v in json.loads(labels)]
    return sum(1 for i, b in enumerate(bad) if b and (i == 0 or not bad[i - 1]))


def summarise(method: str, eps: list[dict]) -> dict:
    queries = np.array([e["queries"] for e in eps], float)
    first = [e["q"][0] for e in eps if e["q"]]
    later = [q for e in eps for q in e["q"][1:]]
    guided = [q for e in eps for q in e["q"] if q["poses"]]
    repeats = sum(
        q["route"] in {p["route"] for p in e["q"][:i]} for e in eps for i, q in enumerate(e["q"]) if i and q["poses"]
    )
    by_poses: dict[int, list[bool]] = defaultdict(list)
    for q in guided:
        by_poses[q["poses"]].append(q["accepted"])
    return {
        "method": method,
        "n": len(eps),
        "success": float(np.mean([e["success"] for e in eps])),
        "queries_mean": float(queries.mean()),
        "queries_median": float(np.median(queries)),
        "first_accepted": float(np.mean([q["accepted"] for q in first])) if first else float("nan"),
        "later_accepted": float(np.mean([q["accepted"] for q in later])) if later else float("nan"),
        "poses_median": float(np.median([q["poses"] for q in guided])) if guided else float("nan"),
        "bad_per_rejection": float(np.mean([q["bad"] for q in guided if not q["accepted"]])) if guided else 0.0,
        "repeated_routes": repeats / max(1, sum(bool(q["poses"]) for q in later)),
        "accepted_by_poses": {k: (len(v), float(np.mean(v))) for k, v in sorted(by_poses.items())},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", type=Path)
    parser.add_argument("--methods", default=None, help="comma-separated (default: every method stored)")
    args = parser.parse_args()
    store = args.directory / "results.sqlite" if args.directory.is_dir() else args.directory
    methods = args.methods.split(",") if args.methods else None
    data = episodes(store, methods)
    order = methods or sorted(data)
    print(
        f"{'method':<10} {'n':>3} {'success':>7} {'queries':>7} {'median':>6} {'1st acc':>7} {'later acc':>9} "
        f"{'poses':>5} {'bad/rej':>7} {'repeats':>7}"
    )
    for m in order:
        if m not in data:
            continue
        s = summarise(m, data[m])
        print(
            f"{m:<10} {s['n']:>3} {s['success']:>7.2f} {s['queries_mean']:>7.2f} {s['queries_median']:>6.1f} "
            f"{s['first_accepted']:>7.2f} {s['later_accepted']:>9.2f} {s['poses_median']:>5.0f} "
            f"{s['bad_per_rejection']:>7.2f} {s['repeated_routes']:>7.2f}"
        )
    print("\nacceptance by guidance poses (queries, share accepted):")
    for m in order:
        if m in data:
            acc = summarise(m, data[m])["accepted_by_poses"]
            print(f"  {m:<10} " + "  ".join(f"{k}: {n} {a:.2f}" for k, (n, a) in acc.items()))


if __name__ == "__main__":
    main()
