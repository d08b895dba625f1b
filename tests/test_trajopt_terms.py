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


def dense_minimum(r, X: np.ndarray, per_segment: int, gap) -> np.ndarray:
    """min over each segment of ``gap(sphere centres)`` at ``per_segment`` configurations along it."""
    s = np.linspace(0.0, 1.0, per_segment)[:, None]
    return np.array([gap(r.sphere_centers((1 - s) * X[t] + s * X[t + 1])).min() for t in range(len(X) - 1)])


def test_swept_terms_see_what_happens_between_waypoints():
    """The swept box and self rows are, per segment, the least clearance over the motion (densely
    sampled here) within the chord error of their sub-steps: the waypoints alone miss it."""
    from blind_cli.planners.trajopt import SweptBoxCollision, SweptSelfCollision
    from blind_cli.planners.trajopt.terms import Point

    r = robot()
    p = r.fk(0.5 * (START + GOAL))[:3, 3]
    block = Boxes.aabb([p + [-0.1, -0.1, -0.30]], [p + [0.1, 0.1, -0.17]])
    pb = problem(block, waypoints=3)
    X = np.tile(0.5 * (START + GOAL), (3, 1))
    X[:, 4] = [1.86, -0.70, 1.86]  # the elbow swings the forearm past the upper arm and back
    terms = Terms(pb, None, TrajOpt.Options(check_distance=1.0), Timer())
    point = Point(X, r, Timer())
    swept_box = next(t for t in terms.terms if isinstance(t, SweptBoxCollision))
    swept_self = next(t for t in terms.terms if isinstance(t, SweptSelfCollision))
    radii, pairs = r.sphere_radii, r.self_pairs
    i, j = pairs[:, 0], pairs[:, 1]

    def self_gap(C):
        return np.linalg.norm(C[:, i] - C[:, j], axis=2) - radii[i] - radii[j] - swept_self.threshold

    def box_gap(C):
        from blind_cli.collision import sphere_box_sd

        return sphere_box_sd(C.reshape(-1, 3), np.tile(radii, len(C)), block)[0]

    for term, gap, ds in ((swept_self, self_gap, 0.0), (swept_box, box_gap, pb.safe_distance)):
        rows = term.rows(point)
        (t, _), _ = rows.parts
        seen = np.array([ds - rows.values[t == k].max() for k in range(2)])  # least clearance per segment
        truth = dense_minimum(r, X, 400, gap)
        waypoints = np.array([gap(r.sphere_centers(X[[k, k + 1]])).min() for k in range(2)])
        assert np.all(np.abs(seen - truth) < 2e-3), (term.name, seen, truth)
        assert np.any(waypoints - truth > 1e-2), term.name  # this motion dips between its waypoints


def test_compiled_sphere_jacobians_equal_pinocchio():
    from blind_cli.planners.trajopt.terms import sphere_jacobians

    r = robot()
    rng = np.random.default_rng(3)
    Q = np.array([r.random_configuration(rng) for _ in range(20)])
    C, J = r.sphere_centers_and_jacobians(Q)
    np.testing.assert_allclose(sphere_jacobians(r, Q, C), J, rtol=0, atol=1e-9)


def segment_offsets(r, X: np.ndarray, guidance) -> np.ndarray:
    """How far the end effector is, at every waypoint, from the straight segment between the
    guidance poses around it."""
    P = r.fk_many(X)[:, :3, 3]
    tau = np.asarray(guidance.timesteps)
    G = np.asarray(guidance.poses)[:, :3, 3]
    out = []
    for t in range(len(X)):
        k = min(int(np.searchsorted(tau, t, side="right")) - 1, len(tau) - 2)
        a, b = G[k], G[k + 1]
        s = np.clip((P[t] - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        out.append(np.linalg.norm(P[t] - (a + s * (b - a))))
    return np.array(out)


def test_the_guidance_tube_keeps_the_end_effector_on_the_guidance_segments():
    pb = problem(Boxes.empty(), waypoints=11)
    g = swinging_guidance(pb)
    free = TrajOpt().plan(pb, g, np.random.default_rng(0))
    tube = TrajOpt(TrajOpt.Options(guidance_tube=0.02)).plan(pb, g, np.random.default_rng(0))
    assert free.status == tube.status == "converged"
    assert segment_offsets(robot(), free.waypoints, g).max() > 0.05  # eq. (1) alone lets it swing off
    assert segment_offsets(robot(), tube.waypoints, g).max() <= 0.02 + 1e-3
    assert tube.violations["guidance_tube"] <= 1e-4 and tube.violations["pose_position"] <= 1e-4


def test_the_guidance_tube_rows_are_its_linearisation():
    from blind_cli.planners.trajopt import GuidanceTube
    from blind_cli.planners.trajopt.terms import Point

    r = robot()
    pb = problem(Boxes.empty(), waypoints=11)
    g = swinging_guidance(pb)
    X = TrajOpt.straight_line(START, GOAL, 11) + np.random.default_rng(3).normal(0.0, 0.1, (11, r.dof))
    term = GuidanceTube(g.timesteps, np.asarray(g.poses)[:, :3, 3], 10, r.dof, 0.02)
    assert term.t.tolist() == [1, 2, 4, 5, 6, 7, 8, 9]  # every inner waypoint but the guidance pose's
    rows = term.rows(Point(X, r, Timer()))
    np.testing.assert_allclose(rows.values, segment_offsets(r, X, g)[term.t] - 0.02, atol=1e-12)
    ((t, grad),) = rows.parts
    step = np.random.default_rng(4).normal(0.0, 1e-5, X.shape)
    moved = term.rows(Point(X + step, r, Timer())).values
    np.testing.assert_allclose(moved - rows.values, np.einsum("ij,ij->i", grad, step[t]), atol=1e-8)


def test_the_swept_guidance_tube_holds_between_waypoints_too():
    pb = problem(Boxes.empty(), waypoints=11)
    g = swinging_guidance(pb)
    r = robot()
    plan = TrajOpt(TrajOpt.Options(guidance_tube=0.02, guidance_tube_swept=True)).plan(pb, g, np.random.default_rng(0))
    assert plan.status == "converged"
    X = plan.waypoints
    s = np.linspace(0.0, 1.0, 20)[:, None]
    dense = np.concatenate([(1 - s) * X[t] + s * X[t + 1] for t in range(len(X) - 1)])
    tau = np.repeat(np.arange(len(X) - 1), 20)
    G = np.asarray(g.poses)[:, :3, 3]
    k = np.searchsorted(np.asarray(g.timesteps), tau, side="right") - 1
    P = r.fk_many(dense)[:, :3, 3]
    a, b = G[k], G[k + 1]
    u = b - a
    w = np.clip(np.einsum("ij,ij->i", P - a, u) / np.einsum("ij,ij->i", u, u), 0.0, 1.0)
    off = np.linalg.norm(P - (a + w[:, None] * u), axis=1)
    assert off.max() <= 0.02 + 2e-3  # the sub-steps' chord error
