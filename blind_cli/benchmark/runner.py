"""The paper's experiment (Sec. IV): every method on the same test problems and the same roadmap.

Each (problem, method) episode is an independent job. :func:`run_episode` is the worker: it
takes only picklable arguments (the validated scenario the parent loaded, so a scenario file
edited during a run changes nothing; paths, names, numbers), builds everything itself (OMPL and
coal objects do not pickle), runs Algorithm 1 and returns a plain dict. Its generator is derived from
(problem seed, method) alone, so the results are the same whatever the executor and the number
of workers; workers run single-threaded BLAS for the same reason.

Only the parent writes the results store, one transaction per finished episode, as soon as it
arrives. Re-running the same command skips the episodes already stored (their key includes a
hash of every setting that shapes them); episodes that crashed are retried.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import signal
import socket
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from blind_cli.errors import BlindError
from blind_cli.scenario import Scenario
from blind_cli.loop import EpisodeStreams, stable_hash  # noqa: F401  (re-exported: the episode streams)

# Single-threaded BLAS in workers: J workers share the cores, and a BLAS reduction's rounding
# must not depend on how many threads happened to run it.
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass(frozen=True)
class EpisodeJob:
    """One (problem, method) episode, as the picklable arguments of :func:`run_episode`."""

    scenario: Scenario
    roadmap_path: str | None
    method: str
    seed: int
    max_queries: int
    critic: str | None

    def arguments(self) -> tuple:
        return (self.scenario, self.roadmap_path, self.method, self.seed, self.max_queries, self.critic)


def peak_memory_mb() -> float:
    """This process's peak resident memory so far (``getrusage``; KiB on Linux, bytes on macOS)."""
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024.0 * 1024.0) if sys.platform == "darwin" else rss / 1024.0


def error_message(exc: BaseException) -> str:
    """One line: the exception and where it was raised."""
    text = str(exc).strip().splitlines()
    where = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    at = f" (at {Path(where[0].filename).name}:{where[0].lineno})" if where else ""
    return f"{type(exc).__name__}: {text[0] if text else ''}{at}"


