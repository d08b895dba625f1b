"""R-BLIND (paper Sec. IV): new random edge costs for every query; critiques are ignored."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from blind_cli.contracts import Guidance, Labels
from blind_cli.roadmap import ConnectedRoadmap, base_costs


class RandomCosts:
    """Edge cost = base cost + U(0, ``scale``), drawn afresh for every query."""

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        scale: float = Field(default=1.0, gt=0, description="width of the uniform random part of each edge cost")
        seed: int | None = Field(default=None, description="fixed seed; None: the episode's generator")

    def __init__(self, options: RandomCosts.Options | None = None):
        self.options = options or self.Options()
        self.rng = np.random.default_rng(self.options.seed)

    def draw(self, g: ConnectedRoadmap) -> np.ndarray:
        return base_costs(g) + self.rng.uniform(0.0, self.options.scale, g.n_edges)

    def reset(self, g: ConnectedRoadmap, rng: np.random.Generator | None = None) -> np.ndarray:
        if self.options.seed is not None or rng is None:
            self.rng = np.random.default_rng(self.options.seed)
        else:
            self.rng = rng
        return self.draw(g)

    def update(self, g: ConnectedRoadmap, guidance: Guidance, labels: Labels) -> np.ndarray:
        return self.draw(g)
