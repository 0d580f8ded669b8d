"""Swapped coordinates caught by distance: a zone file or a scenario position given as
[lat, lon] where [lon, lat] was meant (or the reverse) lands thousands of km away and would be
accepted silently.  Works on positions in degrees, before they enter the local frame.

Rules (docs/airspace.md): a zone file none of whose features comes within NEAR_ROUTE of the
start–goal segment, or one feature far from it as written but within SWAPPED_NEAR of it with
each coordinate pair swapped, is an error naming the file and the feature with the swap hint,
unless the scenario sets ``allow_distant_zones = true`` (or the command --allow-distant-zones).
Distances are measured in the azimuthal equidistant frame about the segment's start, true to
0.5 % within 1 000 km and monotone beyond, which is all a 100 km threshold needs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..terrain.wgs84 import LocalFrame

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


def segment_distance(frame: LocalFrame, end: np.ndarray, rings: Sequence[np.ndarray]) -> float:
    """Distance (m) from the segment (0, 0)–end of the frame to the nearest of the (lat, lon)
    rings, 0 when the segment touches or enters one (rings are polygons, at least 3 vertices;
    shorter ones are points or lines)."""
    best = np.inf
    for ring in rings:
        x, y = frame.local(ring[:, 0], ring[:, 1])
        pts = np.column_stack([x, y])
        best = min(best, _polygon_segment_distance(pts, end))
        if best == 0.0:
            break
    return float(best)


def _polygon_segment_distance(ring: np.ndarray, end: np.ndarray) -> float:
    """Distance from the segment (0, 0)–end to a polygon's boundary and interior."""
    a = np.zeros(2)
    if len(ring) >= 3 and (_inside(ring, a) or _inside(ring, end)):
        return 0.0
    b = np.roll(ring, -1, axis=0) if len(ring) >= 2 else ring
    if len(ring) >= 2 and np.any(_crosses(a, end, ring, b)):
        return 0.0
    d = _point_segment(ring, a, end).min()
    if len(ring) >= 2:
        d = min(d, _point_segment(a[None], ring, b).min(), _point_segment(end[None], ring,
                                                                            b).min())
    return float(d)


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


def _inside(ring: np.ndarray, p: np.ndarray) -> bool:
    """Even–odd point-in-polygon test."""
    x, y = ring[:, 0], ring[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    cond = (y > p[1]) != (y2 > p[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = x + (p[1] - y) * (x2 - x) / (y2 - y)
    return bool(np.count_nonzero(cond & (p[0] < xs)) % 2)


def distant_zones_problem(features: Sequence[tuple[str, Sequence[np.ndarray], float]],
                          start: LatLon, goal: LatLon) -> str:
    """Why a zone file's features look misplaced ("" when they do not).  ``features`` are
    (label, (lat, lon) rings, radius): polygons with radius 0, circles as their centre with
    their radius."""
    if not features:
        return ""
    frame = LocalFrame(start)
    end = np.array(frame.local(goal[0], goal[1]), dtype=float)
    written = [max(0.0, segment_distance(frame, end, rings) - radius)
               for _, rings, radius in features]
    for (label, rings, radius), d in zip(features, written, strict=True):
        if d <= NEAR_ROUTE:
            continue
        turned = [swapped(r) for r in rings]
        if any(t is None for t in turned):
            continue
        near = max(0.0, segment_distance(frame, end, turned) - radius)  # type: ignore[arg-type]
        if near <= SWAPPED_NEAR:
            return (f"{label}: lies {d / 1e3:,.0f} km from the flight as written but"
                    f" {near / 1e3:,.1f} km with each coordinate pair swapped: the file gives"
                    f" [lat, lon] where its format wants [lon, lat] (or the reverse)? Fix the"
                    f" file, or set {ALLOW_KEY} = true ({ALLOW_FLAG}) if it is meant")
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
