"""The geofence of a route, and where the route itself crosses it.

A QGroundControl geofence holds polygons and circles, each an inclusion or an exclusion, with
no altitude band and no holes. The route's no-fly zones become exclusion polygons, its round
threats exclusion circles of their radius, and its flight-area polygon one inclusion polygon.
What the fence cannot say is written on the safe side or joined exactly:

* a zone's holes (flyable) are joined to its exterior by bridges: the ring runs from an
  exterior vertex to the hole's rightmost vertex, round the hole and back along the same line
  (a keyhole). The two coincident edges enclose nothing, so the even-odd inside test that
  autopilots use reads the keyhole as the zone with its holes open;
* a zone with a floor or a top, and a sphere, are fenced over their whole height (their
  footprint). A path that passes under or over one crosses its fence: :func:`fence_crossings`
  names those items, so that the export can say so.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..airspace.zones import PolygonZones
from ..model.cost import FEASIBILITY_TOL
from ..model.scenario import Ring, Zone
from .common import zone_name
from .options import Route


@dataclass(frozen=True, eq=False)
class FencePolygon:
    """A fence polygon: a ring (V, 2) of local (x, y) metres, not closed; an inclusion (stay
    inside) or an exclusion (stay out); named after what it fences."""

    ring: np.ndarray
    inclusion: bool
    name: str


@dataclass(frozen=True)
class FenceCircle:
    """An exclusion circle: centre (x, y) in local metres and radius (m), named after its
    threat."""

    center: tuple[float, float]
    radius: float
    name: str


@dataclass(frozen=True)
class Fence:
    """A route's geofence: the exclusion polygons of its zones (in order), then the inclusion
    polygon of its flight area; the exclusion circles of its threats."""

    polygons: tuple[FencePolygon, ...]
    circles: tuple[FenceCircle, ...]


def route_fence(route: Route) -> Fence:
    """The geofence of a route: every zone (holes joined by bridges), every threat's circle,
    and the flight-area polygon when there is one."""
    polygons = [FencePolygon(keyhole(z.polygon, z.holes), False, zone_name(z, k))
                for k, z in enumerate(route.zones, start=1)]
    if route.area is not None:
        polygons.append(FencePolygon(np.asarray(route.area, dtype=float), True, "flight area"))
    circles = tuple(FenceCircle((float(c[0]), float(c[1])), float(r), f"threat {k}")
                    for k, (c, r) in enumerate(route.threats, start=1))
    return Fence(tuple(polygons), circles)


def keyhole(exterior: Ring, holes: Sequence[Ring]) -> np.ndarray:
    """One ring (V, 2) covering a polygon with holes: each hole, taken by decreasing largest x,
    joined to the ring built so far by a bridge from its rightmost vertex to the nearest ring
    vertex it sees. The exterior is counter-clockwise and the holes clockwise (as in a Zone),
    so the polygon lies on the left of every edge, bridges included. A hole that no bridge
    reaches (only in degenerate, collinear layouts) is fenced over with its zone: safe."""
    ring = np.asarray(exterior, dtype=float).reshape(-1, 2)
    pending = sorted((np.asarray(h, dtype=float).reshape(-1, 2) for h in holes),
                     key=lambda h: -float(h[:, 0].max()))
    for k, hole in enumerate(pending):
        m = int(np.argmax(hole[:, 0]))
        blockers = [hole, *pending[k + 1:]]
        j = _bridge_end(ring, hole, m, blockers)
        if j is None:
            continue
        loop = np.roll(hole, -m, axis=0)
        ring = np.concatenate([ring[:j + 1], loop, loop[:1], ring[j:]])
    return ring


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z of u × v for vectors on the last axis."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _opens_into(before: np.ndarray, at: np.ndarray, after: np.ndarray, d: np.ndarray
                ) -> np.ndarray:
    """Whether direction d leaves vertex ``at`` of a ring before → at → after into the region
    on the ring's left (convex corner: left of both edges; reflex corner: of either)."""
    u, v = at - before, after - at
    left_in, left_out = _cross(u, d) > 0, _cross(v, d) > 0
    return np.where(_cross(u, v) >= 0, left_in & left_out, left_in | left_out)


