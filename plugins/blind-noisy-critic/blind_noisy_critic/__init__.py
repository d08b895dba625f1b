"""Critics that model an imperfect person, built on the true-geometry oracle (public API only).

``noisy-oracle``
    every label the person gives (one per label unit: a guidance edge, or a trajectory segment
    without guidance) flipped with probability p;
``psychometric-oracle``
    errors that grow near the obstacle: the chance of calling a unit bad is a logistic
    psychometric function of its true clearance (:mod:`.psychometric`);
``first-bad-oracle``
    a person who marks the FIRST bad unit and says nothing of the rest (:mod:`.first_bad`).

Acceptance follows the labels the person gives (accept iff none is bad), so a wrong label can
accept a colliding trajectory or reject a safe one; ``Critique.clearance`` stays the oracle's
true clearance. Every model is seeded: the k-th review of the problem with seed s draws the same
answers (generator seeded with ``(options.seed, s)``), whatever else runs in the process.
Built only on :class:`blind_cli.critics.oracle.Oracle` and :mod:`blind_cli.contracts`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem
from blind_cli.critics.oracle import Oracle

__all__ = ["NoisyOracle", "PersonModel", "RememberingOracle", "flip_labels"]


def flip_labels(labels: np.ndarray, p: float, rng: np.random.Generator) -> np.ndarray:
    """Each label flipped independently with probability p."""
    labels = np.asarray(labels, dtype=bool)
    return labels ^ (rng.random(labels.shape) < p)


class RememberingOracle(Oracle):
    """The oracle, remembering the true clearances of the last trajectory it checked: a person asked
    to look at the same motion again (``critic.second_look``) draws new answers about the same
    geometry, which need not be computed again."""

    def __init__(self, options: Oracle.Options | None = None):
        super().__init__(options)
        self.last: tuple[tuple, object] | None = None

    def clearances(self, problem: Problem, trajectory: np.ndarray):
        Q = np.ascontiguousarray(trajectory, dtype=float)
        key = (id(problem), int(problem.planning.seed), Q.shape, Q.tobytes())
        if self.last is None or self.last[0] != key:
            self.last = (key, super().clearances(problem, Q))
        return self.last[1]


class PersonModel:
    """What the person models share: the oracle underneath, one random stream per problem, the
    label units the person answers in, and the critique built from her answers per unit."""

    class Options(Oracle.Options):
        seed: int = Field(default=0, ge=0, description="seed of the person's errors (combined with the problem's seed)")

    options: PersonModel.Options

    def __init__(self, options: PersonModel.Options | None = None):
        self.options = options if options is not None else type(self).Options()
        oracle_fields = {k: v for k, v in self.options.model_dump().items() if k in Oracle.Options.model_fields}
        self.oracle = RememberingOracle(Oracle.Options(**oracle_fields))
        self.rngs: dict[int, np.random.Generator] = {}  # one stream per problem: order-independent

    def stream(self, problem: Problem) -> np.random.Generator:
        seed = int(problem.planning.seed) % 2**63  # SeedSequence wants non-negative entries
        if seed not in self.rngs:
            self.rngs[seed] = np.random.default_rng([self.options.seed, seed])
        return self.rngs[seed]

    @staticmethod
    def critique(
        units: LabelUnits, good: np.ndarray, clearance: np.ndarray | None, labelled: np.ndarray | None = None
    ) -> Critique:
        """The critique of per-unit answers ``good`` (``labelled``: which units she answered at
        all; an unanswered unit is not bad, and unlabelled in the critique)."""
        good = np.asarray(good, dtype=bool)
        if labelled is not None:
            good = good | ~np.asarray(labelled, dtype=bool)
        return Critique(
            accepted=bool(good.all()),
            segment_labels=units.segment_labels(good),
            clearance=clearance,
            labelled=None if labelled is None else units.segment_labels(labelled),
        )


class NoisyOracle(PersonModel):
    """The oracle's answers, each flipped with probability ``flip_probability`` (seeded per problem).

    A flip is a wrong answer about one thing the person labels: a guidance edge (what the views
    number and she judges, :class:`~blind_cli.contracts.LabelUnits`), or a trajectory segment
    without guidance. ``per: segment`` flips every trajectory segment instead (a guidance edge of
    n segments is then called bad with probability 1 − (1 − p)ⁿ when it is good)."""

    class Options(PersonModel.Options):
        flip_probability: float = Field(default=0.1, ge=0, le=1, description="chance that each label is flipped")
        per: Literal["unit", "segment"] = Field(
            default="unit",
            description="flip each label the person gives (a guidance edge; a segment without "
            "guidance), or each trajectory segment",
        )

    options: NoisyOracle.Options

    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        truth = self.oracle.review(problem, trajectory, guidance)
        rng = self.stream(problem)
        if self.options.per == "segment":
            labels = flip_labels(truth.segment_labels, self.options.flip_probability, rng)
            return Critique(accepted=bool(labels.all()), segment_labels=labels, clearance=truth.clearance)
        units = LabelUnits.of(len(truth.segment_labels), guidance)
        good = flip_labels(units.labels(truth.segment_labels), self.options.flip_probability, rng)
        return self.critique(units, good, truth.clearance)


from blind_noisy_critic.first_bad import FirstBadOracle  # noqa: E402  (they build on PersonModel)
from blind_noisy_critic.psychometric import PsychometricOracle, p_called_bad  # noqa: E402

__all__ += ["FirstBadOracle", "PsychometricOracle", "p_called_bad"]
