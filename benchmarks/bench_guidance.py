"""Guidance search (Alg. 1 line 3) on a 3000-vertex task model; goal: median <= 5 ms.

Synthetic demos (curved end-effector paths from a start region to a goal region, the layout of
the box task) make a roadmap of 200 demos x 15 keyposes; a real SensedMap marks a slab unknown.
Prints medians of: connect (once per problem), cost-to-go DP, guidance search.

    /work/venv/bin/python benchmarks/bench_guidance.py [--vertices 3000] [--repeats 200]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from blind_cli.collision import Boxes
from blind_cli.roadmap import Roadmap, base_costs, connect_poses, cost_to_go, guidance_search
from blind_cli.world.sensor import FREE, UNKNOWN, SensedMap
from timing import median_seconds  # benchmarks/timing.py (scripts run from this folder)

START, GOAL = np.array([0.75, 0.6, 0.9]), np.array([0.8, 0.0, 0.72])


def pose(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def slab_map(res=0.04) -> SensedMap:
    """Observed free in a 2 m cube except the cells with 0.6 <= x < 1.2 (the unseen inside of the box)."""
    origin = np.floor(np.array([-0.5, -1.0, 0.0]) / res).astype(np.int64)
    shape = np.full(3, int(2.0 / res))
    grid = np.full(tuple(shape), FREE, np.uint8)
    x = (np.arange(shape[0]) + origin[0] + 0.5) * res
    grid[(x >= 0.6) & (x < 1.2)] = UNKNOWN
    return SensedMap(res, np.zeros((0, 3)), Boxes.empty(), np.eye(4), origin, grid, np.zeros((0, 3)))


def synthetic_roadmap(n_demos: int, keyposes: int, seed: int = 0, k: int = 3, radius: float = 0.3) -> Roadmap:
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, keyposes)[:, None]
    poses, configs = [], []
    for _ in range(n_demos):
        a, b = START + rng.uniform(-0.1, 0.1, 3), GOAL + rng.uniform(-0.1, 0.1, 3)
        p = a + (b - a) * s + rng.normal(0, 0.1, 3) * np.sin(np.pi * s)
        P = np.tile(np.eye(4), (keyposes, 1, 1))
        P[:, :3, 3] = p
        poses.append(P)
        configs.append(rng.normal(size=(keyposes, 8)))
    return Roadmap.from_poses(poses, configs, k=k, radius=radius)


def connected(n_demos: int, keyposes: int, connect_k: int = 10, seed: int = 0):
    rm = synthetic_roadmap(n_demos, keyposes, seed)
    return connect_poses(rm, pose(START), pose(GOAL), np.zeros(8), np.zeros(8), slab_map(), connect_k=connect_k)


def median_ms(fn, repeats: int) -> float:
    return 1e3 * median_seconds(fn, repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    keyposes = 15
    n_demos = max(1, args.vertices // keyposes)
    t0 = time.perf_counter()
    rm = synthetic_roadmap(n_demos, keyposes)
    build = time.perf_counter() - t0
    connect = median_ms(
        lambda: connect_poses(rm, pose(START), pose(GOAL), np.zeros(8), np.zeros(8), slab_map(), connect_k=10), 5
    )
    g = connect_poses(rm, pose(START), pose(GOAL), np.zeros(8), np.zeros(8), slab_map(), connect_k=10)
    rng = np.random.default_rng(1)
    costs = base_costs(g) + rng.normal(0, 0.3, g.n_edges)  # some negative
    dp = median_ms(lambda: cost_to_go(g, costs), args.repeats)
    search = median_ms(lambda: guidance_search(g, costs, 21), args.repeats)
    gd = guidance_search(g, costs, 21)
    print(
        f"roadmap: {g.n_vertices} vertices, {g.n_edges} edges, {len(g.dp.blocks)} DP levels, "
        f"{int(g.alive.sum())} alive; built in {build:.2f} s"
    )
    print(f"connect (median of 5):          {connect:8.3f} ms")
    print(f"cost-to-go DP (median):         {dp:8.3f} ms")
    print(f"guidance search (median):       {search:8.3f} ms   (goal <= 5 ms; path of {len(gd)} vertices)")


if __name__ == "__main__":
    main()
