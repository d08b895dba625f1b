"""Statistics of benchmark episodes: the numbers Table I and Fig. 4 are made of, and those of
``blind compare`` (standard errors and paired tests between methods).

Each formula lives here once, with the textbook it comes from:

- Mean ± standard error of the mean: x̄ = Σxᵢ/n, se = s/√n with the sample standard deviation
  s = √(Σ(xᵢ − x̄)²/(n − 1)).
- A success rate ± its standard error (the Wald, i.e. normal-approximation, binomial s.e.):
  p̂ = k/n, se = √(p̂(1 − p̂)/n).
- Paired differences on common problems (common random numbers make the methods' episodes on
  one problem comparable): dᵢ = aᵢ − bᵢ, d̄ ± s_d/√n. For success, dᵢ ∈ {−1, 0, 1}.
- Queries, paired: Student's paired t-test, t = d̄/(s_d/√n) with n − 1 degrees of freedom,
  two-sided (``scipy.stats.ttest_rel``); and, since query counts are skewed and capped, the
  Wilcoxon signed-rank test (Wilcoxon 1945) on the non-zero differences (zeros dropped, Wilcoxon's
  own convention): its exact null distribution when they are at most 50 and have no ties, else the
  normal approximation with the tie-corrected variance (``scipy.stats.wilcoxon``).
- Success, paired: McNemar's test in its exact form (McNemar 1947): of the discordant problems,
  b solved by A only and c by B only, b ~ Binomial(b + c, ½) under "no difference"; two-sided
  p = min(1, 2·P[X ≤ min(b, c)]) (``scipy.stats.binomtest``), which is the exact sign test.

Every function returns ``None`` where a figure is undefined (no data, or a test with no
non-zero difference) rather than a NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats


def capped_queries(success: np.ndarray, queries: np.ndarray, max_queries: np.ndarray) -> np.ndarray:
    """Queries per problem with a failure counted at the cap max_q (Sec. IV: > max_q queries = failure)."""
    return np.where(np.asarray(success, dtype=bool), queries, max_queries).astype(float)


def mean_std(x: np.ndarray) -> tuple[float | None, float | None]:
    """Mean and sample standard deviation (None, None for no values; std 0 for one)."""
    if len(x) == 0:
        return None, None
    return float(np.mean(x)), float(np.std(x, ddof=1)) if len(x) > 1 else 0.0


@dataclass(frozen=True)
class Estimate:
    """A mean and its standard error over n values."""

    mean: float | None
    se: float | None
    n: int


def mean_se(x) -> Estimate:
    """x̄ ± s/√n (sample standard deviation, ddof = 1); se is 0 for a single value."""
    x = np.asarray(x, dtype=float)
    mean, std = mean_std(x)
    return Estimate(mean, None if std is None else std / math.sqrt(len(x)), len(x))


def proportion_se(successes) -> Estimate:
    """p̂ ± √(p̂(1 − p̂)/n) for a vector of booleans (the Wald binomial standard error)."""
    s = np.asarray(successes, dtype=bool)
    n = len(s)
    if n == 0:
        return Estimate(None, None, 0)
    p = float(s.mean())
    return Estimate(p, math.sqrt(p * (1.0 - p) / n), n)


@dataclass(frozen=True)
class PairedQueries:
    """A − B in queries on common problems: the mean difference, its s.e., and two paired tests."""

    diff: Estimate
    t: float | None  # Student's paired t statistic
    t_p: float | None  # two-sided p-value of the paired t-test
    wilcoxon_p: float | None  # two-sided p-value of the Wilcoxon signed-rank test
    nonzero: int  # problems on which the two differ


def paired_queries(a, b) -> PairedQueries:
    """Paired t-test and Wilcoxon signed-rank test of a − b (equal-length arrays, one per problem)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.shape} vs {b.shape}")
    d = a - b
    diff = mean_se(d)
    nonzero = int(np.count_nonzero(d))
    t = t_p = w_p = None
    if len(d) > 1 and diff.se:  # s_d > 0: the t statistic is defined
        res = stats.ttest_rel(a, b)
        t, t_p = float(res.statistic), float(res.pvalue)
    if nonzero:
        nz = d[d != 0]
        exact = len(nz) <= 50 and len(np.unique(np.abs(nz))) == len(nz)
        w_p = float(stats.wilcoxon(nz, method="exact" if exact else "asymptotic").pvalue)
    return PairedQueries(diff, t, t_p, w_p, nonzero)


@dataclass(frozen=True)
class PairedSuccess:
    """A − B in success on common problems: the mean difference, its s.e., and McNemar's exact test."""

    diff: Estimate
    only_a: int  # b: problems A solved and B did not
    only_b: int  # c: problems B solved and A did not
    mcnemar_p: float | None  # two-sided exact McNemar (sign test on the discordant pairs)


def mcnemar_exact(only_a: int, only_b: int) -> float | None:
    """Two-sided exact McNemar p-value: b ~ Binomial(b + c, ½); ``None`` without discordant pairs."""
    n = only_a + only_b
    if n == 0:
        return None
    return float(stats.binomtest(only_a, n, 0.5).pvalue)


def paired_success(a, b) -> PairedSuccess:
    """Paired difference of two success vectors (booleans, one per common problem) and its test."""
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in length: {a.shape} vs {b.shape}")
    only_a, only_b = int(np.sum(a & ~b)), int(np.sum(~a & b))
    return PairedSuccess(mean_se(a.astype(float) - b.astype(float)), only_a, only_b, mcnemar_exact(only_a, only_b))
