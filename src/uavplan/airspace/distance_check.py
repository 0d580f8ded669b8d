"""Swapped coordinates caught by distance: a zone file or a scenario position given as
[lat, lon] where [lon, lat] was meant (or the reverse) lands thousands of km away and would be
accepted silently.  Works on positions in degrees, before they enter the local frame.

Rules (docs/airspace.md): a zone file none of whose features comes within NEAR_ROUTE of the
start–goal segment, or one feature far from it as written but within SWAPPED_NEAR of it with
each coordinate pair swapped, is an error naming the file and the feature with the swap hint,
unless the scenario sets ``allow_distant_zones = true`` (or the command --allow-distant-zones).
Distances are measured in the azimuthal equidistant frame about the segment's start (straight
edges there), true to 0.5 % within 1 000 km, which is all a 100 km threshold needs; one
vectorised pass over every edge, twice at most (as written, then the far features swapped).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..terrain.wgs84 import LocalFrame
from .zones import ring_vertices

LatLon = tuple[float, float]

#: A zone file must have a feature within this distance (m) of the start–goal segment.
NEAR_ROUTE = 100_000.0
#: A feature far away as written but this close (m) to the segment when swapped is an error.
SWAPPED_NEAR = 10_000.0
#: The key and flag that accept a file whose zones all lie far from the flight.
ALLOW_KEY, ALLOW_FLAG = "allow_distant_zones", "--allow-distant-zones"


def swapped(points: np.ndarray) -> np.ndarray | None:
    """(lon, lat) read as (lat, lon): the pairs swapped, or None when a swapped latitude would
    lie beyond ±90° (then the swap cannot be what was meant)."""
    out = np.asarray(points, dtype=float)[..., ::-1]
    return out if out.size and bool(np.all(np.abs(out[..., 0]) <= 90.0)) else None


def feature_distances(frame: LocalFrame, end: np.ndarray, points: np.ndarray,
                      sizes: np.ndarray, owner: np.ndarray, count: int) -> np.ndarray:
    """Distance (m) from the segment (0, 0)–end of the frame to each of ``count`` features, the
    union of its (lat, lon) rings: ``points`` (V, 2) the rings' vertices one ring after the
    other, ``sizes`` each ring's count and ``owner`` its feature; 0 where the segment touches
    or enters one.  One vectorised pass over every edge: a ring of one vertex is a point, of
    two a line, of three or more a polygon."""
    x, y = frame.local(points[:, 0], points[:, 1])
    a = np.column_stack([x, y])
    first = np.repeat(np.cumsum(sizes) - sizes, sizes)
    index = np.arange(len(a))
    last = index == np.repeat(np.cumsum(sizes) - 1, sizes)
    b = a[np.where(last, first, index + 1)]  # each vertex's edge to the next (closing the ring)
    edge_owner = np.repeat(np.asarray(owner, dtype=np.int64), sizes)
    zero = np.zeros(2)
    d = np.minimum(_point_segment(a, zero, end), _point_segment(zero[None], a, b))
    d = np.minimum(d, _point_segment(end[None], a, b))
    d[_crosses(zero, end, a, b)] = 0.0
    out = np.full(count, np.inf)
    np.minimum.at(out, edge_owner, d)
    polygon = np.repeat(sizes >= 3, sizes)
    for p in (zero, end):  # the segment inside a polygon: even-odd count per feature
        up = (a[:, 1] > p[1]) != (b[:, 1] > p[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            xs = a[:, 0] + (p[1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        hits = np.zeros(len(sizes), dtype=np.int64)
        np.add.at(hits, np.repeat(np.arange(len(sizes)), sizes), up & (p[0] < xs) & polygon)
        inside = np.zeros(count, dtype=bool)
        inside[np.asarray(owner)[hits % 2 == 1]] = True
        out[inside] = 0.0
    return out


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points p to segments a–b (broadcast)."""
    ab = b - a
    den = np.einsum("...i,...i->...", ab, ab)
    t = np.einsum("...i,...i->...", p - a, ab) / np.where(den > 0, den, 1.0)
    t = np.clip(t, 0.0, 1.0)[..., None]
    return np.hypot(*np.moveaxis(p - (a + t * ab), -1, 0))


