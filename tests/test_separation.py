"""The fleet's independent separation check against dense sampling in time."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.model.separation import Trajectory, fleet_separation, pair_separation


def _random_flight(rng: np.random.Generator, name: str, dim: int) -> Trajectory:
    k = int(rng.integers(2, 7))
    points = rng.uniform(0, 200, (k, dim))
    if dim == 3:
        points[:, 2] = rng.uniform(0, 60, k)
    times = np.cumsum(np.concatenate([[rng.uniform(0, 30)], rng.uniform(0.5, 20, k - 1)]))
    return Trajectory(name, points, times)


def _sampled(a: Trajectory, b: Trajectory, vertical: float) -> float:
    lo, hi = max(a.times[0], b.times[0]), min(a.times[-1], b.times[-1])
    if lo > hi:
        return np.inf
    t = np.linspace(lo, hi, 20001)
    rel = b.position(t) - a.position(t)
    near = np.abs(rel[:, 2]) < vertical if rel.shape[1] == 3 else np.ones(len(t), bool)
    return float(np.min(np.hypot(rel[near, 0], rel[near, 1]))) if near.any() else np.inf


@pytest.mark.parametrize("dim", [2, 3])
def test_closest_approach_matches_dense_sampling(dim) -> None:
    rng = np.random.default_rng(dim)
    for _ in range(300):
        a, b = _random_flight(rng, "a", dim), _random_flight(rng, "b", dim)
        exact = pair_separation(a, b, 30.0, 15.0)
        sampled = _sampled(a, b, 15.0)
        if np.isinf(sampled):
            # sampling can miss a brief vertical overlap, never invent one
            assert exact.horizontal_m <= sampled
            continue
        assert exact.horizontal_m <= sampled + 1e-9
        span = max(a.times[-1] - a.times[0], b.times[-1] - b.times[0])
        speed = 2 * 400 / 0.5  # an upper bound on the relative speed of these flights
        assert exact.horizontal_m >= sampled - speed * span / 20000 - 1e-9


def test_head_on_at_the_same_altitude_is_a_conflict_and_stacked_is_not() -> None:
    t = np.array([0.0, 100.0])
    east = Trajectory("east", np.array([[0.0, 0.0, 50.0], [1000.0, 0.0, 50.0]]), t)
    west = Trajectory("west", np.array([[1000.0, 0.0, 50.0], [0.0, 0.0, 50.0]]), t)
    above = Trajectory("above", np.array([[1000.0, 0.0, 70.0], [0.0, 0.0, 70.0]]), t)
    sep = pair_separation(east, west, 30.0, 15.0)
    assert sep.conflict and sep.horizontal_m == pytest.approx(0.0) and sep.time_s == pytest.approx(50)
    assert not pair_separation(east, above, 30.0, 15.0).conflict  # 20 m above: separated
    later = Trajectory("later", west.points, t + 200.0)
    assert fleet_separation([east, later], 30.0, 15.0) == []  # never in the air together
