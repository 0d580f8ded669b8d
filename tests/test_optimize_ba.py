"""BA mechanisms one by one: velocity (Eq. 9), moves (Eqs. 10-11), loudness and pulse rate."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.optimize import BA, Termination
from uavplan.optimize.testfunctions import Rastrigin, Sphere


def started(opt: BA, problem, seed: int = 0) -> BA:
    """Set up opt and evaluate its initial population."""
    opt.setup(problem, np.random.default_rng(seed))
    X = opt.ask()
    opt.tell(X, problem(X))
    return opt


def step(opt: BA, problem) -> np.ndarray:
    """One ask/tell iteration; returns the candidates."""
    X = opt.ask()
    opt.tell(X, problem(X))
    return X


def test_velocity_follows_eq9_and_persists_across_iterations() -> None:
    prob = Sphere(6)
    opt = started(BA(population=20), prob)
    assert np.all(opt.v == 0.0)
    previous = []
    for _ in range(5):
        v_old, x_old, best_old = opt.v.copy(), opt.x.copy(), opt.best_x
        step(opt, prob)
        expected = v_old + (x_old - best_old) * opt.last_freq[:, None]
        assert np.array_equal(opt.v, expected)  # the stored velocity is the one just computed
        previous.append(opt.v.copy())
    assert np.abs(previous[-1]).sum() > 0
    assert not np.array_equal(previous[-1], previous[-2])  # changes, iteration after iteration


def test_global_moves_actually_move_the_bats() -> None:
    """With local search off (r = 1), every candidate is x + v: a frozen velocity shows here."""
    prob = Sphere(6)
    opt = started(BA(population=20, r0=1.0, gamma=1e6), prob)
    for _ in range(3):
        x_old = opt.x.copy()
        cand = step(opt, prob)
        assert not opt.last_local.any()
        np.testing.assert_array_equal(cand, np.clip(x_old + opt.v, prob.lower, prob.upper))
        moved = np.any(cand != x_old, axis=1)
        assert moved.sum() >= 19  # all but (at most) the best bat, whose x - x* is 0 at first


def test_local_walk_stays_within_eq11_radius_of_the_best() -> None:
    prob = Sphere(4, bound=100.0)
    opt = started(BA(population=200, walk_scale=0.05), prob)
    best, mean_a = opt.best_x, opt.loudness.mean()
    cand = step(opt, prob)
    local = opt.last_local
    assert 0.2 < local.mean() < 0.6  # rand > r0 = 0.6 happens ~40% of the time
    radius = mean_a * 0.05 * (prob.upper - prob.lower)
    assert np.all(np.abs(cand[local] - best) <= radius + 1e-12)
    assert np.abs(cand[local] - best).max() > 0.5 * radius.max()


def test_loudness_and_pulse_rate_follow_eqs_12_13_over_iterations() -> None:
    prob = Rastrigin(5)
    alpha, gamma, r0, a0 = 0.8, 0.5, 0.7, 0.9
    opt = started(BA(population=60, alpha=alpha, gamma=gamma, r0=r0, A0=a0), prob, seed=4)
    n_acc = np.zeros(60)
    last_t = np.zeros(60)
    for t in range(1, 16):
        x_old, f_old = opt.x.copy(), opt.fx.copy()
        cand = step(opt, prob)
        f_new = prob(cand)
        acc = opt.last_accept
        assert np.all(f_new[acc] <= f_old[acc])  # only non-worsening moves are accepted
        np.testing.assert_array_equal(opt.x[acc], cand[acc])
        np.testing.assert_array_equal(opt.x[~acc], x_old[~acc])
        n_acc += acc
        last_t[acc] = t
    assert n_acc.sum() > 30
    np.testing.assert_allclose(opt.loudness, a0 * alpha ** n_acc)
    expected_r = np.where(last_t > 0, r0 * (1 - np.exp(-gamma * last_t)), r0)
    np.testing.assert_allclose(opt.pulse_rate, expected_r)


def test_acceptance_probability_is_the_loudness() -> None:
    """Every candidate told as improving is kept with probability A_i (rand < A_i)."""
    prob = Sphere(3)
    opt = started(BA(population=4000, A0=0.3), prob, seed=1)
    X = opt.ask()
    opt.tell(X, opt.fx - 1.0)
    assert opt.last_accept.mean() == pytest.approx(0.3, abs=0.03)


def test_without_adaptation_loudness_and_rate_stay_constant() -> None:
    prob = Sphere(3)
    opt = started(BA(population=30, adapt=False, A0=0.95, r0=0.5), prob)
    for _ in range(5):
        step(opt, prob)
    assert np.all(opt.loudness == 0.95) and np.all(opt.pulse_rate == 0.5)


def test_ba_run_improves_in_10d() -> None:
    for prob, limit in ((Sphere(10), 0.01), (Rastrigin(10), 0.8)):
        res = BA().run(prob, Termination(), np.random.default_rng(11))
        assert res.fun < limit * res.history[0]
