"""Statistics against scipy and hand-worked examples: rank-sum, Holm, A12, rank-biserial."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from uavplan.experiment import stats
from uavplan.experiment.records import RunRecord, by_algorithm, median_run, padded_histories
from uavplan.experiment.stats import (
    holm,
    pairwise,
    rank_biserial,
    ranksum,
    summarize,
    vargha_delaney_a12,
)

A = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30]
B = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.07, 3.14, 1.28, 0.41]
TIED_A = [3, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5]
TIED_B = [2, 7, 1, 8, 2, 8, 1, 8, 2, 8, 4, 5, 9]


def _normal_z(a: list[float], b: list[float]) -> float:
    """The textbook z of U with tie and continuity correction."""
    n1, n2 = len(a), len(b)
    u = sps.mannwhitneyu(a, b, method="asymptotic").statistic
    _, counts = np.unique(np.concatenate([a, b]), return_counts=True)
    n = n1 + n2
    var = n1 * n2 / 12 * (n + 1 - np.sum(counts ** 3 - counts) / (n * (n - 1)))
    diff = u - n1 * n2 / 2
    return float(np.sign(diff) * (abs(diff) - 0.5) / np.sqrt(var))


@pytest.mark.parametrize("a, b, method", [
    (A, B, "asymptotic"),  # both samples above 8
    (TIED_A, TIED_B, "asymptotic"),  # ties
    (A[:5], B[:6], "exact"),  # small, no ties
    (A[:5], list(np.linspace(5, 9, 30)), "exact"),  # one sample small is enough
    ([1.0, 2.0, 2.0], [3.0, 4.0], "asymptotic"),  # small but tied
])
def test_ranksum_is_scipys_mannwhitneyu_auto(a, b, method) -> None:
    ours = ranksum(a, b)
    theirs = sps.mannwhitneyu(a, b, alternative="two-sided", method="auto")
    assert ours.method == method
    assert ours.u == theirs.statistic
    assert ours.pvalue == pytest.approx(theirs.pvalue, rel=1e-12)
    assert ranksum(b, a).pvalue == pytest.approx(ours.pvalue, rel=1e-12)
    if method == "exact":
        assert ours.z is None
    else:
        assert ours.z == pytest.approx(_normal_z(a, b), rel=1e-9)


def test_fully_separated_samples_of_five_are_significant_after_holm() -> None:
    """The issue's case: A12 = 0 at 5 runs each. The exact p is 2 / C(10, 5) = 0.00794 (the
    normal approximation said 0.00902); over 6 pairs Holm gives 6 × 0.00794 = 0.0476 < 0.05."""
    low = [1.0, 2.0, 3.0, 4.0, 5.0]
    test = ranksum(low, [6.0, 7.0, 8.0, 9.0, 10.0])
    assert test.method == "exact" and test.pvalue == pytest.approx(2 / 252, rel=1e-12)
    scores = {name: [v + 10 * k for v in low] for k, name in enumerate("abcd")}
    comparisons = pairwise(scores)
    assert len(comparisons) == 6
    assert all(c.pvalue == pytest.approx(2 / 252) for c in comparisons)
    assert all(c.pvalue_holm == pytest.approx(12 / 252) for c in comparisons)
    assert all(c.a12 == 0.0 and c.verdict == f"{c.a} better" for c in comparisons)


def test_identical_samples_are_not_significant() -> None:
    rng = np.random.default_rng(1)
    low, high = rng.normal(0, 1, 30), rng.normal(5, 1, 30)
    assert ranksum(low, high).pvalue < 1e-8
    tied = ranksum([2.0] * 5, [2.0] * 7)
    assert tied.pvalue == 1.0 and tied.z == 0.0 and tied.method == "asymptotic"


def test_holm_on_a_worked_example() -> None:
    # sorted 0.005, 0.01, 0.03, 0.04 -> x4, x3, x2, x1 = 0.02, 0.03, 0.06, 0.04 -> running max
    adjusted = holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # 0.5 x 2 capped at 1, then monotone
    assert holm([0.04, 0.01]) == pytest.approx([0.04, 0.02])  # order of the input kept


def test_a12_and_rank_biserial_match_mann_whitney_u() -> None:
    u = sps.mannwhitneyu(TIED_A, TIED_B, alternative="two-sided").statistic
    a12 = vargha_delaney_a12(TIED_A, TIED_B)
    assert a12 == pytest.approx(u / (len(TIED_A) * len(TIED_B)))
    assert rank_biserial(TIED_A, TIED_B) == pytest.approx(2 * a12 - 1)
    assert vargha_delaney_a12([1, 2], [3, 4]) == 0.0  # A always lower
    assert vargha_delaney_a12([1, 2], [1, 2]) == 0.5
    assert rank_biserial([5, 6], [1, 2]) == 1.0


def test_pairwise_names_the_better_algorithm_after_holm() -> None:
    rng = np.random.default_rng(7)
    scores = {"ba": rng.normal(10, 1, 30), "deba": rng.normal(10, 1, 30),
              "cpfiba": rng.normal(5, 1, 30)}
    result = {(c.a, c.b): c for c in pairwise(scores)}
    assert set(result) == {("ba", "deba"), ("ba", "cpfiba"), ("deba", "cpfiba")}
    raw = [c.pvalue for c in result.values()]
    assert [c.pvalue_holm for c in result.values()] == pytest.approx(list(holm(raw)))
    assert result["ba", "cpfiba"].verdict == "cpfiba better"
    assert result["ba", "cpfiba"].magnitude == "large"
    assert result["ba", "deba"].verdict == "no significant difference"


def test_summary_and_median_run() -> None:
    s = summarize("ba", [3.0, 1.0, 2.0, 10.0], [True, True, False, True],
                  [True, False, False, None], [4.0, 5.0, 6.0, 7.0], [1, 2, 3, 4],
                  [0.5, None, 2.0, 1.0], geodesic=2.0)
    assert (s.runs, s.feasible, s.best, s.worst, s.median) == (4, 3, 1.0, 10.0, 2.5)
    assert s.mean == 4.0 and s.std == pytest.approx(np.std([3, 1, 2, 10], ddof=1))
    assert s.success_rate is None  # one run without a verdict: no rate at all
    assert s.path_length_ratio == pytest.approx(5.5 / 2.0)
    assert s.median_time_s == 2.5
    # time to target: the median over every run, the unreached (None) counting as infinite
    assert s.reached == 3 and s.median_time_to_target_s == 1.5  # median of 0.5, 1, 2, inf
    rate = summarize("x", [1.0, 2.0], [True, True], [True, False], [1, 1], [1, 1], [1, None])
    assert rate.success_rate == 0.5 and rate.path_length_ratio is None
    assert rate.reached == 1 and rate.median_time_to_target_s is None  # median (1 + inf) / 2
    never = summarize("x", [1.0, 2.0, 3.0], [True] * 3, [False] * 3, [1] * 3, [1] * 3,
                      [None, None, 0.25])
    assert never.reached == 1 and never.median_time_to_target_s is None
    odd = summarize("x", [1.0, 2.0, 3.0], [True] * 3, [True] * 3, [1] * 3, [1] * 3,
                    [None, 0.75, 0.25])
    assert odd.reached == 2 and odd.median_time_to_target_s == 0.75
    unknown = summarize("x", [1.0], [True], [None], [1], [1], None)  # no reference cost
    assert unknown.reached is None and unknown.median_time_to_target_s is None
    runs = [record("ba", seed, objective) for seed, objective in enumerate([3.0, 1.0, 2.0, 10.0])]
    assert median_run(runs) is runs[2]  # lower median 2.0
    runs = [record("ba", seed, objective) for seed, objective in enumerate([5.0, 4.0, 6.0])]
    assert median_run(runs) is runs[0]
    tied = [record("ba", seed, 1.0) for seed in range(4)]
    assert median_run(tied) is tied[1]  # stable: the first of the tied lower median


def test_median_index_is_gone_from_the_pure_statistics() -> None:
    """Picking a representative run is about records (records.median_run), not statistics."""
    assert not hasattr(stats, "median_index")


def record(algorithm: str, seed: int, objective: float, history=(3.0, 2.0)) -> RunRecord:
    """A minimal finished run."""
    return RunRecord(algorithm=algorithm, seed=seed, feasible=True, total=objective,
                     length=objective, threat=0.0, fuel=objective, path_length=objective,
                     evaluations=10, time_s=0.1, cpu_s=0.1, time_to_1pct_s=0.05,
                     time_to_01pct_s=None, flown_length=objective, flown_feasible=True,
                     success=None,
                     objective=objective, history=np.asarray(history, dtype=float),
                     path=np.zeros((3, 2)))


def test_records_group_and_pad_their_histories() -> None:
    a = record("ba", 0, 1.0, history=(5.0, 4.0, 1.0))
    b = record("ba", 1, 2.0, history=(6.0, 2.0))
    c = record("deba", 0, 3.0)
    groups = by_algorithm([a, c, b], ("deba", "cpfiba", "ba"))
    assert list(groups) == ["deba", "ba"] and groups["ba"] == [a, b]  # order given, empty gone
    np.testing.assert_array_equal(padded_histories([a, b]), [[5.0, 4.0, 1.0], [6.0, 2.0, 2.0]])
