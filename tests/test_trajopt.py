"""Guided / plain TrajOpt (paper eq. 1) on the real Fetch model, real collision code and real piqp."""

from __future__ import annotations

import json
from functools import cache

import numpy as np
import pytest
from pydantic import ValidationError
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.collision import Boxes, path_is_free
from blind_cli.contracts import Guidance, PlanningProblem, PlanResult
from blind_cli.errors import BlindError
from blind_cli.planners.trajopt import ConvexQP, Terms, Timer, TrajOpt, initial, smoothness_hessian
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot
from blind_cli.world.sensor import SensedMap

# the arm reaches forward and swings from the left (+y) to the right; its end effector passes
# x ≈ 0.79, y = 0, z ≈ 0.5 half way
START = np.array([0.2, 0.9, 0.0, 0.0, 0.6, 0.0, 0.9, 0.0])
GOAL = np.array([0.2, -0.9, 0.0, 0.0, 0.6, 0.0, 0.9, 0.0])


@cache
def robot():
    return load_robot(load_scenario(resolve_scenario("fetch_box")))


def sensed(boxes: Boxes) -> SensedMap:
    return SensedMap(
        0.04,
        boxes.centers.copy(),
        boxes,
        np.eye(4),
        np.zeros(3, np.int64),
        np.zeros((1, 1, 1), np.uint8),
        np.zeros((0, 3)),
    )


def thin_wall() -> Boxes:
    """1 cm thick (y), across the middle of the swing: the straight line runs through it."""
    p = robot().fk(0.5 * (START + GOAL))[:3, 3]
    return Boxes.aabb([[p[0] - 0.25, -0.005, p[2] - 0.35]], [[p[0] + 0.15, 0.005, p[2] + 0.15]])


def problem(boxes: Boxes, waypoints: int = 11) -> PlanningProblem:
    return PlanningProblem(robot(), START, GOAL, sensed(boxes), waypoints, 0.02)


def guidance_through(pb: PlanningProblem, q_via: np.ndarray, tau: int) -> Guidance:
    """One guidance pose in the middle, the end-effector pose of ``q_via``, at timestep ``tau``."""
    T = pb.waypoints - 1
    configs = np.stack([pb.start, q_via, pb.goal])
    return Guidance(np.arange(3), np.arange(2), np.array([0, tau, T]), robot().fk_many(configs), configs)


def rotation_angle(Ra, Rb) -> float:
    return float(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1.0) / 2.0, -1.0, 1.0)))


def test_free_space_gives_the_straight_line():
    pb = problem(Boxes.empty())
    result = TrajOpt().plan(pb, None, np.random.default_rng(0))
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map
    # the random initial trajectory is forgotten: (1a) alone is minimised by the straight line
    assert np.abs(result.waypoints - TrajOpt.straight_line(START, GOAL, 11)).max() < 1e-4
    assert set(result.violations) == {
        "collision",
        "swept_collision",
        "self_collision",
        "swept_self_collision",
        "pose_position",
        "pose_orientation",
        "joint_limits",
    }
    assert set(result.timings) == {"total", "qp", "collision", "fk", "other"}
    assert result.timings["total"] >= result.timings["qp"] > 0


def test_swept_constraint_keeps_segments_clear_of_a_thin_wall():
    wall = thin_wall()
    pb = problem(wall, waypoints=5)  # few waypoints: the wall fits between them
    swept = TrajOpt().plan(pb, None, np.random.default_rng(0))
    assert swept.status == PlanResult.CONVERGED
    ok, clearance = path_is_free(robot(), swept.waypoints, wall, 0.0, 0.02, 0.01)
    assert ok and swept.valid_on_sensed_map
    assert clearance.min() > 0.0
    # the same problem with the waypoint constraint only: every waypoint is clear, a segment is not
    discrete = TrajOpt(TrajOpt.Options(swept=False, restarts=0)).plan(pb, None, np.random.default_rng(0))
    assert discrete.violations["collision"] <= 1e-4
    ok, clearance = path_is_free(robot(), discrete.waypoints, wall, 0.0, 0.02, 0.01)
    assert not ok and clearance.min() < 0.0
    assert not discrete.valid_on_sensed_map


