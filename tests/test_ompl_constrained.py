"""The constrained guided OMPL planner: the tube constraint, its legs in OMPL's three constrained
spaces, the fallbacks, and a guided plan on a real sensed map (real pinocchio, OMPL, OctoMap)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from pydantic import ValidationError

from blind_cli import collision
from blind_cli.collision import Boxes
from blind_cli.contracts import Guidance, PlanResult
from blind_cli.planners.ompl import GEOMETRIC_PLANNERS, SensedValidity, plan_on_sensed_map, subdivide
from blind_cli.planners.ompl_constrained import (
    SPACES,
    UNSUPPORTED,
    ConstrainedOMPL,
    EndEffector,
    TubeConstraint,
    plan_tube_leg,
)

FINE = 0.005  # rad and m: finer than the planner's checks


def free_validity(robot) -> SensedValidity:
    return SensedValidity(robot, Boxes.aabb(np.zeros((0, 3)), np.zeros((0, 3))))


def tube_distance(robot, Q, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Our own FK (Robot.fk_many, not the planner's EndEffector nor OMPL): each configuration's end
    effector's distance from the segment a → b."""
    p = robot.fk_many(np.atleast_2d(Q))[:, :3, 3]
    u = b - a
    s = np.clip((p - a) @ u / (u @ u), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * u), axis=1)


def orientation_error(robot, Q, Fa: np.ndarray, Fb: np.ndarray) -> np.ndarray:
    """Angle (rad) of each end effector's orientation from the orientation slerped between Fa and
    Fb at its projection on the segment, again from Robot.fk_many."""
    F = robot.fk_many(np.atleast_2d(Q))
    a, u = Fa[:3, 3], Fb[:3, 3] - Fa[:3, 3]
    s = np.clip((F[:, :3, 3] - a) @ u / (u @ u), 0.0, 1.0)
    omega = pin.log3(Fa[:3, :3].T @ Fb[:3, :3])
    return np.array(
        [np.linalg.norm(pin.log3((Fa[:3, :3] @ pin.exp3(si * omega)).T @ f[:3, :3])) for si, f in zip(s, F)]
    )


@pytest.fixture(scope="module")
def free_leg(robot):
    """Two valid configurations whose end effectors are 12 cm apart along a line, same orientation."""
    validity = free_validity(robot)
    rng = np.random.default_rng(4)
    while True:
        qa = robot.random_configuration(rng)
        Fb = robot.fk(qa)
        Fb[:3, 3] += [0.0, 0.12, 0.0]
        qb = robot.ik(Fb, rng, seed_q=qa, attempts=1)
        if validity.is_valid(qa) and qb is not None and validity.is_valid(qb):
            return qa, qb, robot.fk(qa), Fb


# --- the constraint ----------------------------------------------------------------------------


@pytest.mark.parametrize("orientation", [None, 0.3])
def test_jacobian_matches_finite_differences(robot, free_leg, orientation):
    qa, qb, Fa, Fb = free_leg
    tube = TubeConstraint(robot, Fa, Fb, 0.03, orientation)
    rng = np.random.default_rng(0)
    for q in [
        0.5 * (qa + qb),
        qa + 0.3 * (qb - qa) + rng.normal(0, 0.05, robot.dof),
        qb + 0.5 * (qb - qa),
    ]:  # inside the segment, and beyond its end (s clipped)
        f, J = tube.evaluate(q)
        assert f.shape == (tube.getCoDimension(),) and J.shape == (tube.getCoDimension(), robot.dof)
        h = 1e-6
        numeric = np.column_stack(
            [(tube.evaluate(q + h * e)[0] - tube.evaluate(q - h * e)[0]) / (2 * h) for e in np.eye(robot.dof)]
        )
        assert np.abs(J - numeric).max() < 1e-6


def test_end_effector_kinematics_match_the_robot(robot):
    ee = EndEffector(robot)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = robot.random_configuration(rng)
        F, J = ee(q)
        assert np.allclose(F, robot.fk(q), atol=1e-12) and np.allclose(J, robot.jacobian(q), atol=1e-12)


def test_residual_is_the_offset_from_the_segments_line(robot, free_leg):
    qa, qb, Fa, Fb = free_leg
    tube = TubeConstraint(robot, Fa, Fb, 0.03, None)
    assert np.abs(tube.evaluate(qa)[0]).max() < 1e-9 and np.abs(tube.evaluate(qb)[0]).max() < 2e-3  # IK tolerance
    q = qa + np.random.default_rng(2).normal(0, 0.1, robot.dof)
    d = tube_distance(robot, q, Fa[:3, 3], Fb[:3, 3])[0]
    s = tube.along(robot.fk(q)[:3, 3])
    if 0.0 < s < 1.0:  # inside the segment the distance to it is the distance to its line
        assert np.linalg.norm(tube.evaluate(q)[0]) == pytest.approx(d, abs=1e-12)


