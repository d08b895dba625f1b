"""``blind benchmark --session``: lifelong BLIND's learning curve (:mod:`blind_cli.session`).

Every method runs the test problems IN ORDER as one session, its learner carrying the evidence of
the problems before (P-BLIND its penalties, BLIND its critiques for BIRL, R-BLIND and P-TrajOpt
nothing). A session is sequential by nature, so one method's session is one job (``--jobs``
sessions at a time). The worker appends each finished problem's row to the session's journal
(``DIR/session/<method>.jsonl``, one line, flushed), which holds what the learner learned from
(each guidance's vertices and labels); the parent copies journal rows into the results store (for
the reports) when a job ends and at the start of every run, so an interrupted session keeps its
finished problems. A resumed session rebuilds its memory from the journalled rows of its first
problems, the same rows it learned from the first time, and every problem draws its random
streams from (problem seed, method) alone: resuming gives the episodes an uninterrupted run gives.

The report: Table I over the whole session, and the learning curve (mean queries with failures at
the cap, first-query acceptance and success per block of problems, overall and over the last
half) in ``summary.json`` under ``session`` and in ``learning_curve.png``.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from blind_cli.benchmark.config import digest
from blind_cli.benchmark.statistics import capped_queries
from blind_cli.scenario import Scenario
from blind_cli.session import DEFAULT_CARRY

BLOCK = 10  # problems per point of the learning curve
JOURNAL = "session"  # DIR/session/<method>.jsonl


@dataclass(frozen=True)
class SessionJob:
    """One method's session: the problems still to run (``seeds[len(finished):]``) after the
    ``finished`` ones, whose stored query rows rebuild the memory."""

    scenario: Scenario
    roadmap_path: str | None
    method: str
    seeds: tuple[int, ...]
    max_queries: int
    critic: str | None
    config_hash: str
    journal: str
    finished: tuple  # per finished problem: its query rows (critique and accepted only)
    carry: str = DEFAULT_CARRY  # blind_cli.session.Carry.parse
    critic_options: dict | None = None  # ``--critic-options``

    @property
    def seed(self) -> int:  # the executors' error rows name a job by its seed
        return self.seeds[len(self.finished)] if len(self.finished) < len(self.seeds) else -1

    def arguments(self) -> tuple:
        return (
            self.scenario,
            self.roadmap_path,
            self.method,
            self.seeds,
            self.max_queries,
            self.critic,
            self.config_hash,
            self.journal,
            self.finished,
            self.carry,
            self.critic_options,
        )


def evidence_rows(query_rows: list[dict]) -> list[dict]:
    """What a session's memory needs of a problem's query rows: the critique, the answer and the
    judged motion (``--carry phantom`` lays its segments into the box frame)."""
    return [
        {"critique": q.get("critique"), "accepted": q.get("accepted"), "waypoints": q.get("waypoints")}
        for q in query_rows
    ]


def _end_line(path: str) -> None:
    """End a journal's last line if a killed worker left it unfinished (it is then skipped, not
    glued to the next row)."""
    if os.path.exists(path) and os.path.getsize(path):
        with open(path, "rb+") as f:
            f.seek(-1, os.SEEK_END)
            if f.read(1) != b"\n":
                f.write(b"\n")


def run_session(
    scenario: Scenario,
    roadmap_path: str | None,
    method: str,
    seeds: tuple[int, ...],
    max_queries: int,
    critic: str | None,
    config_hash: str,
    journal: str,
    finished: tuple,
    carry: str = DEFAULT_CARRY,
    critic_options: dict | None = None,
) -> dict[str, Any]:
    """Worker: the rest of one method's session, problem after problem, the memory growing from
    each problem's stored form (:func:`evidence_rows`); every row is journalled as it finishes."""
    from blind_cli.benchmark.worker import run_episode
    from blind_cli.phantom import PhantomMap, box_frame, with_phantoms
    from blind_cli.session import Carried, Carry, Memory
    from blind_cli.world.problems import load_robot, sample_problem

    memory, how = Memory(), Carry.parse(carry)
    phantom, frames = PhantomMap(), {}
    robot = load_robot(scenario) if how.phantom else None
    for k, rows in enumerate(finished):
        memory.add_rows(rows)
        if how.phantom:  # the box frame of a finished problem, from its sensed map again
            phantom.learn(robot, rows, box_frame(sample_problem(scenario, robot, int(seeds[k])).planning.sensed))
    done = len(finished)

    def planning_map(planning):
        planned, frames["last"] = with_phantoms(planning, phantom, how.phantom)
        return planned

    _end_line(journal)
    with open(journal, "a", encoding="utf-8") as out:
        for k, seed in enumerate(seeds[done:], start=done):
            row = run_episode(
                scenario,
                roadmap_path,
                method,
                int(seed),
                max_queries,
                critic,
                critic_options,
                carry=lambda learner: Carried(learner, memory, how),
                planning_map=planning_map if how.phantom else None,
            )
            row.update(scenario=scenario.name, config_hash=config_hash, session_index=k)
            memory.add_rows(evidence_rows(row["query_rows"]))
            if how.phantom:
                phantom.learn(robot, row["query_rows"], frames.get("last"))
            out.write(json.dumps(row) + "\n")
            out.flush()
            os.fsync(out.fileno())
            what = row["error"] or (f"accepted at query {row['queries']}" if row["success"] else "not accepted")
            print(f"session {method}: problem {k + 1}/{len(seeds)} (seed {seed}): {what}", file=sys.stderr, flush=True)
    return {"seed": -1, "method": method, "error": None, "session_done": len(seeds)}


