"""A MoveIt problem (planning scene + motion plan request) in blind's own terms.

- :func:`robot_spec`: the scene's robot (``robot_model_name``), its planning joints (the request's
  goal joints; the robot's own group when they are the same set) and every other joint of the
  start state that the model has, held fixed (head, fingers). Joints the model lacks (Fetch's
  wheels and bellows) are ignored.
- :func:`robot_files`: that robot planned with another model of it (its own URDF and SRDF, e.g.
  MotionBenchMaker's spherized Fetch): the same planning joints, the start state's other joints
  that this URDF moves held fixed.
- :func:`scenario_data`: a blind scenario (a dict that validates as :class:`Scenario`): the scene's
  primitives as the TRUE scene, the request's start state and joint goal as the problem's start and
  goal configurations, no variation (one specific scene).
- :func:`planner_boxes` / :func:`full_map`: the whole true scene as a map the planner may be given
  (``blind plan-benchmark``, where the planner is told everything, as in MotionBenchMaker): boxes
  exactly; a cylinder or sphere, which the planner's box-only collision model cannot hold, by the
  box that encloses it (a cylinder's corners stick out by (√2 − 1) r, 1.2 cm for MBM's cans).
- :func:`imported_problem`: that map, the robot, start and goal as a :class:`Problem`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from blind_cli.collision import Boxes
from blind_cli.contracts import PlanningProblem, Problem
from blind_cli.errors import BlindError
from blind_cli.scenario import RobotSpec, Scenario
from blind_cli.world.moveit import ImportedScene, MotionRequest, read_motion_plan_request, read_planning_scene
from blind_cli.world.scene import Obstacle, Scene
from blind_cli.world.sensor import SensedMap

FULL_MAP_RESOLUTION = 0.04  # the grid of the full-knowledge map (its boxes are exact whatever this is)


def _default_robot(name: str):
    from blind_cli import registry
    from blind_cli.world.problems import _load

    registry.get("robots", name)  # an unknown robot fails here, listing the installed ones
    return _load(name, RobotSpec(name=name).model_dump_json())


def robot_spec(
    scene: ImportedScene, request: MotionRequest | None, robot: str | None = None, source: str = ""
) -> RobotSpec:
    """The robot of a MoveIt problem: name, planning joints, fixed joints (see the module docstring)."""
    name = robot or scene.robot_model
    if not name:
        raise BlindError(f"{source}: robot_model_name: not given; name the robot with --robot")
    default = _default_robot(name)
    planned = list(default.joint_names)
    if request is not None and set(request.goal) != set(planned):
        planned = list(request.goal)
    state = request.start if request is not None else scene.joint_state
    fixed = {j: float(v) for j, v in state.items() if j not in planned and default.model.existFrame(j)}
    return RobotSpec(
        name=name, planning_joints=None if planned == list(default.joint_names) else planned, fixed_joints=fixed
    )


def robot_files(section: dict, urdf: str | Path, srdf: str | Path | None = None) -> dict:
    """A problem's ``robot`` section (:func:`robot_spec`'s, a named robot) for another model of the
    same robot: ``urdf`` (and ``srdf``), the same planning joints, and of its fixed joints those
    this URDF moves (a joint it fixes, as MotionBenchMaker's spherized Fetch fixes the head and
    fingers, stays where the URDF puts it)."""
    from blind_cli.description import moving_joints, parse_xml

    named = _default_robot(section["name"])
    root = parse_xml(Path(urdf), "robot.urdf")
    moving = {j.get("name") for j in moving_joints(root)}
    out = {
        "name": section["name"],
        "urdf": str(Path(urdf).resolve()),
        "planning_joints": list(section.get("planning_joints") or named.joint_names),
        "fixed_joints": {j: v for j, v in section.get("fixed_joints", {}).items() if j in moving},
    }
    if named.ee_frame in {link.get("name") for link in root.findall("link")}:
        out["end_effector_frame"] = named.ee_frame  # the same tool frame (else the URDF's chain tip)
    if srdf is not None:
        out["srdf"] = str(Path(srdf).resolve())
    return out


#: How far (rad or m) a request's configuration may lie outside another model's joint limits and
#: be moved onto them (:func:`onto_limits`): MotionBenchMaker's Fetch goals put roll joints at ±π
#: (±3.1415926…), which its spherized URDF bounds by ±3.14159 (π rounded, 2.7e-6 less).
LIMIT_ROUNDING = 1e-5


def onto_limits(data: dict, urdf: str | Path, source: str = "") -> list[str]:
    """Move the start and goal configurations of a scenario's data onto the joint limits of
    ``urdf`` where they lie outside them by at most :data:`LIMIT_ROUNDING` (farther out stays, and
    is refused as any configuration outside the limits is); a note per value moved."""
    from blind_cli.description import moving_joints, parse_xml

    limits = {}
    for joint in moving_joints(parse_xml(Path(urdf), "robot.urdf")):
        limit = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and limit is not None:
            limits[joint.get("name")] = (float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0)))
    notes = []
    for which in ("start", "goal"):
        q = data.get("problems", {}).get(which, {}).get("configuration")
        for k, name in enumerate(data["robot"]["planning_joints"] if q is not None else ()):
            lo, hi = limits.get(name, (-np.inf, np.inf))
            moved = min(max(q[k], lo), hi)
            if moved != q[k] and abs(moved - q[k]) <= LIMIT_ROUNDING:
                notes.append(f"{source}: {which} {name} = {q[k]!r} moved onto the URDF's limit {moved!r}")
                q[k] = moved
    return notes


def configurations(spec: RobotSpec, request: MotionRequest, source: str) -> tuple[list[float], list[float]]:
    """Start and goal of a request in the planning joints' order (``spec`` a named robot: robot_spec's)."""
    assert spec.name is not None
    joints = spec.planning_joints or list(_default_robot(spec.name).joint_names)
    missing = [j for j in joints if j not in request.start]
    if missing:
        raise BlindError(f"{source}: start_state.joint_state: no value for planning joint(s) {', '.join(missing)}")
    return [request.start[j] for j in joints], [request.goal[j] for j in joints]


def primitive_entry(o: Obstacle) -> dict:
    """One ``scene.objects`` entry of a scenario file."""
    rpy = Rotation.from_matrix(o.pose[:3, :3]).as_euler("xyz")  # pose_matrix's convention
    entry: dict[str, object] = {
        "name": o.name,
        "type": o.type,
        "size": [float(s) for s in o.size],
        "pose": {"position": [float(v) for v in o.pose[:3, 3]], "rpy": [float(v) for v in rpy]},
    }
    if not o.sensed:
        entry["sensed"] = False
    return entry


def _hide(obstacles: tuple[Obstacle, ...], hidden, source: str) -> tuple[Obstacle, ...]:
    hidden = [h for h in hidden if h]
    names = {o.name for o in obstacles}
    unknown = [h for h in hidden if h not in names and not any(n.startswith(h + "/") for n in names)]
    if unknown:
        raise BlindError(
            f"--hidden: no object {', '.join(map(repr, unknown))} in {source} (objects: {', '.join(sorted(names))})"
        )
    out = []
    for o in obstacles:
        if o.name in hidden or o.name.split("/")[0] in hidden:
            o = Obstacle(o.name, o.type, o.size, o.pose, sensed=False)
        out.append(o)
    return tuple(out)


def scenario_data(
    scene_path: str | Path,
    request_path: str | Path | None = None,
    *,
    hidden=(),
    mesh_boxes: bool = False,
    template: Scenario | None = None,
    name: str | None = None,
    robot: str | None = None,
) -> tuple[dict, list[str]]:
    """A scenario (as data) of a MoveIt scene and, optionally, a request; and the import's notes.

    Without a request the problems (start and goal regions) come from ``template`` (e.g. the
    bundled fetch_box), which is then required.
    """
    scene = read_planning_scene(scene_path, mesh_boxes=mesh_boxes)
    if not scene.obstacles:
        raise BlindError(f"{scene_path}: world.collision_objects: no obstacles (a scenario needs at least one)")
    request = read_motion_plan_request(request_path) if request_path is not None else None
    spec = robot_spec(scene, request, robot, str(request_path or scene_path))
    obstacles = _hide(scene.obstacles, hidden, str(scene_path))
    notes = list(scene.notes) + (list(request.notes) if request else [])
    data: dict = {
        "name": name or Path(scene_path).stem,
        "description": f"imported from {Path(scene_path).name}"
        + (f" and {Path(request_path).name}" if request_path else "")
        + " (blind import-scene)",
        "robot": {"name": spec.name, **spec.model_dump(mode="json", exclude_defaults=True)},
        "scene": {"objects": [primitive_entry(o) for o in obstacles]},
    }
    if request is not None:
        start, goal = configurations(spec, request, str(request_path))
        data["problems"] = {"start": {"configuration": start}, "goal": {"configuration": goal}}
        if request.group:
            notes.append(f"group {request.group}: {len(start)} planning joints")
    elif template is not None:
        data["problems"] = template.problems.model_dump(mode="json")
        notes.append(f"no request: start and goal regions from scenario {template.name}")
    else:
        raise BlindError(f"{scene_path}: no request given and no template scenario for the start and goal")
    return data, notes


def planner_boxes(obstacles) -> Boxes:
    """Boxes for the planner's box-only collision model: each box itself; a cylinder or a sphere by
    the box enclosing it (same pose; the cylinder's axis is its local z)."""
    obstacles = list(obstacles)
    if not obstacles:
        return Boxes.empty()
    half = []
    for o in obstacles:
        if o.type == "box":
            half.append(np.array(o.size) / 2)
        elif o.type == "cylinder":
            r, length = o.size
            half.append(np.array([r, r, length / 2]))
        else:
            half.append(np.full(3, o.size[0]))
    poses = np.array([o.pose for o in obstacles])
    return Boxes(poses[:, :3, 3], poses[:, :3, :3], np.array(half))


def full_map(obstacles, resolution: float = FULL_MAP_RESOLUTION) -> SensedMap:
    """The whole scene as the planner's map, fully known (:func:`planner_boxes`)."""
    return SensedMap.from_boxes(planner_boxes(obstacles), resolution)


def imported_problem(
    scenario: Scenario, robot, waypoints: int | None = None, safe_distance: float | None = None, seed: int = 0
) -> Problem:
    """The scenario's one scene (no variation) with its given start and goal, the planner told the
    whole scene (:func:`full_map`), as a :class:`Problem`."""
    from blind_cli.world.problems import given_configuration
    from blind_cli.world.scene import nominal_scene

    for which in ("start", "goal"):
        if getattr(scenario.problems, which).configuration is None:
            raise BlindError(
                f"{scenario.source or scenario.name}: problems.{which}: a configuration is needed "
                "(an imported MoveIt request), not a region"
            )
    scene: Scene = nominal_scene(scenario)
    planning = PlanningProblem(
        robot=robot,
        start=given_configuration(scenario, robot, "start"),
        goal=given_configuration(scenario, robot, "goal"),
        sensed=full_map(scene.obstacles),
        waypoints=int(waypoints or scenario.planner.waypoints),
        safe_distance=float(scenario.planner.safe_distance if safe_distance is None else safe_distance),
        seed=int(seed),
    )
    return Problem(planning=planning, scene=scene)
