"""The scenario file: every setting of a run and its default, validated by pydantic.

A scenario is YAML. Unknown keys are errors. Every error names the file, the field path
(``scene.objects[2].size``) and what was expected, in one line (:class:`ScenarioError`).

The planner, critic and learner sections name a plugin and carry its ``options``; those are
validated against the plugin's own ``Options`` model (see :func:`validate_plugin_options`), so a
third-party plugin gets the same error messages as a built-in one.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    AliasChoices,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_serializer,
    model_validator,
)

from blind_cli.errors import BlindError
from blind_cli.presets import DEFAULT_PRESET, PRESETS, plugin_defaults, section_defaults

# Bounds. Every number of a scenario is finite (no NaN or inf anywhere: ``Strict``) and within a
# range a robot workspace can have, so that a value which validates also runs: positions within
# WORKSPACE metres of the robot base, angles within one turn, counts within what a run can hold.
WORKSPACE = 100.0  # m
TURN = 6.2832  # rad: 2π, rounded up so that 6.2832 written for a full turn is accepted
SEED_MAX = 10**12  # seeds are stored as SQLite integers (int64); far below, seed + offsets included

Coordinate = Annotated[float, Field(ge=-WORKSPACE, le=WORKSPACE)]
Length = Annotated[float, Field(gt=0, le=WORKSPACE)]
Extent = Annotated[float, Field(ge=0, le=WORKSPACE)]
Angle = Annotated[float, Field(ge=-TURN, le=TURN)]  # rad
Degrees = Annotated[float, Field(ge=-360, le=360)]
Vec3 = tuple[Coordinate, Coordinate, Coordinate]
Rpy = tuple[Angle, Angle, Angle]
Range = tuple[float, float]


class Strict(BaseModel):
    """Base of every scenario model: unknown keys are errors, values are immutable, numbers finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _ordered(value: Range) -> Range:
    if value[0] > value[1]:
        raise ValueError(f"range must be (low, high) with low <= high, got {list(value)}")
    return value


class CameraMountSpec(Strict):
    """A camera frame the URDF lacks (a fixed external camera), fixed to ``parent``."""

    name: str = "camera_frame"
    parent: str = Field(default="universe", description="frame it is fixed to; universe = the world (base) frame")
    position: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = Field(default=(0.0, 0.0, 0.0), description="roll, pitch, yaw (rad); x forward, y left, z up")


# settings that came after existing roadmap cache keys and benchmark resume keys (both hash a
# scenario's dump): dumped only when set, so a scenario that does not use them hashes as before
ROBOT_SETTINGS_SINCE_URDF = ("urdf", "srdf", "group", "package_paths", "camera_mount")


def _without_defaults(data, model, names):
    if isinstance(data, dict):
        for name in names:
            if name in data and getattr(model, name) == type(model).model_fields[name].get_default(
                call_default_factory=True
            ):
                del data[name]
    return data


class RobotSpec(Strict):
    """Which robot, which joints are planned, which frames matter, and the rest held fixed.

    Either a named robot plugin (``name: fetch``) or any robot's own files: ``urdf`` (and
    ``srdf``), with ``group`` (an SRDF group) or ``planning_joints``. Paths are relative to the
    scenario file; ``package://NAME/...`` is looked up in ``package_paths``, ``ROS_PACKAGE_PATH``
    and the installed cmeel wheels (example-robot-data).
    """

    name: str | None = Field(
        default=None, description="a robot plugin (fetch, panda); with urdf: a label (default: the URDF's robot name)"
    )
    urdf: str | None = Field(
        default=None, description="the robot's URDF (collision geometry: spheres, cylinders, boxes)"
    )
    srdf: str | None = Field(default=None, description="MoveIt SRDF: groups, end effectors, disabled collision pairs")
    group: str | None = Field(default=None, description="the SRDF group whose joints are planned")
    planning_joints: list[str] | None = Field(
        default=None, description="joints the planner moves; None = the robot's default group"
    )
    end_effector_frame: str | None = Field(
        default=None, validation_alias=AliasChoices("end_effector_frame", "end_effector")
    )
    camera_frame: str | None = Field(default=None, validation_alias=AliasChoices("camera_frame", "camera"))
    camera_mount: CameraMountSpec | None = Field(default=None, description="add a camera frame the URDF lacks")
    fixed_joints: dict[str, Coordinate] = Field(
        default_factory=dict, description="values of joints that are not planned (head, fingers)"
    )
    package_paths: list[str] = Field(
        default_factory=list, description="folders searched for package://NAME (relative to the scenario file)"
    )

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        return _without_defaults(handler(self), self, ROBOT_SETTINGS_SINCE_URDF)

    @model_validator(mode="after")
    def _named_or_files(self) -> RobotSpec:
        if self.urdf is None:
            for setting in ("srdf", "group", "camera_mount"):
                if getattr(self, setting) is not None:
                    raise ValueError(f"{setting} needs urdf (a named robot brings its own files)")
            if self.name is None:
                object.__setattr__(self, "name", "fetch")  # the default robot
        elif self.group is None and not self.planning_joints:
            raise ValueError("with urdf, say which joints are planned: group (an SRDF group) or planning_joints")
        return self


