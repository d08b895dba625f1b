"""Seeded motion planning problems (paper Sec. IV): scene variation, start and goal by IK, sensing.

"Between different problems, we vary the position of the box by ±10 cm along the X and Y-axis,
and its angle relative to the robot base by ±15°. Both the start and the goal are found through
IK-sampling that place the end-effector on the left-side and inside of the box respectively
with a tolerance of ±10 cm." The robot senses the scene from its start configuration.

A problem is a pure function of (scenario, seed): one ``np.random.default_rng(seed)`` drives the
scene, the IK samples and their restarts, so the same seed gives the same problem.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from blind_cli import registry
from blind_cli.collision import point_signed_distance, robot_clearance, self_clearance
from blind_cli.contracts import PlanningProblem, Problem
from blind_cli.description import RobotDescription, from_spec
from blind_cli.errors import BlindError
from blind_cli.robot import Robot
from blind_cli.scenario import RegionSpec, RobotSpec, Scenario
from blind_cli.world.scene import Scene, pose_matrix, sample_scene
from blind_cli.world.sensor import SensedMap, problem_map

IK_RESTARTS = 3  # DLS restarts per sampled end-effector pose (robot.ik's own random restarts)


class UnreachableRegion(BlindError):
    """No start or goal configuration in one drawn scene (another draw of the scene may have one)."""


# --- robots ----------------------------------------------------------------------------------


@lru_cache(maxsize=8)
def _load(name: str, spec_json: str):
    return registry.get("robots", name)(RobotSpec.model_validate_json(spec_json))


@lru_cache(maxsize=8)
def _load_description(description: RobotDescription):
    return Robot(description)


def load_robot(scenario: Scenario):
    """The scenario's robot, built once per robot spec: from its own URDF (``robot.urdf``, paths
    relative to the scenario file) or a named robot plugin of the ``blind.robots`` registry."""
    spec = scenario.robot
    if spec.urdf is not None:
        return _load_description(from_spec(spec, Path(scenario.source).parent if scenario.source else None))
    return _load(spec.name, spec.model_dump_json())


# --- seeds -----------------------------------------------------------------------------------


def test_seeds(scenario: Scenario, n: int) -> list[int]:
    """Seeds of the n test problems: seeds.test, seeds.test + 1, ..."""
    seeds = [scenario.seeds.test + i for i in range(n)]
    _assert_disjoint(scenario, n)
    return seeds


def train_seeds(scenario: Scenario, n: int) -> list[int]:
    """Seeds of the n training problems (roadmap demonstrations): seeds.train + i."""
    seeds = [scenario.seeds.train + i for i in range(n)]
    _assert_disjoint(scenario, n)
    return seeds


test_seeds.__test__ = False  # type: ignore[attr-defined]  # not a pytest test, despite its name


def _assert_disjoint(scenario: Scenario, n: int) -> None:
    """Training and test problems never share a seed: their ranges must not overlap."""
    a, b = scenario.seeds.train, scenario.seeds.test
    lo, hi = min(a, b), max(a, b)
    if hi < lo + max(n, 1):
        raise BlindError(
            f"{scenario.source}: seeds: train ({a}) and test ({b}) seeds overlap for {n} problems; "
            "move them further apart"
        )


# --- collision against the true scene ----------------------------------------------------------


def scene_clearance(robot, Q, scene: Scene) -> np.ndarray:
    """Smallest signed distance (n,) between the robot's spheres and the TRUE obstacles (any primitive)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if not scene.obstacles:
        return np.full(len(Q), np.inf)
    sd = point_signed_distance(robot.sphere_centers(Q), scene.obstacles) - robot.sphere_radii[None, :, None]
    return sd.min(axis=(1, 2))


# --- regions and IK ----------------------------------------------------------------------------


def region_pose(region: RegionSpec, scene: Scene, rng: np.random.Generator, tilt: float = 0.0) -> np.ndarray:
    """An end-effector pose drawn from a region: position uniform in centre ± tolerance, the
    region's orientation, both moved with the scene when ``region.frame == "scene"``; plus a
    random tilt of at most ``tilt`` radians about a random axis."""
    p = np.asarray(region.center) + rng.uniform(-1, 1, 3) * np.asarray(region.tolerance)
    T = pose_matrix(p, region.orientation_rpy)
    if tilt > 0:
        axis = rng.normal(size=3)
        T[:3, :3] = Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0, tilt)).as_matrix() @ T[:3, :3]
    return scene.transform @ T if region.frame == "scene" else T


