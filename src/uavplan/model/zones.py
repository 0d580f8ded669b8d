"""Polygonal no-fly zones (prisms floor ≤ z ≤ top over simple polygons with holes) as arrays,
and the exact batch tests the cost, the potential field, the polish and the metrics share.

A segment violates a zone when some part of it lies in the zone's open interior: crossing an
edge, lying wholly inside, or passing through a vertex into the interior; touching the boundary
from outside (a vertex, or running along an edge) is allowed, as touching a disk is. Its
penetration depth is the largest depth of a point of the segment inside the zone (the distance
to the zone's boundary, the floor and top included). The depth is computed per (segment, zone)
pair by compiled kernels (:mod:`.zone_kernel`, one short loop over the zone's edges per pair);
the other tests here are vectorised over pairs × edges:

1. candidate pairs: the segment's bounding box meets the zone's, it passes within the zone's
   bounding circle and, in 3D, through its altitude band;
2. convex zones without holes (the usual geofence): the depth of the point at t is the least of
   linear functions of t (the signed distances to the edges' lines, the floor and the top), so
   the segment enters the zone exactly when the largest value of their lower envelope on
   [0, 1] is positive, and that value is the depth: the envelope is a concave piecewise-linear
   function, whose maximum Newton steps find where its rising and falling parts cross (to
   rounding; near-zero values are decided by Cyrus–Beck clipping and a walk along the
   envelope, which give exact zeros for touching segments);
3. other zones: the parameters t at which the segment meets an edge (vertices included, with a
   little slack: an extra event only splits a piece, a missed one could hide an entry). Between
   two consecutive events the segment meets no edge, so each piece lies wholly inside or
   wholly outside, which the even-odd rule at its midpoint decides. It is applied once per
   pair, at the first piece, by counting the edges met by the segment's line behind it (a ray
   back along the line), and the parity flips at each later event; where an event or such a
   crossing lies near an edge's end or grazes it, or a piece is tiny, the even-odd test runs
   at every piece's midpoint instead (the two agree wherever that test is exact). The depth
   is the largest depth at each inside piece's midpoint, quarter points and the point where
   the distances to its entry and exit edges are equal (the bisector, where a chord is
   deepest when those edges are the nearest): zero exactly when the segment stays out,
   otherwise a lower bound of the largest depth (median 0.95–0.97 of it on random
   star-shaped polygons with and without holes; tests/test_zones.py checks it never exceeds
   it).

Zones are padded to the same edge count with zero-length edges at a vertex, which neither meet
a segment anywhere new, nor count in the even-odd rule, nor change a distance; their lines in
the convex test are +∞ (never binding).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .geometry import RoundZones, row_blocks, segment_distance
from .scenario import Ring, Zone


def ring_area(ring: np.ndarray) -> float:
    """Signed area of a ring (V, 2): positive when counter-clockwise (shoelace formula)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def oriented(ring: Sequence[Sequence[float]], ccw: bool = True) -> Ring:
    """The ring without a repeated closing vertex, counter-clockwise (or clockwise)."""
    r = np.asarray(ring, dtype=float).reshape(-1, 2)
    if len(r) > 1 and np.array_equal(r[0], r[-1]):
        r = r[:-1]
    if (ring_area(r) > 0) != ccw:
        r = r[::-1]
    return tuple((float(x), float(y)) for x, y in r)


def ring_problem(ring: np.ndarray, tol: float) -> str | None:
    """Why a ring (V, 2) is no simple polygon (too few vertices, no area, repeated vertices,
    crossing or touching edges), or None. O(V²) over edge pairs, in blocks."""
    if len(ring) < 3:
        return f"has {len(ring)} vertices (needs at least 3)"
    a, b = ring, np.roll(ring, -1, axis=0)
    if np.any(np.hypot(*(b - a).T) <= tol):
        return "repeats a vertex"
    V = len(ring)
    for rows in row_blocks(V, V):
        i = np.arange(rows.start, rows.stop)[:, None]
        j = np.arange(V)[None, :]
        hit = _segments_meet(a[i], b[i], a[j], b[j], tol)
        adjacent = (j == i) | (j == (i + 1) % V) | (i == (j + 1) % V)
        bad = hit & ~adjacent
        if bad.any():
            k, m = np.argwhere(bad)[0]
            return (f"is self-intersecting (edge {rows.start + k} meets edge {m}); a zone must be"
                    f" a simple polygon")
    if abs(ring_area(ring)) <= tol * tol:
        return "has no area (its vertices are collinear)"
    return None