def _on_segment(q: np.ndarray, a: np.ndarray, b: np.ndarray, side: np.ndarray) -> np.ndarray:
    """Whether points q, collinear with a–b where ``side`` (the orientation) is 0, lie on the
    closed segment a–b (broadcast, last axis 2)."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return (side == 0) & np.all((lo <= q) & (q <= hi), axis=-1)


def _bridge_end(ring: np.ndarray, hole: np.ndarray, m: int, blockers: list[np.ndarray]
                ) -> int | None:
    """Index of the nearest vertex of ``ring`` that the hole's vertex m sees: the segment
    between them leaves both corners into the polygon and meets no edge of the ring or of the
    holes still open except at its own two ends; None if there is none."""
    rings = [ring, *blockers]
    c = np.concatenate(rings)
    d = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    mv = hole[m]
    hole_opens = _opens_into(hole[m - 1], mv, hole[(m + 1) % len(hole)], ring - mv)
    corner_opens = _opens_into(np.roll(ring, 1, axis=0), ring, np.roll(ring, -1, axis=0),
                               mv - ring)
    order = np.argsort(np.hypot(*(ring - mv).T), kind="stable")
    for j in order[hole_opens[order] & corner_opens[order]]:
        p = ring[j]
        o1, o2 = _cross(p - mv, c - mv), _cross(p - mv, d - mv)
        o3, o4 = _cross(d - c, mv - c), _cross(d - c, p - c)
        crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
        c_m, c_p = np.all(c == mv, axis=1), np.all(c == p, axis=1)
        d_m, d_p = np.all(d == mv, axis=1), np.all(d == p, axis=1)
        touch = ((_on_segment(c, mv, p, o1) & ~(c_m | c_p))  # an edge end on the bridge
                 | (_on_segment(d, mv, p, o2) & ~(d_m | d_p))
                 | (_on_segment(mv, c, d, o3) & ~(c_m | d_m))  # a bridge end on an edge
                 | (_on_segment(p, c, d, o4) & ~(c_p | d_p)))
        if not (crossing | touch).any():
            return int(j)
    return None


def fence_crossings(route: Route, fence: Fence) -> tuple[str, ...]:
    """Names of the fence's exclusion items that the route's path flies under or over: it
    enters their footprint (by more than the feasibility tolerance) but not the item itself,
    which only a zone with a floor or a top and a sphere allow. An item the path does enter
    (a violation, reported as one) is not named, nor a disk, a cylinder or an unbounded zone."""
    p = route.points
    names: list[str] = []
    banded = [k for k, z in enumerate(route.zones) if z.floor is not None or z.top is not None]
    if banded:
        zones = [route.zones[k] for k in banded]
        footprint = _zone_depths(PolygonZones.of([Zone(z.polygon, z.holes) for z in zones]),
                                 p[:, :2])
        inside = _zone_depths(PolygonZones.of(zones), p)
        flown_by = (footprint > FEASIBILITY_TOL) & (inside <= FEASIBILITY_TOL)
        names += [fence.polygons[k].name for k, by in zip(banded, flown_by, strict=True) if by]
    for circle, (center, radius) in zip(fence.circles, route.threats, strict=True):
        if len(center) == 3 and (_distance(p[:, :2], center[:2]) < radius - FEASIBILITY_TOL
                                 <= _distance(p, center)):
            names.append(circle.name)
    return tuple(names)


def _zone_depths(zones: PolygonZones, points: np.ndarray) -> np.ndarray:
    """The deepest penetration of a path (M, dim) into each zone (Z,): 0 where it stays out."""
    starts, steps = points[:-1].T, np.diff(points, axis=0).T
    deepest = np.zeros(len(zones))
    seg, zone = zones.pairs(starts, steps)
    if len(seg):
        depth, _ = zones.pair_depth(starts[:, seg].T, steps[:, seg].T, zone)
        np.maximum.at(deepest, zone, depth)
    return deepest


def _distance(points: np.ndarray, center: Sequence[float]) -> float:
    """The least distance from a path (M, dim) to a point of the same dimension."""
    q = np.asarray(center, dtype=float) - points[:-1]
    w = np.diff(points, axis=0)
    s = np.clip(np.einsum("ij,ij->i", q, w) / np.maximum(np.einsum("ij,ij->i", w, w), 1e-300),
                0.0, 1.0)
    return float(np.min(np.linalg.norm(q - s[:, None] * w, axis=1)))
