"""CPFIBA's three mechanisms on their own: success-rate inertia, guidance hook, chaos."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.optimize import CPFIBA, ParameterError, Termination
from uavplan.optimize.cpfiba import PAPER_VARIANT
from uavplan.optimize.testfunctions import Rastrigin, Sphere


class Guided(Sphere):
    """Sphere with a guidance hook that pulls towards the origin and records its calls."""

    def __init__(self, dims: int = 4) -> None:
        super().__init__(dims)
        self.calls: list[tuple[np.ndarray, float, float]] = []

    def guidance(self, X: np.ndarray, attract: float, repel: float) -> np.ndarray:
        self.calls.append((X.copy(), attract, repel))
        return -attract * X


class Flat(Sphere):
    """Nothing ever improves: drives the stagnation counter."""

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return np.ones(len(X))


def started(opt: CPFIBA, problem, seed: int = 0) -> CPFIBA:
    opt.setup(problem, np.random.default_rng(seed))
    X = opt.ask()
    opt.tell(X, problem(X))
    return opt


@pytest.mark.parametrize("improving", [0, 7, 13, 20])
def test_inertia_follows_the_success_rate(improving: int) -> None:
    prob = Sphere(3)
    opt = started(CPFIBA(population=20, w_min=0.3, w_max=0.8), prob)
    X = opt.ask()
    opt.tell(X, prob(X))  # one real iteration so that velocities are non-zero
    X = opt.ask()
    f = opt.fx + 1.0
    f[:improving] = opt.fx[:improving] - 1.0
    opt.tell(X, f)
    assert opt.success_rate == improving / 20
    v_old, x_old, best = opt.v.copy(), opt.x.copy(), opt.best_x
    opt.ask()
    w = 0.3 + 0.5 * improving / 20
    assert opt.inertia == pytest.approx(w) and 0.3 <= opt.inertia <= 0.8
    np.testing.assert_allclose(opt.v, w * v_old + (x_old - best) * opt.last_freq[:, None])


def test_inertia_stays_within_bounds_during_a_run() -> None:
    seen = []
    opt = CPFIBA(population=30)
    opt.run(Rastrigin(5), Termination(max_iter=20), np.random.default_rng(1),
            callback=lambda info: seen.append(opt.inertia))
    assert all(0.4 <= w <= 0.9 for w in seen) and len(set(seen)) > 3


def test_guidance_hook_is_called_and_added_to_the_move() -> None:
    prob = Guided()
    opt = started(CPFIBA(population=12, r0=1.0, gamma=1e6, attract=0.3, repel=0.1,
                         guidance_to="position", guide_init=0, push_every=1), prob)
    for _ in range(3):
        x_old = opt.x.copy()
        X = opt.ask()
        G, a, r = prob.calls[-1][0], prob.calls[-1][1], prob.calls[-1][2]
        assert (a, r) == (0.3, 0.1)
        np.testing.assert_array_equal(G, x_old)
        np.testing.assert_allclose(X, np.clip(x_old + opt.v - 0.3 * x_old, prob.lower, prob.upper))
        opt.tell(X, prob(X))
    assert len(prob.calls) == 3


def test_guidance_on_candidates_and_initial_population() -> None:
    """Default (improved) CPFIBA: G applied to each moved candidate, and guide_init times at start."""
    prob = Guided()
    opt = CPFIBA(population=12, r0=1.0, gamma=1e6, attract=0.3, repel=0.1, guide_init=2)
    opt.setup(prob, np.random.default_rng(0))
    X0 = opt.ask()
    assert len(prob.calls) == 2  # two field steps before the first evaluation
    np.testing.assert_allclose(X0, np.clip(prob.calls[-1][0] * 0.7, prob.lower, prob.upper))
    opt.tell(X0, prob(X0))
    x_old = opt.x.copy()
    X = opt.ask()
    moved = np.clip(x_old + opt.v, prob.lower, prob.upper)  # BA's move, every bat global (r0 = 1)
    np.testing.assert_allclose(prob.calls[-1][0], moved)
    np.testing.assert_allclose(X, np.clip(moved - 0.3 * moved, prob.lower, prob.upper))


@pytest.mark.parametrize("guidance_to", ["candidate", "position"])
def test_taut_initial_steps_and_the_repulsion_every_few_iterations(guidance_to: str) -> None:
    """The first taut_init initial steps ask for repel 0, then sigma; in the iterations sigma
    comes every push_every-th time (the first included), 0 otherwise; attract is always eps."""
    prob = Guided()
    opt = CPFIBA(population=12, attract=0.3, repel=0.1, guide_init=4, taut_init=3, push_every=3,
                 guidance_to=guidance_to)
    opt.run(prob, Termination(max_iter=6), np.random.default_rng(0))
    asked = [(a, r) for _, a, r in prob.calls]
    assert asked == [(0.3, 0.0)] * 3 + [(0.3, 0.1)] + [(0.3, 0.1), (0.3, 0.0), (0.3, 0.0)] * 2


def test_guidance_changes_the_trajectory_and_can_be_switched_off() -> None:
    def run(problem, **kw):
        return CPFIBA(population=20, **kw).run(problem, Termination(max_iter=10),
                                              np.random.default_rng(3))
    with_g = run(Guided())
    without = run(Guided(), guidance=False)
    plain = run(Sphere(4))
    assert not np.array_equal(with_g.history, without.history)
    np.testing.assert_array_equal(without.history, plain.history)
    via_v = run(Guided(), guidance_to="velocity")
    assert not np.array_equal(via_v.history, with_g.history)


def test_guidance_of_the_wrong_shape_is_reported() -> None:
    class Bad(Sphere):
        def guidance(self, X, attract, repel):
            return np.zeros(3)

    with pytest.raises(ValueError, match="guidance"):
        CPFIBA(population=5).run(Bad(3), Termination(max_iter=2), np.random.default_rng(0))


def test_chaotic_perturbation_replaces_the_worst_bats_when_stagnating() -> None:
    prob = Flat(4)
    opt = started(CPFIBA(population=20, chaos_patience=2, chaos_share=0.25, chaos_radius=0.1),
                  prob)
    chaotic_rows = []
    for it in range(1, 6):
        z_before = opt._z.copy()
        X = opt.ask()
        chaotic_rows.append(opt.last_chaotic.sum())
        if opt.last_chaotic.any():
            d = np.abs(X[opt.last_chaotic] - opt.best_x)
            assert np.all(d <= 0.1 * (prob.upper - prob.lower) + 1e-12)
            assert not np.array_equal(opt._z, z_before)
            assert np.all((opt._z > 0) & (opt._z < 1))
        opt.tell(X, prob(X))
        assert opt.stall == it
    assert chaotic_rows == [0, 0, 5, 5, 5]  # after 2 iterations without improvement


def test_chaos_modes() -> None:
    prob = Sphere(3)
    z_init = CPFIBA(population=30, chaos="init")
    z_init.setup(prob, np.random.default_rng(0))
    z = (z_init.ask() - prob.lower) / (prob.upper - prob.lower)
    np.testing.assert_allclose(z[1:], 4 * z[:-1] * (1 - z[:-1]), atol=1e-9)
    plain = CPFIBA(population=30, chaos="none")
    plain.setup(prob, np.random.default_rng(0))
    u = (plain.ask() - prob.lower) / (prob.upper - prob.lower)
    assert not np.allclose(u[1:], 4 * u[:-1] * (1 - u[:-1]), atol=1e-3)
    flat = Flat(3)
    none = started(CPFIBA(population=10, chaos="none"), flat)
    for _ in range(5):
        X = none.ask()
        assert not none.last_chaotic.any()
        none.tell(X, flat(X))


def test_cpfiba_parameters() -> None:
    p = CPFIBA().params
    assert (p["w_min"], p["w_max"], p["attract"], p["repel"], p["mu"]) == (0.4, 0.9, 0.8, 1.0, 4)
    assert (p["guidance_to"], p["guide_init"], p["taut_init"], p["push_every"]) == (
        "candidate", 17, 15, 2)
    paper = CPFIBA(**PAPER_VARIANT).params
    assert (paper["attract"], paper["repel"], paper["guidance_to"], paper["guide_init"],
            paper["push_every"]) == (0.2, 0.2, "position", 0, 1)
    with pytest.raises(ParameterError, match="w_min"):
        CPFIBA(w_min=0.9, w_max=0.4)
    with pytest.raises(ParameterError, match="mu"):
        CPFIBA(mu=4.5)
    with pytest.raises(ParameterError, match="chaos"):
        CPFIBA(chaos="sometimes")
