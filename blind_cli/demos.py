"""Demonstrations for the task model G (paper Sec. IV, Fig. 3a).

"To create the task-model graph G we generated 10 environments with the aforementioned
procedure and used [a planner] only with the incomplete sensed information to generate 10
trajectories." Here: N training problems (seeds disjoint from the benchmark's test seeds), each
planned with OMPL against its SENSED map only (the planner is handed ``problem.planning``), and
the roadmap built from the trajectories by :meth:`blind_cli.roadmap.Roadmap.from_demos`.

A demonstration planned on the sensed map may still hit the part of the box the sensor never saw:
such demos are kept (the paper's roadmap is built the same way, and its misleading guidance is what
the critiques correct) and counted in the roadmap's metadata, ``demos_colliding_with_truth``.

Vetted demonstrations (``roadmap.vet``, ours): every planned demo is shown to the scenario's critic
in its OWN training scene, the way a person would watch a demonstration before teaching with it,
and G is built from the first ``demos`` accepted ones in slot order. The builder gets the critic's
verdict only, never the training scene's geometry. Slots are then planned in batches of ``demos``
until enough were accepted or ``vet_slots`` were tried; which demos are kept depends on the slot
order alone, not on the number of workers.

Work, not time. Each OMPL solve of a demo stops after ``roadmap.demo_checks`` validity checks (counted
as OMPL makes them), not after a number of seconds, so which demos succeed, and the paths they take,
do not depend on the machine's speed or load; ``roadmap.demo_timeout`` is a wall-clock backstop only
(and the bound for PRM and PRMstar, see :mod:`blind_cli.planners.ompl`). :data:`DEMOS_VERSION` names
this procedure in the roadmap cache key: a change that plans other demos from the same settings bumps it.

Seeds. Demo i first tries the i-th training seed; when its plan fails (timeout, a start or goal invalid
on the sensed map, no problem sampled) it retries with the (i + N)-th, then the (i + 2N)-th: which seeds a
demo uses never depends on the other demos or on the number of workers. Every attempt re-seeds
OMPL's process-wide generator with its own problem seed before it plans (``reseed``, see
:mod:`blind_cli.planners.ompl`), so it depends on that seed alone, not on the demos its worker
planned before, and the roadmap is the same for any ``jobs`` and any load — unless the wall-clock
backstop stops a solve.

Workers. A pool of ``jobs`` processes forked from one forkserver plans the slots; the server has
loaded, once, every compiled function a demo calls (:mod:`blind_cli.warmup`), so a worker starts in
milliseconds and a demo costs its own work only (docs/experiments.md: a worker forked per demo
cost ~25 ms of CPU more per demo, fork and exit, than the demo's OMPL solve).
"""

from __future__ import annotations

import resource
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from blind_cli.errors import BlindError
from blind_cli.scenario import Scenario

#: What the demos' forkserver loads once, before it forks the workers: the main module (else every
#: worker runs it again: for ``blind``, the whole CLI's imports) and, by :mod:`blind_cli.warmup`, every
#: compiled function a demo calls and the default scenario's robot.
DEMO_PRELOAD = ("__main__", "blind_cli.warmup")
#: The demo procedure's version, part of the roadmap cache key (2: solves bounded by validity checks;
#: 3: the planner's chord tolerance 1 mm, was 5 mm; 4: every attempt re-seeds OMPL, so a retried slot's
#: later attempts plan differently, and IK is compiled: starts and goals move by < 1e-12).
DEMOS_VERSION = 4
TRUTH_JOINT_STEP = 0.01  # rad; the truth check is finer than the planner's 0.02
TRUTH_POINT_STEP = 0.01  # m


@dataclass
class DemoAttempt:
    """One try of a demonstration slot on one problem seed, and how it ended."""

    seed: int
    status: str  # exact | invalid_start | invalid_goal | timeout | recheck_failed | no_problem | worker_died
    seconds: float
    message: str = ""


