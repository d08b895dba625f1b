"""The paper's experiment (Sec. IV): every method on the same test problems and the same roadmap.

:func:`plan_benchmark` resolves a ``blind benchmark`` command against its scenario (methods, test
seeds, the shared roadmap, each method's configuration hash, :mod:`.config`); :func:`run_benchmark`
runs every episode not yet stored (:mod:`.worker` on an :mod:`.executors` executor). Only the parent
writes the results store (:mod:`.store`), one transaction per finished episode, as soon as it
arrives. Re-running the same command skips the episodes already stored; episodes that crashed are
retried.

The names the executors, worker and configuration modules held when they were one module are
still importable from here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from blind_cli.benchmark.config import base_config, config_hash, digest, npz_digest
from blind_cli.benchmark.executors import WORKER_ENV, WorkerDied, check_executor, execute, run_process_pool, run_ray  # noqa: F401
from blind_cli.benchmark.progress import ProgressBar
from blind_cli.benchmark.worker import EpisodeJob, error_message, error_row, peak_memory_mb, run_episode  # noqa: F401
from blind_cli.errors import BlindError
from blind_cli.loop import EpisodeStreams, stable_hash  # noqa: F401  (re-exported: the episode streams)
from blind_cli.methods import needs_person
from blind_cli.scenario import Scenario


def merged_run(previous: dict | None, current: dict) -> dict:
    """What the report shows after ``current``: on the same problems, cap and critic, the methods of
    ``previous`` and ``current`` together (``-m blind+`` after ``--methods all`` adds a row; a
    method run again shows its newest configuration); anything else replaces ``previous``."""
    if previous is None or any(previous.get(k) != current[k] for k in ("seeds", "max_queries", "critic")):
        return current
    methods = [m for m in previous["methods"] if m not in current["methods"]] + list(current["methods"])
    return {**current, "methods": methods, "configs": {**previous["configs"], **current["configs"]}}


@dataclass
class BenchmarkRun:
    """What one ``blind benchmark`` command runs: the same problems and roadmap for every method."""

    scenario: Scenario
    scenario_path: Path
    directory: Path
    methods: list[str]
    seeds: list[int]
    max_queries: int
    critic: str
    roadmap_path: Path | None
    configs: dict[str, str]  # method -> config hash
    critic_options: dict | None = None  # ``--critic-options``, laid over the scenario's

    @property
    def label(self) -> str:
        """The critic as the store and the report name it: ``noisy-oracle {flip_probability: 0.1}``."""
        if not self.critic_options:
            return self.critic
        return f"{self.critic} {{{', '.join(f'{k}: {v}' for k, v in sorted(self.critic_options.items()))}}}"

    def jobs(self) -> list[EpisodeJob]:
        """Problem-major, so an interrupted run leaves every method with about as many problems."""
        rm = None if self.roadmap_path is None else str(self.roadmap_path)
        return [
            EpisodeJob(
                self.scenario,
                rm if self.scenario.methods[m].roadmap else None,
                m,
                s,
                self.max_queries,
                self.critic,
                self.critic_options or None,
            )
            for s in self.seeds
            for m in self.methods
        ]


def prepare_roadmap(scenario, directory: Path, given: Path | None, console=None) -> Path:
    """The roadmap every method shares: ``given``, or ``directory/roadmap.npz`` built once and reused.

    The saved roadmap is rebuilt only when the settings it depends on changed
    (:func:`blind_cli.roadmap_cache.roadmap_key`, kept beside it in ``roadmap.json``).
    """
    from blind_cli.roadmap import Roadmap
    from blind_cli.roadmap_cache import cached_roadmap, roadmap_key
    from blind_cli.world.problems import load_robot

    if given is not None:
        roadmap = Roadmap.load(given)
        robot = load_robot(scenario)
        if list(roadmap.joint_names) != list(robot.joint_names):
            raise BlindError(
                f"--roadmap {given}: built for joints {', '.join(roadmap.joint_names)}; "
                f"scenario {scenario.name} plans {', '.join(robot.joint_names)}"
            )
        return Path(given).resolve()
    path, info = directory / "roadmap.npz", directory / "roadmap.json"
    key = roadmap_key(scenario)
    if path.exists() and info.exists():
        try:
            if json.loads(info.read_text()).get("key") == key:
                return path.resolve()
        except (OSError, ValueError):
            pass
        if console is not None:
            console.print(f"[yellow]{path}: built from other settings; rebuilding[/]")
    roadmap = cached_roadmap(scenario, load_robot(scenario), console)
    roadmap.save(path)
    info.write_text(
        json.dumps({"key": key, "scenario": scenario.name, "metadata": roadmap.metadata}, indent=1, default=str) + "\n"
    )
    return path.resolve()


def plan_benchmark(
    scenario_path: Path,
    methods: str = "all",
    problems: int | None = None,
    seed: int = 0,
    max_queries: int | None = None,
    critic: str | None = None,
    roadmap: Path | None = None,
    output: Path | None = None,
    console=None,
    demos: int | None = None,
    preset: str | None = None,
    critic_options: dict | None = None,
    second_look: bool = False,
) -> BenchmarkRun:
    """Resolve the command's options against the scenario (read under ``preset`` when given); build
    (or reuse) the shared roadmap (of ``demos`` demonstrations when given, else the scenario's
    ``roadmap.demos``). ``critic`` and ``critic_options`` judge the episodes only: the roadmap's
    demonstrations are vetted by the scenario's own critic, so every critic is benchmarked on the
    same roadmap. ``second_look`` (``--second-look``) turns on the scenario's ``critic.second_look``."""
    from blind_cli import registry
    from blind_cli.benchmark.store import ResultsStore
    from blind_cli.methods import build_critic, critic_spec, expand_methods, resolved_options
    from blind_cli.presets import DEFAULT_PRESET
    from blind_cli.scenario import load_scenario, with_demos
    from blind_cli.world.problems import test_seeds

    scenario = with_demos(load_scenario(scenario_path, preset), demos)
    if second_look:
        scenario = scenario.model_copy(update={"critic": scenario.critic.model_copy(update={"second_look": True})})
    names = expand_methods(scenario, methods)
    if not names:
        raise BlindError("--methods: no method given")
    n = problems or scenario.benchmark.problems
    cap = max_queries or scenario.benchmark.max_queries
    critic = critic or scenario.critic.name
    registry.get("critics", critic)  # an unknown name fails here, listing the available ones
    critic_options = dict(critic_options or {})
    build_critic(scenario, critic, critic_options)  # a bad option fails here, in one line
    if needs_person(critic):
        raise BlindError(
            f"--critic {critic} asks a person; a benchmark needs an automatic critic "
            f"(e.g. oracle); use `blind solve --critic {critic}` for one problem"
        )
    if seed < 0:
        raise BlindError(f"--seed: must be >= 0, got {seed}")
    seeds = [int(s) for s in test_seeds(scenario, seed + n)[seed:]]  # --seed shifts the window of test seeds
    default_dir = scenario.name + ("" if scenario.preset == DEFAULT_PRESET else f"-{scenario.preset}")
    directory = Path(output) if output is not None else Path("out/benchmark") / default_dir
    ResultsStore.create(directory, scenario.name).close()  # a foreign or other-scenario store fails before any work
    needs_roadmap = any(scenario.methods[m].roadmap for m in names)
    roadmap_path = prepare_roadmap(scenario, directory, roadmap, console) if needs_roadmap else None
    roadmap_digest = npz_digest(roadmap_path) if roadmap_path is not None else None
    base = base_config(scenario, cap, critic, critic_spec(scenario, critic, critic_options))
    configs = {
        m: config_hash(base, resolved_options(scenario, m), roadmap_digest if scenario.methods[m].roadmap else None)
        for m in names
    }
    return BenchmarkRun(
        scenario,
        Path(scenario_path).resolve(),
        directory,
        names,
        seeds,
        cap,
        critic,
        roadmap_path,
        configs,
        critic_options,
    )


