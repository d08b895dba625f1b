"""The benchmark's worker: one (problem, method) episode from picklable arguments to a plain row.

:func:`run_episode` takes only picklable arguments (the validated scenario the parent loaded, so a
scenario file edited during a run changes nothing; paths, names, numbers), builds everything itself
(OMPL and coal objects do not pickle), runs Algorithm 1 and returns a plain dict. Its generators are
derived from (problem seed, method) alone (:class:`~blind_cli.loop.EpisodeStreams`), so the results
are the same whatever the executor and the number of workers.
"""

from __future__ import annotations

import os
import socket
import sys
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from blind_cli.errors import BlindError
from blind_cli.loop import EpisodeStreams
from blind_cli.scenario import Scenario


@dataclass(frozen=True)
class EpisodeJob:
    """One (problem, method) episode, as the picklable arguments of :func:`run_episode`."""

    scenario: Scenario
    roadmap_path: str | None
    method: str
    seed: int
    max_queries: int
    critic: str | None
    critic_options: dict | None = None  # laid over the scenario's critic options (``--critic-options``)

    def arguments(self) -> tuple:
        return (
            self.scenario,
            self.roadmap_path,
            self.method,
            self.seed,
            self.max_queries,
            self.critic,
            self.critic_options,
        )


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


def true_verdict(scenario: Scenario, problem, trajectory) -> tuple[bool, float]:
    """Is an accepted trajectory free on the TRUE scene, and its smallest true clearance (m)?

    The bookkeeping's own check, independent of the critic that accepted it: the oracle (swept
    volumes, the scenario's safety margin), whatever the critic was. A person, or a model of
    one, can accept a colliding trajectory; the oracle cannot, so with the oracle as critic this
    verdict is always "free"."""
    from blind_cli.methods import build_critic

    truth = build_critic(scenario, "oracle").review(problem, trajectory, None)
    return bool(truth.accepted), float(np.min(truth.clearance))


def run_episode(
    scenario: Scenario,
    roadmap_path: str | None,
    method: str,
    seed: int,
    max_queries: int,
    critic: str | None,
    critic_options: dict | None = None,
    carry=None,
    planning_map=None,
) -> dict[str, Any]:
    """Worker: sample problem ``seed``, run Algorithm 1 with ``method``, return the episode as plain data.
    ``carry``: in a session, wraps the method's learner so it starts from what earlier problems
    taught (:class:`blind_cli.session.Carried`); ``planning_map``: in a session, what the planner
    is told instead of the problem's PlanningProblem (the sensed map plus learned cells).

    ``success`` is an accepted trajectory that is free on the true scene (:func:`true_verdict`);
    an accepted colliding one is a failure, counted as ``unsafe``. An exception is returned as an
    error row (``error`` set), never raised: one bad episode does not stop the benchmark.
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "seed": int(seed),
        "method": method,
        "max_queries": int(max_queries),
        "success": False,
        "queries": 0,
        "error": None,
        "query_rows": [],
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    try:
        from blind_cli.loop import solve
        from blind_cli.methods import build_critic, build_method
        from blind_cli.record import query_record
        from blind_cli.roadmap import Roadmap
        from blind_cli.world.problems import load_robot, sample_problem

        m = build_method(scenario, method)  # the cheap things first: a bad option fails at once
        judge = build_critic(scenario, critic, critic_options)
        robot = load_robot(scenario)
        problem = sample_problem(scenario, robot, int(seed))
        if planning_map is not None:  # a session's learned additions to the planner's map (blind_cli.phantom)
            problem = replace(problem, planning=planning_map(problem.planning))
        roadmap = None
        if m.uses_roadmap:
            if roadmap_path is None:
                raise BlindError(f"method {method!r} needs a roadmap and none was given")
            roadmap = Roadmap.load(roadmap_path)
        setup = time.perf_counter() - t0
        learner = m.learner if m.uses_roadmap else None
        if carry is not None and learner is not None:
            learner = carry(learner)
        episode = solve(
            problem,
            m.planner,
            judge,
            int(max_queries),
            EpisodeStreams.of(seed, method),
            roadmap=roadmap,
            learner=learner,
            roadmap_spec=scenario.roadmap,
            method=method,
            second_look=scenario.critic.second_look,
        )
        t = episode.timings
        free, clearance = (
            true_verdict(scenario, problem, episode.final_trajectory) if episode.success else (False, None)
        )
        row.update(
            success=bool(episode.success and free),
            accepted=bool(episode.success),
            unsafe=bool(episode.success and not free),
            accepted_clearance=clearance,
            queries=len(episode.queries),
            total_time=t.get("total"),
            plan_time=t.get("plan"),
            learner_time=t.get("learner"),
            critic_time=t.get("critic"),
            guidance_time=t.get("guidance"),
            connect_time=t.get("connect"),
            setup_time=setup,
            query_rows=[query_record(q) for q in episode.queries],
        )
    except Exception as exc:  # recorded, and retried on a re-run
        row.update(
            error=error_message(exc), success=False, queries=0, query_rows=[], setup_time=time.perf_counter() - t0
        )
    row["peak_memory_mb"] = peak_memory_mb()
    return row


def error_row(job: EpisodeJob, exc: BaseException) -> dict:
    """The row of an episode that failed outside ``run_episode``: recorded, retried on a re-run."""
    return {
        "seed": job.seed,
        "method": job.method,
        "max_queries": job.max_queries,
        "success": False,
        "queries": 0,
        "error": error_message(exc),
        "query_rows": [],
    }
