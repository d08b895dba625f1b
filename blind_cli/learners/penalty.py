"""P-BLIND (paper Sec. IV): a large cost on every edge a critique has labelled bad."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from blind_cli.contracts import Guidance, Labels, edge_labels
from blind_cli.roadmap import ConnectedRoadmap, base_costs


class Penalty:
    """Edge cost = base cost + ``penalty`` · 1[the edge was labelled bad at least once this episode]."""

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        penalty: float = Field(default=100.0, gt=0, description="cost added to every edge labelled bad so far")

    def __init__(self, options: Penalty.Options | None = None):
        self.options = options or self.Options()
        self.bad = np.zeros(0, dtype=bool)

    def costs(self, g: ConnectedRoadmap) -> np.ndarray:
        return base_costs(g) + self.options.penalty * self.bad

    def reset(self, g: ConnectedRoadmap, rng: np.random.Generator | None = None) -> np.ndarray:
        self.bad = np.zeros(g.n_edges, dtype=bool)
        return self.costs(g)

    def update(self, g: ConnectedRoadmap, guidance: Guidance, labels: Labels) -> np.ndarray:
        good = edge_labels(guidance, labels)  # an edge the person said nothing of is not bad
        self.bad[guidance.edges[~good]] = True
        return self.costs(g)

    def recall(self, g: ConnectedRoadmap, routes) -> np.ndarray:
        """A session's earlier problems (:mod:`blind_cli.session`): their penalties are kept."""
        for edges, good, _ in routes:
            self.bad[edges[~good]] = True
        return self.costs(g)
