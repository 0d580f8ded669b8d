"""Shortest collision-free planar path among disks and polygons: exact, or a valid path and an
upper bound where the exact graph would be too large.

Method (tangent visibility graph). A shortest path among disks and polygons is a taut string:
straight segments that are tangent to the disks they leave and meet or end at polygon
vertices, joined by arcs along the circles. So the graph has these nodes and edges:

* nodes: the "points" -- start, goal and every convex polygon vertex -- and tangent points on the
  circles: the two tangent points from every point to every circle, and the endpoints of the
  (up to) four bitangents of every pair of circles (two outer; two inner when apart);
* segment edges: point-point (only those tangent at their polygon vertices: both neighbours
  of the vertex on one side of the segment's line, else a path bending there could cut the
  corner -- the reduced visibility graph, the same shortest paths), point-to-circle tangents
  and the bitangents, weighted by length,
  kept only if they enter no disk interior (centre-to-segment distance >= radius), cross no
  polygon edge and run through no polygon's interior (tested on every piece between the
  polygon vertices the segment touches);
* arc edges: on each circle, between tangent points adjacent in angle, weighted by
  ``r * angle`` and kept only if the arc crosses neither the angular interval that an
  overlapping disk cuts out of that circle nor a polygon edge.

Dijkstra (scipy.sparse.csgraph) on this graph gives the exact length. Touching a disk or a
polygon edge is allowed (tolerance ``1e-9`` times the scene size); disks contained in another
disk are dropped.

Scaling, without changing the exact answer:

* the ellipse bound. Every point p of a path of length L has |s - p| + |p - g| <= L, and a
  path through a segment p-q is at least min(|s - p| + |p - q| + |q - g|, the same with p and q
  swapped) long. So for a bound B, the disks the ellipse |s - p| + |p - g| <= B does not reach
  and the segments longer than B that way can be left out: if the graph so pruned still has a
  path no longer than B, it is the shortest path of the whole problem (every path as short
  lies in the ellipse, where nothing was left out). B starts just above |s - g| and its excess
  doubles until the pruned graph answers; the rounds' costs form a geometric series;
* spatial indexes: segments are tested only against the disks near them (a grid per radius
  class, walked along each segment one cell at a time; a segment leaves the walk at the first
  disk that blocks it), arcs only against the disks overlapping their circle and the polygon
  edges meeting it.

Above MAX_EXACT_DISKS disks within the ellipse (the exact graph's segments grow as their
square), the restricted graph: bitangents only between neighbouring disks (Delaunay
neighbours, the NEAR_DISKS nearest, overlapping ones), tangents from the points to their
NEAR_POINT_DISKS nearest disks, every edge still tested against every disk and polygon that
could block it. Its path is collision-free and its length an upper bound (``Geodesic.exact``
is False) -- unless the ellipse of that bound holds few enough disks, when one more exact
round with it as B settles the exact answer. Memory stays linear in the number of disks
outside the exact rounds, whose size MAX_EXACT_DISKS bounds.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import Delaunay, QhullError, cKDTree

from ..errors import UserError
from .zones import edge_grid, ring_boxes, ring_vertices

TWO_PI = 2.0 * np.pi
ARC_STEP = np.deg2rad(2.0)
ANGLE_TOL = 1e-9
TINY_WEIGHT = 1e-300  # stands in for zero-length edges, which sparse graphs would drop
#: Most disks the exact graph takes on (its candidate segments grow as their square);
#: beyond, the restricted graph.
MAX_EXACT_DISKS = 1500
#: Most polygon vertices of the tangent graph: its candidate segments are the vertex pairs
#: tangent at both ends (zone_kernel.tangent_pairs, a few per cent of the V² pairs, found in
#: ~3 ns a pair: 0.6 s at 20 000); near-1000's 3 722 buffered corners took 0.55 s in all,
#: big-ring's 14 100 corners 0.8 s. Beyond this no geodesic is formed (``info`` says so, the
#: planner's seed stage and taut flown path are skipped).
MAX_POLYGON_VERTICES = 20_000
#: The tangent pairs are sought in blocks of rows of about this many point pairs, the deadline
#: checked between them (~10 ms a block at ~4 ns a pair).
TANGENT_BLOCK = 2 ** 21
#: Up to this many zone vertices in all, every zone joins the tangent graph at once; beyond,
#: only the zones the paths found enter (round after round, as disks join), so that zones far
#: from the way cost nothing. Both give the exact answer.
EAGER_POLYGON_VERTICES = 1000
#: Zones whose boxes come within this share of a found path's length of one of its segments'
#: boxes join the graph with the zones that path enters (fewer rounds; exact either way).
NEAR_ZONES = 0.003
#: Corners beyond this many times MAX_POLYGON_VERTICES are too many whatever the inside test
#: (corners inside other polygons left out) would leave, which is then skipped: it costs
#: corners × edges (30 s for one zone of 100 000 vertices).
INSIDE_TEST_FACTOR = 4
#: More polygon edges than this: the crossing, interior and inside tests find the edges near
#: a segment or a point through a grid of about one cell per edge (zones.edge_grid), not per
#: polygon's box.
GRID_EDGES = 512
#: Disks within this many median radii of a path the exact graph tried join it with the
#: disks that path enters (fewer rounds; the answer does not depend on it).
NEAR_MARGIN = 1.0
#: The restricted graph: each disk's nearest disks and each point's nearest disks it gets
#: tangents to (besides the Delaunay neighbours and the overlapping disks).
NEAR_DISKS = 8
NEAR_POINT_DISKS = 16
#: Obstacle-by-candidate entries per vectorised block (bounds the temporaries), candidate
#: segments per block, and the walk's switch to a direct test of the segments still walking.
_BLOCK = 4096
_SEGMENTS = 1 << 16
_DIRECT = 1 << 16


class TooManyVertices(UserError):
    """More zone vertices near the way than the tangent graph takes (MAX_POLYGON_VERTICES)."""


class NoShorterPath(UserError):
    """No path within the bound a geodesic was asked for."""


class OutOfTime(UserError):
    """The deadline a geodesic was given passed before it was found."""


def _check(deadline: float | None) -> None:
    """OutOfTime when the deadline (time.perf_counter()) has passed."""
    if deadline is not None and time.perf_counter() > deadline:
        raise OutOfTime("geodesic: out of time")


@dataclass(frozen=True)
class Geodesic:
    """Shortest collision-free path: its length, a finely sampled polyline, and whether the
    length is exact (else an upper bound from the restricted graph; the exact length lies in
    [lower_bound, length])."""

    length: float
    points: np.ndarray  # (M, 2), start first, goal last, arcs sampled at <= 2 degrees
    exact: bool
    lower_bound: float
    #: The polygons (indices into ``polygons``) that were in the final graph: the ones near
    #: the way, a good start for another geodesic among the same polygons (``include``).
    zones: tuple[int, ...] = ()


@dataclass(frozen=True)
class Polygons:
    """Polygonal obstacles as flat arrays: every edge, which polygon it belongs to, and the
    vertices. Polygons are lists of rings (exterior, then holes; the interior is the even-odd
    rule); walls are open polylines with no interior (edges that may not be crossed)."""

    edges_a: np.ndarray  # (E, 2)
    edges_b: np.ndarray  # (E, 2)
    edge_polygon: np.ndarray  # (E,) polygon of each edge; -1 for wall edges
    vertices: np.ndarray  # (V, 2)
    #: (V,) the vertices a taut path can bend at: the obstacle's convex corners (its inside
    #: angle below 180 degrees) and every wall vertex; a path never bends at the others.
    bend: np.ndarray
    #: (V, 2) each ring vertex's neighbours along its ring (NaN at wall vertices): a path
    #: bending at the vertex leaves it along a line with both on one side (tangent_pairs).
    before: np.ndarray
    after: np.ndarray

    @classmethod
    def of(cls, polygons: Sequence[Sequence[ArrayLike]] = (),
           walls: Sequence[ArrayLike] = (), depths: Sequence[Sequence[int]] | None = None
           ) -> Polygons:
        """From polygons (lists of rings (V_i, 2)) and walls (polylines (V_i, 2)); ``depths``:
        per polygon, how many of its rings enclose each ring (default: 0 for the exterior, 1
        for holes), whose parity says on which side the inside lies."""
        # all rings at once, neighbours by index (np.roll per ring cost near-1000's geodesics
        # 0.3 of their 1.0 CPU s over ~500 makings)
        rings, owners, parity = [], [], []
        for k, polygon in enumerate(polygons):
            for j, ring in enumerate(polygon):
                r = np.asarray(ring, dtype=float).reshape(-1, 2)
                if len(r) > 1 and np.array_equal(r[0], r[-1]):
                    r = r[:-1]
                if len(r):
                    rings.append(r)
                    owners.append(k)
                    depth = (0 if j == 0 else 1) if depths is None else depths[k][j]
                    parity.append(depth % 2 == 0)
        wall_rings = [np.asarray(w, dtype=float).reshape(-1, 2) for w in walls]
        if not rings and not wall_rings:
            z = np.zeros((0, 2))
            return cls(z, z, np.zeros(0, dtype=int), z, np.zeros(0, dtype=bool), z, z)
        z2 = np.zeros((0, 2))
        verts = np.concatenate(rings) if rings else z2
        sizes = np.array([len(r) for r in rings], dtype=np.int64)
        first = np.cumsum(sizes) - sizes
        at = np.arange(len(verts))
        ring_of = np.repeat(np.arange(len(rings)), sizes)
        nxt = np.where(at + 1 == (first + sizes)[ring_of], first[ring_of], at + 1)
        prv = np.where(at == first[ring_of], (first + sizes)[ring_of] - 1, at - 1)
        after, before = verts[nxt], verts[prv]
        turn = _cross(verts - before, after - verts)
        cross = verts[:, 0] * after[:, 1] - after[:, 0] * verts[:, 1]
        area = np.add.reduceat(cross, first) if len(rings) else np.zeros(0)
        inside_left = (area > 0) == np.array(parity, dtype=bool)
        bend = np.where(inside_left[ring_of], turn > 0, turn < 0)
        owner = np.repeat(np.array(owners, dtype=int), sizes)
        a, b = [verts], [after]
        for w in wall_rings:
            a.append(w[:-1])
            b.append(w[1:])
        nan = [np.full(w.shape, np.nan) for w in wall_rings]
        return cls(np.concatenate(a), np.concatenate(b),
                   np.concatenate([owner] + [np.full(len(w) - 1, -1) for w in wall_rings]),
                   np.concatenate([verts, *wall_rings]),
                   np.concatenate([bend] + [np.ones(len(w), dtype=bool) for w in wall_rings]),
                   np.concatenate([before, *nan]), np.concatenate([after, *nan]))

    def __len__(self) -> int:
        """The number of edges."""
        return len(self.edges_a)

    @cached_property
    def groups(self) -> tuple[np.ndarray, np.ndarray]:
        """Runs of edges of one owner (a polygon, or the walls): their bounds (G + 1,) and
        boxes (4, G) (x_min, x_max, y_min, y_max, widened by 1e-9 of their size and
        coordinates, beyond rounding) for zone_kernel.segments_clear's prefilter."""
        o = self.edge_polygon
        bounds = np.flatnonzero(np.r_[True, o[1:] != o[:-1], True]) if len(o) else np.zeros(1)
        bounds = bounds.astype(np.int64)
        if len(bounds) < 2:
            return bounds, np.empty((4, 0))
        lo = bounds[:-1]
        a, b = self.edges_a, self.edges_b
        low = np.minimum(np.minimum.reduceat(a, lo), np.minimum.reduceat(b, lo))
        high = np.maximum(np.maximum.reduceat(a, lo), np.maximum.reduceat(b, lo))
        big = np.maximum(np.maximum.reduceat(np.abs(a).max(axis=1), lo),
                         np.maximum.reduceat(np.abs(b).max(axis=1), lo))
        pad = 1e-9 * ((high - low).max(axis=1) + big + 1.0)
        box = np.stack([low[:, 0] - pad, high[:, 0] + pad, low[:, 1] - pad, high[:, 1] + pad])
        return bounds, box

    @cached_property
    def grid(self) -> tuple:
        """The edges filed in square cells for zone_kernel.segments_clear_grid and the other
        grid tests (zones.edge_grid): (first, members, x0, y0, size, nx, ny, margin, long)."""
        return edge_grid(self.edges_a, self.edges_b)

    @property
    def has_interior(self) -> bool:
        """True when some edge belongs to a polygon (walls have no interior)."""
        return bool(np.any(self.edge_polygon >= 0))


