"""Each algorithm improves on 10-D sphere and Rastrigin within the paper budget (N 90, NC 30).

Thresholds were set after measuring 30 seeds (docs/algorithms.md, "Measured on test functions"); each is a
median over 5 seeds with a margin, and each algorithm must also beat pure random search
given the same number of evaluations (2790): a bat algorithm whose bats never move fails.
"""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.optimize import Termination, make_optimizer
from uavplan.optimize.testfunctions import Rastrigin, Sphere

SEEDS = range(5)
#: largest allowed median of final best / best of the initial population
LIMITS = {
    ("ba", "sphere"): 0.01, ("deba", "sphere"): 0.45, ("cpfiba", "sphere"): 0.01,
    ("ba", "rastrigin"): 0.65, ("deba", "rastrigin"): 0.85, ("cpfiba", "rastrigin"): 0.6,
}
PROBLEMS = {"sphere": Sphere(10), "rastrigin": Rastrigin(10)}


def random_search(problem, evals: int, seed: int) -> float:
    """Best of `evals` uniform samples."""
    rng = np.random.default_rng(1000 + seed)
    X = problem.lower + rng.random((evals, problem.lower.size)) * (problem.upper - problem.lower)
    return float(problem(X).min())


@pytest.mark.parametrize("algo, fn", sorted(LIMITS))
def test_improves_within_default_budget(algo: str, fn: str) -> None:
    problem = PROBLEMS[fn]
    results = [make_optimizer(algo).run(problem, Termination(), np.random.default_rng(s))
               for s in SEEDS]
    ratio = np.median([r.fun / r.history[0] for r in results])
    assert ratio < LIMITS[algo, fn]
    assert np.median([r.fun for r in results]) < np.median(
        [random_search(problem, r.nfev, s) for r, s in zip(results, SEEDS, strict=True)])
