"""Every supported OMPL planner in every constrained space on tube legs (issue 13; the tests run
one planner of each kind).

Legs of Fetch's end effector along 12 cm straight segments in free space (random start
configurations, the end by IK), each planned in a 3 cm tube with the orientation held within
0.3 rad, not taken straight (``direct_first=False``). Per planner and space: legs planned, median
work (validity checks + constraint evaluations) and median CPU seconds of the solved legs, the
largest end-effector distance from the segment at the waypoints by Robot.fk_many (must be within
the radius), and whether the same seed gave the same leg twice in this process (OMPL re-seeded
per solve; PRM and PRMstar are time-bounded and need not).

    nice -n 10 python benchmarks/bench_constrained_planners.py --legs 5
    nice -n 10 python benchmarks/bench_constrained_planners.py --planners RRTConnect,PRM --spaces atlas
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np


def legs(robot, validity, count: int, seed: int = 4):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        qa = robot.random_configuration(rng)
        Fb = robot.fk(qa)
        direction = rng.normal(size=3)
        Fb[:3, 3] += 0.12 * direction / np.linalg.norm(direction)
        qb = robot.ik(Fb, rng, seed_q=qa, attempts=1)
        if validity.is_valid(qa) and qb is not None and validity.is_valid(qb):
            out.append((qa, qb, robot.fk(qa), Fb))
    return out


def main(argv: list[str] | None = None) -> int:
    from blind_cli.collision import Boxes
    from blind_cli.planners.ompl import GEOMETRIC_PLANNERS, SensedValidity
    from blind_cli.planners.ompl_constrained import SPACES, THREADED, UNSUPPORTED, plan_tube_leg
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot

    supported = [p for p in GEOMETRIC_PLANNERS if p not in UNSUPPORTED]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--legs", type=int, default=5)
    ap.add_argument("--planners", default=",".join(supported))
    ap.add_argument("--spaces", default=",".join(SPACES))
    ap.add_argument("--work", type=int, default=20000, help="work per solve")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)

    robot = load_robot(load_scenario(resolve_scenario("fetch_box")))
    validity = SensedValidity(robot, Boxes.aabb(np.zeros((0, 3)), np.zeros((0, 3))))
    cases = legs(robot, validity, a.legs)
    rows, load = [], os.getloadavg()
    for planner in a.planners.split(","):
        for space in a.spaces.split(","):
            solved, work, cpu, worst, same = 0, [], [], 0.0, 0
            for i, (qa, qb, _, Fb) in enumerate(cases):
                runs = []
                for _ in range(2):
                    c = time.process_time()
                    leg = plan_tube_leg(
                        robot,
                        qa,
                        qb[None],
                        Fb,
                        7,
                        validity,
                        radius=0.03,
                        orientation_tolerance=0.3,
                        space=space,
                        planner=planner,
                        work=a.work,
                        timeout=3.0,
                        direct_first=False,
                        margin=0.5,
                        seed=100 + i,
                    )
                    runs.append((leg, time.process_time() - c))
                (leg, seconds), (again, _) = runs
                if leg.path is None:
                    continue
                solved += 1
                work.append(leg.work)
                cpu.append(seconds)
                p = robot.fk_many(leg.path)[:, :3, 3]
                worst = max(worst, float(leg.tube.segment_distance(p).max()))
                same += again.path is not None and np.array_equal(again.path, leg.path)
            row = {
                "planner": planner,
                "space": space,
                "solved": f"{solved}/{len(cases)}",
                "median_work": float(np.median(work)) if work else None,
                "median_cpu_s": round(float(np.median(cpu)), 3) if cpu else None,
                "max_tube_distance_m": round(worst, 4),
                "same_twice": f"{same}/{solved}",
                "time_bounded": planner in THREADED,
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    summary = {
        "load_before": [round(x, 2) for x in load],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        "rows": rows,
    }
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
