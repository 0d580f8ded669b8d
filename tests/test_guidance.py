"""The potential field: paper mode is the true negative gradient of Eqs. 14–15 (finite
differences); band mode shortens paths and takes them out of no-fly zones."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.model.guidance import PotentialField
from uavplan.model.problem import PathProblem
from uavplan.model.scenario_file import load_scenario, parse_scenario

EPS, SIGMA = 0.2, 0.2


def potential(problem: PathProblem, X: np.ndarray) -> float:
    """Σ over interior waypoints of Eq. 14 + Eq. 15 (ρ in threat radii, ρ0 = 1), written out."""
    paths = problem.decode(X)[0, 1:-1]
    goal = problem.encoding.goal
    u = 0.5 * EPS * np.sum((paths - goal) ** 2)
    for t in problem.scenario.threats:
        for q in paths:
            rho = np.hypot(*(q[:2] - t.center[:2])) / t.radius - 1.0
            if 0 < rho < 1:
                u += 0.5 * SIGMA * t.radius ** 2 * (1 / rho - 1) ** 2
    return float(u)


def test_paper_field_is_the_negative_gradient_of_the_potentials():
    scn = parse_scenario({"start": [0, 0], "goal": [100, 0], "area": [[0, 100], [-60, 60]],
                          "waypoints": 4,
                          "threat": [{"center": [40, 16], "radius": 10, "factor": 1},
                                     {"center": [60, -17], "radius": 8, "factor": 1}]})
    problem = PathProblem(scn, guidance_mode="paper")
    X = np.array([[3.0, 0.0, -3.0, 1.0]])  # waypoints 2 and 3 at ρ in (0, 1) of the disks
    G = problem.guidance(X, EPS, SIGMA)
    h = 1e-6
    grad = np.array([(potential(problem, X + h * e) - potential(problem, X - h * e)) / (2 * h)
                     for e in np.eye(X.shape[1])])
    assert np.abs(G[0]).max() > 0.1  # the field is not trivially zero here
    np.testing.assert_allclose(G[0], -grad, rtol=1e-5, atol=1e-7)


def test_band_field_shortens_and_clears_paths():
    problem = PathProblem(load_scenario("paper-2d"))
    rng = np.random.default_rng(0)
    X = rng.uniform(problem.lower, problem.upper, (40, problem.dims))
    before = problem.evaluate(X)
    Y = X.copy()
    for _ in range(15):
        Y = Y + problem.guidance(Y, 0.8, 1.0)
    after = problem.evaluate(Y)
    assert np.median(after.length) < 0.5 * np.median(before.length)
    assert np.median(after.violations["no_fly"]) < 0.05 * np.median(before.violations["no_fly"])
    assert after.feasible.sum() >= 10 and before.feasible.sum() == 0
    assert np.all((Y >= problem.lower - 1e-12) & (Y <= problem.upper + 1e-12))


@pytest.mark.parametrize("name", ["paper-2d", "paper-3d"])
def test_band_field_without_repulsion_is_the_relaxation_alone(name):
    """Jacobi band (CPFIBA's field), σ = 0: one relaxation step, the paths drawn tauter and not
    pushed; σ > 0 on the same paths also clears them."""
    problem = PathProblem(load_scenario(name), guidance_mode="jacobi")
    X = np.random.default_rng(1).uniform(problem.lower, problem.upper, (30, problem.dims))
    taut = X + problem.guidance(X, 0.8, 0.0)
    pushed = X + problem.guidance(X, 0.8, 1.0)
    D = problem.waypoints
    padded = np.pad(X[:, :D], ((0, 0), (1, 1)))  # start and goal have offset 0
    expected = X[:, :D] + 0.8 * ((padded[:, :-2] + padded[:, 2:]) / 2 - X[:, :D])
    np.testing.assert_allclose(taut[:, :D], np.clip(expected, problem.lower[:D], problem.upper[:D]),
                               atol=1e-9)
    no_fly = problem.evaluate(taut).violations["no_fly"]
    assert no_fly.max() > 0  # random paths drawn taut still cross zones...
    assert problem.evaluate(pushed).violations["no_fly"].sum() < 0.7 * no_fly.sum()  # ...pushed, less


def test_exact_band_field_solves_the_band_in_one_step():
    """mode="band" solves the band's system exactly: with no zone to pin a waypoint, ε = 1
    draws any path straight in one step (the Jacobi step only relaxes it), ε = 0.5 halfway."""
    scn = parse_scenario({"start": [0, 0], "goal": [100, 0], "area": [[0, 100], [-60, 60]],
                          "waypoints": 6, "threat": []})
    exact = PathProblem(scn, guidance_mode="band")
    X = np.random.default_rng(3).uniform(exact.lower, exact.upper, (12, exact.dims))
    np.testing.assert_allclose(X + exact.guidance(X, 1.0, 0.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(X + exact.guidance(X, 0.5, 0.0), 0.5 * X, atol=1e-12)
    jacobi = PathProblem(scn, guidance_mode="jacobi")
    assert np.abs(X + jacobi.guidance(X, 1.0, 0.0)).max() > 1.0  # one relaxation step: not yet


def test_band_field_lifts_3d_paths_out_of_the_ground():
    problem = PathProblem(load_scenario("paper-3d"))
    D = problem.waypoints
    X = problem.encoding.straight()[None].copy()
    X[0, D:] = problem.lower[D:]  # every waypoint at the lowest altitude
    before = problem.evaluate(X).violations["clearance"][0]
    Y = X + problem.guidance(X, 0.8, 1.0)
    assert before > 0 and problem.evaluate(Y).violations["clearance"][0] < 0.5 * before


def test_unknown_mode_is_rejected_when_the_field_is_built():
    with pytest.raises(ValueError, match="guidance mode must be one of"):
        PathProblem(load_scenario("paper-2d"), guidance_mode="magnetic")
    problem = PathProblem(load_scenario("paper-2d"))
    with pytest.raises(ValueError, match="'magnetic'"):
        PotentialField(problem.encoding, problem.cost, "magnetic")


@pytest.mark.parametrize("mode", ["band", "jacobi", "paper"])
def test_the_problem_guidance_is_its_potential_field(mode):
    """PathProblem.guidance is PotentialField(encoding, cost, mode) called on the population."""
    problem = PathProblem(load_scenario("paper-3d"), guidance_mode=mode)
    field = PotentialField(problem.encoding, problem.cost, mode)
    X = np.random.default_rng(2).uniform(problem.lower, problem.upper, (9, problem.dims))
    np.testing.assert_array_equal(problem.guidance(X, 0.8, 1.0), field(X, 0.8, 1.0))
    np.testing.assert_array_equal(field(X[4], 0.8, 1.0), field(X, 0.8, 1.0)[4:5])  # one row
    assert field.mode == mode and problem.field.mode == mode