def run_episode(scenario: Scenario, roadmap_path: str | None, method: str, seed: int, max_queries: int,
                critic: str | None) -> dict[str, Any]:
    """Worker: sample problem ``seed``, run Algorithm 1 with ``method``, return the episode as plain data.

    An exception is returned as an error row (``error`` set), never raised: one bad episode
    does not stop the benchmark.
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = {"seed": int(seed), "method": method, "max_queries": int(max_queries), "success": False,
                           "queries": 0, "error": None, "query_rows": [],
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        from blind_cli.loop import solve
        from blind_cli.methods import build_critic, build_method
        from blind_cli.record import query_record
        from blind_cli.roadmap import Roadmap
        from blind_cli.world.problems import load_robot, sample_problem

        m = build_method(scenario, method)  # the cheap things first: a bad option fails at once
        judge = build_critic(scenario, critic)
        robot = load_robot(scenario)
        problem = sample_problem(scenario, robot, int(seed))
        roadmap = None
        if m.uses_roadmap:
            if roadmap_path is None:
                raise BlindError(f"method {method!r} needs a roadmap and none was given")
            roadmap = Roadmap.load(roadmap_path)
        setup = time.perf_counter() - t0
        episode = solve(problem, m.planner, judge, int(max_queries), EpisodeStreams.of(seed, method), roadmap=roadmap,
                        learner=m.learner if m.uses_roadmap else None, roadmap_spec=scenario.roadmap, method=method)
        t = episode.timings
        row.update(
            success=bool(episode.success), queries=len(episode.queries),
            total_time=t.get("total"), plan_time=t.get("plan"), learner_time=t.get("learner"),
            critic_time=t.get("critic"), guidance_time=t.get("guidance"), connect_time=t.get("connect"),
            setup_time=setup, query_rows=[query_record(q) for q in episode.queries],
        )
    except Exception as exc:  # recorded, and retried on a re-run
        row.update(error=error_message(exc), success=False, queries=0, query_rows=[],
                   setup_time=time.perf_counter() - t0)
    row["peak_memory_mb"] = peak_memory_mb()
    return row


def _init_worker() -> None:
    # Ctrl-C reaches the whole process group: the parent alone handles it (and stops the workers).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class WorkerDied(BlindError):
    """A worker process vanished (killed, out of memory, or crashed in native code)."""


@contextlib.contextmanager
def _worker_environment():
    """Environment variables the worker processes are started with."""
    saved = {k: os.environ.get(k) for k in WORKER_ENV}
    for k, v in WORKER_ENV.items():
        os.environ.setdefault(k, v)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now: ``shutdown`` alone would wait for the running episodes to finish."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # no public API before Python 3.14
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


def run_process_pool(jobs: list[EpisodeJob], workers: int) -> Iterator[tuple[EpisodeJob, dict]]:
    """Run ``jobs`` in a spawn-context process pool; yield (job, result) as each finishes."""
    import multiprocessing

    if not jobs:
        return
    ctx = multiprocessing.get_context("spawn")
    with _worker_environment():
        pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(jobs))), mp_context=ctx,
                                   initializer=_init_worker)
        pending = {pool.submit(run_episode, *job.arguments()): job for job in jobs}  # spawns the workers
    clean = False
    try:
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                job = pending.pop(fut)
                try:
                    row = fut.result()
                except BrokenProcessPool:
                    raise WorkerDied("a worker process died (killed, out of memory, or a crash in native code)") from None
                except Exception as exc:  # e.g. a result that did not unpickle
                    row = error_row(job, exc)
                yield job, row
        clean = True
    finally:
        if not clean:
            # No Future.cancel() here: Python 3.11's pool then fails on cancelled futures while it
            # marks the rest broken. Killed workers break the pool, which ends its manager thread.
            _terminate(pool)
        pool.shutdown(wait=True)


def error_row(job: "EpisodeJob", exc: BaseException) -> dict:
    """The row of an episode that failed outside ``run_episode``: recorded, retried on a re-run."""
    return {"seed": job.seed, "method": job.method, "max_queries": job.max_queries, "success": False,
            "queries": 0, "error": error_message(exc), "query_rows": []}


def run_ray(jobs: list[EpisodeJob], workers: int | None, address: str | None) -> Iterator[tuple[EpisodeJob, dict]]:
    """The same jobs as Ray tasks (one CPU each), on the cluster at ``address`` or a local one.

    The scenario and roadmap paths must be readable on every node (a shared filesystem).
    """
    try:
        import ray
    except ImportError:
        raise BlindError("executor 'ray' needs the ray extra: pip install 'blind[ray]'") from None
    if not jobs:
        return
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, runtime_env={"env_vars": dict(WORKER_ENV)}, ignore_reinit_error=True,
                 log_to_driver=False)
    remote = ray.remote(num_cpus=1)(run_episode)
    window = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    queue = list(jobs)
    pending: dict[Any, EpisodeJob] = {}
    clean = False
    try:
        while queue or pending:
            while queue and len(pending) < window:
                job = queue.pop(0)
                pending[remote.remote(*job.arguments())] = job
            done, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(done[0])
            try:
                row = ray.get(done[0])
            except Exception as exc:  # the worker died or the task failed outside run_episode
                row = error_row(job, exc)
            yield job, row
        clean = True
    finally:
        if not clean:
            for ref in pending:
                ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def check_executor(executor: str) -> None:
    """Fail at once (before a roadmap is built) on an unknown executor or a missing ray."""
    if executor not in ("process", "ray"):
        raise BlindError(f"--executor: unknown executor {executor!r}; expected process or ray")
    if executor == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise BlindError("executor 'ray' needs the ray extra: pip install 'blind[ray]'")


def execute(jobs: list[EpisodeJob], executor: str = "process", workers: int | None = None,
            address: str | None = None) -> Iterator[tuple[EpisodeJob, dict]]:
    if executor == "process":
        return run_process_pool(jobs, workers or os.cpu_count() or 1)
    if executor == "ray":
        return run_ray(jobs, workers, address)
    raise BlindError(f"--executor: unknown executor {executor!r}; expected process or ray")


# ------------------------------------------------------------------------------ configuration

def npz_digest(path: Path) -> str:
    """Hash of a roadmap file's CONTENT (every array of the .npz), not of its bytes: a roadmap
    saved twice hashes the same although the archive's timestamps differ."""
    import numpy as np

    h = hashlib.sha256()
    try:
        with np.load(path, allow_pickle=False) as z:
            for name in sorted(z.files):
                a = z[name]
                h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
                h.update(np.ascontiguousarray(a).tobytes())
    except Exception as exc:
        raise BlindError(f"{path}: cannot read roadmap ({error_message(exc)})") from None
    return h.hexdigest()[:16]