def test_guidance_pose_is_reached_around_the_wall():
    wall = thin_wall()
    pb = problem(wall, waypoints=11)
    q_via = 0.5 * (START + GOAL) + np.array([0.0, 0.0, -0.5, 0.0, 0.3, 0.0, 0.0, 0.0])  # above the wall
    g = guidance_through(pb, q_via, 4)
    result = TrajOpt().plan(pb, g, np.random.default_rng(0))
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map
    F = robot().fk(result.waypoints[4])
    assert np.linalg.norm(F[:3, 3] - g.poses[1][:3, 3]) < 0.01
    assert rotation_angle(F[:3, :3], g.poses[1][:3, :3]) < 0.05
    assert result.violations["pose_position"] < 0.01 and result.violations["pose_orientation"] < 0.05
    # position-only mode leaves the orientation free
    loose = TrajOpt(TrajOpt.Options(position_only=True)).plan(pb, g, np.random.default_rng(0))
    assert np.linalg.norm(robot().fk(loose.waypoints[4])[:3, 3] - g.poses[1][:3, 3]) < 0.01
    assert loose.violations["pose_orientation"] == 0.0


def test_linearisation_matches_finite_differences():
    """Every row of the QP model (waypoint, swept and self collision, pose) against central differences.

    The block sits below the swing, clear of it: inside an obstacle the swept distance of a
    capsule through a plate is its (constant) depth, where only a subgradient exists.
    """
    p = robot().fk(0.5 * (START + GOAL))[:3, 3]
    block = Boxes.aabb([p + [-0.1, -0.1, -0.35]], [p + [0.1, 0.1, -0.15]])
    pb = problem(block, waypoints=7)
    T, d = 6, robot().dof
    rng = np.random.default_rng(4)
    X = TrajOpt.straight_line(START, GOAL, T + 1)
    X[1:T] += rng.normal(0.0, 0.05, (T - 1, d))
    assert path_is_free(robot(), X, block, 0.0, 0.02, 0.01)[0]
    g = guidance_through(pb, X[3] + rng.normal(0.0, 0.2, d), 3)
    options = TrajOpt.Options(check_distance=0.5)  # far pairs too: many rows of every kind
    terms = Terms(pb, g, options, Timer())
    lin = terms.evaluate(X).linear
    kinds = {
        "a": (lin.a_rows, lin.a_cols, lin.a_vals, len(lin.v)),
        "b": (lin.b_rows, lin.b_cols, lin.b_vals, len(lin.h)),
    }
    assert len(lin.v) > 100 and len(lin.h) == 6
    dense = {}
    for key, (rows, cols, vals, m) in kinds.items():
        A = np.zeros((m, (T - 1) * d))
        np.add.at(A, (rows, cols), vals)
        dense[key] = A
    h = 1e-6
    for k in range((T - 1) * d):
        t, j = divmod(k, d)
        Xp, Xm = X.copy(), X.copy()
        Xp[t + 1, j] += h
        Xm[t + 1, j] -= h
        lp, lm = terms.evaluate(Xp).linear, terms.evaluate(Xm).linear
        assert len(lp.v) == len(lm.v) == len(lin.v)  # the same pairs on both sides
        np.testing.assert_allclose((lp.v - lm.v) / (2 * h), dense["a"][:, k], atol=2e-5)
        np.testing.assert_allclose((lp.h - lm.h) / (2 * h), dense["b"][:, k], atol=2e-5)


def test_unreachable_guidance_is_reported_not_raised():
    pb = problem(Boxes.empty(), waypoints=9)
    g = guidance_through(pb, 0.5 * (START + GOAL), 4)
    poses = g.poses.copy()
    poses[1, :3, 3] = [3.0, 0.0, 0.5]  # 3 m away: no configuration reaches it
    far = Guidance(g.vertices, g.edges, g.timesteps, poses, g.configurations)
    result = TrajOpt(TrajOpt.Options(restarts=1)).plan(pb, far, np.random.default_rng(0))
    assert result.status == PlanResult.POSE_TOLERANCE and result.valid_on_sensed_map  # free, the pose missed
    assert result.violations["pose_position"] > 1.0
    assert result.waypoints.shape == (9, robot().dof)
    np.testing.assert_allclose(result.waypoints[[0, -1]], [START, GOAL])


