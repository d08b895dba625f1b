"""blind from Python: load a scenario or build a problem, plan, run Algorithm 1 with any critic, time the result.

::

    import blind

    sc = blind.load_scenario("fetch_box")                # a bundled name or a YAML path
    problem = blind.sample_problem(sc, seed=0)           # what the scenario samples (scene, start, goal, map)
    result = blind.plan(problem)                         # unguided TrajOpt on the sensed map
    episode = blind.solve(problem, critic=my_critic, scenario=sc)   # Algorithm 1 (BLIND), any critic
    timed = blind.time_trajectory(problem.robot, episode.final_trajectory)

or with your own robot and map::

    robot = blind.robot("arm.urdf", srdf="arm.srdf", group="arm")
    sensed = blind.SensedMap.from_points(cloud, origin=[0, 0, 1.5])
    problem = blind.make_problem(robot, sensed, start, goal)

A critic is a plugin name (``"oracle"`` needs the true scene), an object with ``review``, or a
plain function ``fn(trajectory, problem)`` returning True/False (all segments good/bad), a
sequence of per-segment labels, or a :class:`Critique`. A learner is a plugin name or any object
with the ``Learner`` protocol's ``reset(g, rng)``/``update(g, guidance, labels)``. The library
itself is ``blind_cli``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from blind_cli.collision import Boxes
from blind_cli.contracts import Critic, Critique, Guidance, Learner, Planner, PlanningProblem, PlanResult, Problem
from blind_cli.description import CameraMount, RobotDescription, resolve_uri
from blind_cli.loop import Episode, EpisodeStreams
from blind_cli.robot import Robot
from blind_cli.scenario import RoadmapSpec, Scenario, load_scenario as _load_scenario, resolve_scenario
from blind_cli.timing import JointLimits, TimedTrajectory, joint_limits, time_trajectory as _time_trajectory
from blind_cli.world.cloud_files import read_points
from blind_cli.world.scene import Obstacle, Scene
from blind_cli.world.sensor import SensedMap

__all__ = [
    "Boxes",
    "CameraMount",
    "Critic",
    "Critique",
    "Episode",
    "Guidance",
    "JointLimits",
    "Learner",
    "Obstacle",
    "Planner",
    "PlanningProblem",
    "PlanResult",
    "Problem",
    "Robot",
    "RobotDescription",
    "Scenario",
    "Scene",
    "SensedMap",
    "TimedTrajectory",
    "build_roadmap",
    "guidance",
    "load_robot",
    "load_scenario",
    "make_problem",
    "plan",
    "read_points",
    "robot",
    "sample_problem",
    "solve",
    "time_trajectory",
]


def load_scenario(name_or_path: str | Path = "fetch_box", preset: str | None = None) -> Scenario:
    """A bundled scenario by name (``fetch_box``, ``panda_box``) or a YAML file, fully validated;
    ``preset="paper"``: under the paper's protocol instead of the file's preset (:mod:`blind_cli.presets`)."""
    return _load_scenario(resolve_scenario(str(name_or_path)), preset)


def load_robot(scenario: Scenario) -> Robot:
    """The scenario's robot (its URDF, or a named robot plugin)."""
    from blind_cli.world.problems import load_robot as _load_robot

    return _load_robot(scenario)


def robot(
    urdf: str | Path,
    *,
    srdf: str | Path | None = None,
    group: str | None = None,
    planning_joints=(),
    end_effector: str | None = None,
    camera: str | None = None,
    camera_mount: CameraMount | None = None,
    fixed_joints: dict[str, float] | None = None,
    package_dirs=(),
) -> Robot:
    """A robot from its URDF (and SRDF), as a scenario's ``robot: {urdf: ...}`` gives it.
    ``package://`` paths resolve through ``package_dirs``, ROS_PACKAGE_PATH and installed wheels."""
    dirs = tuple(str(d) for d in package_dirs)
    return Robot(
        RobotDescription(
            urdf=str(resolve_uri(str(urdf), Path.cwd(), dirs).resolve()),
            srdf=None if srdf is None else str(resolve_uri(str(srdf), Path.cwd(), dirs).resolve()),
            group=group,
            planning_joints=tuple(planning_joints),
            end_effector=end_effector,
            camera=camera,
            camera_mount=camera_mount,
            fixed_joints=tuple(sorted((fixed_joints or {}).items())),
            package_dirs=dirs,
        )
    )


