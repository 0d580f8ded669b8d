"""The 3D seed stage's terrain classes: which side of (or over) each threat and terrain extremum
a ground track passes, the terrain-profile altitudes, and the routes the polish screens."""

from __future__ import annotations

import numpy as np
import pytest

from uavplan import load_scenario
from uavplan.errors import UserError
from uavplan.model.problem import PathProblem
from uavplan.planning.planner import plan
from uavplan.planning.polish import distinct_classes
from uavplan.planning.seed import (
    CLASS_ROUTES_3D,
    class_anchors,
    seed_routes,
    terrain_profile,
    track_classes,
)


def test_a_track_passes_an_anchor_on_one_side_or_over_it() -> None:
    """Axis along +x, normal +y: a track above the anchor is on its +1 side, below on −1,
    through its footprint 0."""
    anchors, footprint = np.array([[5.0, 0.0]]), np.array([1.0])
    tracks = np.array([[[0.0, 0.0], [5.0, 3.0], [10.0, 0.0]],
                       [[0.0, 0.0], [5.0, -3.0], [10.0, 0.0]],
                       [[0.0, 0.0], [5.0, 0.5], [10.0, 0.0]]])
    got = track_classes(tracks, anchors, footprint, np.array([0.0, 1.0]))
    assert got[:, 0].tolist() == [1, -1, 0]


def test_anchors_are_the_threats_then_the_terrain_peaks() -> None:
    """paper-3d: its threats' centres first (footprint their radius), then extrema inside the
    area, the highest peaks among them."""
    problem = PathProblem(load_scenario("paper-3d"))
    scn = problem.scenario
    anchors, footprint = class_anchors(problem)
    k = len(scn.threats)
    assert np.allclose(anchors[:k], [t.center[:2] for t in scn.threats])
    assert np.allclose(footprint[:k], [t.radius for t in scn.threats])
    (x0, x1), (y0, y1) = np.asarray(scn.area, dtype=float)
    rest = anchors[k:]
    assert len(rest) > 0
    assert np.all((rest[:, 0] > x0) & (rest[:, 0] < x1) & (rest[:, 1] > y0) & (rest[:, 1] < y1))
    ground = scn.ground.height(rest[:, 0], rest[:, 1])
    assert ground.max() > np.median(scn.ground.height(*np.meshgrid(
        np.linspace(x0, x1, 20), np.linspace(y0, y1, 20))))


@pytest.mark.parametrize("name", ["paper-3d", "jacksboro"])
def test_the_class_routes_are_of_distinct_classes_and_the_grid_seeds_start_the_search(
        name: str) -> None:
    """Every terrain-class route is in a class of its own; the search's seeds are the grid
    classes' as before (route_classes="grid" gives the same X and no class routes)."""
    problem = PathProblem(load_scenario(name))
    seeds = seed_routes(problem)
    grid = seed_routes(problem, classes="grid")
    assert np.array_equal(seeds.X, grid.X) and grid.classes is None
    assert seeds.classes is not None and 2 <= len(seeds.classes) <= CLASS_ROUTES_3D
    assert len(seeds.class_labels) == len(seeds.classes)
    assert len(distinct_classes(problem, list(seeds.classes))) == len(seeds.classes)
    assert np.all(seeds.classes >= problem.lower) and np.all(seeds.classes <= problem.upper)


def test_the_terrain_profile_clears_the_ground_within_the_climb_limit() -> None:
    """paper-3d's cheapest class track at its profile altitudes: every waypoint at least the
    clearance above the ground beneath it, no segment steeper than the limit, the offsets
    untouched."""
    problem = PathProblem(load_scenario("paper-3d"))
    x = seed_routes(problem).X[0]
    profiled = terrain_profile(problem, x[None])[0]
    D = problem.encoding.count
    assert np.array_equal(profiled[:D], x[:D])
    path = problem.decode(profiled[None])[0]
    cost = problem.cost
    ground = cost.terrain.height(path[1:-1, 0], path[1:-1, 1])
    assert np.all(path[1:-1, 2] >= ground + cost.min_clearance - 1e-9)
    seg = np.diff(path, axis=0)
    climb = np.abs(seg[:, 2]) / np.hypot(seg[:, 0], seg[:, 1])
    assert np.all(climb <= cost.climb_slope * (1 + 1e-9))


