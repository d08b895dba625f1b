"""A planning benchmark over a folder of MoveIt problems (``blind plan-benchmark``), as OMPL's own
benchmarking tools do it: one row per (problem, planner), resumable, in Planner Arena's tables.

Each problem is a MotionBenchMaker pair ``sceneNNNN.yaml`` + ``requestNNNN.yaml`` (a folder of such
pairs is one problem set; a folder of such folders, several). The planner is told the WHOLE scene
(:func:`blind_cli.world.imported.full_map`), as in MotionBenchMaker; nothing is learnt and nobody
critiques. A plan counts as solved only if the planner converged within the time limit, the path
starts and ends at the request's start and goal, and the oracle's independent coal check of the
swept path against the TRUE primitives (:class:`blind_cli.critics.oracle.Oracle`) finds no contact.
A failure gets its first cause (:data:`blind_cli.benchmark.store.PLAN_STATUS`): start or goal in
collision under the robot's own collision model, start or goal closer to the map than the planner
keeps (its margin), timeout, planner failed, a collision at a waypoint or between waypoints.

Workers import their problem themselves (only file paths and plain settings cross the process
boundary); the parent alone writes the store, one transaction per plan, and skips on a re-run the
plans already stored under the same key (problem set, problem, planner, hash of the settings, the
problem files' content and the robot's collision model).
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from blind_cli.benchmark.progress import LiveBar
from blind_cli.benchmark.store import PLAN_STATUS
from blind_cli.errors import BlindError

STATUS_CODE = {v: k for k, v in PLAN_STATUS.items()}
SCENE_PREFIX, REQUEST_PREFIX = "scene", "request"


# --- the problems ------------------------------------------------------------------------------


@dataclass(frozen=True)
class ProblemFiles:
    """One MoveIt problem on disk."""

    problem_set: str  # the folder's name (e.g. box_fetch)
    name: str  # e.g. 0001
    scene: Path
    request: Path

    def digest(self) -> str:
        h = hashlib.sha256()
        for p in (self.scene, self.request):
            h.update(p.read_bytes())
        return h.hexdigest()[:16]


def find_problems(directory: str | Path, sets: list[str] | None = None, limit: int | None = None) -> list[ProblemFiles]:
    """Every ``scene<ID>.yaml`` with its ``request<ID>.yaml`` in ``directory`` or its subfolders, by set
    and ID. ``sets``: keep only these sets (``box`` also matches ``box_fetch``); ``limit``: the first
    n problems of each set."""
    directory = Path(directory)
    if not directory.is_dir():
        raise BlindError(f"{directory}: not a directory of MoveIt problems")
    found: dict[str, list[ProblemFiles]] = {}
    for scene in sorted(directory.rglob(f"{SCENE_PREFIX}*.yaml")):
        key = scene.name[len(SCENE_PREFIX) : -len(".yaml")]
        request = scene.with_name(f"{REQUEST_PREFIX}{key}.yaml")
        if not request.exists():
            continue
        folder = scene.parent
        name = folder.name if folder != directory or not folder.name else directory.name
        found.setdefault(name, []).append(ProblemFiles(name, key, scene, request))
    if not found:
        raise BlindError(
            f"{directory}: no problems (pairs scene<ID>.yaml + request<ID>.yaml) here or in its subfolders"
        )
    if sets:
        unknown = [s for s in sets if not any(n == s or n.startswith(s + "_") for n in found)]
        if unknown:
            raise BlindError(
                f"--sets: no problem set {', '.join(map(repr, unknown))} in {directory} "
                f"(sets: {', '.join(sorted(found))})"
            )
        found = {n: v for n, v in found.items() if any(n == s or n.startswith(s + "_") for s in sets)}
    return [p for name in sorted(found) for p in found[name][:limit]]


# --- one plan (the worker) -------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotFiles:
    """Another model of the problems' robot to plan with (``--robot-urdf``, ``--robot-srdf``):
    absolute paths (:func:`blind_cli.world.imported.robot_files`)."""

    urdf: str
    srdf: str | None = None


@dataclass(frozen=True)
class PlanJob:
    """One (problem, planner) plan, as the picklable arguments of :func:`run_plan`."""

    problem: ProblemFiles
    planner: str  # the label in the store (the plugin's name)
    options: dict = field(default_factory=dict)
    waypoints: int = 21
    safe_distance: float = 0.02
    timeout: float | None = None
    mesh_boxes: bool = False
    robot: RobotFiles | None = None

    def arguments(self) -> tuple:
        return (
            self.problem,
            self.planner,
            self.options,
            self.waypoints,
            self.safe_distance,
            self.timeout,
            self.mesh_boxes,
            self.robot,
        )


def planner_margin(planner, problem) -> float:
    """The distance a planner keeps from its map's obstacles at every configuration."""
    margin = getattr(planner, "margin", None)  # a planner may say so itself
    if margin is not None:
        return float(margin)
    from blind_cli.planners import ompl

    if isinstance(planner, ompl.GuidedOMPL):
        return float(planner.options.clearance + ompl.ARC_TOLERANCE)
    return float(problem.safe_distance)