class Pose(Strict):
    position: Vec3 = (0.0, 0.0, 0.0)
    rpy: Rpy = Field(default=(0.0, 0.0, 0.0), description="roll, pitch, yaw in radians")


class Primitive(Strict):
    """A convex obstacle. ``size``: box (x, y, z) full lengths; cylinder (radius, length); sphere (radius,)."""

    name: str = ""
    type: Literal["box", "cylinder", "sphere"]
    size: list[Length] = Field(max_length=3)
    pose: Pose = Pose()
    sensed: bool = Field(default=True, description="false: the sensor cannot detect it (e.g. glass)")

    @model_validator(mode="after")
    def _size_fits_type(self) -> Primitive:
        expected = {"box": 3, "cylinder": 2, "sphere": 1}[self.type]
        if len(self.size) != expected:
            raise ValueError(f"a {self.type} needs {expected} size value(s), got {len(self.size)}")
        if any(s <= 0 for s in self.size):
            raise ValueError(f"sizes must be positive, got {self.size}")
        return self


class SceneSpec(Strict):
    """The TRUE scene (what the person sees), in the robot base frame, before variation."""

    objects: list[Primitive] = Field(
        default_factory=list,
        max_length=10_000,
        description="at least one with a simulated camera; may be "
        "empty with recorded sensor data and a person as critic",
    )


class VariationSpec(Strict):
    """How training and test scenes differ: a planar offset and a yaw of the whole scene about a pivot."""

    x: tuple[Coordinate, Coordinate] = (0.0, 0.0)
    y: tuple[Coordinate, Coordinate] = (0.0, 0.0)
    yaw_deg: tuple[Degrees, Degrees] = (0.0, 0.0)
    pivot: Vec3 = Field(default=(0.0, 0.0, 0.0), description="point the yaw turns about")

    _x = field_validator("x")(_ordered)
    _y = field_validator("y")(_ordered)
    _yaw = field_validator("yaw_deg")(_ordered)


MAX_CELLS_PER_RAY = 1000  # OctoMap traces every reading cell by cell; its keys reach ±32768 cells