def rings_cross(outer: np.ndarray, inner: np.ndarray, tol: float) -> bool:
    """True when an edge of one ring meets an edge of the other (a hole must lie strictly
    inside its exterior, apart from the other holes)."""
    a, b = outer, np.roll(outer, -1, axis=0)
    c, d = inner, np.roll(inner, -1, axis=0)
    for rows in row_blocks(len(a), len(c)):
        if _segments_meet(a[rows, None], b[rows, None], c[None], d[None], tol).any():
            return True
    return False


def _segments_meet(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray,
                   tol: float) -> np.ndarray:
    """Whether closed segments ab and cd come within ``tol`` of each other (broadcast)."""
    return _segment_segment_distance(a, b - a, c, d - c) <= tol


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z of u × v for vectors on the last axis."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _point_segment_distance2(q: np.ndarray, a: np.ndarray, w: np.ndarray, w2: np.ndarray
                             ) -> np.ndarray:
    """Squared distance from points q to segments a + s·w, s ∈ [0, 1] (broadcast, last axis 2;
    w2 = |w|², with zero-length segments allowed)."""
    r = q - a
    s = np.clip((r[..., 0] * w[..., 0] + r[..., 1] * w[..., 1]) / np.maximum(w2, 1e-300), 0, 1)
    dx = r[..., 0] - s * w[..., 0]
    dy = r[..., 1] - s * w[..., 1]
    return dx * dx + dy * dy


def _segment_segment_distance(p: np.ndarray, v: np.ndarray, a: np.ndarray, w: np.ndarray
                              ) -> np.ndarray:
    """Distance between segments p + t·v and a + s·w (broadcast, last axis 2): zero when they
    meet, else the least of the four endpoint-to-segment distances."""
    v2 = np.einsum("...j,...j->...", v, v)
    w2 = np.einsum("...j,...j->...", w, w)
    d2 = np.minimum.reduce([_point_segment_distance2(p, a, w, w2),
                            _point_segment_distance2(p + v, a, w, w2),
                            _point_segment_distance2(a, p, v, v2),
                            _point_segment_distance2(a + w, p, v, v2)])
    r = a - p
    d1, d2s = _cross(v, r), _cross(v, r + w)  # the edge's ends on either side of the segment
    d3, d4 = _cross(w, -r), _cross(w, -r + v)  # the segment's ends on either side of the edge
    proper = (d1 * d2s < 0) & (d3 * d4 < 0)
    return np.where(proper, 0.0, np.sqrt(d2))