@dataclass
class Demo:
    """One demonstration slot: the path of its successful attempt (None if all failed) and how it went."""

    index: int
    path: np.ndarray | None  # (T+1, d)
    seed: int | None = None
    attempts: list[DemoAttempt] = field(default_factory=list)
    solve_seconds: float = 0.0  # OMPL solve, every attempt
    plan_seconds: float = 0.0  # the whole OMPL call (solve, simplify, re-check), every attempt
    check_seconds: float = 0.0  # validity checks on the sensed map within it
    seconds: float = 0.0  # the whole slot, problem sampling included
    cpu_seconds: float = 0.0  # CPU time of the slot in its worker process
    cpu_split: dict[str, float] = field(default_factory=dict)  # its CPU seconds: robot, problem, plan, vet, truth
    collides_with_truth: bool | None = None  # None: not planned, or rejected by the vetting critic (not checked)
    truth_clearance: float | None = None  # smallest swept sphere–obstacle distance in the TRUE scene (m)
    peak_memory_mb: float = 0.0  # largest resident set of the worker process
    accepted: bool | None = None  # the critic's verdict in the demo's own scene (roadmap.vet), else None
    frame: list | None = None  # (cx, cy, heading) of its sensed map's footprint (registration), None: none seen

    @property
    def status(self) -> str:
        return self.attempts[-1].status if self.attempts else "not_run"

    def record(self) -> dict:
        """JSON-ready summary (no path)."""
        return {
            "index": self.index,
            "seed": self.seed,
            "status": self.status,
            "attempts": [asdict(a) for a in self.attempts],
            "solve_seconds": self.solve_seconds,
            "plan_seconds": self.plan_seconds,
            "check_seconds": self.check_seconds,
            "seconds": self.seconds,
            "cpu_seconds": self.cpu_seconds,
            "cpu_split": self.cpu_split,
            "collides_with_truth": self.collides_with_truth,
            "truth_clearance": self.truth_clearance,
            "accepted": self.accepted,
            "peak_memory_mb": self.peak_memory_mb,
        }


class _Stopwatch:
    """Adds the CPU time since the previous call (or since it was made) to ``split[stage]``."""

    def __init__(self, split: dict[str, float]):
        self.split, self.last = split, time.process_time()

    def __call__(self, stage: str) -> None:
        now = time.process_time()
        self.split[stage] = self.split.get(stage, 0.0) + now - self.last
        self.last = now


def attempt_seeds(seeds: list[int], n_demos: int, index: int) -> list[int]:
    """The problem seeds demo ``index`` tries in order: seeds[index], seeds[index + N], ..."""
    return list(seeds[index::n_demos])


def training_seeds(scenario: Scenario, seed: int, count: int) -> list[int]:
    """``count`` training seeds starting from ``seed`` (the scenario's ``seeds.train`` by default)."""
    from blind_cli.world.problems import train_seeds

    shifted = scenario.model_copy(update={"seeds": scenario.seeds.model_copy(update={"train": int(seed)})})
    return [int(s) for s in train_seeds(shifted, count)]


def truth_check(scenario: Scenario, problem, path: np.ndarray) -> tuple[bool, float | None]:
    """Does the demo hit the TRUE scene? (collides, smallest swept clearance) — bookkeeping only,
    by the oracle's own check (coal, every primitive), a step finer than the planner's."""
    from blind_cli.critics.oracle import Oracle

    oracle = Oracle(Oracle.Options(max_joint_step=TRUTH_JOINT_STEP, max_point_step=TRUTH_POINT_STEP))
    least = float(oracle.clearances(problem, path).scene.min(initial=np.inf))
    return least < 0, (least if np.isfinite(least) else None)


def run_demo(scenario: Scenario, index: int, seeds: list[int]) -> Demo:
    """Plan demo slot ``index``: sample a problem, plan on its sensed map, retry with the next seed."""
    from blind_cli.planners.ompl import SensedValidity, plan_on_sensed_map
    from blind_cli.registration import footprint_frame
    from blind_cli.world.problems import load_robot, sample_problem

    t0 = time.perf_counter()
    spec = scenario.roadmap
    demo = Demo(index, None)
    cpu = _Stopwatch(demo.cpu_split)
    robot = load_robot(scenario)
    cpu("robot")
    for seed in seeds:
        t = time.perf_counter()
        try:
            problem = sample_problem(scenario, robot, seed)
        except BlindError as exc:  # e.g. no IK solution for this scene's start or goal
            demo.attempts.append(DemoAttempt(seed, "no_problem", time.perf_counter() - t, str(exc)))
            cpu("problem")
            continue
        cpu("problem")
        planning = problem.planning  # the planner sees the sensed map, nothing of the true scene
        validity = SensedValidity(robot, planning.sensed.boxes, 0.0, spec.check_resolution)
        plan = plan_on_sensed_map(
            planning,
            planning.start,
            planning.goal,
            scenario.planner.waypoints,
            validity,
            spec.demo_planner,
            spec.demo_timeout,
            seed,
            max_checks=spec.demo_checks,
            reseed=True,  # this attempt depends on its own seed alone, not on what the worker planned before
        )
        cpu("plan")
        demo.solve_seconds += plan.solve_seconds
        demo.plan_seconds += plan.seconds
        demo.check_seconds += validity.seconds
        demo.attempts.append(DemoAttempt(seed, plan.status, time.perf_counter() - t))
        if plan.path is not None:
            demo.path, demo.seed = plan.path, seed
            frame = footprint_frame(planning.sensed.occupied)
            demo.frame = None if frame is None else frame.tolist()
            if spec.vet:  # by the scenario's critic, or the oracle when that is a person
                from blind_cli.methods import build_automatic_critic

                demo.accepted = build_automatic_critic(scenario).review(problem, plan.path).accepted
                cpu("vet")
            if demo.accepted is not False:  # a rejected demo is never kept: its truth is not needed
                demo.collides_with_truth, demo.truth_clearance = truth_check(scenario, problem, plan.path)
                cpu("truth")
            break
    demo.seconds = time.perf_counter() - t0
    demo.cpu_seconds = sum(demo.cpu_split.values())
    demo.peak_memory_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return demo