def session_configs(configs: dict[str, str], seeds: list[int], carry: str) -> dict[str, str]:
    """A session's episodes are stored apart from the same method's independent ones (they saw
    other evidence), from a session that began on another problem or carries something else."""
    first = seeds[0] if seeds else 0
    return {m: digest({"method_config": h, "session_from": int(first), "carry": carry}) for m, h in configs.items()}


def journal_rows(directory: Path, method: str, config: str) -> dict[int, dict[str, Any]]:
    """The journalled rows of one method's session under ``config``, by seed (a half-written last
    line, from a worker killed mid-write, is left out; a later row of a seed wins)."""
    path = directory / JOURNAL / f"{method}.jsonl"
    rows: dict[int, dict[str, Any]] = {}
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if row.get("config_hash") == config and row.get("method") == method:
                rows[int(row["seed"])] = row
    return rows


def _import_journals(
    store, directory: Path, scenario: str, configs: dict[str, str], exp_id: int, planner_ids: dict[str, int]
) -> int:
    """Store the journalled rows of this run's configurations that the store does not hold yet."""
    held = store.finished(scenario) | {
        (e["seed"], e["method"], e["config_hash"])
        for e in store.episodes("scenario = ? AND error IS NOT NULL", (scenario,))
    }
    moved = 0
    for method, h in configs.items():
        for seed, row in journal_rows(directory, method, h).items():
            if (seed, method, h) not in held:
                store.insert(row, exp_id, planner_ids[method])
                moved += 1
    return moved


def finished_prefix(rows: dict[int, dict[str, Any]], seeds: list[int]) -> list[list[dict]]:
    """The evidence of the session's first problems, as far as they run without a gap."""
    prefix = []
    for s in seeds:
        if s not in rows:
            break
        prefix.append(evidence_rows(rows[s]["query_rows"]))
    return prefix


