"""``blind import-scene`` and ``blind plan-benchmark``: MoveIt / MotionBenchMaker problems in."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from blind_cli.app import app


def _console() -> Console:
    import sys

    return Console() if sys.stdout.isatty() else Console(width=160)  # piped: wide tables, not wrapped


console = _console()


@app.command("import-scene")
def import_scene(
    scene: Path = typer.Argument(..., help="a MoveIt PlanningScene YAML file (e.g. MotionBenchMaker's sceneNNNN.yaml)"),
    request: Path = typer.Option(
        None, "--request", "-r", help="a MotionPlanRequest YAML file: its start state and joint goal"
    ),
    output: Path = typer.Option(..., "--output", "-o", help="the scenario YAML file to write"),
    name: str = typer.Option(None, "--name", help="scenario name (default: the scene file's name)"),
    robot: str = typer.Option(None, "--robot", help="robot plugin (default: the scene's robot_model_name)"),
    hidden: str = typer.Option("", "--hidden", help="comma-separated object ids the camera cannot see (sensed: false)"),
    mesh_boxes: bool = typer.Option(
        False, "--mesh-boxes", help="replace each mesh (and cone) by its bounding box, and say so"
    ),
    template: str = typer.Option(
        "fetch_box", "--template", help="without --request: the scenario whose start and goal regions to use"
    ),
) -> None:
    """A blind scenario from a MoveIt planning scene (and request): the TRUE scene, start and goal."""
    import yaml

    from blind_cli.errors import BlindError
    from blind_cli.scenario import load_scenario, resolve_scenario, scenario_errors
    from blind_cli.world.imported import scenario_data

    base = load_scenario(resolve_scenario(template)) if request is None else None
    data, notes = scenario_data(
        scene,
        request,
        hidden=[h.strip() for h in hidden.split(",")],
        mesh_boxes=mesh_boxes,
        template=base,
        name=name,
        robot=robot,
    )
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(f"# {data['description']}\n" + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    _, errors = scenario_errors(output)
    if errors:  # our own output must be a valid scenario
        raise BlindError(f"{output}: the imported scenario does not validate: {errors[0]}")
    for line in notes:
        console.print(f"note: {line}")
    console.print(f"wrote {output}: {len(data['scene']['objects'])} obstacles, robot {data['robot']['name']}")


@app.command("plan-benchmark")
def plan_benchmark(
    problems: Path = typer.Argument(
        ..., help="a folder of MoveIt problems (sceneNNNN.yaml + requestNNNN.yaml), or of such folders"
    ),
    planners: str = typer.Option("ompl,trajopt", "--planners", "-p", help="comma-separated planner plugins"),
    timeout: float = typer.Option(
        None,
        "--timeout",
        "-t",
        help="seconds per plan: a planner with a time limit gets it; a plan that takes longer counts as a timeout",
    ),
    jobs: int = typer.Option(None, "--jobs", "-j", min=1, help="parallel plans (default: all CPUs)"),
    waypoints: int = typer.Option(21, "--waypoints", "-w", min=3, help="waypoints of every trajectory (T + 1)"),
    safe_distance: float = typer.Option(
        0.02, "--safe-distance", min=0.0, help="d_s of eq. (1d) (m), TrajOpt's clearance"
    ),
    settings: list[str] = typer.Option(None, "--set", help="a planner option, PLANNER.OPTION=VALUE (repeatable)"),
    sets: str = typer.Option(None, "--sets", help="comma-separated problem sets to run (e.g. box,table_pick)"),
    limit: int = typer.Option(None, "--problems", "-n", min=1, help="the first N problems of each set"),
    mesh_boxes: bool = typer.Option(False, "--mesh-boxes", help="replace meshes (and cones) by their bounding boxes"),
    robot_urdf: Path = typer.Option(
        None,
        "--robot-urdf",
        help="plan with this model of the problems' robot (e.g. MotionBenchMaker's spherized Fetch) instead of ours",
    ),
    robot_srdf: Path = typer.Option(None, "--robot-srdf", help="the SRDF of --robot-urdf (its disabled self pairs)"),
    output: Path = typer.Option(..., "--output", "-o", help="results directory (resumable: rerun to continue)"),
) -> None:
    """Each planner on each problem, told the whole scene; every success re-checked with coal on the true scene.

    One row per (problem, planner) in DIR/results.sqlite (Planner Arena tables too); summary.md,
    summary.json and plans.csv. Re-running the same command resumes.
    """
    from blind_cli.benchmark import planning

    bench = planning.prepare(
        problems,
        planners,
        output,
        timeout=timeout,
        waypoints=waypoints,
        safe_distance=safe_distance,
        settings=settings,
        sets=[s.strip() for s in sets.split(",") if s.strip()] if sets else None,
        limit=limit,
        mesh_boxes=mesh_boxes,
        robot_urdf=robot_urdf,
        robot_srdf=robot_srdf,
    )
    try:
        planning.run(bench, jobs=jobs, console=console)
    except KeyboardInterrupt:
        raise SystemExit(130) from None
