"""Stand-off buffers: a zone grown by a margin d (its Minkowski sum with a disk of radius d),
as polygons that contain the exact buffer, and a flight area shrunk by d the same way.

The exact buffer of a ring is bounded by the ring's edges moved d outward, joined at the
convex vertices by circular arcs of radius d about the vertex. Each arc is replaced by the
polygon that circumscribes it: tangent lines at most ARC_STEP apart, so the buffer is exact
along the edges and at most ARC_EXCESS · d too wide at the corners (1.96 %: 9.8 cm at 5 m),
never too narrow. Every edge and every tangent is a line n·(x − a) = s moving outward with
the offset s; consecutive lines meet in the ring's vertices, and a line whose piece shrinks to
nothing before s reaches d is hidden by its neighbours (a concave corner filled in, a hole
shrinking away) and is dropped in the order the pieces vanish, as in a straight skeleton. Where
distant parts of a ring meet (a notch narrower than 2d closing, a hole pinched in two), the
offset ring is no simple polygon (or a hole seems to vanish while a point of it lies deeper
than d), or, in rare orders of events, the dropping loses a corner: every offset is checked
exactly (it must hold the drawn ring, its boundary at least d from the drawn one) and one that
fails counts as meeting itself. A zone without holes is then cut along a diagonal into two
simple polygons, each grown the same way (the buffer of a union is the union of the buffers;
the pieces overlap), and so on
where a piece still fails; a piece that finds no diagonal, and a zone with holes, are kept as
drawn with one convex capsule (the circumscribed stadium of radius d) around each edge, whose
union is the same buffer.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from .ring_union import strictly_inside_each
from .types import Ring, Zone
from .zones import PolygonZones, interior_point, oriented, ring_problems, zone_ring_arrays

#: The largest turn between two tangent lines of a circumscribed arc (radians).
ARC_STEP = math.radians(22.5)
#: How far beyond the margin the circumscribed arcs reach, as a fraction of the margin.
ARC_EXCESS = 1.0 / math.cos(ARC_STEP / 2) - 1.0
#: Largest zone_margin accepted (metres): a margin beyond any airspace's size only buries the
#: start or the goal; the bound keeps every buffered coordinate far inside MAX_COORDINATE.
MAX_ZONE_MARGIN = 100_000.0
#: Relative size below which the offset's vertices count as one (times the ring's extent).
MERGE_TOL = 1e-9
#: Cuts of a zone whose offset meets itself (at most 2**SPLIT_DEPTH pieces), and candidate
#: diagonals tried per cut: at least SPLIT_TRIES, and as many as SPLIT_WORK edge tests allow
#: (each candidate is tested against every edge).
SPLIT_DEPTH = 16
SPLIT_TRIES = 64
SPLIT_WORK = 4_000_000


def _before(x: np.ndarray) -> np.ndarray:
    """Each row's predecessor, cyclically (np.roll(x, 1, axis=0), at a tenth of its cost)."""
    return x[np.arange(-1, len(x) - 1)]


def _after(x: np.ndarray) -> np.ndarray:
    """Each row's successor, cyclically (np.roll(x, -1, axis=0))."""
    return x[np.arange(1, len(x) + 1) % max(len(x), 1)]


def _area(ring: np.ndarray) -> float:
    """Signed area of a ring (V, 2), positive counter-clockwise (zones.ring_area, rolled
    cheaply)."""
    nxt = _after(ring)
    return 0.5 * float(np.dot(ring[:, 0], nxt[:, 1]) - np.dot(nxt[:, 0], ring[:, 1]))


@dataclass(frozen=True)
class _Cycles:
    """Rows of several rings side by side, ring after ring (``owner``: each row's ring): where
    each row's predecessor and successor in its own ring are."""

    owner: np.ndarray
    prev: np.ndarray
    next: np.ndarray

    @classmethod
    def of(cls, owner: np.ndarray) -> _Cycles:
        """The cycles of rows grouped by ``owner`` (non-decreasing, not empty)."""
        n = len(owner)
        first = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
        last = np.r_[first[1:], n] - 1
        prev, nxt = np.arange(-1, n - 1), np.arange(1, n + 1)
        prev[first], nxt[last] = last, first
        return cls(owner, prev, nxt)


