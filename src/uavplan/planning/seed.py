"""The seed stage: a few good, distinct routes to start the search from.

* 2D: the exact tangent-graph geodesic around the disks and zone polygons, and the shortest
  routes of other homotopy classes. A class is flipped at one obstacle by a wall, a ray from
  its anchor (a disk's centre, a point inside a polygon) along the side the shortest route
  passes, which the route may not cross (airspace.geodesic takes walls); routes are kept when
  their side signature (for every obstacle, which side of it the route passes) is new.
* 3D: a coarse layered graph over (station, offset, altitude) between start and goal, scored
  with the true cost of each edge (length, threat, the altitude term of Eq. 4, and the penalised
  climb, clearance and no-fly violations), searched by dynamic programming forwards and
  backwards. The search starts from the best route through each (left/right, low/high) class
  at the middle layer. For the polish the stage adds routes of distinct terrain classes, a 3D
  analogue of the 2D homotopy classes: for every anchor (each threat's centre, each peak or
  ridge top and valley floor the terrain shows on a grid), the side the route passes it on, or
  over it when the ground track comes within its footprint. The best route through each graph
  state is read, and the cheapest route of each new class is kept; its altitudes are the
  graph's or the lowest the climb limit allows above the ground profile of its track plus
  clearance (dipping into valleys and passes), whichever costs less.

Every route is read at the encoding's stations (offset along the normal, altitude) and becomes
a decision vector. Nothing here is counted as an evaluation: the stage reports its CPU time and
how many segments it scored.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..airspace.geodesic import MAX_EXACT_DISKS, Geodesic, OutOfTime, shortest_path
from ..airspace.zones import interior_points, zone_ring_arrays
from ..errors import UserError
from ..model.problem import PathProblem
from ..model.scenario import Scenario
from ..model.shortest import area_rings

#: Routes the 2D stage tries to find (distinct homotopy classes), disks it flips at most, and
#: how much longer than the shortest a class's route may be to be refined.
CLASS_ROUTES = 4
MAX_FLIPS = 8
CLASS_SLACK = 0.02
#: Past this many zone vertices in the shortest route's tangent graph, the other classes are
#: not searched (each costs another geodesic of that size: 0.6 s at 1 500 vertices).
CLASS_MAX_VERTICES = 1500
#: More disks than this: no geodesic seeds (each class route is a geodesic with walls, and
#: beyond airspace.geodesic.MAX_EXACT_DISKS those are only upper bounds).
MAX_SEED_OBSTACLES = MAX_EXACT_DISKS
#: The 3D graph: layers between start and goal, offsets and altitudes per layer, and the largest
#: lateral jump between layers in offset steps.
LAYERS, OFFSETS, ALTITUDES, MAX_LATERAL = 8, 9, 12, 3
#: The coarse graph tried when the full one cannot finish by the seed stage's deadline: offsets,
#: altitudes and lateral jump (about a thirteenth of the full graph's edges).
COARSE = (5, 6, 2)
#: Least terrain sample steps per graph edge, one per terrain cell beyond (the seeds' clearance
#: is sampled, a heuristic; plans are checked exactly).
EDGE_SAMPLES = 8
#: The 3D classes: terrain extrema are looked for on an ANCHOR_GRID × ANCHOR_GRID grid over the
#: area (at most ANCHOR_EXTREMA maxima and as many minima, the most marked first), a track
#: within FOOTPRINT grid steps of an extremum passes over it, and CLASS_ROUTES_3D classes are
#: seeded.
ANCHOR_GRID, ANCHOR_EXTREMA, FOOTPRINT = 33, 8, 1.0
CLASS_ROUTES_3D = 6
#: Of the graph's routes (the best through each state), the cheapest this many are told apart.
CLASS_CANDIDATES = 120
#: The 3D route classes: "terrain" (the default) or "grid", the earlier fixed left/right ×
#: low/high classes at the graph's middle layer (bench/ablation.py, row "grid classes").
CLASS_KINDS = ("terrain", "grid")
ROUTE_CLASSES = "terrain"


@dataclass(frozen=True)
class Seeds:
    """The stage's routes as decision vectors, with what they cost to find."""

    X: np.ndarray  # (k, dims)
    labels: tuple[str, ...]
    routes: tuple[np.ndarray, ...]  # the routes themselves (2D: the class geodesics)
    segments_scored: int  # edges of the 3D graph scored with the true cost (0 in 2D)
    promising: int = 0  # the first this many are worth refining (2D: routes within
    # CLASS_SLACK of the shortest's length; 3D: all, a coarse route's cost says little)
    why_none: str = ""  # why there are no routes, when that is known
    obstacles: PlanarObstacles | None = None  # 2D: the obstacles, for the flown path
    #: 3D: the cheapest route of each terrain class, for the polish to screen beside the
    #: promising routes (not given to the search, whose start stays the grid classes')
    classes: np.ndarray | None = None
    class_labels: tuple[str, ...] = ()


