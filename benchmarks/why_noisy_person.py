"""Why a method fails under an imperfect person: every stored proposal judged again by the oracle.

Reads a ``blind benchmark`` results directory whose critic was a model of a person (e.g.
``noisy-oracle``), re-samples each problem from the scenario, and checks every stored trajectory on
the TRUE scene with the oracle, per label unit (guidance edge) as the person answered it. Per
method it prints: how many proposals were truly safe (overall and by query index), how many safe
ones she rejected and colliding ones she accepted, how many of her "bad" answers were wrong, how
often such an answer fell on an edge she had called good before in the same problem (the only
place a learner could notice), how often a route was shown again, what the failures at the cap
had been shown, and how many reviews each proposal took (more with ``--second-look``).

    python benchmarks/why_noisy_person.py out/noisy/flip-0.1 [--scenario fetch_box] [--methods blind,p-blind]
"""

from __future__ import annotations

import argparse
import json
import sqlite3
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from blind_cli.methods import build_critic
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot, sample_problem


def unit_of_segments(guidance: list[dict] | None, n_segments: int) -> np.ndarray:
    """Each trajectory segment's label unit: its guidance edge (a segment without guidance)."""
    if not guidance:
        return np.arange(n_segments)
    tau = np.array([w["timestep"] for w in guidance])
    return np.searchsorted(tau, np.arange(n_segments), side="right") - 1


def per_unit(labels: np.ndarray, units: np.ndarray) -> np.ndarray:
    good = np.ones(int(units.max()) + 1, dtype=bool)
    np.logical_and.at(good, units, labels)
    return good


def edge_keys(guidance: list[dict] | None) -> list[str]:
    """A key per guidance edge from its two poses (the store keeps poses, not roadmap ids)."""
    if not guidance:
        return []
    pose = [np.round(np.array(w["position"] + w["orientation"]), 5).tobytes() for w in guidance]
    return [(a + b).hex() for a, b in zip(pose[:-1], pose[1:])]


def judge(directory: Path, scenario_name: str, methods: list[str] | None) -> list[dict]:
    """One row per stored query: the person's answers and the oracle's, per unit."""
    scenario = load_scenario(resolve_scenario(scenario_name))
    robot = load_robot(scenario)
    oracle = build_critic(scenario, "oracle")
    con = sqlite3.connect(directory / "results.sqlite")
    episodes = con.execute(
        "SELECT id, seed, method, config_hash, success, unsafe FROM episodes WHERE error IS NULL ORDER BY seed"
    ).fetchall()
    problems: dict[int, object] = {}
    rows = []
    for eid, seed, method, config, success, unsafe in episodes:
        if methods and method not in methods:
            continue
        if seed not in problems:
            problems[seed] = sample_problem(scenario, robot, seed)
        queries = con.execute(
            "SELECT query_index, accepted, labels, guidance, trajectory, timings FROM queries "
            "WHERE episode_id = ? ORDER BY query_index",
            (eid,),
        ).fetchall()
        for index, accepted, labels, guidance, trajectory, timings in queries:
            said = np.array([lab is not False for lab in json.loads(labels)], dtype=bool)
            guidance = json.loads(guidance) if guidance else None
            units = unit_of_segments(guidance, len(said))
            truth = oracle.review(problems[seed], np.array(json.loads(trajectory)), None)
            rows.append(
                {
                    "method": f"{method} {config[:6]}",
                    "seed": seed,
                    "query": index,
                    "accepted": bool(accepted),
                    "success": bool(success),
                    "unsafe": bool(unsafe),
                    "truth": per_unit(truth.segment_labels, units),
                    "said": per_unit(said, units),
                    "keys": edge_keys(guidance),
                    "reviews": int((json.loads(timings) or {}).get("reviews", 1)),
                }
            )
    return rows


def summarise(rows: list[dict]) -> None:
    for method in sorted({r["method"] for r in rows}):
        mine = [r for r in rows if r["method"] == method]
        by_problem: dict[int, list[dict]] = defaultdict(list)
        for r in mine:
            by_problem[r["seed"]].append(r)
        c: Counter = Counter()
        for queries in by_problem.values():
            votes: dict[str, list[int]] = defaultdict(lambda: [0, 0])  # good, bad answers so far
            shown: set[tuple] = set()
            for r in sorted(queries, key=lambda r: r["query"]):
                c["repeated route"] += tuple(r["keys"]) in shown
                shown.add(tuple(r["keys"]))
                for k, (true_good, said_good) in enumerate(zip(r["truth"], r["said"])):
                    before = votes[r["keys"][k]] if r["keys"] else [0, 0]
                    if true_good and not said_good:
                        c["wrong bad"] += 1
                        c["wrong bad, called good before"] += before[0] > 0
                    elif not true_good and not said_good:
                        c["right bad"] += 1
                        c["right bad, called good before"] += before[0] > 0
                    elif not true_good:
                        c["missed bad"] += 1
                    if r["keys"]:
                        votes[r["keys"][k]][0 if said_good else 1] += 1
        safe = np.array([r["truth"].all() for r in mine])
        accepted = np.array([r["accepted"] for r in mine])
        n_problems = len(by_problem)
        failures = [q for q in by_problem.values() if not q[0]["success"] and not q[0]["unsafe"]]
        print(f"== {method}: {n_problems} problems, {len(mine)} proposals")
        print(
            f"  success {np.mean([q[0]['success'] for q in by_problem.values()]):.3f}, unsafe accepted "
            f"{np.mean([q[0]['unsafe'] for q in by_problem.values()]):.3f}"
        )
        print(
            f"  truly safe proposals {safe.mean():.3f}; safe rejected {int((safe & ~accepted).sum())} of "
            f"{int(safe.sum())}; colliding accepted {int((~safe & accepted).sum())} of {int((~safe).sum())}"
        )
        by_index = [
            f"{np.mean([s for s, r in zip(safe, mine) if r['query'] == k]):.2f}"
            for k in range(1, 1 + max(r["query"] for r in mine))
        ]
        print(f"  truly safe by query index: {' '.join(by_index)}")
        print(
            f"  her 'bad' answers: {c['wrong bad']} wrong, {c['right bad']} right "
            f"({c['wrong bad, called good before']} wrong / {c['right bad, called good before']} right on an edge "
            f"she had called good before in the problem); bad edges she missed {c['missed bad']}"
        )
        print(
            f"  routes shown again {c['repeated route']}; median units per proposal {np.median([len(r['truth']) for r in mine]):.0f}"
        )
        print(
            f"  failures at the cap {len(failures)}: truly safe proposals shown in them "
            f"{sorted(sum(bool(r['truth'].all()) for r in q) for q in failures)}"
        )
        print(
            f"  reviews per proposal: median {np.median([r['reviews'] for r in mine]):.0f}, mean {np.mean([r['reviews'] for r in mine]):.2f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("directory", type=Path)
    ap.add_argument("--scenario", default="fetch_box")
    ap.add_argument("--methods", default=None, help="comma-separated (default: every method in the store)")
    args = ap.parse_args()
    summarise(judge(args.directory, args.scenario, args.methods.split(",") if args.methods else None))


if __name__ == "__main__":
    main()
