"""Algorithm 1 of the paper (BLIND), for one problem, producing an :class:`Episode`.

::

    1  G' <- ConnectToRoadmap(G, start, goal)
    2  for i = 1 .. max_q:
    3      P <- GuidanceSearch(G')
    4      T <- GuidedMP(W, P, start, goal)
    5      if HumanAccepts(T): return T
    8      (D+, D-) <- Critique(T)
    9      Pr(R | D+, D-) <- BIRL(G', (D+, D-))
    10     G' <- UpdateRoadmap(Pr(R | D+, D-))
    11 return none

The same loop runs every method of Table I: P-TrajOpt has no roadmap (lines 1, 3 and 9–10 are
skipped and the planner is plain), R-BLIND's learner ignores the critique, P-BLIND's penalises,
BLIND's is BIRL. Every planner output is shown to the critic and counts as a query.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from blind_cli.contracts import Critic, Critique, Guidance, Learner, Planner, PlanResult, Problem, TimeBudget
from blind_cli.roadmap import ConnectedRoadmap, Roadmap, connect, guidance_search
from blind_cli.second_look import look_again

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.scenario import RoadmapSpec


def stable_hash(text: str) -> int:
    """A 64-bit hash of ``text`` that is the same in every process (unlike ``hash``)."""
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:8], "little")


@dataclass(frozen=True)
class EpisodeStreams:
    """The random streams of one episode: the planner's (IK seeds, restarts) and the learner's."""

    planner: np.random.Generator
    learner: np.random.Generator

    @classmethod
    def of(cls, seed: int, method: str) -> EpisodeStreams:
        """Episode (problem seed, method), from those two ONLY: ``blind solve`` and every benchmark
        worker, whatever the executor and order, draw the same streams. The planner's stream
        depends on the problem alone (common random numbers): on the same problem every method's
        first guided plan is the same, so two methods differ by what they learn, not by the
        planner's luck."""
        return cls(
            np.random.default_rng([int(seed), stable_hash("planner")]),
            np.random.default_rng([int(seed), stable_hash(method)]),
        )

    @classmethod
    def split(cls, rng: np.random.Generator) -> EpisodeStreams:
        """Two independent streams spawned from one generator."""
        return cls(*rng.spawn(2))


@dataclass
class Query:
    """One pass through lines 3–10: the guidance, the planner's answer, the critique."""

    index: int
    guidance: Guidance | None
    plan: PlanResult
    critique: Critique
    timings: dict[str, float] = field(default_factory=dict)  # guidance, plan, critic, learner (s)
    reviews: int = 1  # how often the person reviewed this proposal (more with a second look)


@dataclass(frozen=True)
class Learned:
    """What lines 9–10 made of one rejection: the edge costs before and after (None without a
    roadmap or a learner). A critic that explains itself to a person is told (:class:`Observer`)."""

    query: Query
    roadmap: ConnectedRoadmap | None
    before: np.ndarray | None  # (E,) the costs the query's guidance was searched on
    after: np.ndarray | None  # (E,) the costs the next guidance will be searched on
    learner: str = ""  # the learner's class name


@runtime_checkable
class Observer(Protocol):
    """A critic that wants to know what the learner did with its critique (to tell a person)."""

    def learned(self, step: Learned) -> None: ...


@dataclass
class Episode:
    """Everything that happened on one problem: every query, every label, timings."""

    method: str
    seed: int
    success: bool
    queries: list[Query]
    roadmap: ConnectedRoadmap | None = None
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def final_trajectory(self) -> np.ndarray | None:
        return self.queries[-1].plan.waypoints if self.success else None


def solve(
    problem: Problem,
    planner: Planner,
    critic: Critic,
    max_queries: int,
    streams: EpisodeStreams,
    roadmap: Roadmap | None = None,
    learner: Learner | None = None,
    roadmap_spec: RoadmapSpec | None = None,
    method: str = "blind",
    on_query: Callable[[Query], None] | None = None,
    plan_seconds: float | None = None,
    second_look: bool = False,
) -> Episode:
    """Run Algorithm 1 on ``problem``. The planner sees ``problem.planning`` only, within
    ``plan_seconds`` per plan (None: no limit); the learner sees the connected roadmap, the
    guidance and each critique's labels (:meth:`Critique.labels`), not what the critic measured.
    ``roadmap_spec`` (how to connect, which features) is required with a ``roadmap``.
    ``second_look``: the person is asked again before her answer is taken (:mod:`blind_cli.second_look`)."""
    plan_rng, learn_rng = streams.planner, streams.learner
    t0 = time.perf_counter()
    g = costs = None
    if roadmap is not None:
        if roadmap_spec is None:
            raise ValueError("solve: a roadmap needs its roadmap_spec (connect_k, features, register_demos, ...)")
        g = connect(roadmap, problem.planning, roadmap_spec)  # line 1
        costs = learner.reset(g, learn_rng) if learner is not None else np.zeros(len(g.edges))
    connect_s = time.perf_counter() - t0

    queries: list[Query] = []
    for i in range(max_queries):  # line 2
        t = {}
        tic = time.perf_counter()
        guidance = (
            guidance_search(g, costs, problem.planning.waypoints) if g is not None and costs is not None else None
        )  # line 3
        t["guidance"] = time.perf_counter() - tic

        tic = time.perf_counter()
        budget = TimeBudget(plan_seconds) if plan_seconds is not None else None
        result = planner.plan(problem.planning, guidance, plan_rng, budget=budget)  # line 4
        t["plan"] = time.perf_counter() - tic

        tic = time.perf_counter()
        critique, reviews = critic.review(problem, result.waypoints, guidance), 1  # lines 5 and 8
        if second_look:
            critique, more = look_again(critic, problem, result.waypoints, guidance, critique)
            reviews += more
        t["critic"] = time.perf_counter() - tic

        t["learner"] = 0.0
        before = None if costs is None else np.array(costs, dtype=float)  # a learner may update in place
        if not critique.accepted and learner is not None and g is not None and guidance is not None:
            tic = time.perf_counter()
            costs = learner.update(g, guidance, critique.labels())  # lines 9–10
            t["learner"] = time.perf_counter() - tic

        query = Query(i + 1, guidance, result, critique, t, reviews)
        queries.append(query)
        if on_query is not None:
            on_query(query)
        if not critique.accepted and isinstance(critic, Observer):
            critic.learned(Learned(query, g, before, costs, type(learner).__name__ if learner is not None else ""))
        if critique.accepted:  # line 6
            break

    success = bool(queries and queries[-1].critique.accepted)
    totals = {k: sum(q.timings[k] for q in queries) for k in ("guidance", "plan", "critic", "learner")}
    totals["connect"] = connect_s
    totals["total"] = time.perf_counter() - t0
    return Episode(method, problem.planning.seed, success, queries, g, totals)
