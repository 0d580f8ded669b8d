"""Time-aware seeds (2D): variants of the seed stage's class geodesics that keep clear of the
timed airspace each one meets when flown at cruise speed from the departure.

The seed stage (:mod:`.seed`) draws its routes around the static obstacles only, so a route
that a timed zone closes for the first minutes, or that a moving threat crosses, has no seed
that goes around. Here each seed is flown at cruise speed; every timed zone or intent it
enters while active is treated as static (its window overlaps the interval the seed crosses
it), every moving or timed threat it comes too close to becomes a disk where the threat is at
the moment of closest approach (the radius widened by the threat's speed relative to the
UAV's), and the geodesic around the static obstacles and these is sought again; the new route
is flown in turn and what it meets is added, up to TIMED_ROUNDS times. A variant is kept when
it meets less of the timed airspace than its seed. Waits need no seed of their own: every
candidate path gets its wait schedule from the cost model (the search stays spatial).
The checks that choose the obstacles are the cost model's exact ones; where a threat stands is
read from samples (a heuristic: seeds are only starting points, every plan is checked exactly).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..airspace.geodesic import OutOfTime
from ..airspace.timed import MovingThreat, RoundMovers
from ..airspace.zones import interior_points
from ..errors import UserError
from ..model.problem import PathProblem
from ..model.timeline import TIME_TOL, Profile
from .seed import PlanarObstacles, Seeds, route_decision

#: Rounds of fly, find what is met, go around it, per seed.
TIMED_ROUNDS = 3
#: Samples per segment that place a threat at its closest approach.
APPROACH_SAMPLES = 32
#: Variants kept at most (after the seeds worth refining, and refined like them).
MAX_VARIANTS = 2


class _Blockers:
    """What of a scenario's timed airspace a route meets flown at cruise speed, and the static
    stand-ins that a geodesic goes around."""

    def __init__(self, problem: PathProblem) -> None:
        scenario = problem.scenario
        self.checks = problem.cost.space_time
        assert self.checks is not None
        self.speed = scenario.speed
        self.departure = scenario.departure_s
        self.zones = (*scenario.dynamic.zones, *scenario.dynamic.intents)
        self.threats: tuple[MovingThreat, ...] = scenario.dynamic.threats
        origin = self.checks.origin
        self.movers = [RoundMovers.of([t], self.departure, origin) for t in self.threats]

    def rows(self, route: np.ndarray) -> tuple[np.ndarray, ...]:
        """The route's space-time segments (p centred on the checks' origin, v, t0, t1) at
        cruise speed."""
        seg = np.linalg.norm(np.diff(route, axis=0), axis=1)[None]
        return self.checks.segments(route[None], seg)

    def depth(self, route: np.ndarray) -> float:
        """The route's summed depth into the timed airspace at cruise speed."""
        seg = np.linalg.norm(np.diff(route, axis=0), axis=1)[None]
        return float(self.checks.depth(route[None], seg, Profile(np.array([self.speed])))[0])

    def met(self, route: np.ndarray) -> tuple[set[int], dict[int, tuple[np.ndarray, float]]]:
        """The timed zones and intents the route enters while active (indices into
        ``zones``), and per threat it comes too close to the disk standing for it (centre in
        the scenario's frame, radius)."""
        p, v, t0, t1 = self.rows(route)
        zones: set[int] = set()
        offset = 0
        for part in (self.checks.timed_polygons, self.checks.intents):
            if part is not None:
                _, hit, _ = part.pair_depths(p, v, t0, t1)
                zones |= {offset + int(k) for k in hit}
                offset += len(part.windows)
        disks = {}
        for k, movers in enumerate(self.movers):
            bad = np.flatnonzero(movers.depth(p, v, t0, t1) > TIME_TOL)
            if len(bad):
                disks[k] = self._stand_in(k, p[bad], v[bad], t0[bad], t1[bad])
        return zones, disks

    def _stand_in(self, k: int, p: np.ndarray, v: np.ndarray, t0: np.ndarray,
                  t1: np.ndarray) -> tuple[np.ndarray, float]:
        """Threat k as a static disk: where it is when closest to the segments that meet it,
        its radius widened by its speed there over the UAV's."""
        threat = self.threats[k]
        times, positions = threat.knots(self.departure)
        u = np.linspace(0.0, 1.0, APPROACH_SAMPLES)
        t = t0[:, None] + u[None] * (t1 - t0)[:, None]  # (S, U)
        uav = p[:, None, :2] + u[None, :, None] * v[:, None, :2] + self.checks.origin[:2]
        where = np.stack([np.interp(t, times, positions[:, d]) for d in (0, 1)], axis=-1)
        gap = np.linalg.norm(uav - where, axis=-1)
        i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
        step = np.diff(positions[:, :2], axis=0)
        span = np.diff(times)
        piece = min(int(np.searchsorted(times, t[i, j])), len(span)) - 1
        rate = 0.0 if piece < 0 or span[piece] <= 0 else float(
            np.linalg.norm(step[piece]) / span[piece])
        return where[i, j], threat.radius * (1.0 + rate / self.speed)


