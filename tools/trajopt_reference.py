"""Regenerate tests/data/trajopt_reference.npz: TrajOpt's plans on a fixed set of fetch_box problems.

tests/test_trajopt_reference.py replans every case and asks for the same waypoints within 1e-9, so
a refactoring of the planner (terms, QP assembly, the SQP loop) that changes no plan passes, and one
that does fails. A change that is MEANT to change plans (a new term, a new default) regenerates the
file deliberately with this script and says so in its commit:

    BLIND_CACHE=... python tools/trajopt_reference.py [--seeds 0 3 4] [--keep-guidance]

``--keep-guidance`` replans the cases of the existing file with the guidance stored in it (no
roadmap is built or loaded): for a planner change, which leaves the guidance alone.

Cases: fetch_box problems ``--seeds`` (0 ends in a constraint violation, 3 and 4 converge), each
planned guided (the guidance is the
least-cost path of the scenario's roadmap under the base costs, stored in the file so the test needs
no roadmap) with TrajOpt's defaults (preset blind: ``init_ik: chain``) and with preset paper's
options (``init_ik: line``), and plain with the defaults. The generator of a case is ``default_rng(seed)``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # the suite's BLAS
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

FIXTURE = Path(__file__).resolve().parents[1] / "tests" / "data" / "trajopt_reference.npz"
GUIDANCE_FIELDS = ("vertices", "edges", "timesteps", "poses", "configurations")


def cases(seeds: list[int]) -> list[dict]:
    """The cases: seed, guided or plain, which options (preset ``blind`` or ``paper``)."""
    return (
        [{"seed": s, "guided": True, "options": "blind"} for s in seeds]
        + [{"seed": s, "guided": True, "options": "paper"} for s in seeds]
        + [{"seed": s, "guided": False, "options": "blind"} for s in seeds]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 3, 4])
    ap.add_argument("-o", "--output", type=Path, default=FIXTURE)
    ap.add_argument(
        "--keep-guidance",
        action="store_true",
        help="replan the existing file's cases with their stored guidance (no roadmap)",
    )
    args = ap.parse_args()

    from blind_cli.contracts import Guidance
    from blind_cli.planners.trajopt import TrajOpt
    from blind_cli.presets import plugin_defaults
    from blind_cli.roadmap import base_costs, connect, guidance_search
    from blind_cli.roadmap_cache import cached_roadmap
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot, sample_problem

    sc = load_scenario(resolve_scenario("fetch_box"))
    robot = load_robot(sc)
    options = {preset: plugin_defaults(preset, "planners", "trajopt") for preset in ("blind", "paper")}
    if args.keep_guidance:
        with np.load(FIXTURE, allow_pickle=False) as z:
            stored = {name: z[name] for name in z.files}
        old = json.loads(stored.pop("header").tobytes())
        todo = [{k: c[k] for k in ("seed", "guided", "options")} for c in old]
    else:
        roadmap = cached_roadmap(sc, robot)
        todo = cases(args.seeds)
    arrays, header = {}, []
    for i, case in enumerate(todo):
        pp = sample_problem(sc, robot, case["seed"]).planning
        guidance = None
        if case["guided"] and args.keep_guidance:
            guidance = Guidance(*(stored[f"{i}_guidance_{name}"] for name in GUIDANCE_FIELDS))
        elif case["guided"]:
            g = connect(roadmap, pp, sc.roadmap)
            guidance = guidance_search(g, base_costs(g), pp.waypoints)
        if guidance is not None:
            for name in GUIDANCE_FIELDS:
                arrays[f"{i}_guidance_{name}"] = np.asarray(getattr(guidance, name))
        previous = stored.get(f"{i}_waypoints") if args.keep_guidance else None
        result = TrajOpt(TrajOpt.Options(**options[case["options"]])).plan(
            pp, guidance, np.random.default_rng(case["seed"])
        )
        arrays[f"{i}_waypoints"] = result.waypoints
        header.append(
            {
                **case,
                "planner_options": options[case["options"]],
                "status": result.status,
                "iterations": result.iterations,
                "valid": bool(result.valid_on_sensed_map),
            }
        )
        moved = (
            ""
            if previous is None
            else f"; was {old[i]['status']} in {old[i]['iterations']} iterations, "
            f"waypoints moved ≤ {np.abs(result.waypoints - previous).max():.3g} (rad or m)"
        )
        print(
            f"case {i}: seed {case['seed']} {'guided' if case['guided'] else 'plain'} {case['options']} options: "
            f"{result.status}, {result.iterations} iterations, {result.timings['total']:.2f} s{moved}"
        )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.output, header=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8), **arrays)
    print(f"wrote {args.output} ({args.output.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
