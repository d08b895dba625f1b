"""GuidanceSearch (Alg. 1 line 3): the least-cost start → goal path of G' as a
:class:`~blind_cli.contracts.Guidance`, its poses at timesteps of the trajectory. A path longer
than T+1 vertices: the best path of at most T edges is searched instead (exact)."""

from __future__ import annotations

import numpy as np

from blind_cli.contracts import Guidance
from blind_cli.errors import BlindError
from blind_cli.roadmap.connected import ConnectedRoadmap
from blind_cli.roadmap.dp import check_costs, cost_to_go


def guidance_timesteps(t: np.ndarray, T: int) -> np.ndarray:
    """Waypoint indices τ_k for path vertices with times ``t`` (K,): τ ≈ round(t·T), then made
    strictly increasing with τ_0 = 0 (start) and τ_{K-1} = T (goal). Needs K <= T+1."""
    K = len(t)
    if K > T + 1 or K < 2:
        raise ValueError(f"{K} guidance vertices cannot take distinct timesteps 0..{T}")
    k = np.arange(K)
    tau = np.clip(np.rint(np.clip(t, 0.0, 1.0) * T).astype(np.int64), k, T - (K - 1 - k))
    tau[0], tau[-1] = 0, T
    return np.maximum.accumulate(tau - k) + k  # tau_k - k non-decreasing  <=>  tau strictly increasing


def _walk(g: ConnectedRoadmap, costs: np.ndarray, values_next) -> tuple[list[int], list[int]]:
    """Follow argmin_e c(e) + C(dst e) from the start; ``values_next(step)`` gives the C to use."""
    v, vertices, edges, step = g.start, [g.start], [], 0
    while v != g.goal:
        out = g.out_of(v)
        e = int(out[np.argmin(costs[out] + values_next(step)[g.edges[out, 1]])])
        v = int(g.edges[e, 1])
        vertices.append(v)
        edges.append(e)
        step += 1
    return vertices, edges


def _hop_limited_values(g: ConnectedRoadmap, costs: np.ndarray, max_edges: int) -> list[np.ndarray]:
    """C_h(v): least cost to the goal with at most h edges, h = 0..max_edges (Bellman-Ford rounds)."""
    rows = np.flatnonzero(np.diff(g.out_ptr) > 0)
    ordered = g.out_edges
    c, dst = costs[ordered], g.edges[ordered, 1]
    table = [np.full(g.n_vertices, np.inf)]
    table[0][g.goal] = 0.0
    for _ in range(max_edges):
        nxt = np.full(g.n_vertices, np.inf)
        nxt[rows] = np.minimum.reduceat(c + table[-1][dst], g.out_ptr[rows])
        nxt[g.goal] = 0.0
        table.append(nxt)
    return table


def guidance_search(g: ConnectedRoadmap, costs: np.ndarray, n_waypoints: int) -> Guidance:
    """GuidanceSearch (Alg. 1 line 3): the least-cost start → goal path P under edge ``costs``.

    Its poses F_k are enforced at timesteps τ_k (:func:`guidance_timesteps`) of a trajectory of
    ``n_waypoints`` = T+1 waypoints. A path of more than T+1 vertices cannot take distinct
    timesteps; then the search is repeated restricted to paths of at most T edges (exact, by
    hop-limited Bellman-Ford), so every guidance edge stays an edge of G' that labels apply to.
    """
    costs = check_costs(g, costs)
    if costs.ndim != 1:
        raise ValueError("guidance_search takes one cost vector (E,)")
    T = int(n_waypoints) - 1
    ctg = cost_to_go(g, costs)
    if not np.isfinite(ctg[g.start]):
        raise BlindError("no path from the start to the goal in the connected roadmap")
    vertices, edges = _walk(g, costs, lambda step: ctg)
    if len(vertices) > T + 1:
        table = _hop_limited_values(g, costs, T)
        if not np.isfinite(table[T][g.start]):
            raise BlindError(f"every start-goal path of the roadmap has more than {T} edges; use more waypoints")
        vertices, edges = _walk(g, costs, lambda step: table[T - step - 1])
    path = np.asarray(vertices, dtype=np.int64)
    return Guidance(
        vertices=path,
        edges=np.asarray(edges, dtype=np.int64),
        timesteps=guidance_timesteps(g.t[path], T),
        poses=g.poses(path),
        configurations=g.configurations[path].copy(),
    )