def _ik_in_region(
    scenario: Scenario, robot, scene: Scene, which: str, rng: np.random.Generator, accept, confirm=None
) -> tuple[np.ndarray, int]:
    """A configuration whose end effector lies in the ``which`` region that ``accept`` and
    ``confirm`` take (``confirm``: a costlier test, e.g. sensing, asked only of the best candidates).

    Of ``problems.ik_candidates`` IK solutions for the sampled pose, the one farthest from the
    true obstacles is kept: a person posing the arm would not press the elbow against a wall.
    Raises BlindError after ``problems.ik_attempts`` sampled poses without one.
    """
    spec = scenario.problems
    region: RegionSpec = getattr(spec, which)
    if region.configuration is not None:
        return given_configuration(scenario, robot, which), 0
    assert region.center is not None  # RegionSpec: a centre unless a configuration is given
    confirm = confirm or (lambda q: True)
    seed_q = None if region.ik_seed is None else joint_values(scenario, robot, which, "ik_seed")
    for attempt in range(1, spec.ik_attempts + 1):
        target = region_pose(region, scene, rng, spec.orientation_tolerance)
        q = robot.ik(target, rng, seed_q=seed_q, attempts=IK_RESTARTS)
        if q is None or not accept(q):
            continue
        found = [q]
        for _ in range(spec.ik_candidates - 1):
            other = robot.ik(target, rng, attempts=IK_RESTARTS)
            if other is not None and accept(other):
                found.append(other)
        # the farthest from the obstacles that ``confirm`` takes = the first of them in that order
        for i in np.argsort(-scene_clearance(robot, np.array(found), scene), kind="stable"):
            if confirm(found[i]):
                return found[i], attempt
    raise UnreachableRegion(
        f"{scenario.source or scenario.name}: problems.{which}: no collision-free IK solution in "
        f"{spec.ik_attempts} attempts (region centre {list(region.center)} ± {list(region.tolerance)}, "
        f"frame {region.frame}, clearance {scenario.planner.safe_distance} m)"
    )


def given_configuration(scenario: Scenario, robot, which: str) -> np.ndarray:
    """``problems.<which>.configuration``, checked against the robot's planning joints and limits."""
    return joint_values(scenario, robot, which, "configuration")


def joint_values(scenario: Scenario, robot, which: str, field: str) -> np.ndarray:
    """``problems.<which>.<field>`` (planning-joint values), checked against the robot's joints and limits."""
    q = np.asarray(getattr(getattr(scenario.problems, which), field), dtype=float)
    where = f"{scenario.source or scenario.name}: problems.{which}.{field}"
    if len(q) != robot.dof:
        raise BlindError(
            f"{where}: {len(q)} values for the {robot.dof} planning joints ({', '.join(robot.joint_names)})"
        )
    # 1e-5 rad: URDFs round their limits (MotionBenchMaker's spherized Fetch gives its roll joints
    # ±3.14159, its problems' goals are at ±π, 2.7e-6 beyond); a planner keeps such an end as it is
    outside = [
        f"{n} = {v:g} not in [{lo:g}, {hi:g}]"
        for n, v, lo, hi in zip(robot.joint_names, q, robot.lower, robot.upper)
        if not lo - 1e-5 <= v <= hi + 1e-5
    ]
    if outside:
        raise BlindError(f"{where}: outside the joint limits: {'; '.join(outside)}")
    return q


def sample_problem(scenario: Scenario, robot, seed: int) -> Problem:
    """The problem of one seed: a varied scene, a start outside and a goal inside, and the map the
    camera builds at the start configuration (or the scenario's recorded sensor data).

    Start and goal keep at least the planner's safe distance from the TRUE obstacles and are
    free of self-collision. The start must also be clear of what the camera then sees from it
    (the voxels overhang the true surfaces by up to a cell), and so must the goal, so the
    planner's own constraints are satisfiable. A start or goal given as a ``configuration`` (an
    imported MoveIt request) is used as it is, checked against the joint limits only.

    A drawn scene in which no start or goal fits (the box turned so far that its wall covers the
    goal region, say) is drawn again from the same generator, up to ``problems.scene_draws``
    times; then one error says so. A seed whose first draw fits gives the same problem as before
    resampling existed.
    """
    rng = np.random.default_rng(seed)
    draws = scenario.problems.scene_draws
    for draw in range(1, draws + 1):
        scene = sample_scene(scenario, rng)
        try:
            start, goal, sensed = _start_and_goal(scenario, robot, scene, rng)
            break
        except UnreachableRegion as exc:  # this pose of the scene leaves no room: the next draw of it
            if draw == draws:
                raise UnreachableRegion(f"{exc}; in every one of {draws} scene draws (problems.scene_draws)") from None
    planning = PlanningProblem(
        robot=robot,
        start=start,
        goal=goal,
        sensed=sensed,
        waypoints=scenario.planner.waypoints,
        safe_distance=scenario.planner.safe_distance,
        seed=int(seed),
    )
    return Problem(planning=planning, scene=scene)


def _start_and_goal(scenario: Scenario, robot, scene: Scene, rng: np.random.Generator):
    """Start, goal and the sensed map in one drawn scene; :class:`UnreachableRegion` if it has none."""
    d_s = scenario.planner.safe_distance

    def clear_of_truth(q) -> bool:
        return bool(scene_clearance(robot, q, scene)[0] >= d_s and self_clearance(robot, q)[0] >= 0)

    sensed_at: dict[str, SensedMap] = {}

    def clear_of_what_it_sees(q) -> bool:  # the camera looks from the start configuration
        sensed = problem_map(scenario, robot, q, scene)
        if robot_clearance(robot, q, sensed.boxes)[0] < d_s:
            return False
        sensed_at["start"] = sensed
        return True

    start, _ = _ik_in_region(scenario, robot, scene, "start", rng, clear_of_truth, clear_of_what_it_sees)
    sensed = sensed_at["start"] if "start" in sensed_at else problem_map(scenario, robot, start, scene)

    def goal_ok(q) -> bool:
        return clear_of_truth(q) and robot_clearance(robot, q, sensed.boxes)[0] >= d_s

    goal, _ = _ik_in_region(scenario, robot, scene, "goal", rng, goal_ok)
    return start, goal, sensed
