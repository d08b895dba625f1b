"""The ompl planner on MotionBenchMaker problems under settings to compare, judged by CPU time (not a
test): on a shared machine a wall-clock limit measures the load as much as the planner.

    python benchmarks/bench_mbm_ompl.py data/mbm/problems [--sets box] [--problems 100] \
        [--wall 3] [--cpu 1] [--robot-urdf URDF --robot-srdf SRDF] '{}' '{"range": 1.0}' ...

Each argument is one setting of the ompl planner's options (YAML/JSON, as ``--set ompl.OPTION``
takes them). Every problem is planned as ``blind plan-benchmark`` plans it (``run_plan``: told
the whole scene, every success re-checked with coal on the true primitives), with the wall limit
``--wall`` (generous), and counts as solved within the budget when it was solved using at most
``--cpu`` s of CPU (the worker's ``time.process_time`` in ``Planner.plan``). Prints per setting:
plannable (start and goal valid under the model, and outside the planner's margin), solved within the budget, the median and p90
CPU and the median wall of those, the CPU of the whole run, and the load.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import yaml

from blind_cli.benchmark.planning import RobotFiles, cpu_time, find_problems, run_plan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problems", type=Path)
    ap.add_argument("settings", nargs="+", help="ompl options per setting, e.g. '{range: 1.0}'")
    ap.add_argument("--sets", default="box")
    ap.add_argument("--problems", dest="limit", type=int, default=100)
    ap.add_argument("--wall", type=float, default=3.0, help="wall-clock limit per plan (s)")
    ap.add_argument("--cpu", type=float, default=1.0, help="the CPU budget a solved plan must keep (s)")
    ap.add_argument("--robot-urdf", default=None)
    ap.add_argument("--robot-srdf", default=None)
    args = ap.parse_args()
    model = None
    if args.robot_urdf:
        model = RobotFiles(
            str(Path(args.robot_urdf).resolve()), args.robot_srdf and str(Path(args.robot_srdf).resolve())
        )
    problems = find_problems(args.problems, args.sets.split(","), args.limit)
    print(f"{len(problems)} problems ({args.sets}), {'our model' if model is None else model.urdf}")
    for setting in args.settings:
        options = {"timeout": args.wall, **(yaml.safe_load(setting) or {})}
        t, c = time.perf_counter(), time.process_time()
        rows = [run_plan(p, "ompl", options, 21, 0.02, args.wall, False, model) for p in problems]
        run_wall, run_cpu = time.perf_counter() - t, time.process_time() - c
        cpu = np.array([cpu_time(r) if cpu_time(r) is not None else np.inf for r in rows])
        wall = np.array([r.get("time") or np.inf for r in rows])
        solved = np.array([r["reason"] == "solved" for r in rows]) & (cpu <= args.cpu)
        unplannable = ("start invalid", "goal invalid", "start or goal within the planner's margin", "crash")
        plannable = sum(r["reason"] not in unplannable for r in rows)
        line = f"{setting}: plannable {plannable}/{len(rows)}, solved within {args.cpu:g} s CPU {solved.sum()}"
        if solved.any():
            line += (
                f", CPU median {np.median(cpu[solved]) * 1e3:.0f} ms p90 {np.percentile(cpu[solved], 90) * 1e3:.0f} ms"
                f", wall median {np.median(wall[solved]) * 1e3:.0f} ms"
            )
        print(f"{line}; run {run_wall:.0f} s wall, {run_cpu:.0f} s CPU; load {os.getloadavg()[0]:.1f}", flush=True)


if __name__ == "__main__":
    main()