def test_plain_trajopt_differs_between_seeds_around_an_obstacle():
    pb = problem(thin_wall(), waypoints=11)
    planner = TrajOpt()
    a = planner.plan(pb, None, np.random.default_rng(1))
    b = planner.plan(pb, None, np.random.default_rng(2))
    again = planner.plan(pb, None, np.random.default_rng(1))
    assert np.abs(a.waypoints - b.waypoints).max() > 1e-2
    np.testing.assert_array_equal(a.waypoints, again.waypoints)  # seeded: reproducible


def test_initial_trajectories_are_tried_least_colliding_first():
    """Multiple initialisation (``random_candidates``): the straight line through the wall and
    random candidates, ranked by how deep they run through the sensed map; the default keeps one
    random start (P-TrajOpt's), the straight line is tried as listed."""
    wall = thin_wall()
    pb = problem(wall, waypoints=11)
    line = TrajOpt.straight_line(START, GOAL, 11)
    q_via = 0.5 * (START + GOAL) + np.array([0.0, 0.0, -0.5, 0.0, 0.3, 0.0, 0.0, 0.0])  # above the wall
    over = np.vstack([TrajOpt.straight_line(START, q_via, 6), TrajOpt.straight_line(q_via, GOAL, 6)[1:]])
    through, around, free = initial.collision_costs(pb, [line, over, line[:1].repeat(11, axis=0)])
    assert through > 0.005 and around < 0.5 * through and free == 0.0
    assert initial.collision_costs(problem(Boxes.empty()), [line]).tolist() == [0.0]
    planner = TrajOpt(TrajOpt.Options(initialisations=["straight"], random_candidates=6, restarts=1))
    starts = list(planner.initial_trajectories(pb, None, line, np.random.default_rng(0)))
    assert len(starts) == 8  # 1 listed + 6 drawn, ranked; then 1 restart
    costs = initial.collision_costs(pb, starts[:7])
    assert np.all(np.diff(costs) >= 0) and costs[-1] > costs[0]
    assert any(np.array_equal(x, line) for x in starts[:7])
    plain = TrajOpt(TrajOpt.Options(initialisations=["straight", "random"], restarts=0))
    first, second = plain.initial_trajectories(pb, None, line, np.random.default_rng(0))
    assert np.array_equal(first, line) and not np.array_equal(second, line)
    result = planner.plan(pb, None, np.random.default_rng(0))
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map


def test_an_ompl_initialisation_starts_from_the_ompl_planners_path():
    """initialisations 'ompl': the first attempt starts from the ompl planner's path around the wall
    (free on the sensed map, the same path the planner returns for the same generator state), the
    next listed kind after it; with no OMPL path (a goal inside a box) it is skipped."""
    from blind_cli.planners.ompl import GuidedOMPL

    wall = thin_wall()
    pb = problem(wall, waypoints=11)
    line = TrajOpt.straight_line(START, GOAL, 11)
    planner = TrajOpt(TrajOpt.Options(initialisations=["ompl", "straight"], restarts=0))
    first, second = planner.initial_trajectories(pb, None, line, np.random.default_rng(3))
    expected = GuidedOMPL(GuidedOMPL.Options(reseed=True)).plan(pb, None, np.random.default_rng(3)).waypoints
    np.testing.assert_array_equal(first, expected)
    assert path_is_free(pb.robot, first, wall, 0.0)[0] and not path_is_free(pb.robot, line, wall, 0.0)[0]
    assert np.array_equal(second, line)
    result = planner.plan(pb, None, np.random.default_rng(3))
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map
    c = pb.robot.sphere_centers(GOAL[None])[0, -1:]  # a box around a sphere of the goal configuration
    blocked = problem(Boxes.aabb(c - 0.05, c + 0.05), waypoints=11)
    starts = list(planner.initial_trajectories(blocked, None, line, np.random.default_rng(3)))
    assert len(starts) == 1 and np.array_equal(starts[0], line)


