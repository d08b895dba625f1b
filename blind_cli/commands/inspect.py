"""``blind inspect``: one problem's world — what is there, what the camera saw, start and goal."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from blind_cli.app import app
from blind_cli.commands.options import output_directory, seed_option

console = Console()

SURFACE_SAMPLES = 20000  # points spread over the true surfaces to measure what was seen


def seen_fractions(problem, rng: np.random.Generator) -> tuple[np.ndarray, float, float]:
    """Fraction of each true obstacle's surface lying in an occupied voxel, and the area-weighted
    fractions over the sensed obstacles and over all of them."""
    scene, sensed = problem.scene, problem.planning.sensed
    pts, owner = scene.surface_points(SURFACE_SAMPLES, rng)
    seen = sensed.is_occupied(pts)
    per = np.array([seen[owner == i].mean() if np.any(owner == i) else 0.0 for i in range(len(scene.obstacles))])
    flag = np.array([scene.obstacles[i].sensed for i in owner], dtype=bool)
    return per, float(seen[flag].mean()) if flag.any() else 0.0, float(seen.mean())


def plot_inspect(path: Path, scenario, problem) -> Path:
    """True scene (wireframes), sensed voxels, robot at start and goal, camera frustum: two views."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from blind_cli.viz.scene import (
        SENSED,
        UNSEEN,
        VOXEL,
        draw_boxes_wireframe,
        draw_frustum,
        draw_robot_spheres,
        draw_voxels,
        set_equal_axes,
    )

    robot, sensed, scene = problem.robot, problem.planning.sensed, problem.scene
    fig = plt.figure(figsize=(13, 6.2), dpi=110)
    corners = np.concatenate(
        [np.array(o.pose[:3, 3])[None] for o in scene.obstacles]
        + [
            robot.sphere_centers(np.stack([problem.start, problem.goal])).reshape(-1, 3),
            sensed.camera_pose[None, :3, 3],
        ]
    )
    # spheres that do not move between start and goal (base, head) are drawn once, in grey
    C = robot.sphere_centers(np.stack([problem.start, problem.goal]))
    moving = np.linalg.norm(C[0] - C[1], axis=1) > 1e-6
    for k, (elev, azim, title) in enumerate(((20, 150, "from behind, on the robot's left"), (89, -90, "from above"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        draw_boxes_wireframe(ax, scene.obstacles, lw=1.0)
        draw_voxels(ax, sensed.occupied, sensed.resolution)
        draw_robot_spheres(ax, robot, problem.start, color="0.6", alpha=0.12, only=~moving)
        draw_robot_spheres(ax, robot, problem.start, color="#1f77b4", alpha=0.2, only=moving)
        draw_robot_spheres(ax, robot, problem.goal, color="#2ca02c", alpha=0.2, only=moving)
        if scenario.sensor.type == "camera":
            draw_frustum(ax, sensed.camera_pose, scenario.sensor, depth=0.9)
        for q, c, m in ((problem.start, "#1f77b4", "o"), (problem.goal, "#2ca02c", "*")):
            p = robot.fk(q)[:3, 3]
            ax.scatter(*p, s=80, c=c, marker=m, edgecolors="k", depthshade=False, zorder=10)
        set_equal_axes(ax, corners, pad=0.15)
        ax.view_init(elev=elev, azim=azim)
        if elev > 80:  # the top view: z only clutters
            ax.set_zticks([])
            ax.set_zlabel("")
        ax.set_title(title, fontsize=9)
    handles = [
        Line2D([], [], color=SENSED, label="true obstacle, camera sees it"),
        Line2D([], [], color=UNSEEN, label="true obstacle, invisible to the camera"),
        Line2D([], [], color=VOXEL, marker="s", ls="", label="occupied voxels (what the planner knows)"),
        Line2D([], [], color="#1f77b4", marker="o", ls="", label="robot at start"),
        Line2D([], [], color="#2ca02c", marker="*", ls="", label="robot at goal"),
        Line2D([], [], color="#17becf", label="camera frustum (to 0.9 m)"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle(
        f"{scenario.name} · problem {problem.planning.seed}: {len(sensed.occupied)} occupied voxels, "
        f"{len(sensed.boxes)} boxes, {sensed.n_known} known cells",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def _xyz(p) -> str:
    return "(" + ", ".join(f"{v:+.3f}" for v in p) + ")"


@app.command()
def inspect(
    scenario: str = typer.Argument(None, help="scenario file or bundled name (default: fetch_box)"),
    seed: int = seed_option(),
    out: Path = typer.Option(Path("out/inspect"), "--out", "-o", help="output directory for inspect.png"),
    roadmap: Path = typer.Option(
        None,
        "--roadmap",
        "-r",
        help="also draw this task-model roadmap connected to the problem, with its first guidance",
    ),
) -> None:
    """Show one problem's world: true scene, sensed map, start and goal; write inspect.png."""
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot, sample_problem, test_seeds
    from blind_cli.world.sensor import sense

    sc = load_scenario(resolve_scenario(scenario))
    output_directory(out, create=False)
    t0 = time.perf_counter()
    robot = load_robot(sc)
    t_robot = time.perf_counter() - t0
    seed = test_seeds(sc, 1)[0] if seed is None else seed
    t0 = time.perf_counter()
    problem = sample_problem(sc, robot, seed)
    t_problem = time.perf_counter() - t0
    sensed, scene = problem.planning.sensed, problem.scene
    t0 = time.perf_counter()
    if sc.sensor.type == "camera":
        sense(sc, sensed.camera_pose, scene)  # once more, alone, to time the sensor
    t_sense = time.perf_counter() - t0
    per, seen_sensed, seen_all = seen_fractions(problem, np.random.default_rng(seed))

    obstacles = Table("obstacle", "type", "size (m)", "centre (m)", "camera", "surface seen", title="true scene")
    for ob, f in zip(scene.obstacles, per):
        obstacles.add_row(
            ob.name,
            ob.type,
            " × ".join(f"{s:g}" for s in ob.size),
            _xyz(ob.pose[:3, 3]),
            "[green]sees[/]" if ob.sensed else "[magenta]blind[/]",
            f"{100 * f:.0f} %",
        )
    console.print(obstacles)

    summary = Table("", "", title=f"{sc.name} · problem {seed}", show_header=False)
    dx, dy = scene.offset(sc.variation.pivot)
    summary.add_row("scene offset (x, y)", f"{dx:+.3f}, {dy:+.3f} m (variation.x, variation.y)")
    summary.add_row(
        "scene yaw", f"{np.rad2deg(scene.yaw):+.1f}° about the pivot {_xyz(sc.variation.pivot)} (variation.yaw_deg)"
    )
    summary.add_row("camera at", _xyz(sensed.camera_pose[:3, 3]))
    rays = (
        f" of {sc.sensor.width * sc.sensor.height} rays" if sc.sensor.type == "camera" else f" ({sc.sensor.type} data)"
    )
    summary.add_row("depth readings", f"{len(sensed.hits)}{rays}")
    summary.add_row("occupied voxels", f"{len(sensed.occupied)} (resolution {sensed.resolution:g} m)")
    summary.add_row("merged boxes", str(len(sensed.boxes)))
    summary.add_row("known cells", f"{sensed.n_known} ({sensed.n_free} free, {sensed.n_occupied} occupied)")
    summary.add_row("surface seen: sensed obstacles", f"{100 * seen_sensed:.1f} %")
    summary.add_row("surface seen: all obstacles", f"{100 * seen_all:.1f} %")
    summary.add_row("start end effector", _xyz(robot.fk(problem.start)[:3, 3]))
    summary.add_row("goal end effector", _xyz(robot.fk(problem.goal)[:3, 3]))
    summary.add_row("time: load robot", f"{t_robot * 1e3:.0f} ms")
    summary.add_row("time: sample problem", f"{t_problem * 1e3:.0f} ms (scene, IK, sensing)")
    summary.add_row("time: sensing alone", f"{t_sense * 1e3:.0f} ms")
    console.print(summary)

    png = plot_inspect(out / "inspect.png", sc, problem)
    console.print(f"wrote {png}")
    if roadmap is not None:
        from blind_cli.roadmap import Roadmap, base_costs, connect, guidance_search
        from blind_cli.viz.roadmap import plot_roadmap

        g = connect(Roadmap.load(roadmap), problem.planning, sc.roadmap)
        guidance = guidance_search(g, base_costs(g), problem.planning.waypoints)
        png = plot_roadmap(
            out / "roadmap.png",
            g,
            guidance=guidance,
            obstacles=scene,
            title=f"{sc.name} · problem {seed}: task model ({g.n_vertices} vertices, {g.n_edges} edges)"
            f" and the first guidance ({len(guidance)} poses)",
        )
        console.print(f"wrote {png}")