# --- legs in the three spaces ------------------------------------------------------------------


@pytest.mark.parametrize("space", SPACES)
def test_every_state_of_a_leg_is_in_its_tube(robot, free_leg, space):
    """The leg's waypoints satisfy the constraint within its tolerance by our own FK; with
    orientation, the combined residual and each of its parts."""
    qa, qb, Fa, Fb = free_leg
    radius, angle = 0.02, 0.2
    leg = plan_tube_leg(
        robot,
        qa,
        qb[None],
        Fb,
        9,
        free_validity(robot),
        radius=radius,
        orientation_tolerance=angle,
        space=space,
        work=20000,
        direct_first=False,
        margin=0.5,
        seed=3,
    )
    assert leg.mode == "constrained" and leg.status == "exact", leg
    W = leg.path
    assert W.shape == (9, robot.dof) and np.allclose(W[0], qa) and np.allclose(W[-1], qb)
    assert np.all(W >= robot.lower - 1e-9) and np.all(W <= robot.upper + 1e-9)
    position = tube_distance(robot, W, Fa[:3, 3], Fb[:3, 3])
    rotation = orientation_error(robot, W, Fa, Fb)
    assert position.max() <= radius + 1e-9
    assert rotation.max() <= angle + 1e-9
    tube = TubeConstraint(robot, Fa, Fb, radius, angle)
    assert np.all(tube.residual_norms(W) <= radius * (1 + 1e-6))
    if space != "projected":
        assert leg.charts > 0


def test_a_straight_tube_in_free_space_gives_a_straight_end_effector_path(robot, free_leg):
    """A 1 cm tube around a 12 cm segment: the end effector goes from one end to the other along
    it, at the waypoints and between them (joint-space straight lines, every 5 mrad)."""
    qa, qb, Fa, Fb = free_leg
    validity = free_validity(robot)
    leg = plan_tube_leg(
        robot,
        qa,
        qb[None],
        Fb,
        11,
        validity,
        radius=0.01,
        orientation_tolerance=None,
        work=20000,
        direct_first=False,
        margin=0.5,
        seed=5,
    )
    assert leg.mode == "constrained", leg
    a, b = Fa[:3, 3], Fb[:3, 3]
    dense = np.vstack([subdivide(x, y, 0.005) for x, y in zip(leg.path[:-1], leg.path[1:])])
    assert tube_distance(robot, leg.path, a, b).max() <= 0.01 + 1e-9
    assert tube_distance(robot, dense, a, b).max() <= 0.015
    p = robot.fk_many(leg.path)[:, :3, 3]
    progress = (p - a) @ (b - a) / np.sum((b - a) ** 2)
    assert progress[0] == pytest.approx(0.0, abs=1e-6) and progress[-1] == pytest.approx(1.0, abs=2e-2)
    assert np.all(np.diff(progress) > -0.1)  # no turning back along the tube


#: One planner of each kind (an optimising one stopped at its first solution, a projection-grid one,
#: a batch sampler, the threaded roadmap); every supported planner in every space:
#: benchmarks/bench_constrained_planners.py.
KINDS = ["RRTstar", "KPIECE1", "FMT", "PRM"]


@pytest.mark.parametrize("planner", KINDS)
def test_planners_of_every_kind_plan_a_leg(robot, free_leg, planner):
    assert planner in GEOMETRIC_PLANNERS and planner not in UNSUPPORTED
    qa, qb, Fa, Fb = free_leg
    leg = plan_tube_leg(
        robot,
        qa,
        qb[None],
        Fb,
        5,
        free_validity(robot),
        radius=0.03,
        orientation_tolerance=0.3,
        planner=planner,
        work=20000,
        timeout=3.0,
        direct_first=False,
        margin=0.5,
        seed=7,
    )
    assert leg.mode == "constrained", (planner, leg)
    assert tube_distance(robot, leg.path, Fa[:3, 3], Fb[:3, 3]).max() <= 0.03 + 1e-9
    assert leg.work > 0  # counted for PRM too, though its solve is bounded by wall time (THREADED)


def test_options_name_the_planners_and_refuse_the_unsupported_one():
    with pytest.raises(ValidationError, match="AORRTC returns zero-length paths"):
        ConstrainedOMPL.Options(planner="AORRTC")
    with pytest.raises(ValidationError, match="RRTConnect"):
        ConstrainedOMPL.Options(planner="NoSuchPlanner")
    with pytest.raises(ValidationError):
        ConstrainedOMPL.Options(space="charts")
    for name, field in ConstrainedOMPL.Options.model_fields.items():
        assert field.description, f"option {name} is not described"


