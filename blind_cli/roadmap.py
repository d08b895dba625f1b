"""The task model G (paper Sec. III, III-A, Fig. 2): a DAG of end-effector keyposes from past demos.

Vertices are end-effector poses of demo keyposes with their normalised time t ∈ [0, 1] along the
demo. Edges go strictly forward in t: consecutive keyposes of a demo, plus cross edges from each
vertex to its k nearest (end-effector position, radius r) vertices of OTHER demos with a strictly
later t. So sorting by t is a topological order, and shortest paths are dynamic programming in
reverse topological order (Bellman-Ford on a DAG), where negative edge costs are fine.

For one problem, :func:`connect` adds the start and goal (ConnectToRoadmap, Alg. 1 line 1) and
computes the edge features; :func:`guidance_search` returns the shortest start → goal path as a
:class:`~blind_cli.contracts.Guidance` (Alg. 1 line 3).

File format (``.npz``, :data:`FORMAT` version :data:`VERSION`): arrays ``positions (V,3)``,
``quaternions (V,4)`` (xyzw), ``t (V,)``, ``demo (V,)``, ``index (V,)``, ``configurations (V,d)``,
``edges (E,2)`` and ``header``: UTF-8 JSON bytes (uint8) holding ``format``, ``version``,
``joint_names``, ``metadata`` (any JSON) and ``arrays`` (name → shape, dtype). No pickles.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from blind_cli.contracts import Guidance
from blind_cli.errors import BlindError
from blind_cli.features import get_feature_set

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.contracts import PlanningProblem
    from blind_cli.scenario import RoadmapSpec

FORMAT = "blind-roadmap"
VERSION = 1
ARRAYS = {  # name -> (dtype kind, number of dimensions)
    "positions": (np.float64, 2),
    "quaternions": (np.float64, 2),
    "t": (np.float64, 1),
    "demo": (np.int64, 1),
    "index": (np.int64, 1),
    "configurations": (np.float64, 2),
    "edges": (np.int64, 2),
}

BASE_LENGTH_WEIGHT = 1.0  # ε of base_costs
CONNECT_WINDOW = 0.3  # start connects to vertices with t <= this, the goal from vertices with t >= 1 - this


class RoadmapError(BlindError):
    """A roadmap file or graph that cannot be used; one line naming the file and what is wrong."""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def poses_from(positions: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """(K,4,4) homogeneous poses from positions (K,3) and xyzw quaternions (K,4)."""
    out = np.tile(np.eye(4), (len(positions), 1, 1))
    if len(positions):
        out[:, :3, :3] = Rotation.from_quat(quaternions).as_matrix()
    out[:, :3, 3] = positions
    return out


# --------------------------------------------------------------------------- building G


def resample_path(q: np.ndarray, n: int) -> np.ndarray:
    """(n,d) configurations evenly spaced in joint-space path length along the polyline ``q`` (m,d)."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or len(q) < 1:
        raise BlindError(f"a demo must be an (n, d) array of configurations, got shape {q.shape}")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    if s[-1] <= 0.0:  # a demo that never moves: every keypose is its one configuration
        return np.repeat(q[:1], n, axis=0)
    targets = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(targets, s, q[:, j]) for j in range(q.shape[1])])


def cross_edges(positions: np.ndarray, t: np.ndarray, demo: np.ndarray, k: int, radius: float) -> np.ndarray:
    """(E,2) edges from each vertex to its ``k`` nearest vertices within ``radius`` (end-effector
    position) that belong to another demo and have a strictly later t.

    k-d tree queries of m neighbours, m doubled only for the vertices that have not yet found k
    valid ones while more neighbours could lie inside the radius, so the result is exact.
    """
    V = len(positions)
    if k <= 0 or V < 2:
        return np.zeros((0, 2), dtype=np.int64)
    tree = cKDTree(positions)
    todo, m, found = np.arange(V), min(V, 4 * k + 4), []
    while len(todo):
        dist, nbr = tree.query(positions[todo], k=m, distance_upper_bound=radius)
        dist, nbr = dist.reshape(len(todo), m), nbr.reshape(len(todo), m)
        safe = np.minimum(nbr, V - 1)
        valid = (nbr < V) & (demo[safe] != demo[todo, None]) & (t[safe] > t[todo, None])
        done = (valid.sum(axis=1) >= k) | ~np.isfinite(dist[:, -1]) | (m >= V)
        keep = valid & (np.cumsum(valid, axis=1) <= k) & done[:, None]  # neighbours come nearest first
        rows, cols = np.nonzero(keep)
        found.append(np.column_stack([todo[rows], nbr[rows, cols]]))
        todo, m = todo[~done], min(V, 2 * m)
    return np.concatenate(found).astype(np.int64)