def seed_routes(problem: PathProblem, count: int = CLASS_ROUTES,
                deadline: float | None = None, classes: str = ROUTE_CLASSES) -> Seeds:
    """Seeds for the problem: class geodesics in 2D (no new class after ``deadline``,
    time.perf_counter()), graph routes in 3D, one per terrain class (``classes`` "terrain")
    or per left/right × low/high class ("grid"); none when the graph cannot be finished by the
    deadline, judged layer by layer from what the layers so far took."""
    if problem.encoding.dim == 2:
        return _planar_seeds(problem, count, deadline)
    if classes not in CLASS_KINDS:
        raise UserError(f"route classes: {classes!r} is not one of {', '.join(CLASS_KINDS)}")
    try:
        return _graph_seeds(problem, classes, deadline)
    except OutOfTime:
        return Seeds(np.zeros((0, problem.dims)), (), (), 0, 0,
                     "out of time for the seed graph")


def side_signature(points: np.ndarray, centers: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Per disk, +1 when the route passes on its +normal side, −1 otherwise: the parity of the
    route's crossings with the ray from the centre along +normal. (K,) of int."""
    if len(centers) == 0:
        return np.zeros(0, dtype=int)
    a, d = points[:-1], np.diff(points, axis=0)  # (S, 2)
    rel = centers[:, None, :] - a[None]  # (K, S, 2)
    den = d[None, :, 0] * normal[1] - d[None, :, 1] * normal[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[..., 0] * normal[1] - rel[..., 1] * normal[0]) / den  # along the segment
        s = (rel[..., 0] * d[None, :, 1] - rel[..., 1] * d[None, :, 0]) / den  # along the ray
    hit = (t >= 0) & (t < 1) & (s > 0) & np.isfinite(t)
    return np.where(hit.sum(axis=1) % 2 == 1, 1, -1)


@dataclass(frozen=True, eq=False)
class PlanarObstacles:
    """A scenario's no-fly obstacles seen from above, for the geodesics: disks (the round
    threats' footprints) and polygons (the zones' rings), each with an anchor point inside it
    (a disk's centre, a polygon's interior point) from which class walls start and whose side
    a route passes on is its signature."""

    centers: np.ndarray  # (K, 2)
    radii: np.ndarray  # (K,)
    polygons: tuple[tuple[np.ndarray, ...], ...]  # per zone: exterior, then holes
    anchors: np.ndarray  # (K + Z, 2): disk centres, then the polygons' interior points
    #: The flight area's rings (exterior, then holes) when it is a polygon: the routes stay in.
    area: tuple[np.ndarray, ...] | None = None

    @classmethod
    def of(cls, scenario: Scenario) -> PlanarObstacles:
        """The scenario's disks and zone polygons (3D prisms included, whatever their band)."""
        centers = np.array([t.center[:2] for t in scenario.threats], float).reshape(-1, 2)
        radii = np.array([t.radius for t in scenario.threats], dtype=float)
        polygons = tuple(zone_ring_arrays(scenario.zones))
        anchors = np.vstack([centers, interior_points(scenario.zones).reshape(-1, 2)])
        return cls(centers, radii, polygons, anchors, area_rings(scenario))

    def __len__(self) -> int:
        """The number of obstacles (disks and polygons)."""
        return len(self.anchors)

    @property
    def vertices(self) -> int:
        """The polygons' vertices, holes included."""
        return sum(len(r) for rings in self.polygons for r in rings)

    @property
    def graphable(self) -> bool:
        """Whether the tangent graph can be formed: at most MAX_SEED_OBSTACLES disks (the
        polygon vertices near the way are counted by the geodesic itself)."""
        return len(self.radii) <= MAX_SEED_OBSTACLES

    def gaps(self, route: np.ndarray) -> np.ndarray:
        """How close the route comes to each obstacle (K + Z,): the clearance of its points
        from each disk, and from each polygon's vertices."""
        disks = np.min(np.linalg.norm(route[None] - self.centers[:, None], axis=2), axis=1) \
            - self.radii
        rings = [np.min(np.linalg.norm(route[None] - np.concatenate(p)[:, None], axis=2))
                 for p in self.polygons]
        return np.concatenate([disks, np.array(rings, dtype=float)])

    def path(self, start: np.ndarray, goal: np.ndarray, walls: list[np.ndarray] | None = None,
             include: tuple[int, ...] = (), bound: float = np.inf,
             deadline: float | None = None) -> np.ndarray:
        """The shortest route around every obstacle (and across no wall): points (M, 2)."""
        return self.geodesic(start, goal, walls, include, bound, deadline).points

    def geodesic(self, start: np.ndarray, goal: np.ndarray,
                 walls: list[np.ndarray] | None = None, include: tuple[int, ...] = (),
                 bound: float = np.inf, deadline: float | None = None) -> Geodesic:
        """The shortest route as airspace.geodesic gives it (``include``: polygons to start
        with; ``bound``: the longest route sought; OutOfTime after ``deadline``)."""
        return shortest_path(start, goal, self.centers, self.radii, polygons=self.polygons,
                             walls=walls or (), area=self.area, include=include, bound=bound,
                             deadline=deadline)

    def zone_vertices(self, zones: tuple[int, ...]) -> int:
        """The vertices of the given polygons."""
        return sum(len(r) for k in zones for r in self.polygons[k])


def class_geodesics(start: np.ndarray, goal: np.ndarray, obstacles: PlanarObstacles,
                    count: int = CLASS_ROUTES, reach: float = 1e4,
                    deadline: float | None = None) -> list[np.ndarray]:
    """The shortest route and the shortest routes of up to count − 1 other homotopy classes,
    each flipped at one of the obstacles nearest the shortest route; polylines (M, 2). No new
    class is searched after ``deadline`` (time.perf_counter())."""
    if not obstacles.graphable:
        return []
    shortest = obstacles.geodesic(start, goal, deadline=deadline)
    first = shortest.points
    routes = [first]
    if count <= 1 or not len(obstacles) or \
            obstacles.zone_vertices(shortest.zones) > CLASS_MAX_VERTICES:
        return routes
    axis = (goal - start) / np.linalg.norm(goal - start)
    normal = np.array([-axis[1], axis[0]])
    anchors = obstacles.anchors
    side = side_signature(first, anchors, normal)
    seen = {tuple(side)}
    for j in np.argsort(obstacles.gaps(first), kind="stable")[:MAX_FLIPS]:
        if len(routes) >= count or (deadline is not None and time.perf_counter() > deadline):
            break
        wall = np.array([anchors[j], anchors[j] + reach * side[j] * normal])
        try:
            route = obstacles.path(start, goal, [wall], include=shortest.zones,
                                   deadline=deadline)
        except OutOfTime:
            break
        except UserError:  # no route on the other side of this obstacle
            continue
        signature = tuple(side_signature(route, anchors, normal))
        if signature not in seen:
            seen.add(signature)
            routes.append(route)
    return routes


def route_decision(problem: PathProblem, points: np.ndarray) -> np.ndarray:
    """A route (M, 2 or 3) read at the encoding's stations: offsets along the normal (and
    altitudes) by linear interpolation in the axial coordinate, clipped into the bounds."""
    enc = problem.encoding
    rel = points[:, :2] - enc.start[:2]
    along = rel @ enc.axis
    order = np.argsort(along, kind="stable")  # a route that turns back is read monotonically
    along, pts = np.maximum.accumulate(along[order]), points[order]
    stations = (enc.stations - enc.start[:2]) @ enc.axis
    x = [np.interp(stations, along, rel[order] @ enc.normal)]
    if enc.dim == 3:
        x.append(np.interp(stations, along, pts[:, 2]))
    return np.clip(np.concatenate(x), problem.lower, problem.upper)


def _planar_seeds(problem: PathProblem, count: int, deadline: float | None) -> Seeds:
    scn = problem.scenario
    obstacles = PlanarObstacles.of(scn)
    why = "" if obstacles.graphable else (
        f"no tangent graph over {len(obstacles.radii)} disks (limit {MAX_SEED_OBSTACLES})")
    try:
        routes = class_geodesics(np.asarray(scn.start, float), np.asarray(scn.goal, float),
                                 obstacles, count, deadline=deadline)
    except UserError as exc:  # enclosed start or goal, too many vertices: no seed
        routes, why = [], str(exc)
    X = np.array([route_decision(problem, r) for r in routes]).reshape(-1, problem.dims)
    labels = tuple(["geodesic"] + [f"class {k}" for k in range(1, len(routes))])[:len(routes)]
    lengths = [float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1))) for r in routes]
    promising = sum(length <= (1 + CLASS_SLACK) * lengths[0] for length in lengths)
    return Seeds(X, labels, tuple(routes), 0, promising, why, obstacles)


