"""VAMP (vamp-planner, SIMD RRT-Connect) on MotionBenchMaker problems, for reference: the same
problems, read by blind's MoveIt reader, on the same machine as ``blind plan-benchmark``.

VAMP is NOT a dependency of blind. Run this in a separate virtual environment that has vamp-planner
and blind (docs/experiments.md says how it was built here):

    /work/venvs/vamp/bin/python benchmarks/vamp_mbm.py data/mbm/problems --sets box,table_pick

The map is the one ``blind plan-benchmark`` gives its planners (blind_cli.world.imported.planner_boxes:
boxes exactly, a cylinder as its enclosing box, which VAMP itself does for MBM's box set). VAMP
checks its own spherized Fetch (``vamp.fetch``). Per set: problems whose start and goal VAMP calls
valid, solved, median and 90th percentile of planning + simplification time, on the solved.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import vamp
from scipy.spatial.transform import Rotation

from blind_cli.benchmark.planning import find_problems
from blind_cli.world.imported import planner_boxes
from blind_cli.world.moveit import read_motion_plan_request, read_planning_scene


def environment(obstacles) -> vamp.Environment:
    boxes = planner_boxes(obstacles)
    env = vamp.Environment()
    for c, R, h in zip(boxes.centers, boxes.rotations, boxes.half):
        env.add_cuboid(vamp.Cuboid(c.tolist(), Rotation.from_matrix(R).as_euler("xyz").tolist(), h.tolist()))
    return env


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problems", help="a folder of MoveIt problems (blind plan-benchmark's PROBLEMS_DIR)")
    ap.add_argument("--sets", default=None, help="comma-separated problem sets")
    ap.add_argument("--planner", default="rrtc", help="VAMP planner (rrtc, prm, fcit, aorrtc)")
    args = ap.parse_args()
    fetch = vamp.fetch
    joints = list(fetch.joint_names())
    module, planner, plan_settings, simp_settings = vamp.configure_robot_and_planner_with_kwargs("fetch", args.planner)
    sampler = module.halton()
    sets = [s.strip() for s in args.sets.split(",")] if args.sets else None
    results: dict[str, list] = {}
    for p in find_problems(args.problems, sets):
        env = environment(read_planning_scene(p.scene).obstacles)
        req = read_motion_plan_request(p.request)
        start, goal = [req.start[j] for j in joints], [req.goal[j] for j in joints]
        row = {"valid": bool(fetch.validate(start, env) and fetch.validate(goal, env)), "solved": False, "time": None}
        if row["valid"]:
            sampler.reset()
            t = time.perf_counter()
            result = planner(start, [goal], env, plan_settings, sampler)
            if result.solved:
                simple = module.simplify(result.path, env, simp_settings, sampler)
                row.update(
                    solved=True, time=(result.nanoseconds + simple.nanoseconds) * 1e-9, wall=time.perf_counter() - t
                )
        results.setdefault(p.problem_set, []).append(row)
    print(f"vamp {getattr(vamp, '__version__', '0.6.4')} · {args.planner} · joints {', '.join(joints)}")
    print("| problem set | start and goal valid | solved | median time (solved) | p90 time (solved) |")
    print("|---|---|---|---|---|")
    for s, rows in results.items():
        t = np.array([r["time"] for r in rows if r["solved"]])
        med = f"{np.median(t) * 1e3:.2f} ms" if len(t) else "—"
        p90 = f"{np.percentile(t, 90) * 1e3:.2f} ms" if len(t) else "—"
        print(f"| {s} | {sum(r['valid'] for r in rows)}/{len(rows)} | {len(t)}/{len(rows)} | {med} | {p90} |")


if __name__ == "__main__":
    main()
