"""DEBA: the DE mutation/crossover that replaces BA's random walk, with probability 1 - r."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.optimize import DEBA, ParameterError
from uavplan.optimize.operators import binomial_crossover, de_mutation, distinct_indices
from uavplan.optimize.testfunctions import Sphere


def started(opt: DEBA, problem, seed: int = 0) -> DEBA:
    opt.setup(problem, np.random.default_rng(seed))
    X = opt.ask()
    opt.tell(X, problem(X))
    return opt


def test_distinct_indices_exclude_self_and_each_other() -> None:
    rng = np.random.default_rng(0)
    for n in (4, 5, 90):
        idx = distinct_indices(rng, n, 3)
        assert idx.shape == (n, 3)
        for i, row in enumerate(idx.tolist()):
            assert len(set(row)) == 3 and i not in row
    with pytest.raises(ValueError):
        distinct_indices(rng, 3, 3)


def test_partners_are_uniform_over_the_other_bats() -> None:
    rng = np.random.default_rng(1)
    counts = np.zeros((6, 6))
    for _ in range(5000):
        idx = distinct_indices(rng, 6, 3)
        for j in range(3):
            np.add.at(counts, (np.arange(6), idx[:, j]), 1)
    share = counts / counts.sum(axis=1, keepdims=True)
    off = share[~np.eye(6, dtype=bool)]
    assert np.all(np.diag(share) == 0) and np.allclose(off, 0.2, atol=0.02)


def test_de_mutation_formulas() -> None:
    rng = np.random.default_rng(2)
    X = rng.random((8, 3))
    best = X[5]
    V, idx = de_mutation(np.random.default_rng(3), X, best, 0.5, "rand/1")
    np.testing.assert_allclose(V, X[idx[:, 0]] + 0.5 * (X[idx[:, 1]] - X[idx[:, 2]]))
    V, idx = de_mutation(np.random.default_rng(3), X, best, 0.7, "best/1")
    np.testing.assert_allclose(V, best + 0.7 * (X[idx[:, 0]] - X[idx[:, 1]]))


def test_binomial_crossover_takes_at_least_one_mutant_coordinate() -> None:
    rng = np.random.default_rng(4)
    target, mutant = np.zeros((500, 6)), np.ones((500, 6))
    none = binomial_crossover(rng, target, mutant, 0.0)
    assert np.all(none.sum(axis=1) == 1)
    assert np.all(binomial_crossover(rng, target, mutant, 1.0) == 1)
    assert binomial_crossover(rng, target, mutant, 0.9).mean() == pytest.approx(0.9 + 0.1 / 6,
                                                                               abs=0.02)


def test_deba_candidates_are_de_trials_of_distinct_members() -> None:
    prob = Sphere(5)
    lo, hi = prob.lower, prob.upper
    opt = started(DEBA(population=40), prob)
    for _ in range(4):
        x = opt.x.copy()
        X = opt.ask()
        idx, de = opt.last_partners, opt.last_local
        assert 0 < de.sum() < 40
        for i, row in enumerate(idx.tolist()):
            assert len(set(row)) == 3 and i not in row
        mutant = np.clip(x[idx[:, 0]] + 0.5 * (x[idx[:, 1]] - x[idx[:, 2]]), lo, hi)
        from_mutant = np.isclose(X, mutant)
        from_self = X == x
        assert np.all((from_mutant | from_self)[de])
        assert np.all(from_mutant[de].any(axis=1))
        np.testing.assert_array_equal(X[~de], np.clip(x + opt.v, lo, hi)[~de])  # BA's move
        opt.tell(X, prob(X))


def test_deba_defaults_keep_loudness_and_pulse_rate_fixed() -> None:
    prob = Sphere(4)
    opt = started(DEBA(population=400), prob, seed=5)
    share = []
    for _ in range(5):
        X = opt.ask()
        share.append(opt.last_local.mean())
        opt.tell(X, prob(X))
    assert np.all(opt.loudness == 0.95) and np.all(opt.pulse_rate == 0.5)
    assert np.mean(share) == pytest.approx(0.5, abs=0.05)  # DE with probability 1 - r


def test_deba_parameters() -> None:
    assert DEBA().params["F"] == 0.5 and DEBA().params["CR"] == 0.9
    assert "walk_scale" not in DEBA.PARAMS
    with pytest.raises(ParameterError):
        DEBA(population=3)
    with pytest.raises(ParameterError):
        DEBA(strategy="rand/2")
