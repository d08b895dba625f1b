"""Why a session's first queries are rejected, and what a carry or a planner option does to them.

``edges``: reads a session journal (``DIR/session/<method>.jsonl`` of ``blind benchmark
--session``) and, over each problem's first query, prints how far the end effector strayed from
the straight segment between the two guidance poses around it (densely, as the oracle sweeps, and
at the waypoints), for the edges the critic called good and bad; and over all queries, how often
an edge was bad by its kind (start/goal, along one demonstration, across two) and span.

``edges`` also reads a per-problem benchmark's ``DIR/results.sqlite`` (``--method``: whose first
queries; an edge is bad when any of its segments is), without the breakdown by kind of edge (the
store keeps no vertex ids).

``first``: problem k's first query, its memory being the journal's problems 1 … k−1 (so every
carry and method is judged on the same evidence; the planner's random numbers are the problem's
alone), for each ``--carry``; prints each problem's answer and the acceptance per carry.

    python benchmarks/why_first_query.py edges out/session/session/blind.jsonl
    python benchmarks/why_first_query.py edges out/benchmark/fetch_box --method blind
    python benchmarks/why_first_query.py first out/session/session/blind.jsonl --from 30 --to 60 \\
        --carry none --carry risk=1 [--scenario FILE --method M]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter

import numpy as np

from blind_cli.roadmap import Roadmap
from blind_cli.roadmap_cache import bundled_roadmap
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot

SUBSTEPS = 10  # joint-linear sub-steps per segment for the dense end-effector path


def read_journal(path: str) -> list[dict]:
    rows = []
    for line in open(path, encoding="utf-8"):
        try:
            rows.append(json.loads(line))
        except ValueError:
            continue
    return rows


def store_rows(directory: str, method: str) -> list[dict]:
    """The first queries of ``method`` in a benchmark store, as journal rows (:func:`read_journal`)
    whose critique is per guidance edge (bad when any of its segments is)."""
    from pathlib import Path

    from blind_cli.benchmark.store import ResultsStore

    with ResultsStore.open(Path(directory)) as store:
        episodes = {e["id"]: e for e in store.episodes("method = ?", (method,))}
        rows = []
        for q in store.queries(episodes):
            if q["query_index"] != 1 or not q["guidance"] or q["labels"] is None:
                continue
            tau = [g["timestep"] for g in q["guidance"]]
            spans = list(zip(tau[:-1], tau[1:]))
            critique = {"waypoints": spans, "good": [all(x is not False for x in q["labels"][a:b]) for a, b in spans]}
            rows.append(
                {
                    "seed": episodes[q["episode_id"]]["seed"],
                    "query_rows": [{"waypoints": q["trajectory"], "guidance": q["guidance"], "critique": critique}],
                }
            )
    return sorted(rows, key=lambda r: r["seed"])


def strays(robot, query: dict) -> list[tuple[bool, float, float]]:
    """Per guidance edge of one query: (good, largest distance of the dense end-effector path from
    the edge's straight segment, the same at the waypoints only)."""
    W, G, c = np.asarray(query["waypoints"]), query["guidance"], query["critique"]
    s = np.linspace(0.0, 1.0, SUBSTEPS, endpoint=False)[:, None]
    dense = np.concatenate([W[i] + s * (W[i + 1] - W[i]) for i in range(len(W) - 1)] + [W[-1:]])
    ee = robot.fk_many(dense)[:, :3, 3]
    at = {g["timestep"]: np.asarray(g["position"]) for g in G}
    out = []
    for (t0, t1), good in zip(c["waypoints"], c["good"]):
        a, b = at[t0], at[t1]
        u = b - a

        def off(P, a=a, u=u):
            w = np.clip((P - a) @ u / max(float(u @ u), 1e-12), 0.0, 1.0)
            return float(np.linalg.norm(P - (a + w[:, None] * u), axis=1).max())

        P = ee[t0 * SUBSTEPS : t1 * SUBSTEPS + 1]
        out.append((bool(good), off(P), off(P[::SUBSTEPS])))
    return out


def edges_report(args) -> None:
    from pathlib import Path

    store = (Path(args.journal) / "results.sqlite").exists()
    rows = store_rows(args.journal, args.method) if store else read_journal(args.journal)
    sc = load_scenario(resolve_scenario(args.scenario))
    robot = load_robot(sc)
    found = np.array([x for r in rows for x in strays(robot, r["query_rows"][0])])
    good = found[:, 0].astype(bool)
    print(f"first queries of {len(rows)} problems: {int((~good).sum())} bad edges, {int(good.sum())} good")
    for name, sel in (("good", good), ("bad", ~good)):
        d = found[sel, 1]
        print(
            f"  {name}: stray from the segment, median {np.median(d) * 100:.1f} cm, p90 {np.percentile(d, 90) * 100:.1f} cm"
        )
    for thr in (0.05, 0.1):
        far = found[:, 1] > thr
        at_wp = found[:, 2] > thr
        print(
            f"  > {thr * 100:.0f} cm off: {int((far & ~good).sum())} bad, {int((far & good).sum())} good "
            f"(at the waypoints: {int((at_wp & ~good).sum())} bad, {int((at_wp & good).sum())} good); "
            f"within: bad {int((~far & ~good).sum())} of {int((~far).sum())}"
        )
    if store:
        return
    roadmap = Roadmap.load(args.roadmap or bundled_roadmap(sc))
    demo, V0 = roadmap.demo, roadmap.n_vertices
    total, bad = Counter(), Counter()
    for r in rows:
        for q in r["query_rows"]:
            c = q["critique"]
            v = c.get("roadmap_vertices")
            if not v:
                continue
            for (a, b), ok, (t0, t1) in zip(zip(v[:-1], v[1:]), c["good"], c["waypoints"]):
                kind = "start/goal" if a >= V0 or b >= V0 else "along" if demo[a] == demo[b] else "across"
                total[kind, t1 - t0] += 1
                bad[kind, t1 - t0] += not ok
    print("all queries, edges bad by kind and span (waypoints):")
    for key in sorted(total):
        print(f"  {key[0]:10s} {key[1]:2d}: {bad[key]:4d} of {total[key]:4d} ({bad[key] / total[key]:.2f})")


def first_report(args) -> None:
    from blind_cli.benchmark.worker import run_episode
    from blind_cli.session import Carried, Carry, Memory

    rows = read_journal(args.journal)
    sc = load_scenario(resolve_scenario(args.scenario))
    roadmap = str(args.roadmap or bundled_roadmap(sc))
    carries = args.carry or ["none"]
    accepted: dict[str, list[bool]] = {c: [] for c in carries}
    for k in range(args.start, min(args.to, len(rows))):
        memory = Memory()
        for r in rows[:k]:
            memory.add_rows(r["query_rows"])
        line = [f"problem {k + 1} (seed {rows[k]['seed']})"]
        for c in carries:
            how = Carry.parse(c)
            tic = time.process_time()
            row = run_episode(
                sc,
                roadmap,
                args.method,
                rows[k]["seed"],
                1,
                None,
                None,
                carry=lambda learner, how=how, memory=memory: Carried(learner, memory, how),
            )
            accepted[c].append(bool(row["success"]))
            line.append(f"{c}: {'accepted' if row['success'] else 'rejected'} ({time.process_time() - tic:.1f} s CPU)")
        print(" · ".join(line), flush=True)
    for c in carries:
        print(f"{c}: first query accepted {sum(accepted[c])} of {len(accepted[c])}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    for name in ("edges", "first"):
        p = sub.add_parser(name)
        p.add_argument("journal")
        p.add_argument("--scenario", default="fetch_box")
        p.add_argument("--roadmap", default=None, help="default: the roadmap shipped for the scenario")
        p.add_argument("--method", default="blind")
        if name == "first":
            p.add_argument("--from", dest="start", type=int, default=0, help="first problem (0-based)")
            p.add_argument("--to", type=int, default=10**9)
            p.add_argument("--carry", action="append", help="a --carry of blind benchmark --session (repeatable)")
    args = ap.parse_args()
    (edges_report if args.what == "edges" else first_report)(args)


if __name__ == "__main__":
    main()
