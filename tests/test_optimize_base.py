"""The generic optimizer layer: evaluation counting, budgets, termination, determinism, errors."""

from __future__ import annotations

import time

import numpy as np
import pytest

from uavplan.errors import UserError
from uavplan.optimize import (
    ParameterError,
    Termination,
    algorithms,
    make_optimizer,
)
from uavplan.optimize.bounds import clip, reflect
from uavplan.optimize.testfunctions import Rastrigin, Sphere

NAMES = sorted(algorithms())


class Recording:
    """Wraps a problem and keeps every batch it was asked to evaluate."""

    def __init__(self, inner, delay: float = 0.0) -> None:
        self.inner, self.delay = inner, delay
        self.lower, self.upper = inner.lower, inner.upper
        self.batches: list[np.ndarray] = []

    def __call__(self, X: np.ndarray) -> np.ndarray:
        self.batches.append(X.copy())
        if self.delay:
            time.sleep(self.delay)
        return self.inner(X)


class Flat:
    """A constant objective: nothing ever improves."""

    lower = np.zeros(3)
    upper = np.ones(3)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return np.ones(len(X))


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_registry_names_and_factory() -> None:
    assert set(algorithms()) >= {"ba", "deba", "cpfiba"}
    opt = make_optimizer("BA", population=12)
    assert opt.population == 12 and opt.name == "ba"
    with pytest.raises(UserError, match="unknown algorithm"):
        make_optimizer("nope")


@pytest.mark.parametrize("name", NAMES)
def test_default_budget_is_paper_n90_nc30_and_counted_exactly(name: str) -> None:
    prob = Recording(Sphere(10))
    res = make_optimizer(name).run(prob, Termination(), rng())
    sizes = [len(b) for b in prob.batches]
    assert sizes == [90] * 31  # initial population + NC = 30 iterations, one batch each
    assert res.nfev == sum(sizes) == 2790
    assert res.nit == 30 and res.message == "max_iter reached"
    assert len(res.history) == len(res.history_nfev) == len(res.history_time) == 31
    assert list(res.history_nfev) == list(np.arange(1, 32) * 90)
    assert np.all(np.diff(res.history) <= 0)
    assert np.all(np.diff(res.history_time) >= 0)
    assert res.fun == res.history[-1] == pytest.approx(float(Sphere(10)(res.x[None])[0]))


@pytest.mark.parametrize("name", NAMES)
def test_all_evaluated_candidates_are_inside_the_box(name: str) -> None:
    for boundary in ("clip", "reflect"):
        prob = Recording(Rastrigin(5))
        make_optimizer(name, population=20, boundary=boundary).run(
            prob, Termination(max_iter=15), rng(3))
        X = np.concatenate(prob.batches)
        assert np.all(X >= prob.lower) and np.all(X <= prob.upper)


@pytest.mark.parametrize("budget", [90, 100, 1000, 2790])
def test_max_evals_is_never_exceeded(budget: int) -> None:
    prob = Recording(Sphere(4))
    res = make_optimizer("ba").run(prob, Termination(max_evals=budget), rng())
    assert res.nfev == sum(len(b) for b in prob.batches) == (budget // 90) * 90
    assert res.nfev <= budget and "max_evals" in res.message


def test_max_evals_smaller_than_first_batch_is_an_error() -> None:
    with pytest.raises(ParameterError, match="smaller than the first batch"):
        make_optimizer("ba").run(Sphere(3), Termination(max_evals=50), rng())


def test_target_stops_early() -> None:
    res = make_optimizer("ba").run(Sphere(2), Termination(target=1e-2, max_iter=500), rng())
    assert res.fun <= 1e-2 and res.nit < 500 and "target" in res.message


def test_stagnation_counts_iterations_without_improvement() -> None:
    res = make_optimizer("ba", population=10).run(Flat(), Termination(stagnation=4), rng())
    assert res.nit == 4 and "no improvement" in res.message


def test_max_time_stops_the_run() -> None:
    prob = Recording(Sphere(3), delay=0.02)
    res = make_optimizer("ba", population=10).run(
        prob, Termination(max_time=0.1, max_iter=10_000), rng())
    assert res.message == "max_time reached"
    assert 0.1 <= res.time_s < 2.0 and res.nit < 50


def test_callback_sees_progress_and_can_stop() -> None:
    seen = []

    def cb(info) -> bool:
        seen.append((info.nit, info.nfev, info.best_f))
        return info.nit == 3

    res = make_optimizer("ba", population=10).run(Sphere(3), Termination(max_iter=20), rng(),
                                                 callback=cb)
    assert res.nit == 3 and res.message == "stopped by callback"
    assert [s[0] for s in seen] == [0, 1, 2, 3]
    assert [s[1] for s in seen] == [10, 20, 30, 40]


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_identical_other_seed_different(name: str) -> None:
    def go(seed: int):
        return make_optimizer(name, population=30).run(Rastrigin(6), Termination(max_iter=10),
                                                      rng(seed))
    a, b, c = go(7), go(7), go(8)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.history, b.history)
    assert not np.array_equal(a.x, c.x)


def test_ask_tell_protocol_misuse_is_reported() -> None:
    opt = make_optimizer("ba", population=5)
    with pytest.raises(RuntimeError):
        opt.ask()
    opt.setup(Sphere(2), rng())
    with pytest.raises(RuntimeError):
        opt.tell(np.zeros((5, 2)), np.zeros(5))
    X = opt.ask()
    with pytest.raises(RuntimeError):
        opt.ask()
    with pytest.raises(ValueError):
        opt.tell(X, np.zeros(4))


def test_nan_objective_counts_as_worst() -> None:
    opt = make_optimizer("ba", population=4)
    opt.setup(Sphere(2), rng())
    X = opt.ask()
    opt.tell(X, np.array([np.nan, 3.0, np.nan, 5.0]))
    assert opt.best_f == 3.0 and np.array_equal(opt.best_x, X[1])


def test_parameters_are_validated_with_clear_messages() -> None:
    with pytest.raises(ParameterError, match="unknown parameter"):
        make_optimizer("ba", loudness=0.5)
    with pytest.raises(ValueError, match="r0=1.5 must be a number in"):
        make_optimizer("ba", r0=1.5)
    with pytest.raises(UserError, match="population"):
        make_optimizer("ba", population=0)
    with pytest.raises(ParameterError, match="f_min"):
        make_optimizer("ba", f_min=3.0, f_max=1.0)
    with pytest.raises(ParameterError, match="max_iter"):
        Termination(max_iter=0)
    # the paper's (and Yang's) own settings must be accepted
    make_optimizer("ba", A0=0.95, r0=0.6, alpha=0.9, gamma=0.9, f_min=0.0, f_max=2.0)
    make_optimizer("ba", A0=2.0, alpha=1.0, population=1)


def test_boundary_handlers() -> None:
    lo, hi = np.zeros(2), np.full(2, 5.0)
    X = np.array([[5.5, -1.0], [12.0, 2.0], [-7.0, 5.0]])
    assert np.allclose(clip(X, lo, hi), [[5, 0], [5, 2], [0, 5]])
    assert np.allclose(reflect(X, lo, hi), [[4.5, 1.0], [2.0, 2.0], [3.0, 5.0]])
    flat = reflect(X, lo, np.array([0.0, 5.0]))
    assert np.all(flat[:, 0] == 0.0)
