"""Guided TrajOpt and plain TrajOpt on fetch_box problems; goal: guided median <= 0.1 s per plan.

(C++ TrajOpt reports 0.08-0.18 s on 7-DOF arms.) Problems: ``sample_problem`` on the scenario's
test seeds. Guidance for the guided planner: the scenario's task-model roadmap (OMPL
demonstrations on training scenes, ``blind_cli.demos``, cached by ``roadmap_cache``; built on
the first run, which takes a minute), connected to each problem, and its least-cost path under
``base_costs`` (what every learner starts from). Plain TrajOpt starts from its seeded random
trajectory. Each plan is also run with a second qpsolvers solver (default osqp) on the same
problem and seed, reported as a ratio to piqp.

Prints, per planner and solver: medians of time per plan and its split (QP / collision incl.
the dense validation / FK / other), median iterations, how many converged and how many are
free on the sensed map.

    OMP_NUM_THREADS=1 /work/venv/bin/python benchmarks/bench_trajopt.py [--problems 20] [--other osqp]
"""

from __future__ import annotations

import argparse
import os
import warnings

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one core
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402


def run(planner, cases, guided: bool):
    results = []
    for i, (pp, guidance) in enumerate(cases):
        results.append(planner.plan(pp, guidance if guided else None, np.random.default_rng(i)))
    return results


def summary(name: str, results) -> dict:
    med = {k: float(np.median([r.timings[k] for r in results])) for k in ("total", "qp", "collision", "fk", "other")}
    its = float(np.median([r.iterations for r in results]))
    conv = sum(r.status == "converged" for r in results)
    valid = sum(r.valid_on_sensed_map for r in results)
    print(
        f"{name:22s} {med['total'] * 1e3:7.1f} ms  (qp {med['qp'] * 1e3:5.1f}, collision {med['collision'] * 1e3:5.1f},"
        f" fk {med['fk'] * 1e3:5.1f}, other {med['other'] * 1e3:5.1f})  iterations {its:4.1f}"
        f"  converged {conv}/{len(results)}  free on sensed map {valid}/{len(results)}"
    )
    return med


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=20)
    ap.add_argument("--other", default="osqp", help="second qpsolvers solver to compare with piqp ('' to skip)")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", message="OSQP exited")  # counted: an unsolved QP is a failed step

    import qpsolvers

    from blind_cli.planners.trajopt import TrajOpt
    from blind_cli.roadmap import base_costs, connect, guidance_search
    from blind_cli.roadmap_cache import cached_roadmap
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot, sample_problem, test_seeds

    sc = load_scenario(resolve_scenario("fetch_box"))
    robot = load_robot(sc)
    roadmap = cached_roadmap(sc, robot)
    cases = []
    for seed in test_seeds(sc, args.problems):
        pp = sample_problem(sc, robot, seed).planning
        g = connect(roadmap, pp, sc.roadmap)
        cases.append((pp, guidance_search(g, base_costs(g), pp.waypoints)))
    print(
        f"{len(cases)} fetch_box problems, {sc.planner.waypoints} waypoints, {robot.dof} DOF,"
        f" {len(robot.sphere_radii)} spheres, median {np.median([len(pp.sensed.boxes) for pp, _ in cases]):.0f}"
        f" sensed boxes, median {np.median([len(g) for _, g in cases]):.0f} guidance poses\n"
    )

    solvers = ["piqp"] + ([args.other] if args.other and args.other in qpsolvers.available_solvers else [])
    if args.other and args.other not in solvers:
        print(f"({args.other} is not installed: pip install {args.other})")
    planner = {s: TrajOpt(TrajOpt.Options(qp_solver=s)) for s in solvers}
    TrajOpt().plan(cases[0][0], cases[0][1], np.random.default_rng(0))  # imports and caches outside the timing
    medians = {}
    for guided, label in ((True, "guided"), (False, "plain")):
        for s in solvers:
            medians[label, s] = summary(f"{label} trajopt, {s}", run(planner[s], cases, guided))
        if len(solvers) > 1:
            a, b = medians[label, solvers[1]], medians[label, "piqp"]
            print(f"{'':22s} {solvers[1]} / piqp: total x{a['total'] / b['total']:.2f}, qp x{a['qp'] / b['qp']:.2f}")
        print()


if __name__ == "__main__":
    main()