class CameraSensor(Strict):
    """A pinhole depth camera at the robot's camera frame, integrated into an OctoMap (simulated
    against the scene's ``sensed`` objects from every problem's start configuration)."""

    type: Literal["camera"] = "camera"
    width: int = Field(default=160, gt=0, le=8192, description="image columns (rays)")
    height: int = Field(default=120, gt=0, le=8192, description="image rows (rays)")
    fov_deg: float = Field(default=60.0, gt=0, lt=180, description="horizontal field of view")
    min_range: float = Field(default=0.35, ge=0, le=WORKSPACE)
    max_range: float = Field(default=4.5, gt=0, le=WORKSPACE)
    resolution: float = Field(default=0.04, ge=0.001, le=1.0, description="OctoMap voxel edge (m)")
    scan_pan_deg: list[Degrees] = Field(
        default_factory=lambda: [0.0],
        min_length=1,
        max_length=64,
        description="head scan: pan offsets (deg) about the pan frame's z axis; every (pan, tilt) view is fused into one OctoMap",
    )
    scan_tilt_deg: list[Degrees] = Field(
        default_factory=lambda: [0.0],
        min_length=1,
        max_length=64,
        description="head scan: tilt offsets (deg) about the tilt frame's y axis (negative looks up)",
    )
    pan_frame: str = Field(default="head_pan_link", description="frame whose z axis the head pans about")
    tilt_frame: str = Field(default="head_tilt_link", description="frame whose y axis the head tilts about")

    @property
    def scanning(self) -> bool:
        return any(a != 0.0 for a in self.scan_pan_deg) or any(a != 0.0 for a in self.scan_tilt_deg)

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        return _without_defaults(handler(self), self, ("type",))  # see ROBOT_SETTINGS_SINCE_URDF

    @model_validator(mode="after")
    def _ranges(self) -> CameraSensor:
        if self.min_range >= self.max_range:
            raise ValueError("min_range must be below max_range")
        return self

    @field_validator("resolution")
    @classmethod
    def _cells_per_ray(cls, resolution: float, info) -> float:
        max_range = info.data.get("max_range")
        if max_range is not None and max_range / resolution > MAX_CELLS_PER_RAY:
            raise ValueError(
                f"a reading may cross at most {MAX_CELLS_PER_RAY} cells: max_range / resolution is "
                f"{max_range:g} / {resolution:g}; coarsen resolution or shorten max_range"
            )
        return resolution


SensorSpec = CameraSensor  # the simulated camera; the recorded sensors below read data files


def _rigid(value):
    """A 4x4 list is checked to be a rigid transform (rotation block orthonormal, det +1)."""
    if isinstance(value, Pose):
        return value
    from blind_cli.world.cloud_files import checked_pose

    try:
        checked_pose(value, "a 4x4 pose")
    except BlindError as exc:
        raise ValueError(str(exc).split(": ", 1)[1]) from None
    return value


PoseOrMatrix = Pose | list[list[float]]


class RecordedSensor(Strict):
    """Data recorded by the user's own sensor, in the robot base frame; ``file`` is relative to
    the scenario file. The same map is every problem's (the scene variation should then be zero)."""

    file: str = Field(description="the data file, relative to the scenario file")
    resolution: float = Field(default=0.04, gt=0, description="OctoMap voxel edge (m)")


class PointCloudSensor(RecordedSensor):
    """A point cloud (.ply, .pcd or .npy (N,3)) and where the sensor was: the free space between
    the origin and each point is ray-traced into the OctoMap."""

    type: Literal["pointcloud"]
    origin: Vec3 = Field(description="the sensor's position when it measured the cloud (base frame)")
    frame: PoseOrMatrix = Field(
        default=Pose(), description="the cloud's frame in the base frame (points and origin move with it)"
    )
    max_range: float | None = Field(default=None, gt=0, description="points farther from the origin are dropped")

    _frame = field_validator("frame")(_rigid)


class DepthSensor(RecordedSensor):
    """A depth image (.npy in metres, or a 16-bit .png times ``depth_scale``), pinhole intrinsics
    and the pose of the camera's OPTICAL frame (z forward, x right, y down) in the base frame."""

    type: Literal["depth"]
    intrinsics: tuple[float, float, float, float] = Field(description="fx, fy, cx, cy in pixels")
    camera_pose: PoseOrMatrix = Field(description="optical frame in the base frame: {position, rpy} or a 4x4 matrix")
    depth_scale: float = Field(default=1.0, gt=0, description="metres per stored unit (0.001 for millimetre PNGs)")
    min_range: float = Field(default=0.0, ge=0)
    max_range: float = Field(default=10.0, gt=0)

    _pose = field_validator("camera_pose")(_rigid)

    @field_validator("intrinsics")
    @classmethod
    def _focal(cls, value):
        if value[0] <= 0 or value[1] <= 0:
            raise ValueError("fx and fy must be positive")
        return value


class OctomapSensor(Strict):
    """An OctoMap file (.bt binary or .ot), relative to the scenario file; its resolution is the tree's."""

    type: Literal["octomap"]
    file: str = Field(description="the .bt or .ot file, relative to the scenario file")


SENSOR_TYPES = ("camera", "pointcloud", "depth", "octomap")
Sensor = Annotated[CameraSensor | PointCloudSensor | DepthSensor | OctomapSensor, Field(discriminator="type")]