@dataclass
class Roadmap:
    """The task model G: end-effector keyposes of past demos and forward-in-time edges."""

    positions: np.ndarray  # (V,3) end-effector positions, base frame
    quaternions: np.ndarray  # (V,4) end-effector orientations, xyzw
    t: np.ndarray  # (V,) normalised time along the vertex's demo
    demo: np.ndarray  # (V,) demo id
    index: np.ndarray  # (V,) keypose index within its demo
    configurations: np.ndarray  # (V,d) the joint configuration the keypose came from
    edges: np.ndarray  # (E,2) source, destination vertex ids
    joint_names: list[str] = field(default_factory=list)
    metadata: dict = field(default_factory=dict)
    order: np.ndarray = field(init=False, repr=False)  # topological order: by t, ties by id

    def __post_init__(self):
        for name, (dtype, ndim) in ARRAYS.items():
            value = np.asarray(getattr(self, name), dtype=dtype)
            if name == "edges" and value.size == 0:
                value = value.reshape(0, 2)
            if name == "configurations" and value.ndim == 1 and value.size == 0:
                value = value.reshape(len(self.positions), 0)
            setattr(self, name, value)
        self.joint_names = list(self.joint_names)
        self.order = np.lexsort((np.arange(len(self.t)), self.t))

    @property
    def n_vertices(self) -> int:
        return len(self.t)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @property
    def n_demos(self) -> int:
        return len(np.unique(self.demo))

    def poses(self, vertices: np.ndarray | None = None) -> np.ndarray:
        """(K,4,4) end-effector poses of ``vertices`` (all when None)."""
        v = slice(None) if vertices is None else np.asarray(vertices)
        return poses_from(self.positions[v], self.quaternions[v])

    @classmethod
    def from_poses(
        cls,
        poses: Sequence[np.ndarray],
        configurations: Sequence[np.ndarray] | None = None,
        *,
        k: int = 3,
        radius: float = 0.25,
        t: Sequence[np.ndarray] | None = None,
        joint_names: Sequence[str] = (),
        metadata: dict | None = None,
    ) -> "Roadmap":
        """G from per-demo keyposes: ``poses[i]`` (n_i,4,4), ``configurations[i]`` (n_i,d).

        ``t[i]`` defaults to evenly spaced 0 … 1 (keyposes evenly spaced in path length). Each
        demo's t must be strictly increasing, which makes every edge point forward in t.
        """
        if len(poses) == 0:
            raise RoadmapError("a roadmap needs at least one demo")
        parts = {name: [] for name in ("positions", "quaternions", "t", "demo", "index", "configurations")}
        edges, offset = [], 0
        for d, pose in enumerate(poses):
            pose = np.asarray(pose, dtype=float)
            if pose.ndim != 3 or pose.shape[1:] != (4, 4) or len(pose) < 1:
                raise RoadmapError(f"demo {d}: poses must be an (n, 4, 4) array, got shape {pose.shape}")
            n = len(pose)
            td = np.linspace(0.0, 1.0, n) if t is None else np.asarray(t[d], dtype=float)
            if td.shape != (n,):
                raise RoadmapError(f"demo {d}: t has shape {td.shape}, expected ({n},)")
            if np.any(np.diff(td) <= 0):
                raise RoadmapError(f"demo {d}: t must be strictly increasing")
            q = np.zeros((n, 0)) if configurations is None else np.asarray(configurations[d], dtype=float)
            if q.ndim != 2 or len(q) != n:
                raise RoadmapError(f"demo {d}: configurations must be ({n}, d), got shape {q.shape}")
            parts["positions"].append(pose[:, :3, 3])
            parts["quaternions"].append(Rotation.from_matrix(pose[:, :3, :3]).as_quat())
            parts["t"].append(td)
            parts["demo"].append(np.full(n, d))
            parts["index"].append(np.arange(n))
            parts["configurations"].append(q)
            edges.append(offset + np.column_stack([np.arange(n - 1), np.arange(1, n)]))
            offset += n
        try:
            arrays = {name: np.concatenate(value) for name, value in parts.items()}
        except ValueError:
            raise RoadmapError("demos disagree on the number of joints") from None
        cross = cross_edges(arrays["positions"], arrays["t"], arrays["demo"], k, radius)
        meta = {"k": int(k), "radius": float(radius), **(metadata or {})}
        return cls(**arrays, edges=np.concatenate(edges + [cross]), joint_names=list(joint_names), metadata=meta)

    @classmethod
    def from_demos(cls, demos: Sequence[np.ndarray], robot, spec: "RoadmapSpec", metadata: dict | None = None) -> "Roadmap":
        """G from joint trajectories: each demo resampled to ``spec.keyposes`` configurations evenly
        spaced in joint-space path length; vertex poses by forward kinematics."""
        keyed = [resample_path(q, spec.keyposes) for q in demos]
        for i, q in enumerate(keyed):
            if q.shape[1] != robot.dof:
                raise RoadmapError(f"demo {i} has {q.shape[1]} joints, the robot plans {robot.dof}")
        poses = [robot.fk_many(q) for q in keyed]
        meta = {"robot": getattr(robot, "name", ""), "keyposes": spec.keyposes, "demos": len(demos), **(metadata or {})}
        return cls.from_poses(poses, keyed, k=spec.k, radius=spec.radius, joint_names=robot.joint_names, metadata=meta)

    # ----------------------------------------------------------------------- checks and files

    def validate(self, source: str = "roadmap") -> None:
        """Raise :class:`RoadmapError` unless the arrays agree in size and every edge goes forward in t."""
        V = len(self.t)
        for name, size in (("positions", 3), ("quaternions", 4)):
            a = getattr(self, name)
            if a.shape != (V, size):
                raise RoadmapError(f"{source}: {name} has shape {a.shape}, expected ({V}, {size})")
        for name in ("demo", "index"):
            if getattr(self, name).shape != (V,):
                raise RoadmapError(f"{source}: {name} has shape {getattr(self, name).shape}, expected ({V},)")
        if self.configurations.ndim != 2 or len(self.configurations) != V:
            raise RoadmapError(f"{source}: configurations has shape {self.configurations.shape}, expected ({V}, d)")
        if self.joint_names and len(self.joint_names) != self.configurations.shape[1]:
            raise RoadmapError(f"{source}: {len(self.joint_names)} joint names for {self.configurations.shape[1]} joints")
        if self.edges.ndim != 2 or self.edges.shape[1] != 2:
            raise RoadmapError(f"{source}: edges has shape {self.edges.shape}, expected (E, 2)")
        if not all(np.isfinite(a).all() for a in (self.positions, self.quaternions, self.t, self.configurations)):
            raise RoadmapError(f"{source}: vertex arrays hold NaN or infinite values")
        if len(self.edges) and (self.edges.min() < 0 or self.edges.max() >= V):
            raise RoadmapError(f"{source}: an edge names a vertex outside 0..{V - 1}")
        if len(self.edges) and np.any(self.t[self.edges[:, 1]] <= self.t[self.edges[:, 0]]):
            raise RoadmapError(f"{source}: an edge does not go forward in t (the roadmap must be a DAG in t)")

    def save(self, path: str | Path) -> Path:
        """Write the roadmap to ``path`` (.npz, see the module docstring); atomic replace."""
        path = Path(path)
        arrays = {name: getattr(self, name) for name in ARRAYS}
        header = {
            "format": FORMAT,
            "version": VERSION,
            "joint_names": self.joint_names,
            "metadata": self.metadata,
            "arrays": {name: {"shape": list(a.shape), "dtype": str(a.dtype)} for name, a in arrays.items()},
        }
        try:
            text = json.dumps(header)
        except (TypeError, ValueError) as exc:
            raise RoadmapError(f"{path}: roadmap metadata is not JSON ({_first_line(exc)})") from None
        tmp = path.with_name(path.name + ".part")
        try:
            with open(tmp, "wb") as f:
                np.savez(f, header=np.frombuffer(text.encode("utf-8"), dtype=np.uint8), **arrays)
            os.replace(tmp, path)
        except OSError as exc:
            raise RoadmapError(f"{path}: cannot write roadmap ({_first_line(exc)})") from None
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Roadmap":
        """Read a roadmap written by :meth:`save`; any other file raises :class:`RoadmapError`."""
        path = Path(path)
        if not path.is_file():
            raise RoadmapError(f"{path}: {'is a directory' if path.is_dir() else 'file not found'}, expected a roadmap .npz")
        try:
            z = np.load(path, allow_pickle=False)
            if not hasattr(z, "files"):
                raise RoadmapError(f"{path}: not a roadmap (a single .npy array, expected a {FORMAT} .npz)")
            with z:
                if "header" not in z.files:
                    raise RoadmapError(f"{path}: not a roadmap (no 'header' entry; expected a {FORMAT} .npz)")
                header = json.loads(z["header"].tobytes().decode("utf-8"))
                if not isinstance(header, dict) or header.get("format") != FORMAT:
                    got = header.get("format") if isinstance(header, dict) else type(header).__name__
                    raise RoadmapError(f"{path}: not a roadmap (format {got!r}, expected {FORMAT!r})")
                if header.get("version") != VERSION:
                    raise RoadmapError(
                        f"{path}: roadmap format version {header.get('version')!r}, this blind reads version {VERSION}; rebuild it"
                    )
                arrays = {}
                for name, (dtype, ndim) in ARRAYS.items():
                    if name not in z.files:
                        raise RoadmapError(f"{path}: roadmap is missing the {name!r} array")
                    a = z[name]
                    declared = header.get("arrays", {}).get(name, {})
                    if a.dtype != dtype or a.ndim != ndim or list(a.shape) != declared.get("shape"):
                        raise RoadmapError(
                            f"{path}: array {name!r} is {a.dtype}{list(a.shape)}, header says "
                            f"{declared.get('dtype')}{declared.get('shape')} (expected {np.dtype(dtype)}, {ndim}-D)"
                        )
                    arrays[name] = a
        except RoadmapError:
            raise
        except Exception as exc:  # a truncated or corrupt archive fails in many library-specific ways
            raise RoadmapError(f"{path}: corrupt or truncated roadmap file ({_first_line(exc)})") from None
        joint_names, metadata = header.get("joint_names", []), header.get("metadata", {})
        if not isinstance(joint_names, list) or not isinstance(metadata, dict):
            raise RoadmapError(f"{path}: header joint_names must be a list and metadata a mapping")
        roadmap = cls(**arrays, joint_names=joint_names, metadata=metadata)
        roadmap.validate(str(path))
        return roadmap


