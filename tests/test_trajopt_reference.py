"""TrajOpt reproduces its reference plans (tests/data/trajopt_reference.npz) within 1e-9.

The reference is regenerated deliberately, by ``python tools/trajopt_reference.py``, when a change
is meant to change plans; a refactoring of the terms, the QP or the SQP loop must leave it alone.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from blind_cli.contracts import Guidance
from blind_cli.planners.trajopt import TrajOpt
from blind_cli.world.problems import sample_problem

FIXTURE = Path(__file__).parent / "data" / "trajopt_reference.npz"
GUIDANCE_FIELDS = ("vertices", "edges", "timesteps", "poses", "configurations")


def reference() -> tuple[list[dict], dict[str, np.ndarray]]:
    with np.load(FIXTURE, allow_pickle=False) as z:
        arrays = {name: z[name] for name in z.files}
    return json.loads(arrays.pop("header").tobytes().decode()), arrays


CASES, ARRAYS = reference()


@pytest.mark.parametrize(
    "i",
    range(len(CASES)),
    ids=[f"seed{c['seed']}-{'guided' if c['guided'] else 'plain'}-{c['options']}" for c in CASES],
)
def test_plan_matches_the_reference(i, scenario, robot):
    case = CASES[i]
    pp = sample_problem(scenario, robot, case["seed"]).planning
    guidance = Guidance(*(ARRAYS[f"{i}_guidance_{name}"] for name in GUIDANCE_FIELDS)) if case["guided"] else None
    result = TrajOpt(TrajOpt.Options(**case["planner_options"])).plan(pp, guidance, np.random.default_rng(case["seed"]))
    assert result.status == case["status"] and result.iterations == case["iterations"]
    assert bool(result.valid_on_sensed_map) == case["valid"]
    np.testing.assert_allclose(result.waypoints, ARRAYS[f"{i}_waypoints"], rtol=0, atol=1e-9)
