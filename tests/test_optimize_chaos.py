"""The logistic map (Eq. 22): stays in (0, 1), is chaotic, never settles on a degenerate orbit."""

from __future__ import annotations

import numpy as np

from uavplan.optimize.chaos import (
    chaotic_population,
    degenerate_points,
    guard,
    logistic_map,
    logistic_sequence,
)


def test_is_the_logistic_map_away_from_degenerate_points() -> None:
    x = np.array([0.1, 0.3, 0.6, 0.9, 0.123])
    np.testing.assert_allclose(logistic_map(x), 4.0 * x * (1.0 - x))
    np.testing.assert_allclose(logistic_map(x, mu=3.7), 3.7 * x * (1.0 - x))


def test_orbits_stay_strictly_inside_the_unit_interval() -> None:
    rng = np.random.default_rng(0)
    orbit = logistic_sequence(rng.random(50), 20_000)
    assert orbit.min() > 0.0 and orbit.max() < 1.0
    assert np.isfinite(orbit).all()


def test_lyapunov_exponent_is_ln2() -> None:
    """Chaos: the mean log stretching rate ln|mu (1 - 2 x)| is positive, ln 2 for mu = 4."""
    orbit = logistic_sequence(np.random.default_rng(1).random(20), 20_000)
    lam = np.mean(np.log(np.abs(4.0 * (1.0 - 2.0 * orbit))))
    assert abs(lam - np.log(2.0)) < 0.02


def test_degenerate_starts_are_moved_off_and_then_wander() -> None:
    starts = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 0.5 + 1e-17, 1e-300, -0.2, 1.7, np.nan])
    assert set(degenerate_points(4.0)) == {0.0, 0.25, 0.5, 0.75, 1.0}
    orbit = logistic_sequence(starts, 2000)
    pts = np.array(degenerate_points(4.0))
    assert np.min(np.abs(orbit[..., None] - pts)) > 1e-10
    for j in range(len(starts)):
        assert len(np.unique(orbit[:, j])) > 1900  # no fixed point, no short cycle


def test_guard_leaves_good_values_alone() -> None:
    x = np.array([0.1, 0.3, 0.9])
    np.testing.assert_array_equal(guard(x), x)


def test_chaotic_population_fills_the_box_along_logistic_orbits() -> None:
    lower, upper = np.array([-1.0, 0.0, 10.0]), np.array([1.0, 5.0, 20.0])
    X, last = chaotic_population(np.random.default_rng(2), 40, lower, upper)
    assert X.shape == (40, 3)
    assert np.all(X > lower) and np.all(X < upper)
    z = (X - lower) / (upper - lower)
    np.testing.assert_allclose(z[1:], 4.0 * z[:-1] * (1.0 - z[:-1]), atol=1e-9)
    np.testing.assert_allclose(last, z[-1])


def test_guard_moves_exactly_the_values_within_tolerance_of_a_degenerate_point() -> None:
    """Just inside 1e-10 of any degenerate point (for several mu) is moved off; just outside is kept."""
    for mu in (4.0, 3.7, 2.0, 4.0 / 3.0, 3.0):
        for p in degenerate_points(mu):
            inside = np.array([p - 0.5e-10, p + 0.5e-10])
            outside = np.array([p - 2e-10, p + 2e-10])
            inside = inside[(inside > 0.0) & (inside < 1.0)]
            outside = outside[(outside > 1e-10) & (outside < 1.0 - 1e-10)]
            assert np.all(guard(inside, mu) != inside), (mu, p)
            np.testing.assert_array_equal(guard(outside, mu), outside)
    moved = guard(np.array([np.inf, -np.inf, np.nan, 2.0, -1.0]))
    assert np.all((moved > 0.0) & (moved < 1.0))