def _graph_seeds(problem: PathProblem, classes: str, deadline: float | None = None) -> Seeds:
    """Dynamic programming over the coarse (station, offset, altitude) graph (when it cannot
    finish by the deadline, over the coarser graph COARSE; OutOfTime when neither can): the
    best route of each left/right × low/high class at the middle layer, and with ``classes``
    "terrain" (and time left) the cheapest route of each terrain class at the better of its
    graph and terrain-profile altitudes, for the polish."""
    try:
        graph = _LayeredGraph(problem, deadline)
    except OutOfTime:
        graph = _LayeredGraph(problem, deadline, COARSE)
    forward, back = graph.sweep(reverse=False)
    backward, ahead = graph.sweep(reverse=True)
    middle = forward[LAYERS // 2] + backward[LAYERS // 2]
    grid = _grid_seeds(problem, graph, middle, back, ahead)
    if classes == "grid" or (deadline is not None and time.perf_counter() >= deadline):
        return grid
    routes, through = graph.routes_through(forward, backward, back, ahead)
    order = np.argsort(through, kind="stable")[:CLASS_CANDIDATES]
    anchors, footprint = class_anchors(problem)
    signature = track_classes(routes[order, :, :2], anchors, footprint,
                              problem.encoding.normal)
    _, first = np.unique(signature, axis=0, return_index=True)
    picked = order[np.sort(first)][:2 * CLASS_ROUTES_3D]
    if not len(picked):  # every edge of a layer pair refused (a climb limit near 0°)
        return grid
    graph_X = np.array([route_decision(problem, routes[i]) for i in picked])
    profile_X = terrain_profile(problem, graph_X)
    objective = problem.cost.evaluate(problem.decode(np.vstack([graph_X, profile_X]))).objective
    graph_f, profile_f = objective[:len(picked)], objective[len(picked):]
    use_profile = profile_f < graph_f
    X = np.where(use_profile[:, None], profile_X, graph_X)
    # read at the stations a route may change class (the polish tells them apart so): the
    # cheapest of each class the decision vectors show, at most CLASS_ROUTES_3D
    shown = track_classes(problem.decode(X)[..., :2], anchors, footprint,
                          problem.encoding.normal)
    order = np.argsort(np.minimum(graph_f, profile_f), kind="stable")
    _, first = np.unique(shown[order], axis=0, return_index=True)
    best = order[np.sort(first)][:CLASS_ROUTES_3D]
    labels = tuple(f"class {k} ({'profile' if use_profile[i] else 'graph'})"
                   for k, i in enumerate(best))
    return replace(grid, classes=X[best], class_labels=labels)


def _grid_seeds(problem: PathProblem, graph: _LayeredGraph, through: np.ndarray,
                back: list[np.ndarray], ahead: list[np.ndarray]) -> Seeds:
    """The best route through each (left/right, low/high) class at the middle layer."""
    middle = LAYERS // 2
    states = graph.states[middle]
    offsets, altitudes = states[:, 3], states[:, 2]
    sides = {"left": offsets >= 0, "right": offsets < 0}
    low = altitudes <= np.median(altitudes)
    routes, labels = [], []
    for side, on_side in sides.items():
        for band, in_band in (("low", low), ("high", ~low)):
            mask = on_side & in_band & np.isfinite(through)
            if not mask.any():
                continue
            k = int(np.flatnonzero(mask)[np.argmin(through[mask])])
            routes.append(graph.route(middle, k, back, ahead))
            labels.append(f"graph {band} {side}")
    order = np.argsort([graph.route_cost(r) for r in routes], kind="stable")
    X = np.array([route_decision(problem, routes[i]) for i in order]).reshape(-1, problem.dims)
    return Seeds(X, tuple(labels[i] for i in order), tuple(routes[i] for i in order),
                 graph.scored, len(X))


def class_anchors(problem: PathProblem) -> tuple[np.ndarray, np.ndarray]:
    """The points whose sides tell 3D route classes apart, (K, 2), and their footprints (K,):
    each threat's centre (its radius), then the terrain's strict local maxima (peaks, ridge
    tops) and minima (valley floors) on a grid over the area, the most marked first, each with
    a footprint of FOOTPRINT grid steps."""
    scn = problem.scenario
    centers = np.array([t.center[:2] for t in scn.threats], float).reshape(-1, 2)
    radii = np.array([t.radius for t in scn.threats], dtype=float)
    (x0, x1), (y0, y1) = np.asarray(scn.area, dtype=float)
    gx, gy = np.linspace(x0, x1, ANCHOR_GRID), np.linspace(y0, y1, ANCHOR_GRID)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    ground = scn.ground.height(X, Y)
    points = [centers]
    for sign in (1.0, -1.0):  # maxima, then minima
        z = sign * ground
        pad = np.pad(z, 1, constant_values=-np.inf)
        rest = [pad[1 + i:ANCHOR_GRID + 1 + i, 1 + j:ANCHOR_GRID + 1 + j]
                for i in (-1, 0, 1) for j in (-1, 0, 1) if i or j]
        neighbours = np.max(rest, axis=0)
        strict = z > neighbours
        strict[[0, -1], :] = strict[:, [0, -1]] = False  # the border's extrema lie outside
        i, j = np.nonzero(strict)
        marked = z[i, j] - np.mean(z)  # how far each stands out of the mean ground
        keep = np.argsort(-marked, kind="stable")[:ANCHOR_EXTREMA]
        points.append(np.column_stack([gx[i[keep]], gy[j[keep]]]))
    step = FOOTPRINT * max(x1 - x0, y1 - y0) / (ANCHOR_GRID - 1)
    extrema = np.vstack(points[1:])
    return np.vstack([centers, extrema]), np.concatenate([radii, np.full(len(extrema), step)])


def track_classes(tracks: np.ndarray, anchors: np.ndarray, footprint: np.ndarray,
                  normal: np.ndarray) -> np.ndarray:
    """Per ground track (R, M, 2) and anchor: +1 or −1 for the side it passes on (the parity of
    its crossings with the ray from the anchor along +normal), 0 when it comes within the
    anchor's footprint (over or through it). (R, K) of int."""
    if len(anchors) == 0:
        return np.zeros((len(tracks), 0), dtype=int)
    a, d = tracks[:, :-1], np.diff(tracks, axis=1)  # (R, S, 2)
    rel = anchors[:, None, None, :] - a[None]  # (K, R, S, 2)
    den = d[None, ..., 0] * normal[1] - d[None, ..., 1] * normal[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[..., 0] * normal[1] - rel[..., 1] * normal[0]) / den
        s = (rel[..., 0] * d[None, ..., 1] - rel[..., 1] * d[None, ..., 0]) / den
    hit = (t >= 0) & (t < 1) & (s > 0) & np.isfinite(t)
    side = np.where(hit.sum(axis=2) % 2 == 1, 1, -1)  # (K, R)
    length2 = np.einsum("rsd,rsd->rs", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.clip(np.einsum("krsd,rsd->krs", rel, d) / length2, 0.0, 1.0)
    u = np.nan_to_num(u)
    gap = rel - u[..., None] * d[None]
    near = np.min(np.einsum("krsd,krsd->krs", gap, gap), axis=2) < footprint[:, None] ** 2
    return np.where(near, 0, side).T


def terrain_profile(problem: PathProblem, X: np.ndarray) -> np.ndarray:
    """X (k, dims) with its altitudes the lowest above each ground track that the climb limit
    allows: each waypoint at least the highest sampled ground + clearance of its two segments
    (a straight segment between two such ends clears every sample), none climbing or
    descending faster than the limit from any other (start and goal fixed), clipped into the
    bounds."""
    enc, cost = problem.encoding, problem.cost
    D = enc.count
    paths = enc.decode(X)
    xy = paths[..., :2]
    delta = np.diff(xy, axis=1)  # (k, D + 1, 2)
    horizontal = np.hypot(delta[..., 0], delta[..., 1])
    steps = EDGE_SAMPLES
    if np.isfinite(cost.terrain.resolution) and len(X):
        steps = max(steps, int(np.ceil(horizontal.max() / cost.terrain.resolution)))
    t = np.linspace(0.0, 1.0, steps + 1)
    samples = xy[:, :-1, None, :] + t[None, None, :, None] * delta[:, :, None, :]
    top = np.max(cost.terrain.height(samples[..., 0], samples[..., 1]), axis=2) \
        + cost.min_clearance * (1.0 + 1e-3)
    need = np.full(paths.shape[:2], -np.inf)
    need[:, :-1] = top
    need[:, 1:] = np.maximum(need[:, 1:], top)
    need[:, 0], need[:, -1] = paths[:, 0, 2], paths[:, -1, 2]
    if cost.climb_slope is not None:
        along = np.concatenate([np.zeros((len(X), 1)), np.cumsum(horizontal, axis=1)], axis=1)
        gap = np.abs(along[:, :, None] - along[:, None, :])
        need = np.max(need[:, None, :] - cost.climb_slope * gap, axis=2)
    out = np.array(X, dtype=float)
    out[:, D:] = need[:, 1:-1]
    return np.clip(out, problem.lower, problem.upper)


class _LayeredGraph:
    """States (x, y, z, offset) on LAYERS − 1 coarse stations, start and goal at the ends, and
    the true cost of every edge between consecutive layers that the climb limit allows."""

    def __init__(self, problem: PathProblem, deadline: float | None = None,
                 grid: tuple[int, int, int] = (OFFSETS, ALTITUDES, MAX_LATERAL)) -> None:
        enc, cost = problem.encoding, problem.cost
        self.cost, D = cost, enc.count
        frac = np.arange(1, LAYERS) / LAYERS
        fine = np.arange(1, D + 1) / (D + 1)
        o_lo, o_hi = np.interp(frac, fine, enc.lower[:D]), np.interp(frac, fine, enc.upper[:D])
        self.offsets, self.altitudes, self.lateral = grid
        z_levels = np.linspace(enc.lower[D], enc.upper[D], self.altitudes)
        delta = enc.goal[:2] - enc.start[:2]
        share = np.linspace(0.0, 1.0, self.offsets)
        self.states = [np.array([[*enc.start, 0.0]])]
        for k, f in enumerate(frac):
            o, z = np.meshgrid(o_lo[k] + share * (o_hi[k] - o_lo[k]), z_levels, indexing="ij")
            xy = enc.start[:2] + f * delta + o.ravel()[:, None] * enc.normal
            self.states.append(np.column_stack([xy, z.ravel(), o.ravel()]))
        self.states.append(np.array([[*enc.goal, 0.0]]))
        # Eq. 4's altitude term, summed over the fine waypoints an edge stands for
        self.altitude_weight = (cost.k3 * cost.hover_energy / (2 * cost.ceiling)
                                * (D + 2) / LAYERS)
        self.edges = []
        pairs = list(zip(self.states[:-1], self.states[1:], strict=True))
        # the rest is judged by the slowest layer pair so far in CPU time (one preempted pair's
        # wall time can be several times its work on a loaded machine) times the graph's own
        # wall/CPU ratio so far
        slowest, wall0, cpu0 = 0.0, time.perf_counter(), time.process_time()
        for k, (a, b) in enumerate(pairs):
            now, cpu = time.perf_counter(), time.process_time()
            load = max(1.0, (now - wall0) / (cpu - cpu0)) if cpu > cpu0 else 1.0
            if deadline is not None and now + slowest * load * (len(pairs) - k) > deadline:
                raise OutOfTime
            self.edges.append(self._edges(a, b))
            slowest = max(slowest, time.process_time() - cpu)
        self.scored = sum(int(np.isfinite(w).sum()) for w in self.edges)

    def _edges(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(len(a), len(b)) true cost of every allowed edge, inf for the others."""
        ia, ib = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
        h = np.hypot(b[ib, 0] - a[ia, 0], b[ib, 1] - a[ia, 1])
        allowed = np.ones(ia.shape, dtype=bool)
        if self.cost.climb_slope is not None:  # half again the limit: the polish repairs
            allowed &= np.abs(b[ib, 2] - a[ia, 2]) <= 1.5 * self.cost.climb_slope * h
        if len(a) > 1 and len(b) > 1:
            allowed &= np.abs(ia // self.altitudes - ib // self.altitudes) <= self.lateral
        sa, sb = ia[allowed], ib[allowed]
        # the station pair of each edge (states are offset-major, altitudes per offset)
        station = (sa // self.altitudes) * len(b) + sb // self.altitudes
        weight = self._edge_cost(a[sa, :3], b[sb, :3], station)
        out = np.full(ia.shape, np.inf)
        out[sa, sb] = weight
        return out

    def _edge_cost(self, a: np.ndarray, b: np.ndarray, station: np.ndarray) -> np.ndarray:
        """The true cost of straight edges a → b (M, 3): length, threat, altitude term, and the
        penalised no-fly, climb and clearance violations (clearance sampled); edges of equal
        ``station`` share their horizontal projection."""
        c = self.cost
        paths = np.stack([a, b], axis=1)
        seg = b[:, None] - a[:, None]
        length = np.sqrt(np.einsum("nsd,nsd->ns", seg, seg))
        violation = c.no_fly(paths, seg, length)
        h = np.hypot(seg[:, 0, 0], seg[:, 0, 1])
        if c.climb_slope is not None:
            violation += np.maximum(np.abs(seg[:, 0, 2]) - c.climb_slope * h, 0.0)
        violation += self._violation(a, b, h, station)
        za, zb = a[:, 2], b[:, 2]
        return ((c.k1 + c.k3 * c.fuel_per_length) * length[:, 0]
                + c.k2 * c.threat_cost(paths, seg, length)
                + self.altitude_weight * (za * za + za * zb + zb * zb) / 3
                + c.penalty * violation)

    def _violation(self, a: np.ndarray, b: np.ndarray, horizontal: np.ndarray,
                   station: np.ndarray) -> np.ndarray:
        """The positive part of the sampled ground + clearance − z along edges a → b (M, 3),
        at the samples of terrain.sampled_shortfall (EDGE_SAMPLES steps at least, one per
        terrain cell beyond), with the same arithmetic, so the same values.

        Edges of the same ``station`` pair at other altitudes share their ground profile, so
        the ground is read once per distinct horizontal edge (jacksboro: 63 of 7 344 per
        layer), and only the edges whose lower end comes within a metre of the profile's
        highest sample are scanned sample by sample (the others clear every sample: 0).
        jacksboro's seed stage 0.235 → 0.045 s a plan, paper-3d's 0.073 → 0.013 s."""
        terrain, offset = self.cost.terrain, self.cost.min_clearance
        if len(a) == 0:  # every edge of the layer pair refused (a climb limit near 0°)
            return np.zeros(0)
        steps = np.full(len(a), EDGE_SAMPLES, dtype=np.int64)
        if np.isfinite(terrain.resolution):
            steps = np.maximum(steps, np.ceil(horizontal / terrain.resolution).astype(np.int64))
        _, first, shared = np.unique(station, return_index=True, return_inverse=True)
        count = steps[first]  # the steps of each distinct horizontal edge
        k = np.arange(int(count.max()) + 1)
        valid = k[None, :] <= count[:, None]
        t = np.where(valid, k[None, :] / count[:, None], 0.0)  # (distinct, sample) as k / steps
        start, delta = a[first, :2], b[first, :2] - a[first, :2]
        xs = start[:, 0, None] + t * delta[:, 0, None]
        ys = start[:, 1, None] + t * delta[:, 1, None]
        ground = np.full(t.shape, -np.inf)
        ground[valid] = terrain.height(xs[valid], ys[valid]) + offset
        # z never falls below the lower end by more than round-off, so an edge whose lower end
        # is a metre above the profile's top has a negative shortfall everywhere
        near = np.flatnonzero(ground.max(axis=1)[shared] + 1.0
                              > np.minimum(a[:, 2], b[:, 2]))
        out = np.zeros(len(a))
        if len(near):
            row = shared[near]
            # z = start + t·delta exactly as sampled_shortfall forms it
            z = a[near, 2, None] + t[row] * (b[near, 2] - a[near, 2])[:, None]
            out[near] = np.maximum(np.max(ground[row] - z, axis=1), 0.0)
        return out

    def sweep(self, reverse: bool) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Best cost from the start (or to the goal) of every state, and the argmin links."""
        edges = [w.T for w in reversed(self.edges)] if reverse else self.edges
        cost = [np.zeros(1)]
        links = []
        for w in edges:
            total = cost[-1][:, None] + w
            arg = np.argmin(total, axis=0)
            links.append(arg)
            cost.append(total[arg, np.arange(w.shape[1])])
        if reverse:
            return cost[::-1], links[::-1]
        return cost, links

    def routes_through(self, forward: list[np.ndarray], backward: list[np.ndarray],
                       back: list[np.ndarray], ahead: list[np.ndarray]
                       ) -> tuple[np.ndarray, np.ndarray]:
        """The best route through every reachable state of every inner layer, points
        (R, LAYERS + 1, 3), and each one's cost; a route through several states comes once."""
        index, cost = [], []
        for layer in range(1, LAYERS):
            through = forward[layer] + backward[layer]
            states = np.flatnonzero(np.isfinite(through))
            chain = np.zeros((len(states), LAYERS + 1), dtype=np.intp)
            chain[:, layer] = states
            for k in range(layer, 0, -1):
                chain[:, k - 1] = back[k - 1][chain[:, k]]
            for k in range(layer, LAYERS):
                chain[:, k + 1] = ahead[k][chain[:, k]]
            index.append(chain)
            cost.append(through[states])
        chains, first = np.unique(np.vstack(index), axis=0, return_index=True)
        costs = np.concatenate(cost)[first]
        points = np.stack([self.states[k][chains[:, k], :3] for k in range(LAYERS + 1)], axis=1)
        return points, costs

    def route(self, layer: int, state: int, back: list[np.ndarray], ahead: list[np.ndarray]
              ) -> np.ndarray:
        """The best route through (layer, state): points (LAYERS + 1, 3)."""
        before = [state]
        for k in range(layer, 0, -1):
            before.append(int(back[k - 1][before[-1]]))
        after = [state]
        for k in range(layer, LAYERS):
            after.append(int(ahead[k][after[-1]]))
        index = before[::-1] + after[1:]
        return np.array([self.states[k][i, :3] for k, i in enumerate(index)])

    def route_cost(self, points: np.ndarray) -> float:
        """The penalised objective of a coarse route as a path."""
        return float(self.cost.evaluate(points[None]).objective[0])
