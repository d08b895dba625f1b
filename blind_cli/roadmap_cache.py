"""A per-user cache of task-model roadmaps, keyed by everything that shapes the demonstrations, and
the roadmaps shipped with blind for the bundled scenarios' exact settings (``blind_cli/roadmaps/``,
built by ``tools/bundled_roadmap.py``): a first ``blind solve`` of the default scenario loads one
instead of planning its demonstrations."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from blind_cli.cache import cache_dir
from blind_cli.demos import DEMOS_VERSION
from blind_cli.errors import BlindError
from blind_cli.scenario import Scenario
from blind_cli.world.sensor import recorded_file

BUNDLED = Path(__file__).resolve().parent / "roadmaps"


def robot_files_hash(scenario: Scenario) -> str:
    """sha256 of the robot's URDF and SRDF bytes (a refitted sphere model is another roadmap)."""
    from blind_cli.world.problems import load_robot

    spec = load_robot(scenario).spec
    digest = hashlib.sha256()
    for path in (spec.urdf, spec.srdf):
        digest.update(Path(path).read_bytes() if path else b"-")
    return digest.hexdigest()


def roadmap_key(scenario: Scenario) -> str:
    """Hash of the settings the demos depend on (not the planner's or learner's options)."""
    parts = scenario.model_dump(include={"robot", "scene", "variation", "sensor", "problems", "roadmap", "seeds"})
    if scenario.sensor.type != "camera":  # recorded data: what the file holds, not only its name
        parts["sensor"]["data"] = hashlib.sha256(recorded_file(scenario).read_bytes()).hexdigest()
    parts["robot_files"] = robot_files_hash(scenario)  # the robot model itself: its spheres, limits, pairs
    parts["demos_version"] = DEMOS_VERSION
    parts["waypoints"] = scenario.planner.waypoints
    parts["safe_distance"] = scenario.planner.safe_distance
    if scenario.roadmap.vet:  # the critic decides which demos are kept (never a person: the oracle then)
        from blind_cli.methods import automatic_critic_section

        # how the person is asked (a second look) cannot change what the automatic oracle says
        parts["critic"] = automatic_critic_section(scenario).model_dump(exclude={"second_look"})
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:16]


def writable_cache(directory: Path) -> None:
    """The cache directory, created; one line naming ``BLIND_CACHE`` when it cannot be."""
    if directory.exists() and not directory.is_dir():
        raise BlindError(f"roadmap cache {directory}: is a file, expected a directory (BLIND_CACHE chooses another)")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BlindError(
            f"roadmap cache {directory}: cannot create the directory: {exc.strerror or exc} "
            "(BLIND_CACHE chooses another)"
        ) from None


def roadmap_file_name(scenario: Scenario) -> str:
    return f"{scenario.name}-{roadmap_key(scenario)}.roadmap.npz"


def bundled_roadmap(scenario: Scenario) -> Path | None:
    """The roadmap shipped with blind for exactly this scenario's demonstration settings, or None."""
    path = BUNDLED / roadmap_file_name(scenario)
    return path if path.is_file() else None


def cached_roadmap(scenario: Scenario, robot, console=None, jobs: int | None = None):
    """The scenario's roadmap from the cache, else the one shipped for its settings, else built
    (and cached)."""
    from blind_cli.demos import build_roadmap, short_roadmap
    from blind_cli.roadmap import Roadmap

    path = cache_dir() / roadmap_file_name(scenario)
    if path.exists():
        if console is not None:
            console.print(f"roadmap: {path} (cached)")
        roadmap = Roadmap.load(path)
    elif (shipped := bundled_roadmap(scenario)) is not None:
        if console is not None:
            console.print(f"roadmap: {shipped} (shipped with blind for these settings)")
        roadmap = Roadmap.load(shipped)
    else:
        writable_cache(path.parent)  # before minutes of planning, not after
        if console is not None:
            console.print(f"roadmap: building {scenario.roadmap.demos} demonstrations (cached afterwards in {path})")
        roadmap, _summary = build_roadmap(
            scenario,
            robot,
            scenario.roadmap.demos,
            scenario.seeds.train,
            jobs=jobs or os.cpu_count() or 1,
            progress=console if console is not None else False,
        )
        tmp = path.with_suffix(".tmp.npz")
        roadmap.save(tmp)
        tmp.replace(path)  # a half-written cache file is never picked up
    if console is not None and (short := short_roadmap(roadmap.metadata)) is not None:
        console.print(f"[bold yellow]warning: {short}[/]")
    return roadmap
