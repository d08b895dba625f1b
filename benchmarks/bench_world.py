"""Median times of the world's parts: sensing, voxel merging, problem sampling, signed distances.

    /work/venv/bin/python benchmarks/bench_world.py [--problems 10]

Also reports the IK success rate and front-face coverage over the sampled problems.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from blind_cli.collision import path_is_free, sphere_box_sd, swept_sphere_box_sd
from blind_cli.errors import BlindError
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot, sample_problem, test_seeds
from blind_cli.world.sensor import depth_readings, merge_voxels, octomap_cells, sense
from timing import median_seconds  # benchmarks/timing.py (scripts run from this folder)


def median_ms(fn, repeat: int = 7) -> float:
    return 1e3 * median_seconds(fn, repeat)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default="fetch_box")
    ap.add_argument("--problems", type=int, default=10)
    args = ap.parse_args()
    sc = load_scenario(resolve_scenario(args.scenario))
    robot = load_robot(sc)

    times, problems, failed = [], [], 0
    for seed in test_seeds(sc, args.problems):
        t = time.perf_counter()
        try:
            problems.append(sample_problem(sc, robot, seed))
        except BlindError:
            failed += 1
        times.append(time.perf_counter() - t)
    print(
        f"{sc.name}: {args.problems} problems, IK failed for {failed}; "
        f"sample_problem median {1e3 * np.median(times):.0f} ms (max {1e3 * np.max(times):.0f})"
    )

    p = problems[0]
    cam, scene, res = p.planning.sensed.camera_pose, p.scene, sc.sensor.resolution
    hits = depth_readings(sc.sensor, cam, scene.sensed)
    occ, _ = octomap_cells(hits, cam[:3, 3], res)
    print(
        f"ray cast {sc.sensor.width}x{sc.sensor.height}: {median_ms(lambda: depth_readings(sc.sensor, cam, scene.sensed)):.1f} ms"
        f" ({len(hits)} readings)"
    )
    print(f"octomap insert + extract: {median_ms(lambda: octomap_cells(hits, cam[:3, 3], res)):.1f} ms")
    print(
        f"merge {len(occ)} voxels -> {len(merge_voxels(occ, res))} boxes: {median_ms(lambda: merge_voxels(occ, res)):.1f} ms"
    )
    print(f"sense (all of it): {median_ms(lambda: sense(sc, cam, scene)):.1f} ms")

    boxes = p.planning.sensed.boxes
    Q = np.linspace(p.start, p.goal, sc.planner.waypoints)
    C = robot.sphere_centers(Q)
    r = np.tile(robot.sphere_radii, len(Q))
    n = C.shape[0] * C.shape[1]
    print(
        f"sphere_box_sd {len(Q)}x{C.shape[1]} spheres x {len(boxes)} boxes: "
        f"{median_ms(lambda: sphere_box_sd(C.reshape(-1, 3), r, boxes)):.2f} ms"
    )
    c0, c1 = C[:-1].reshape(-1, 3), C[1:].reshape(-1, 3)
    r1 = np.tile(robot.sphere_radii, len(Q) - 1)
    print(
        f"swept_sphere_box_sd {len(Q) - 1}x{C.shape[1]} capsules x {len(boxes)} boxes: "
        f"{median_ms(lambda: swept_sphere_box_sd(c0, c1, r1, boxes)):.2f} ms"
    )
    # many boxes: the size of a yawed wall's staircase
    rng = np.random.default_rng(0)
    lo = rng.uniform(0.3, 1.0, (60, 3))
    from blind_cli.collision import Boxes

    many = Boxes.aabb(lo, lo + rng.uniform(0.04, 0.3, (60, 3)))
    print(
        f"sphere_box_sd {n} spheres x 60 boxes: {median_ms(lambda: sphere_box_sd(C.reshape(-1, 3), r, many)):.2f} ms; "
        f"swept: {median_ms(lambda: swept_sphere_box_sd(c0, c1, r1, many)):.2f} ms"
    )
    print(
        f"path_is_free (dense, swept, {len(Q) - 1} segments): "
        f"{median_ms(lambda: path_is_free(robot, Q, boxes, 0.0, 0.02, 0.01), repeat=3):.0f} ms"
    )


if __name__ == "__main__":
    main()