def sample_problem(scenario: Scenario, seed: int | None = None, robot: Robot | None = None) -> Problem:
    """The scenario's problem of ``seed`` (default: its first test seed): scene, start, goal, sensed map."""
    from blind_cli.world.problems import sample_problem as _sample, test_seeds

    seed = test_seeds(scenario, 1)[0] if seed is None else seed
    return _sample(scenario, robot or load_robot(scenario), seed)


def make_problem(
    robot: Robot,
    sensed: SensedMap,
    start,
    goal,
    *,
    waypoints: int = 21,
    safe_distance: float = 0.02,
    scene: Scene | None = None,
    seed: int = 0,
) -> Problem:
    """A problem of your own: the planner sees robot, start, goal and ``sensed`` only; ``scene``
    (the true obstacles, if you know them) is for critics such as the oracle."""
    start, goal = (np.asarray(q, dtype=float) for q in (start, goal))
    for name, q in (("start", start), ("goal", goal)):
        if q.shape != (robot.dof,) or not np.all(np.isfinite(q)):
            from blind_cli.errors import BlindError

            raise BlindError(
                f"{name}: expected {robot.dof} finite joint values ({', '.join(robot.joint_names)}), got {q.tolist()}"
            )
    planning = PlanningProblem(
        robot=robot,
        start=start,
        goal=goal,
        sensed=sensed,
        waypoints=int(waypoints),
        safe_distance=float(safe_distance),
        seed=int(seed),
    )
    return Problem(planning=planning, scene=scene or Scene((), np.eye(4)))


SECTIONS = {"planners": "planner", "critics": "critic", "learners": "learner"}


def _plugin(kind: str, what, options: dict | None, scenario: Scenario | None):
    """A plugin object: given, or built by name from its own Options — over the scenario's section
    options when the names agree (a critic also takes the section's safety margin)."""
    if not isinstance(what, str):
        return what
    from blind_cli import registry

    if scenario is not None:
        from blind_cli.methods import build_plugin

        section = getattr(scenario, SECTIONS[kind])
        base = dict(section.options) if section.name == what else {}
        return build_plugin(
            scenario, kind, section.model_copy(update={"name": what, "options": {**base, **(options or {})}})
        )
    model = getattr(registry.get(kind, what), "Options", None)
    return registry.create(kind, what, None if model is None else model.model_validate(options or {}))


def build_roadmap(scenario: Scenario, robot: Robot | None = None):
    """The scenario's task model G, from the cache (built and cached the first time)."""
    from blind_cli.roadmap_cache import cached_roadmap

    return cached_roadmap(scenario, robot or load_robot(scenario))


def guidance(problem: Problem, roadmap, spec: RoadmapSpec | None = None, costs=None) -> Guidance:
    """The least-cost path of the roadmap connected to the problem (base costs unless ``costs``)."""
    from blind_cli.roadmap import base_costs, connect, guidance_search

    g = connect(roadmap, problem.planning, spec or RoadmapSpec())
    return guidance_search(g, base_costs(g) if costs is None else costs, problem.planning.waypoints)