def _crosses(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Whether segment a–b properly crosses each segment c–d."""
    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))
    return (orient(a, b, c) * orient(a, b, d) < 0) & (orient(c, d, a) * orient(c, d, b) < 0)


def distant_zones_problem(features: Sequence[tuple[str, Sequence[Sequence[LatLon]], float]],
                          start: LatLon, goal: LatLon) -> str:
    """Why a zone file's features look misplaced ("" when they do not).  ``features`` are
    (label, (lat, lon) rings, radius): polygons with radius 0, circles as their centre with
    their radius; rings as the readers give them (tuples of pairs, converted together)."""
    if not features:
        return ""
    frame = LocalFrame(start)
    end = np.array(frame.local(goal[0], goal[1]), dtype=float)
    # every ring's vertices in one array, swapped in one pass (not a conversion and a swap a
    # ring)
    points, sizes = ring_vertices([r for _, feature_rings, _ in features for r in feature_rings])
    owner = np.repeat(np.arange(len(features)), [len(f[1]) for f in features])
    radius = np.array([f[2] for f in features], dtype=float)
    written = np.maximum(0.0, feature_distances(frame, end, points, sizes, owner,
                                                len(features)) - radius)
    far = np.flatnonzero(written > NEAR_ROUTE)
    turned = points[:, ::-1]
    ring_of = np.repeat(np.arange(len(sizes)), sizes)
    # a ring can be swapped when it has vertices and no swapped latitude lies beyond ±90°
    can_swap = (sizes > 0) & (np.bincount(ring_of[np.abs(turned[:, 0]) > 90.0],
                                          minlength=len(sizes)) == 0)
    valid = np.ones(len(features), dtype=bool)  # every ring of the feature can be swapped
    np.logical_and.at(valid, owner, can_swap)
    usable = far[valid[far]]
    if usable.size:
        picked = np.isin(owner, usable)
        near = np.full(len(features), np.inf)
        near[usable] = np.maximum(0.0, feature_distances(
            frame, end, turned[picked[ring_of]], sizes[picked], owner[picked],
            len(features))[usable] - radius[usable])
        k = int(np.argmin(near))
        if near[k] <= SWAPPED_NEAR:
            return (f"{features[k][0]}: lies {written[k] / 1e3:,.0f} km from the flight as"
                    f" written but {near[k] / 1e3:,.1f} km with each coordinate pair swapped:"
                    f" the file gives [lat, lon] where its format wants [lon, lat] (or the"
                    f" reverse)? Fix the file, or set {ALLOW_KEY} = true ({ALLOW_FLAG}) if it"
                    f" is meant")
    k = int(np.argmin(written))
    if written[k] > NEAR_ROUTE:
        return (f"none of its {len(features)} zones comes within {NEAR_ROUTE / 1e3:.0f} km of"
                f" the flight (the nearest, {features[k][0]}, lies {written[k] / 1e3:,.0f} km"
                f" away): [lat, lon] swapped in the file, or the wrong file? Set"
                f" {ALLOW_KEY} = true ({ALLOW_FLAG}) if it is meant")
    return ""


def swapped_position_hint(origin: LatLon | None, points: dict[str, LatLon], radius: float
                          ) -> str:
    """A hint naming the one position (the given origin, or a named point; without an origin
    the first point is the origin) whose swapped [lon, lat] brings every position within
    ``radius`` (m) of the origin, or ""."""
    candidates: dict[str, tuple[LatLon, dict[str, LatLon]]] = {}
    first = next(iter(points))
    turned_origin = None if origin is None else swapped(np.array(origin))
    if origin is not None and turned_origin is not None:
        candidates["origin"] = ((float(turned_origin[0]), float(turned_origin[1])), points)
    for key, p in points.items():
        t = swapped(np.array(p))
        if t is not None:
            moved = {**points, key: (float(t[0]), float(t[1]))}
            candidates[key] = (origin if origin is not None else moved[first], moved)
    for key, (o, pts) in candidates.items():
        frame = LocalFrame(o)
        lat, lon = np.array(list(pts.values()), dtype=float).T
        x, y = frame.local(lat, lon)
        if np.all(np.hypot(x, y) <= radius):
            return (f" (`{key}` as [lon, lat]? swapped, every position lies within"
                    f" {radius / 1e3:,.0f} km of the origin; positions are [lat, lon])")
    return ""
