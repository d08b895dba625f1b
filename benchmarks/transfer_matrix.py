"""How far does one demonstration carry? Test problems × demos of a roadmap, each demo's own route.

For every test problem and every demo d the guidance is start → d's inner keyposes → goal; the
scenario's guided planner plans it on the sensed map and the oracle reviews it. The matrix says
which demos a learner could possibly find for which problems (an upper bound for single-demo
routes), and whether the demos that were safe in their own training scene are the ones that
carry over. Prints the matrix ('#' accepted), per-demo counts, problems with at least one demo,
and the acceptance rate of demos that did / did not hit their own true scene.

    /work/venv/bin/python benchmarks/transfer_matrix.py [SCENARIO] --roadmap FILE [--problems 16]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from blind_cli.contracts import Guidance
from blind_cli.methods import build_critic, build_method
from blind_cli.roadmap import Roadmap, guidance_timesteps
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot, sample_problem, test_seeds


def demo_guidance(roadmap: Roadmap, demo: int, problem, T: int) -> Guidance:
    """Start → the demo's keyposes between its first and last → goal, at the demo's own times."""
    robot = problem.planning.robot
    v = np.flatnonzero(roadmap.demo == demo)
    v = v[np.argsort(roadmap.t[v])][1:-1]
    t = np.concatenate([[0.0], roadmap.t[v], [1.0]])
    ends = np.stack([problem.planning.start, problem.planning.goal])
    poses = np.concatenate([robot.fk(ends[0])[None], roadmap.poses(v), robot.fk(ends[1])[None]])
    configurations = np.concatenate([ends[:1], roadmap.configurations[v], ends[1:]])
    return Guidance(np.arange(len(t)), np.arange(len(t) - 1), guidance_timesteps(t, T), poses, configurations)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="fetch_box")
    ap.add_argument("--roadmap", required=True, type=Path)
    ap.add_argument("--problems", type=int, default=16)
    ap.add_argument("--method", default="blind", help="whose planner and options to use")
    args = ap.parse_args()

    scenario = load_scenario(resolve_scenario(args.scenario))
    robot = load_robot(scenario)
    roadmap = Roadmap.load(args.roadmap)
    planner, critic = build_method(scenario, args.method).planner, build_critic(scenario)
    T = scenario.planner.waypoints - 1
    demos = np.unique(roadmap.demo)
    accepted = np.zeros((args.problems, len(demos)), dtype=bool)
    for i, seed in enumerate(test_seeds(scenario, args.problems)):
        problem = sample_problem(scenario, robot, seed)
        for j, d in enumerate(demos):
            g = demo_guidance(roadmap, int(d), problem, T)
            result = planner.plan(problem.planning, g, np.random.default_rng(seed))
            accepted[i, j] = critic.review(problem, result.waypoints, g).accepted
        print(f"{seed:5d} {''.join('#' if a else '.' for a in accepted[i])}", flush=True)

    print("accepted per demo:", accepted.sum(axis=0).tolist())
    print(
        f"problems with at least one demo: {int(accepted.any(axis=1).sum())} of {args.problems}; "
        f"mean acceptance {accepted.mean():.3f}"
    )
    summary = args.roadmap.with_name(args.roadmap.name.replace(".npz", ".summary.json"))
    if summary.is_file():  # build-roadmap's bookkeeping: which demos hit their own true scene
        hit = np.array([d["collides_with_truth"] for d in json.loads(summary.read_text())["demos"]])
        if len(hit) == len(demos):
            for name, mask in (("safe in their own scene", ~hit), ("hit their own scene", hit)):
                rate = accepted[:, mask].mean() if mask.any() else float("nan")
                print(f"demos {name}: {int(mask.sum())}, acceptance {rate:.3f}")


if __name__ == "__main__":
    main()
