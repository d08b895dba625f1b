"""Guided TrajOpt and plain TrajOpt on fetch_box problems; goal: guided median <= 0.1 s per plan.

(C++ TrajOpt reports 0.08-0.18 s on 7-DOF arms.) Problems: ``sample_problem`` on the scenario's
test seeds. Guidance for the guided planner: the scenario's task-model roadmap (OMPL
demonstrations on training scenes, ``blind_cli.demos``, cached by ``roadmap_cache``; built on
the first run, which takes a minute), connected to each problem, and its least-cost path under
``base_costs`` (what every learner starts from). Plain TrajOpt starts from its seeded random
trajectory. Each plan is also run with a second qpsolvers solver (default osqp) on the same
problem and seed, reported as a ratio to piqp.

Prints, per planner and solver: medians of time per plan (wall and CPU) and its split (wall: QP /
collision incl. the dense validation / FK / other), median iterations, how many converged and how many are
free on the sensed map.

    OMP_NUM_THREADS=1 /work/venv/bin/python benchmarks/bench_trajopt.py [--problems 20] [--other osqp]

``--mbm DIR``: plain TrajOpt on MotionBenchMaker problems instead (``benchmarks/fetch_mbm.py``
fetches them), each plan exactly as ``blind plan-benchmark DIR --planners trajopt`` runs it (the
whole scene as the sensed map, the success re-checked with coal on the true primitives); prints
per problem the outcome, wall and CPU time (``time.process_time``) of the plan, and the medians
over the solved; ``--profile N`` runs the first N under cProfile and prints where the time went.

    nice -n 10 python benchmarks/bench_trajopt.py --mbm DIR [--sets box] [-n 30] [--timeout 1]
        [--set OPTION=VALUE ...] [--profile 5]
"""

from __future__ import annotations

import argparse
import os
import warnings

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one core
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402


def run(planner, cases, guided: bool):
    import time

    results = []
    for i, (pp, guidance) in enumerate(cases):
        cpu = time.process_time()
        result = planner.plan(pp, guidance if guided else None, np.random.default_rng(i))
        result.timings["cpu"] = time.process_time() - cpu  # the CPU the plan got (wall is inflated by load)
        results.append(result)
    return results


def summary(name: str, results) -> dict:
    keys = ("total", "cpu", "qp", "collision", "fk", "other")
    med = {k: float(np.median([r.timings[k] for r in results])) for k in keys}
    its = float(np.median([r.iterations for r in results]))
    conv = sum(r.status == "converged" for r in results)
    valid = sum(r.valid_on_sensed_map for r in results)
    print(
        f"{name:22s} {med['total'] * 1e3:7.1f} ms wall, {med['cpu'] * 1e3:7.1f} ms CPU  (qp {med['qp'] * 1e3:5.1f}, collision {med['collision'] * 1e3:5.1f},"
        f" fk {med['fk'] * 1e3:5.1f}, other {med['other'] * 1e3:5.1f})  iterations {its:4.1f}"
        f"  converged {conv}/{len(results)}  free on sensed map {valid}/{len(results)}"
    )
    return med


def mbm(args) -> None:
    """Plain TrajOpt on MotionBenchMaker problems, as ``blind plan-benchmark`` plans them."""
    import cProfile
    import pstats
    import time

    from blind_cli.benchmark.planning import find_problems, parse_settings, run_plan

    problems = find_problems(args.mbm, args.sets.split(","), args.n)
    options = parse_settings([f"trajopt.{s}" for s in args.set], ["trajopt"])["trajopt"]
    run_plan(problems[0], "trajopt", options, args.waypoints, 0.02, args.timeout)  # compile and cache outside
    rows, profile = [], cProfile.Profile()
    for k, files in enumerate(problems):
        profiled = k < args.profile
        c0, w0 = time.process_time(), time.perf_counter()
        if profiled:
            profile.enable()
        row = run_plan(files, "trajopt", options, args.waypoints, 0.02, args.timeout)
        if profiled:
            profile.disable()
        row["cpu_all"], row["wall_all"] = time.process_time() - c0, time.perf_counter() - w0
        cpu = row.get("timings", {}).get("cpu")
        rows.append(row)
        print(
            f"{files.problem_set}/{files.name} {row['reason']:42s} {row.get('planner_status', '-'):16s}"
            f" its {row.get('iterations', 0):4d}  plan wall {row.get('time', 0.0):6.3f} s"
            + (f" cpu {cpu:6.3f} s" if cpu is not None else "")
            + f"  (with import/check: cpu {row['cpu_all']:.2f} s)",
            flush=True,
        )
    solved = [r for r in rows if r["success"]]
    reasons: dict[str, int] = {}
    for r in rows:
        reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    med = lambda xs: float(np.median(xs)) if len(xs) else float("nan")  # noqa: E731
    print(
        f"\nsolved {len(solved)}/{len(rows)}; median plan time of the solved: wall {med([r['time'] for r in solved]):.3f} s,"
        f" cpu {med([r['timings'].get('cpu', np.nan) for r in solved]):.3f} s;"
        f" of all planned: cpu {med([r['timings'].get('cpu', np.nan) for r in rows if 'timings' in r]):.3f} s"
    )
    print("outcomes:", ", ".join(f"{k} {v}" for k, v in sorted(reasons.items(), key=lambda kv: -kv[1])))
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.profile:
        print(f"\ncProfile of the first {min(args.profile, len(rows))} plans (cumulative):")
        pstats.Stats(profile).sort_stats("cumulative").print_stats(40)
        pstats.Stats(profile).sort_stats("tottime").print_stats(25)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=20)
    ap.add_argument("--other", default="osqp", help="second qpsolvers solver to compare with piqp ('' to skip)")
    ap.add_argument("--mbm", default=None, help="a folder of MotionBenchMaker problems: plain TrajOpt on them")
    ap.add_argument("--sets", default="box", help="--mbm: the problem sets")
    ap.add_argument("-n", type=int, default=30, help="--mbm: the first n problems of each set")
    ap.add_argument("--timeout", type=float, default=1.0, help="--mbm: seconds per plan (wall, as plan-benchmark)")
    ap.add_argument("--waypoints", type=int, default=21, help="--mbm: waypoints")
    ap.add_argument("--set", action="append", default=[], help="--mbm: OPTION=VALUE of TrajOpt.Options")
    ap.add_argument("--profile", type=int, default=0, help="--mbm: profile the first N plans")
    args = ap.parse_args()
    if args.mbm:
        mbm(args)
        return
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