def test_the_polish_screens_the_class_routes_within_the_slack_of_the_best(monkeypatch) -> None:
    """paper-3d from its cheapest class route: the seeds and class routes within CLASS_SLACK of
    it are screened, one per class, at most CLASS_STARTS; those further above are not (with an
    unbounded slack and no cap more are); without class routes every seed of a distinct class
    is screened, as before."""
    import uavplan.planning.polish as polish_module

    problem = PathProblem(load_scenario("paper-3d"))
    seeds = seed_routes(problem)
    x, others = seeds.classes[0], np.vstack([seeds.X, seeds.classes[1:]])
    f, values = float(problem(x[None])[0]), problem(others)
    near = others[values <= (1 + polish_module.CLASS_SLACK) * f]
    assert 0 < len(near) < len(others)  # the slack keeps some and drops some
    want = len(distinct_classes(problem, [x, *near]))
    got = polish_module.polish_best(problem, x, f, seeds.X, max_iter=5,
                                    class_starts=seeds.classes[1:])
    assert got.starts == min(want, polish_module.CLASS_STARTS)
    monkeypatch.setattr(polish_module, "CLASS_SLACK", np.inf)
    monkeypatch.setattr(polish_module, "CLASS_STARTS", len(others) + 1)
    wider = polish_module.polish_best(problem, x, f, seeds.X, max_iter=5,
                                      class_starts=seeds.classes[1:])
    assert wider.starts > got.starts
    grid = polish_module.polish_best(problem, x, f, seeds.X, max_iter=5, classes="grid")
    assert grid.starts == len(distinct_classes(problem, [x, *seeds.X], "grid"))


def test_the_class_screen_counts_against_the_limit_when_it_chose(monkeypatch) -> None:
    """With class routes the search's best is screened even alone, then refined for the whole
    limit; among several starts the pick goes on for what its screen left of the limit."""
    import uavplan.planning.polish as polish_module

    problem = PathProblem(load_scenario("paper-3d"))
    seeds = seed_routes(problem)
    x = seeds.classes[0]
    f = float(problem(x[None])[0])
    calls: list[int] = []
    real = polish_module.polish

    def counted(problem, x0, **kwargs):
        calls.append(kwargs["max_iter"])
        return real(problem, x0, **kwargs)

    monkeypatch.setattr(polish_module, "polish", counted)
    screen = polish_module.CLASS_SCREEN_ITERATIONS
    monkeypatch.setattr(polish_module, "CLASS_SLACK", 0.0)  # only x is a start
    alone = polish_module.polish_best(problem, x, f, seeds.X[:0], max_iter=screen + 7,
                                      class_starts=seeds.classes[:0])
    assert alone.starts == 1 and calls == [screen, screen + 7]
    calls.clear()
    monkeypatch.setattr(polish_module, "CLASS_SLACK", np.inf)  # every class route a start
    several = polish_module.polish_best(problem, x, f, seeds.X[:0], max_iter=screen + 7,
                                        class_starts=seeds.classes[1:])
    assert several.starts == polish_module.CLASS_STARTS
    assert calls == [screen] * several.starts + [7]


def test_the_seed_note_names_the_class_routes_for_the_polish() -> None:
    """A default 3D plan's seed report names the classes kept for the polish; with
    route_classes="grid" there are none."""
    scenario = load_scenario("paper-3d")
    terrain = plan(scenario, seed=0, iterations=2)
    grid = plan(scenario, seed=0, iterations=2, route_classes="grid")
    assert "for the polish class 0" in next(s.note for s in terrain.stages if s.name == "seed")
    assert "for the polish" not in next(s.note for s in grid.stages if s.name == "seed")


def test_an_unknown_route_class_kind_is_a_user_error() -> None:
    """route_classes names one of the kinds or the plan refuses, naming it."""
    with pytest.raises(UserError, match="route classes: 'sideways'"):
        plan(load_scenario("paper-3d"), seed=0, iterations=1, route_classes="sideways")
