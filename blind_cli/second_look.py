"""A second look: the robot asks the person again before it takes her answer (ours, beyond the paper).

A person errs. With an answer per guidance edge (K ≈ 11 on fetch_box) wrong with probability p, a
safe proposal is rejected with 1 − (1 − p)^K (69 % at p = 0.1) and the learner is told that a
good edge is bad; a colliding one with a single bad edge is accepted with p (1 − p)^(K−1) (3.5 %).
Algorithm 1 takes every answer as final. ``critic.second_look`` asks again where an answer
decides something, on the SAME trajectory (no new plan, so no new query of Algorithm 1):

* a rejection: she looks again at each edge she called bad; where the second look disagrees, a
  third decides (majority of three). An edge stays bad unless two of three looks call it good.
* an acceptance (at once, or once the second look has cleared every edge): she confirms by
  reviewing the whole motion once more; an edge she now calls bad gets a third look, and the
  motion is accepted only if no edge ends bad (majority of three).

With independent errors at rate p, a good edge ends called bad with p·(p + (1 − p)p) (1.9 % at
p = 0.1, against 10 %), a bad edge gets through both steps with (p + (1 − p)p²)·(p + (1 − p)p)
(2.1 %, against 10 %), and a safe proposal of 11 edges is accepted with (1 − 0.019)¹¹·(1 − p²)¹¹
≈ 72 % (against 31 %). It costs the person looks, not plans: Algorithm 1's query count is unchanged
for the same answers. A perfect person gives the same answers every time, so with the oracle
nothing changes but the extra looks (:func:`look_again` returns her first critique).
"""

from __future__ import annotations

import numpy as np

from blind_cli.contracts import Critic, Critique, Guidance, LabelUnits, Problem


def _look(critic: Critic, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None, units: LabelUnits):
    """(U,) her unit answers (True good) of one more review of the same trajectory."""
    return units.labels(critic.review(problem, trajectory, guidance).segment_labels)


def _settle(critic, problem, trajectory, guidance, units: LabelUnits, good: np.ndarray, asked: np.ndarray):
    """Ask the ``asked`` units once more; where she now disagrees, a third look decides. Returns the
    settled answers and the reviews it took."""
    second = _look(critic, problem, trajectory, guidance, units)
    disputed = asked & (second != good)
    if not disputed.any():
        return good, 1
    third = _look(critic, problem, trajectory, guidance, units)
    settled = good.copy()
    settled[disputed] = third[disputed]  # two of the three looks agree with the third
    return settled, 2


def look_again(
    critic: Critic, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None, first: Critique
) -> tuple[Critique, int]:
    """The critique after a second look (module docstring) and how many more reviews it took.

    A rejection first has its bad units looked at again; whatever is then an acceptance is
    confirmed on every unit. A unit the first critique left unlabelled stays unlabelled."""
    units = LabelUnits.of(len(first.segment_labels), guidance)
    good = units.labels(first.segment_labels)
    reviews = 0
    if not good.all():
        good, more = _settle(critic, problem, trajectory, guidance, units, good, ~good)
        reviews += more
    if good.all():
        good, more = _settle(critic, problem, trajectory, guidance, units, good, np.ones(len(units), dtype=bool))
        reviews += more
    if np.array_equal(good, units.labels(first.segment_labels)):
        return first, reviews
    return (
        Critique(
            accepted=bool(good.all()),
            segment_labels=units.segment_labels(good),
            clearance=first.clearance,
            labelled=first.labelled,
            response=first.response,
        ),
        reviews,
    )
