"""Statistics of benchmark episodes: the numbers Table I and Fig. 4 are made of."""

from __future__ import annotations

import numpy as np


def capped_queries(success: np.ndarray, queries: np.ndarray, max_queries: np.ndarray) -> np.ndarray:
    """Queries per problem with a failure counted at the cap max_q (Sec. IV: > max_q queries = failure)."""
    return np.where(np.asarray(success, dtype=bool), queries, max_queries).astype(float)


def mean_std(x: np.ndarray) -> tuple[float | None, float | None]:
    """Mean and sample standard deviation (None, None for no values; std 0 for one)."""
    if len(x) == 0:
        return None, None
    return float(np.mean(x)), float(np.std(x, ddof=1)) if len(x) > 1 else 0.0
