"""``blind solve``: Algorithm 1 on one new problem, with an oracle or a person as the critic."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer
from rich.console import Console

from blind_cli.app import app
from blind_cli.commands.options import demos_option, max_queries_option, output_directory, preset_option, seed_option
from blind_cli.errors import BlindError
from blind_cli.scenario import load_scenario, resolve_scenario, with_demos

NOT_ACCEPTED = 1  # exit status of a run in which the critic accepted no trajectory

console = Console(stderr=False)


def _labels(q) -> str:
    """One mark per labelled unit, numbered as the critic's table and pictures (+ good, - bad)."""
    from blind_cli.contracts import LabelUnits, number_spans

    units = LabelUnits.of(len(q.critique.segment_labels), q.guidance)
    good = units.labels(q.critique.segment_labels)
    marks = "".join("[green]+[/]" if ok else "[red]-[/]" for ok in good)
    return marks if good.all() else f"{marks} (bad {number_spans(np.flatnonzero(~good) + 1)} of {len(units)})"


@app.command()
def solve(
    scenario: str = typer.Argument(None, help="scenario file or bundled name (default: fetch_box)"),
    method: str = typer.Option(
        "blind", "--method", "-m", help="p-trajopt, r-blind, p-blind, blind, or one the scenario defines"
    ),
    critic: str = typer.Option(
        None,
        "--critic",
        "-c",
        help="oracle, terminal (a prompt), web (a local page), or any installed critic (default: the scenario's)",
    ),
    seed: int = seed_option(),
    roadmap: Path = typer.Option(
        None, "--roadmap", "-r", help="task-model roadmap file (default: build and cache one)"
    ),
    out: Path = typer.Option(Path("out/solve"), "--out", "-o", help="output directory"),
    max_queries: int = max_queries_option(),
    demos: int = demos_option(),
    preset: str = preset_option(),
    participant: str = typer.Option(
        None, "--participant", help="a person critic: who answers (recorded in episode.json)"
    ),
    export: Path = typer.Option(
        None,
        "--export",
        "-e",
        help="also write the accepted trajectory, timed: FILE.json (a trajectory_msgs/JointTrajectory) or FILE.csv",
    ),
) -> None:
    """Run BLIND (Algorithm 1) on one problem: guidance, guided TrajOpt, critique, learning.

    Exit status: 0 if the critic accepted a trajectory, 1 if it accepted none in --max-queries, 2 on bad input.
    """
    from blind_cli.loop import Episode, EpisodeStreams, solve as run_algorithm_1
    from blind_cli.methods import build_critic, build_method, needs_person
    from blind_cli.record import episode_record
    from blind_cli.roadmap import Roadmap
    from blind_cli.roadmap_cache import cached_roadmap
    from blind_cli.timing import check_export, time_plan
    from blind_cli.viz.critique import plot_critique
    from blind_cli.world.problems import load_robot, sample_problem, test_seeds

    check_export(export)
    path = resolve_scenario(scenario)
    sc = with_demos(load_scenario(path, preset), demos)
    output_directory(out, create=False)
    m = build_method(sc, method)
    person = needs_person(critic or sc.critic.name)
    if participant is not None and not person:
        raise BlindError(
            f"--participant: critic {critic or sc.critic.name!r} is not a person (use --critic terminal or web)"
        )
    judge = build_critic(
        sc,
        critic,
        ({"output_dir": str(out)} | ({"participant": participant} if participant else {})) if person else None,
    )
    robot = load_robot(sc)
    seed = test_seeds(sc, 1)[0] if seed is None else seed
    max_q = sc.benchmark.max_queries if max_queries is None else max_queries

    task_model = None
    if m.uses_roadmap:
        task_model = Roadmap.load(roadmap) if roadmap is not None else cached_roadmap(sc, robot, console)

    problem = sample_problem(sc, robot, seed)
    output_directory(out)
    console.print(f"[bold]{sc.name}[/] · method [bold]{method}[/] · critic {critic or sc.critic.name} · seed {seed}")

    answered = []

    def write(episode, finished: bool, timed: dict | None = None) -> None:
        record = episode_record(episode, problem, sc.name, timed) | {"finished": finished}
        tmp = out / "episode.json.tmp"
        tmp.write_text(json.dumps(record, indent=1))
        tmp.replace(out / "episode.json")  # never half a file

    def show(q):
        g = "-" if q.guidance is None else str(len(q.guidance))
        verdict = "[green]accepted[/]" if q.critique.accepted else "[red]rejected[/]"
        console.print(
            f"query {q.index}: guidance {g} poses · plan {q.plan.status} in {q.timings['plan']:.2f} s"
            f" · {verdict} {_labels(q)} · learner {q.timings['learner']:.2f} s"
        )
        answered.append(q)  # a session stopped later keeps every answer given so far
        write(Episode(method, seed, bool(q.critique.accepted), list(answered)), finished=False)
        if not person:  # a person critic writes its own pictures, while the person waits less
            plot_critique(out / f"query_{q.index:02d}.png", problem, q.plan.waypoints, q.guidance, q.critique)

    streams = EpisodeStreams.of(seed, method)  # the same streams as benchmark episode (seed, method)
    try:
        episode = run_algorithm_1(
            problem,
            m.planner,
            judge,
            max_q,
            streams,
            roadmap=task_model,
            learner=m.learner,
            roadmap_spec=sc.roadmap,
            method=method,
            on_query=show,
            second_look=sc.critic.second_look,
        )
    finally:
        if hasattr(judge, "close"):  # the browser critic: tell the page, stop serving
            judge.close()
    timed = None
    if episode.success:  # only what the critic accepted is ever executed
        timed, limits = time_plan(sc.timing, robot, episode.final_trajectory, problem.planning.sensed)
    write(episode, finished=True, timed=timed.record(limits) if timed is not None else None)
    if timed is not None:
        console.print(
            f"timed ({timed.path}{': ' + timed.fallback if timed.fallback else ''}): {timed.duration:.2f} s,"
            f" {len(timed.time)} samples" + (f" · wrote {export}" if export else "")
        )
        if export is not None:
            timed.write(export)
    elif export is not None:
        console.print(f"[red]nothing accepted: {export} not written[/]")
    outcome = "[green]success[/]" if episode.success else f"[red]no accepted trajectory in {max_q} queries[/]"
    console.print(
        f"{outcome} after {len(episode.queries)} quer{'y' if len(episode.queries) == 1 else 'ies'}"
        f" · {episode.timings['total']:.1f} s · wrote {out / 'episode.json'} and {len(episode.queries)} picture(s)"
    )
    if not episode.success:
        raise typer.Exit(NOT_ACCEPTED)