def problem_scenario(
    files: ProblemFiles,
    planner: str,
    options: dict,
    waypoints: int,
    safe_distance: float,
    mesh_boxes: bool = False,
    robot: RobotFiles | None = None,
):
    """The blind scenario of one MoveIt problem, with the planner section of the benchmark (and
    ``robot``'s model of the robot instead of the named one, if given)."""
    from pydantic import ValidationError

    from blind_cli.scenario import Scenario, ScenarioError, format_validation_errors
    from blind_cli.world.imported import onto_limits, robot_files, scenario_data

    data, _notes = scenario_data(files.scene, files.request, mesh_boxes=mesh_boxes)
    if robot is not None:
        data["robot"] = robot_files(data["robot"], robot.urdf, robot.srdf)
        onto_limits(data, robot.urdf, str(files.request))
    data["planner"] = {
        "name": planner,
        "options": dict(options),
        "waypoints": int(waypoints),
        "safe_distance": float(safe_distance),
    }
    try:
        return Scenario.model_validate({**data, "source": str(files.request)})
    except ValidationError as exc:
        raise ScenarioError(format_validation_errors(str(files.request), exc)[0]) from None


def _clearance(oracle, problem, q) -> float:
    c = oracle.clearances(problem, np.array([q, q]))
    return float(min(c.scene.min(), c.self.min()))


_WARMED: set[str] = set()  # the planners this worker process has warmed up (run_plan)