def base_config(scenario, max_queries: int, critic: str) -> dict[str, Any]:
    """Every setting that shapes an episode, except the method and the roadmap."""
    cfg = scenario.model_dump(mode="json", exclude={"benchmark", "methods", "source", "description"})
    cfg["max_queries"] = int(max_queries)
    cfg["critic_name"] = critic
    return cfg


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:16]


def merged_run(previous: dict | None, current: dict) -> dict:
    """What the report shows after ``current``: on the same problems, cap and critic, the methods of
    ``previous`` and ``current`` together (``-m blind+`` after ``--methods all`` adds a row; a
    method run again shows its newest configuration); anything else replaces ``previous``."""
    same = previous is not None and all(previous.get(k) == current[k] for k in ("seeds", "max_queries", "critic"))
    if not same:
        return current
    methods = [m for m in previous["methods"] if m not in current["methods"]] + list(current["methods"])
    return {**current, "methods": methods, "configs": {**previous["configs"], **current["configs"]}}


def config_hash(base: dict[str, Any], method_spec: dict[str, Any], roadmap_digest: str | None) -> str:
    """The key an episode is stored under (with scenario, seed, method): resuming means equal hashes."""
    return _digest({"base": base, "method": method_spec, "roadmap": roadmap_digest})


# ------------------------------------------------------------------------------ the experiment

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

    def jobs(self) -> list[EpisodeJob]:
        """Problem-major, so an interrupted run leaves every method with about as many problems."""
        rm = None if self.roadmap_path is None else str(self.roadmap_path)
        return [EpisodeJob(self.scenario, rm if self.scenario.methods[m].roadmap else None, m, s,
                           self.max_queries, self.critic) for s in self.seeds for m in self.methods]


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
            raise BlindError(f"--roadmap {given}: built for joints {', '.join(roadmap.joint_names)}; "
                             f"scenario {scenario.name} plans {', '.join(robot.joint_names)}")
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
    info.write_text(json.dumps({"key": key, "scenario": scenario.name, "metadata": roadmap.metadata}, indent=1,
                               default=str) + "\n")
    return path.resolve()


def plan_benchmark(scenario_path: Path, methods: str = "all", problems: int | None = None, seed: int = 0,
                   max_queries: int | None = None, critic: str | None = None, roadmap: Path | None = None,
                   output: Path | None = None, console=None) -> BenchmarkRun:
    """Resolve the command's options against the scenario; build (or reuse) the shared roadmap."""
    from blind_cli import registry
    from blind_cli.benchmark.store import ResultsStore
    from blind_cli.methods import expand_methods, resolved_options
    from blind_cli.scenario import load_scenario
    from blind_cli.world.problems import test_seeds

    scenario = load_scenario(scenario_path)
    names = expand_methods(scenario, methods)
    if not names:
        raise BlindError("--methods: no method given")
    n = problems or scenario.benchmark.problems
    cap = max_queries or scenario.benchmark.max_queries
    critic = critic or scenario.critic.name
    registry.get("critics", critic)  # an unknown name fails here, listing the available ones
    if critic == "terminal":
        raise BlindError("--critic terminal asks a person at a prompt; a benchmark needs an automatic critic "
                         "(e.g. oracle); use `blind solve --critic terminal` for one problem")
    if seed < 0:
        raise BlindError(f"--seed: must be >= 0, got {seed}")
    seeds = [int(s) for s in test_seeds(scenario, seed + n)[seed:]]  # --seed shifts the window of test seeds
    directory = Path(output) if output is not None else Path("out/benchmark") / scenario.name
    ResultsStore.create(directory, scenario.name).close()  # a foreign or other-scenario store fails before any work
    needs_roadmap = any(scenario.methods[m].roadmap for m in names)
    roadmap_path = prepare_roadmap(scenario, directory, roadmap, console) if needs_roadmap else None
    digest = npz_digest(roadmap_path) if roadmap_path is not None else None
    base = base_config(scenario, cap, critic)
    configs = {m: config_hash(base, resolved_options(scenario, m), digest if scenario.methods[m].roadmap else None)
               for m in names}
    return BenchmarkRun(scenario, Path(scenario_path).resolve(), directory, names, seeds, cap, critic, roadmap_path,
                        configs)