def _unit(theta: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 2) at angles theta."""
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _ranges(start: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ranges [start_i, start_i + count_i) flattened: (i, index) of every element."""
    owner = np.repeat(np.arange(len(count)), count)
    offset = np.arange(len(owner)) - np.repeat(np.cumsum(count) - count, count)
    return owner, np.repeat(start, count) + offset


def _validate(start: ArrayLike, goal: ArrayLike, centers: ArrayLike, radii: ArrayLike
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Check shapes and values; return float arrays start (2,), goal (2,), centers, radii."""
    s = np.asarray(start, dtype=float).reshape(-1)
    g = np.asarray(goal, dtype=float).reshape(-1)
    c = np.asarray(centers, dtype=float).reshape(-1, 2) if np.size(centers) else np.zeros((0, 2))
    r = np.asarray(radii, dtype=float).reshape(-1)
    if s.shape != (2,) or g.shape != (2,):
        raise UserError("geodesic: start and goal must be 2D points (x, y)")
    if c.shape[0] != r.shape[0]:
        raise UserError(f"geodesic: {c.shape[0]} disk centres but {r.shape[0]} radii")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(g)) and np.all(np.isfinite(c))):
        raise UserError("geodesic: start, goal and disk centres must be finite")
    if not np.all(np.isfinite(r) & (r > 0)):
        raise UserError("geodesic: disk radii must be positive and finite")
    return s, g, c, r


@dataclass(frozen=True)
class _Cells:
    """One radius class of disks bucketed in square cells of side ``size`` >= 2 ``reach``
    (``reach``: the class's largest radius plus the tolerance). A disk within ``reach`` of a box
    of side at most ``size`` has its centre in the 3 x 3 cells from the box's lower corner
    minus ``reach``."""

    size: float
    reach: float
    origin: np.ndarray  # (2,)
    shape: tuple[int, int]  # cells along x and y
    keys: np.ndarray  # (C,) sorted keys of the occupied cells
    first: np.ndarray  # (C + 1,) where each occupied cell's disks start in members
    members: np.ndarray  # disk indices, grouped by cell

    @classmethod
    def of(cls, c: np.ndarray, members: np.ndarray, size: float, reach: float) -> _Cells:
        """Bucket the disks ``members`` (indices into the centres c)."""
        origin = c[members].min(axis=0)
        ij = np.floor((c[members] - origin) / size).astype(np.int64)
        shape = (int(ij[:, 0].max()) + 1, int(ij[:, 1].max()) + 1)
        key = (ij[:, 0] + 1) * (shape[1] + 2) + ij[:, 1] + 1
        order = np.argsort(key, kind="stable")
        keys, counts = np.unique(key[order], return_counts=True)
        return cls(size, reach, origin, shape, keys, np.r_[0, np.cumsum(counts)], members[order])

    def near(self, corner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(box, disk) pairs: the disks centred in the 3 x 3 cells from each corner (B, 2)."""
        nx, ny = self.shape
        base = np.floor((corner - self.origin) / self.size)
        ix = np.clip(base[:, :1] + np.arange(3), -1, nx).astype(np.int64)
        iy = np.clip(base[:, 1:] + np.arange(3), -1, ny).astype(np.int64)
        key = ((ix[:, :, None] + 1) * (ny + 2) + iy[:, None, :] + 1).reshape(-1)
        pos = np.minimum(np.searchsorted(self.keys, key), len(self.keys) - 1)
        count = np.where(self.keys[pos] == key, self.first[pos + 1] - self.first[pos], 0)
        owner, at = _ranges(self.first[pos], count)
        return owner // 9, self.members[at]


@dataclass(frozen=True)
class _DiskIndex:
    """Disks in radius classes (cell sizes doubling from about twice the typical spacing), so
    that the disks near a segment or a disk are found without testing them all; with the
    pairs of overlapping disks."""

    c: np.ndarray  # (K, 2)
    r: np.ndarray  # (K,)
    tol: float
    level: np.ndarray  # (K,) each disk's class
    classes: tuple[_Cells, ...]
    tree: cKDTree
    overlap: tuple[np.ndarray, np.ndarray, np.ndarray]  # (i, j, centre distance), each once

    @classmethod
    def of(cls, c: np.ndarray, r: np.ndarray, tol: float) -> _DiskIndex:
        """Index the disks (centres c, radii r)."""
        tree = cKDTree(c.reshape(-1, 2))
        none = (np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0))
        if len(r) == 0:
            return cls(c, r, tol, np.zeros(0, dtype=int), (), tree, none)
        extent = float(np.ptp(c, axis=0).max() + 2 * r.max())
        spacing = float(np.median(tree.query(c, k=2)[0][:, 1])) if len(r) > 1 else extent
        base = max(2 * spacing, 2 * (float(r.min()) + tol), extent * 2.0**-20)
        level = np.maximum(np.ceil(np.log2(2 * (r + tol) / base)), 0).astype(int)
        level += 2 * (r + tol) > base * 2.0**level  # against rounding in log2
        used, level = np.unique(level, return_inverse=True)
        classes = tuple(
            _Cells.of(c, members, base * 2.0 ** int(u), float(r[members].max()) + tol)
            for u, members in ((u, np.flatnonzero(level == m)) for m, u in enumerate(used)))
        out = [none]
        for m, cells in enumerate(classes):  # disks of class <= m against class m
            small = np.flatnonzero(level <= m)
            box, j = cells.near(c[small] - (r[small, None] + cells.reach))
            i = small[box]
            d = np.linalg.norm(c[i] - c[j], axis=1)
            keep = (d < r[i] + r[j] + tol) & ((level[i] < m) | (i < j))
            out.append((i[keep], j[keep], d[keep]))
        i, j, d = (np.concatenate(x) for x in zip(*out, strict=True))
        return cls(c, r, tol, level, classes, tree, (i, j, d))

    def entering(self, a: np.ndarray, b: np.ndarray, first: bool = False
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(segment, disk) pairs: segment a-b enters the disk's interior (comes closer than
        r - tol to its centre); with ``first``, at least one pair per blocked segment.

        Each radius class is walked along the segments a cell at a time (with ``first``, a
        segment leaves the walk at the first disk that blocks it); the few still walking after
        a while are tested against the whole class at once.
        """
        found_seg, found_disk = [np.zeros(0, dtype=int)], [np.zeros(0, dtype=int)]
        hit = np.zeros(len(a), dtype=bool)
        ab = b - a
        len2 = np.einsum("ij,ij->i", ab, ab)
        step = 1.0 / np.maximum(np.sqrt(len2), 1e-300)  # parameter per unit length
        for cells in self.classes:
            alive = np.flatnonzero(~hit) if first else np.arange(len(a))
            k = 0
            while len(alive):
                direct = len(alive) * len(cells.members) <= _DIRECT
                if direct:
                    seg = np.repeat(alive, len(cells.members))
                    disk = np.tile(cells.members, len(alive))
                else:
                    t0 = np.minimum(k * cells.size * step[alive], 1.0)[:, None]
                    t1 = np.minimum(t0 + cells.size * step[alive, None], 1.0)
                    p0, p1 = a[alive] + t0 * ab[alive], a[alive] + t1 * ab[alive]
                    box, disk = cells.near(np.minimum(p0, p1) - cells.reach)
                    seg = alive[box]
                enters = self._enters(a[seg], ab[seg], len2[seg], disk)
                found_seg.append(seg[enters])
                found_disk.append(disk[enters])
                hit[seg[enters]] = True
                if direct:
                    break
                k += 1
                alive = alive[(k * cells.size * step[alive] < 1.0) & ~(first & hit[alive])]
        return np.concatenate(found_seg), np.concatenate(found_disk)

    def blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Mask (E,): segments a-b entering some disk's interior."""
        hit = np.zeros(len(a), dtype=bool)
        hit[self.entering(a, b, first=True)[0]] = True
        return hit

    def _enters(self, a: np.ndarray, ab: np.ndarray, len2: np.ndarray, disk: np.ndarray
                ) -> np.ndarray:
        """Mask per (segment, disk) pair: the segment comes closer than r - tol to the centre."""
        c = self.c[disk]
        t = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum(len2, 1e-300), 0.0, 1.0)
        nearest = a + t[:, None] * ab
        return np.linalg.norm(nearest - c, axis=1) < self.r[disk] - self.tol

    def subset(self, keep: np.ndarray) -> _DiskIndex:
        """The index of the disks keep (indices, or a mask (K,))."""
        return _DiskIndex.of(self.c[keep], self.r[keep], self.tol)

    def near(self, points: np.ndarray, margin: float) -> np.ndarray:
        """The disks (sorted indices) that come within margin of some of the points (M, 2)."""
        if len(self.r) == 0 or len(points) == 0:
            return np.zeros(0, dtype=int)
        pairs = cKDTree(points).sparse_distance_matrix(
            self.tree, margin + float(self.r.max()), output_type="ndarray")
        close = pairs["v"] < self.r[pairs["j"]] + margin
        return np.unique(pairs["j"][close])