class RegionSpec(Strict):
    """A box of end-effector positions: centre ± tolerance, in the scene frame (moves with the scene);
    or one joint configuration (a MoveIt request's start state or joint goal), used as it is."""

    center: Vec3 | None = Field(default=None, description="centre of the end-effector region (m)")
    configuration: list[Coordinate] | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        description="planning-joint values (robot.planning_joints order): this very configuration, no IK sampling "
        "and no clearance check; it does not move with the scene's variation",
    )
    ik_seed: list[Coordinate] | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        description="planning-joint values IK starts from (MoveIt's seed state) before random restarts: "
        "picks the arm's branch (elbow up, wrist) as a person posing a 6-joint arm would",
    )
    tolerance: tuple[Extent, Extent, Extent] = (0.1, 0.1, 0.1)
    frame: Literal["scene", "base"] = Field(
        default="scene", description="scene: the region moves with the varied scene; base: fixed"
    )
    orientation_rpy: Rpy = Field(
        default=(0.0, 0.0, 0.0), description="end-effector orientation (base frame, before the scene's yaw)"
    )

    @model_validator(mode="after")
    def _center_or_configuration(self) -> RegionSpec:
        if (self.center is None) == (self.configuration is None):
            raise ValueError("give either center (an end-effector region) or configuration (joint values)")
        return self

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        # a region without a configuration dumps as before it could have one: the hashes of
        # existing scenarios (roadmap cache keys, benchmark resume keys) stay the same
        data = handler(self)
        if isinstance(data, dict):
            for name in ("configuration", "ik_seed"):
                if getattr(self, name) is None:
                    data.pop(name, None)
        return data


class ProblemSpec(Strict):
    """Start and goal sampling by IK in regions."""

    start: RegionSpec
    goal: RegionSpec
    orientation_tolerance: float = Field(default=0.0, ge=0, le=3.1416, description="random tilt (rad) allowed")
    ik_attempts: int = Field(default=200, gt=0, le=10_000, description="IK samples before giving up")
    ik_candidates: int = Field(
        default=1,
        gt=0,
        le=100,
        description="IK solutions per sampled pose; the one farthest from the true obstacles is kept",
    )
    scene_draws: int = Field(
        default=10,
        gt=0,
        le=1000,
        description="scenes drawn (from the problem's seed) until one has room for a start "
        "and a goal within ik_attempts each; then the problem is an error",
    )

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        return _without_defaults(handler(self), self, ("scene_draws",))  # see ROBOT_SETTINGS_SINCE_URDF


class RoadmapSpec(Strict):
    """The task model G (paper Sec. III-A). Defaults are preset ``blind``'s; ``preset: paper``
    changes those marked so (:mod:`blind_cli.presets`)."""

    demos: int = Field(
        default=80,
        gt=0,
        le=10_000,
        description="demonstrations G is built from, one per training scene "
        "(blind: 80; paper: 10, which left half the test problems "
        "without a route that transfers)",
    )
    demo_planner: str = Field(default="RRTConnect", description="OMPL geometric planner for demos")
    demo_checks: int = Field(
        default=2000,
        gt=0,
        le=10_000_000,
        description="validity checks (configurations and motions) per OMPL solve of a demo: the "
        "solve stops when they are spent, so a roadmap is the same at any machine load "
        "(PRM and PRMstar: demo_timeout alone)",
    )
    demo_timeout: float = Field(
        default=60.0,
        gt=0,
        le=3600,
        description="wall-clock backstop per OMPL solve (s); a demo it stops depends on the machine's load",
    )
    demo_retries: int = Field(default=5, ge=0, le=100, description="new problems tried when a demo plan fails")
    vet: bool = Field(
        default=True,
        description="show every demonstration to the critic in its own training scene and build G "
        "from the accepted ones only (blind: true); false: the paper's G, colliding "
        "demos kept (paper)",
    )
    vet_slots: int = Field(
        default=800,
        gt=0,
        le=100_000,
        description="with vet: demonstrations planned at most to find `demos` "
        "accepted ones (blind: 800; paper: 400, unused)",
    )
    keyposes: int = Field(default=11, ge=2, le=1000, description="roadmap vertices per demonstration")
    k: int = Field(default=3, ge=0, le=100, description="cross edges per vertex to other demos")
    radius: float = Field(default=0.25, gt=0, le=WORKSPACE, description="cross edge radius (m, end-effector position)")
    connect_k: int = Field(
        default=12,
        gt=0,
        le=1000,
        description="edges from start / to goal (blind: 12; paper: 4, with "
        "which the learners kept re-proposing the same approach)",
    )
    switch_cost: float = Field(
        default=0.0,
        ge=0,
        le=1e6,
        description="experimental (tried, not adopted): base cost of a cross "
        "edge between two demonstrations (m of end-effector length): "
        "guidance keeps to one demonstrated route unless switching "
        "saves this much",
    )
    features: str = Field(
        default="paper",
        description="edge feature set: paper (both presets); paper+, paper-path, "
        "paper+rbf are experimental (tried, not adopted)",
    )
    register_demos: bool = Field(
        default=True,
        description="move each demo's poses by the planar motion between the sensed "
        "footprint of its training scene and the problem's (blind: true; "
        "paper: false)",
    )
    check_resolution: float = Field(
        default=0.02, ge=1e-3, le=1.0, description="joint-space step for segment checks (rad)"
    )