def run_benchmark(run: BenchmarkRun, jobs: int | None = None, executor: str = "process", address: str | None = None,
                  console=None, progress: bool = True) -> dict[str, Any]:
    """Run every episode of ``run`` not already in the store; then Table I, Fig. 4 and the CSV."""
    from blind_cli.benchmark.report import write_report
    from blind_cli.benchmark.store import Experiment, ResultsStore

    check_executor(executor)
    sc = run.scenario
    with ResultsStore.create(run.directory, sc.name) as store:
        base_hash = _digest(base_config(sc, run.max_queries, run.critic))  # one Planner Arena experiment each
        exp_id = store.experiment_id(Experiment(f"{sc.name}-{base_hash[:8]}", base_hash, run.max_queries, run.critic,
                                                run.seeds[0] if run.seeds else 0,
                                                json.dumps(sc.model_dump(mode="json", exclude={"source"}))))
        planner_ids = {m: store.planner_id(m, {**sc.methods[m].model_dump(mode="json"), "config_hash": run.configs[m]})
                       for m in run.methods}
        store.set_meta("last_run", merged_run(store.get_meta("last_run"), {
            "methods": run.methods, "configs": run.configs, "seeds": run.seeds,
            "max_queries": run.max_queries, "critic": run.critic}))
        finished = store.finished(sc.name)
        todo = [j for j in run.jobs() if (j.seed, j.method, run.configs[j.method]) not in finished]
        total = len(run.seeds) * len(run.methods)
        if console is not None:
            console.print(f"[bold]{sc.name}[/] · {len(run.seeds)} problems × {len(run.methods)} methods "
                          f"({', '.join(run.methods)}) · max {run.max_queries} queries · critic {run.critic} · "
                          f"{total - len(todo)} episodes already in {store.path}, {len(todo)} to run")
        counts, crashed = _counts(store, run)
        done = 0
        bar = _ProgressBar(run, counts, crashed, len(todo), console if progress else None)
        try:
            with bar:
                for job, row in execute(todo, executor, jobs, address):
                    row.update(scenario=sc.name, config_hash=run.configs[job.method], seed=job.seed,
                               method=job.method, max_queries=job.max_queries)
                    store.insert(row, exp_id, planner_ids[job.method])
                    done += 1
                    bar.advance(row)
        except KeyboardInterrupt:
            if console is not None:
                console.print(f"[yellow]interrupted: {done} episodes finished in this run are stored; "
                              f"run the same command again to resume[/]")
            raise
        except WorkerDied as exc:
            raise WorkerDied(f"{exc}: {done} episodes finished in this run are stored in {store.path}; "
                             f"run the same command again to resume") from None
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


class _ProgressBar:
    """A rich progress bar with ETA, and one line per method with its live success count."""

    def __init__(self, run: BenchmarkRun, counts: dict[str, dict[str, int]], crashed: set[tuple[int, str]],
                 todo: int, console):
        self.run, self.counts, self.crashed, self.progress = run, counts, set(crashed), None
        if console is None:
            return
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.progress = Progress(TextColumn("{task.description:>12}"), BarColumn(bar_width=30), MofNCompleteColumn(),
                                 TextColumn("{task.fields[stats]}"), TimeElapsedColumn(), TextColumn("ETA"),
                                 TimeRemainingColumn(), console=console)
        self.total = self.progress.add_task("this run", total=todo, stats="")
        n = len(run.seeds)
        self.tasks = {m: self.progress.add_task(m, total=n, completed=counts[m]["done"], stats=self._stats(m))
                      for m in run.methods}

    def _stats(self, m: str) -> str:
        c = self.counts[m]
        finished = c["done"] - c["err"]
        rate = f" ({c['ok'] / finished:.0%})" if finished else ""
        err = f" [red]{c['err']} errors[/]" if c["err"] else ""
        return f"[green]{c['ok']} accepted[/]{rate}{err}"

    def advance(self, row: dict[str, Any]) -> None:
        c = self.counts[row["method"]]
        if (row["seed"], row["method"]) in self.crashed:  # its old error row was just replaced
            self.crashed.discard((row["seed"], row["method"]))
            c["done"] -= 1
            c["err"] -= 1
        c["done"] += 1
        c["ok"] += int(bool(row["success"]) and row["error"] is None)
        c["err"] += int(row["error"] is not None)
        if self.progress is None:
            return
        self.progress.update(self.tasks[row["method"]], completed=min(c["done"], len(self.run.seeds)),
                             stats=self._stats(row["method"]))
        self.progress.advance(self.total)

    def __enter__(self):
        if self.progress is not None:
            self.progress.start()
        return self

    def __exit__(self, *exc):
        if self.progress is not None:
            self.progress.stop()