def run_benchmark(
    run: BenchmarkRun,
    jobs: int | None = None,
    executor: str = "process",
    address: str | None = None,
    console=None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run every episode of ``run`` not already in the store; then Table I, Fig. 4 and the CSV."""
    from blind_cli.benchmark.report import write_report
    from blind_cli.benchmark.store import Experiment, ResultsStore

    check_executor(executor)
    sc = run.scenario
    with ResultsStore.create(run.directory, sc.name) as store:
        from blind_cli.methods import critic_spec

        base_hash = digest(
            base_config(
                sc,
                run.max_queries,
                run.critic,  # one Planner Arena experiment each
                critic_spec(sc, run.critic, run.critic_options),
            )
        )
        exp_id = store.experiment_id(
            Experiment(
                f"{sc.name}-{base_hash[:8]}",
                base_hash,
                run.max_queries,
                run.label,
                run.seeds[0] if run.seeds else 0,
                json.dumps(sc.model_dump(mode="json", exclude={"source"})),
            )
        )
        planner_ids = {
            m: store.planner_id(m, {**sc.methods[m].model_dump(mode="json"), "config_hash": run.configs[m]})
            for m in run.methods
        }
        store.set_meta(
            "last_run",
            merged_run(
                store.get_meta("last_run"),
                {
                    "methods": run.methods,
                    "configs": run.configs,
                    "seeds": run.seeds,
                    "max_queries": run.max_queries,
                    "critic": run.label,
                },
            ),
        )
        if run.critic == "oracle" and not run.critic_options:
            store.backfill_oracle_verdicts(list(run.configs.values()))
        finished = store.finished(sc.name)
        todo = [j for j in run.jobs() if (j.seed, j.method, run.configs[j.method]) not in finished]
        total = len(run.seeds) * len(run.methods)
        if console is not None:
            console.print(
                f"[bold]{sc.name}[/] · {len(run.seeds)} problems × {len(run.methods)} methods "
                f"({', '.join(run.methods)}) · max {run.max_queries} queries · critic {run.critic} · "
                f"{total - len(todo)} episodes already in {store.path}, {len(todo)} to run"
            )
        counts, crashed = _counts(store, run)
        done = 0
        bar = ProgressBar(run, counts, crashed, len(todo), console if progress else None)
        try:
            with bar:
                for job, row in execute(todo, executor, jobs, address):
                    row.update(
                        scenario=sc.name,
                        config_hash=run.configs[job.method],
                        seed=job.seed,
                        method=job.method,
                        max_queries=job.max_queries,
                    )
                    store.insert(row, exp_id, planner_ids[job.method])
                    done += 1
                    bar.advance(row)
        except KeyboardInterrupt:
            if console is not None:
                console.print(
                    f"[yellow]interrupted: {done} episodes finished in this run are stored; "
                    f"run the same command again to resume[/]"
                )
            raise
        return write_report(store, run.directory, seeds=run.seeds, console=console)


def _counts(store, run: BenchmarkRun) -> tuple[dict[str, dict[str, int]], set[tuple[int, str]]]:
    """Per method, over this run's problems: episodes stored, accepted, crashed; and the crashed keys
    (a re-run retries them, replacing their rows)."""
    counts = {m: {"done": 0, "ok": 0, "err": 0} for m in run.methods}
    crashed = set()
    seeds = set(run.seeds)
    for e in store.episodes("scenario = ?", (run.scenario.name,)):
        m = e["method"]
        if m in counts and e["seed"] in seeds and e["config_hash"] == run.configs[m]:
            c = counts[m]
            c["done"] += 1
            c["ok"] += int(bool(e["success"]) and e["error"] is None)
            if e["error"] is not None:
                c["err"] += 1
                crashed.add((e["seed"], m))
    return counts, crashed
