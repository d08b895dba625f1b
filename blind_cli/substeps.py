"""Joint-space polylines cut into equal sub-steps: the index arithmetic every dense check and
resampling walks (the planner's validation, the oracle's swept check, OMPL's resampling).

Each caller decides how many pieces a segment needs (its own bounds: joint steps, sphere or
end-effector motion, arc length); this only lays the sub-steps out, vectorised.
"""

from __future__ import annotations

import numpy as np


def substeps(Q: np.ndarray, pieces: np.ndarray, ends: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every segment Q[t] → Q[t+1] of the polyline Q (T+1,d) cut into ``pieces[t]`` (≥ 1) equal
    sub-steps: the configurations, the segment t of each and its sub-step number k within it.

    Without ``ends`` the configurations are each sub-step's start (Σ pieces of them; append Q[-1]
    for the whole polyline); with ``ends`` every segment also keeps its end (k = pieces[t]), so
    each segment can be checked on its own (Σ (pieces + 1) configurations).
    """
    pieces = np.asarray(pieces, dtype=int)
    per = pieces + 1 if ends else pieces
    segment = np.repeat(np.arange(len(pieces)), per)
    k = np.arange(per.sum()) - np.repeat(np.cumsum(per) - per, per)
    frac = k / np.repeat(pieces, per)
    return Q[segment] + frac[:, None] * (Q[segment + 1] - Q[segment]), segment, k