def test_qp_the_solver_cannot_solve_is_a_failed_step():
    pb = problem(Boxes.empty(), waypoints=5)
    lin = Terms(pb, None, TrajOpt.Options(), Timer()).evaluate(TrajOpt.straight_line(START, GOAL, 5)).linear
    qp = ConvexQP((2.0 * smoothness_hessian(4, robot().dof)).tocsc(), np.zeros(3 * robot().dof), lin, 10.0)
    n = 3 * robot().dof
    assert qp.solve(np.full(n, 1.0), np.full(n, -1.0), "piqp") is None  # lower bound above upper
    assert qp.solve(np.full(n, -0.1), np.full(n, 0.1), "piqp") is not None


def test_options_are_checked():
    with pytest.raises(ValidationError, match="trust_box"):
        TrajOpt.Options(trust_box=0.2)  # unknown key
    with pytest.raises(BlindError, match="qp_solver"):
        TrajOpt(TrajOpt.Options(qp_solver="no-such-solver"))
    pb = problem(Boxes.empty(), waypoints=5)
    bad = Guidance(
        np.arange(3), np.arange(2), np.array([0, 4, 4]), np.tile(np.eye(4), (3, 1, 1)), np.stack([START, START, GOAL])
    )
    with pytest.raises(BlindError, match="timesteps"):
        TrajOpt().plan(pb, bad, np.random.default_rng(0))


def test_plan_command_writes_plan_json_and_picture(tmp_path):
    from blind_cli.roadmap import Roadmap
    from blind_cli.scenario import RoadmapSpec

    sc = load_scenario(resolve_scenario("fetch_box"))
    demo = np.stack([np.linspace(a, b, 12) for a, b in zip(START, GOAL)], axis=1)
    # fetch_box registers demos to the sensed box; these two were made up in no scene, so they stay put
    rm = Roadmap.from_demos(
        [demo, demo + 0.01], robot(), RoadmapSpec(keyposes=5, k=1), metadata={"demo_frames": [None, None]}
    )
    rm_path = rm.save(tmp_path / "rm.npz")
    runner = CliRunner()
    for extra, out in (([], tmp_path / "plain"), (["--roadmap", str(rm_path)], tmp_path / "guided")):
        res = runner.invoke(app, ["plan", "fetch_box", "--seed", "3", "-o", str(out), *extra])
        assert res.exit_code == 0, res.output
        record = json.loads((out / "plan.json").read_text())
        assert (out / "plan.png").stat().st_size > 10_000
        assert record["joint_names"] == robot().joint_names and record["seed"] == 3
        assert len(record["waypoints"]) == sc.planner.waypoints
        assert record["status"] in PlanResult.STATUSES
        assert set(record["timings"]) >= {"total", "qp", "collision", "fk", "other"}
        assert "violations" in record and "iterations" in res.output
    guided = json.loads((tmp_path / "guided" / "plan.json").read_text())
    assert guided["guidance"] and {"timestep", "position", "orientation"} <= set(guided["guidance"][0])
    assert len(guided["guidance"][0]["orientation"]) == 4
    assert json.loads((tmp_path / "plain" / "plan.json").read_text())["guidance"] is None


def test_nearest_twins_keep_the_initial_trajectory_on_one_branch():
    from blind_cli.planners.trajopt import nearest_twins

    r = robot()
    line = TrajOpt.straight_line(START, GOAL, 5)
    flipped = line.copy()
    flipped[2] = r.equivalent_configurations(line[2])[3]  # the same pose, both rolls turned by π
    tau = np.arange(5)
    fixed = nearest_twins(r, flipped, tau)
    assert np.allclose(fixed, line)
    assert np.allclose(r.fk_many(fixed), r.fk_many(flipped))


def test_init_ik_modes():
    for wrong in ("sideways", True):  # the modes are named (the boolean form is gone)
        with pytest.raises(ValidationError, match="init_ik"):
            TrajOpt.Options(init_ik=wrong)
    pb = problem(thin_wall(), waypoints=11)
    q_via = 0.5 * (START + GOAL) + np.array([0.0, 0.0, -0.5, 0.0, 0.3, 0.0, 0.0, 0.0])
    g = guidance_through(pb, q_via, 4)
    for mode in ("off", "line", "chain", "track"):
        result = TrajOpt(TrajOpt.Options(init_ik=mode)).plan(pb, g, np.random.default_rng(0))
        assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map, mode
        assert np.linalg.norm(robot().fk(result.waypoints[4])[:3, 3] - g.poses[1][:3, 3]) < 0.01


