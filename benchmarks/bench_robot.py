"""Timings of the robot model's hot paths (medians; not a test).

python benchmarks/bench_robot.py
"""

from __future__ import annotations

import time

import numpy as np

from blind_cli.robot import load_fetch
from timing import median_seconds  # benchmarks/timing.py (scripts run from this folder)


def median_us(fn, repeat: int = 200) -> float:
    return 1e6 * median_seconds(fn, repeat, warmup=True)


def main() -> None:
    t0 = time.perf_counter()
    robot = load_fetch()
    print(f"load_fetch: {1e3 * (time.perf_counter() - t0):.1f} ms; {robot}")
    rng = np.random.default_rng(0)
    n = 21
    Q = np.array([robot.random_configuration(rng) for _ in range(n)])
    q = Q[0]
    target = robot.fk(robot.random_configuration(rng))

    rows = [
        ("fk (1 config)", median_us(lambda: robot.fk(q)), 1),
        ("jacobian (1 config)", median_us(lambda: robot.jacobian(q)), 1),
        (f"fk_many (n={n})", median_us(lambda: robot.fk_many(Q)), n),
        (f"sphere_centers (n={n})", median_us(lambda: robot.sphere_centers(Q)), n),
        (f"sphere_centers_and_jacobians (n={n})", median_us(lambda: robot.sphere_centers_and_jacobians(Q)), n),
        (f"self_distances (n={n})", median_us(lambda: robot.self_distances(Q)), n),
        ("ik (pose, 20 attempts)", median_us(lambda: robot.ik(target, np.random.default_rng(1)), repeat=20), 1),
    ]
    print(f"{'operation':42s} {'median µs':>10s} {'µs / waypoint':>14s}")
    for name, us, per in rows:
        print(f"{name:42s} {us:10.1f} {us / per:14.2f}")


if __name__ == "__main__":
    main()
