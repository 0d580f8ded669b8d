"""The evaluation's reused work arrays (uavplan.workspace) leak nothing from call to call, and the
compiled peaks clearance (terrain.peaks_kernel) gives the NumPy version's values bit for bit."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import uavplan
from uavplan.model.cost import VIOLATION_KINDS, Evaluation
from uavplan.terrain import ground
from uavplan.terrain.ground import PeaksTerrain, clearance_steps
from uavplan.workspace import Workspace

SCENARIOS = ["paper-2d", "paper-3d", "jacksboro", "jacksboro-airspace"]


def figures(e: Evaluation) -> dict[str, np.ndarray]:
    """Every array of an evaluation, copied: J's terms and each violation."""
    out = {k: np.array(getattr(e, k)) for k in ("total", "length", "threat", "fuel")}
    out.update({k: np.array(e.violations[k]) for k in VIOLATION_KINDS})
    return out


def assert_identical(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def population(problem: uavplan.PathProblem, n: int, seed: int) -> np.ndarray:
    """Random decision vectors in the bounds, a third of them near the straight path (near
    feasible: clearance and zone depths around 0)."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(problem.lower, problem.upper, (n, problem.dims))
    X[::3] = np.clip(problem.encoding.straight() + rng.normal(0, 2, X[::3].shape),
                     problem.lower, problem.upper)
    return X


@pytest.fixture(scope="module", params=SCENARIOS)
def scenario(request: pytest.FixtureRequest):
    return uavplan.load_scenario(request.param)


def test_the_same_population_twice_gives_the_same_figures(scenario) -> None:
    problem = uavplan.PathProblem(scenario)
    X = population(problem, 90, 0)
    first = figures(problem.evaluate(X))
    objective = problem(X).copy()
    assert_identical(first, figures(problem.evaluate(X)))
    assert np.array_equal(objective, problem(X))


def test_batch_sizes_in_turn_match_a_fresh_problem(scenario) -> None:
    """N = 90, then 7, then 90 again (and a single path), each against a new PathProblem whose
    work arrays were never used: what one batch leaves in the workspace never reaches the next."""
    problem = uavplan.PathProblem(scenario)
    batches = [population(problem, n, seed) for seed, n in enumerate([90, 7, 90, 1])]
    for X in batches + batches[::-1]:
        fresh = uavplan.PathProblem(scenario)
        assert_identical(figures(fresh.evaluate(X)), figures(problem.evaluate(X)))


def test_two_problems_used_alternately_match_fresh_ones() -> None:
    a = uavplan.PathProblem(uavplan.load_scenario("paper-2d"))
    b = uavplan.PathProblem(uavplan.load_scenario("paper-3d"), waypoints=12)
    Xa, Xb = population(a, 90, 1), population(b, 90, 2)
    want_a = figures(uavplan.PathProblem(a.scenario).evaluate(Xa))
    want_b = figures(uavplan.PathProblem(b.scenario, waypoints=12).evaluate(Xb))
    for _ in range(3):
        assert_identical(want_a, figures(a.evaluate(Xa)))
        assert_identical(want_b, figures(b.evaluate(Xb)))


def test_returned_arrays_are_not_work_arrays() -> None:
    """An evaluation's arrays survive the next call: none of them is a reused buffer."""
    problem = uavplan.PathProblem(uavplan.load_scenario("paper-3d"))
    X, Y = population(problem, 90, 3), population(problem, 90, 4)
    kept = problem.evaluate(X)
    objective = problem(X)
    want = figures(kept)
    problem.evaluate(Y)
    problem(Y)
    assert_identical(want, figures(kept))
    assert np.array_equal(objective, uavplan.PathProblem(problem.scenario)(X))


def test_threads_sharing_a_problem_get_their_own_work_arrays() -> None:
    problem = uavplan.PathProblem(uavplan.load_scenario("paper-2d"))
    batches = [population(problem, 90, seed) for seed in range(4)]
    want = [uavplan.PathProblem(problem.scenario)(X) for X in batches]
    wrong: list[int] = []

    def work(i: int) -> None:
        for _ in range(30):
            if not np.array_equal(problem(batches[i]), want[i]):
                wrong.append(i)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert wrong == []


def test_workspace_reuses_by_name_and_shape_and_stays_bounded(monkeypatch) -> None:
    from uavplan import workspace

    work = Workspace()
    a = work("a", (3, 4))
    assert work("a", (3, 4)) is a and work("a", (4, 3)) is not a and work("b", (3, 4)) is not a
    monkeypatch.setattr(workspace, "MAX_BYTES", 1000)
    big = work("big", (100,))  # 800 bytes: the next one starts the workspace afresh
    assert work("big2", (100,)) is not big and work("big", (100,)) is not big


@pytest.mark.parametrize("pits", [False, True])
def test_compiled_peaks_samples_match_numpy_bit_for_bit(pits: bool) -> None:
    """The compiled samples against the NumPy ones (the version before the kernels), on
    20 000 segments over paper-3d's peaks (and the same with every other peak a pit), at
    the 20-step, the resolution's and the refined sample counts, many of them grazing the
    ground (where skipping a stretch is decided closest)."""
    terrain = uavplan.load_scenario("paper-3d").ground
    assert isinstance(terrain, PeaksTerrain)
    if pits:
        heights = terrain.heights * np.where(np.arange(len(terrain.heights)) % 2, -0.5, 1.0)
        terrain = PeaksTerrain(terrain.base, terrain.centers, heights, terrain.spreads)
    rng = np.random.default_rng(5)
    n = 20_000
    a = rng.uniform(0, 100, (n, 2))
    b = np.where(rng.random((n, 1)) < 0.5, a + rng.normal(0, 8, (n, 2)), rng.uniform(0, 100, (n, 2)))
    ground = terrain.height(np.concatenate([a, b])[:, 0], np.concatenate([a, b])[:, 1])
    z = ground + 5.0 + rng.normal(0, 3, 2 * n) * (rng.random(2 * n) < 0.7)
    start = np.column_stack([a, z[:n]])
    delta = np.column_stack([b - a, z[n:] - z[:n]])
    steps = clearance_steps(np.hypot(delta[:, 0], delta[:, 1]), terrain.resolution)
    steps[::7] *= 8  # refined segments
    got = terrain._sampled_compiled(start, delta, 5.0, steps)
    assert np.array_equal(got, terrain._sampled_numpy(start, delta, 5.0, steps))
    assert (got > 0).any() and (got < 0).any()


def test_numpy_samples_until_the_compiled_ones_pay_off(monkeypatch) -> None:
    """Without numba loaded, the first COMPILE_AFTER_SAMPLES samples are NumPy's; past them
    (or with numba loaded) the compiled kernels take over."""
    monkeypatch.setattr(ground, "_numpy_samples", [0])
    monkeypatch.setattr(ground, "COMPILE_AFTER_SAMPLES", 100)
    monkeypatch.delitem(ground.sys.modules, "numba", raising=False)
    assert not ground.compiled_sampling(60) and not ground.compiled_sampling(60)
    assert ground.compiled_sampling(1)
    monkeypatch.setattr(ground, "_numpy_samples", [0])
    monkeypatch.setitem(ground.sys.modules, "numba", object())
    assert ground.compiled_sampling(1)


@pytest.mark.parametrize("pits", [False, True])
def test_compiled_bounds_match_numpy_bit_for_bit(pits: bool, monkeypatch) -> None:
    """The peaks' upper bound along segments and their curvature bound, compiled and not."""
    terrain = uavplan.load_scenario("paper-3d").ground
    if pits:
        heights = terrain.heights * np.where(np.arange(len(terrain.heights)) % 2, -0.5, 1.0)
        terrain = PeaksTerrain(terrain.base, terrain.centers, heights, terrain.spreads)
    rng = np.random.default_rng(6)
    a = rng.uniform(-20, 120, (5000, 2))
    d = np.where(rng.random((5000, 1)) < 0.1, 0.0, rng.normal(0, 30, (5000, 2)))
    monkeypatch.setattr(ground, "compiled_sampling", lambda samples: True)
    compiled = terrain.upper_bound_along(a, d), terrain.curvature_bound(a, d)
    monkeypatch.setattr(ground, "compiled_sampling", lambda samples: False)
    plain = terrain.upper_bound_along(a, d), terrain.curvature_bound(a, d)
    assert np.array_equal(compiled[0], plain[0]) and np.array_equal(compiled[1], plain[1])


@pytest.mark.parametrize("pits", [False, True])
def test_positive_shortfall_is_the_clamped_numpy_shortfall_bit_for_bit(pits: bool,
                                                                     monkeypatch) -> None:
    """The cost model's clearance (compiled, skipping what cannot change a positive value)
    against max(segment_shortfall, 0) in NumPy, on random segments and on short ones
    grazing the ground (most ends 0–4 m above ground + 5: many segments just above, many
    just below), so that every shortcut (screen, floors, exact error only near 0, refinement) is taken."""
    terrain = uavplan.load_scenario("paper-3d").ground
    if pits:
        heights = terrain.heights * np.where(np.arange(len(terrain.heights)) % 2, -0.5, 1.0)
        terrain = PeaksTerrain(terrain.base, terrain.centers, heights, terrain.spreads)
    rng = np.random.default_rng(8)
    n = 12_000
    a = rng.uniform(0, 100, (n, 2))
    b = np.where(rng.random((n, 1)) < 0.5, a + rng.normal(0, rng.choice([1.0, 5.0, 20.0], (n, 1)),
                                                         (n, 2)), rng.uniform(0, 100, (n, 2)))
    ends = np.concatenate([a, b])
    z = terrain.height(ends[:, 0], ends[:, 1]) + 5.0 + rng.uniform(0, 2, 2 * n) ** 2
    high = rng.random(2 * n) < 0.2  # and a fifth of the ends anywhere up to 200 m
    z[high] = rng.uniform(0, 200, int(high.sum()))
    start, delta = np.column_stack([a, z[:n]]), np.column_stack([b - a, z[n:] - z[:n]])
    monkeypatch.setattr(ground, "compiled_sampling", lambda samples: True)
    got = terrain.positive_shortfall(start, delta, 5.0)
    monkeypatch.setattr(ground, "compiled_sampling", lambda samples: False)
    expected = np.maximum(terrain.segment_shortfall(start, delta, 5.0), 0.0)
    assert np.array_equal(got, expected)
    assert 0.1 < np.mean(got > 0) < 0.9
