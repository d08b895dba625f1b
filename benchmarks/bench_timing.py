"""Timing accepted trajectories: stop-and-go against TOPP-RA on a spline, and whether each stays free.

For the scenario's first N test problems, BLIND (Algorithm 1, the oracle as the person) is run
as ``blind solve`` runs it; every accepted trajectory is timed both ways under the scenario's
``timing`` limits, and the timed samples (every 0.01 s) are shown to the oracle again — coal on
the TRUE scene, swept between samples. Prints medians of the duration and of the time the
parameterisation took, the spline's duration as a fraction of stop-and-go's, how often the
spline fell back (and why), and how many timed trajectories the oracle still accepts.

    OMP_NUM_THREADS=1 nice -n 10 python benchmarks/bench_timing.py [fetch_box] [--problems 20]
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one core
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402


def main() -> None:
    from blind_cli.loop import EpisodeStreams, solve
    from blind_cli.methods import build_critic, build_method
    from blind_cli.roadmap_cache import cached_roadmap
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.timing import joint_limits, time_trajectory
    from blind_cli.world.problems import load_robot, sample_problem, test_seeds

    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="fetch_box")
    ap.add_argument("--problems", type=int, default=20)
    ap.add_argument("--method", default="blind")
    args = ap.parse_args()
    sc = load_scenario(resolve_scenario(args.scenario))
    robot = load_robot(sc)
    method, critic = build_method(sc, args.method), build_critic(sc, "oracle")
    roadmap = cached_roadmap(sc, robot) if method.uses_roadmap else None
    oracle = build_critic(sc, "oracle")
    spec = sc.timing
    limits = joint_limits(robot, spec.acceleration_limits, spec.velocity_limits, spec.velocity_scale)
    rows = {"stop": [], "spline": []}
    fallbacks: Counter = Counter()
    for seed in test_seeds(sc, args.problems):
        problem = sample_problem(sc, robot, seed)
        episode = solve(
            problem,
            method.planner,
            critic,
            sc.benchmark.max_queries,
            EpisodeStreams.of(seed, args.method),
            roadmap=roadmap,
            learner=method.learner,
            roadmap_spec=sc.roadmap,
            method=args.method,
        )
        if not episode.success:
            continue
        for path in rows:
            t0 = time.perf_counter()
            timed = time_trajectory(
                robot,
                episode.final_trajectory,
                limits,
                path,
                0.01,
                spec.max_deviation,
                spec.knot_spacing,
                problem.planning.sensed.boxes,
            )
            seconds = time.perf_counter() - t0
            if path == "spline" and timed.fallback:
                fallbacks[timed.fallback.split(" by ")[0]] += 1
            free = oracle.review(problem, timed.positions).accepted
            rows[path].append((timed.duration, seconds, free, timed.path == path, timed.deviation))
    n = len(rows["stop"])
    print(
        f"{sc.name}: {n} accepted trajectories of {args.problems} problems ({args.method}, oracle); "
        f"limits v={limits.velocity.round(3).tolist()} a={limits.acceleration.round(3).tolist()}"
    )
    for path, r in rows.items():
        d, s, free, used, dev = map(np.array, zip(*r))
        print(
            f"{path:7s} duration median {np.median(d):6.2f} s · parameterisation median {np.median(s) * 1e3:6.1f} ms"
            f" · free on the true scene {free.sum()}/{n} · used {used.sum()}/{n} · deviation max {dev.max() * 1e3:.2f} mm"
        )
    ratio = np.array([a[0] / b[0] for a, b in zip(rows["spline"], rows["stop"])])
    print(f"spline / stop duration: median {np.median(ratio):.3f} (min {ratio.min():.3f}, max {ratio.max():.3f})")
    print("spline fallbacks:", dict(fallbacks) or "none")


if __name__ == "__main__":
    main()