def demo_slots(scenario: Scenario, n_demos: int, seed: int) -> list[tuple]:
    """(scenario, slot, its seeds) for every slot that may be planned: ``n_demos`` slots, or with
    ``roadmap.vet`` up to ``vet_slots`` of them (only as many as it takes are run)."""
    spec = scenario.roadmap
    slots = max(spec.vet_slots, n_demos) if spec.vet else n_demos
    seeds = training_seeds(scenario, seed, slots * (spec.demo_retries + 1))
    return [(scenario, i, attempt_seeds(seeds, slots, i)) for i in range(slots)]


def run_demos(scenario: Scenario, n_demos: int, seed: int, jobs: int = 1, progress=False) -> list[Demo]:
    """The demo slots, in index order, planned by a pool of ``jobs`` worker processes: all
    ``n_demos``, or with ``roadmap.vet`` batches of ``n_demos`` until ``n_demos`` were accepted (or a
    whole batch has planned none: more batches would fail as it did). ``progress``: a console to
    show progress on (True: rich's default console)."""
    from blind_cli.parallel import WorkerDied, imap_processes

    tasks = demo_slots(scenario, n_demos, seed)
    vet = scenario.roadmap.vet
    demos: list[Demo] = []
    bar = job = None
    if progress:
        from blind_cli.progress import progress as show_progress

        bar = show_progress(None if progress is True else progress)
        job = bar.add_task("accepted demos" if vet else "demos", total=n_demos, stats="")
        bar.start()
    try:
        for lo in range(0, len(tasks), n_demos):
            # a forkserver loads the compiled code once; its workers plan slot after slot (each
            # attempt re-seeds OMPL: what a worker planned before does not matter)
            for i, done in imap_processes(
                run_demo, tasks[lo : lo + n_demos], jobs, context="forkserver", preload=DEMO_PRELOAD
            ):
                try:
                    demos.append(done.result())
                except WorkerDied as exc:  # killed, out of memory: the slot planned nothing, the others go on
                    _, index, seeds = tasks[lo + i]
                    demos.append(Demo(index, None, attempts=[DemoAttempt(seeds[0], "worker_died", 0.0, str(exc))]))
                if bar is not None:
                    bar.update(
                        job,
                        completed=min(n_demos, sum(bool(d.accepted) for d in demos)) if vet else len(demos),
                        stats=_progress_note(demos, vet),
                    )
            if not vet or sum(bool(d.accepted) for d in demos) >= n_demos or all(d.path is None for d in demos):
                break
    finally:
        if bar is not None:
            bar.stop()
    return sorted(demos, key=lambda d: d.index)


def _progress_note(demos: list[Demo], vet: bool) -> str:
    failed = sum(d.path is None for d in demos)
    retried = sum(len(d.attempts) - 1 for d in demos)
    notes = [f"{len(demos)} planned, {sum(d.accepted is False for d in demos)} rejected"] if vet else []
    if retried or failed:
        notes.append(f"{retried} retried, {failed} failed")
    return " · ".join(notes)