def run_plan(
    files: ProblemFiles,
    planner_name: str,
    options: dict,
    waypoints: int,
    safe_distance: float,
    timeout: float | None,
    mesh_boxes: bool = False,
    robot_files: RobotFiles | None = None,
) -> dict[str, Any]:
    """Worker: import the problem, plan it told the whole scene, check the plan on the true scene.

    An exception is returned as a crash row (``error`` set), never raised.
    """
    from blind_cli.benchmark.worker import error_message, peak_memory_mb

    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "problem_set": files.problem_set,
        "problem": files.name,
        "planner": planner_name,
        "success": False,
        "waypoints": int(waypoints),
        "error": None,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    try:
        from blind_cli.collision import robot_clearance, self_clearance
        from blind_cli.contracts import PlanResult, TimeBudget
        from blind_cli.critics.oracle import Oracle
        from blind_cli.loop import stable_hash
        from blind_cli.methods import build_plugin
        from blind_cli.world.imported import imported_problem
        from blind_cli.world.problems import load_robot, scene_clearance

        scenario = problem_scenario(files, planner_name, options, waypoints, safe_distance, mesh_boxes, robot_files)
        planner = build_plugin(scenario, "planners", scenario.planner)
        robot = load_robot(scenario)
        problem = imported_problem(scenario, robot)
        P = problem.planning
        oracle = Oracle()  # margin 0: any contact with the true scene or itself
        start_c, goal_c = _clearance(oracle, problem, P.start), _clearance(oracle, problem, P.goal)
        start_m, goal_m = (float(v) for v in robot_clearance(robot, np.array([P.start, P.goal]), P.sensed.boxes))
        row.update(
            start_clearance=start_c,
            goal_clearance=goal_c,
            start_map_clearance=start_m,
            goal_map_clearance=goal_m,
            setup_time=time.perf_counter() - t0,
        )
        if start_c < 0 or goal_c < 0:
            reason = "start invalid" if start_c < 0 else "goal invalid"
            row.update(status=STATUS_CODE[reason], reason=reason)
            return _finish(row, peak_memory_mb)

        if planner_name not in _WARMED:
            # numba loads each compiled kernel's machine code at its first call in a process, and compiles
            # it when its cache is cold (a fresh install, an upgraded kernel): seconds that are setup, not
            # the plan's (a cold cache once made a 0.5 s TrajOpt plan a 3 s timeout). A plan with its
            # budget already spent builds the problem, evaluates and checks its first trajectory and stops:
            # it calls the kernels, untimed, and its result is dropped (its own generator: the timed plan
            # draws what it would have drawn)
            planner.plan(P, None, np.random.default_rng(0), TimeBudget(0.0))
            _WARMED.add(planner_name)
            row["setup_time"] = time.perf_counter() - t0
        rng = np.random.default_rng(stable_hash(f"{files.problem_set}/{files.name}"))  # the same for every planner
        t, cpu = time.perf_counter(), time.process_time()
        result = planner.plan(P, None, rng, TimeBudget(timeout))
        elapsed, cpu = time.perf_counter() - t, time.process_time() - cpu
        W = np.asarray(result.waypoints, dtype=float)
        row.update(
            time=elapsed,
            planner_status=result.status,
            iterations=int(result.iterations),
            # "cpu": the worker's CPU time in Planner.plan (on a shared machine, less inflated than wall)
            timings={**{k: float(v) for k, v in result.timings.items()}, "cpu": cpu},
            violations={k: float(v) for k, v in result.violations.items()},
            trajectory=W.tolist(),
            path_length=float(np.linalg.norm(np.diff(W, axis=0), axis=1).sum()),
        )
        margin = planner_margin(planner, P)
        if timeout is None:  # the planner's own time limit, if it has one
            timeout = getattr(getattr(planner, "options", None), "timeout", None)
        late = timeout is not None and elapsed > timeout
        if result.status != PlanResult.CONVERGED:
            if min(start_m, goal_m) < margin - 1e-9:
                reason = "start or goal within the planner's margin"
            elif result.status == PlanResult.TIMEOUT or (
                result.status == PlanResult.FAILURE and timeout is not None and elapsed >= 0.9 * timeout
            ):
                reason = "timeout"
            else:
                reason = "planner failed"
        elif late:
            reason = "timeout"
        elif np.abs(W[0] - P.start).max() > 1e-6 or np.abs(W[-1] - P.goal).max() > 1e-6:
            reason = "misses the start or goal"
        else:
            c = oracle.clearances(problem, W)  # the independent check: coal, swept, true primitives
            row.update(true_clearance=float(c.scene.min()), self_clearance=float(c.self.min()))
            if c.scene.min() >= 0 and c.self.min() >= 0:
                reason = "solved"
            elif (scene_clearance(robot, W, problem.scene).min() < 0) or (self_clearance(robot, W).min() < 0):
                reason = "collides at a waypoint"
            else:
                reason = "collides between waypoints"
        row.update(status=STATUS_CODE[reason], reason=reason, success=reason == "solved")
    except Exception as exc:  # recorded, and retried on a re-run
        row.update(
            error=error_message(exc),
            status=STATUS_CODE["crash"],
            reason="crash",
            success=False,
            setup_time=time.perf_counter() - t0,
        )
    return _finish(row, peak_memory_mb)


def _finish(row: dict, peak_memory_mb) -> dict:
    row["peak_memory_mb"] = peak_memory_mb()
    return row


def plan_error_row(job: PlanJob, exc: BaseException) -> dict:
    """The row of a plan that failed outside :func:`run_plan` (e.g. its worker died)."""
    from blind_cli.benchmark.worker import error_message

    return {
        "problem_set": job.problem.problem_set,
        "problem": job.problem.name,
        "planner": job.planner,
        "success": False,
        "status": STATUS_CODE["crash"],
        "reason": "crash",
        "error": error_message(exc),
        "waypoints": job.waypoints,
    }


# --- the benchmark ---------------------------------------------------------------------------------


@dataclass
class PlanBenchmark:
    """What one ``blind plan-benchmark`` command runs."""

    directory: Path
    problems: list[ProblemFiles]
    planners: dict[str, dict]  # label -> options
    waypoints: int
    safe_distance: float
    timeout: float | None
    mesh_boxes: bool
    robot: RobotFiles | None
    configs: dict[str, str]  # label -> config hash (before the problem's own digest)
    digests: dict[tuple[str, str], str]  # (set, problem) -> content digest

    def key(self, job: PlanJob) -> str:
        """What a plan is stored under: the planner's settings and the problem's content."""
        return _digest(
            {"config": self.configs[job.planner], "problem": self.digests[(job.problem.problem_set, job.problem.name)]}
        )

    def jobs(self) -> list[PlanJob]:
        """Problem-major, so an interrupted run leaves every planner with about as many problems."""
        return [
            PlanJob(p, label, options, self.waypoints, self.safe_distance, self.timeout, self.mesh_boxes, self.robot)
            for p in self.problems
            for label, options in self.planners.items()
        ]


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


