"""Statistics of a campaign: per-algorithm summaries, Mann–Whitney U (Wilcoxon rank-sum) tests,
Holm, effect sizes.

Every function here is pure (arrays in, numbers out) so that it can be checked against scipy on
known data. Lower scores are better throughout (the scores are costs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy.stats import mannwhitneyu, norm

#: Significance level of the pairwise comparisons (after Holm's correction).
ALPHA = 0.05
#: Vargha–Delaney thresholds on |A12 − 0.5| for negligible / small / medium (else large).
A12_THRESHOLDS = ((0.06, "negligible"), (0.14, "small"), (0.21, "medium"))


#: A sample size at or below which (in either sample, without ties) the exact null
#: distribution of U is used: scipy.stats.mannwhitneyu's documented rule for method="auto".
EXACT_MAX_SIZE = 8


@dataclass(frozen=True)
class RankSum:
    """Two-sided Mann–Whitney U (Wilcoxon rank-sum) test of two samples."""

    u: float  # Mann–Whitney U of the first sample: #(a > b) + ½ #(a = b)
    pvalue: float  # two-sided
    method: str  # "exact" (the exact null distribution of U) or "asymptotic"
    z: float | None  # the normal approximation's z (asymptotic only; None for exact)


def mannwhitney_method(a: np.ndarray, b: np.ndarray) -> str:
    """scipy's method="auto" choice, made explicit so the report can say which test ran:
    exact when either sample has at most EXACT_MAX_SIZE values and there are no ties."""
    both = np.concatenate([a, b])
    ties = len(np.unique(both)) < len(both)
    small = min(len(a), len(b)) <= EXACT_MAX_SIZE
    return "exact" if small and not ties else "asymptotic"


def ranksum(a: Sequence[float], b: Sequence[float]) -> RankSum:
    """Two-sided Mann–Whitney U test by scipy.stats.mannwhitneyu with method="auto": exact for
    small samples without ties, else the normal approximation with tie and continuity
    correction (whose z is reported with the sign of U − n₁n₂/2)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if len(a) == 0 or len(b) == 0:
        raise ValueError("ranksum needs two non-empty samples")
    method = mannwhitney_method(a, b)
    res = mannwhitneyu(a, b, alternative="two-sided", method=method)
    u, p = float(res.statistic), float(res.pvalue)
    z = None
    if method == "asymptotic":
        z = math.copysign(float(norm.isf(p / 2.0)), u - len(a) * len(b) / 2.0) if p < 1 else 0.0
    return RankSum(u, p, method, z)


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values (same order as given), capped at 1."""
    p = np.asarray(pvalues, dtype=float)
    m = len(p)
    if m == 0:
        return p
    order = np.argsort(p, kind="mergesort")
    scaled = (m - np.arange(m)) * p[order]
    adjusted = np.minimum(np.maximum.accumulate(scaled), 1.0)
    out = np.empty(m)
    out[order] = adjusted
    return out


def vargha_delaney_a12(a: Sequence[float], b: Sequence[float]) -> float:
    """A12 = P(a > b) + ½ P(a = b) for random draws; with costs, below 0.5 means a is better."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    greater = np.sum(a[:, None] > b[None, :])
    ties = np.sum(a[:, None] == b[None, :])
    return float((greater + 0.5 * ties) / (len(a) * len(b)))


def rank_biserial(a: Sequence[float], b: Sequence[float]) -> float:
    """Rank-biserial correlation P(a > b) − P(a < b) = 2·A12 − 1, in [−1, 1]."""
    return 2.0 * vargha_delaney_a12(a, b) - 1.0


def a12_magnitude(a12: float) -> str:
    """Vargha–Delaney's verbal magnitude of an A12 value."""
    d = abs(a12 - 0.5)
    for limit, label in A12_THRESHOLDS:
        if d < limit:
            return label
    return "large"


@dataclass(frozen=True)
class Comparison:
    """One pairwise comparison of two algorithms' final scores."""

    a: str
    b: str
    median_a: float
    median_b: float
    u: float  # Mann–Whitney U of a
    method: str  # "exact" or "asymptotic"
    z: float | None  # asymptotic only
    pvalue: float
    pvalue_holm: float
    a12: float
    rank_biserial: float

    @property
    def magnitude(self) -> str:
        """Verbal effect size."""
        return a12_magnitude(self.a12)

    @property
    def verdict(self) -> str:
        """Which algorithm is better at ALPHA after Holm, or that the test cannot tell."""
        if self.pvalue_holm >= ALPHA:
            return "no significant difference"
        return f"{self.a if self.a12 < 0.5 else self.b} better"


def pairwise(scores: dict[str, Sequence[float]]) -> list[Comparison]:
    """Mann–Whitney U tests of every pair of algorithms, Holm-corrected over all pairs."""
    pairs = [(a, b) for a, b in combinations(scores, 2)
             if len(scores[a]) > 0 and len(scores[b]) > 0]
    tests = [ranksum(scores[a], scores[b]) for a, b in pairs]
    adjusted = holm([t.pvalue for t in tests])
    return [Comparison(a, b, float(np.median(scores[a])), float(np.median(scores[b])), t.u,
                       t.method, t.z, t.pvalue, float(p), vargha_delaney_a12(scores[a], scores[b]),
                       rank_biserial(scores[a], scores[b]))
            for (a, b), t, p in zip(pairs, tests, adjusted, strict=True)]


@dataclass(frozen=True)
class Summary:
    """One algorithm's row of summary.csv / summary.md (the layout of the paper's Tables 2–3)."""

    algorithm: str
    runs: int
    feasible: int
    success_rate: float | None
    mean: float
    std: float
    median: float
    best: float
    worst: float
    median_path_length: float
    path_length_ratio: float | None  # median path length / exact geodesic (2D only)
    median_time_s: float
    reached: int | None  # runs that came within 1 % of the reference cost (None: no reference)
    median_time_to_target_s: float | None  # over every run, the unreached counting as infinite


def summarize(algorithm: str, scores: Sequence[float], feasible: Sequence[bool],
              success: Sequence[bool | None], path_length: Sequence[float],
              time_s: Sequence[float], time_to_target_s: Sequence[float | None] | None,
              geodesic: float | None = None) -> Summary:
    """Summary of one algorithm's runs; std is the sample standard deviation (ddof 1)."""
    s = np.asarray(scores, dtype=float)
    if s.size == 0:
        raise ValueError(f"{algorithm}: no runs to summarise")
    known = [bool(v) for v in success if v is not None]
    rate = sum(known) / len(known) if known and len(known) == len(success) else None
    median_length = float(np.median(path_length))
    return Summary(
        algorithm=algorithm, runs=int(s.size), feasible=int(np.sum(feasible)), success_rate=rate,
        mean=float(s.mean()), std=float(s.std(ddof=1)) if s.size > 1 else 0.0,
        median=float(np.median(s)), best=float(s.min()), worst=float(s.max()),
        median_path_length=median_length,
        path_length_ratio=median_length / geodesic if geodesic else None,
        median_time_s=float(np.median(time_s)),
        reached=None if time_to_target_s is None else sum(t is not None for t in time_to_target_s),
        median_time_to_target_s=_median_time(time_to_target_s),
    )


def _median_time(times: Sequence[float | None] | None) -> float | None:
    """Median time-to-target over all runs, the runs that never reached it counting as infinite
    (None when the median itself is unreached or there is no target)."""
    if times is None or len(times) == 0:
        return None
    value = float(np.median([np.inf if t is None else t for t in times]))
    return value if np.isfinite(value) else None