def _drop_contained(index: _DiskIndex) -> np.ndarray:
    """Mask (K,) of the disks lying in no other disk (of equal disks, the first given), the
    others never shaping the path; nesting pairs are overlapping pairs, from the index."""
    i, j, d = index.overlap
    a, b = np.minimum(i, j), np.maximum(i, j)
    r = index.r
    a_in_b = d + r[a] <= r[b] + index.tol
    b_in_a = d + r[b] <= r[a] + index.tol
    same = a_in_b & b_in_a
    keep = np.ones(len(r), dtype=bool)
    keep[a[a_in_b & ~same]] = False
    keep[b[b_in_a & ~same]] = False
    keep[b[same]] = False
    return keep


def _inside_polygons(p: np.ndarray, polys: Polygons, tol: float) -> np.ndarray:
    """Mask (M,): points inside some polygon (even-odd rule over its rings) and farther than
    tol from that polygon's boundary."""
    if not polys.has_interior or len(p) == 0:
        return np.zeros(len(p), dtype=bool)
    from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
    p = np.ascontiguousarray(p, dtype=float)
    if len(polys) > GRID_EDGES:
        return zone_kernel.inside_polygons_grid(p, polys.edges_a, polys.edges_b,
                                                polys.edge_polygon, float(tol), *polys.grid)
    group, box = polys.groups
    return zone_kernel.inside_polygons(p, polys.edges_a, polys.edges_b, polys.edge_polygon,
                                       group, box, float(tol))


def _polygons_clear(a: np.ndarray, b: np.ndarray, polys: Polygons, tol: float) -> np.ndarray:
    """Mask (E,): segments a-b that cross no polygon edge or wall and run through no polygon
    interior (touching allowed)."""
    if not polys.has_interior:  # walls only (a few edges): no need to import numba
        return ~_crosses_any(a, b, polys.edges_a, polys.edges_b, tol)
    from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    if len(polys) > GRID_EDGES:
        ok = zone_kernel.segments_clear_grid(a, b, polys.edges_a, polys.edges_b, float(tol),
                                             *polys.grid)
    else:
        group, box = polys.groups
        ok = zone_kernel.segments_clear(a, b, polys.edges_a, polys.edges_b, float(tol), group,
                                        box)
    if ok.any():
        ok[ok] = ~_enters_interior(a[ok], b[ok], polys, tol)
    return ok


