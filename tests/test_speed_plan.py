"""Who plans the timing: speed_plan "search" (the decision vector grows by a speed and a wait
per leg, timeline.ScheduleGenes) against the default 1D schedule per candidate ("dp"); and
the compiled timed-zone kernel against the per-pair route."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan.airspace.timed import TimedPolygons, TimedZone
from uavplan.airspace.types import Zone
from uavplan.model.problem import PathProblem
from uavplan.model.scenario_file import parse_scenario_text
from uavplan.optimize import CPFIBA
from uavplan.optimize.base import Termination

CROSSING = """
name = "crossing"
start = [0, 0]
goal = [1000, 0]
area = [[-100, 1100], [-600, 600]]
waypoints = 6
departure = 0

[vehicle]
speed = 10
{vehicle}

[[zone]]
name = "closure"
polygon = [[400, -550], [600, -550], [600, 550], [400, 550]]
active = [[0, 60]]

[[threat]]
center = [800, -400]
velocity = [0, 4]
radius = 60
factor = 1
"""


def _scenario(vehicle: str):
    return parse_scenario_text(CROSSING.format(vehicle=vehicle), "crossing.toml")


def _search(problem: PathProblem, seed: int, iterations: int = 40) -> np.ndarray:
    return CPFIBA(30).run(problem, Termination(max_iter=iterations),
                          np.random.default_rng(seed)).x


@pytest.mark.parametrize("vehicle", ["allow_wait = true", "min_speed = 4\nmax_speed = 12",
                                     "allow_wait = true\nmin_speed = 4\nmax_speed = 12"])
def test_search_genes_decode_to_valid_times(vehicle: str):
    """Random decision vectors in the bounds decode to arrival times that never decrease,
    speeds within [min_speed, max_speed], waits ≥ 0 only where allow_wait and never at the
    goal; the decision vector has one speed gene with a range and one wait gene per leg."""
    scn = _scenario(vehicle)
    problem = PathProblem(scn, speed_plan="search")
    waits, ranged = scn.allow_wait, scn.min_speed is not None
    assert problem.dims == problem.encoding.dims + ranged + waits * (scn.waypoints + 1)
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper, (200, problem.dims))
    profile = problem.schedule(X)
    assert np.all((profile.speed >= (scn.min_speed or 10)) & (profile.speed <= (scn.max_speed
                                                                                 or 10)))
    assert ranged == (np.ptp(profile.speed) > 0)
    if waits:
        assert np.all(profile.waits >= 0) and np.all(profile.waits[:, -1] == 0)
        assert (profile.waits == 0).mean() > 0.3 and profile.waits.max() > 0
    else:
        assert profile.waits is None
    paths = problem.decode(X)
    seg_len = np.linalg.norm(np.diff(paths, axis=1), axis=2)
    arrive, leave = problem.cost.space_time.timeline.times(seg_len, profile.waits,
                                                           profile.speed)
    assert np.all(np.diff(arrive, axis=1) >= 0) and np.all(leave >= arrive)
    assert np.allclose(np.diff(arrive, axis=1),
                       seg_len / profile.speed[:, None] + (leave - arrive)[:, :-1])


def test_dp_is_the_default_and_search_needs_a_choice_of_timing():
    """Without waits or a speed range there is nothing to search: the same problem as "dp";
    an unknown plan is refused."""
    scn = _scenario("")
    assert PathProblem(scn).speed_plan == "dp"
    search = PathProblem(scn, speed_plan="search")
    assert search.genes is None and search.dims == PathProblem(scn).dims
    with pytest.raises(ValueError, match="speed_plan"):
        PathProblem(scn, speed_plan="fast")


def test_searched_feasible_plan_is_feasible_in_space_time_and_repeatable():
    """The wall closes the route for 60 s, so only a wait clears it: the searched schedule's
    best path is feasible, and dense sampling (10 ms) of its flight finds it inside the
    closure never while the closure is active and never inside the moving disk; the same
    seed gives the same decision vector."""
    scn = _scenario("allow_wait = true")
    problem = PathProblem(scn, speed_plan="search")
    x = _search(problem, 3)
    assert np.array_equal(x, _search(PathProblem(scn, speed_plan="search"), 3))
    ev = problem.evaluate(x[None])
    assert ev.feasible[0], ev.row(0)["violations"]
    profile = problem.schedule(x[None])
    assert profile.waits.sum() > 0
    path = problem.decode(x[None])[0]
    seg_len = np.linalg.norm(np.diff(path, axis=0), axis=1)[None]
    arrive, leave = problem.cost.space_time.timeline.times(seg_len, profile.waits,
                                                           profile.speed)
    knots_t = np.ravel(np.column_stack([arrive[0], leave[0]]))
    ts = np.arange(0.0, knots_t[-1], 0.01)
    x_at = np.interp(ts, knots_t, np.repeat(path[:, 0], 2))
    y_at = np.interp(ts, knots_t, np.repeat(path[:, 1], 2))
    inside_closure = (x_at > 400) & (x_at < 600) & (np.abs(y_at) < 550)
    assert not np.any(inside_closure & (ts <= 60))
    assert np.all(np.hypot(x_at - 800, y_at - (-400 + 4 * ts)) >= 60 - 1e-6)
    # without a wait the same route is infeasible: the genes, not luck, cleared it
    flat = x.copy()
    flat[problem.encoding.dims:] = -problem.genes.max_wait
    assert not problem.evaluate(flat[None]).feasible[0]


def test_timed_polygon_kernel_matches_the_pair_route():
    """polygon_depth (zones outer, a space-time box pass, then the exact kernel) sums the same
    depths as pair_depths (the static pair filter, then each active part by the static
    kernel), on 20 000 random segment × zone pairs of 40 zones with one or two windows."""
    rng = np.random.default_rng(11)
    zones = []
    for _ in range(40):
        c, r = rng.uniform(-40, 40, 2), rng.uniform(2, 8)
        a = np.sort(rng.uniform(0, 2 * np.pi, 6))
        ring = tuple((float(c[0] + r * np.cos(t)), float(c[1] + r * np.sin(t))) for t in a)
        w0 = rng.uniform(-5, 30)
        windows = ((w0, w0 + rng.uniform(1, 10)),) if rng.random() < 0.5 else (
            (w0, w0 + 2.0), (w0 + 5.0, w0 + 9.0))
        zones.append(TimedZone(Zone(ring), windows))
    timed = TimedPolygons.of(zones, 0.0, (0.0, 0.0))
    M = 500
    p = rng.uniform(-50, 50, (M, 2))
    v = rng.uniform(-30, 30, (M, 2)) * (rng.random((M, 1)) < 0.9)
    t0 = rng.uniform(-5, 35, M)
    t1 = t0 + rng.uniform(0, 8, M) * (rng.random(M) < 0.95)
    depth = timed.depth(p, v, t0, t1)
    seg, _, pair = timed.pair_depths(p, v, t0, t1)
    expected = np.bincount(seg, weights=pair, minlength=M)
    assert (expected > 0).sum() > 50
    assert np.array_equal(depth > 0, expected > 0)
    assert np.allclose(depth, expected, rtol=1e-12, atol=1e-12)


def test_search_genes_leave_a_static_problem_alone():
    """A problem without anything timed has no genes whatever the plan (nothing to time)."""
    scn = _scenario("allow_wait = true")
    from dataclasses import replace

    static = replace(scn, dynamic=type(scn.dynamic)())
    assert PathProblem(static, speed_plan="search").genes is None
