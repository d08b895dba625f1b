"""The task model's build: wall time of a whole ``build-roadmap`` and the CPU each demonstration costs.

    python benchmarks/bench_build_roadmap.py [fetch_box] [--jobs 2]   # the target: <= 30 s on 2 cores

Builds the scenario's roadmap as ``blind build-roadmap`` does (the preset's demos, vetted by the
critic: fetch_box plans ~640 to keep 80) and prints the wall time, the CPU time of the main process
of the demos' forkserver (its forks, and the workers it reaped: everything the build spent), the
median and p90 CPU per planned demo and where it goes (the robot, sampling the problem — IK and
sensing —, OMPL planning, vetting and, for the demos the critic accepts, the truth check, both by
the oracle). CPU time is what a loaded machine inflates least; the wall time on an idle
2-core machine is about the workers' CPU / 2. The load average is printed beside it.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from blind_cli.demos import build_roadmap
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot


def forkserver_cpu() -> tuple[float, float]:
    """CPU seconds of the demos' forkserver: its own (the forks), and its own plus the workers it has
    reaped (/proc/<pid>/stat utime, stime, cutime, cstime); (nan, nan) where that cannot be read."""
    from multiprocessing import forkserver

    pid = getattr(forkserver._forkserver, "_forkserver_pid", None)  # the stdlib's own record of it
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    except (OSError, TypeError):
        return float("nan"), float("nan")
    ticks = os.sysconf("SC_CLK_TCK")
    utime, stime, cutime, cstime = (int(x) / ticks for x in fields[11:15])
    return utime + stime, utime + stime + cutime + cstime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="fetch_box")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    scenario = load_scenario(resolve_scenario(args.scenario))
    robot = load_robot(scenario)
    load0 = os.getloadavg()[0]
    t, c = time.perf_counter(), time.process_time()
    roadmap, summary = build_roadmap(scenario, robot, scenario.roadmap.demos, scenario.seeds.train, jobs=args.jobs)
    wall, main_cpu = time.perf_counter() - t, time.process_time() - c
    server = forkserver_cpu()
    demos = summary["demos"]
    cpu = np.array([d["cpu_seconds"] for d in demos])
    print(
        f"{args.scenario}: {summary['n_demos']} demos kept of {len(demos)} planned, {args.jobs} jobs:"
        f" {wall:.1f} s wall · CPU: workers {cpu.sum():.1f} s, main process {main_cpu:.1f} s,"
        f" forkserver {server[0]:.1f} s (its forks; with the workers it reaped: {server[1]:.1f} s)"
        f" · load {load0:.1f} -> {os.getloadavg()[0]:.1f}"
    )
    print(
        f"  CPU per demo: median {np.median(cpu) * 1e3:.0f} ms, p90 {np.percentile(cpu, 90) * 1e3:.0f} ms,"
        f" mean {cpu.mean() * 1e3:.0f} ms · all CPU {main_cpu + server[1]:.0f} s: idle 2-core estimate"
        f" {(main_cpu + server[1]) / 2:.0f} s"
    )
    stages = sorted({k for d in demos for k in d["cpu_split"]})
    split = {k: np.array([d["cpu_split"].get(k, 0.0) for d in demos]) for k in stages}
    print(
        "  per demo (mean CPU): "
        + " · ".join(f"{k} {v.mean() * 1e3:.1f} ms ({v.sum() / cpu.sum():.0%})" for k, v in split.items())
    )
    print(f"  roadmap: {roadmap.n_vertices} vertices, {roadmap.n_edges} edges")


if __name__ == "__main__":
    main()
