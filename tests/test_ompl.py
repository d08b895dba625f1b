"""The OMPL wrapper (demonstrations) and the guided OMPL planner, on real OMPL and real sensed maps."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from blind_cli import collision
from blind_cli.contracts import Guidance, PlanResult
from blind_cli.errors import BlindError
from blind_cli.planners.ompl import (
    GEOMETRIC_PLANNERS,
    GuidedOMPL,
    SensedValidity,
    plan_joint_path,
    plan_on_sensed_map,
    recheck,
    solve_joint_path,
    subdivide,
    waypoints_along,
)
from blind_cli.scenario import load_scenario, resolve_scenario

FINE_JOINT, FINE_POINT = 0.005, 0.005  # finer than the planner's 0.02 rad / 0.01 m


# A wall |x| < 0.1 across the cube [-1, 1]^3 with one opening at y, z > 0.6, as two boxes.
WALL_LO = np.array([[-0.1, -1.0, -1.0], [-0.1, 0.6, -1.0]])
WALL_HI = np.array([[0.1, 0.6, 1.0], [0.1, 1.0, 0.6]])


def wall_distance(q) -> float:
    q = np.asarray(q, float)
    return float(np.linalg.norm(np.maximum(np.maximum(WALL_LO - q, q - WALL_HI), 0.0), axis=1).min())


def slit_valid(q) -> bool:
    """Off the wall by half a check step's diagonal: sampled every 0.01 per joint, nothing between
    two valid samples can touch the wall (the distance is 1-Lipschitz)."""
    return wall_distance(q) >= 0.01 * np.sqrt(3) / 2


# --- callables only ----------------------------------------------------------------------------


def test_unknown_planner_name_lists_the_bound_ones():
    with pytest.raises(BlindError, match="RRTConnect") as info:
        plan_joint_path([-1] * 3, [1] * 3, [-0.9, 0, 0], [0.9, 0, 0], slit_valid, planner="LazyRRTWhatever")
    assert "LazyRRTWhatever" in str(info.value)
    with pytest.raises(ValidationError, match="unknown OMPL planner"):
        GuidedOMPL.Options(planner="NoSuchPlanner")
    assert {"RRTConnect", "RRT", "PRM", "BITstar"} <= set(GEOMETRIC_PLANNERS)


def test_resample_keeps_every_vertex_and_spaces_evenly():
    V = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0], [1.0, 3.0], [0.0, 3.0]])  # a repeated vertex too
    W = waypoints_along(V, 11)
    assert W.shape == (11, 2)
    for v in V:
        assert np.min(np.linalg.norm(W - v, axis=1)) < 1e-12
    steps = np.linalg.norm(np.diff(W, axis=0), axis=1)
    assert steps.max() <= 5.0 / 10 * 1.5 and steps.min() > 0  # total length 5, 10 pieces
    W3 = waypoints_along(V, 3)  # fewer waypoints than vertices: even arc length, ends kept
    assert np.allclose(W3[[0, -1]], V[[0, -1]]) and np.allclose(W3[1], [1.0, 1.5])


def slit_segment_valid(a, b) -> bool:
    return all(slit_valid(q) for q in subdivide(a, b, 0.01)[1:])


def through_the_slit(**settings):
    """Plan (-0.9, 0, 0) -> (0.9, 0, 0) across the wall, through its opening."""
    return solve_joint_path([-1] * 3, [1] * 3, [-0.9, 0, 0], [0.9, 0, 0], slit_valid, seed=3, **settings)


@pytest.mark.parametrize("with_segments", [False, True])
def test_callable_plan_goes_through_the_opening(with_segments):
    seg = slit_segment_valid if with_segments else None
    r = through_the_slit(n_waypoints=15, check_resolution=0.01, segment_valid=seg)
    assert r.status == "exact" and r.path.shape == (15, 3)
    assert np.allclose(r.path[0], [-0.9, 0, 0]) and np.allclose(r.path[-1], [0.9, 0, 0])
    # the straight line is blocked; the path must be valid at a resolution finer than the planner's
    assert not recheck(np.array([[-0.9, 0, 0], [0.9, 0, 0]]), slit_valid, 0.01, None)
    fine = np.vstack([subdivide(a, b, 0.0005) for a, b in zip(r.path[:-1], r.path[1:])])
    assert min(wall_distance(q) for q in fine) > 0


def test_planner_parameters_by_ompls_names():
    """params: OMPL's parameter names (range, goal_bias, ...), each reaching the planner; a name the
    planner lacks or a wrong value is one error naming what it has."""
    with pytest.raises(ValidationError, match="no parameter 'goal_bias'; it has: intermediate_states, range"):
        GuidedOMPL.Options(params={"goal_bias": 0.1})
    assert GuidedOMPL.Options(planner="RRT", params={"goal_bias": 0.1, "range": 0.5}).params["goal_bias"] == 0.1
    assert GuidedOMPL().parameters() == {"range": 1.0}  # the planner's range, not OMPL's 0.2 x extent
    assert GuidedOMPL(GuidedOMPL.Options(range=None)).parameters() == {}
    assert GuidedOMPL(GuidedOMPL.Options(planner="PRM")).parameters() == {}  # PRM has no range
    assert GuidedOMPL(GuidedOMPL.Options(params={"range": 0.3})).parameters() == {"range": 0.3}
    with pytest.raises(BlindError, match="range: 'far' is not a valid value"):
        through_the_slit(params={"range": "far"})

    def longest_motion(params):
        lengths = []

        def seg(a, b):
            lengths.append(float(np.linalg.norm(b - a)))
            return slit_segment_valid(a, b)

        r = through_the_slit(segment_valid=seg, params=params, reseed=True)
        assert r.status == "exact" and len(lengths) > 10
        return max(lengths[:10])  # the solve's first motions (no path is 10 motions of 0.1 long; shortcuts come after)

    assert longest_motion({"range": 0.1}) <= 0.1 + 1e-9
    assert longest_motion({}) > 0.3  # OMPL's default: 0.2 x the cube's diagonal, 0.69


def test_invalid_start_is_reported_not_planned():
    r = solve_joint_path([-1] * 3, [1] * 3, [0.0, 0, 0], [0.9, 0, 0], slit_valid)
    assert r.path is None and r.status == "invalid_start"


# --- the robot on a sensed map -----------------------------------------------------------------


@pytest.fixture(scope="module")
def world():
    from blind_cli.world.problems import load_robot, sample_problem, train_seeds

    scenario = load_scenario(resolve_scenario("fetch_box"))
    robot = load_robot(scenario)
    problems = [sample_problem(scenario, robot, s) for s in train_seeds(scenario, 8)[5:]]  # the 7th is blocked
    return scenario, robot, problems


def line_is_free(robot, planning) -> bool:
    line = np.linspace(planning.start, planning.goal, 100)
    return collision.path_is_free(robot, line, planning.sensed.boxes, 0.0, FINE_JOINT, FINE_POINT)[0]


@pytest.fixture(scope="module")
def demo(world):
    """A demo where the straight line start → goal hits what was sensed: OMPL must go around."""
    scenario, robot, problems = world
    blocked = [p.planning for p in problems if not line_is_free(robot, p.planning)]
    assert blocked, "every sampled problem is solved by a straight line: the test would prove nothing"
    planning = blocked[0]
    validity = SensedValidity(robot, planning.sensed.boxes, 0.0, scenario.roadmap.check_resolution)
    plan = plan_on_sensed_map(
        planning, planning.start, planning.goal, scenario.planner.waypoints, validity, timeout=5.0, seed=planning.seed
    )
    return planning, plan, validity


def test_demo_is_free_on_the_sensed_map_at_a_finer_resolution(world, demo):
    scenario, robot, _ = world
    planning, plan, validity = demo
    assert plan.status == "exact", plan
    W = plan.path
    assert W.shape == (scenario.planner.waypoints, robot.dof)
    assert np.allclose(W[0], planning.start) and np.allclose(W[-1], planning.goal)
    assert np.all(W >= robot.lower - 1e-12) and np.all(W <= robot.upper + 1e-12)
    assert len(planning.sensed.boxes) > 0  # the front wall was seen: there is something to avoid
    ok, sd = collision.path_is_free(robot, W, planning.sensed.boxes, 0.0, FINE_JOINT, FINE_POINT)
    assert ok, f"min swept clearance on the sensed map {sd.min():.4f} m"
    assert not any(robot.in_self_collision(q) for q in W)
    assert validity.seconds > 0 and validity.calls > 0


def guidance_from(robot, W: np.ndarray, timesteps) -> Guidance:
    tau = np.asarray(timesteps)
    return Guidance(
        vertices=np.arange(len(tau)),
        edges=np.arange(len(tau) - 1),
        timesteps=tau,
        poses=robot.fk_many(W[tau]),
        configurations=W[tau],
    )


def test_guided_ompl_reaches_the_guidance_poses_on_the_sensed_map(world, demo):
    scenario, robot, problems = world
    planning, plan, _ = demo
    T = planning.waypoints - 1
    tau = [0, T // 3, (2 * T) // 3, T]
    guidance = guidance_from(robot, plan.path, tau)
    planner = GuidedOMPL(GuidedOMPL.Options(timeout=3.0))
    result = planner.plan(planning, guidance, np.random.default_rng(0))
    assert isinstance(result, PlanResult)
    assert result.status == PlanResult.CONVERGED, result.violations
    assert result.waypoints.shape == (planning.waypoints, robot.dof)
    assert result.valid_on_sensed_map
    assert collision.path_is_free(robot, result.waypoints, planning.sensed.boxes, 0.0, FINE_JOINT, FINE_POINT)[0]
    assert np.allclose(result.waypoints[[0, -1]], [planning.start, planning.goal])
    F = robot.fk_many(result.waypoints[tau[1:-1]])
    err = np.linalg.norm(F[:, :3, 3] - guidance.poses[1:-1, :3, 3], axis=1)
    assert err.max() < 5e-3 and result.violations["pose_position"] == pytest.approx(err.max())
    assert result.timings["total"] >= result.timings["ompl"] > 0


def test_unguided_ompl_plans_start_to_goal(world):
    scenario, robot, problems = world
    planning = problems[-1].planning
    result = GuidedOMPL(GuidedOMPL.Options(timeout=3.0)).plan(planning, None, np.random.default_rng(1))
    assert result.waypoints.shape == (planning.waypoints, robot.dof)
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map
    assert collision.path_is_free(robot, result.waypoints, planning.sensed.boxes, 0.0, FINE_JOINT, FINE_POINT)[0]