def run_session_benchmark(
    run,
    jobs: int | None = None,
    executor: str = "process",
    address: str | None = None,
    console=None,
    carry: str = DEFAULT_CARRY,
) -> dict[str, Any]:
    """Every method's session of ``run`` (a :class:`~blind_cli.benchmark.runner.BenchmarkRun`),
    resumed where the store and the journals leave it; then Table I and the learning curve."""
    from blind_cli.benchmark.executors import check_executor, execute
    from blind_cli.benchmark.report import write_report
    from blind_cli.benchmark.store import Experiment, ResultsStore
    from blind_cli.benchmark.worker import error_row
    from blind_cli.session import Carry

    check_executor(executor)
    carry = Carry.parse(carry).text()  # a bad --carry fails before any work
    sc = run.scenario
    configs = session_configs(run.configs, run.seeds, carry)
    (run.directory / JOURNAL).mkdir(parents=True, exist_ok=True)
    with ResultsStore.create(run.directory, sc.name) as store:
        base_hash = digest({"session": run.configs, "seeds": run.seeds})
        exp_id = store.experiment_id(
            Experiment(
                f"{sc.name}-session-{base_hash[:8]}",
                base_hash,
                run.max_queries,
                run.critic,
                run.seeds[0] if run.seeds else 0,
                json.dumps(sc.model_dump(mode="json", exclude={"source"})),
            )
        )
        planner_ids = {
            m: store.planner_id(
                m, {**sc.methods[m].model_dump(mode="json"), "config_hash": configs[m], "session": True}
            )
            for m in run.methods
        }
        store.set_meta(
            "last_run",
            {
                "methods": run.methods,
                "configs": configs,
                "seeds": run.seeds,
                "max_queries": run.max_queries,
                "critic": run.label,
            },
        )
        store.set_meta("session", {"seeds": run.seeds, "block": BLOCK, "carry": carry})
        _import_journals(store, run.directory, sc.name, configs, exp_id, planner_ids)
        todo = []
        for m in run.methods:
            finished = finished_prefix(journal_rows(run.directory, m, configs[m]), run.seeds)
            if len(finished) < len(run.seeds):
                rm = str(run.roadmap_path) if sc.methods[m].roadmap and run.roadmap_path is not None else None
                todo.append(
                    SessionJob(
                        sc,
                        rm,
                        m,
                        tuple(run.seeds),
                        run.max_queries,
                        run.critic,
                        configs[m],
                        str(run.directory / JOURNAL / f"{m}.jsonl"),
                        tuple(finished),
                        carry,
                        run.critic_options or None,
                    )
                )
        if console is not None:
            left = ", ".join(f"{j.method} from problem {len(j.finished) + 1}" for j in todo) or "none"
            console.print(
                f"[bold]{sc.name}[/] · session of {len(run.seeds)} problems per method "
                f"({', '.join(run.methods)}) · carry {carry} · max {run.max_queries} queries · "
                f"critic {run.label} · "
                f"to run: {left}"
            )
        try:
            for job, result in execute(todo, executor, jobs, address, work=run_session, failed=error_row):
                moved = _import_journals(
                    store, run.directory, sc.name, {job.method: job.config_hash}, exp_id, planner_ids
                )
                if console is not None:
                    note = f" ({result['error']}; run the same command again to resume)" if result.get("error") else ""
                    console.print(f"session {job.method}: {moved} problems stored{note}")
        except KeyboardInterrupt:
            _import_journals(store, run.directory, sc.name, configs, exp_id, planner_ids)
            if console is not None:
                console.print(
                    "[yellow]interrupted: the finished problems are stored; run the same command again to resume[/]"
                )
            raise
        out = write_report(store, run.directory, seeds=run.seeds, console=console)
        out["session"] = write_learning_curve(store, run.directory, console=console)
        return out


