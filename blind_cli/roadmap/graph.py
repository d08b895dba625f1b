"""The task model G (paper Sec. III, Fig. 2) built from demonstrations: a DAG of end-effector
keyposes. Vertices are end-effector poses of demo keyposes with their normalised time t ∈ [0, 1]
along the demo; edges go strictly forward in t: consecutive keyposes of a demo, plus cross edges
from each vertex to its k nearest (end-effector position, radius r) vertices of OTHER demos with a
strictly later t. So sorting by t is a topological order."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from blind_cli.errors import BlindError, RoadmapError
from blind_cli.roadmap import fileformat
from blind_cli.roadmap.fileformat import ARRAYS

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.scenario import RoadmapSpec

# The metadata a planner or a learner may read: how G was built. The rest of what build-roadmap
# records (which demos hit their TRUE training scene, their true clearances, the training seeds
# that would regenerate those scenes) is bookkeeping, kept in the file but never handed over.
PLANNING_METADATA = ("robot", "keyposes", "demos", "k", "radius", "demo_planner", "vetted", "demo_frames")


def poses_from(positions: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """(K,4,4) homogeneous poses from positions (K,3) and xyzw quaternions (K,4)."""
    out = np.tile(np.eye(4), (len(positions), 1, 1))
    if len(positions):
        out[:, :3, :3] = Rotation.from_quat(quaternions).as_matrix()
    out[:, :3, 3] = positions
    return out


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


class KeyposeGraph:
    """What G and G' share: vertices with end-effector positions, orientations and times t, and edges."""

    positions: np.ndarray
    quaternions: np.ndarray
    t: np.ndarray
    edges: np.ndarray

    @property
    def n_vertices(self) -> int:
        return len(self.t)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    def poses(self, vertices: np.ndarray | None = None) -> np.ndarray:
        """(K,4,4) end-effector poses of ``vertices`` (all when None)."""
        v = slice(None) if vertices is None else np.asarray(vertices)
        return poses_from(self.positions[v], self.quaternions[v])


@dataclass
class Roadmap(KeyposeGraph):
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
        for name, (dtype, _ndim) in ARRAYS.items():
            value = np.asarray(getattr(self, name), dtype=dtype)
            if name == "edges" and value.size == 0:
                value = value.reshape(0, 2)
            if name == "configurations" and value.ndim == 1 and value.size == 0:
                value = value.reshape(len(self.positions), 0)
            setattr(self, name, value)
        self.joint_names = list(self.joint_names)
        self.order = np.lexsort((np.arange(len(self.t)), self.t))

    @property
    def n_demos(self) -> int:
        return len(np.unique(self.demo))

    def for_planning(self) -> Roadmap:
        """This roadmap with only the :data:`PLANNING_METADATA` (what learners are given)."""
        return replace(self, metadata={k: self.metadata[k] for k in PLANNING_METADATA if k in self.metadata})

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
    ) -> Roadmap:
        """G from per-demo keyposes: ``poses[i]`` (n_i,4,4), ``configurations[i]`` (n_i,d).

        ``t[i]`` defaults to evenly spaced 0 … 1 (keyposes evenly spaced in path length). Each
        demo's t must be strictly increasing, which makes every edge point forward in t.
        """
        if len(poses) == 0:
            raise RoadmapError("a roadmap needs at least one demo")
        parts: dict[str, list] = {
            name: [] for name in ("positions", "quaternions", "t", "demo", "index", "configurations")
        }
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
    def from_demos(cls, demos: Sequence[np.ndarray], robot, spec: RoadmapSpec, metadata: dict | None = None) -> Roadmap:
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
            raise RoadmapError(
                f"{source}: {len(self.joint_names)} joint names for {self.configurations.shape[1]} joints"
            )
        if self.edges.ndim != 2 or self.edges.shape[1] != 2:
            raise RoadmapError(f"{source}: edges has shape {self.edges.shape}, expected (E, 2)")
        if not all(np.isfinite(a).all() for a in (self.positions, self.quaternions, self.t, self.configurations)):
            raise RoadmapError(f"{source}: vertex arrays hold NaN or infinite values")
        if len(self.edges) and (self.edges.min() < 0 or self.edges.max() >= V):
            raise RoadmapError(f"{source}: an edge names a vertex outside 0..{V - 1}")
        if len(self.edges) and np.any(self.t[self.edges[:, 1]] <= self.t[self.edges[:, 0]]):
            raise RoadmapError(f"{source}: an edge does not go forward in t (the roadmap must be a DAG in t)")

    def save(self, path: str | Path) -> Path:
        """Write the roadmap to ``path`` (:mod:`.fileformat`); atomic replace."""
        return fileformat.write(path, {name: getattr(self, name) for name in ARRAYS}, self.joint_names, self.metadata)

    @classmethod
    def load(cls, path: str | Path) -> Roadmap:
        """Read a roadmap written by :meth:`save`; any other file raises :class:`RoadmapError`."""
        arrays, joint_names, metadata = fileformat.read(path)
        roadmap = cls(**arrays, joint_names=joint_names, metadata=metadata)
        roadmap.validate(str(path))
        return roadmap
