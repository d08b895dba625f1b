"""Demonstrations and the task model: time per demo, where it goes, and the 100-demo build.

    python benchmarks/bench_roadmap.py            # 10 demos of fetch_box (goal: <= 20 s on 2 cores)
    python benchmarks/bench_roadmap.py --big      # also 100 demos: build time and peak memory (run once)

Prints the median OMPL solve time per demo and the share of demo time spent in collision checks.
Peak memory is the largest resident set (ru_maxrss) of this process and of any one demo worker
(each demo runs in its own process forked from a server; see blind_cli/demos.py).
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

from blind_cli.demos import build_roadmap
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot


def run(scenario, robot, n: int, jobs: int) -> dict:
    t = time.perf_counter()
    roadmap, summary = build_roadmap(scenario, robot, n, scenario.seeds.train, jobs=jobs)
    wall = time.perf_counter() - t
    per_demo = [d["seconds"] for d in summary["demos"]]
    print(
        f"{n} demos, {jobs} jobs: {wall:.1f} s wall · per demo median {np.median(per_demo):.2f} s"
        f" (max {np.max(per_demo):.2f}) · median OMPL solve {summary['median_solve_seconds'] * 1e3:.0f} ms"
        f" · collision checks {summary['collision_check_share']:.0%} of the OMPL planning time"
    )
    print(
        f"  {summary['n_demos']} planned, {summary['n_failed']} failed, {summary['n_retried']} retried,"
        f" {summary['demos_colliding_with_truth']} hit the true scene · {roadmap.n_vertices} vertices,"
        f" {roadmap.n_edges} edges"
    )
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="fetch_box")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--big", action="store_true", help="also build from 100 demos (slow: run once)")
    args = ap.parse_args()
    scenario = load_scenario(resolve_scenario(args.scenario))
    robot = load_robot(scenario)
    run(scenario, robot, 10, args.jobs)
    if args.big:
        summary = run(scenario, robot, 100, args.jobs)
        me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(
            f"  build time {summary['seconds']:.1f} s · peak memory: main process {me:.0f} MB,"
            f" largest worker {summary['peak_worker_memory_mb']:.0f} MB"
        )


if __name__ == "__main__":
    main()
