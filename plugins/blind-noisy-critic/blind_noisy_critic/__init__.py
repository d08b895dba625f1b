"""``noisy-oracle``: the true-geometry oracle with every segment label flipped with probability p.

A model of an imperfect person. Acceptance follows the flipped labels (accept iff all are good),
so a flip can accept a colliding trajectory or reject a safe one; ``clearance`` stays the
oracle's true clearance. Built only on the public API: :class:`blind_cli.critics.oracle.Oracle`
and :mod:`blind_cli.contracts`.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from blind_cli.contracts import Critique, Guidance, Problem
from blind_cli.critics.oracle import Oracle

__all__ = ["NoisyOracle", "flip_labels"]


def flip_labels(labels: np.ndarray, p: float, rng: np.random.Generator) -> np.ndarray:
    """Each label flipped independently with probability p."""
    labels = np.asarray(labels, dtype=bool)
    return labels ^ (rng.random(labels.shape) < p)


class NoisyOracle:
    """The oracle's labels, each flipped with probability ``flip_probability`` (seeded per problem)."""

    class Options(Oracle.Options):
        flip_probability: float = Field(
            default=0.1, ge=0, le=1, description="chance that each segment label is flipped"
        )
        seed: int = Field(default=0, ge=0, description="seed of the flips (combined with the problem's seed)")

    def __init__(self, options: NoisyOracle.Options | None = None):
        self.options = options if options is not None else NoisyOracle.Options()
        oracle_fields = {k: v for k, v in self.options.model_dump().items() if k in Oracle.Options.model_fields}
        self.oracle = Oracle(Oracle.Options(**oracle_fields))
        self.rngs: dict[int, np.random.Generator] = {}  # one stream per problem: order-independent

    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        truth = self.oracle.review(problem, trajectory, guidance)
        seed = int(problem.planning.seed) % 2**63  # SeedSequence wants non-negative entries
        rng = self.rngs.setdefault(seed, np.random.default_rng([self.options.seed, seed]))
        labels = flip_labels(truth.segment_labels, self.options.flip_probability, rng)
        return Critique(accepted=bool(labels.all()), segment_labels=labels, clearance=truth.clearance)