def test_reference_weight_keeps_the_plan_near_the_demonstrated_postures():
    pb = problem(Boxes.empty(), waypoints=11)
    q_via = 0.5 * (START + GOAL) + np.array([0.0, 0.0, -0.5, 0.0, 0.3, 0.0, 0.0, 0.0])
    g = guidance_through(pb, q_via, 5)
    init = TrajOpt(TrajOpt.Options(init_ik="off")).guided_initial(pb, g, np.random.default_rng(0))
    far = [
        TrajOpt(TrajOpt.Options(init_ik="off", reference_weight=w, pose_coeff=0.01)).plan(
            pb, g, np.random.default_rng(0)
        )
        for w in (0.0, 10.0)
    ]
    dist = [float(np.abs(r.waypoints - init).max()) for r in far]
    assert dist[1] < 0.5 * dist[0]
    assert all(r.status == PlanResult.CONVERGED for r in far)


def test_shortest_through_picks_the_cheapest_candidates():
    from blind_cli.planners.trajopt import shortest_through

    start, goal = np.zeros((1, 2)), np.array([[3.0, 0.0]])
    middle = [np.array([[1.0, 5.0], [1.0, 0.0]]), np.array([[2.0, 0.0], [2.0, -5.0]])]
    picked = shortest_through([start, *middle, goal], np.arange(4))
    assert np.allclose(picked, [[0, 0], [1, 0], [2, 0], [3, 0]])


def two_branch_guidance():
    """An empty scene, 11 waypoints, and a guidance through two poses whose stored configurations
    lie on different IK branches (the second on the other one): (problem, guidance, configs, tau)."""
    pb = problem(Boxes.empty(), waypoints=11)
    vias = [0.5 * (START + GOAL) + np.array([0.0, s, -0.4, 0.0, 0.3, 0.0, 0.0, 0.0]) for s in (0.3, -0.3)]
    configs = np.stack([START, *vias, GOAL])
    configs[2] = robot().equivalent_configurations(configs[2])[3]  # stored on the other branch
    tau = np.array([0, 3, 7, 10])
    return pb, Guidance(np.arange(4), np.arange(3), tau, robot().fk_many(configs), configs), configs, tau


def test_chained_initial_trajectory_meets_the_poses_and_is_no_longer_than_the_forward_chain():
    pb, g, configs, tau = two_branch_guidance()
    planner = TrajOpt(TrajOpt.Options(init_ik="chain"))
    Q = planner.chained(pb, g, configs.copy(), tau, np.random.default_rng(0))
    F = robot().fk_many(Q)
    assert np.abs(F[1:3, :3, 3] - g.poses[1:3, :3, 3]).max() < 0.01
    cost = lambda X: float(np.sum(np.diff(X, axis=0) ** 2 / np.diff(tau)[:, None]))  # noqa: E731
    assert cost(Q) <= cost(configs) + 1e-9


def test_tracked_initial_trajectory_keeps_every_waypoint_on_its_guidance_segment():
    """init_ik: track walks the end effector along each guidance segment (IK seeded step by step),
    where the chain's joint-linear trajectory leaves it between the poses."""
    from blind_cli.planners.trajopt.initial import tracked

    pb, g, configs, tau = two_branch_guidance()
    planner = TrajOpt(TrajOpt.Options(init_ik="chain"))
    Q = planner.chained(pb, g, configs.copy(), tau, np.random.default_rng(0))
    X = tracked(pb, g, Q, tau, np.random.default_rng(0))

    def off_segment(X):
        P, out = robot().fk_many(X)[:, :3, 3], []
        for k in range(len(tau) - 1):
            a, b = g.poses[k][:3, 3], g.poses[k + 1][:3, 3]
            for t in range(tau[k], tau[k + 1] + 1):
                w = np.clip((P[t] - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
                out.append(np.linalg.norm(P[t] - (a + w * (b - a))))
        return max(out)

    assert np.allclose(X[0], START) and np.allclose(X[-1], GOAL)
    assert off_segment(X) < 0.005
    line = planner.guided_initial(pb, g, np.random.default_rng(0))  # the chain, joint-linear in between
    assert off_segment(line) > 0.02