@dataclass(frozen=True, eq=False)
class PolygonZones:
    """Polygonal prisms as padded edge arrays (Z, E, 2), in a frame shifted by ``origin``."""

    edges_a: np.ndarray  # (Z, E, 2) edge starts
    edges_w: np.ndarray  # (Z, E, 2) edge vectors (zero for padding)
    edge_len2: np.ndarray  # (Z, E) |w|²
    normals: np.ndarray  # (Z, E, 2) inward unit normals of the edges (zero for padding)
    offsets: np.ndarray  # (Z, E) n·a per edge, −∞ for padding: depth to the line = n·q − offset
    convex: np.ndarray  # (Z,) bool: a convex ring without holes (the exact linear test)
    floor: np.ndarray  # (Z,), −inf when unlimited
    top: np.ndarray  # (Z,), +inf when unlimited
    circles: RoundZones  # bounding circles (centre, radius) for the pair prefilter
    names: tuple[str, ...]
    vertices: np.ndarray = field(repr=False)  # (V, 2) every ring vertex
    #: (4, E, Z): rows a_x, a_y, w_x, w_y of every edge, gathered per pair as (E, n) arrays
    edge_rows: np.ndarray = field(init=False, repr=False)
    #: the compiled kernels' tables (zone_kernel.pair_depth): (3, Z, E) rows n_x, n_y, offset
    #: of each edge's line; (5, Z, E) a_x, a_y, w_x, w_y, |w|; (3, Z, E) ŵ_x, ŵ_y (the unit
    #: edge vector, x̂ for a zero-length edge), |w|/2; (4, Z) each zone's x_min, x_max,
    #: y_min, y_max
    kernel_lines: np.ndarray = field(init=False, repr=False)
    kernel_edges: np.ndarray = field(init=False, repr=False)
    kernel_frames: np.ndarray = field(init=False, repr=False)
    kernel_box: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Lay the edges out for the pair kernels."""
        rows = np.concatenate([self.edges_a, self.edges_w], axis=2).transpose(2, 1, 0)
        object.__setattr__(self, "edge_rows", np.ascontiguousarray(rows))
        length = np.sqrt(self.edge_len2)
        real = length > 0.0
        unit = np.where(real[..., None], self.edges_w / np.where(real, length, 1.0)[..., None],
                        np.array([1.0, 0.0]))
        a, w = self.edges_a, self.edges_w
        object.__setattr__(self, "kernel_lines", np.stack(
            [self.normals[..., 0], self.normals[..., 1], self.offsets]))
        object.__setattr__(self, "kernel_edges", np.stack(
            [a[..., 0], a[..., 1], w[..., 0], w[..., 1], length]))
        object.__setattr__(self, "kernel_frames", np.stack(
            [unit[..., 0], unit[..., 1], 0.5 * length]))
        # padding edges start at a vertex: the box of all edge starts is the zone's
        object.__setattr__(self, "kernel_box", np.stack(
            [a[..., 0].min(axis=1, initial=np.inf), a[..., 0].max(axis=1, initial=-np.inf),
             a[..., 1].min(axis=1, initial=np.inf), a[..., 1].max(axis=1, initial=-np.inf)]))

    @classmethod
    def of(cls, zones: Sequence[Zone], origin: Sequence[float] = (0.0, 0.0)) -> PolygonZones:
        """Prepare zones (rings in local metres, exteriors counter-clockwise) in the frame
        centred on ``origin`` (x, y[, z]: floors and tops shift by its z)."""
        origin = np.asarray(origin, dtype=float)
        shift = origin[:2]
        lift = float(origin[2]) if len(origin) > 2 else 0.0
        rings = [[np.asarray(r, dtype=float).reshape(-1, 2) - shift
                  for r in (z.polygon, *z.holes)] for z in zones]
        E = max((sum(len(r) for r in rs) for rs in rings), default=1)
        Z = len(zones)
        a, w = np.zeros((Z, E, 2)), np.zeros((Z, E, 2))
        centers, radii = np.zeros((Z, 2)), np.zeros(Z)
        convex = np.zeros(Z, dtype=bool)
        for k, rs in enumerate(rings):
            starts = np.concatenate(rs)
            steps = np.concatenate([np.roll(r, -1, axis=0) - r for r in rs])
            a[k, :len(starts)], w[k, :len(steps)] = starts, steps
            a[k, len(starts):] = starts[0]  # padding: zero-length edges at a vertex
            lo, hi = rs[0].min(axis=0), rs[0].max(axis=0)
            centers[k] = (lo + hi) / 2
            radii[k] = np.sqrt(np.max(np.sum((rs[0] - centers[k]) ** 2, axis=1)))
            turns = _cross(steps[:len(rs[0])], np.roll(steps[:len(rs[0])], -1, axis=0))
            convex[k] = len(rs) == 1 and bool(np.all(turns >= 0.0))
        len2 = np.einsum("zej,zej->ze", w, w)
        length = np.sqrt(len2)
        real = length > 0.0
        normals = np.zeros_like(w)
        normals[..., 0] = np.where(real, -w[..., 1] / np.where(real, length, 1.0), 0.0)
        normals[..., 1] = np.where(real, w[..., 0] / np.where(real, length, 1.0), 0.0)
        offsets = np.where(real, np.einsum("zej,zej->ze", normals, a), -np.inf)
        floor = np.array([-np.inf if z.floor is None else z.floor - lift for z in zones],
                         dtype=float)
        top = np.array([np.inf if z.top is None else z.top - lift for z in zones], dtype=float)
        verts = np.concatenate([r for rs in rings for r in rs]) if Z else np.zeros((0, 2))
        return cls(a, w, len2, normals, offsets, convex, floor, top,
                   RoundZones(centers, radii, 0), tuple(z.name for z in zones), verts)

    def __len__(self) -> int:
        """The number of zones."""
        return len(self.floor)

    @property
    def bounded(self) -> bool:
        """True when some zone has a floor or a top."""
        return bool(np.isfinite(self.floor).any() or np.isfinite(self.top).any())

    def pairs(self, starts: np.ndarray, steps: np.ndarray, reach: float | np.ndarray = 0.0
              ) -> tuple[np.ndarray, np.ndarray]:
        """Candidate (segment, zone) index pairs for segments given as rows (dim, M): the
        segment passes within ``reach`` of the zone's bounding circle and, in 3D, through the
        altitude band widened by ``reach``."""
        seg_parts, zone_parts = [], []
        c = self.circles
        for cols in row_blocks(starts.shape[1], len(self)):
            dist = segment_distance(starts[:2, cols], steps[:2, cols], c.centers, c.weights)
            near = dist <= (c.radii + reach)[:, None]
            if len(starts) == 3:
                z0 = starts[2, cols]
                z1 = z0 + steps[2, cols]
                near &= np.maximum(z0, z1)[None] > (self.floor - reach)[:, None]
                near &= np.minimum(z0, z1)[None] < (self.top + reach)[:, None]
            # flatnonzero + divmod (the same pairs in the same order), not np.nonzero on the
            # 2-D mask: 187 → 31 µs on a (50, 1890) mask
            k, m = np.divmod(np.flatnonzero(near), cols.stop - cols.start)
            seg_parts.append(m + cols.start)
            zone_parts.append(k)
        if not seg_parts:
            return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
        return np.concatenate(seg_parts), np.concatenate(zone_parts)

    def depth(self, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Σ over zones of each segment's penetration depth (M,), segments as rows (dim, M)."""
        if not len(self) or not starts.shape[1]:
            return np.zeros(starts.shape[1])
        from . import zone_kernel  # here, not at the top: numba takes ~0.6 s to import
        return zone_kernel.depth_sum(
            np.ascontiguousarray(starts, dtype=float), np.ascontiguousarray(steps, dtype=float),
            self.convex, self.kernel_lines, self.kernel_edges, self.kernel_frames,
            self.circles.centers, self.circles.radii, self.kernel_box, self.floor, self.top)

    def pair_depth(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Penetration depth of segments p + t·v (n, dim) into zones ``zone`` (n,), and the
        parameter t of the deepest point found (NaN where the depth is 0)."""
        if not len(zone):
            return np.zeros(0), np.zeros(0)
        from . import zone_kernel  # here, not at the top: numba takes ~0.6 s to import
        return zone_kernel.pair_depth(
            np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(v, dtype=float),
            np.asarray(zone, dtype=np.int64), self.convex, self.kernel_lines,
            self.kernel_edges, self.kernel_frames, self.circles.centers, self.floor, self.top)

    def points_depth(self, q: np.ndarray) -> np.ndarray:
        """Depth of points q (n, dim) inside the zones, the largest over zones (0 outside)."""
        zero = np.zeros_like(q)
        seg, zone = self.pairs(q.T, zero.T)
        out = np.zeros(len(q))
        if len(seg):
            np.maximum.at(out, seg, self.pair_depth(q[seg], zero[seg], zone)[0])
        return out

    def pair_distance(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray) -> np.ndarray:
        """Horizontal distance from segments p + t·v (n, ≥ 2) to their zones' boundaries (n,):
        zero when a segment meets an edge; altitude bands are not considered."""
        n = len(zone)
        out = np.empty(n)
        E = self.edges_a.shape[1]
        for rows in row_blocks(n, 4 * E):
            z = zone[rows]
            d = _segment_segment_distance(p[rows, None, :2], v[rows, None, :2],
                                          self.edges_a[z], self.edges_w[z])
            out[rows] = d.min(axis=1)
        return out

    def pair_extent(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """How far each zone reaches to either side of its segment within the segment's slab
        (the strip swept by moving the segment along its left normal n̂ = (−v_y, v_x)/|v|):
        (n_max, n_min) (n,), the largest and smallest n̂-coordinate of the zone's points in
        the slab relative to the segment's line (−inf, +inf: none). Translating the segment by
        n_max·n̂ or n_min·n̂ takes it clear of the zone; zero-length segments get (−inf, +inf)."""
        n = len(zone)
        n_max, n_min = np.full(n, -np.inf), np.full(n, np.inf)
        E = self.edges_a.shape[1]
        for rows in row_blocks(n, 4 * E):
            n_max[rows], n_min[rows] = self._block_extent(p[rows], v[rows], zone[rows])
        return n_max, n_min

    def _block_extent(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """pair_extent for one block, arrays (edges, pairs)."""
        ax, ay, wx, wy = self.edge_rows[:, :, zone]
        length = np.hypot(v[:, 0], v[:, 1])
        real = length > 0.0
        ux, uy = np.where(real, v[:, 0], 1.0) / np.where(real, length, 1.0), \
            np.where(real, v[:, 1], 0.0) / np.where(real, length, 1.0)
        rx, ry = ax - p[:, 0], ay - p[:, 1]
        u_a, n_a = rx * ux + ry * uy, ry * ux - rx * uy  # n̂ = (−u_y, u_x)
        du, dn = wx * ux + wy * uy, wy * ux - wx * uy
        with np.errstate(divide="ignore", invalid="ignore"):
            s0, s1 = -u_a / du, (length - u_a) / du
        across = du == 0.0  # an edge perpendicular to the segment: all or nothing
        inside = (u_a >= 0.0) & (u_a <= length)
        lo = np.where(across, np.where(inside, 0.0, 1.0), np.maximum(np.minimum(s0, s1), 0.0))
        hi = np.where(across, np.where(inside, 1.0, 0.0), np.minimum(np.maximum(s0, s1), 1.0))
        valid = lo <= hi
        n_lo, n_hi = n_a + lo * dn, n_a + hi * dn
        top = np.where(valid, np.maximum(n_lo, n_hi), -np.inf).max(axis=0)
        bottom = np.where(valid, np.minimum(n_lo, n_hi), np.inf).min(axis=0)
        return np.where(real, top, -np.inf), np.where(real, bottom, np.inf)

    def signed_margin(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray) -> np.ndarray:
        """Per pair, the distance to the zone (≥ 0: clear) or minus the penetration depth:
        continuous through contact, for local refinement. In 3D the vertical gap to a bounded
        zone's floor or top counts when it is the larger (both are lower bounds of the gap)."""
        depth = self.pair_depth(p, v, zone)[0]
        gap = self.pair_distance(p, v, zone)
        if p.shape[1] == 3 and self.bounded:
            # over or under the zone: its footprint may be crossed (horizontal gap 0) and the
            # vertical gap is what is left
            over_footprint = self.pair_depth(p[:, :2], v[:, :2], zone)[0] > 0.0
            gap = np.where(over_footprint, 0.0, gap)
            z0, z1 = p[:, 2], p[:, 2] + v[:, 2]
            above = np.minimum(z0, z1) - self.top[zone]
            below = self.floor[zone] - np.maximum(z0, z1)
            gap = np.maximum(gap, np.maximum(above, below))
        return np.where(depth > 0.0, -depth, gap)


def interior_point(rings: Sequence[Ring]) -> tuple[float, float]:
    """A point well inside a polygon (exterior, then holes): the deepest of its centroid and
    the midpoints of the diagonals v_{i−1}v_{i+1} (an ear's diagonal lies inside any simple
    polygon, so some candidate is inside)."""
    ring = np.asarray(rings[0], dtype=float)
    candidates = np.vstack([ring.mean(axis=0), 0.5 * (np.roll(ring, 1, axis=0)
                                                      + np.roll(ring, -1, axis=0))])
    holes = tuple(tuple(map(tuple, np.asarray(h, dtype=float))) for h in rings[1:])
    zone = PolygonZones.of([Zone(tuple(map(tuple, ring)), holes)])
    best = candidates[int(np.argmax(zone.points_depth(candidates)))]
    return float(best[0]), float(best[1])