def _around(base: PlanarObstacles, zones: list, disks: list[tuple[np.ndarray, float]]
            ) -> PlanarObstacles:
    """The static obstacles with the stand-ins added: zone footprints as polygons, disks."""
    centers = np.vstack([base.centers, np.array([c for c, _ in disks]).reshape(-1, 2)])
    radii = np.concatenate([base.radii, np.array([r for _, r in disks], dtype=float)])
    polygons = base.polygons + tuple(
        tuple(np.asarray(r, dtype=float) for r in (z.polygon, *z.holes)) for z in zones)
    k = len(base.radii)
    anchors = np.vstack([centers, base.anchors[k:], interior_points(zones).reshape(-1, 2)])
    return PlanarObstacles(centers, radii, polygons, anchors, base.area)


def timed_variant(blockers: _Blockers, base: PlanarObstacles, route: np.ndarray,
                  deadline: float | None = None) -> np.ndarray | None:
    """The route flown, what it meets of the timed airspace gone around, up to TIMED_ROUNDS
    times; None when it meets nothing, no route goes around, or the variant meets no less."""
    start, goal = route[0], route[-1]
    zones: set[int] = set()
    disks: dict[int, tuple[np.ndarray, float]] = {}
    current, depth = route, blockers.depth(route)
    if depth <= TIME_TOL:
        return None
    best, best_depth = None, depth
    for _ in range(TIMED_ROUNDS):
        if deadline is not None and time.perf_counter() > deadline:
            break
        met_zones, met_disks = blockers.met(current)
        new_zones, new_disks = met_zones - zones, set(met_disks) - set(disks)
        if not new_zones and not new_disks:
            break
        zones |= new_zones
        disks.update({k: met_disks[k] for k in new_disks})
        obstacles = _around(base, [blockers.zones[k].zone for k in sorted(zones)],
                            [disks[k] for k in sorted(disks)])
        if not obstacles.graphable:
            break
        try:
            current = obstacles.path(start, goal, deadline=deadline)
        except (UserError, OutOfTime):  # nothing goes around (a closure wall to wall)
            break
        depth = blockers.depth(current)
        if depth < best_depth - TIME_TOL:
            best, best_depth = current, depth
        if depth <= TIME_TOL:
            break
    return best


def with_timed_variants(problem: PathProblem, seeds: Seeds, deadline: float | None = None
                        ) -> Seeds:
    """The seeds with up to MAX_VARIANTS time-aware variants (2D, time-dependent airspace)
    placed after the routes worth refining and counted among them; the seeds unchanged
    otherwise."""
    scenario = problem.scenario
    if problem.encoding.dim != 2 or not scenario.dynamic or seeds.obstacles is None \
            or not seeds.routes:
        return seeds
    blockers = _Blockers(problem)
    found: list[np.ndarray] = []
    for route in seeds.routes:
        if len(found) >= MAX_VARIANTS:
            break
        variant = timed_variant(blockers, seeds.obstacles, np.asarray(route, dtype=float),
                                deadline)
        if variant is not None and not any(
                len(v) == len(variant) and np.allclose(v, variant) for v in found):
            found.append(variant)
    if not found:
        return seeds
    k = seeds.promising
    X = np.array([route_decision(problem, r) for r in found]).reshape(-1, problem.dims)
    labels = [f"timed {i}" for i in range(1, len(found) + 1)]
    return replace(seeds, X=np.vstack([seeds.X[:k], X, seeds.X[k:]]),
                   labels=(*seeds.labels[:k], *labels, *seeds.labels[k:]),
                   routes=(*seeds.routes[:k], *found, *seeds.routes[k:]),
                   promising=k + len(found))
