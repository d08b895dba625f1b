"""TrajOpt's terms compose: a new constraint is a new Term class added to the planner's list."""

from __future__ import annotations

import numpy as np

from blind_cli.collision import Boxes
from blind_cli.planners.trajopt import JointVelocityLimit, Terms, Timer, TrajOpt
from test_trajopt import GOAL, START, guidance_through, problem, robot

LIMIT = 0.36  # below the 0.373 rad step the plan below takes without the limit, above what the pose needs


class VelocityLimitedTrajOpt(TrajOpt):
    """TrajOpt with a joint-velocity limit: eq. (1)'s terms plus one."""

    def problem_terms(self, problem, guidance, reference):
        costs, terms = super().problem_terms(problem, guidance, reference)
        return costs, terms + [JointVelocityLimit(LIMIT, problem.waypoints - 1, problem.robot.dof)]


def swinging_guidance(pb):
    """A guidance pose at t = 3 that makes the forearm and wrist rolls swing fast early on."""
    via = 0.5 * (START + GOAL)
    via[3] += 1.2
    via[5] += 1.0
    return guidance_through(pb, via, 3)


def test_a_joint_velocity_limit_is_one_more_term():
    pb = problem(Boxes.empty(), waypoints=11)
    g = swinging_guidance(pb)
    free = TrajOpt().plan(pb, g, np.random.default_rng(0))
    limited = VelocityLimitedTrajOpt().plan(pb, g, np.random.default_rng(0))
    assert free.status == limited.status == "converged"
    assert np.abs(np.diff(free.waypoints, axis=0)).max() > LIMIT + 0.01
    assert np.abs(np.diff(limited.waypoints, axis=0)).max() <= LIMIT + 1e-4
    assert limited.violations["joint_velocity_limit"] <= 1e-4 and limited.violations["pose_position"] <= 1e-4


def test_the_velocity_limit_rows_are_its_exact_linearisation():
    pb = problem(Boxes.empty(), waypoints=6)
    T, d = 5, robot().dof
    X = TrajOpt.straight_line(START, GOAL, T + 1) + np.random.default_rng(1).normal(0.0, 0.2, (T + 1, d))
    X[[0, T]] = START, GOAL
    terms = Terms(pb, None, TrajOpt.Options(), Timer(), extra=[JointVelocityLimit(0.1, T, d)])
    lin = terms.evaluate(X).linear
    kind, first, end = lin.blocks["joint_velocity_limit"]
    assert kind == "hinge" and end - first == 2 * T * d
    step = np.random.default_rng(2).normal(0.0, 0.05, (T - 1) * d)
    Y = X.copy()
    Y[1:T] += step.reshape(T - 1, d)
    moved = terms.evaluate(Y).linear
    # linear in X: the model at a step is the value there
    np.testing.assert_allclose(lin.hinge_model(step)[first:end], moved.v[first:end], atol=1e-12)


def test_constraints_are_weighted_by_the_penalty_and_costs_are_not():
    pb = problem(Boxes.empty(), waypoints=6)
    T, d = 5, robot().dof
    as_cost = JointVelocityLimit(0.1, T, d, coeff=2.0)
    as_cost.name, as_cost.constraint = "velocity_cost", False
    terms = Terms(pb, None, TrajOpt.Options(), Timer(), extra=[JointVelocityLimit(0.1, T, d), as_cost])
    X = TrajOpt.straight_line(START, GOAL, T + 1)
    ev = terms.evaluate(X)
    w, _ = ev.linear.weights(10.0)
    _, first, end = ev.linear.blocks["joint_velocity_limit"]
    _, cfirst, cend = ev.linear.blocks["velocity_cost"]
    np.testing.assert_array_equal(w[first:end], 10.0)
    np.testing.assert_array_equal(w[cfirst:cend], 2.0)
    assert "velocity_cost" not in ev.violations  # a cost is not a violated constraint
    hinge = np.maximum(ev.linear.v[cfirst:cend], 0.0).sum()
    assert np.isclose(ev.cost - ev.quadratic, 2.0 * hinge) and hinge > 0