class TimingSpec(Strict):
    """How a plan becomes a timed trajectory (``blind_cli/timing.py``)."""

    path: Literal["stop", "spline"] = Field(
        default="stop",
        description="stop: rest to rest along every certified straight segment; spline: TOPP-RA along a "
        "cubic spline near them, checked, else stop",
    )
    acceleration_limits: float | dict[str, float] = Field(
        default=1.0,
        description="rad/s² (m/s² for prismatic joints): one value for every planning joint, or one per joint",
    )
    velocity_limits: dict[str, float] = Field(
        default_factory=dict, description="per joint, instead of the URDF's (rad/s, m/s)"
    )
    velocity_scale: float = Field(default=1.0, gt=0, le=1, description="fraction of the velocity limits used")
    period: float = Field(default=0.05, gt=0, le=1, description="seconds between samples (every waypoint is also one)")
    max_deviation: float = Field(
        default=0.002, gt=0, description="spline: largest sphere-centre distance from the certified segments (m)"
    )
    knot_spacing: float = Field(
        default=0.05,
        gt=0,
        description="spline: joint-space distance between its knots along "
        "the segments (halved until max_deviation holds)",
    )

    @field_validator("acceleration_limits", "velocity_limits")
    @classmethod
    def _positive(cls, value):
        values = value.values() if isinstance(value, dict) else [value]
        if any(not v > 0 for v in values):
            raise ValueError("limits must be positive")
        return value


class PluginSection(Strict):
    name: str
    options: dict[str, Any] = Field(default_factory=dict)


class PlannerSection(PluginSection):
    name: str = "trajopt"
    waypoints: int = Field(default=21, ge=3, le=1000, description="T + 1 waypoints of every trajectory")
    safe_distance: float = Field(default=0.02, ge=0, le=1.0, description="d_s of eq. (1d), metres")


class CriticSection(PluginSection):
    name: str = "oracle"
    safety_margin: float = Field(default=0.0, ge=0, le=1.0, description="clearance below which a segment is bad (m)")
    second_look: bool = Field(
        default=False,
        description="ask the person again before taking her answer: the edges she called bad, and the whole "
        "motion she accepted, a third look deciding where two disagree (blind_cli/second_look.py)",
    )


class LearnerSection(PluginSection):
    name: str = "birl"


class MethodSpec(Strict):
    """A method of the paper's Table I: which planner, whether guided by the roadmap, which learner.

    ``planner_options``/``learner_options`` are laid over the ``planner``/``learner`` sections'
    options when the plugin names agree, else over the plugin's defaults.
    """

    planner: str = "trajopt"
    roadmap: bool = True
    learner: str | None = "birl"
    planner_options: dict[str, Any] = Field(default_factory=dict)
    learner_options: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _learner_needs_roadmap(self) -> MethodSpec:
        if self.learner is not None and not self.roadmap:
            raise ValueError("a learner sets roadmap edge costs: it needs roadmap: true")
        return self


