"""Statistics of a campaign: per-algorithm summaries, Wilcoxon rank-sum tests, Holm, effect sizes.

Every function here is pure (arrays in, numbers out) so that it can be checked against scipy on
known data. Lower scores are better throughout (the scores are costs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np

#: Significance level of the pairwise comparisons (after Holm's correction).
ALPHA = 0.05
#: Vargha–Delaney thresholds on |A12 − 0.5| for negligible / small / medium (else large).
A12_THRESHOLDS = ((0.06, "negligible"), (0.14, "small"), (0.21, "medium"))


def average_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks 1..n of values, ties sharing the mean of the ranks they span."""
    values = np.asarray(values, dtype=float)
    order = np.argsort(values, kind="mergesort")
    sorted_vals = values[order]
    starts = np.flatnonzero(np.r_[True, sorted_vals[1:] != sorted_vals[:-1]])
    ends = np.r_[starts[1:], len(values)]
    mean_rank = (starts + ends + 1) / 2.0  # mean of ranks starts+1 .. ends
    ranks = np.empty(len(values))
    ranks[order] = np.repeat(mean_rank, ends - starts)
    return ranks


@dataclass(frozen=True)
class RankSum:
    """Wilcoxon rank-sum (Mann–Whitney) test of two samples, normal approximation."""

    statistic: float  # rank sum of the first sample
    u: float  # Mann–Whitney U of the first sample: #(a > b) + ½ #(a = b)
    z: float
    pvalue: float  # two-sided


def ranksum(a: Sequence[float], b: Sequence[float], tie_correction: bool = True,
            continuity: bool = False) -> RankSum:
    """Two-sided Wilcoxon rank-sum test; without ties it equals scipy.stats.ranksums."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n1, n2 = len(a), len(b)
    if n1 == 0 or n2 == 0:
        raise ValueError("ranksum needs two non-empty samples")
    ranks = average_ranks(np.concatenate([a, b]))
    w = float(ranks[:n1].sum())
    u = w - n1 * (n1 + 1) / 2.0
    n = n1 + n2
    var = n1 * n2 * (n + 1) / 12.0
    if tie_correction:
        _, counts = np.unique(ranks, return_counts=True)
        var -= n1 * n2 * float(np.sum(counts ** 3 - counts)) / (12.0 * n * (n - 1)) if n > 1 else 0
    diff = u - n1 * n2 / 2.0
    if continuity:
        diff = math.copysign(max(abs(diff) - 0.5, 0.0), diff)
    if var <= 0:  # every value tied: no evidence either way
        return RankSum(w, u, 0.0, 1.0)
    z = diff / math.sqrt(var)
    return RankSum(w, u, z, math.erfc(abs(z) / math.sqrt(2.0)))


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
    z: float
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
    """Rank-sum tests of every pair of algorithms, Holm-corrected over all pairs."""
    pairs = [(a, b) for a, b in combinations(scores, 2)
             if len(scores[a]) > 0 and len(scores[b]) > 0]
    tests = [ranksum(scores[a], scores[b]) for a, b in pairs]
    adjusted = holm([t.pvalue for t in tests])
    return [Comparison(a, b, float(np.median(scores[a])), float(np.median(scores[b])), t.z,
                       t.pvalue, float(p), vargha_delaney_a12(scores[a], scores[b]),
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