def robot_digest(robot) -> str:
    """The robot's kinematics and collision model as the planner and the oracle see them."""
    q = np.clip(np.zeros(robot.dof), robot.lower, robot.upper)
    h = hashlib.sha256()
    for a in (
        robot.sphere_radii,
        robot.sphere_centers(q[None]),
        robot.fk(q),
        robot.lower,
        robot.upper,
        np.asarray(robot.self_pairs),
    ):
        h.update(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes())
    h.update(",".join(robot.sphere_links).encode())
    return h.hexdigest()[:16]


def _parse_value(text: str):
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def parse_settings(settings: list[str], planners: list[str]) -> dict[str, dict]:
    """``--set PLANNER.OPTION=VALUE`` (VALUE read as YAML) into options per planner."""
    out: dict[str, dict] = {p: {} for p in planners}
    for s in settings or []:
        key, sep, value = s.partition("=")
        planner, dot, option = key.partition(".")
        if not sep or not dot or not option:
            raise BlindError(f"--set {s!r}: expected PLANNER.OPTION=VALUE (e.g. ompl.planner=PRM)")
        if planner not in out:
            raise BlindError(f"--set {s!r}: {planner!r} is not one of --planners ({', '.join(planners)})")
        out[planner][option] = _parse_value(value)
    return out


def prepare(
    problems_dir: Path,
    planners: str,
    output: Path,
    *,
    timeout: float | None = None,
    waypoints: int = 21,
    safe_distance: float = 0.02,
    settings: list[str] | None = None,
    sets: list[str] | None = None,
    limit: int | None = None,
    mesh_boxes: bool = False,
    robot_urdf: Path | None = None,
    robot_srdf: Path | None = None,
) -> PlanBenchmark:
    """Resolve the command's options: problems, planners and their validated options, the keys."""
    from blind_cli import registry
    from blind_cli.benchmark.store import ResultsStore
    from blind_cli.scenario import validate_plugin_options
    from blind_cli.world.problems import load_robot

    names = [p.strip() for p in planners.split(",") if p.strip()]
    if not names:
        raise BlindError("--planners: no planner given")
    if len(set(names)) != len(names):
        raise BlindError(f"--planners: a planner is listed twice ({planners})")
    if timeout is not None and timeout <= 0:
        raise BlindError(f"--timeout: must be positive, got {timeout}")
    if waypoints < 3:
        raise BlindError(f"--waypoints: at least 3, got {waypoints}")
    problems = find_problems(problems_dir, sets, limit)
    robot_files = None
    if robot_srdf is not None and robot_urdf is None:
        raise BlindError("--robot-srdf: needs --robot-urdf (the model the SRDF goes with)")
    if robot_urdf is not None:
        for flag, path in (("--robot-urdf", robot_urdf), ("--robot-srdf", robot_srdf)):
            if path is not None and not Path(path).is_file():
                raise BlindError(f"{flag} {path}: file not found")
        robot_files = RobotFiles(
            str(Path(robot_urdf).resolve()), None if robot_srdf is None else str(Path(robot_srdf).resolve())
        )
    options = parse_settings(settings or [], names)
    first = problems[0]
    resolved: dict[str, dict] = {}
    for name in names:
        cls = registry.get("planners", name)  # an unknown name fails here, listing the installed ones
        model = getattr(cls, "Options", None)
        if (
            timeout is not None
            and model is not None
            and "timeout" in model.model_fields
            and "timeout" not in options[name]
        ):
            options[name]["timeout"] = float(timeout)  # a planner with its own time limit gets --timeout
        scenario = problem_scenario(first, name, options[name], waypoints, safe_distance, mesh_boxes, robot_files)
        checked = validate_plugin_options(scenario, "planners", scenario.planner, f"--set {name}")
        resolved[name] = checked.model_dump(mode="json") if checked is not None else {}
    robot = load_robot(
        problem_scenario(first, names[0], options[names[0]], waypoints, safe_distance, mesh_boxes, robot_files)
    )
    model = robot_digest(robot)
    configs = {
        n: _digest(
            {
                "planner": n,
                "options": resolved[n],
                "waypoints": waypoints,
                "safe_distance": safe_distance,
                "timeout": timeout,
                "mesh_boxes": mesh_boxes,
                "robot": model,
            }
        )
        for n in names
    }
    digests = {(p.problem_set, p.name): p.digest() for p in problems}
    ResultsStore.create(output, "plan-benchmark", PLAN_STATUS).close()  # a foreign store fails before any work
    return PlanBenchmark(
        Path(output), problems, options, waypoints, safe_distance, timeout, mesh_boxes, robot_files, configs, digests
    )