def short_roadmap(metadata: dict) -> str | None:
    """A warning when G holds fewer demonstrations than asked for (vetting ran out of slots, or
    demos failed every attempt), else None; from the roadmap's metadata, so a cached one says it too."""
    asked, kept = metadata.get("demos_requested"), metadata.get("demos")
    if asked is None or kept is None or kept >= asked:
        return None
    if metadata.get("vetted"):
        why = (
            f"the critic accepted {metadata.get('demos_accepted')} of the {metadata.get('demos_planned')} planned "
            f"({metadata.get('demos_rejected')} rejected) in roadmap.vet_slots = {metadata.get('vet_slots')} slots; "
            f"raise roadmap.vet_slots"
        )
    else:
        why = f"{metadata.get('demos_failed')} failed every attempt; raise roadmap.demo_retries or roadmap.demo_checks"
    return f"the task model holds {kept} demonstrations, not the {asked} asked for (roadmap.demos): {why}"


def build_roadmap(scenario: Scenario, robot, n_demos: int, seed: int, jobs: int = 1, progress=False):
    """The task model G from ``n_demos`` demonstrations: (Roadmap, summary dict).

    ``robot`` builds the roadmap's vertices (FK of the demos); the workers load their own robot
    from the scenario. A demo whose every attempt failed is left out and reported; if none
    succeeded a :class:`BlindError` says why.
    """
    from blind_cli.preflight import PROBES, require_a_problem
    from blind_cli.roadmap import Roadmap

    if n_demos < 1:
        raise BlindError(f"--demos must be at least 1, got {n_demos}")
    t0 = time.perf_counter()
    # a region no IK reaches would otherwise cost every slot all its retries before the build fails
    require_a_problem(scenario, robot, training_seeds(scenario, seed, PROBES))
    demos = run_demos(scenario, n_demos, seed, jobs, progress)
    good = [d for d in demos if d.path is not None]
    if not good:
        statuses = sorted({a.status for d in demos for a in d.attempts})
        raise BlindError(
            f"{scenario.source or scenario.name}: no demonstration could be planned in "
            f"{scenario.roadmap.demo_retries + 1} attempts each (statuses: {', '.join(statuses)}); "
            f"try a larger roadmap.demo_checks or roadmap.demo_retries"
        )
    planned = len(good)
    if scenario.roadmap.vet:
        good = [d for d in good if d.accepted][:n_demos]
        if not good:
            raise BlindError(
                f"{scenario.source or scenario.name}: the critic accepted none of {planned} demonstrations "
                f"(roadmap.vet); try a larger roadmap.vet_slots or roadmap.vet: false"
            )
    colliding = sum(bool(d.collides_with_truth) for d in good)
    metadata = {
        "scenario": scenario.name,
        "seed": int(seed),
        "demo_planner": scenario.roadmap.demo_planner,
        "demo_seeds": [d.seed for d in good],
        "demos_colliding_with_truth": colliding,
        "demo_collides_with_truth": [bool(d.collides_with_truth) for d in good],
        "demo_truth_clearance": [d.truth_clearance for d in good],
        "demos_failed": len(demos) - planned,
        "vetted": scenario.roadmap.vet,
        "demos_requested": n_demos,
        "demos_planned": planned,
        "demos_accepted": sum(bool(d.accepted) for d in demos) if scenario.roadmap.vet else None,
        "demos_rejected": sum(d.accepted is False for d in demos) if scenario.roadmap.vet else None,
        "vet_slots": max(scenario.roadmap.vet_slots, n_demos) if scenario.roadmap.vet else None,
        "demo_frames": [d.frame for d in good],
    }
    roadmap = Roadmap.from_demos(
        [d.path for d in good if d.path is not None], robot, scenario.roadmap, metadata=metadata
    )
    solve = [d.solve_seconds for d in demos]
    planning = sum(d.plan_seconds for d in demos)
    summary = {
        "scenario": scenario.name,
        "seed": int(seed),
        "jobs": int(jobs),
        "n_requested": n_demos,
        "n_demos": len(good),
        "n_failed": len(demos) - planned,
        "n_planned": planned,
        "n_rejected": sum(d.accepted is False for d in demos),
        "vetted": scenario.roadmap.vet,
        "n_retried": sum(len(d.attempts) > 1 for d in demos),
        "n_vertices": int(roadmap.n_vertices),
        "n_edges": int(roadmap.n_edges),
        "demos_colliding_with_truth": colliding,
        "seconds": time.perf_counter() - t0,
        "median_solve_seconds": float(np.median(solve)),
        "worker_cpu_seconds": float(sum(d.cpu_seconds for d in demos)),
        "collision_check_share": float(sum(d.check_seconds for d in demos) / planning) if planning > 0 else 0.0,
        "peak_worker_memory_mb": max(d.peak_memory_mb for d in demos),
        "demos": [d.record() for d in demos],
    }
    return roadmap, summary
