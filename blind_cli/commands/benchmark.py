"""``blind benchmark`` and ``blind report``: the paper's Table I and Fig. 4 (Sec. IV)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from blind_cli.app import app
from blind_cli.commands.options import demos_option, field_range, max_queries_option, output_directory, preset_option
from blind_cli.scenario import SEED_MAX, BenchmarkSpec
from blind_cli.session import DEFAULT_CARRY

console = Console()


@app.command()
def benchmark(
    scenario: str = typer.Argument(None, help="scenario file or bundled name (default: fetch_box)"),
    methods: str = typer.Option(
        "all", "--methods", "-m", help="all (the scenario's benchmark.methods) or a comma-separated list"
    ),
    problems: int = typer.Option(
        None,
        "--problems",
        "-n",
        **field_range(BenchmarkSpec, "problems"),
        help="test problems (default: scenario benchmark.problems)",
    ),
    seed: int = typer.Option(
        0, "--seed", "-s", min=0, max=SEED_MAX, help="skip this many test seeds (a different window of test problems)"
    ),
    max_queries: int = max_queries_option(),
    demos: int = demos_option(short=False),
    preset: str = preset_option(),
    jobs: int = typer.Option(None, "--jobs", "-j", min=1, max=256, help="parallel episodes (default: all CPUs)"),
    executor: str = typer.Option("process", "--executor", "-e", help="process (a local process pool) or ray"),
    address: str = typer.Option(
        None, "--address", help="ray: address of an existing cluster (default: start a local one)"
    ),
    critic: str = typer.Option(None, "--critic", "-c", help="an automatic critic (default: the scenario's, oracle)"),
    critic_options: str = typer.Option(
        None,
        "--critic-options",
        help="the critic's options as a YAML mapping, laid "
        "over the scenario's, e.g. '{flip_probability: 0.1}' (the roadmap stays the "
        "scenario's)",
    ),
    second_look: bool = typer.Option(
        False,
        "--second-look",
        help="ask the critic again where an answer decides: the edges it called bad, and a whole motion it "
        "accepted (critic.second_look)",
    ),
    roadmap: Path = typer.Option(
        None,
        "--roadmap",
        "-r",
        help="task-model roadmap for every method (default: build once into the output directory)",
    ),
    output: Path = typer.Option(
        None,
        "--output",
        "-o",
        help="results directory (default: out/benchmark/<scenario>, "
        "<scenario>-paper with --preset paper, out/session/<scenario> with --session)",
    ),
    session: bool = typer.Option(
        False,
        "--session",
        help="lifelong: each method runs the problems in order, its "
        "learner keeping what earlier problems taught; the learning curve",
    ),
    carry: str = typer.Option(
        DEFAULT_CARRY,
        "--carry",
        help="with --session: evidence (the labels, for learners that "
        "recall them), prior=W (an edge prior in every base cost), "
        "risk=W (experimental: a prior learned per kind of edge), "
        "phantom=T (the cells earlier critiques blame T or more join the planner's map), "
        "comma-separated, or none",
    ),
) -> None:
    """Every method on the same test problems and roadmap; results in DIR/results.sqlite.

    Re-running the same command resumes: finished episodes are skipped, crashed ones retried.
    With --session, a session resumes after its last finished problem.
    """
    from blind_cli.benchmark.runner import check_executor, plan_benchmark, run_benchmark
    from blind_cli.scenario import resolve_scenario

    check_executor(executor)
    if output is not None:
        output_directory(output, "--output", create=False)
    path = resolve_scenario(scenario)
    if session and output is None:
        from blind_cli.scenario import load_scenario

        output = Path("out/session") / load_scenario(path, preset).name
    run = plan_benchmark(
        path,
        methods,
        problems,
        seed,
        max_queries,
        critic,
        roadmap,
        output,
        console=console,
        demos=demos,
        preset=preset,
        critic_options=yaml_mapping(critic_options, "--critic-options"),
        second_look=second_look,
    )
    if session:
        from blind_cli.benchmark.session import run_session_benchmark

        run_session_benchmark(run, jobs=jobs, executor=executor, address=address, console=console, carry=carry)
        return
    run_benchmark(run, jobs=jobs, executor=executor, address=address, console=console)  # Ctrl-C: exit 130 (cli.main)


def yaml_mapping(text: str | None, option: str) -> dict | None:
    """A command-line YAML mapping ('{a: 1, b: x}'); anything else is one line naming the option."""
    import yaml

    from blind_cli.errors import BlindError

    if text is None:
        return None
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BlindError(
            f"{option}: not YAML ({str(exc).splitlines()[0]}); expected a mapping like '{{flip_probability: 0.1}}'"
        ) from None
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise BlindError(f"{option}: expected a mapping like '{{flip_probability: 0.1}}', got {text!r}")
    return value


@app.command()
def report(
    directory: Path = typer.Argument(
        ...,
        help="a benchmark results directory (or its results.sqlite), or "
        "a folder of `blind solve` runs (episode.json) with a person as critic",
    ),
) -> None:
    """Table I, summary.json, episodes.csv and queries.png (Fig. 4) from a results store, at any time;
    for `blind solve` runs, the person's answers: time per query, agreement with the true scene."""
    from blind_cli.benchmark.report import write_report
    from blind_cli.benchmark.store import DB_NAME, ResultsStore

    if not (directory.suffix == ".sqlite" or (directory / DB_NAME).exists()):
        from blind_cli.study import episode_files, write_study_report

        if episode_files(directory):
            write_study_report(directory, console=console)
            return
    with ResultsStore.open(directory) as store:
        if store.get_meta("session") is None:
            write_report(store, store.path.parent, console=console)
            return
        from blind_cli.benchmark.session import write_learning_curve
        from blind_cli.errors import BlindError

        try:  # Table I of what the store holds; a session still running has journalled more
            write_report(store, store.path.parent, console=console)
        except BlindError as exc:
            console.print(f"[yellow]{exc}[/]")
        write_learning_curve(store, store.path.parent, console=console)