def run(bench: PlanBenchmark, jobs: int | None = None, console=None, progress: bool = True) -> list[dict]:
    """Every plan of ``bench`` not already in the store; then the summary (printed and written)."""
    from blind_cli.benchmark.executors import WorkerDied, execute
    from blind_cli.benchmark.store import Experiment, ResultsStore

    with ResultsStore.create(bench.directory, "plan-benchmark", PLAN_STATUS) as store:
        sets = sorted({p.problem_set for p in bench.problems})
        exp_ids = {
            s: store.experiment_id(
                Experiment(
                    s,
                    _digest({"set": s, "configs": bench.configs}),
                    None,
                    "oracle",
                    0,
                    json.dumps(
                        {
                            "problem_set": s,
                            "waypoints": bench.waypoints,
                            "timeout": bench.timeout,
                            "safe_distance": bench.safe_distance,
                            **({"robot": vars(bench.robot)} if bench.robot is not None else {}),
                        }
                    ),
                )
            )
            for s in sets
        }
        planner_ids = {
            n: store.planner_id(n, {"options": o, "config_hash": bench.configs[n]}) for n, o in bench.planners.items()
        }
        finished = store.finished_plans()
        all_jobs = bench.jobs()
        todo = [j for j in all_jobs if (j.problem.problem_set, j.problem.name, j.planner, bench.key(j)) not in finished]
        keys = [(j.problem.problem_set, j.problem.name, j.planner, bench.key(j)) for j in all_jobs]
        store.set_meta("last_plan_run", {"keys": keys})
        if console is not None:
            console.print(
                f"[bold]plan-benchmark[/] · {len(bench.problems)} problems ({', '.join(sets)}) × "
                f"{len(bench.planners)} planners ({', '.join(bench.planners)}) · {bench.waypoints} waypoints"
                + (f" · robot {bench.robot.urdf}" if bench.robot is not None else "")
                + f" · timeout {bench.timeout if bench.timeout is not None else 'planner default'} · "
                f"{len(all_jobs) - len(todo)} plans already in {store.path}, {len(todo)} to run"
            )
        log = open(bench.directory / "plan-benchmark.log", "a", encoding="utf-8")
        bar = _Progress(bench, len(todo), console if progress else None)
        done = 0
        try:
            with bar:
                for job, row in execute(todo, "process", jobs, None, work=run_plan, failed=plan_error_row):
                    row.update(
                        config_hash=bench.key(job),
                        problem_set=job.problem.problem_set,
                        problem=job.problem.name,
                        planner=job.planner,
                    )
                    store.insert_plan(row, exp_ids[job.problem.problem_set], planner_ids[job.planner])
                    done += 1
                    bar.advance(row)
                    t = row.get("time")
                    log.write(
                        f"{job.problem.problem_set}/{job.problem.name} {job.planner}: {row['reason']}"
                        + (f" in {t:.3f} s" if t is not None else "")
                        + (f" ({row['error']})" if row.get("error") else "")
                        + "\n"
                    )
                    log.flush()
        except KeyboardInterrupt:
            if console is not None:
                console.print(
                    f"[yellow]interrupted: {done} plans finished in this run are stored; "
                    "run the same command again to resume[/]"
                )
            raise
        except WorkerDied as exc:
            raise WorkerDied(
                f"{exc}: {done} plans finished in this run are stored in {store.path}; "
                "run the same command again to resume"
            ) from None
        finally:
            log.close()
        wanted = set(keys)
        rows = [r for r in store.plans() if (r["problem_set"], r["problem"], r["planner"], r["config_hash"]) in wanted]
    summary = summarise(rows, list(bench.planners))
    write_summary(bench.directory, rows, summary, console)
    return summary


