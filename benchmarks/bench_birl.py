"""BIRL update per critique (Alg. 1 lines 9-10) on a 1000-vertex task model, default Options;
goal: median <= 0.5 s. Also prints the DP evaluations per second inside PolicyWalk (one
evaluation = one cost-to-go over the whole DAG for one reward sample).

Each episode: reset, then up to 5 queries; every query's guidance is critiqued truthfully for an
unseen slab (edges through unknown space bad) and the update is timed. Critiques accumulate.

    /work/venv/bin/python benchmarks/bench_birl.py [--vertices 1000] [--episodes 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench_guidance import connected
from blind_cli.contracts import Critique
from blind_cli.learners.birl import BIRL
from blind_cli.roadmap import guidance_search

T = 20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=3)
    args = ap.parse_args()
    keyposes = 10
    g = connected(max(1, args.vertices // keyposes), keyposes, connect_k=10)
    options = BIRL.Options()
    times, rates, unknown = [], [], []
    for episode in range(args.episodes):
        learner = BIRL(options)
        costs = learner.reset(g, np.random.default_rng(episode))
        for _ in range(5):
            gd = guidance_search(g, costs, T + 1)
            bad_edge = g.features[gd.edges, 4] > 0
            unknown.append(int(bad_edge.sum()))
            if not bad_edge.any():
                break
            critique = Critique(False, ~bad_edge[gd.edge_of_segment(T)])
            t0 = time.perf_counter()
            costs = learner.update(g, gd, critique)
            dt = time.perf_counter() - t0
            times.append(dt)
            rates.append(learner.stats["dp_evaluations"] / dt)
    print(f"roadmap: {g.n_vertices} vertices, {g.n_edges} edges, {len(g.dp.blocks)} DP levels")
    print(f"BIRL options: {options.model_dump()}")
    print(f"updates timed: {len(times)}; unknown edges per guidance, query by query: {unknown}")
    print("  (the goal lies inside the unseen slab, so every path crosses it: this times updates, not learning)")
    print(f"BIRL update (median):           {np.median(times):8.3f} s   (goal <= 0.5 s)")
    print(f"DP evaluations per second:      {np.median(rates):8.0f}")


if __name__ == "__main__":
    main()