def _crosses_any(a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray, tol: float
                 ) -> np.ndarray:
    """Mask (S,): segments a-b that properly cross some edge pa-pb, zone_kernel.segments_clear's
    test in arrays (S × E), for the planner's few walls: each segment's ends strictly (beyond
    tol·(|edge| + |segment|)) on opposite sides of the edge's line and vice versa."""
    out = np.zeros(len(a), dtype=bool)
    e = pb - pa
    e_len = np.linalg.norm(e, axis=1)
    step = max(1, _BLOCK * 16 // max(len(pa), 1))
    for s in range(0, len(a), step):
        sa, sb = a[s:s + step], b[s:s + step]
        ab = sb - sa
        d1 = _cross(e[None], sa[:, None] - pa[None])
        d2 = _cross(e[None], sb[:, None] - pa[None])
        d3 = _cross(ab[:, None], pa[None] - sa[:, None])
        d4 = _cross(ab[:, None], pb[None] - sa[:, None])
        scale = tol * (e_len[None] + np.linalg.norm(ab, axis=1)[:, None])
        cross = ((d1 > scale) & (d2 < -scale) | (d1 < -scale) & (d2 > scale)) & (
            (d3 > scale) & (d4 < -scale) | (d3 < -scale) & (d4 > scale))
        out[s:s + step] = cross.any(axis=1)
    return out


def _enters_interior(a: np.ndarray, b: np.ndarray, polys: Polygons, tol: float) -> np.ndarray:
    """Mask (E,): segments, crossing no edge, of which some piece between the polygon vertices
    they touch lies inside a polygon (each such piece is all inside, all outside or on the
    boundary, so its midpoint decides)."""
    from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    if len(polys) > GRID_EDGES:
        return zone_kernel.enters_interior_grid(a, b, polys.edges_a, polys.edges_b,
                                                polys.edge_polygon, float(tol), *polys.grid)
    group, box = polys.groups
    return zone_kernel.enters_interior(a, b, polys.edges_a, polys.edges_b, polys.edge_polygon,
                                       group, box, float(tol))


@dataclass(frozen=True)
class _Ends:
    """One end of each of a set of segments: a point (its index) or a tangent point on a
    circle (its index and angle)."""

    point: np.ndarray  # (E,) point index, -1 on a circle
    circle: np.ndarray  # (E,) circle index, -1 at a point
    angle: np.ndarray  # (E,) angle on the circle, in [0, 2pi); 0 at a point
    xy: np.ndarray  # (E, 2)

    @classmethod
    def at_points(cls, index: np.ndarray, points: np.ndarray) -> _Ends:
        """Ends at the given points."""
        return cls(index, np.full(len(index), -1), np.zeros(len(index)), points[index])

    @classmethod
    def on_circles(cls, circle: np.ndarray, angle: np.ndarray, c: np.ndarray,
                   r: np.ndarray) -> _Ends:
        """Ends on the circles at the angles (any real, reduced to [0, 2pi))."""
        angle = np.mod(angle, TWO_PI)
        return cls(np.full(len(circle), -1), circle, angle,
                   c[circle] + r[circle, None] * _unit(angle))

    def __getitem__(self, mask: np.ndarray) -> _Ends:
        """The ends selected by a mask or index array."""
        return _Ends(self.point[mask], self.circle[mask], self.angle[mask], self.xy[mask])

    @staticmethod
    def concat(parts: Sequence[_Ends]) -> _Ends:
        """All the parts' ends, in order."""
        return _Ends(*(np.concatenate([getattr(p, f) for p in parts]) if parts else
                       np.zeros((0, 2) if f == "xy" else 0, dtype=float if f in ("angle", "xy")
                                else int)
                       for f in ("point", "circle", "angle", "xy")))


@dataclass(frozen=True)
class _Pairs:
    """Candidate segment pairs: point-point (P2, 2), point-circle (PC, 2), circle-circle
    (CC, 2), each row (i, j); circle-circle with i < j."""

    points: np.ndarray
    tangents: np.ndarray
    circles: np.ndarray


def _point_tangent_ends(pairs: np.ndarray, points: np.ndarray, c: np.ndarray, r: np.ndarray
                        ) -> tuple[_Ends, _Ends]:
    """The two tangents from point p to circle k for every pair (p, k)."""
    p, k = pairs[:, 0], pairs[:, 1]
    rel = points[p] - c[k]
    d = np.linalg.norm(rel, axis=-1)
    theta = np.arctan2(rel[:, 1], rel[:, 0])
    alpha = np.arccos(np.clip(r[k] / np.maximum(d, 1e-300), -1.0, 1.0))
    return (_Ends.at_points(np.repeat(p, 2), points),
            _Ends.on_circles(np.repeat(k, 2), np.stack([theta + alpha, theta - alpha], 1).ravel(),
                             c, r))


def _bitangent_ends(pairs: np.ndarray, c: np.ndarray, r: np.ndarray) -> tuple[_Ends, _Ends]:
    """The bitangents of every circle pair (i, j): two outer, two inner when apart."""
    i, j = pairs[:, 0], pairs[:, 1]
    rel = c[j] - c[i]
    d = np.linalg.norm(rel, axis=1)
    theta = np.arctan2(rel[:, 1], rel[:, 0])
    beta = np.arccos(np.clip((r[i] - r[j]) / d, -1.0, 1.0))
    outer = np.concatenate([theta + beta, theta - beta])
    apart = d >= r[i] + r[j]
    gamma = np.arccos(np.clip((r[i] + r[j]) / d, -1.0, 1.0))[apart]
    th = theta[apart]
    inner = np.concatenate([th + gamma, th - gamma])
    ii = np.concatenate([i, i, i[apart], i[apart]])
    jj = np.concatenate([j, j, j[apart], j[apart]])
    return (_Ends.on_circles(ii, np.concatenate([outer, inner]), c, r),
            _Ends.on_circles(jj, np.concatenate([outer, inner + np.pi]), c, r))


def _candidates(pairs: _Pairs, points: np.ndarray, c: np.ndarray, r: np.ndarray
                ) -> Iterator[tuple[_Ends, _Ends]]:
    """The candidate segments of the pairs, in blocks of about _SEGMENTS."""
    for s in range(0, len(pairs.points), _SEGMENTS):
        block = pairs.points[s:s + _SEGMENTS]
        yield _Ends.at_points(block[:, 0], points), _Ends.at_points(block[:, 1], points)
    for s in range(0, len(pairs.tangents), _SEGMENTS // 2):
        yield _point_tangent_ends(pairs.tangents[s:s + _SEGMENTS // 2], points, c, r)
    for s in range(0, len(pairs.circles), _SEGMENTS // 4):
        yield _bitangent_ends(pairs.circles[s:s + _SEGMENTS // 4], c, r)


@dataclass(frozen=True)
class _Turns:
    """Each graph point's ring neighbours (n, 2) (NaN at start, goal and wall vertices), for
    the tangency test of the segments leaving it."""

    before: np.ndarray
    after: np.ndarray

    def pairs(self, points: np.ndarray, tol: float, new: np.ndarray | None = None,
              deadline: float | None = None) -> np.ndarray:
        """The point pairs (P, 2), i < j in row-major order, tangent at both ends (with
        ``new``, a mask (n,): only those with a new end); OutOfTime after ``deadline``, which
        is checked between blocks of rows of about TANGENT_BLOCK pairs (one kernel call over
        big-ring's corners took 0.45 s, past a --time-limit of 0.5)."""
        from . import zone_kernel  # here, not at the top: numba takes tenths of a second
        if new is None:
            new = np.ones(len(points), dtype=bool)
        n = len(points)
        args = (np.ascontiguousarray(points, dtype=float),
                np.ascontiguousarray(self.before, dtype=float),
                np.ascontiguousarray(self.after, dtype=float), float(tol), new)
        work = np.cumsum(np.arange(n - 1, -1, -1))  # pairs up to each row (n − 1 − i a row)
        cuts = np.searchsorted(work, np.arange(TANGENT_BLOCK, int(work[-1]) if n else 0,
                                               TANGENT_BLOCK))
        rows = np.unique(np.r_[0, cuts, n])
        parts = [np.zeros((0, 2), dtype=np.int64)]
        for lo, hi in zip(rows[:-1].tolist(), rows[1:].tolist(), strict=True):
            _check(deadline)
            parts.append(zone_kernel.tangent_pairs(*args, lo, hi))
        return np.concatenate(parts)


@dataclass(frozen=True)
class _Graph:
    """Tangent-graph nodes and edges (segments and arcs) for the search."""

    xy: np.ndarray  # (n, 2) node positions; 0 = start, 1 = goal, then polygon vertices
    circle: np.ndarray  # (n,) circle index of each node, -1 for points
    angle: np.ndarray  # (n,) angle of each node on its circle, in [0, 2pi)
    u: np.ndarray  # (E,) edge endpoints, u < v
    v: np.ndarray
    weight: np.ndarray  # (E,) true edge length
    sweep: np.ndarray  # (E,) signed arc angle from u to v (0 for segments)


def _valid_segments(pairs: _Pairs, points: np.ndarray, c: np.ndarray, r: np.ndarray,
                    index: _DiskIndex, polys: Polygons, tol: float,
                    deadline: float | None = None, turns: _Turns | None = None
                    ) -> tuple[_Ends, _Ends]:
    """The candidate segments of the pairs (circles numbered as in c, r) that enter none of
    the index's disks and no polygon (OutOfTime after ``deadline``, time.perf_counter());
    with ``turns``, the point-to-circle tangents not tangent at their ring vertex are left
    out first (no shortest path uses them; see zone_kernel.tangent_pairs)."""
    us, vs = [], []
    for u, v in _candidates(pairs, points, c, r):
        _check(deadline)
        if turns is not None and len(u.point) and not np.all(u.point < 0):
            from . import zone_kernel  # here, not at the top: numba takes tenths of a second
            at = u.point >= 0
            keep = np.ones(len(at), dtype=bool)
            p = u.point[at]
            keep[at] = zone_kernel.tangent_mask(u.xy[at], v.xy[at], turns.before[p],
                                                turns.after[p], tol)
            u, v = u[keep], v[keep]
        ok = ~index.blocked(u.xy, v.xy)
        if len(polys) and ok.any():
            ok[ok] = _polygons_clear(u.xy[ok], v.xy[ok], polys, tol)
        us.append(u[ok])
        vs.append(v[ok])
    return _Ends.concat(us), _Ends.concat(vs)


def _arc_edges(circle: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, ...]:
    """Arcs between angularly adjacent nodes of each circle: (u, v, ccw length) index arrays."""
    nodes = np.flatnonzero(circle >= 0)
    order = nodes[np.lexsort((angle[nodes], circle[nodes]))]
    circ = circle[order]
    first = np.r_[True, circ[1:] != circ[:-1]]
    group_start = np.maximum.accumulate(np.where(first, np.arange(len(order)), 0))
    last = np.r_[circ[1:] != circ[:-1], True]
    nxt = np.where(last, group_start, np.arange(len(order)) + 1)
    u, v = order, order[nxt]
    sweep = np.mod(angle[v] - angle[u], TWO_PI)
    keep = u != v
    return u[keep], v[keep], sweep[keep]


def _arc_hits(circle: np.ndarray, a: np.ndarray, length: np.ndarray, c: np.ndarray,
              r: np.ndarray, overlap: tuple[np.ndarray, np.ndarray, np.ndarray]
              ) -> tuple[np.ndarray, np.ndarray]:
    """(arc, disk) pairs: the ccw arc [a, a + length] on `circle` passes through the disk, one
    of the overlapping pairs (i, j, centre distance), through the angular interval the disk
    cuts out of the circle."""
    i, j, d = overlap
    i, j, d = np.r_[i, j], np.r_[j, i], np.r_[d, d]
    crossing = (d < r[i] + r[j]) & (d > np.abs(r[i] - r[j]))
    i, j, d = i[crossing], j[crossing], d[crossing]
    rel = c[j] - c[i]
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    cos_a = (r[i] ** 2 + d**2 - r[j] ** 2) / np.maximum(2 * r[i] * d, 1e-300)
    alpha = np.arccos(np.clip(cos_a, -1.0, 1.0))
    order = np.argsort(i, kind="stable")
    start, width, disk = (phi - alpha)[order], 2.0 * alpha[order], j[order]
    first = np.searchsorted(i[order], np.arange(len(r) + 1))
    arc, at = _ranges(first[circle], first[circle + 1] - first[circle])
    s, w = start[at], width[at]
    enters = np.mod(s - a[arc], TWO_PI) < length[arc] - ANGLE_TOL
    # an arc whose start sits on the blocked interval's edge may round to just inside it
    begins_inside = np.mod(a[arc] - s, TWO_PI) < w - ANGLE_TOL
    hit = (w > 0) & (enters | begins_inside)
    return arc[hit], disk[at[hit]]


def _arcs_cross_edges(circle: np.ndarray, a: np.ndarray, length: np.ndarray,
                      c: np.ndarray, r: np.ndarray, polys: Polygons, tol: float) -> np.ndarray:
    """Mask (A,): arcs (on circle, from angle a over length) meeting a polygon edge strictly
    inside the arc; only the edges that reach the circle are tested."""
    pa, e = polys.edges_a, polys.edges_b - polys.edges_a
    ee = np.einsum("ed,ed->e", e, e)
    used, slot = np.unique(circle, return_inverse=True)
    step = max(1, _BLOCK * 16 // len(pa))
    rows, cols = [], []
    for s in range(0, len(used), step):  # (circle, edge) pairs whose edge meets the circle
        f = pa[None] - c[used[s:s + step], None]
        t = np.clip(-np.einsum("ked,ed->ke", f, e) / np.maximum(ee, 1e-300), 0.0, 1.0)
        near = np.linalg.norm(f + t[..., None] * e[None], axis=2)
        far = np.maximum(np.linalg.norm(f, axis=2), np.linalg.norm(f + e[None], axis=2))
        rr = r[used[s:s + step], None]
        k, m = np.nonzero((near <= rr + tol) & (far >= rr - tol))
        rows.append(k + s)
        cols.append(m)
    k, m = np.concatenate(rows), np.concatenate(cols)
    first = np.searchsorted(k, np.arange(len(used) + 1))
    arc, at = _ranges(first[slot], first[slot + 1] - first[slot])
    m = m[at]
    f = pa[m] - c[circle[arc]]
    fe = np.einsum("ad,ad->a", f, e[m])
    ff = np.einsum("ad,ad->a", f, f)
    disc = fe * fe - ee[m] * (ff - r[circle[arc]] ** 2)
    hit = np.zeros(len(a), dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        for sign in (-1.0, 1.0):
            t = (-fe + sign * root) / ee[m]
            valid = (disc > 0) & (t > 0) & (t < 1)
            p = f + t[:, None] * e[m]
            inside = np.mod(np.arctan2(p[:, 1], p[:, 0]) - a[arc], TWO_PI)
            hit[arc[valid & (inside > ANGLE_TOL) & (inside < length[arc] - ANGLE_TOL)]] = True
    return hit


def _build_graph(points: np.ndarray, u: _Ends, v: _Ends, c: np.ndarray, r: np.ndarray,
                 overlap: tuple[np.ndarray, np.ndarray, np.ndarray], polys: Polygons,
                 tol: float) -> _Graph:
    """The tangent graph of the valid segments u-v: their ends as nodes (the points first),
    and the arcs between angularly adjacent nodes that no overlapping disk (the pairs
    ``overlap``) and no polygon edge cuts."""
    n_pts, n_seg = len(points), len(u.xy)
    ends = _Ends.concat([u, v])
    on = ends.circle >= 0
    node = np.where(on, n_pts + np.cumsum(on) - 1, ends.point)
    xy = np.concatenate([points, ends.xy[on]])
    circle = np.concatenate([np.full(n_pts, -1), ends.circle[on]])
    angle = np.concatenate([np.zeros(n_pts), ends.angle[on]])
    su, sv = node[:n_seg], node[n_seg:]
    au, av, alen = _arc_edges(circle, angle)
    ok = np.ones(len(au), dtype=bool)
    ok[_arc_hits(circle[au], angle[au], alen, c, r, overlap)[0]] = False
    if len(polys) and ok.any():
        ok[ok] = ~_arcs_cross_edges(circle[au[ok]], angle[au[ok]], alen[ok], c, r, polys, tol)
    au, av, alen = au[ok], av[ok], alen[ok]
    seg_w = np.linalg.norm(xy[sv] - xy[su], axis=1)
    u_all = np.concatenate([su, au])
    v_all = np.concatenate([sv, av])
    weight = np.concatenate([seg_w, r[circle[au]] * alen])
    sweep = np.concatenate([np.zeros(len(su)), alen])
    flip = u_all > v_all
    return _Graph(xy, circle, angle, np.where(flip, v_all, u_all), np.where(flip, u_all, v_all),
                  weight, np.where(flip, -sweep, sweep))


def _cheapest_edges(graph: _Graph) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique pair keys u*n+v and, per key, the index of its shortest edge."""
    n = len(graph.circle)
    key = graph.u * n + graph.v
    order = np.lexsort((graph.weight, key))
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[order][1:] != key[order][:-1]
    return key[order][first], order[first]


def _sample_arc(center: np.ndarray, radius: float, a0: float, sweep: float) -> np.ndarray:
    """Points along an arc after its start, at most ARC_STEP apart in angle."""
    steps = max(1, int(np.ceil(abs(sweep) / ARC_STEP)))
    theta = a0 + sweep * np.arange(1, steps + 1) / steps
    return center + radius * _unit(theta)


def _polyline(graph: _Graph, nodes: list[int], edges: np.ndarray,
              c: np.ndarray, r: np.ndarray, tol: float) -> np.ndarray:
    """Polyline through the path's nodes, with arcs sampled finely."""
    parts = [graph.xy[nodes[:1]]]
    for a, b, e in zip(nodes[:-1], nodes[1:], edges, strict=True):
        sweep = graph.sweep[e]
        if sweep == 0.0:
            parts.append(graph.xy[[b]])
            continue
        k = graph.circle[a]
        signed = sweep if a == graph.u[e] else -sweep
        pts = _sample_arc(c[k], r[k], graph.angle[a], signed)
        pts[-1] = graph.xy[b]
        parts.append(pts)
    points = np.concatenate(parts)
    keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > tol]
    if not keep[-1] and len(points) > 2:
        keep[np.flatnonzero(keep[:-1])[-1]] = len(np.flatnonzero(keep)) == 1
    keep[-1] = True
    return points[keep]


@dataclass(frozen=True)
class _Path:
    """A path found on a tangent graph: its length, its polyline, and its pieces (segments
    and ccw arcs) for checking it exactly against other disks."""

    length: float
    points: np.ndarray  # (M, 2)
    seg_a: np.ndarray  # (S, 2)
    seg_b: np.ndarray  # (S, 2)
    arc_circle: np.ndarray  # (A,)
    arc_start: np.ndarray  # (A,) ccw start angle
    arc_length: np.ndarray  # (A,) ccw sweep

    def hits(self, index: _DiskIndex) -> np.ndarray:
        """The disks of the index (sorted indices) that the path's segments or arcs enter."""
        _, on_segments = index.entering(self.seg_a, self.seg_b)
        _, on_arcs = _arc_hits(self.arc_circle, self.arc_start, self.arc_length, index.c,
                               index.r, index.overlap)
        return np.unique(np.r_[on_segments, on_arcs])


def _shortest(graph: _Graph, c: np.ndarray, r: np.ndarray, tol: float) -> _Path | None:
    """The shortest path from node 0 (start) to node 1 (goal), or None when there is none."""
    n = len(graph.circle)
    keys, best = _cheapest_edges(graph)
    matrix = csr_matrix((np.maximum(graph.weight[best], TINY_WEIGHT), (keys // n, keys % n)),
                        shape=(n, n))
    dist, pred = dijkstra(matrix, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return None
    nodes = [1]
    while nodes[-1] != 0:
        nodes.append(int(pred[nodes[-1]]))
    nodes.reverse()
    a, b = np.array(nodes[:-1]), np.array(nodes[1:])
    edges = best[np.searchsorted(keys, np.minimum(a, b) * n + np.maximum(a, b))]
    sweep = graph.sweep[edges]
    arc = sweep != 0.0
    ccw_from = np.where(sweep > 0, graph.u[edges], graph.v[edges])[arc]
    return _Path(float(np.sum(graph.weight[edges])), _polyline(graph, nodes, edges, c, r, tol),
                 graph.xy[a[~arc]], graph.xy[b[~arc]], graph.circle[a[arc]],
                 graph.angle[ccw_from], np.abs(sweep[arc]))


@dataclass(frozen=True)
class _Memo:
    """A round's valid point-to-point segments among its polygons, for the next round among
    more: a pair valid then needs testing only against the polygons that joined (``fresh``),
    a pair of its points not valid then is not now (polygons only block), and only pairs
    with a new point are enumerated and take the whole test."""

    points: np.ndarray  # (n, 2) the round's graph points
    keys: np.ndarray  # sorted keys i·n + j of its valid pairs
    polys: Polygons
    fresh: Polygons | None = None  # the polygons added since

    def carried(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The memo's valid pairs among the new points (P, 2) (those whose ends are both
        still points, renumbered), and each new point's index in the memo (−1: new)."""
        n = len(self.points)
        where = {p.tobytes(): i for i, p in enumerate(self.points)}
        at = np.array([where.get(p.tobytes(), -1) for p in points], dtype=np.int64)
        now = np.full(n, -1, dtype=np.int64)
        now[at[at >= 0]] = np.flatnonzero(at >= 0)
        pairs = now[np.stack([self.keys // n, self.keys % n], axis=1)].reshape(-1, 2)
        return pairs[(pairs >= 0).all(axis=1)], at


class _LazyGraph:
    """The exact tangent graph among a growing subset of the disks (and every polygon): its
    valid segments are kept as disks join, tested again only against the newcomers (a disk
    can only block), and the newcomers' own candidate segments are added."""

    def __init__(self, points: np.ndarray, index: _DiskIndex, polys: Polygons, tol: float,
                 turns: _Turns, deadline: float | None = None, memo: _Memo | None = None
                 ) -> None:
        self.points, self.index, self.polys, self.tol = points, index, polys, tol
        self.deadline, self.turns = deadline, turns
        self.chosen = np.zeros(len(index.r), dtype=bool)
        none = np.zeros((0, 2), dtype=int)
        no_disk = index.subset(self.chosen)
        if memo is None:
            self.u, self.v = _valid_segments(_Pairs(turns.pairs(points, tol,
                                                            deadline=deadline), none, none),
                                             points, index.c, index.r, no_disk, polys, tol,
                                             deadline)
        else:  # the memo's valid pairs need testing against the newcomers only
            kept, at = memo.carried(points)
            parts = [_valid_segments(_Pairs(pp, none, none), points, index.c, index.r, no_disk,
                                     against, tol, deadline)
                     for pp, against in ((kept, memo.fresh),
                                         (turns.pairs(points, tol, at < 0, deadline), polys))]
            u, v = (_Ends.concat([part[m] for part in parts]) for m in (0, 1))
            order = np.argsort(u.point * len(points) + v.point, kind="stable")
            self.u, self.v = u[order], v[order]
        #: the point pairs found valid, as keys i·n + j (memo of the next round)
        self.pp_keys = self.u.point * len(points) + self.v.point

    def __len__(self) -> int:
        """The number of disks in the graph."""
        return int(self.chosen.sum())

    def add(self, new: np.ndarray) -> None:
        """Add the disks ``new`` (indices, none in the graph yet)."""
        index = self.index
        ok = ~index.subset(new).blocked(self.u.xy, self.v.xy)
        old = np.flatnonzero(self.chosen)
        self.chosen[new] = True
        i, j = np.triu_indices(len(new), k=1)
        pairs = _Pairs(np.zeros((0, 2), dtype=int),
                       np.stack(np.meshgrid(np.arange(len(self.points)), new, indexing="ij"),
                                axis=-1).reshape(-1, 2),
                       np.concatenate([np.stack(np.meshgrid(new, old, indexing="ij"),
                                                axis=-1).reshape(-1, 2),
                                       np.stack([new[i], new[j]], axis=1)]))
        u, v = _valid_segments(pairs, self.points, index.c, index.r,
                               index.subset(self.chosen), self.polys, self.tol, self.deadline,
                               self.turns)
        self.u, self.v = _Ends.concat([self.u[ok], u]), _Ends.concat([self.v[ok], v])

    def shortest(self) -> _Path | None:
        """The shortest path among the graph's disks, or None when there is none."""
        i, j, d = self.index.overlap
        both = self.chosen[i] & self.chosen[j]
        graph = _build_graph(self.points, self.u, self.v, self.index.c, self.index.r,
                             (i[both], j[both], d[both]), self.polys, self.tol)
        return _shortest(graph, self.index.c, self.index.r, self.tol)


def _neighbour_pairs(points: np.ndarray, index: _DiskIndex, turns: _Turns, tol: float,
                     deadline: float | None = None) -> _Pairs:
    """The restricted graph's pairs: every point pair tangent at both ends, each point with
    its NEAR_POINT_DISKS nearest disks, each disk with its NEAR_DISKS nearest, its Delaunay
    neighbours and the disks overlapping it."""
    c, k = index.c, len(index.r)
    pp = turns.pairs(points, tol, deadline=deadline)
    near = index.tree.query(points, k=min(k, NEAR_POINT_DISKS))[1].reshape(len(points), -1)
    pc = np.stack([np.repeat(np.arange(len(points)), near.shape[1]), near.ravel()], axis=1)
    nbr = index.tree.query(c, k=min(k, NEAR_DISKS + 1))[1].reshape(k, -1)
    i, j, _ = index.overlap
    cc = [np.stack([np.repeat(np.arange(k), nbr.shape[1]), nbr.ravel()], axis=1),
          np.stack([i, j], axis=1)]
    if k >= 3:
        try:
            tri = Delaunay(c).simplices
            cc.append(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]))
        except QhullError:  # all centres on a line: the nearest neighbours suffice
            pass
    cc_all = np.sort(np.concatenate(cc), axis=1)
    cc_all = np.unique(cc_all[cc_all[:, 0] != cc_all[:, 1]], axis=0)
    return _Pairs(pp, pc, cc_all)


def _resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """The polyline's points with more inserted so that none are farther apart than spacing
    (or than a 4096th of its length, whichever is larger)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    spacing = max(spacing, float(seg.sum()) / 4096, 1e-300)
    count = np.maximum(np.ceil(seg / spacing), 1).astype(int)
    owner, at = _ranges(np.zeros(len(seg), dtype=int), count)
    t = (at / count[owner])[:, None]
    return np.concatenate([points[owner] + t * (points[owner + 1] - points[owner]), points[-1:]])


def shortest_path(start: ArrayLike, goal: ArrayLike, centers: ArrayLike, radii: ArrayLike,
                  polygons: Sequence[Sequence[ArrayLike]] = (),
                  walls: Sequence[ArrayLike] = (),
                  area: Sequence[ArrayLike] | None = None,
                  include: Sequence[int] = (), bound: float = np.inf,
                  deadline: float | None = None) -> Geodesic:
    """Shortest path from start to goal that enters no disk interior and no polygon, crosses
    no wall and stays in the area: exact while the disks the exact graph needs are at most
    MAX_EXACT_DISKS, else the restricted graph's (``exact`` False; see the module docstring).

    ``polygons``: each a list of rings (V, 2), the exterior first, then holes; ``walls``: open
    polylines (V, 2) that may be touched but not crossed (they force a homotopy class);
    ``area``: the rings (exterior, then holes) of the region the path must stay in (None: the
    plane). Polygons join the tangent graph as the paths found enter them (all at once up to
    EAGER_POLYGON_VERTICES vertices); the vertices of those that joined count against
    MAX_POLYGON_VERTICES.
    ``include``: polygons to take from the start (a
    previous geodesic's ``zones``); ``bound``: only paths no longer than this are sought
    (vertices outside the ellipse it draws about start and goal are left out), a longer
    answer raises NoShorterPath; ``deadline`` (time.perf_counter()): OutOfTime when it passes.
    """
    _check(deadline)
    s, g, c, r = _validate(start, goal, centers, radii)
    obstacles = _Obstacles.of(polygons, area)
    wall_rings = [np.asarray(w, dtype=float).reshape(-1, 2) for w in walls]
    extent = [s, g, c.ravel(), r, obstacles.vertices.ravel(),
              *(w.ravel() for w in wall_rings)]
    scale = max(1.0, float(np.max(np.abs(np.concatenate(extent)))))
    tol = 1e-9 * scale
    for name, p in (("start", s), ("goal", g)):
        inside = np.linalg.norm(c - p, axis=1) < r - tol
        if np.any(inside):
            k = int(np.flatnonzero(inside)[0])
            raise UserError(f"geodesic: {name} {tuple(p)} lies inside no-fly disk {k} "
                            f"(centre {tuple(c[k])}, radius {r[k]:g})")
        holder = obstacles.holding(p, tol)
        if holder is not None:
            where = "outside the area" if holder == obstacles.area else \
                "inside a no-fly polygon"
            raise UserError(f"geodesic: {name} {tuple(p)} lies {where}")
    kept = _drop_contained(_DiskIndex.of(c, r, tol))
    index = _DiskIndex.of(c[kept], r[kept], tol)
    chosen = np.zeros(len(obstacles), dtype=bool)
    if obstacles.ring_vertices <= EAGER_POLYGON_VERTICES:
        chosen[:obstacles.zones] = True
    else:
        chosen[obstacles.hit(s[None], g[None], (), index, tol)] = True
        chosen[np.asarray(include, dtype=int)] = True
    memo, before = None, np.zeros(len(obstacles), dtype=bool)
    while True:
        _check(deadline)
        picked = np.flatnonzero(chosen)
        polys = Polygons.of([obstacles.rings[k] for k in picked], wall_rings,
                            [obstacles.depths[k] for k in picked])
        if memo is not None:  # the polygons that joined since the memo's round
            fresh = np.flatnonzero(chosen & ~before)
            memo = replace(memo, fresh=Polygons.of([obstacles.rings[k] for k in fresh],
                                                   wall_rings,
                                                   [obstacles.depths[k] for k in fresh]))
        found, exact, lower, memo = _among(s, g, index, polys, tol, bound, deadline, memo)
        before = chosen.copy()
        if found.length > bound + tol:
            raise NoShorterPath(f"geodesic: no path of at most {bound:g}")
        new = obstacles.hit(found.seg_a, found.seg_b, found, index, tol, ~chosen)
        if len(new):  # with them the zones beside the path: fewer rounds, the same answer
            near = obstacles.near(found.seg_a, found.seg_b, NEAR_ZONES * found.length,
                                  ~chosen)
            new = np.union1d(new, near)
        if len(new) == 0:
            zones = tuple(int(k) for k in picked if k < obstacles.zones)
            return Geodesic(found.length, found.points, exact, lower, zones)
        chosen[new] = True


@dataclass(frozen=True)
class _Obstacles:
    """The polygons a geodesic may meet, indexed by their boxes so that the ones a path
    enters are found without testing them all; the area, when there is one, is the last: the
    polygon "a frame far out with the area's rings as holes" (even-odd: holes of the area are
    inside it again)."""

    rings: tuple[tuple[np.ndarray, ...], ...]
    depths: tuple[tuple[int, ...], ...]  # per polygon, how many rings enclose each ring
    counts: np.ndarray  # (Z,) vertices of each (the area's frame included)
    boxes: np.ndarray  # (Z, 4) x_min, x_max, y_min, y_max
    zones: int  # how many are zones (the area, if any, follows)
    vertices: np.ndarray  # (V, 2) the zones' vertices (the scale of the tolerance)

    @property
    def area(self) -> int | None:
        """The area's index, or None."""
        return self.zones if len(self.rings) > self.zones else None

    @property
    def ring_vertices(self) -> int:
        """The zones' vertices."""
        return int(self.counts[:self.zones].sum())

    def __len__(self) -> int:
        return len(self.rings)

    @classmethod
    def of(cls, polygons: Sequence[Sequence[ArrayLike]], area: Sequence[ArrayLike] | None
           ) -> _Obstacles:
        """The zones' rings (closing vertices dropped) and the area's frame polygon."""
        opened = iter(_open_rings([ring for rs in polygons for ring in rs]))
        rings = [tuple(next(opened) for _ in rs) for rs in polygons]
        zones = len(rings)
        own = [ring for rs in rings for ring in rs]
        if area is not None:
            area_rings = tuple(_open_ring(ring) for ring in area)
            lo, hi = area_rings[0].min(axis=0), area_rings[0].max(axis=0)
            pad = float(np.max(hi - lo)) + 1.0
            frame = np.array([[lo[0] - pad, lo[1] - pad], [hi[0] + pad, lo[1] - pad],
                              [hi[0] + pad, hi[1] + pad], [lo[0] - pad, hi[1] + pad]])
            rings.append((frame, *area_rings))
        counts = np.array([sum(len(x) for x in rs) for rs in rings], dtype=int)
        depths = [(0,) + (1,) * (len(rs) - 1) for rs in rings]
        if area is not None:  # the frame, the area's exterior in it, the holes in that
            depths[-1] = (0, 1) + (2,) * (len(rings[-1]) - 2)
        # the exteriors' boxes in one pass, not four reductions a ring (with _open_rings: a
        # national file's obstacles 141 → 16–24 ms)
        boxes = ring_boxes(np.concatenate([rs[0] for rs in rings]) if rings else np.zeros((0, 2)),
                           np.array([len(rs[0]) for rs in rings], dtype=np.int64))
        vertices = np.concatenate(own) if own else np.zeros((0, 2))
        return cls(tuple(rings), tuple(depths), counts, boxes, zones, vertices)

    @cached_property
    def _alone(self) -> dict[int, Polygons]:
        """The polygons made so far by ``alone``."""
        return {}

    def alone(self, k: int) -> Polygons:
        """Polygon k as Polygons of its own, made once: ``hit`` tests the same polygons round
        after round (near-1000: 2 034 makings of 220 polygons took 0.8 of the 13.7 s)."""
        if k not in self._alone:
            self._alone[k] = Polygons.of([self.rings[k]], (), [self.depths[k]])
        return self._alone[k]

    def holding(self, p: np.ndarray, tol: float) -> int | None:
        """The first polygon whose inside (beyond tol) holds the point p (2,), or None."""
        b = self.boxes
        near = np.flatnonzero((b[:, 0] <= p[0] + tol) & (b[:, 1] >= p[0] - tol)
                              & (b[:, 2] <= p[1] + tol) & (b[:, 3] >= p[1] - tol))
        for k in near:
            if _inside_polygons(p[None], self.alone(int(k)), tol)[0]:
                return int(k)
        return None

    def near(self, a: np.ndarray, b: np.ndarray, margin: float, among: np.ndarray
             ) -> np.ndarray:
        """The polygons of ``among`` (a mask) whose boxes' circumscribed circles come within
        margin of some segment a-b."""
        candidates = np.flatnonzero(among)
        box = self.boxes[candidates]
        centre = np.column_stack([box[:, 0] + box[:, 1], box[:, 2] + box[:, 3]]) / 2
        radius = np.hypot(box[:, 1] - box[:, 0], box[:, 3] - box[:, 2]) / 2
        ab = b - a
        t = np.einsum("zsd,sd->zs", centre[:, None] - a[None], ab) / np.maximum(
            np.einsum("sd,sd->s", ab, ab), 1e-300)
        foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
        gap = np.min(np.linalg.norm(foot - centre[:, None], axis=2), axis=1) - radius
        return candidates[gap <= margin]

    def hit(self, a: np.ndarray, b: np.ndarray, path: _Path | Sequence, index: _DiskIndex,
            tol: float, among: np.ndarray | None = None) -> np.ndarray:
        """The polygons (indices; of ``among``, a mask, when given) that the segments a-b
        (S, 2) or the path's arcs enter or cross."""
        if among is None:
            among = np.ones(len(self), dtype=bool)
        lo, hi = np.minimum(a, b) - tol, np.maximum(a, b) + tol
        arcs = isinstance(path, _Path) and len(path.arc_circle) > 0
        if arcs:
            k = path.arc_circle
            lo = np.concatenate([lo, index.c[k] - index.r[k, None] - tol])
            hi = np.concatenate([hi, index.c[k] + index.r[k, None] + tol])
        candidates = np.flatnonzero(among)
        box = self.boxes[candidates]
        meets = ((lo[:, None, 0] <= box[None, :, 1]) & (hi[:, None, 0] >= box[None, :, 0])
                 & (lo[:, None, 1] <= box[None, :, 3]) & (hi[:, None, 1] >= box[None, :, 2]))
        # the segments against all the polygons their boxes meet in one kernel call (a call
        # per polygon cost near-1000's two geodesics 0.3 of their 1.1 CPU s)
        near = candidates[np.flatnonzero(meets[:len(a)].any(axis=0))]
        out = [np.zeros(0, dtype=int)]
        if len(near):
            from . import zone_kernel  # here, not at the top: numba takes tenths of a second
            together = Polygons.of([self.rings[k] for k in near], (),
                                   [self.depths[k] for k in near])
            group, group_box = together.groups
            entered = zone_kernel.polygons_entered(
                np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float),
                together.edges_a, together.edges_b, group, group_box, float(tol))
            out.append(near[together.edge_polygon[group[:-1]][entered]])
        for m in np.flatnonzero(meets[len(a):].any(axis=0)):  # the arcs, polygon by polygon
            arc = np.flatnonzero(meets[len(a):, m])
            if np.any(_arcs_cross_edges(path.arc_circle[arc], path.arc_start[arc],
                                        path.arc_length[arc], index.c, index.r,
                                        self.alone(int(candidates[m])), tol)):
                out.append(candidates[m:m + 1])
        return np.unique(np.concatenate(out))


def _open_ring(ring: ArrayLike) -> np.ndarray:
    """A ring (V, 2) without a repeated closing vertex."""
    r = np.asarray(ring, dtype=float).reshape(-1, 2)
    return r[:-1] if len(r) > 1 and np.array_equal(r[0], r[-1]) else r


def _open_rings(rings: Sequence[ArrayLike]) -> list[np.ndarray]:
    """_open_ring of each ring; rings given as tuples of pairs (the zones') converted together
    (zones.ring_arrays), not one np.asarray each."""
    if not rings or not all(isinstance(r, tuple) and r and isinstance(r[0], tuple)
                            for r in rings):
        return [_open_ring(ring) for ring in rings]
    flat, size = ring_vertices(rings)  # type: ignore[arg-type]
    first = np.r_[0, np.cumsum(size)[:-1]]
    last = first + size - 1
    closed = (size > 1) & np.all(flat[first] == flat[last], axis=1)
    ends = (last + 1 - closed).tolist()
    return [flat[a:b] for a, b in zip(first.tolist(), ends, strict=True)]


def _among(s: np.ndarray, g: np.ndarray, index: _DiskIndex, polys: Polygons, tol: float,
           bound: float = np.inf, deadline: float | None = None, memo: _Memo | None = None
           ) -> tuple[_Path, bool, float, _Memo]:
    """The shortest path among the disks of the index and the polygons (and walls) polys
    (of those no longer than bound: the vertices beyond its ellipse left out): the path,
    whether it is exact, a lower bound of its length, and the memo of its point segments
    (``memo``: an earlier round's, among fewer polygons)."""
    # a path bends only at a convex corner of an obstacle, and never at one inside another
    at = np.flatnonzero(polys.bend)
    verts = polys.vertices[at]
    if np.isfinite(bound):
        reach = np.linalg.norm(verts - s, axis=1) + np.linalg.norm(verts - g, axis=1)
        at = at[reach <= bound + tol]
        verts = polys.vertices[at]
    if len(verts) <= INSIDE_TEST_FACTOR * MAX_POLYGON_VERTICES:  # else too many anyway
        at = at[~_inside_polygons(verts, polys, tol)]
        verts = polys.vertices[at]
    if len(verts) > MAX_POLYGON_VERTICES:
        raise TooManyVertices(f"geodesic: {len(verts)} polygon vertices near the way, over"
                              f" the tangent graph's limit of {MAX_POLYGON_VERTICES}")
    # vertices inside a disk never shape the path; the disks holding them join the graph
    # from the start, else the path could not wrap around a vertex it would need
    holding = np.zeros(0, dtype=int)
    if len(verts):
        inside, disk = index.entering(verts, verts)
        holding = np.unique(disk)
        at = np.delete(at, inside)
        verts = polys.vertices[at]
    points = np.concatenate([[s, g], verts])
    free = np.full((2, 2), np.nan)
    turns = _Turns(np.concatenate([free, polys.before[at]]),
                   np.concatenate([free, polys.after[at]]))
    margin = NEAR_MARGIN * float(np.median(index.r)) if len(index.r) else 0.0
    graph = _LazyGraph(points, index, polys, tol, turns, deadline, memo)
    memo = _Memo(points, graph.pp_keys, polys)
    new = np.union1d(holding, index.near(_resample(points[:2], margin), margin))
    lower = float(np.linalg.norm(g - s))
    while len(graph) + len(new) <= MAX_EXACT_DISKS:
        graph.add(new)
        found = graph.shortest()
        if found is None:
            raise UserError("geodesic: no collision-free path from start to goal "
                            "(one of them is enclosed by no-fly zones)")
        new = np.setdiff1d(found.hits(index), np.flatnonzero(graph.chosen))
        if len(new) == 0:
            return found, True, found.length, memo
        lower = found.length
        new = np.union1d(new, index.near(_resample(found.points, margin), margin))
        new = new[~graph.chosen[new]]
    # the restricted graph, with the exact graph's segments that no other disk blocks
    ok = ~index.blocked(graph.u.xy, graph.v.xy)
    u, v = _valid_segments(_neighbour_pairs(points, index, turns, tol, deadline), points, index.c,
                           index.r, index, polys, tol, deadline, turns)
    u, v = _Ends.concat([graph.u[ok], u]), _Ends.concat([graph.v[ok], v])
    found = _shortest(_build_graph(points, u, v, index.c, index.r, index.overlap, polys, tol),
                      index.c, index.r, tol)
    if found is None:
        raise UserError(f"geodesic: no collision-free path from start to goal found on the "
                        f"restricted tangent graph ({len(index.r)} disks, more than"
                        f" {MAX_EXACT_DISKS} near the way)")
    return found, False, lower, memo


def shortest_length(start: ArrayLike, goal: ArrayLike, centers: ArrayLike, radii: ArrayLike,
                    polygons: Sequence[Sequence[ArrayLike]] = ()) -> float:
    """Length of the shortest collision-free path (see shortest_path)."""
    return shortest_path(start, goal, centers, radii, polygons).length
