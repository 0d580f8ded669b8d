"""The flown path: the path a plan reports as final and exports, chosen among candidates.

The D waypoints of the paper's encoding are what the optimizers and the paper's tables score;
the vehicle need not fly them. Candidates for the flown path:

* in 2D, the taut path of the polyline's homotopy class: the exact geodesic of that class (the
  tangent-graph route around disks and zone polygons, forced to the polyline's side of every
  obstacle by walls), its arcs flown as circumscribed polygons a small margin outside the
  disks, so every chord clears them, and its polygon corners moved just outside the zones;
* the B-spline smoothing of the polyline (planning/smoothing.py);
* the polyline itself;
* in 2D, the seed stage's class geodesics (corners cleared the same way).

The feasible candidate of least cost wins, its cost computed with the integral form of Eq. 4's
altitude term, so paths with different numbers of points compare fairly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from ..model.cost import CostModel, Evaluation
from ..model.scenario import Scenario
from .seed import PlanarObstacles, side_signature
from .smoothing import Smoothed

#: The taut path keeps this margin outside every disk, relative to the radius (and at least
#: TAUT_ABSOLUTE_MARGIN times the area's extent).
TAUT_MARGIN = 1e-4
TAUT_ABSOLUTE_MARGIN = 1e-6
#: Rounds of wall forcing to bring the taut route into the polyline's class.
CLASS_ROUNDS = 4


@dataclass(frozen=True, eq=False)
class Flown:
    """The flown path, where it comes from, and its evaluation (integral altitude term)."""

    points: np.ndarray  # (M, dim)
    source: str  # "taut", "smoothed" or "polyline"
    evaluation: Evaluation

    @property
    def feasible(self) -> bool:
        """Whether the flown path meets every constraint."""
        return bool(self.evaluation.feasible[0])


def flown_path(scenario: Scenario, polyline: np.ndarray, smoothed: Smoothed,
               taut: bool = True, routes: tuple[np.ndarray, ...] = (),
               deadline: float | None = None, obstacles: PlanarObstacles | None = None
               ) -> Flown:
    """The feasible candidate of least cost (integral form); the polyline when none is.
    ``routes``: class geodesics already known (the seed stage's), reused when one is of the
    polyline's class; no new geodesic is sought after ``deadline`` (time.perf_counter());
    ``obstacles``: the scenario's, when already formed."""
    model = CostModel(scenario, altitude_term="integral")
    candidates = [("polyline", polyline)]
    if smoothed.method != "polyline":
        candidates.append(("smoothed", smoothed.points))
    if taut and scenario.dim == 2:
        obstacles = obstacles or PlanarObstacles.of(scenario)
        feasible = bool(model.evaluate(polyline[None]).feasible[0])
        route = taut_route(scenario, polyline, routes, deadline, obstacles, feasible)
        if route is not None:
            candidates.append(("taut", route))
    evs = [model.evaluate(p[None]) for _, p in candidates]
    if taut and scenario.dim == 2 and routes:
        # the seed stage's class geodesics, corners cleared as the taut path's: a polyline of
        # D waypoints may not thread dense zones, and its class's taut path is then not the
        # shortest (bench/scale.py's national case: 1.040 × the shortest length, the
        # geodesic's route 1.000 ×)
        obstacles = obstacles or PlanarObstacles.of(scenario)
        margin = TAUT_ABSOLUTE_MARGIN * float(np.ptp(np.asarray(scenario.area, dtype=float)))
        for route in routes:
            clear = _clear_corners(_circumscribe(route, obstacles.centers, obstacles.radii,
                                                 margin), obstacles, margin)
            candidates.append(("taut", clear))
            evs.append(model.evaluate(clear[None]))
    best = 0
    for i, ev in enumerate(evs):
        better = ev.objective[0] < evs[best].objective[0]
        if bool(ev.feasible[0]) and (not bool(evs[best].feasible[0]) or better):
            best = i
    return Flown(np.asarray(candidates[best][1], dtype=float), candidates[best][0], evs[best])


def taut_route(scenario: Scenario, polyline: np.ndarray, routes: tuple[np.ndarray, ...] = (),
               deadline: float | None = None, obstacles: PlanarObstacles | None = None,
               feasible: bool | None = None) -> np.ndarray | None:
    """The taut path of the polyline's homotopy class among the scenario's disks and zone
    polygons (2D), arcs as circumscribed polygons just outside the disks and polygon corners
    moved just outside; None when it cannot be formed."""
    obstacles = obstacles or PlanarObstacles.of(scenario)
    if not obstacles.graphable:
        return None
    start, goal = np.asarray(scenario.start, float), np.asarray(scenario.goal, float)
    axis = (goal - start) / np.linalg.norm(goal - start)
    normal = np.array([-axis[1], axis[0]])
    anchors = obstacles.anchors
    want = side_signature(polyline, anchors, normal)
    extent = float(np.ptp(np.asarray(scenario.area, dtype=float)))
    margin = TAUT_ABSOLUTE_MARGIN * extent
    for route in routes:  # a known class geodesic of the same class
        if np.array_equal(side_signature(route, anchors, normal), want):
            return _clear_corners(_circumscribe(route, obstacles.centers, obstacles.radii,
                                                margin), obstacles, margin)
    walls: list[np.ndarray] = []
    # the taut path of a feasible polyline's class is no longer than the polyline; an
    # infeasible one's class is not worth geodesics of its own when seed routes are known
    bound = np.inf
    if feasible is None:
        feasible = bool(CostModel(scenario).evaluate(polyline[None]).feasible[0])
    if feasible:
        bound = float(np.sum(np.linalg.norm(np.diff(polyline, axis=0), axis=1))) * (1 + 1e-9)
    elif routes:
        return None
    for _ in range(CLASS_ROUNDS):
        try:
            route = obstacles.path(start, goal, walls, bound=bound, deadline=deadline)
        except UserError:
            return None
        have = side_signature(route, anchors, normal)
        wrong = np.flatnonzero(have != want)
        if len(wrong) == 0:
            return _clear_corners(_circumscribe(route, obstacles.centers, obstacles.radii,
                                                margin), obstacles, margin)
        # a wall on the side the route passes but the polyline does not
        walls += [np.array([anchors[j], anchors[j] + 10 * extent * have[j] * normal])
                  for j in wrong]
    return None


def clear_of_obstacles(route: np.ndarray, obstacles: PlanarObstacles, margin: float
                       ) -> np.ndarray:
    """A geodesic route (M, 2) moved just clear of the obstacles it touches: its arcs as
    circumscribed polygons ``margin`` outside the disks, its polygon corners ``margin`` out."""
    return _clear_corners(_circumscribe(route, obstacles.centers, obstacles.radii, margin),
                          obstacles, margin)


def _clear_corners(points: np.ndarray, obstacles: PlanarObstacles, margin: float
                   ) -> np.ndarray:
    """Move the route's points that sit on a polygon vertex outward by ``margin`` along the
    vertex's outer bisector, so that the flown path keeps strictly clear of the zone."""
    if not obstacles.polygons:
        return points
    # all rings at once, neighbours by index, distances only in each point's x-band (a
    # np.roll and a full distance matrix per ring: near-1000's 979 zones 150 → 12 ms, the
    # same arithmetic, the same points)
    rings = [(ring, 1.0 if k == 0 else -1.0) for polygon in obstacles.polygons
             for k, ring in enumerate(polygon)]
    vertices = np.concatenate([ring for ring, _ in rings])
    size = np.array([len(ring) for ring, _ in rings])
    first = np.cumsum(size) - size
    prev_at, next_at = np.arange(-1, len(vertices) - 1), np.arange(1, len(vertices) + 1)
    prev_at[first], next_at[first + size - 1] = first + size - 1, first
    prev, nxt = vertices[prev_at], vertices[next_at]
    e1 = (vertices - prev) / np.linalg.norm(vertices - prev, axis=1, keepdims=True)
    e2 = (nxt - vertices) / np.linalg.norm(nxt - vertices, axis=1, keepdims=True)
    # outward: to the right of a counter-clockwise exterior, to the left of a hole
    sign = np.repeat([side for _, side in rings], size)[:, None]
    out_normal = sign * (np.column_stack([e1[:, 1], -e1[:, 0]])
                         + np.column_stack([e2[:, 1], -e2[:, 0]]))
    norm = np.linalg.norm(out_normal, axis=1, keepdims=True)
    bisector = out_normal / np.where(norm > 0, norm, 1.0)
    i, v = _near_pairs(points[1:-1], vertices, margin)
    last = np.r_[i[1:] != i[:-1], True] if len(i) else np.zeros(0, dtype=bool)
    out = points.copy()  # a point near several vertices: moved from the last one
    out[i[last] + 1] = vertices[v[last]] + 2 * margin * bisector[v[last]]
    return out


def _near_pairs(points: np.ndarray, vertices: np.ndarray, margin: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (i, v) of a point and a vertex at most ``margin`` apart (by np.linalg.norm),
    in the order of np.nonzero over the (points, vertices) distance matrix, the distances
    computed only for the vertices in each point's x-band (sorted, searched), a superset."""
    order = np.argsort(vertices[:, 0], kind="stable")
    xs = vertices[order, 0]
    reach = 2.0 * margin + 1e-9 * (1.0 + np.abs(points[:, 0]))
    lo = np.searchsorted(xs, points[:, 0] - reach, side="left")
    hi = np.searchsorted(xs, points[:, 0] + reach, side="right")
    count = hi - lo
    i = np.repeat(np.arange(len(points)), count)
    v = order[np.repeat(lo, count) + np.arange(count.sum()) - np.repeat(np.cumsum(count) - count,
                                                                        count)]
    near = np.linalg.norm(points[i] - vertices[v], axis=1) <= margin
    i, v = i[near], v[near]
    by_point = np.lexsort((v, i))
    return i[by_point], v[by_point]


def _circumscribe(points: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                  floor: float) -> np.ndarray:
    """Move the route's points that lie on a circle outward, so that the chords between
    consecutive arc points clear the disk: radius (r + margin) / cos(half the angular step)."""
    if len(radii) == 0:
        return points
    out = points.copy()
    rel = points[:, None, :] - centers[None]  # (M, K, 2)
    dist = np.linalg.norm(rel, axis=2)
    k = np.argmin(dist - radii, axis=1)
    m = np.arange(len(points))
    on = np.abs(dist[m, k] - radii[k]) <= 1e-6 * np.maximum(radii[k], 1.0)
    on[[0, -1]] = False  # start and goal stay exactly where they are
    idx = np.flatnonzero(on)
    if len(idx) == 0:
        return out
    theta = np.arctan2(rel[m, k, 1], rel[m, k, 0])
    # the larger angular step to a neighbour on the same circle bounds the chord's sag
    step = np.zeros(len(points))
    for shift in (-1, 1):
        nb = np.clip(m + shift, 0, len(points) - 1)
        same = on & on[nb] & (k == k[nb])
        delta = np.abs(np.angle(np.exp(1j * (theta[nb] - theta))))
        step = np.where(same, np.maximum(step, delta), step)
    margin = np.maximum(TAUT_MARGIN * radii[k[idx]], floor)
    scale = (radii[k[idx]] + margin) / np.cos(np.minimum(step[idx], 1.0) / 2)
    out[idx] = centers[k[idx]] + (rel[idx, k[idx]] / dist[idx, k[idx], None]) * scale[:, None]
    return out
