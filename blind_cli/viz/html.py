"""The 3-D view of one proposed trajectory in a browser: an offline, self-contained HTML file, and
the page of the browser critic (:mod:`blind_cli.critics.web`), from one renderer.

No network at view time: the data is embedded as JSON and a small canvas-2D renderer
(``viewer.js``, plain JavaScript, no libraries, no WebGL needed) draws it. Drag to orbit,
shift-drag (or right-drag) to pan, wheel to zoom; play or scrub the robot along the trajectory.
Shown, each with its legend entry: the TRUE scene as translucent solids (orange: the sensor can
see it, purple: it cannot; a thin wall or lid as one panel), the sensed voxels (grey squares),
the robot's collision spheres at the slider (its arm in the colour of the segment it is in) and,
dashed, the arm where that segment starts and ends, the end-effector path (green good / red bad
once labelled, blue before) with the segment under the slider drawn thick, numbered by the units
the person labels (:class:`~blind_cli.contracts.LabelUnits`: one per guidance edge, as in the
terminal's table), the waypoints and the guidance poses. Under the view: a strip of the
segments over the waypoints, and (from a person critic) the table of what the robot knew.
"""

from __future__ import annotations

import html as _html
import json
from importlib.resources import files
from pathlib import Path

import numpy as np

from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem
from blind_cli.viz.scene import arm_spheres, obstacle_faces, obstacle_lines, path_midpoint


def _round(a, digits: int = 4):
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def mesh_data(robot, frames: np.ndarray, arm: np.ndarray) -> dict:
    """The robot's link meshes and each link's pose at every frame, when a package has them
    (:mod:`blind_cli.viz.meshes`); empty otherwise."""
    from blind_cli.viz.meshes import robot_meshes

    meshes = robot_meshes(robot)
    if not meshes:
        return {}
    links = [link for link, _, _ in meshes]
    poses = np.stack([robot.fk_many(frames, frame=link)[:, :3, :] for link in links], axis=1)  # (F, L, 3, 4)
    on_arm = {link for link, a in zip(robot.sphere_links, arm) if a}
    return {
        "meshes": [{"link": link, "arm": link in on_arm, "v": _round(v), "f": f.tolist()} for link, v, f in meshes],
        "linkPoses": _round(poses.reshape(len(frames), len(links), 12)),
        "meshOfSphere": [links.index(link) if link in links else -1 for link in robot.sphere_links],
    }


def view_data(
    problem: Problem,
    trajectory: np.ndarray,
    guidance: Guidance | None = None,
    critique: Critique | None = None,
    frames_per_segment: int = 6,
    title: str = "",
    meshes: bool = True,
) -> dict:
    """The JSON the viewer draws: everything in the robot base frame (metres, z up). ``meshes``:
    the robot's link meshes too, when an installed package has them (the spheres otherwise)."""
    robot = problem.robot
    Q = np.asarray(trajectory, dtype=float)
    T = len(Q) - 1
    n = frames_per_segment
    alpha = np.arange(T * n + 1) / n
    seg = np.minimum(alpha.astype(int), T - 1)
    frames = Q[seg] + (alpha - seg)[:, None] * (Q[seg + 1] - Q[seg])
    centers = robot.sphere_centers(frames)
    ee_poses = robot.fk_many(frames)
    ee = ee_poses[:, :3, 3]
    sensed = problem.planning.sensed
    units = LabelUnits.of(T, guidance)
    spans = [units.segments(k) for k in range(len(units))]
    obstacles = [
        {
            "name": ob.name,
            "sensed": bool(ob.sensed),
            "lines": [_round(p) for p in obstacle_lines(ob)],
            "faces": [_round(p) for p in obstacle_faces(ob)],
        }
        for ob in problem.scene.obstacles
    ]
    arm = arm_spheres(robot)
    points = np.vstack(
        [ee, centers[:, arm].reshape(-1, 3)]  # framed on the arm and the scene, not the whole robot
        + [np.vstack(obstacle_lines(ob)) for ob in problem.scene.obstacles]
    )
    axes = guidance.positions + 0.06 * guidance.poses[:, :3, 0] if guidance is not None else np.zeros((0, 3))
    return (
        {
            "title": title,
            "segments": T,
            "framesPerSegment": n,
            "units": units.of_segment.tolist(),  # 0-based unit of each trajectory segment; shown as k + 1
            "unitKind": units.kind,
            "labels": None if critique is None else units.labels(critique.segment_labels).tolist(),  # per unit
            "accepted": None if critique is None else bool(critique.accepted),
            "anchors": [_round(path_midpoint(ee[first * n : (last + 1) * n + 1])) for first, last in spans],
            "radii": _round(robot.sphere_radii),
            "arm": arm.tolist(),
            "spheres": _round(centers, 3),
            "ee": _round(ee),
            "obstacles": obstacles,
            "voxels": _round(np.asarray(sensed.occupied, dtype=float).reshape(-1, 3), 3),
            "resolution": float(sensed.resolution),
            "guidance": [] if guidance is None else _round(guidance.positions),
            "axes": _round(axes),
            "bounds": [_round(points.min(axis=0)), _round(points.max(axis=0))],
            "safeDistance": float(problem.planning.safe_distance),
        }
        | (mesh_data(robot, frames, arm) if meshes else {})
    )


def _asset(name: str) -> str:
    return files("blind_cli.viz").joinpath(name).read_text(encoding="utf-8")


def page(data: dict | None, api: str | None = None, title: str = "") -> str:
    """The viewer's HTML with its CSS and script inline: ``data`` drawn offline, or (``api``, the
    critic's base URL) fetched from the browser critic."""
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")  # safe inside <script>
    out = _asset("viewer.html")
    for key, value in (
        ("__TITLE__", _html.escape(title or (data or {}).get("title") or "blind trajectory")),
        ("__CSS__", _asset("viewer.css")),
        ("__JS__", _asset("viewer.js").replace("</", "<\\/")),
        ("__API__", json.dumps(api)),
        ("__DATA__", payload),
    ):  # the data last: it holds any text
        out = out.replace(key, value, 1)
    return out


def write_trajectory_html(
    path,
    problem: Problem,
    trajectory: np.ndarray,
    guidance: Guidance | None = None,
    critique: Critique | None = None,
    title: str = "",
    frames_per_segment: int = 6,
    extra: dict | None = None,
    meshes: bool = True,
) -> Path:
    """Write the self-contained viewer of ``trajectory`` to ``path`` (HTML) and return the path.
    ``extra``: more for the page (a person critic's ``facts``, ``notes``, ``columns``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = view_data(problem, trajectory, guidance, critique, frames_per_segment, title, meshes) | (extra or {})
    path.write_text(page(data), encoding="utf-8")
    return path
