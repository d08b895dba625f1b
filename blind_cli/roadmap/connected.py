"""G' for one problem (ConnectToRoadmap, Alg. 1 line 1): the roadmap plus a start and a goal
vertex and their edges, the edge features on the problem's sensed map, the DP schedule; and the
base cost every learner starts from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order
from scipy.spatial.transform import Rotation

from blind_cli.errors import RoadmapError
from blind_cli.features import get_feature_set
from blind_cli.registration import registered
from blind_cli.roadmap.dp import LevelDP, out_csr
from blind_cli.roadmap.graph import KeyposeGraph, Roadmap

if TYPE_CHECKING:  # pragma: no cover
    from blind_cli.contracts import PlanningProblem
    from blind_cli.scenario import RoadmapSpec

BASE_LENGTH_WEIGHT = 1.0  # ε of base_costs
CONNECT_WINDOW = 0.3  # start connects to vertices with t <= this, the goal from vertices with t >= 1 - this


@dataclass
class ConnectedRoadmap(KeyposeGraph):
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
    prior: np.ndarray | None = None  # (E,) a session's edge prior added to the base cost (blind_cli.session)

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


def base_costs(g: ConnectedRoadmap) -> np.ndarray:
    """The part of every learner's edge cost that needs no critique: ε · (end-effector edge length),
    plus ``g.switch_cost`` on an edge from one demonstration to another (0 unless the scenario asks),
    plus ``g.prior``, what a lifelong session's earlier problems say of each edge (None outside one).

    With nothing learned yet the guidance is then the shortest end-effector route through past
    experience; learned terms are added on top (BIRL: −w·φ; P-BLIND: penalties; R-BLIND: noise).
    """
    cost = BASE_LENGTH_WEIGHT * g.edge_lengths
    if g.switch_cost:
        cost = cost + g.switch_cost * g.demo_switch
    return cost + g.prior if g.prior is not None else cost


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
    marked ``alive=False`` (their cost-to-go is +inf, so no guidance uses them). The G' keeps
    the roadmap :meth:`~blind_cli.roadmap.graph.Roadmap.for_planning`: no training-scene truth."""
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
    out_edges, out_ptr = out_csr(n, edges)
    dp = LevelDP.build(n, edges, goal)
    alive = np.isfinite(dp.values(np.zeros(len(edges)))[dp.pos])
    if not alive[start]:
        raise RoadmapError("no path from the start to the goal through the roadmap (try a larger connect_k)")
    phi = np.asarray(feature_fn(positions[edges[:, 0]], positions[edges[:, 1]], sensed), dtype=float)
    return ConnectedRoadmap(
        roadmap=roadmap.for_planning(),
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


def connect(roadmap: Roadmap, problem: PlanningProblem, spec: RoadmapSpec) -> ConnectedRoadmap:
    """ConnectToRoadmap (Alg. 1 line 1) for a planning problem; features from ``spec.features``.
    With ``spec.register_demos`` the demos are first moved onto the problem's sensed scene
    (:mod:`blind_cli.registration`)."""
    robot = problem.robot
    names = list(getattr(robot, "joint_names", []))
    if roadmap.joint_names and names and roadmap.joint_names != names:
        raise RoadmapError(f"roadmap joints {roadmap.joint_names} differ from the robot's planning joints {names}")
    if spec.register_demos:
        frames = roadmap.metadata.get("demo_frames")
        if frames is None or len(frames) != roadmap.n_demos:
            raise RoadmapError(
                "roadmap.register_demos needs the sensed footprint of every demo's scene, and this roadmap has "
                "none; rebuild it (blind build-roadmap)"
            )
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
