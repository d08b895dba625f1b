"""``psychometric-oracle``: a person whose errors grow near the obstacle.

How often a person misjudges a motion depends on how close it comes: a segment that clears the
obstacle by 1 cm is called bad (or, missing by 1 cm, good) far more often than one that clears it
by 20 cm. The standard model of a yes/no judgement against a stimulus level is the psychometric
function (Wichmann & Hill 2001, "The psychometric function: I. Fitting, sampling, and goodness of
fit"), here a logistic in the unit's true safety margin m (its smallest clearance minus the
oracle's margin; m < 0 is truly bad) with a lapse rate λ (an answer given at random):

    Pr(called bad | m) = λ + (1 − 2λ) · σ(−m / w),    σ(x) = 1 / (1 + e^(−x))

w (m) is the width: at m = 0 the person is at chance, at m = ±w she errs with probability
λ + (1 − 2λ)·0.27, at ±2w 0.12, at ±5w 0.007 (plus the lapses). With the defaults (w = 1 cm,
λ = 0.01): 1 cm clear, 27 % called bad; 2 cm, 13 %; 5 cm, 1.7 %; 20 cm, 1 % (lapses only).
A unit's margin is the smallest over its segments (a guidance edge is judged as one motion).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem
from blind_noisy_critic import PersonModel


def p_called_bad(margin: np.ndarray, width: float, lapse: float) -> np.ndarray:
    """Pr(called bad | true safety margin m) = λ + (1 − 2λ) σ(−m/w) (module docstring)."""
    margin = np.asarray(margin, dtype=float)
    with np.errstate(over="ignore"):
        logistic = 1.0 / (1.0 + np.exp(np.clip(margin / width, -700, 700)))
    return lapse + (1.0 - 2.0 * lapse) * logistic


class PsychometricOracle(PersonModel):
    """Each unit called bad with probability :func:`p_called_bad` of its true safety margin."""

    class Options(PersonModel.Options):
        width: float = Field(
            default=0.01,
            gt=0,
            le=1.0,
            description="w: clearance (m) over which her judgement goes from chance to sure (the logistic's scale)",
        )
        lapse: float = Field(
            default=0.01, ge=0, le=0.5, description="λ: chance of an answer at random, whatever the clearance"
        )

    options: PsychometricOracle.Options

    def review(self, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None) -> Critique:
        c = self.oracle.clearances(problem, trajectory)
        o = self.options
        margin = c.scene - o.safety_margin
        if o.self_collision:
            margin = np.minimum(margin, c.self - o.self_margin)
        units = LabelUnits.of(len(margin), guidance)
        unit_margin = np.full(len(units), np.inf)
        np.minimum.at(unit_margin, units.of_segment, margin)
        bad = self.stream(problem).random(len(units)) < p_called_bad(unit_margin, o.width, o.lapse)
        return self.critique(units, ~bad, np.minimum(c.scene, c.self))
