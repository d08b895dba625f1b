"""``blind build-roadmap``: demonstrations on training scenes → the task model G (paper Fig. 3a)."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console

from blind_cli.app import app
from blind_cli.commands.options import demos_option, output_directory, output_file, preset_option, seed_option

console = Console()


def companion(path: Path, suffix: str) -> Path:
    """``x.roadmap.npz`` → ``x.roadmap<suffix>`` (the summary JSON and the picture sit next to it)."""
    stem = path.name[: -len(".npz")] if path.name.endswith(".npz") else path.name
    return path.with_name(stem + suffix)


@app.command("build-roadmap")
def build_roadmap_command(
    scenario: str = typer.Argument(None, help="scenario file or bundled name (default: fetch_box)"),
    out: Path = typer.Option(None, "--out", "-o", help="roadmap file (default: out/<scenario>.roadmap.npz)"),
    demos: int = demos_option(),
    preset: str = preset_option(),
    seed: int = seed_option("first training seed (default: the scenario's seeds.train)"),
    jobs: int = typer.Option(1, "--jobs", "-j", min=1, max=256, help="worker processes planning demos in parallel"),
    plot: bool = typer.Option(True, "--plot/--no-plot", help="also draw the roadmap (PNG next to the file)"),
) -> None:
    """Plan demonstrations with OMPL on training scenes' sensed maps and build the task-model roadmap."""
    from blind_cli.demos import build_roadmap
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot

    sc = load_scenario(resolve_scenario(scenario), preset)
    n = demos if demos is not None else sc.roadmap.demos
    seed = sc.seeds.train if seed is None else seed
    out = output_file(out if out is not None else Path("out") / f"{sc.name}.roadmap.npz")
    robot = load_robot(sc)
    console.print(
        f"[bold]{sc.name}[/] · {n} demonstrations with OMPL {sc.roadmap.demo_planner} on sensed maps"
        f" · seeds from {seed} · {jobs} job{'s' if jobs > 1 else ''}"
    )
    roadmap, summary = build_roadmap(sc, robot, n, seed, jobs=jobs, progress=console)

    output_directory(out.parent)
    roadmap.save(out)
    summary_path = companion(out, ".summary.json")
    summary_path.write_text(json.dumps(summary, indent=1))
    console.print(
        f"roadmap: {out} · {summary['n_vertices']} vertices, {summary['n_edges']} edges from {summary['n_demos']} demos"
    )
    if plot:
        from blind_cli.viz.roadmap import plot_roadmap
        from blind_cli.world.scene import nominal_scene

        png = companion(out, ".png")
        plot_roadmap(
            png,
            roadmap,
            obstacles=nominal_scene(sc),
            title=f"{sc.name}: task model from {summary['n_demos']} demos ({summary['n_vertices']} vertices,"
            f" {summary['n_edges']} edges) over the nominal box",
        )
        console.print(f"picture: {png}")
    colour = "yellow" if summary["demos_colliding_with_truth"] else "green"
    from blind_cli.demos import short_roadmap

    if (short := short_roadmap(roadmap.metadata)) is not None:
        console.print(f"[bold yellow]warning: {short}[/]")
    if summary["vetted"]:
        console.print(
            f"vetted by the {sc.critic.name} critic: kept {summary['n_demos']} accepted of {summary['n_planned']} planned"
            f" ({summary['n_rejected']} rejected) · [{colour}]{summary['demos_colliding_with_truth']} kept demos hit the"
            f" true scene[/] · {summary['n_failed']} failed, {summary['n_retried']} retried"
        )
    else:
        console.print(
            f"[{colour}]{summary['demos_colliding_with_truth']} of {summary['n_demos']} demos hit the true scene[/]"
            f" (kept: the sensor did not see it) · {summary['n_failed']} failed, {summary['n_retried']} retried"
        )
    console.print(
        f"{summary['seconds']:.1f} s · median OMPL solve {summary['median_solve_seconds'] * 1e3:.0f} ms per demo"
        f" · {summary['collision_check_share']:.0%} of OMPL planning time in collision checks · summary: {summary_path}"
    )
