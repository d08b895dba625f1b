"""MoveIt's planning messages as YAML: a ``PlanningScene`` and a ``MotionPlanRequest``.

MotionBenchMaker (MBM) stores each problem as two such files (``sceneNNNN.yaml``,
``requestNNNN.yaml``), written by robowflex; ``rosmsg``/``rostopic echo`` write the same fields.
What is read:

- ``PlanningScene.world.collision_objects``: every primitive (box, sphere, cylinder) with its pose
  (``primitive_poses``, composed with the object's own ``pose`` where MoveIt ≥ Noetic gives one).
  ``SolidPrimitive.dimensions`` are box (x, y, z), sphere (radius), cylinder (height, radius), cone
  (height, radius) — the cylinder's order is the reverse of ours (radius, length). A mesh (or a cone
  or a plane) has no primitive of ours: it is an error, unless ``mesh_boxes`` replaces each mesh and
  cone by its bounding box in its own frame, which the import then reports.
- ``MotionPlanRequest``: ``group_name``, ``start_state.joint_state`` and the joint constraints of the
  first ``goal_constraints`` entry. Pose goals (position/orientation constraints) are not read.

Poses are given in a frame (``header.frame_id``): the robot base frame (``base_link``, MBM's and
ours), the empty frame (MoveIt: the planning frame), or a frame that ``fixed_frame_transforms``
places relative to the base. Quaternions are (x, y, z, w), as a list or as a mapping.
Every error is one line: the file, the field, what was expected (:class:`MoveItError`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from blind_cli.errors import BlindError
from blind_cli.world.scene import Obstacle

BASE_FRAME = "base_link"

# shape_msgs/SolidPrimitive type constants, and the names robowflex writes
_PRIMITIVE_TYPES = {1: "box", 2: "sphere", 3: "cylinder", 4: "cone"}
_DIMENSIONS = {"box": 3, "sphere": 1, "cylinder": 2, "cone": 2}
# moveit_msgs/CollisionObject operations
_ADD, _REMOVE, _APPEND, _MOVE = 0, 1, 2, 3
_OPERATIONS = {"add": _ADD, "remove": _REMOVE, "append": _APPEND, "move": _MOVE}


class MoveItError(BlindError):
    """A MoveIt message file that cannot be read; one line: file: field: what was expected."""


@dataclass(frozen=True)
class ImportedScene:
    """The collision objects of a planning scene as our primitives (base frame), and what was approximated."""

    obstacles: tuple[Obstacle, ...]
    robot_model: str  # ``robot_model_name`` ("" if not given)
    notes: tuple[str, ...] = ()  # one line per approximation (a mesh replaced by its box, ...)
    joint_state: dict[str, float] = field(default_factory=dict)  # the scene's robot_state


@dataclass(frozen=True)
class MotionRequest:
    """A joint-space planning request: which group, from which state, to which joint values."""

    group: str
    start: dict[str, float]  # every joint of start_state, by name
    goal: dict[str, float]  # the goal's joint constraints, by name, in file order
    planner_id: str = ""
    allowed_planning_time: float | None = None
    notes: tuple[str, ...] = ()


# --- small readers ---------------------------------------------------------------------------------


class _At:
    """Where in a file we are, for error messages: ``file: world.collision_objects[2].primitives[0]``."""

    def __init__(self, source: str, path: str = ""):
        self.source, self.path = source, path

    def __truediv__(self, part) -> _At:
        if isinstance(part, int):
            return _At(self.source, f"{self.path}[{part}]")
        return _At(self.source, f"{self.path}.{part}" if self.path else str(part))

    def error(self, message: str) -> MoveItError:
        return MoveItError(f"{self.source}: {self.path or '(top level)'}: {message}")


def _mapping(value, at: _At) -> dict:
    if not isinstance(value, dict):
        raise at.error(f"expected a mapping, got {type(value).__name__}")
    return value


def _sequence(value, at: _At) -> list:
    if value is None:
        return []
    if not isinstance(value, list):
        raise at.error(f"expected a list, got {type(value).__name__}")
    return value


def _numbers(value, n: int | None, at: _At) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise at.error(f"expected a list of numbers, got {value!r}")
    a = np.array(value, dtype=float)
    if n is not None and len(a) != n:
        raise at.error(f"expected {n} numbers, got {len(a)}")
    if not np.all(np.isfinite(a)):
        raise at.error(f"expected finite numbers, got {value!r}")
    return a


def _xyz(value, keys: str, at: _At) -> np.ndarray:
    """A vector given as a list or as a mapping with ``keys`` (e.g. 'xyz', 'xyzw')."""
    if isinstance(value, dict):
        missing = [k for k in keys if k not in value]
        if missing:
            raise at.error(f"missing {', '.join(missing)}")
        value = [value[k] for k in keys]
    return _numbers(value, len(keys), at)


def pose_of(message, at: _At) -> np.ndarray:
    """geometry_msgs/Pose (position, orientation as (x, y, z, w)) → 4×4; a missing pose is the identity."""
    if message is None:
        return np.eye(4)
    message = _mapping(message, at)
    T = np.eye(4)
    if "position" in message:
        T[:3, 3] = _xyz(message["position"], "xyz", at / "position")
    if "orientation" in message:
        q = _xyz(message["orientation"], "xyzw", at / "orientation")
        norm = np.linalg.norm(q)
        if norm < 1e-9:
            raise (at / "orientation").error("quaternion of zero length")
        T[:3, :3] = Rotation.from_quat(q / norm).as_matrix()
    return T


def _load(path: Path) -> dict:
    from blind_cli.scenario import ScenarioError, read_yaml

    try:
        return read_yaml(Path(path))
    except ScenarioError as exc:  # same one-line messages, under our error type
        raise MoveItError(str(exc)) from None


# --- frames ----------------------------------------------------------------------------------------


def _frames(scene: dict, base: str, at: _At) -> dict[str, np.ndarray]:
    """Poses in the base frame of the frames a scene may refer to: the base, '' and the fixed frames."""
    frames = {base: np.eye(4), "": np.eye(4), "/" + base: np.eye(4)}
    for i, t in enumerate(_sequence(scene.get("fixed_frame_transforms"), at / "fixed_frame_transforms")):
        here = at / "fixed_frame_transforms" / i
        t = _mapping(t, here)
        parent = str(_mapping(t.get("header") or {}, here / "header").get("frame_id", ""))
        child = str(t.get("child_frame_id", ""))
        tf = _mapping(t.get("transform") or {}, here / "transform")
        T = np.eye(4)
        if "translation" in tf:
            T[:3, 3] = _xyz(tf["translation"], "xyz", here / "transform" / "translation")
        if "rotation" in tf:
            T[:3, :3] = pose_of({"orientation": tf["rotation"]}, here / "transform")[:3, :3]
        if parent in frames and child not in frames:
            frames[child] = frames[parent] @ T
        elif child in frames and parent not in frames:
            frames[parent] = frames[child] @ np.linalg.inv(T)
    return frames


def _frame(header, frames: dict[str, np.ndarray], at: _At) -> np.ndarray:
    frame_id = str(_mapping(header or {}, at).get("frame_id", "") or "")
    if frame_id not in frames:
        known = ", ".join(repr(f) for f in frames if f and not f.startswith("/"))
        raise (at / "frame_id").error(
            f"unknown frame {frame_id!r}; poses must be in {known} "
            f"(or a frame fixed_frame_transforms places relative to it)"
        )
    return frames[frame_id]


# --- the planning scene ----------------------------------------------------------------------------


def _primitive_type(value, at: _At) -> str:
    if isinstance(value, int) and not isinstance(value, bool):
        kind = _PRIMITIVE_TYPES.get(value)
    else:
        kind = str(value).lower() if isinstance(value, str) else None
    if kind not in _DIMENSIONS:
        raise at.error(f"unknown primitive type {value!r}; expected box, sphere, cylinder or cone (1-4)")
    return kind


def _mesh_box(mesh, at: _At) -> tuple[np.ndarray, np.ndarray]:
    """(size (3,), centre (3,)) of a shape_msgs/Mesh's vertices' bounding box in its own frame."""
    mesh = _mapping(mesh, at)
    vertices = _sequence(mesh.get("vertices"), at / "vertices")
    if not vertices:
        raise (at / "vertices").error("a mesh without vertices")
    V = np.array([_xyz(v, "xyz", at / "vertices" / i) for i, v in enumerate(vertices)])
    lo, hi = V.min(axis=0), V.max(axis=0)
    return np.maximum(hi - lo, 1e-6), (lo + hi) / 2


def _object_obstacles(obj: dict, frames, mesh_boxes: bool, at: _At) -> tuple[list[Obstacle], list[str]]:
    """The primitives of one collision object, in the base frame, and notes on approximations."""
    name = str(obj.get("id", "")) or at.path
    frame = _frame(obj.get("header"), frames, at / "header")
    pose = frame @ pose_of(obj.get("pose"), at / "pose")  # MoveIt >= Noetic: the object's pose
    out, notes = [], []
    primitives = _sequence(obj.get("primitives"), at / "primitives")
    poses = _sequence(obj.get("primitive_poses"), at / "primitive_poses")
    if len(poses) != len(primitives):
        raise (at / "primitive_poses").error(f"{len(poses)} poses for {len(primitives)} primitives")
    for i, (prim, p) in enumerate(zip(primitives, poses)):
        here = at / "primitives" / i
        prim = _mapping(prim, here)
        kind = _primitive_type(prim.get("type"), here / "type")
        dims = _numbers(prim.get("dimensions"), _DIMENSIONS[kind], here / "dimensions")
        if np.any(dims <= 0):
            raise (here / "dimensions").error(f"dimensions must be positive, got {dims.tolist()}")
        T = pose @ pose_of(p, at / "primitive_poses" / i)
        label = name if len(primitives) == 1 else f"{name}/{i}"
        if kind == "box":
            out.append(Obstacle(label, "box", tuple(dims), T))
        elif kind == "sphere":
            out.append(Obstacle(label, "sphere", (dims[0],), T))
        elif kind == "cylinder":
            out.append(Obstacle(label, "cylinder", (dims[1], dims[0]), T))  # (height, radius) -> (radius, length)
        elif mesh_boxes:  # a cone along z, apex up: its bounding box
            h, r = dims
            out.append(Obstacle(label, "box", (2 * r, 2 * r, h), T))
            notes.append(f"{label}: cone (height {h:g}, radius {r:g}) replaced by its bounding box")
        else:
            raise here.error(
                "a cone: blind has box, sphere and cylinder obstacles "
                "(import with --mesh-boxes to use its bounding box instead)"
            )
    meshes = _sequence(obj.get("meshes"), at / "meshes")
    mesh_poses = _sequence(obj.get("mesh_poses"), at / "mesh_poses")
    if meshes and not mesh_boxes:
        raise (at / "meshes").error(
            f"object {name!r} is a mesh: blind has box, sphere and cylinder obstacles "
            "(import with --mesh-boxes to use each mesh's bounding box instead)"
        )
    if len(mesh_poses) != len(meshes):
        raise (at / "mesh_poses").error(f"{len(mesh_poses)} poses for {len(meshes)} meshes")
    for i, (mesh, p) in enumerate(zip(meshes, mesh_poses)):
        size, centre = _mesh_box(mesh, at / "meshes" / i)
        T = pose @ pose_of(p, at / "mesh_poses" / i)
        T[:3, 3] = T[:3, :3] @ centre + T[:3, 3]
        label = f"{name}/mesh{i}"
        out.append(Obstacle(label, "box", tuple(size), T))
        notes.append(
            f"{label}: mesh ({len(mesh.get('triangles') or [])} triangles) replaced by its "
            f"{size[0]:.3f} x {size[1]:.3f} x {size[2]:.3f} m bounding box"
        )
    if _sequence(obj.get("planes"), at / "planes"):
        raise (at / "planes").error(f"object {name!r} has a plane (an infinite half-space): not supported")
    return out, notes


def _joint_state(message, at: _At) -> dict[str, float]:
    """sensor_msgs/JointState → {name: position}."""
    if message is None:
        return {}
    message = _mapping(message, at)
    names = _sequence(message.get("name"), at / "name")
    positions = _numbers(message.get("position") or [], None, at / "position")
    if len(names) != len(positions):
        raise (at / "position").error(f"{len(positions)} positions for {len(names)} joint names")
    return {str(n): float(p) for n, p in zip(names, positions)}


def read_planning_scene(path: str | Path, mesh_boxes: bool = False, base_frame: str = BASE_FRAME) -> ImportedScene:
    """The collision objects of a moveit_msgs/PlanningScene YAML file as obstacles in the base frame."""
    path = Path(path)
    data = _load(path)
    at = _At(str(path))
    if "world" not in data and "collision_objects" not in data:
        raise at.error("not a PlanningScene: no 'world' (with collision_objects)")
    world = _mapping(data.get("world") or {}, at / "world") if "world" in data else data
    where = at / "world" if "world" in data else at
    frames = _frames(data, base_frame, at)
    obstacles, notes = [], []
    for i, obj in enumerate(_sequence(world.get("collision_objects"), where / "collision_objects")):
        here = where / "collision_objects" / i
        obj = _mapping(obj, here)
        op = obj.get("operation", _ADD)
        op = _OPERATIONS.get(op.lower(), op) if isinstance(op, str) else op
        if op not in (_ADD, _REMOVE, _APPEND, _MOVE):
            raise (here / "operation").error(f"unknown operation {obj.get('operation')!r}")
        if op == _REMOVE:
            notes.append(f"{obj.get('id', i)}: operation REMOVE, skipped")
            continue
        found, why = _object_obstacles(obj, frames, mesh_boxes, here)
        obstacles += found
        notes += why
    names = [o.name for o in obstacles]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise (where / "collision_objects").error(f"object ids used twice: {', '.join(dup)}")
    state = _mapping(data.get("robot_state") or {}, at / "robot_state")
    if _sequence(state.get("attached_collision_objects"), at / "robot_state" / "attached_collision_objects"):
        raise (at / "robot_state" / "attached_collision_objects").error(
            "objects attached to the robot are not supported (blind's robot carries nothing)"
        )
    return ImportedScene(
        tuple(obstacles),
        str(data.get("robot_model_name", "") or ""),
        tuple(notes),
        _joint_state(state.get("joint_state"), at / "robot_state" / "joint_state"),
    )


# --- the request -----------------------------------------------------------------------------------


def read_motion_plan_request(path: str | Path) -> MotionRequest:
    """Group, start state and joint goal of a moveit_msgs/MotionPlanRequest YAML file."""
    path = Path(path)
    data = _load(path)
    at = _At(str(path))
    if "goal_constraints" not in data:
        raise at.error("not a MotionPlanRequest: no 'goal_constraints'")
    start_state = _mapping(data.get("start_state") or {}, at / "start_state")
    start = _joint_state(start_state.get("joint_state"), at / "start_state" / "joint_state")
    goals = _sequence(data.get("goal_constraints"), at / "goal_constraints")
    if not goals:
        raise (at / "goal_constraints").error("no goal given")
    notes = []
    if len(goals) > 1:
        notes.append(f"{len(goals)} goal constraints given; the first is used")
    first = _mapping(goals[0], at / "goal_constraints" / 0)
    joints = _sequence(first.get("joint_constraints"), at / "goal_constraints" / 0 / "joint_constraints")
    if not joints:
        kinds = [k for k in ("position_constraints", "orientation_constraints") if first.get(k)]
        what = f" (it has {' and '.join(kinds)}: a pose goal)" if kinds else ""
        raise (at / "goal_constraints" / 0 / "joint_constraints").error(
            f"no joint constraints{what}; blind reads joint goals only"
        )
    goal = {}
    for i, c in enumerate(joints):
        here = at / "goal_constraints" / 0 / "joint_constraints" / i
        c = _mapping(c, here)
        if "joint_name" not in c or "position" not in c:
            raise here.error("expected joint_name and position")
        goal[str(c["joint_name"])] = float(_numbers([c["position"]], 1, here / "position")[0])
    t = data.get("allowed_planning_time")
    return MotionRequest(
        group=str(data.get("group_name", "") or ""),
        start=start,
        goal=goal,
        planner_id=str(data.get("planner_id", "") or ""),
        allowed_planning_time=float(t) if isinstance(t, (int, float)) else None,
        notes=tuple(notes),
    )