# --------------------------------------------------------------------------- DP over the DAG


def _csr(n: int, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    def build(cls, n: int, edges: np.ndarray, goal: int) -> "LevelDP":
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


def _check_costs(g: "ConnectedRoadmap", costs: np.ndarray) -> np.ndarray:
    costs = np.asarray(costs, dtype=float)
    if costs.shape[:1] != (g.n_edges,) or costs.ndim > 2:
        raise ValueError(f"edge costs must have shape ({g.n_edges},) or ({g.n_edges}, C), got {costs.shape}")
    if not np.isfinite(costs).all():
        raise ValueError("edge costs must be finite")
    return costs


def cost_to_go(g: "ConnectedRoadmap", costs: np.ndarray) -> np.ndarray:
    """(V,) (or (V,C)) least cost from every vertex to the goal under edge ``costs``; +inf when dead."""
    costs = _check_costs(g, costs)
    return g.dp.values(costs[g.dp.perm])[g.dp.pos]


# --------------------------------------------------------------------------- G' for one problem


@dataclass
class ConnectedRoadmap:
    """G' (Alg. 1 line 1): the roadmap's vertices and edges (same ids) plus a start and a goal
    vertex and their edges, edge features, a topological order and the DP schedule."""

    roadmap: Roadmap
    positions: np.ndarray  # (V,3); vertices 0..V0-1 are the roadmap's, then start, goal
    quaternions: np.ndarray  # (V,4) xyzw
    t: np.ndarray  # (V,) start 0, goal 1
    demo: np.ndarray  # (V,) -1 for start and goal
    index: np.ndarray  # (V,)
    configurations: np.ndarray  # (V,d); start and goal are the problem's configurations
    edges: np.ndarray  # (E,2); edges 0..E0-1 are the roadmap's
    start: int
    goal: int
    features: np.ndarray  # (E,F)
    feature_names: tuple[str, ...]
    order: np.ndarray  # (V,) topological: by t; the start first and the goal last among equal t
    out_ptr: np.ndarray  # (V+1,) CSR row pointers
    out_edges: np.ndarray  # (E,) edge ids sorted by source
    dp: LevelDP
    alive: np.ndarray  # (V,) bool: the goal is reachable
    switch_cost: float = 0.0  # base cost of an edge from one demonstration to another

    @property
    def n_vertices(self) -> int:
        return len(self.t)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @property
    def edge_lengths(self) -> np.ndarray:
        """(E,) end-effector distance between the ends of each edge."""
        return np.linalg.norm(self.positions[self.edges[:, 1]] - self.positions[self.edges[:, 0]], axis=1)

    @property
    def demo_switch(self) -> np.ndarray:
        """(E,) bool: the edge runs from one demonstration to another (start and goal edges do not)."""
        a, b = self.demo[self.edges[:, 0]], self.demo[self.edges[:, 1]]
        return (a != b) & (a >= 0) & (b >= 0)

    def out_of(self, v: int) -> np.ndarray:
        """Edge ids leaving vertex ``v`` (the actions available at state v)."""
        return self.out_edges[self.out_ptr[v] : self.out_ptr[v + 1]]

    def poses(self, vertices: np.ndarray | None = None) -> np.ndarray:
        v = slice(None) if vertices is None else np.asarray(vertices)
        return poses_from(self.positions[v], self.quaternions[v])


def base_costs(g: ConnectedRoadmap) -> np.ndarray:
    """The part of every learner's edge cost that needs no critique: ε · (end-effector edge length),
    plus ``g.switch_cost`` on an edge from one demonstration to another (0 unless the scenario asks).

    With nothing learned yet the guidance is then the shortest end-effector route through past
    experience; learned terms are added on top (BIRL: −w·φ; P-BLIND: penalties; R-BLIND: noise).
    """
    cost = BASE_LENGTH_WEIGHT * g.edge_lengths
    return cost + g.switch_cost * g.demo_switch if g.switch_cost else cost


def _reachable(n: int, edges: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """(n,) bool: reachable from any of ``sources`` (breadth-first, in C)."""
    graph = csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    seen = np.zeros(n, dtype=bool)
    for s in sources:
        if not seen[s]:
            seen[breadth_first_order(graph, int(s), directed=True, return_predecessors=False)] = True
    return seen


def _nearest_per_demo(candidates: np.ndarray, roadmap: Roadmap, target: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` nearest of ``candidates`` to ``target``, at most one per demo (its nearest), so the
    start and goal reach k different demos rather than k consecutive keyposes of one."""
    d = np.linalg.norm(roadmap.positions[candidates] - target, axis=1)
    by_distance = candidates[np.lexsort((candidates, d))]
    _, first = np.unique(roadmap.demo[by_distance], return_index=True)
    return by_distance[np.sort(first)[:k]]


def connect_poses(
    roadmap: Roadmap,
    start_pose: np.ndarray,
    goal_pose: np.ndarray,
    start_q: np.ndarray,
    goal_q: np.ndarray,
    sensed,
    *,
    connect_k: int = 4,
    features: str = "paper",
    window: float = CONNECT_WINDOW,
    switch_cost: float = 0.0,
) -> ConnectedRoadmap:
    """ConnectToRoadmap with explicit start/goal poses: start → its ``connect_k`` nearest vertices
    with t <= ``window``; the ``connect_k`` nearest vertices with t >= 1 − ``window`` that the
    start can reach → goal; both at most one vertex per demo. Restricting the goal's neighbours to
    what the start reaches keeps a start → goal path even in roadmaps of many close demos, where
    cross edges only drift a little sideways per step. Vertices that cannot reach the goal stay,
    marked ``alive=False`` (their cost-to-go is +inf, so no guidance uses them)."""
    feature_fn = get_feature_set(features)  # an unknown name fails before any work
    V0 = roadmap.n_vertices
    d = roadmap.configurations.shape[1]
    start_q, goal_q = np.asarray(start_q, dtype=float), np.asarray(goal_q, dtype=float)
    if start_q.shape != (d,) or goal_q.shape != (d,):
        raise RoadmapError(f"roadmap vertices have {d} joints, the problem's start/goal have {start_q.shape[0]}")
    start, goal = V0, V0 + 1
    early = np.flatnonzero(roadmap.t <= window)
    if len(early) == 0:
        raise RoadmapError("roadmap has no early vertices to connect the start to")
    start_pose, goal_pose = np.asarray(start_pose, dtype=float), np.asarray(goal_pose, dtype=float)
    to_start = _nearest_per_demo(early, roadmap, start_pose[:3, 3], connect_k)
    late = np.flatnonzero((roadmap.t >= 1.0 - window) & _reachable(V0, roadmap.edges, to_start))
    if len(late) == 0:
        raise RoadmapError("no late roadmap vertex is reachable from the start's neighbours (try a larger connect_k)")
    from_goal = _nearest_per_demo(late, roadmap, goal_pose[:3, 3], connect_k)
    edges = np.concatenate(
        [
            roadmap.edges,
            np.column_stack([np.full(len(to_start), start), to_start]),
            np.column_stack([from_goal, np.full(len(from_goal), goal)]),
        ]
    ).astype(np.int64)
    quats = Rotation.from_matrix(np.stack([start_pose[:3, :3], goal_pose[:3, :3]])).as_quat()
    positions = np.vstack([roadmap.positions, start_pose[:3, 3], goal_pose[:3, 3]])
    t = np.concatenate([roadmap.t, [0.0, 1.0]])
    n = V0 + 2
    role = np.ones(n)
    role[start], role[goal] = 0, 2
    order = np.lexsort((np.arange(n), role, t))
    out_edges, out_ptr = _csr(n, edges)
    dp = LevelDP.build(n, edges, goal)
    alive = np.isfinite(dp.values(np.zeros(len(edges)))[dp.pos])
    if not alive[start]:
        raise RoadmapError("no path from the start to the goal through the roadmap (try a larger connect_k)")
    phi = np.asarray(feature_fn(positions[edges[:, 0]], positions[edges[:, 1]], sensed), dtype=float)
    return ConnectedRoadmap(
        roadmap=roadmap,
        positions=positions,
        quaternions=np.vstack([roadmap.quaternions, quats]),
        t=t,
        demo=np.concatenate([roadmap.demo, [-1, -1]]),
        index=np.concatenate([roadmap.index, [-1, -1]]),
        configurations=np.vstack([roadmap.configurations, start_q, goal_q]),
        edges=edges,
        start=start,
        goal=goal,
        features=phi,
        feature_names=tuple(feature_fn.names),
        order=order,
        out_ptr=out_ptr,
        out_edges=out_edges,
        dp=dp,
        alive=alive,
        switch_cost=float(switch_cost),
    )


def connect(roadmap: Roadmap, problem: "PlanningProblem", spec: "RoadmapSpec") -> ConnectedRoadmap:
    """ConnectToRoadmap (Alg. 1 line 1) for a planning problem; features from ``spec.features``.
    With ``spec.register_demos`` the demos are first moved onto the problem's sensed scene
    (:mod:`blind_cli.registration`)."""
    robot = problem.robot
    names = list(getattr(robot, "joint_names", []))
    if roadmap.joint_names and names and roadmap.joint_names != names:
        raise RoadmapError(f"roadmap joints {roadmap.joint_names} differ from the robot's planning joints {names}")
    if spec.register_demos:
        from blind_cli.registration import registered

        frames = roadmap.metadata.get("demo_frames")
        if frames is None or len(frames) != roadmap.n_demos:
            raise RoadmapError("roadmap.register_demos needs the sensed footprint of every demo's scene, and this roadmap has "
                               "none; rebuild it (blind build-roadmap)")
        roadmap = registered(roadmap, frames, problem.sensed)
    return connect_poses(
        roadmap,
        robot.fk(problem.start),
        robot.fk(problem.goal),
        problem.start,
        problem.goal,
        problem.sensed,
        connect_k=spec.connect_k,
        features=spec.features,
        switch_cost=spec.switch_cost,
    )


# --------------------------------------------------------------------------- guidance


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
    costs = _check_costs(g, costs)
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
    vertices = np.asarray(vertices, dtype=np.int64)
    return Guidance(
        vertices=vertices,
        edges=np.asarray(edges, dtype=np.int64),
        timesteps=guidance_timesteps(g.t[vertices], T),
        poses=g.poses(vertices),
        configurations=g.configurations[vertices].copy(),
    )
