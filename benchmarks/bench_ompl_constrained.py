"""Where the constrained OMPL planner's time goes and why its plans are rejected (issue 13).

Runs Algorithm 1 with a method (default ``blind-ompl``: BIRL + ``ompl-constrained``) on test
problems of a scenario, the scenario's critic judging, and prints: success and mean queries
(failures at the cap), the median plan time and its parts, how the legs were planned (direct
straight segment in the tube, planned by OMPL in the tube, relaxed, unconstrained fallback,
failed), what the tube attempts ended in, which leg modes hold the segments the critic called
bad, and the plan statuses (dense-check violations, timeouts).

    nice -n 10 python benchmarks/bench_ompl_constrained.py --problems 40 --jobs 2
    nice -n 10 python benchmarks/bench_ompl_constrained.py --method blind-ompl --set space=projected

Times are wall seconds on a shared machine: quote them with the load (``uptime``), and compare
methods by ratios measured in the same run.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np


def _episode(args) -> dict:
    scenario_json, roadmap, method, seed, max_queries = args
    from blind_cli.benchmark.worker import run_episode
    from blind_cli.scenario import Scenario

    return run_episode(Scenario.model_validate_json(scenario_json), roadmap, method, seed, max_queries, None)


def leg_of_segments(legs: list[dict], n_segments: int) -> list[str]:
    """The mode of the leg each trajectory segment belongs to ('?' where no planned leg covers it)."""
    mode = ["?"] * n_segments
    for leg in legs:
        if leg["mode"] != "failed":
            for t in range(leg["from"], leg["to"]):
                mode[t] = leg["mode"] + (" switch" if leg.get("switch") else "")
    return mode


def summarise(rows: list[dict]) -> dict:
    out: dict = {"episodes": len(rows), "errors": sum(r["error"] is not None for r in rows)}
    ok = [r for r in rows if r["error"] is None]
    cap = max((r["max_queries"] for r in ok), default=0)
    out["success"] = float(np.mean([r["success"] for r in ok])) if ok else None
    out["mean_queries"] = float(np.mean([r["queries"] if r["success"] else cap for r in ok])) if ok else None
    queries = [q for r in ok for q in r["query_rows"]]
    plan = np.array([q["timings"]["plan"] for q in queries])
    out["median_plan_s"] = float(np.median(plan)) if len(plan) else None
    parts = collections.defaultdict(list)
    for q in queries:
        for k, v in q["timings"]["plan_detail"].items():
            parts[k].append(v)
    out["median_plan_parts_s"] = {k: round(float(np.median(v)), 4) for k, v in sorted(parts.items())}
    modes, tries, bad_in, statuses = (collections.Counter() for _ in range(4))
    for q in queries:
        statuses[q["plan_status"]] += 1
        details = q.get("plan_details") or {}
        legs = details.get("legs", [])
        for leg in legs:
            modes[leg["mode"] + (" switch" if leg.get("switch") else "")] += 1
            for radius, status, _ in leg.get("tries", []):
                tries[("tube" if radius is not None else "unconstrained") + ": " + status] += 1
        if not q["accepted"]:
            seg_mode = leg_of_segments(legs, len(q["labels"]))
            for m in {seg_mode[t] for t in np.flatnonzero(~np.asarray(q["labels"], bool))}:
                bad_in[m] += 1
    out["plan_status"] = dict(statuses)
    out["legs"] = dict(modes.most_common())
    out["tries"] = dict(tries.most_common())
    out["rejected_queries_with_a_bad_segment_in"] = dict(bad_in.most_common())
    out["rejected_queries"] = sum(not q["accepted"] for q in queries)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fetch_box")
    ap.add_argument("--method", default="blind-ompl")
    ap.add_argument("--problems", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0, help="skip this many test seeds")
    ap.add_argument("--max-queries", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="OPTION=VALUE",
        help="a planner option of the method (JSON value), repeatable",
    )
    ap.add_argument("--json", default=None, help="also write the summary here")
    a = ap.parse_args(argv)

    from blind_cli.roadmap_cache import cache_dir, cached_roadmap, roadmap_key
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot, test_seeds

    scenario = load_scenario(resolve_scenario(a.scenario))
    if a.set:
        spec = scenario.methods[a.method]
        extra = {k: json.loads(v) if v[:1] in '[{0123456789-tfn"' else v for k, v in (s.split("=", 1) for s in a.set)}
        scenario.methods[a.method] = spec.model_copy(update={"planner_options": {**spec.planner_options, **extra}})
    cached_roadmap(scenario, load_robot(scenario))
    roadmap = str(cache_dir() / f"{scenario.name}-{roadmap_key(scenario)}.roadmap.npz")
    max_queries = a.max_queries or scenario.benchmark.max_queries
    seeds = test_seeds(scenario, a.seed + a.problems)[a.seed :]
    jobs = [(scenario.model_dump_json(), roadmap, a.method, s, max_queries) for s in seeds]
    load = os.getloadavg()
    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as pool:
            rows = list(pool.map(_episode, jobs))
    else:
        rows = [_episode(j) for j in jobs]
    summary = {
        "method": a.method,
        "options": a.set,
        "problems": a.problems,
        "seed": a.seed,
        "load_before": [round(x, 2) for x in load],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        **summarise(rows),
    }
    print(json.dumps(summary, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