def learning_curve(
    episodes: list[dict[str, Any]], methods: list[str], seeds: list[int], block: int = BLOCK
) -> dict[str, Any]:
    """Per method, in session order: per block of ``block`` problems and overall and over the
    last half, the mean queries (a failure at the cap), first-query acceptance and success;
    episodes that crashed count as failures at the cap (a session cannot skip a problem)."""
    position = {s: i for i, s in enumerate(seeds)}
    out: dict[str, Any] = {"block": block, "problems": len(seeds), "methods": {}}
    for m in methods:
        rows = sorted(
            (e for e in episodes if e["method"] == m and e["seed"] in position), key=lambda e: position[e["seed"]]
        )
        if not rows:
            continue
        ok = np.array([bool(e["success"]) and e["error"] is None for e in rows])
        q = capped_queries(
            ok,
            np.array([e["queries"] for e in rows], dtype=float),
            np.array([e["max_queries"] for e in rows], dtype=float),
        )
        first = ok & (np.array([e["queries"] for e in rows]) == 1)

        def stats(sl: slice, q=q, first=first, ok=ok) -> dict[str, Any]:  # this method's arrays
            n = len(q[sl])
            return {
                "n": n,
                "queries_mean": float(q[sl].mean()),
                "queries_se": float(q[sl].std(ddof=1) / np.sqrt(n)) if n > 1 else None,
                "first_query_acceptance": float(first[sl].mean()),
                "success_rate": float(ok[sl].mean()),
            }

        n = len(rows)
        out["methods"][m] = {
            "blocks": [
                {"from": i + 1, "to": min(i + block, n), **stats(slice(i, i + block))} for i in range(0, n, block)
            ],
            "overall": stats(slice(None)),
            "last_half": stats(slice(n - n // 2, None)) if n >= 2 else None,
        }
    return out


def write_learning_curve(store, directory: Path, console=None) -> dict[str, Any]:
    """The learning curve of the session in ``store`` into ``summary.json`` (key ``session``) and
    ``learning_curve.png``; a table of it on the console. It covers every finished problem: those
    in the store and those a running (or killed) session has journalled so far."""
    from blind_cli.viz.session import learning_curve_plot

    meta, run = store.get_meta("session"), store.get_meta("last_run")
    scenario = store.meta().get("scenario", "?")
    found = {
        (e["seed"], e["method"]): e
        for e in store.episodes("scenario = ?", (scenario,))
        if run["configs"].get(e["method"]) == e["config_hash"]
    }
    for m in run["methods"]:
        for seed, row in journal_rows(Path(directory), m, run["configs"][m]).items():
            found.setdefault((seed, m), row)
    curve = learning_curve(list(found.values()), run["methods"], meta["seeds"], meta.get("block", BLOCK))
    curve["carry"] = meta.get("carry")
    directory = Path(directory)
    summary_path = directory / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    summary["session"] = curve
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    done = min((v["overall"]["n"] for v in curve["methods"].values()), default=0)
    learning_curve_plot(
        curve,
        directory / "learning_curve.png",
        title=f"{scenario}: lifelong session (carry {curve['carry']}), problems in order"
        + ("" if done == curve["problems"] else f", {done} of {curve['problems']} so far"),
    )
    if console is not None:
        console.print(curve_table(curve, scenario))
        console.print(f"wrote {summary_path} (session), {directory / 'learning_curve.png'}")
    return curve


def curve_table(curve: dict[str, Any], scenario: str):
    """Mean queries / first-query acceptance per block, a column per method."""
    from rich import box
    from rich.table import Table

    methods = list(curve["methods"])
    t = Table(
        title=f"{scenario}: learning curve (mean queries · first-query acceptance · success)",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
    )
    t.add_column("problems", no_wrap=True)
    for m in methods:
        t.add_column(m, justify="right", no_wrap=True)

    def cell(s):
        return (
            "—"
            if s is None
            else f"{s['queries_mean']:.2f} · {s['first_query_acceptance']:.2f} · {s['success_rate']:.2f}"
        )

    longest = max(len(v["blocks"]) for v in curve["methods"].values()) if methods else 0
    for b in range(longest):
        first = next(v["blocks"][b] for v in curve["methods"].values() if len(v["blocks"]) > b)
        t.add_row(
            f"{first['from']}–{first['to']}",
            *[cell(v["blocks"][b]) if len(v["blocks"]) > b else "—" for v in curve["methods"].values()],
        )
    t.add_row("last half", *[cell(v["last_half"]) for v in curve["methods"].values()])
    t.add_row("all", *[cell(v["overall"]) for v in curve["methods"].values()])
    return t