class _Progress(LiveBar):
    """The live bar, and one line per planner with its solved count."""

    def __init__(self, bench: PlanBenchmark, todo: int, console):
        super().__init__(todo, console)
        self.solved, self.ran = dict.fromkeys(bench.planners, 0), dict.fromkeys(bench.planners, 0)
        if self.progress is not None:
            per = todo // max(1, len(bench.planners))
            self.tasks = {n: self.progress.add_task(n, total=per, stats="") for n in bench.planners}

    def advance(self, row: dict) -> None:
        n = row["planner"]
        self.ran[n] += 1
        self.solved[n] += int(bool(row["success"]))
        if self.progress is not None:
            self.progress.update(self.tasks[n], advance=1, stats=f"[green]{self.solved[n]} solved[/] of {self.ran[n]}")
            self.progress.advance(self.total)


# --- the summary -----------------------------------------------------------------------------------


def summarise(rows: list[dict], planners: list[str]) -> list[dict]:
    """Per (problem set, planner): problems, solved, median and 90th-percentile time of the solved
    plans (and their median CPU time), and how many failed for each reason."""
    out = []
    for s in sorted({r["problem_set"] for r in rows}):
        for n in planners:
            mine = [r for r in rows if r["problem_set"] == s and r["planner"] == n]
            if not mine:
                continue
            times = np.array([r["time"] for r in mine if r["success"]], dtype=float)
            cpu = [c for c in (cpu_time(r) for r in mine if r["success"]) if c is not None]
            reasons: dict[str, int] = {}
            for r in mine:
                if not r["success"]:
                    reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
            out.append(
                {
                    "problem_set": s,
                    "planner": n,
                    "problems": len(mine),
                    "solved": int(len(times)),
                    "median_time": float(np.median(times)) if len(times) else None,
                    "p90_time": float(np.percentile(times, 90)) if len(times) else None,
                    "median_cpu_time": float(np.median(cpu)) if cpu else None,
                    "failures": dict(sorted(reasons.items(), key=lambda kv: -kv[1])),
                }
            )
    return out


def cpu_time(row: dict) -> float | None:
    """A plan's CPU time in Planner.plan (stored among its timings; None in older stores)."""
    return (row.get("timings") or {}).get("cpu")


def _seconds(t: float | None) -> str:
    if t is None:
        return "—"
    return f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s"


def write_summary(directory: Path, rows: list[dict], summary: list[dict], console=None) -> None:
    """``summary.json``, ``summary.md`` (the table) and ``plans.csv`` (one row per plan)."""
    import csv

    (directory / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    lines = [
        "| problem set | planner | solved | median time (solved) | p90 time (solved) | median CPU (solved) | failures |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items()) or "—"
        lines.append(
            f"| {s['problem_set']} | {s['planner']} | {s['solved']}/{s['problems']} | "
            f"{_seconds(s['median_time'])} | {_seconds(s['p90_time'])} | {_seconds(s['median_cpu_time'])} | {fails} |"
        )
    (directory / "summary.md").write_text("\n".join(lines) + "\n")
    columns = [
        "problem_set",
        "problem",
        "planner",
        "success",
        "reason",
        "time",
        "cpu_time",
        "path_length",
        "start_clearance",
        "goal_clearance",
        "start_map_clearance",
        "goal_map_clearance",
        "true_clearance",
        "self_clearance",
        "planner_status",
        "iterations",
        "error",
    ]
    with open(directory / "plans.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([cpu_time(r) if c == "cpu_time" else r.get(c) for c in columns])
    if console is not None:
        from rich.table import Table

        table = Table("problem set", "planner", "solved", "median (solved)", "p90 (solved)", "CPU (solved)", "failures")
        for s in summary:
            table.add_row(
                s["problem_set"],
                s["planner"],
                f"{s['solved']}/{s['problems']}",
                _seconds(s["median_time"]),
                _seconds(s["p90_time"]),
                _seconds(s["median_cpu_time"]),
                ", ".join(f"{k} {v}" for k, v in s["failures"].items()) or "—",
            )
        console.print(table)
        console.print(
            f"wrote {directory / 'summary.md'}, summary.json, plans.csv and results.sqlite (Planner Arena tables)"
        )
