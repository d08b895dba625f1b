"""The compiled motion check on the motions RRTConnect asks for on MotionBenchMaker problems
(medians, means and the share that collide; not a test).

    python benchmarks/bench_mbm_motions.py data/mbm/problems [--sets box] [--problems 10] [--checks 3000]

Each problem is planned as ``blind plan-benchmark`` plans it (the whole scene as the map, our
Fetch or ``--robot-urdf``'s model), by RRTConnect bounded by ``--checks`` validity checks instead of
a time limit (so the same motions are asked on any machine at any load, and by any version of the
check with the same verdicts); every motion it asks for is recorded, then all are timed again, one
call each, with their verdicts checked equal to the recorded ones. Prints per motion the median and
mean wall and CPU time, apart for the motions that are valid and those that collide, and the load.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from blind_cli.benchmark.planning import RobotFiles, find_problems, problem_scenario
from blind_cli.planners.ompl import SensedValidity, plan_on_sensed_map
from blind_cli.world.imported import imported_problem
from blind_cli.world.problems import load_robot


class Recording(SensedValidity):
    """SensedValidity that keeps every motion OMPL asks it to check, and the verdict."""

    def __post_init__(self):
        super().__post_init__()
        self.motions: list[tuple[np.ndarray, np.ndarray, bool]] = []

    def segment_valid(self, q0, q1) -> bool:
        ok = super().segment_valid(q0, q1)
        self.motions.append((np.array(q0, float), np.array(q1, float), ok))
        return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problems", type=Path)
    ap.add_argument("--sets", default="box")
    ap.add_argument("--problems", dest="limit", type=int, default=10)
    ap.add_argument("--checks", type=int, default=3000, help="validity checks per solve (its work bound)")
    ap.add_argument("--robot-urdf", default=None)
    ap.add_argument("--robot-srdf", default=None)
    args = ap.parse_args()
    robot_files = RobotFiles(str(Path(args.robot_urdf).resolve()), args.robot_srdf) if args.robot_urdf else None
    motions, robots = [], {}
    for files in find_problems(args.problems, args.sets.split(","), args.limit):
        scenario = problem_scenario(files, "ompl", {}, 21, 0.02, robot=robot_files)
        robot = robots.setdefault("robot", load_robot(scenario))
        P = imported_problem(scenario, robot).planning
        rec = Recording(robot, P.sensed.boxes, 0.0)
        if not (rec.is_valid(P.start) and rec.is_valid(P.goal)):
            continue
        plan_on_sensed_map(P, P.start, P.goal, 21, rec, "RRTConnect", 60.0, seed=1, max_checks=args.checks, reseed=True)
        motions += [(rec, *m) for m in rec.motions]
    wall, cpu, verdict = [], [], []
    for rec, q0, q1, ok in motions:
        t, c = time.perf_counter(), time.process_time()
        again = rec.compiled.motion_valid(q0, q1)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        assert again == ok, "the verdict changed between two calls"
        verdict.append(ok)
    wall_a, cpu_a, valid = np.array(wall), np.array(cpu), np.array(verdict)
    print(
        f"{args.sets}: {len(motions)} motions from {args.limit} problems "
        f"({valid.mean():.0%} valid); load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    print(f"{'motions':12s} {'n':>6s} {'median':>10s} {'mean':>10s} {'median CPU':>11s} {'mean CPU':>10s}")
    for name, mask in (("all", np.ones_like(valid)), ("valid", valid), ("colliding", ~valid)):
        if mask.any():
            w, c = wall_a[mask], cpu_a[mask]
            print(
                f"{name:12s} {mask.sum():6d} {np.median(w) * 1e6:8.1f} µs {w.mean() * 1e6:8.1f} µs "
                f"{np.median(c) * 1e6:9.1f} µs {c.mean() * 1e6:8.1f} µs"
            )


if __name__ == "__main__":
    main()
