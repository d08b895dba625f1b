"""``blind plan``: one planning problem, one plan (guided when a roadmap is given), plan.json + plan.png."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer
from rich.console import Console

from blind_cli.app import app
from blind_cli.commands.options import output_directory, preset_option, seed_option

console = Console()


def plan_record(problem, result, guidance, seed: int, planner: str, scenario: str, timed=None) -> dict:
    """The ``plan.json`` of ``blind plan``; ``timed``: the record of the timed trajectory."""
    from blind_cli.record import guidance_record

    return {
        "scenario": scenario,
        "planner": planner,
        "seed": int(seed),
        "joint_names": list(problem.robot.joint_names),
        "waypoints": np.asarray(result.waypoints).tolist(),
        "guidance": guidance_record(guidance),
        "status": result.status,
        "valid_on_sensed_map": bool(result.valid_on_sensed_map),
        "iterations": int(result.iterations),
        "violations": {k: float(v) for k, v in result.violations.items()},
        "timings": {k: float(v) for k, v in result.timings.items()},
        **(timed or {}),
    }


@app.command()
def plan(
    scenario: str = typer.Argument(None, help="scenario file or bundled name (default: fetch_box)"),
    seed: int = seed_option(),
    planner: str = typer.Option(
        None, "--planner", "-p", help="trajopt, ompl, or any installed planner (default: the scenario's)"
    ),
    roadmap: Path = typer.Option(
        None, "--roadmap", "-r", help="task-model roadmap file: plan guided by its least-cost path"
    ),
    method: str = typer.Option(
        None,
        "--method",
        "-m",
        help="the method whose first query this is: its learner's initial costs pick the guidance, and the "
        "random streams are its episode's (default: blind with a roadmap, p-trajopt without)",
    ),
    preset: str = preset_option(),
    time_limit: float = typer.Option(
        None, "--time-limit", min=0.0, help="seconds the planner may take (default: no limit)"
    ),
    out: Path = typer.Option(Path("out/plan"), "--out", "-o", help="output directory"),
    export: Path = typer.Option(
        None,
        "--export",
        "-e",
        help="also write the timed trajectory: FILE.json (a trajectory_msgs/JointTrajectory) or FILE.csv",
    ),
) -> None:
    """Plan one problem on the sensed map and write plan.json and plan.png.

    The plan is query 1 of ``blind solve`` with the same scenario, seed, method and roadmap:
    the same guidance, the same random streams, the same waypoints."""
    from blind_cli.contracts import PlanResult, TimeBudget
    from blind_cli.errors import BlindError
    from blind_cli.loop import EpisodeStreams
    from blind_cli.methods import build_method, build_plugin
    from blind_cli.roadmap import Roadmap, connect, guidance_search
    from blind_cli.scenario import load_scenario, method_sections, resolve_scenario
    from blind_cli.timing import check_export, time_plan
    from blind_cli.viz.plan import plot_plan
    from blind_cli.world.problems import load_robot, sample_problem, test_seeds

    check_export(export)
    sc = load_scenario(resolve_scenario(scenario), preset)
    output_directory(out, create=False)
    method = method or ("blind" if roadmap is not None else "p-trajopt")
    m = build_method(sc, method)  # an unknown method names the scenario's
    if roadmap is not None and not m.uses_roadmap:
        raise BlindError(f"--method {method}: uses no roadmap, so --roadmap would not guide it")
    planner_section, _ = method_sections(sc, method)
    name = planner or planner_section.name
    if name == planner_section.name:
        the_planner = m.planner
    else:  # another plugin's options would not validate against this one's Options
        the_planner = build_plugin(sc, "planners", planner_section.model_copy(update={"name": name, "options": {}}))
    task_model = Roadmap.load(roadmap) if roadmap is not None else None
    robot = load_robot(sc)
    seed = test_seeds(sc, 1)[0] if seed is None else seed
    problem = sample_problem(sc, robot, seed)
    streams = EpisodeStreams.of(seed, method)  # blind solve's streams for episode (seed, method)

    guidance = None
    if task_model is not None:
        g = connect(task_model, problem.planning, sc.roadmap)
        costs = (
            m.learner.reset(g, streams.learner) if m.learner is not None else np.zeros(len(g.edges))
        )  # as loop.solve
        guidance = guidance_search(g, costs, problem.planning.waypoints)

    budget = TimeBudget(time_limit) if time_limit is not None else None
    result = the_planner.plan(problem.planning, guidance, streams.planner, budget=budget)
    timed, limits = time_plan(sc.timing, robot, result.waypoints, problem.planning.sensed)
    output_directory(out)
    record = plan_record(problem, result, guidance, seed, name, sc.name, timed.record(limits))
    (out / "plan.json").write_text(json.dumps(record, indent=1))
    if export is not None:
        timed.write(export)
    plot_plan(out / "plan.png", problem, result, guidance, name)

    how = f"guided by {len(guidance)} poses" if guidance is not None else "unguided"
    colour = {PlanResult.CONVERGED: "green", PlanResult.POSE_TOLERANCE: "yellow", PlanResult.CLEARANCE: "yellow"}.get(
        result.status, "red"
    )  # the last two are free on the map
    valid = "[green]free[/]" if result.valid_on_sensed_map else "[red]in collision[/]"
    t = result.timings
    console.print(f"[bold]{sc.name}[/] · seed {seed} · {name}, {how}")
    console.print(
        f"[{colour}]{result.status}[/] after {result.iterations} iterations · {valid} on the sensed map"
        f" · {t.get('total', 0.0) * 1e3:.0f} ms (qp {t.get('qp', 0.0) * 1e3:.0f}, collision"
        f" {t.get('collision', 0.0) * 1e3:.0f}, fk {t.get('fk', 0.0) * 1e3:.0f}, other {t.get('other', 0.0) * 1e3:.0f})"
    )
    worst = {k: v for k, v in result.violations.items() if v > 1e-4}  # above the constraint tolerance
    if worst:
        console.print("largest violations: " + ", ".join(f"{k} {v:.4g}" for k, v in worst.items()))
    console.print(
        f"timed ({timed.path}{': ' + timed.fallback if timed.fallback else ''}): {timed.duration:.2f} s,"
        f" {len(timed.time)} samples"
    )
    console.print(f"wrote {out / 'plan.json'} and {out / 'plan.png'}" + (f" and {export}" if export else ""))
