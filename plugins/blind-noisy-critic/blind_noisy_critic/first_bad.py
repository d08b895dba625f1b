"""``first-bad-oracle``: a person who marks the FIRST bad unit and says nothing of the rest.

She watches the motion from the start; at the first unit (guidance edge, or segment without
guidance) that is bad she stops, marks it, and rejects. The units before it she saw pass: they
are labelled good (``mark_before: false`` leaves them unlabelled too). The units after it are
UNLABELLED in the critique (``Critique.labelled`` False), not good: a learner must not read them
as D+. Her judgement is the oracle's, so she never accepts a colliding trajectory.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem
from blind_noisy_critic import PersonModel


def first_bad_answers(truth_good: np.ndarray, mark_before: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Per unit (good, labelled) of a person who stops at the first bad unit."""
    truth_good = np.asarray(truth_good, dtype=bool)
    labelled = np.ones(len(truth_good), dtype=bool)
    bad = np.flatnonzero(~truth_good)
    if len(bad):
        first = int(bad[0])
        labelled[first + 1 :] = False
        if not mark_before:
            labelled[:first] = False
    return truth_good | ~labelled, labelled


class FirstBadOracle(PersonModel):
    """The oracle's verdict up to and including the first bad unit; nothing after it."""

    class Options(PersonModel.Options):
        mark_before: bool = Field(
            default=True,
            description="label the units before the first bad one good (false: only the first bad one is labelled)",
        )

    options: FirstBadOracle.Options

    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        truth = self.oracle.review(problem, trajectory, guidance)
        units = LabelUnits.of(len(truth.segment_labels), guidance)
        good, labelled = first_bad_answers(units.labels(truth.segment_labels), self.options.mark_before)
        return self.critique(units, good, truth.clearance, labelled)
