"""The task model G (paper Sec. III, III-A, Fig. 2): a DAG of end-effector keyposes from past demos.

Vertices are end-effector poses of demo keyposes with their normalised time t ∈ [0, 1] along the
demo. Edges go strictly forward in t, so sorting by t is a topological order, and shortest paths
are dynamic programming in reverse topological order (Bellman-Ford on a DAG), where negative edge
costs are fine. For one problem, :func:`connect` adds the start and goal (ConnectToRoadmap, Alg. 1
line 1) and computes the edge features; :func:`guidance_search` returns the shortest start → goal
path as a :class:`~blind_cli.contracts.Guidance` (Alg. 1 line 3).

One concern per module: :mod:`.graph` (G and building it from demos), :mod:`.fileformat` (the
``.npz`` file), :mod:`.dp` (DP over the DAG), :mod:`.connected` (G' for one problem, base costs),
:mod:`.guidance` (GuidanceSearch).
"""

from blind_cli.errors import RoadmapError  # noqa: F401
from blind_cli.roadmap.connected import (  # noqa: F401
    BASE_LENGTH_WEIGHT,
    CONNECT_WINDOW,
    ConnectedRoadmap,
    base_costs,
    connect,
    connect_poses,
)
from blind_cli.roadmap.dp import LevelDP, cost_to_go, heights  # noqa: F401
from blind_cli.roadmap.fileformat import ARRAYS, FORMAT, VERSION  # noqa: F401
from blind_cli.roadmap.graph import Roadmap, cross_edges, poses_from, resample_path  # noqa: F401
from blind_cli.roadmap.guidance import guidance_search, guidance_timesteps  # noqa: F401