LEG_SCRIPT = """
import json, sys, numpy as np
from blind_cli.scenario import load_scenario, resolve_scenario
from blind_cli.world.problems import load_robot
from blind_cli.planners.ompl import SensedValidity
from blind_cli.collision import Boxes
from blind_cli.planners.ompl_constrained import plan_tube_leg
robot = load_robot(load_scenario(resolve_scenario('fetch_box')))
v = SensedValidity(robot, Boxes.aabb(np.zeros((0, 3)), np.zeros((0, 3))))
rng = np.random.default_rng(11)
while True:
    qa = robot.random_configuration(rng)
    Fb = robot.fk(qa); Fb[:3, 3] += [0.0, 0.0, 0.1]
    qb = robot.ik(Fb, rng, seed_q=qa, attempts=1)
    if v.is_valid(qa) and qb is not None and v.is_valid(qb): break
common = dict(radius=0.02, orientation_tolerance=0.2, direct_first=False, margin=0.5)
plan_tube_leg(robot, qb, qa[None], robot.fk(qa), 5, v, work=300, seed=int(sys.argv[1]), **common)  # the process's past
leg = plan_tube_leg(robot, qa, qb[None], Fb, 7, v, planner='RRTstar', first_solution=False, work=1500, seed=42,
                    **common)
print(json.dumps([leg.status, leg.work, None if leg.path is None else leg.path.tolist()]))
"""


def test_same_seed_same_leg_at_any_load_whatever_the_process_planned_before():
    """RRTstar searching to the end of its work (not stopped at a first solution) returns where its
    search stood then: bounded by work, that is the same path on an idle machine and under a CPU
    hog; OMPL re-seeded before the solve, whatever the process planned before (another seed)."""
    runs = [subprocess.run([sys.executable, "-c", LEG_SCRIPT, "1"], capture_output=True, text=True, timeout=300)]
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        runs.append(
            subprocess.run([sys.executable, "-c", LEG_SCRIPT, "2"], capture_output=True, text=True, timeout=300)
        )
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    assert all(r.returncode == 0 for r in runs), runs[0].stderr[-2000:] + runs[1].stderr[-2000:]
    (status, work, path), again = (json.loads(r.stdout.strip().splitlines()[-1]) for r in runs)
    assert status == "exact" and path is not None and work >= 1500  # the whole work was spent
    assert [status, work, path] == again


# --- fallbacks ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def world(scenario, robot):
    from blind_cli.world.problems import sample_problem, train_seeds

    return [sample_problem(scenario, robot, s).planning for s in train_seeds(scenario, 8)[5:]]


def test_a_leg_its_tube_cannot_hold_falls_back_as_the_options_say(scenario, robot, world):
    """A branch switch (a wrist twin: the same pose, the flex joint through zero) keeps the pose
    but not a 1 cm tube: without a fallback the leg fails, with one it is planned unconstrained."""
    planning = world[0]
    validity = SensedValidity(robot, planning.sensed.boxes)
    twin = next(t for t in robot.equivalent_configurations(planning.start)[1:] if validity.is_valid(t))
    end_pose = robot.fk(twin)
    for fallback, mode in (("none", "failed"), ("relax", "failed"), ("unconstrained", "unconstrained")):
        planner = ConstrainedOMPL(
            ConstrainedOMPL.Options(tube_radius=0.01, fallback=fallback, relax_factor=1.5, work_per_leg=2000)
        )
        planner.ee = EndEffector(robot)
        leg = planner.leg(planning, planning.start, twin[None], end_pose, 5, validity, np.random.default_rng(0))
        assert leg.mode == mode, (fallback, leg.tries)
        assert [r for r, _, _ in leg.tries] == {"none": [0.01], "relax": [0.01, 0.015], "unconstrained": [0.01, None]}[
            fallback
        ]
        if mode == "unconstrained":
            assert np.allclose(leg.path[[0, -1]], [planning.start, twin])


# --- the guided planner on a sensed map --------------------------------------------------------