def _turns(u: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """The signed turn at each vertex j, from edge prev[j] to edge j (left positive)."""
    before = u[prev]
    cross = before[:, 0] * u[:, 1] - before[:, 1] * u[:, 0]
    return np.arctan2(cross, np.einsum("ij,ij->i", before, u))


def _lines(r: np.ndarray, cycles: _Cycles
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The offset lines of rings (V, 2) side by side (``cycles``) in order: at each convex
    vertex the tangents between its edges' normals, then the edge. Returns the unit outward
    normals (M, 2), an anchor point of each line (M, 2), and the vertices (rows of r) each line
    starts and ends at (M,)."""
    e = r[cycles.next] - r
    u = e / np.hypot(e[:, 0], e[:, 1])[:, None]
    normal_angle = np.arctan2(-u[:, 0], u[:, 1])  # of the right normal (u_y, −u_x)
    turn = _turns(u, cycles.prev)
    steps = np.where(turn > 0.0, np.ceil(turn / ARC_STEP), 1.0).astype(np.int64)
    # at vertex j: tangents m = 1 .. steps − 1 between the normals of edges j − 1 and j
    count = steps  # steps − 1 tangents plus the edge itself
    vertex = np.repeat(np.arange(len(r)), count)
    m = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count) + 1
    is_edge = m == np.repeat(count, count)
    prev_angle = normal_angle[cycles.prev][vertex]
    angle = np.where(is_edge, normal_angle[vertex],
                     prev_angle + turn[vertex] * m / np.repeat(steps, count))
    normals = np.column_stack([np.cos(angle), np.sin(angle)])
    head = np.where(is_edge, cycles.next[vertex], vertex)
    return normals, r[vertex], vertex, head


def _meet(n1: np.ndarray, a1: np.ndarray, n2: np.ndarray, a2: np.ndarray, s: np.ndarray,
          shared: np.ndarray) -> np.ndarray:
    """Where the lines n1·(x − a1) = s and n2·(x − a2) = s meet (K, 2), s (K,). Lines through
    a common vertex (``shared``, then a2 is it) by the mitre formula a2 + s(n1 + n2)/(1 + n1·n2),
    stable for nearly collinear edges; others by Cramer's rule about a1."""
    dot = np.einsum("ij,ij->i", n1, n2)
    with np.errstate(divide="ignore", invalid="ignore"):
        mitre = a2 + s[:, None] * (n1 + n2) / (1.0 + dot)[:, None]
        b2 = np.einsum("ij,ij->i", n2, a2 - a1) + s
        det = n1[:, 0] * n2[:, 1] - n1[:, 1] * n2[:, 0]
        y = np.column_stack([(s * n2[:, 1] - b2 * n1[:, 1]) / det,
                             (n1[:, 0] * b2 - n2[:, 0] * s) / det])
    return np.where(shared[:, None], mitre, a1 + y)


def offset_ring(ring: np.ndarray, d: float) -> np.ndarray | None:
    """The ring (V, 2) of the region on its left grown by d (a polygon containing the exact
    Minkowski sum with a disk, same orientation); an empty (0, 2) array when the region's
    boundary vanishes (a hole narrower than 2d); None when the offset meets itself."""
    return offset_rings([ring], d)[0]


def offset_rings(rings: Sequence[np.ndarray], d: float) -> list[np.ndarray | None]:
    """offset_ring of each ring, all rings at once: each step of the offset (the lines, where
    neighbours meet, the pieces that vanish) runs over the lines of every ring still going,
    with each ring's own tolerance, so each ring's result is the one it has alone (bit for
    bit: the same element-wise arithmetic). bench/scale.py near-1000's 979 rings: 353 → 78 ms."""
    rings = [np.asarray(ring, dtype=float) for ring in rings]
    if not rings:
        return []
    size = np.array([len(ring) for ring in rings])
    first = np.r_[0, np.cumsum(size)[:-1]]
    drawn = np.concatenate(rings)
    vertex_ring = np.repeat(np.arange(len(rings)), size)
    shift = drawn[first]
    extent = np.maximum(1.0, np.maximum.reduceat(np.max(np.abs(drawn), axis=1), first))
    tol = MERGE_TOL * extent
    s = float(d) + tol  # vertices merged below tol move the boundary by less than that
    normals, anchors, tail, head = _lines(drawn - shift[vertex_ring], _Cycles.of(vertex_ring))
    line_ring = vertex_ring[tail]
    limit = np.bincount(line_ring, minlength=len(rings)) + 1  # passes each ring may take
    out: list[np.ndarray | None] = [None] * len(rings)
    going = np.ones(len(rings), dtype=bool)
    alive = np.arange(len(normals))
    passes = 0
    while True:
        count = np.bincount(line_ring[alive], minlength=len(rings))
        for k in np.flatnonzero(going & ((passes >= limit) | (count < 3))):
            out[k] = None if passes >= limit[k] else np.zeros((0, 2))
            going[k] = False
        alive = alive[going[line_ring[alive]]]
        if not len(alive):
            return _covering(rings, _simple(out, tol), float(d), tol)
        c = _Cycles.of(line_ring[alive])
        ring_s, ring_tol = s[c.owner], tol[c.owner]
        nxt = alive[c.next]
        shared = head[alive] == tail[nxt]
        same = ~shared & (np.einsum("ij,ij->i", normals[alive], normals[nxt]) > 1.0 - 1e-15)
        # parallel neighbours (equal teeth filled in): one line, or a step (the ring fails)
        joined = _any(same, c.owner, len(rings))
        step = np.einsum("ij,ij->i", normals[alive], anchors[nxt] - anchors[alive])
        failed = _any(same & (np.abs(step) > ring_tol), c.owner, len(rings))
        ends = [_meet(normals[alive], anchors[alive], normals[nxt], anchors[nxt], t, shared)
                for t in (np.zeros(len(alive)), ring_s)]
        finite = np.isfinite(ends[0]).all(axis=1) & np.isfinite(ends[1]).all(axis=1)
        failed |= ~joined & _any(~finite, c.owner, len(rings))
        direction = np.column_stack([-normals[alive, 1], normals[alive, 0]])
        with np.errstate(invalid="ignore", over="ignore"):  # (only in rings that failed)
            lengths = [np.einsum("ij,ij->i", direction, w - w[c.prev]) for w in ends]
            gone = lengths[1] <= 0.0
            # when each piece vanishes (its length is linear in s): drop the first in each run
            start = np.maximum(lengths[0], 0.0)
            vanish = ring_s * start / np.maximum(start - lengths[1], 1e-300)
        big = np.where(gone, vanish, np.inf)
        first = gone & (big < big[c.prev]) & (big <= big[c.next])
        moving = going & ~joined & ~failed
        finished = moving & ~_any(gone, c.owner, len(rings))
        # every piece vanishing at once: the whole ring does
        vanished = moving & ~finished & ~_any(first, c.owner, len(rings))
        bounds = np.r_[0, np.cumsum(np.bincount(c.owner, minlength=len(rings)))]
        for k in np.flatnonzero(failed | finished | vanished):
            out[k] = (_closed(rings[k], ends[1][bounds[k]:bounds[k + 1]], float(tol[k]))
                      if finished[k] else np.zeros((0, 2)) if vanished[k] else None)
        going &= ~(failed | finished | vanished)
        alive = alive[~np.where(joined[c.owner], same[c.prev], first)]
        passes += 1


def _any(flags: np.ndarray, owner: np.ndarray, rings: int) -> np.ndarray:
    """Per ring (rings,): whether any of its rows' flags is set."""
    return np.bincount(owner[flags], minlength=rings) > 0


def _closed(ring: np.ndarray, corners: np.ndarray, tol: float) -> np.ndarray | None:
    """The offset of a ring from the corners where its offset lines meet (about its first
    vertex): without the corners closer than tol to the one before, an empty (0, 2) array
    when too few remain or a hole turned over, None when the outline turned over (whether it
    is a simple polygon is _simple's to say)."""
    keep = np.hypot(*(corners - _before(corners)).T) > tol
    out = corners[keep] + ring[0]
    if len(out) < 3:
        return np.zeros((0, 2))
    drawn_area = _area(ring)
    if np.sign(_area(out)) != np.sign(drawn_area):
        return np.zeros((0, 2)) if drawn_area < 0 else None
    return out


def _simple(grown: list[np.ndarray | None], tol: np.ndarray) -> list[np.ndarray | None]:
    """The offsets, None in place of those that are no simple polygon (ring_problems: one
    kernel call for all, not a ring_problem each: near-1000's 979 grown rings 37 → 11 ms)."""
    check = [k for k, ring in enumerate(grown) if ring is not None and len(ring)]
    problems = ring_problems([grown[k] for k in check], tol[check])
    for k, problem in zip(check, problems, strict=True):
        if problem is not None:
            grown[k] = None
    return grown


def _covering(drawn: list[np.ndarray], grown: list[np.ndarray | None], d: float,
              tol: np.ndarray) -> list[np.ndarray | None]:
    """The offsets, None in place of those that do not contain their ring's exact buffer.

    A region R' contains the buffer of R (all points within d) when R ⊂ R' and their
    boundaries lie at least d apart (a point within d of R but outside R' would put a point
    of R''s boundary within d of R). Both are measured exactly (the zone kernels' distance of
    each drawn edge to the offset ring, one ring in the other), with each ring's merge
    tolerance: the dropping of vanished pieces can, in rare orders of events, lose a corner
    (a 2 m star grown by 20 m came 0.26 m short), which this catches."""
    check = [k for k, ring in enumerate(grown) if ring is not None and len(ring)]
    if not check:
        return grown
    table = PolygonZones.of([Zone(grown[k]) for k in check])  # type: ignore[arg-type]
    rings = [drawn[k] for k in check]
    size = np.array([len(r) for r in rings])
    owner = np.repeat(np.arange(len(check)), size)
    starts = np.concatenate(rings)
    steps = np.concatenate([_after(r) - r for r in rings])
    gap = np.minimum.reduceat(table.pair_distance(starts, steps, owner),
                              np.r_[0, np.cumsum(size)[:-1]])
    pairs = [(drawn[k], grown[k]) if _area(drawn[k]) > 0 else (grown[k], drawn[k])
             for k in check]  # (inner, outer): a hole shrinks
    inside = strictly_inside_each([outer for _, outer in pairs],
                                  np.array([inner[0] for inner, _ in pairs]))
    for j, k in enumerate(check):
        if gap[j] < d - tol[k] or not inside[j]:
            grown[k] = None
    return grown


def capsule(a: np.ndarray, b: np.ndarray, d: float) -> np.ndarray:
    """The convex polygon (counter-clockwise) circumscribing the stadium of radius d about the
    segment a–b: straight sides d either side, half-disks at the ends, tangents ARC_STEP apart
    (a point if a = b: a circumscribed disk)."""
    v = b - a
    length = math.hypot(*v)
    heading = math.atan2(v[1], v[0]) if length > 0 else 0.0
    k = math.ceil(math.pi / ARC_STEP)
    delta = math.pi / k
    reach = d / math.cos(delta / 2)
    parts = []
    for centre, base in ((b, heading - math.pi / 2), (a, heading + math.pi / 2)):
        angles = base + (np.arange(k) + 0.5) * delta
        ends = np.array([base, base + math.pi])
        parts += [centre + d * np.column_stack([np.cos(ends[:1]), np.sin(ends[:1])]),
                  centre + reach * np.column_stack([np.cos(angles), np.sin(angles)]),
                  centre + d * np.column_stack([np.cos(ends[1:]), np.sin(ends[1:])])]
    points = np.concatenate(parts)
    keep = np.hypot(*(points - np.roll(points, 1, axis=0)).T) > MERGE_TOL * max(
        1.0, float(np.max(np.abs(points))))
    return points[keep]


def _ring(points: np.ndarray) -> Ring:
    """An (n, 2) array as a Ring of float pairs."""
    return tuple(map(tuple, np.asarray(points, dtype=float).tolist()))


def buffer_zone(zone: Zone, d: float) -> tuple[Zone, ...]:
    """The zone grown by d (floor lowered and top raised by d): one zone when its offset is a
    simple polygon; else a zone without holes cut along diagonals into pieces grown alone (the
    buffer of a union is the union of the buffers), a piece that still fails, or a zone with
    holes, kept as drawn with a capsule about each edge (all with the zone's name)."""
    return buffer_zones([zone], d)


def buffer_zones(zones: Sequence[Zone], d: float) -> tuple[Zone, ...]:
    """buffer_zone of each zone, their pieces in the zones' order, the rings of all zones
    offset at once (offset_rings)."""
    if d <= 0.0:
        return tuple(_grown_band(zone, d, zone.polygon, zone.holes) for zone in zones)
    rings = zone_ring_arrays(zones)
    grown = iter(offset_rings([r for zone_rings in rings for r in zone_rings], d))
    return tuple(piece for zone, zone_rings in zip(zones, rings, strict=True)
                 for piece in _zone_pieces(zone, zone_rings, [next(grown) for _ in zone_rings],
                                           d))


def _grown_band(zone: Zone, d: float, polygon: Ring, holes: tuple[Ring, ...]) -> Zone:
    """The zone with these rings, its floor lowered and its top raised by d."""
    return replace(zone, polygon=polygon, holes=holes,
                   floor=None if zone.floor is None else zone.floor - d,
                   top=None if zone.top is None else zone.top + d)


def _zone_pieces(zone: Zone, rings: Sequence[np.ndarray], grown: list[np.ndarray | None],
                 d: float) -> tuple[Zone, ...]:
    """buffer_zone's pieces of one zone (d > 0) from the offsets of its rings."""
    grown[1:] = [None if g is not None and not len(g) and _deeper(h, d) else g
                 for g, h in zip(grown[1:], zone.holes, strict=True)]
    first = grown[0]
    if first is not None and len(first) and all(g is not None for g in grown[1:]):
        holes = tuple(_ring(h) for h in grown[1:] if h is not None and len(h))
        return (_grown_band(zone, d, _ring(first), holes),)
    if zone.holes:
        return (_grown_band(zone, d, zone.polygon, zone.holes),
                *(_grown_band(zone, d, _ring(c), ()) for r in rings for c in _capsules(r, d)))
    tol = MERGE_TOL * max(1.0, float(np.max(np.abs(rings[0]))))
    return tuple(_grown_band(zone, d, _ring(r), ())
                 for r in _cut_and_grow(rings[0], d, tol, SPLIT_DEPTH))


def _capsules(ring: np.ndarray, d: float) -> list[np.ndarray]:
    """The capsule of radius d about each edge of a ring."""
    return [capsule(a, b, d) for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True)]


def _cut_and_grow(ring: np.ndarray, d: float, tol: float, depth: int) -> list[np.ndarray]:
    """Rings whose union contains the counter-clockwise ring grown by d: its offset, or the
    pieces of its halves on either side of a diagonal, grown the same way (``depth`` cuts at
    most); a ring that cannot be cut, as drawn and with a capsule about each edge."""
    grown = offset_ring(ring, d)
    if grown is not None and len(grown):
        return [grown]
    cut = _diagonal(ring, tol) if depth > 0 and len(ring) > 3 else None
    if cut is None:
        return [ring, *_capsules(ring, d)]
    s, t = cut
    halves = (ring[s:t + 1], np.concatenate([ring[t:], ring[:s + 1]]))
    return [piece for half in halves for piece in _cut_and_grow(half, d, tol, depth - 1)]


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z of u × v on the last axis."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _point_segment(p: np.ndarray, a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Distances from points p to the segments a + t·w, t ∈ [0, 1] (broadcast over rows)."""
    ww = np.maximum(np.einsum("...j,...j->...", w, w), 1e-300)
    t = np.clip(np.einsum("...j,...j->...", p - a, w) / ww, 0.0, 1.0)
    return np.hypot(*np.moveaxis(p - a - t[..., None] * w, -1, 0))


def _in_cone(ring: np.ndarray, s: int, q: np.ndarray) -> bool:
    """True when the direction from vertex s to q lies strictly inside the polygon's interior
    angle at s (counter-clockwise ring; O'Rourke's InCone)."""
    p, prev, nxt = ring[s], ring[s - 1], ring[(s + 1) % len(ring)]
    if _cross(p - prev, nxt - p) >= 0.0:  # convex vertex
        return bool(_cross(q - p, prev - p) > 0.0 and _cross(p - q, nxt - q) > 0.0)
    return not bool(_cross(q - p, nxt - p) >= 0.0 and _cross(p - q, prev - q) >= 0.0)


def _diagonal(ring: np.ndarray, tol: float) -> tuple[int, int] | None:
    """A diagonal (s, t), s < t, of a counter-clockwise simple ring, as near its middle by
    vertex count as found: the segment between the two vertices leaves each into the interior
    and keeps more than tol from every other edge, so it cuts the polygon into two simple ones.
    Candidates from eight vertices spread along the ring to the vertices opposite, then ever
    farther from opposite, at most max(SPLIT_TRIES, SPLIT_WORK / vertices); None if all fail."""
    m = len(ring)
    a, w = ring, np.roll(ring, -1, axis=0) - ring
    starts = np.linspace(0, m, 9, endpoint=False).astype(int)[:8]
    candidates = ((int(s), int((s + m // 2 + sign * k) % m)) for k in range(m // 2 + 1)
                  for sign in (1, -1) for s in starts)
    for s, t in itertools.islice(candidates, max(SPLIT_TRIES, SPLIT_WORK // m)):
        lo, hi = min(s, t), max(s, t)
        if hi - lo < 2 or (lo == 0 and hi == m - 1):
            continue
        p, q = ring[lo], ring[hi]
        if not (_in_cone(ring, lo, q) and _in_cone(ring, hi, p)):
            continue
        others = np.ones(m, dtype=bool)
        others[[lo - 1, lo, hi - 1, hi]] = False
        ea, ew = a[others], w[others]
        v = q - p
        o1, o2 = _cross(v, ea - p), _cross(v, ea + ew - p)
        o3, o4 = _cross(ew, p - ea), _cross(ew, q - ea)
        if np.any((o1 * o2 < 0.0) & (o3 * o4 < 0.0)):
            continue
        gap = np.minimum.reduce([_point_segment(p, ea, ew), _point_segment(q, ea, ew),
                                 _point_segment(ea, p, v), _point_segment(ea + ew, p, v)])
        if gap.size and gap.min() <= tol:
            continue
        return lo, hi
    return None


def _deeper(hole: Ring, d: float) -> bool:
    """True when a point of the hole lies more than d from its boundary, so that it does not
    vanish at d (it was pinched into parts instead): the deepest of zones.interior_point's
    candidates, a lower bound of the hole's inradius."""
    ring = oriented(hole)
    zone = PolygonZones.of([Zone(ring)])
    point = np.array([interior_point([ring])])
    return bool(zone.points_depth(point)[0] > d)


def shrink_area(ring: Ring, d: float) -> Ring | None:
    """A counter-clockwise flight-area ring shrunk by d (every point of the result at least d
    inside; arcs at its concave corners circumscribed, so a little more), or None when the
    shrunk area is no longer one simple polygon (narrower than 2d somewhere)."""
    if d <= 0.0:
        return ring
    grown = offset_ring(np.asarray(ring, dtype=float)[::-1], d)
    if grown is None or len(grown) < 3:
        return None
    return _ring(grown[::-1])