def _paper_methods() -> dict[str, MethodSpec]:
    """The paper's four methods (docs/design.md): P-TrajOpt, R-BLIND, P-BLIND, BLIND."""
    return {
        "p-trajopt": MethodSpec(planner="trajopt", roadmap=False, learner=None),
        "r-blind": MethodSpec(planner="trajopt", roadmap=True, learner="random"),
        "p-blind": MethodSpec(planner="trajopt", roadmap=True, learner="penalty"),
        "blind": MethodSpec(planner="trajopt", roadmap=True, learner="birl"),
    }


class BenchmarkSpec(Strict):
    problems: int = Field(default=100, gt=0, le=100_000)
    max_queries: int = Field(default=10, gt=0, le=1000, description="max_q of Algorithm 1 (also for blind solve)")
    methods: list[str] = Field(default_factory=lambda: ["p-trajopt", "r-blind", "p-blind", "blind"])


class SeedSpec(Strict):
    """Where the seeded generators start: training and test problems never share a seed."""

    train: int = Field(default=1_000_000, ge=0, le=SEED_MAX)
    test: int = Field(default=0, ge=0, le=SEED_MAX)


class Scenario(Strict):
    """A whole run's settings. ``preset`` fills what the file leaves out (:mod:`blind_cli.presets`):
    ``blind`` (the default, the class defaults) or ``paper`` (the paper's protocol)."""

    name: str = Field(
        pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
        max_length=100,
        description="names the cache and output files: letters, digits, _ . -",
    )
    description: str = ""
    preset: Literal[tuple(PRESETS)] = Field(  # type: ignore[valid-type]
        default=DEFAULT_PRESET,
        description="blind: the defaults measured best (80 vetted, registered demos; BIRL bound "
        "0.1, contradicted edges raised); paper: the paper's protocol (10 demos as "
        "planned, BIRL bound 1)",
    )
    robot: RobotSpec = RobotSpec()
    scene: SceneSpec = SceneSpec()
    variation: VariationSpec = VariationSpec()
    sensor: Sensor = CameraSensor()
    problems: ProblemSpec
    roadmap: RoadmapSpec = RoadmapSpec()
    planner: PlannerSection = PlannerSection()
    critic: CriticSection = CriticSection()
    learner: LearnerSection = LearnerSection()
    benchmark: BenchmarkSpec = BenchmarkSpec()
    timing: TimingSpec = TimingSpec()
    seeds: SeedSpec = SeedSpec()
    methods: dict[str, MethodSpec] = Field(
        default_factory=_paper_methods, description="named methods; the paper's four unless given"
    )

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        return _without_defaults(handler(self), self, ("timing", "preset"))  # see ROBOT_SETTINGS_SINCE_URDF

    @model_validator(mode="before")
    @classmethod
    def _preset_under_the_file(cls, data):
        """The preset's core settings laid under the file's (its plugin options: validate_plugin_options)."""
        if isinstance(data, dict) and data.get("preset", DEFAULT_PRESET) in PRESETS:
            roadmap = section_defaults(data.get("preset", DEFAULT_PRESET), "roadmap")
            if roadmap and isinstance(data.get("roadmap", {}), dict):
                data = {**data, "roadmap": {**roadmap, **data.get("roadmap", {})}}
        return data

    @model_validator(mode="after")
    def _camera_needs_a_scene(self) -> Scenario:
        if self.sensor.type == "camera" and not self.scene.objects:
            raise ValueError(
                "scene.objects: the simulated camera needs at least one object (or give recorded "
                "sensor data: sensor.type pointcloud, depth or octomap)"
            )
        return self

    @field_validator("sensor", mode="before")
    @classmethod
    def _camera_by_default(cls, value):
        return {"type": "camera", **value} if isinstance(value, dict) and "type" not in value else value

    @field_validator("methods")
    @classmethod
    def _keep_paper_methods(cls, methods: dict[str, MethodSpec]) -> dict[str, MethodSpec]:
        return {**_paper_methods(), **methods}

    # set by load_scenario, not part of the file
    source: Annotated[str, Field(exclude=True)] = ""


class ScenarioError(BlindError):
    """A scenario that cannot be used; the message is one line: file: field: what was expected."""


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif re.fullmatch(r"[\w+.-]+", str(part), flags=re.ASCII):
            out += ("." if out else "") + str(part)
        else:  # a key of the user's with spaces or control characters: quoted, so the line stays one line
            out += f"[{str(part)!r}]"
    return out or "(top level)"