def plan(
    problem: Problem | PlanningProblem,
    planner: str | Planner = "trajopt",
    *,
    options: dict | None = None,
    guidance: Guidance | None = None,
    seed: int = 0,
    scenario: Scenario | None = None,
    seconds: float | None = None,
) -> PlanResult:
    """One plan on the sensed map (guided when ``guidance`` is given, within ``seconds`` if given);
    the planner sees the planning problem only."""
    from blind_cli.contracts import TimeBudget

    budget = TimeBudget(seconds)
    planning = problem.planning if isinstance(problem, Problem) else problem
    return _plugin("planners", planner, options, scenario).plan(planning, guidance, np.random.default_rng(seed), budget)


class CallableCritic:
    """A plain function as the critic: ``fn(trajectory, problem)`` → bool, per-segment labels or a Critique."""

    def __init__(self, fn: Callable):
        self.fn = fn

    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        answer = self.fn(np.asarray(trajectory), problem)
        if isinstance(answer, Critique):
            return answer
        T = len(trajectory) - 1
        labels = np.full(T, bool(answer)) if np.ndim(answer) == 0 else np.asarray(answer, dtype=bool)
        if labels.shape != (T,):
            from blind_cli.errors import BlindError

            raise BlindError(
                f"critic {getattr(self.fn, '__name__', self.fn)!r}: expected True/False or {T} segment "
                f"labels, got shape {labels.shape}"
            )
        return Critique(accepted=bool(labels.all()), segment_labels=labels)


def solve(
    problem: Problem,
    critic="oracle",
    *,
    method: str | None = None,
    planner: str | Planner = "trajopt",
    learner: str | Learner | None = "birl",
    roadmap=None,
    max_queries: int = 10,
    scenario: Scenario | None = None,
    planner_options: dict | None = None,
    learner_options: dict | None = None,
    on_query=None,
) -> Episode:
    """Algorithm 1 on ``problem``: guidance from ``roadmap`` (none: the plain planner), the planner,
    the critic, the learner. ``method`` names one of the scenario's methods instead (its planner,
    learner and roadmap use, the roadmap built or cached as ``blind solve`` does)."""
    from blind_cli.loop import solve as algorithm_1

    spec = scenario.roadmap if scenario is not None else RoadmapSpec()
    name = method or "custom"
    if method is not None:
        if scenario is None:
            from blind_cli.errors import BlindError

            raise BlindError("solve(method=...): the methods are a scenario's; pass scenario=")
        from blind_cli.methods import build_method

        m = build_method(scenario, method)
        planner, learner = m.planner, m.learner
        if m.uses_roadmap and roadmap is None:
            roadmap = build_roadmap(scenario, problem.robot)
        elif not m.uses_roadmap:
            roadmap = None
    the_critic = (
        critic
        if hasattr(critic, "review")
        else CallableCritic(critic)
        if callable(critic)
        else _plugin("critics", critic, None, scenario)
    )
    the_learner = (
        None if roadmap is None or learner is None else _plugin("learners", learner, learner_options, scenario)
    )
    return algorithm_1(
        problem,
        _plugin("planners", planner, planner_options, scenario),
        the_critic,
        max_queries,
        EpisodeStreams.of(problem.planning.seed, name),
        roadmap=roadmap,
        learner=the_learner,
        roadmap_spec=spec,
        method=name,
        on_query=on_query,
    )


def time_trajectory(
    robot: Robot,
    waypoints,
    *,
    acceleration=1.0,
    velocity: dict | None = None,
    velocity_scale: float = 1.0,
    path: str = "stop",
    period: float = 0.05,
    sensed: SensedMap | None = None,
) -> TimedTrajectory:
    """Positions, velocities and accelerations over time under the URDF's velocity limits and
    ``acceleration`` (rad/s², one value or per joint): ``path="stop"`` along the certified
    segments, ``"spline"`` TOPP-RA near them (checked against ``sensed``); ``.write("x.json")``
    gives a trajectory_msgs/JointTrajectory, ``.write("x.csv")`` a table."""
    limits = joint_limits(robot, acceleration, velocity, velocity_scale)
    return _time_trajectory(
        robot, waypoints, limits, path, period, sensed_boxes=None if sensed is None else sensed.boxes
    )
