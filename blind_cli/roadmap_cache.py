"""A per-user cache of task-model roadmaps, keyed by everything that shapes the demonstrations."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from blind_cli.demos import DEMOS_VERSION
from blind_cli.scenario import Scenario
from blind_cli.world.sensor import recorded_file


def cache_dir() -> Path:
    return Path(os.environ.get("BLIND_CACHE", Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "blind"))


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

        parts["critic"] = automatic_critic_section(scenario).model_dump()
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:16]


def cached_roadmap(scenario: Scenario, robot, console=None, jobs: int | None = None):
    """The scenario's roadmap from the cache, built (and cached) when missing."""
    from blind_cli.demos import build_roadmap, short_roadmap
    from blind_cli.roadmap import Roadmap

    path = cache_dir() / f"{scenario.name}-{roadmap_key(scenario)}.roadmap.npz"
    if path.exists():
        if console is not None:
            console.print(f"roadmap: {path} (cached)")
        roadmap = Roadmap.load(path)
    else:
        if console is not None:
            console.print(f"roadmap: building {scenario.roadmap.demos} demonstrations (cached afterwards in {path})")
        roadmap, _summary = build_roadmap(scenario, robot, scenario.roadmap.demos, scenario.seeds.train,
                                          jobs=jobs or os.cpu_count() or 1,
                                          progress=console if console is not None else False)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        roadmap.save(tmp)
        tmp.replace(path)  # a half-written cache file is never picked up
    if console is not None and (short := short_roadmap(roadmap.metadata)) is not None:
        console.print(f"[bold yellow]warning: {short}[/]")
    return roadmap
