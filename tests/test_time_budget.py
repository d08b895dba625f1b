"""Planner.plan's time budget (an honest termination condition): honoured by TrajOpt and OMPL."""

from __future__ import annotations

import time

import numpy as np

from blind_cli.contracts import Guidance, PlanResult, TimeBudget
from blind_cli.planners.ompl import GuidedOMPL
from blind_cli.planners.trajopt import TrajOpt
from test_trajopt import GOAL, START, guidance_through, problem, thin_wall


def test_the_budget_counts_down():
    budget = TimeBudget(0.05)
    assert 0.0 < budget.remaining() <= 0.05 and not budget.expired()
    time.sleep(0.06)
    assert budget.expired() and budget.remaining() == 0.0
    assert TimeBudget().remaining() == np.inf and not TimeBudget().expired()


def test_trajopt_stops_when_the_budget_is_spent_and_says_so():
    pb = problem(thin_wall(), waypoints=11)
    g = guidance_through(pb, 0.5 * (START + GOAL), 4)
    poses = g.poses.copy()
    poses[1, :3, 3] = [3.0, 0.0, 0.5]  # out of reach: never feasible
    far = Guidance(g.vertices, g.edges, g.timesteps, poses, g.configurations)
    free = TrajOpt(TrajOpt.Options(restarts=1)).plan(pb, far, np.random.default_rng(1))
    spent = TrajOpt(TrajOpt.Options(restarts=1)).plan(pb, far, np.random.default_rng(1), budget=TimeBudget(0.0))
    assert free.status not in (PlanResult.CONVERGED, PlanResult.TIMEOUT) and free.iterations > 0  # a failure of its own
    assert spent.status == PlanResult.TIMEOUT and spent.iterations == 0
    assert spent.waypoints.shape == free.waypoints.shape
    unlimited = TrajOpt(TrajOpt.Options(restarts=1)).plan(pb, far, np.random.default_rng(1), budget=TimeBudget(None))
    np.testing.assert_array_equal(unlimited.waypoints, free.waypoints)  # no limit: the same plan
    # a feasible plan is a solution however little time was left
    easy = TrajOpt().plan(pb, None, np.random.default_rng(1), budget=TimeBudget(30.0))
    assert easy.status == PlanResult.CONVERGED


def test_ompl_stops_when_the_budget_is_spent_and_says_so():
    pb = problem(thin_wall(), waypoints=11)
    spent = GuidedOMPL(GuidedOMPL.Options(timeout=3.0)).plan(pb, None, np.random.default_rng(1), budget=TimeBudget(0.0))
    assert spent.status == PlanResult.TIMEOUT and spent.waypoints.shape == (11, pb.robot.dof)
    t0 = time.perf_counter()
    short = GuidedOMPL(GuidedOMPL.Options(timeout=30.0)).plan(
        pb, None, np.random.default_rng(1), budget=TimeBudget(0.5)
    )
    assert time.perf_counter() - t0 < 10.0  # bounded by the budget (generously: the machine is shared)
    assert short.status in (PlanResult.CONVERGED, PlanResult.COLLISION, PlanResult.TIMEOUT)
