"""Shortest paths on the DAG by dynamic programming in reverse topological order (Bellman's
equation on a DAG, paper Sec. III-B), where negative edge costs are fine: vertex heights, the
level-by-level schedule :class:`LevelDP` and :func:`cost_to_go`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from blind_cli.errors import RoadmapError

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.roadmap.connected import ConnectedRoadmap


def out_csr(n: int, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Out-edge CSR: edge ids sorted by source (stable), and row pointers (n+1,)."""
    out_edges = np.argsort(edges[:, 0], kind="stable")
    out_ptr = np.concatenate([[0], np.cumsum(np.bincount(edges[:, 0], minlength=n))])
    return out_edges, out_ptr


def heights(n: int, edges: np.ndarray) -> np.ndarray:
    """(n,) longest number of edges from each vertex to a sink; raises on a cycle."""
    h = np.zeros(n, dtype=np.int64)
    if len(edges) == 0:
        return h
    src, dst = edges[:, 0], edges[:, 1]
    for _ in range(n + 1):  # relaxation converges in (longest path + 1) sweeps on a DAG
        new = h.copy()
        np.maximum.at(new, src, h[dst] + 1)
        if np.array_equal(new, h):
            return h
        h = new
    raise RoadmapError("the roadmap graph has a cycle; its edges must go forward in time")


@dataclass(frozen=True)
class LevelDP:
    """Cost-to-go by topological LEVELS: every vertex of height h (longest path to a sink) only
    depends on vertices of lower height, so a whole level is one numpy step.

    Vertices are laid out by height ("level order", ``pos[v]``) and edges by source in that order
    (``perm``), so each level is a contiguous slice; the minimum over out-edges is
    ``np.minimum.reduceat``. Costs may be one column (E,) or C columns (E,C) at once (MCMC chains).
    """

    pos: np.ndarray  # (V,) level-order position of each vertex
    perm: np.ndarray  # (E,) edge ids in level order
    dst_pos: np.ndarray  # (E,) level-order position of the destination of perm[i]
    blocks: tuple  # per height h >= 1: (v0, v1, e0, e1, reduceat offsets relative to e0)
    goal_pos: int

    @classmethod
    def build(cls, n: int, edges: np.ndarray, goal: int) -> LevelDP:
        h = heights(n, edges)
        by_level = np.lexsort((np.arange(n), h))
        pos = np.empty(n, dtype=np.int64)
        pos[by_level] = np.arange(n)
        perm = np.lexsort((np.arange(len(edges)), pos[edges[:, 0]])) if len(edges) else np.zeros(0, np.int64)
        src_pos = pos[edges[perm, 0]]
        level_starts = np.searchsorted(h[by_level], np.arange(h.max() + 2))
        blocks = []
        for level in range(1, h.max() + 1):
            v0, v1 = level_starts[level], level_starts[level + 1]
            e0, e1 = np.searchsorted(src_pos, [v0, v1])
            offsets = np.searchsorted(src_pos[e0:e1], np.arange(v0, v1))
            blocks.append((int(v0), int(v1), int(e0), int(e1), offsets))
        return cls(pos, perm, pos[edges[perm, 1]], tuple(blocks), int(pos[goal]))

    def values(self, costs_sorted: np.ndarray) -> np.ndarray:
        """Cost-to-go in level order, from edge costs already in level order (``costs[perm]``).

        C(goal) = 0; C(v) = min over out-edges (v,u) of c(v,u) + C(u); +inf where the goal cannot
        be reached (dead vertices). Bellman's equation on a DAG, paper Sec. III-B.
        """
        values = np.full((len(self.pos),) + costs_sorted.shape[1:], np.inf)
        values[self.goal_pos] = 0.0
        for v0, v1, e0, e1, offsets in self.blocks:
            q = costs_sorted[e0:e1] + values[self.dst_pos[e0:e1]]
            values[v0:v1] = np.minimum.reduceat(q, offsets, axis=0)
        return values


def check_costs(g: ConnectedRoadmap, costs: np.ndarray) -> np.ndarray:
    costs = np.asarray(costs, dtype=float)
    if costs.shape[:1] != (g.n_edges,) or costs.ndim > 2:
        raise ValueError(f"edge costs must have shape ({g.n_edges},) or ({g.n_edges}, C), got {costs.shape}")
    if not np.isfinite(costs).all():
        raise ValueError("edge costs must be finite")
    return costs


def cost_to_go(g: ConnectedRoadmap, costs: np.ndarray) -> np.ndarray:
    """(V,) (or (V,C)) least cost from every vertex to the goal under edge ``costs``; +inf when dead."""
    costs = check_costs(g, costs)
    return g.dp.values(costs[g.dp.perm])[g.dp.pos]
