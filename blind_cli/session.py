"""Lifelong BLIND (ours): a session of consecutive problems of one task in which the learner keeps
what the person taught it.

Algorithm 1 starts every problem from the base costs. In a session, problem n's learner starts
instead from the evidence of problems 1 … n−1: every critique the person gave (D+ and D−) and
every accepted guidance (all its edges D+), laid onto problem n's connected roadmap G'. The task
model's vertices and edges keep their ids from problem to problem (G' adds only a start and a
goal, always vertices V and V+1), and with ``roadmap.register_demos`` every demonstration is moved
onto the box the sensor saw, so an edge labelled on one box is the same motion relative to the
next. An edge of a past guidance is therefore found on the new G' by its two vertex ids; an edge
from the old start (or to the old goal) is found when the new start (goal) connects to the same
vertex, and is dropped otherwise.

What a learner does with the evidence is its own (:class:`Recalls`): BIRL samples its posterior
given all of it (the Bayesian reading of one reward shared by the task), P-BLIND keeps its
penalties, R-BLIND learns nothing. The evidence comes only from :meth:`Critique.labels` and the
guidance (stored per query in the benchmark's rows), never from the true scene, and a session's
problem n depends on problems 1 … n−1 only through those rows: resuming from stored rows is the
same as running on.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from blind_cli.contracts import Guidance, Labels
from blind_cli.roadmap import ConnectedRoadmap


@dataclass(frozen=True)
class Route:
    """One labelled guidance of an earlier problem: its vertices (ids in G', the same in every
    problem's G') and the label of each edge between them (True: good)."""

    vertices: np.ndarray  # (K,) int
    good: np.ndarray  # (K-1,) bool
    accepted: bool
    labelled: np.ndarray | None = None  # (K-1,) bool: which edges the person said anything of; None: all


@dataclass
class Memory:
    """The evidence a session carries: every labelled guidance of the problems so far, in order."""

    routes: list[Route] = field(default_factory=list)

    def add(self, guidance: Guidance, labels: Labels, good: np.ndarray) -> None:
        self.routes.append(
            Route(np.asarray(guidance.vertices, dtype=np.int64), np.asarray(good, dtype=bool), bool(labels.accepted))
        )

    def add_rows(self, query_rows: Iterable[dict[str, Any]]) -> None:
        """The evidence of one finished problem, from its stored query rows (what the benchmark
        keeps: the guidance's vertices and the label of each of its edges)."""
        for q in query_rows:
            c = q.get("critique") or {}
            vertices = c.get("roadmap_vertices")
            if vertices is None or c.get("unit") != "guidance edge":
                continue
            said = c.get("labelled")  # a person who stopped at the first bad edge: the rest is no evidence
            self.routes.append(
                Route(
                    np.asarray(vertices, dtype=np.int64),
                    np.asarray(c["good"], dtype=bool),
                    bool(q["accepted"]),
                    None if said is None else np.asarray(said, dtype=bool),
                )
            )

    def on(self, g: ConnectedRoadmap) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        """The routes laid onto ``g``: per route (edge ids in g, their labels, accepted), the
        edges ``g`` has no counterpart of left out (a route with none is left out)."""
        index = {(int(a), int(b)): e for e, (a, b) in enumerate(g.edges)}
        out = []
        for r in self.routes:
            ids = [index.get((int(a), int(b)), -1) for a, b in zip(r.vertices[:-1], r.vertices[1:])]
            keep = np.array([i >= 0 for i in ids], dtype=bool)
            if r.labelled is not None:
                keep &= r.labelled
            if keep.any():
                out.append((np.asarray(ids, dtype=np.int64)[keep], r.good[keep], r.accepted))
        return out


#: what ``--session`` carries unless told: the edge prior and the learned cells (docs/experiments.md 2026-12-22n)
DEFAULT_CARRY = "prior=0.5,phantom=0.1"


@dataclass(frozen=True)
class Carry:
    """What a session carries from problem to problem (``blind benchmark --session --carry``)."""

    evidence: bool = True  # learners that can recall start from the earlier labels
    prior_weight: float = 0.0  # > 0: every learner's base cost gets the session's edge prior
    risk_weight: float = 0.0  # > 0: every learner's base cost gets the session's edge risk (:func:`edge_risk`)
    phantom: float = 0.0  # > 0: the planner's map gets the cells earlier critiques blame this much (blind_cli.phantom)

    @classmethod
    def parse(cls, text: str) -> Carry:
        """``evidence``, ``prior=W``, ``risk=W``, comma-separated, or ``none``."""
        from blind_cli.errors import BlindError

        evidence, weights = False, {"prior": 0.0, "risk": 0.0, "phantom": 0.0}
        for part in [p.strip() for p in text.split(",") if p.strip()]:
            name, _, value = part.partition("=")
            if name == "evidence" and not value:
                evidence = True
            elif name in weights:
                try:
                    weights[name] = float(value)
                except ValueError:
                    weights[name] = -1.0
                if not weights[name] > 0:
                    raise BlindError(f"--carry: {name}=W needs a weight W > 0, got {value!r}")
            elif name != "none":
                raise BlindError(
                    f"--carry: unknown part {part!r}; expected evidence, prior=W, risk=W, phantom=W or none"
                )
        return cls(evidence, weights["prior"], weights["risk"], weights["phantom"])

    def text(self) -> str:
        parts = (
            (["evidence"] if self.evidence else [])
            + ([f"prior={self.prior_weight:g}"] if self.prior_weight else [])
            + ([f"risk={self.risk_weight:g}"] if self.risk_weight else [])
            + ([f"phantom={self.phantom:g}"] if self.phantom else [])
        )
        return ",".join(parts) or "none"


@runtime_checkable
class Recalls(Protocol):
    """A learner that can start a problem from the evidence of earlier ones: ``recall`` is called
    right after ``reset`` with the routes of :meth:`Memory.on` and returns the first costs."""

    def recall(self, roadmap: ConnectedRoadmap, routes: list[tuple[np.ndarray, np.ndarray, bool]]) -> np.ndarray: ...


def edge_prior(g: ConnectedRoadmap, routes: list[tuple[np.ndarray, np.ndarray, bool]], weight: float) -> np.ndarray:
    """(E,) ``weight`` · −log P(edge good | the session's labels of it): each edge's chance of being
    labelled good is Beta(1, 1) a priori, so an edge never labelled costs weight · log 2, one
    labelled good n times out of n costs less, one labelled bad more. Added to the base cost, the
    first guidance of a new problem is the route most likely to be good edge by edge."""
    n, good = np.zeros(g.n_edges), np.zeros(g.n_edges)
    for edges, labels, _ in routes:
        np.add.at(n, edges, 1.0)
        np.add.at(good, edges, labels.astype(float))
    return -weight * np.log((good + 1.0) / (n + 2.0))


RISK_CLASSES = ("start or goal", "within a demonstration", "across demonstrations")
RISK_STRENGTH = 2.0  # s: how many labels of its own an edge needs to outweigh its class


def edge_class(g: ConnectedRoadmap) -> np.ndarray:
    """(E,) index into :data:`RISK_CLASSES`: an edge from the start or into the goal, one between
    consecutive keyposes of one demonstration, or a cross edge from one demonstration to another."""
    c = np.ones(g.n_edges, dtype=np.int64)
    c[(g.demo[g.edges[:, 0]] < 0) | (g.demo[g.edges[:, 1]] < 0)] = 0
    c[g.demo_switch] = 2
    return c


def edge_risk(
    g: ConnectedRoadmap, routes: list[tuple[np.ndarray, np.ndarray, bool]], weight: float
) -> tuple[np.ndarray, np.ndarray]:
    """(E,) ``weight`` · −log P(edge good | the session's labels), from a two-level model that
    transfers to edges never labelled, and the hazard per metre of each class.

    Each class c of :func:`edge_class` has a hazard λ_c per metre of end-effector motion: an edge
    of length ℓ is good with probability p₀ = exp(−λ_c ℓ) a priori, and λ_c is estimated from every
    label of the class so far, λ_c = (bad labels) / (1 m + labelled metres) (a Poisson rate; no
    labels: λ = 0, the base cost alone). An edge's own labels then move it from its class:
    P(good) = (s p₀ + good) / (s + n), a Beta prior of strength s = :data:`RISK_STRENGTH` around p₀.
    So a long jump between demonstrations, which the oracle calls bad far more often than a short
    step along one (`docs/experiments.md`), costs more on the next problem even if it was never
    labelled, and an edge called bad here costs more than its class."""
    n, good = np.zeros(g.n_edges), np.zeros(g.n_edges)
    for edges, labels, _ in routes:
        np.add.at(n, edges, 1.0)
        np.add.at(good, edges, labels.astype(float))
    cls, length = edge_class(g), g.edge_lengths
    hazard = np.array(
        [
            (n[cls == c] - good[cls == c]).sum() / (1.0 + (n[cls == c] * length[cls == c]).sum())
            for c in range(len(RISK_CLASSES))
        ]
    )
    p0 = np.exp(-hazard[cls] * length)
    return -weight * np.log((RISK_STRENGTH * p0 + good) / (RISK_STRENGTH + n)), hazard


class Carried:
    """A learner that starts each problem from a session's :class:`Memory` (Alg. 1 line 1 then
    continues as usual: its updates are the inner learner's). ``carry.evidence``: a learner that
    can (:class:`Recalls`) starts from the earlier problems' labels (R-BLIND cannot: it starts as
    without a session). ``carry.prior_weight`` > 0: the base cost of every learner gets
    :func:`edge_prior`."""

    def __init__(self, learner, memory: Memory, carry: Carry = Carry()):
        self.learner, self.memory = learner, memory
        self.evidence, self.prior_weight, self.risk_weight = carry.evidence, carry.prior_weight, carry.risk_weight
        self.recalled = 0  # routes laid onto the last problem's G'
        self.hazard: np.ndarray | None = None  # per class of edge_class, of the last problem (risk)

    def reset(self, g: ConnectedRoadmap, rng: np.random.Generator) -> np.ndarray:
        routes = self.memory.on(g)
        if self.prior_weight > 0 and routes:
            g.prior = edge_prior(g, routes, self.prior_weight)
        if self.risk_weight > 0 and routes:
            risk, self.hazard = edge_risk(g, routes, self.risk_weight)
            g.prior = risk if g.prior is None else g.prior + risk
        costs = self.learner.reset(g, rng)
        if not (self.evidence and routes and isinstance(self.learner, Recalls)):
            self.recalled = 0
            return costs
        self.recalled = len(routes)
        return self.learner.recall(g, routes)

    def update(self, g: ConnectedRoadmap, guidance: Guidance, labels: Labels) -> np.ndarray:
        return self.learner.update(g, guidance, labels)

    def __getattr__(self, name):  # stats, weights, options: the inner learner's
        return getattr(self.learner, name)