@pytest.fixture(scope="module")
def guided(scenario, robot, world):
    """A sensed-map problem whose straight line start → goal is blocked, and a guidance from an
    OMPL path around it (its poses at four timesteps)."""
    for planning in world:
        line = np.linspace(planning.start, planning.goal, 100)
        if not collision.path_is_free(robot, line, planning.sensed.boxes, 0.0, FINE, FINE)[0]:
            break
    validity = SensedValidity(robot, planning.sensed.boxes)
    demo = plan_on_sensed_map(
        planning, planning.start, planning.goal, planning.waypoints, validity, timeout=5.0, seed=planning.seed
    ).path  # found long before: the same at any load
    T = planning.waypoints - 1
    tau = np.array([0, T // 4, T // 2, (3 * T) // 4, T])
    guidance = Guidance(
        vertices=np.arange(len(tau)),
        edges=np.arange(len(tau) - 1),
        timesteps=tau,
        poses=robot.fk_many(demo[tau]),
        configurations=demo[tau],
    )
    return planning, guidance


def test_guided_plan_follows_the_guidance_in_tubes_on_the_sensed_map(scenario, robot, guided, free_leg):
    planning, guidance = guided
    planner = ConstrainedOMPL(ConstrainedOMPL.Options(work_per_leg=2000))
    result = planner.plan(planning, guidance, np.random.default_rng(0))
    assert isinstance(result, PlanResult)
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map, result.violations
    W = result.waypoints
    assert W.shape == (planning.waypoints, robot.dof)
    assert np.allclose(W[[0, -1]], [planning.start, planning.goal])
    assert (
        np.all(W >= robot.lower - 1e-9) and np.all(W <= robot.upper + 1e-9) and result.violations["joint_limits"] == 0
    )
    assert collision.path_is_free(robot, W, planning.sensed.boxes, 0.0, FINE, FINE)[0]
    legs = result.details["legs"]
    planned = [leg for leg in legs if leg["mode"] != "failed"]
    assert planned[0]["from"] == 0 and planned[-1]["to"] == planning.waypoints - 1
    assert all(a["to"] == b["from"] for a, b in zip(planned[:-1], planned[1:]))
    assert sum(result.details["modes"].values()) == len(legs)
    kept = [t for t in guidance.timesteps[1:-1] if t not in result.details["skipped_poses"]]
    F = robot.fk_many(W[kept])
    by_t = dict(zip(guidance.timesteps.tolist(), guidance.poses))
    assert max(np.linalg.norm(f[:3, 3] - by_t[t][:3, 3]) for f, t in zip(F, kept)) < 2e-3
    for leg in planned:  # every waypoint of a leg planned in a tube is in it, by our own FK
        if leg["mode"] in ("direct", "constrained", "relaxed"):
            a, b = W[leg["from"]], W[leg["to"]]
            Q = W[leg["from"] : leg["to"] + 1]
            assert tube_distance(robot, Q, robot.fk(a)[:3, 3], robot.fk(b)[:3, 3]).max() <= leg["radius"] + 2e-3
    assert result.timings["total"] > 0 and "tube" in result.violations
    # the same seed, the same plan, after another plan in this process (OMPL is re-seeded per solve)
    qa, qb, _, Fb = free_leg
    plan_tube_leg(
        robot,
        qa,
        qb[None],
        Fb,
        5,
        free_validity(robot),
        radius=0.03,
        orientation_tolerance=None,
        direct_first=False,
        seed=99,
    )
    again = ConstrainedOMPL(planner.options).plan(planning, guidance, np.random.default_rng(0))
    untimed = lambda legs: [{k: v for k, v in leg.items() if k not in ("seconds", "tries")} for leg in legs]  # noqa: E731
    assert np.array_equal(again.waypoints, W) and untimed(again.details["legs"]) == untimed(legs)


def test_unguided_plan_is_one_unconstrained_leg(scenario, robot, guided):
    planning, _ = guided
    result = ConstrainedOMPL().plan(planning, None, np.random.default_rng(1))
    assert result.status == PlanResult.CONVERGED and result.valid_on_sensed_map
    assert result.details["modes"] == {"unconstrained": 1}
    assert np.allclose(result.waypoints[[0, -1]], [planning.start, planning.goal])


def test_the_plugin_and_its_method_are_registered(scenario):
    from blind_cli import registry
    from blind_cli.methods import build_method

    assert registry.get("planners", "ompl-constrained") is ConstrainedOMPL
    method = build_method(scenario, "blind-ompl")
    assert isinstance(method.planner, ConstrainedOMPL) and method.uses_roadmap and method.learner is not None


def test_a_spent_time_budget_is_a_timeout_not_a_plan(robot, guided):
    from blind_cli.contracts import TimeBudget

    planning, guidance = guided
    result = ConstrainedOMPL().plan(planning, guidance, np.random.default_rng(2), budget=TimeBudget(0.0))
    assert result.status == PlanResult.TIMEOUT and not result.valid_on_sensed_map
    # the straight line it returns, for the record, went through the dense swept check: blocked
    assert result.violations["collision"] > 0
    assert not collision.path_is_free(robot, result.waypoints, planning.sensed.boxes, 0.0, FINE, FINE)[0]