def format_validation_errors(source: str, err: ValidationError, prefix: str = "") -> list[str]:
    """One line per pydantic error: ``file: field.path: message (got value)``."""
    lines = []
    for e in err.errors():
        # pydantic adds the tagged-union/validator name to the location; drop non-field parts
        loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        if loc[:1] == ("sensor",) and len(loc) > 1 and loc[1] in SENSOR_TYPES:  # the tagged union's tag
            loc = loc[:1] + loc[2:]
        loc = tuple(p for p in loc if p not in ("Pose", "list[list[float]]"))  # the branches of PoseOrMatrix
        path = _loc(loc)
        if prefix:
            path = prefix + ("" if path.startswith("[") else ".") + path if path != "(top level)" else prefix
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key (not a setting of this section)"
        elif e["type"] == "missing":
            msg = "required setting is missing"
        got = e.get("input")
        if e["type"] not in ("missing", "extra_forbidden") and not isinstance(got, (dict, list)):
            msg += f" (got {got!r})"
        lines.append(f"{source}: {path}: {msg}")
    return lines


def read_yaml(path: Path) -> dict:
    """Read a YAML mapping, turning every way it can fail into one :class:`ScenarioError` line."""
    if not path.exists():
        raise ScenarioError(f"{path}: file not found")
    if path.is_dir():
        raise ScenarioError(f"{path}: is a directory, expected a YAML file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(f"{path}: YAML syntax error: {where}{problem}") from None
    if data is None:
        raise ScenarioError(f"{path}: file is empty, expected a scenario mapping")
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: expected a mapping of settings at the top level, got {type(data).__name__}")
    return data


def scenario_errors(path: Path, preset: str | None = None) -> tuple[Scenario | None, list[str]]:
    """Every error in a scenario file (core sections and plugin options), one line each; with
    ``preset``, as if the file said ``preset: PRESET``."""
    try:
        data = read_yaml(path)
    except ScenarioError as exc:
        return None, [str(exc)]
    if preset is not None:
        data = {**data, "preset": preset}
    try:
        scenario = Scenario.model_validate({**data, "source": str(path)})
    except ValidationError as exc:
        return None, format_validation_errors(str(path), exc)
    errors: list[str] = []
    from blind_cli import registry  # plugins are looked up only once the core sections are sound

    checks = [
        ("planners", scenario.planner, "planner"),
        ("critics", scenario.critic, "critic"),
        ("learners", scenario.learner, "learner"),
    ]
    for name in scenario.methods:
        planner, learner = method_sections(scenario, name)
        checks.append(("planners", planner, f"methods.{name}.planner"))
        if learner is not None:
            checks.append(("learners", learner, f"methods.{name}.learner"))
    for kind, section, where in checks:
        try:
            validate_plugin_options(scenario, kind, section, where)
        except ScenarioError as exc:
            errors.extend(line for line in str(exc).split("\n") if line not in errors)
        except registry.PluginError as exc:
            line = f"{path}: {where if '.' in where else where + '.name'}: {exc}"
            if line not in errors:
                errors.append(line)
    if scenario.robot.urdf is None and scenario.robot.name is not None:  # (a named robot: RobotSpec sets one)
        try:
            registry.get("robots", scenario.robot.name)
        except registry.PluginError as exc:
            errors.append(f"{path}: robot.name: {exc}")
    if not errors and scenario.sensor.type == "camera":
        from blind_cli.resources import scenario_resource_errors

        errors.extend(f"{path}: {line}" for line in scenario_resource_errors(scenario))
    errors.extend(f"{path}: {line}" for line in _missing_files(scenario))
    return scenario, errors


def _non_finite(value: Any, path: str) -> str | None:
    """The path of the first NaN or infinite number in plugin options (as pydantic names it), else None."""
    if isinstance(value, float) and not math.isfinite(value):
        return path
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        found = _non_finite(item, f"{path}[{key}]" if isinstance(key, int) else f"{path}.{key}")
        if found is not None:
            return found
    return None


def _missing_files(scenario: Scenario) -> list[str]:
    """The robot's and the recorded sensor's files that cannot be found (``field: what``)."""
    from blind_cli.description import resolve_uri

    base = Path(scenario.source).parent
    out = []
    robot = scenario.robot
    files = [("robot.urdf", robot.urdf), ("robot.srdf", robot.srdf)]
    if scenario.sensor.type != "camera":
        files.append(("sensor.file", scenario.sensor.file))
    dirs = [str(base / d) for d in robot.package_paths]
    for where, uri in files:
        if uri is None:
            continue
        try:
            found = resolve_uri(uri, base, dirs)
        except BlindError as exc:
            out.append(f"{where}: {exc}")
            continue
        if not found.is_file():
            out.append(f"{where}: {found} not found")
    return out


def validate_plugin_options(scenario: Scenario, kind: str, section: PluginSection, where: str | None = None):
    """The section's ``options`` validated against the plugin's ``Options`` model."""
    from blind_cli import registry

    where = where or kind[:-1]
    bad = _non_finite(section.options, f"{where}.options")
    if bad is not None:  # a plugin's Options may allow inf; no scenario value may be NaN or infinite
        raise ScenarioError(f"{scenario.source}: {bad}: Input should be a finite number")
    plugin = registry.get(kind, section.name)
    model = getattr(plugin, "Options", None)
    if model is None:
        if section.options:
            raise ScenarioError(f"{scenario.source}: {where}.options: plugin {section.name!r} takes no options")
        return None
    raw = {**plugin_defaults(scenario.preset, kind, section.name), **section.options}
    if isinstance(section, CriticSection) and "safety_margin" in model.model_fields:
        raw.setdefault("safety_margin", section.safety_margin)  # the section's margin is the critic's option
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError("\n".join(format_validation_errors(scenario.source, exc, f"{where}.options"))) from None


def _overlay(section: PluginSection, name: str, extra: dict) -> PluginSection:
    base = section.options if section.name == name else {}
    return section.model_copy(update={"name": name, "options": {**base, **extra}})


def method_sections(scenario: Scenario, name: str) -> tuple[PluginSection, PluginSection | None]:
    """The planner and learner sections of method ``name``: its options laid over the scenario's."""
    spec = scenario.methods[name]
    planner = _overlay(scenario.planner, spec.planner, spec.planner_options)
    learner = None if spec.learner is None else _overlay(scenario.learner, spec.learner, spec.learner_options)
    return planner, learner


def critic_section(scenario: Scenario, name: str | None = None, options: dict | None = None) -> PluginSection:
    return _overlay(scenario.critic, name or scenario.critic.name, options or {})


def with_demos(scenario: Scenario, demos: int | None) -> Scenario:
    """The scenario with ``roadmap.demos`` set to ``demos`` (``--demos``; None: unchanged). The
    roadmap cache and a benchmark's episode keys follow, as they hash the roadmap settings."""
    if demos is None:
        return scenario
    return scenario.model_copy(update={"roadmap": scenario.roadmap.model_copy(update={"demos": int(demos)})})


def load_scenario(path: str | Path, preset: str | None = None) -> Scenario:
    """Load and fully validate a scenario; raises :class:`ScenarioError` with the first error line.
    ``preset`` (``--preset``) replaces the file's ``preset:``."""
    if preset is not None and preset not in PRESETS:
        raise ScenarioError(f"--preset {preset}: not a preset (presets: {', '.join(PRESETS)})")
    path = Path(path)
    scenario, errors = scenario_errors(path, preset)
    if errors:
        raise ScenarioError(
            errors[0] + (f" (and {len(errors) - 1} more; run `blind validate`)" if len(errors) > 1 else "")
        )
    assert scenario is not None  # no errors: it validated
    return scenario


BUNDLED = Path(__file__).resolve().parent / "scenarios"
DEFAULT_SCENARIO = "fetch_box"


def bundled_scenarios() -> dict[str, Path]:
    return {p.stem: p for p in sorted(BUNDLED.glob("*.yaml"))}


def resolve_scenario(name_or_path: str | None) -> Path:
    """A path, or the name of a bundled scenario (``fetch_box``)."""
    name_or_path = name_or_path or DEFAULT_SCENARIO
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    bundled = bundled_scenarios()
    if name_or_path in bundled:
        return bundled[name_or_path]
    raise ScenarioError(
        f"{name_or_path}: no such file and no bundled scenario of that name (bundled: {', '.join(bundled) or 'none'})"
    )
