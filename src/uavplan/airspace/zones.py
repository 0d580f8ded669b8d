"""Polygonal no-fly zones (prisms floor ≤ z ≤ top over simple polygons with holes) as arrays,
and the exact batch tests the cost, the potential field, the polish and the metrics share.

A segment violates a zone when some part of it lies in the zone's open interior: crossing an
edge, lying wholly inside, or passing through a vertex into the interior; touching the boundary
from outside (a vertex, or running along an edge) is allowed, as touching a disk is. Its
penetration depth is the largest depth of a point of the segment inside the zone (the distance
to the zone's boundary, the floor and top included). Depths, distances and extents are
computed per (segment, zone) pair by compiled kernels (:mod:`.zone_kernel`, one short loop over
the zone's edges per pair):

1. candidate pairs: the segment's bounding box meets the zone's, it passes within the zone's
   bounding circle and, in 3D, through its altitude band (for the other tests: vectorised
   over segments × zones, :meth:`PolygonZones.pairs`);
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

The edges are stored zone after zone (no padding), so memory grows with the total vertex count
however uneven the zones; ring validity (simple rings, holes apart) is checked by a sweep over
the edges' boxes, not over all pairs of edges. A zone of over INDEXED_EDGES edges gets an edge
grid (:class:`ZoneIndex`) through which its depths, distances and extents visit only the cells
a segment's question can reach (the same per-edge arithmetic: the same answers, bit for bit).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import chain

import numpy as np

from .geometry import CHUNK_ELEMENTS, RoundZones, row_blocks, segment_distance
from .types import Ring, Zone


def ring_area(ring: np.ndarray) -> float:
    """Signed area of a ring (V, 2): positive when counter-clockwise (shoelace formula)."""
    x, y = ring[:, 0], ring[:, 1]
    if len(ring) < 2:
        return 0.0
    # x·roll(y, −1) − roll(x, −1)·y without the rolled copies
    return 0.5 * (float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))
                  + float(x[-1] * y[0] - x[0] * y[-1]))


def ring_vertices(rings: Sequence[Sequence[Sequence[float]]]) -> tuple[np.ndarray, np.ndarray]:
    """Every vertex of the rings (each a sequence of (x, y) pairs, as zones hold them) in one
    read-only float array (V, 2), ring after ring, and each ring's vertex count: one
    np.fromiter, not one np.asarray a ring (a national file's 4 296 rings: 65 → 12 ms). Rings
    that are not all pairs of numbers are converted one by one, as
    np.asarray(ring).reshape(-1, 2)."""
    size = np.array([len(r) for r in rings], dtype=np.int64)
    flat = None
    if not any(isinstance(r, np.ndarray) for r in rings):  # (arrays: joined as they are)
        try:
            flat = np.fromiter(chain.from_iterable(chain.from_iterable(rings)), dtype=float)
        except (TypeError, ValueError):
            pass
    if flat is None or len(flat) != 2 * int(size.sum()):  # not all pairs: ring by ring
        arrays = [np.asarray(r, dtype=float).reshape(-1, 2) for r in rings]
        size = np.array([len(r) for r in arrays], dtype=np.int64)
        flat = np.concatenate(arrays) if arrays else np.zeros((0, 2))
    flat = flat.reshape(-1, 2)
    flat.flags.writeable = False  # the rings' views share it: a write would reach the others
    return flat, size


def ring_views(vertices: np.ndarray, size: np.ndarray) -> list[np.ndarray]:
    """The rings of ``vertices`` (V, ...), ring after ring of ``size`` each, as views (slices;
    np.split's cost 4 µs each)."""
    ends = np.cumsum(size)
    return [vertices[a:b] for a, b in zip((ends - size).tolist(), ends.tolist(), strict=True)]


def ring_arrays(rings: Sequence[Sequence[Sequence[float]]]) -> list[np.ndarray]:
    """The rings as float arrays (V, 2): read-only views of ring_vertices' one array."""
    return ring_views(*ring_vertices(rings))


def zone_ring_arrays(zones: Sequence[Zone]) -> list[tuple[np.ndarray, ...]]:
    """Each zone's rings (exterior, then holes) as arrays (V, 2), all zones' converted
    together (ring_arrays)."""
    rings = iter(ring_arrays([r for z in zones for r in (z.polygon, *z.holes)]))
    return [tuple(next(rings) for _ in range(1 + len(z.holes))) for z in zones]


def ring_boxes(vertices: np.ndarray, size: np.ndarray) -> np.ndarray:
    """The box (n, 4) of each ring of ``vertices`` (V, 2), ring after ring of ``size`` (each
    ≥ 1) vertices: x_min, x_max, y_min, y_max, all rings in one pass."""
    if not len(size):
        return np.zeros((0, 4))
    start = np.r_[0, np.cumsum(size)[:-1]]
    return np.column_stack([np.minimum.reduceat(vertices[:, 0], start),
                            np.maximum.reduceat(vertices[:, 0], start),
                            np.minimum.reduceat(vertices[:, 1], start),
                            np.maximum.reduceat(vertices[:, 1], start)])


def oriented(ring: Sequence[Sequence[float]], ccw: bool = True) -> Ring:
    """The ring without a repeated closing vertex, counter-clockwise (or clockwise)."""
    r = np.asarray(ring, dtype=float).reshape(-1, 2)
    if len(r) > 1 and np.array_equal(r[0], r[-1]):
        r = r[:-1]
    if (ring_area(r) > 0) != ccw:
        r = r[::-1]
    return tuple(map(tuple, r.tolist()))


def ring_problem(ring: np.ndarray, tol: float) -> str | None:
    """Why a ring (V, 2) is no simple polygon (too few vertices, no area, repeated vertices,
    crossing or touching edges), or None: the first pair of non-adjacent edges within ``tol``
    of each other, found by a sweep over the edges' boxes (zone_kernel.first_meeting)."""
    return ring_problems([ring], [tol])[0]


def ring_problems(rings: Sequence[np.ndarray], tols: Sequence[float]) -> list[str | None]:
    """ring_problem of each ring (V_i, 2) with its own tolerance: the same checks, the edge
    sweeps of all rings in one kernel call."""
    rings = [np.asarray(ring, dtype=float).reshape(-1, 2) for ring in rings]
    tol = np.asarray(tols, dtype=float).reshape(-1)
    out: list[str | None] = [f"has {len(ring)} vertices (needs at least 3)" if len(ring) < 3
                             else None for ring in rings]
    sweep = [k for k, problem in enumerate(out) if problem is None]
    if not sweep:
        return out
    a = np.concatenate([rings[k] for k in sweep])
    size = np.array([len(rings[k]) for k in sweep], dtype=np.int64)
    first = np.r_[0, np.cumsum(size)[:-1]].astype(np.int64)
    after = np.arange(1, len(a) + 1)
    after[first + size - 1] = first
    b = a[after]
    repeats = np.logical_or.reduceat(np.hypot(*(b - a).T) <= np.repeat(tol[sweep], size), first)
    from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
    meets = np.full((len(sweep), 2), -1, dtype=np.int64)
    if not repeats.all():  # (the sweep of rings without a repeated vertex: no zero edges)
        rows, sizes = np.repeat(~repeats, size), size[~repeats]
        meets[~repeats] = zone_kernel.first_meetings(
            a[rows], b[rows], np.r_[0, np.cumsum(sizes)[:-1]].astype(np.int64), sizes,
            tol[sweep][~repeats])
    for m, k in enumerate(sweep):
        i, j = meets[m]
        if repeats[m]:
            out[k] = "repeats a vertex"
        elif i >= 0:
            out[k] = (f"is self-intersecting (edge {i} meets edge {j}); a zone must be a simple"
                      f" polygon")
        elif abs(ring_area(rings[k])) <= tol[k] * tol[k]:
            out[k] = "has no area (its vertices are collinear)"
    return out


def rings_cross(outer: np.ndarray, inner: np.ndarray, tol: float) -> bool:
    """True when an edge of one ring meets an edge of the other (a hole must lie strictly
    inside its exterior, apart from the other holes)."""
    from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
    a = np.concatenate([outer, inner]).astype(float)
    b = np.concatenate([np.roll(outer, -1, axis=0), np.roll(inner, -1, axis=0)]).astype(float)
    ring = np.repeat(np.arange(2, dtype=np.int64), [len(outer), len(inner)])
    sizes = np.array([len(outer), len(inner)], dtype=np.int64)
    return zone_kernel.first_meeting(a, b, ring, sizes, float(tol), True)[0] >= 0


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z of u × v for vectors on the last axis."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


#: Zones with more edges than this get an edge grid (ZoneIndex) through which the depth,
#: distance and extent kernels find the edges a segment can meet or be nearest to; the
#: kernels of smaller zones scan their edges. Edges longer than LONG_EDGE median lengths are not
#: filed but tested always; at most GRID_SIDE cells a side.
INDEXED_EDGES = 512
LONG_EDGE = 64.0
GRID_SIDE = 1024


def edge_grid(pa: np.ndarray, pb: np.ndarray) -> tuple:
    """The edges pa → pb (E, 2) filed in square cells (about one edge per cell, at most
    GRID_SIDE a side; zone_kernel.edge_grid): (first, members, x0, y0, size, nx, ny, margin,
    long), the edges over LONG_EDGE median lengths (walls, an area's frame) in ``long``."""
    from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
    length = np.linalg.norm(pb - pa, axis=1)
    long = length > LONG_EDGE * float(np.median(length))
    short = np.flatnonzero(~long)
    ends = np.concatenate([pa[short], pb[short]])
    low, high = ends.min(axis=0), ends.max(axis=0)
    margin = 1e-9 * max(1.0, float(np.max(np.abs(ends))))
    span = np.maximum(high - low, margin) + 4 * margin
    size = max(float(np.sqrt(span[0] * span[1] / len(short))), float(span.max()) / GRID_SIDE)
    nx, ny = (int(v) for v in np.minimum(np.ceil(span / size), GRID_SIDE).astype(int))
    x0, y0 = float(low[0] - 2 * margin), float(low[1] - 2 * margin)
    first, members = zone_kernel.edge_grid(np.ascontiguousarray(pa[short]),
                                           np.ascontiguousarray(pb[short]), x0, y0, size, nx,
                                           ny, margin)
    return (first, short[members], x0, y0, size, nx, ny, margin,
            np.flatnonzero(long).astype(np.int64))


@dataclass(frozen=True)
class ZoneIndex:
    """The edge grids of the zones with over INDEXED_EDGES edges, side by side for the
    kernels: grid g's cells are cell_first[grid_i[2, g]:][:nx·ny + 1] into ``members``
    (edge indices of the zone tables), its unfiled long edges longs[long_first[g]:
    long_first[g + 1]]."""

    grid_of: np.ndarray  # (Z,) each zone's grid, −1 for none
    grid_f: np.ndarray  # (5, G) x0, y0, cell size, margin, the longest filed edge's length
    grid_i: np.ndarray  # (3, G) nx, ny, where its cells start in cell_first
    cell_first: np.ndarray
    members: np.ndarray
    long_first: np.ndarray  # (G + 1,)
    longs: np.ndarray

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays in the kernels' order."""
        return (self.grid_of, self.grid_f, self.grid_i, self.cell_first, self.members,
                self.long_first, self.longs)


#: More zones than this are filed in cells (PolygonZones.cells) for the depth sums and the
#: candidate pairs (not tuned on how densely they are packed: see there); the cells are at
#: most CELL_SIDE a side.
CELL_ZONES, CELL_SIDE = 64, 512
#: At most this many cells a zone on average (memory: a few zones far larger than the others
#: would each fill most cells; the cells then grow).
CELL_ENTRIES = 16
#: How many tables of zone tuples PolygonZones.of keeps, each with its tuple (so that an id is
#: not reused while its table is kept).
RECENT_TABLES = 4
_RECENT: OrderedDict[tuple[int, tuple[float, ...]], tuple[tuple[Zone, ...], PolygonZones]] = \
    OrderedDict()
_RECENT_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class PolygonZones:
    """Polygonal prisms as edge tables, zone after zone (zone k's edges are
    first[k]:first[k + 1], rings one after the other), in a frame shifted by ``origin``:
    memory in the total vertex count, however uneven the zones."""

    first: np.ndarray  # (Z + 1,) int64
    edges: np.ndarray  # (5, E) rows a_x, a_y, w_x, w_y, |w|: edge starts, vectors, lengths
    #: (3, E) rows n_x, n_y, offset: the inward unit normal of each edge's line and n·a, so
    #: that the depth of q to the line is n·q − offset (−∞ offset for a zero-length edge)
    lines: np.ndarray
    #: (3, E) rows ŵ_x, ŵ_y, |w|/2: the unit edge vector (x̂ for a zero-length edge) and half
    #: the length, the frame in which the depth kernels measure distances to an edge
    frames: np.ndarray
    box: np.ndarray  # (4, Z) rows x_min, x_max, y_min, y_max of each zone
    convex: np.ndarray  # (Z,) bool: a convex ring without holes (the exact linear test)
    floor: np.ndarray  # (Z,), −inf when unlimited
    top: np.ndarray  # (Z,), +inf when unlimited
    circles: RoundZones  # bounding circles (centre, radius) for the pair prefilter
    names: tuple[str, ...]

    @classmethod
    def of(cls, zones: Sequence[Zone], origin: Sequence[float] = (0.0, 0.0)) -> PolygonZones:
        """Prepare zones (rings in local metres, exteriors counter-clockwise) in the frame
        centred on ``origin`` (x, y[, z]: floors and tops shift by its z). The tables of the
        last RECENT_TABLES tuples of zones are kept (a plan makes the same one for its cost
        model, flown path, report and export: near-1000, 6 makings of 13–26 ms)."""
        if not isinstance(zones, tuple):
            return cls._make(zones, origin)
        key = (id(zones), tuple(np.asarray(origin, dtype=float).tolist()))
        with _RECENT_LOCK:  # (threads of a user's own may share them)
            held = _RECENT.pop(key, None)
            if held is None or held[0] is not zones:
                held = (zones, cls._make(zones, origin))
            _RECENT[key] = held
            while len(_RECENT) > RECENT_TABLES:
                _RECENT.popitem(last=False)
        return held[1]

    @classmethod
    def _make(cls, zones: Sequence[Zone], origin: Sequence[float]) -> PolygonZones:
        """PolygonZones.of, made."""
        origin = np.asarray(origin, dtype=float)
        shift = origin[:2]
        lift = float(origin[2]) if len(origin) > 2 else 0.0
        # every ring's vertices in one array and each vertex's successor in its ring by index
        # (one np.fromiter, no np.asarray and np.roll per ring: near-1000's 979 grown zones,
        # 30 → 13 ms a table, built some ten times a plan)
        flat = [r for z in zones for r in (z.polygon, *z.holes)]
        vertices, size = ring_vertices(flat)  # (array rings, as _covering's: 50 → 11 ms a table)
        a = vertices - shift
        ring_first = np.r_[0, np.cumsum(size)[:-1]].astype(np.int64)
        after = np.arange(1, len(a) + 1)
        after[ring_first + size - 1] = ring_first
        w = a[after] - a
        Z = len(zones)
        rings = np.array([1 + len(z.holes) for z in zones], dtype=np.int64)
        exterior = np.r_[0, np.cumsum(rings)[:-1]].astype(np.int64)  # each zone's first ring
        counts = np.add.reduceat(size, exterior) if Z else np.zeros(0, dtype=np.int64)
        first = np.concatenate([[0], np.cumsum(counts, dtype=np.int64)]).astype(np.int64)
        centers, radii = np.zeros((Z, 2)), np.zeros(Z)
        convex = np.zeros(Z, dtype=bool)
        box = np.zeros((4, Z))
        if Z:  # the exteriors' boxes, bounding circles and convexity, all zones at once
            is_outer = np.zeros(len(flat), dtype=bool)
            is_outer[exterior] = True
            rows = np.repeat(is_outer, size)
            outer = a[rows]
            outer_size = size[exterior]
            start = np.r_[0, np.cumsum(outer_size)[:-1]]
            owner = np.repeat(np.arange(Z), outer_size)
            box[:] = ring_boxes(outer, outer_size).T
            lo, hi = box[[0, 2]].T, box[[1, 3]].T
            centers[:] = (lo + hi) / 2
            radii[:] = np.sqrt(np.maximum.reduceat(np.sum((outer - centers[owner]) ** 2, axis=1),
                                                   start))
            turns = _cross(w, w[after])[rows]
            convex[:] = (rings == 1) & (np.minimum.reduceat(turns, start) >= 0.0)
        length = np.sqrt(np.einsum("ej,ej->e", w, w))
        real = length > 0.0
        safe = np.where(real, length, 1.0)
        nx = np.where(real, -w[:, 1] / safe, 0.0)
        ny = np.where(real, w[:, 0] / safe, 0.0)
        offsets = np.where(real, nx * a[:, 0] + ny * a[:, 1], -np.inf)
        ux = np.where(real, w[:, 0] / safe, 1.0)
        uy = np.where(real, w[:, 1] / safe, 0.0)
        floor = np.array([-np.inf if z.floor is None else z.floor - lift for z in zones],
                         dtype=float)
        top = np.array([np.inf if z.top is None else z.top - lift for z in zones], dtype=float)
        return cls(first, np.stack([a[:, 0], a[:, 1], w[:, 0], w[:, 1], length]),
                   np.stack([nx, ny, offsets]), np.stack([ux, uy, 0.5 * length]), box,
                   convex, floor, top, RoundZones(centers, radii, 0),
                   tuple(z.name for z in zones))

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
        c = self.circles
        if self.cells is not None and starts.shape[1]:  # many zones: candidates from cells
            from . import zone_kernel  # here, not at the top: numba takes tenths of a second
            radius = c.radii + reach
            seg, zone = zone_kernel.circle_pairs(
                np.ascontiguousarray(starts, dtype=float),
                np.ascontiguousarray(steps, dtype=float),
                np.ascontiguousarray(c.centers[:, :2], dtype=float),
                np.asarray(radius, dtype=float), self.floor - reach, self.top + reach,
                max(float(np.max(radius - c.radii)), 0.0), *self.cells)
            # in the order of the blocks below: block by block, zone by zone in each
            block = max(1, CHUNK_ELEMENTS // len(self))
            order = np.lexsort((seg, zone, seg // block))
            return seg[order].astype(np.intp), zone[order].astype(np.intp)
        seg_parts, zone_parts = [], []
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

    @cached_property
    def index(self) -> ZoneIndex | None:
        """The edge grids of the zones with over INDEXED_EDGES edges (None: no such zone)."""
        big = np.flatnonzero(np.diff(self.first) > INDEXED_EDGES)
        if not len(big):
            return None
        grid_of = np.full(len(self), -1, dtype=np.int64)
        grid_f, grid_i, cells, members, longs = [], [], [np.zeros(0, dtype=np.int64)], [], []
        base = member_base = 0
        for g, k in enumerate(big):
            lo, hi = self.first[k], self.first[k + 1]
            a = self.edges[:2, lo:hi].T
            first, member, x0, y0, size, nx, ny, margin, long = edge_grid(
                a, a + self.edges[2:4, lo:hi].T)
            filed = np.delete(self.edges[4, lo:hi], long)
            grid_of[k] = g
            grid_f.append((x0, y0, size, margin, float(filed.max(initial=0.0))))
            grid_i.append((nx, ny, base))
            cells.append(first + member_base)
            members.append(member + lo)
            longs.append(long + lo)
            base += len(first)
            member_base += len(member)
        return ZoneIndex(grid_of, np.array(grid_f, dtype=float).T.copy(),
                         np.array(grid_i, dtype=np.int64).T.copy(),
                         np.concatenate(cells).astype(np.int64),
                         np.concatenate(members).astype(np.int64),
                         np.r_[0, np.cumsum([len(x) for x in longs])].astype(np.int64),
                         np.concatenate(longs).astype(np.int64))

    @cached_property
    def cells(self) -> tuple | None:
        """The zones filed by their bounding circles' boxes (which hold their boxes) in square
        cells of about a zone's size, for zone_kernel's candidate lists: (x0, y0, size, nx,
        ny, first, members), a cell's members ascending; None up to CELL_ZONES zones.
        near-1000's search, cells of 0.5, 1, 2 and 4 zones' sizes: depth sums in 0.13, 0.12,
        0.15, 0.14 CPU s (every zone scanned: 0.21). The cells cost ~0.5 µs a segment: 1 890
        segments among 128–384 zones spread over 400 m took 0.5–1.1 ms (scanned: 0.7–1.9),
        but packed into 100 m, where most zones are candidates anyway, 2.8–7.0 (1.8–6.0)."""
        Z = len(self)
        if Z <= CELL_ZONES:
            return None
        c, r = self.circles.centers[:, :2], self.circles.radii
        box = np.stack([c[:, 0] - r, c[:, 0] + r, c[:, 1] - r, c[:, 1] + r])
        low, high = np.array([box[0].min(), box[2].min()]), np.array([box[1].max(),
                                                                      box[3].max()])
        span = np.maximum(high - low, 1e-9 * max(1.0, float(np.abs(box).max())))
        typical = float(np.median(np.maximum(box[1] - box[0], box[3] - box[2])))
        size = max(typical, float(span.max()) / CELL_SIDE)
        x0, y0 = float(low[0]), float(low[1])
        while True:  # cells twice as wide while zones far larger than most fill too many
            nx, ny = (int(v) for v in np.minimum(np.floor(span / size) + 1, CELL_SIDE))
            col = [np.clip(np.floor((box[j] - x0) / size), 0, nx - 1).astype(np.int64)
                   for j in (0, 1)]
            row = [np.clip(np.floor((box[j] - y0) / size), 0, ny - 1).astype(np.int64)
                   for j in (2, 3)]
            width = col[1] - col[0] + 1
            count = width * (row[1] - row[0] + 1)
            if int(count.sum()) <= CELL_ENTRIES * Z:
                break
            size *= 2.0
        owner = np.repeat(np.arange(Z), count)
        at = np.arange(len(owner)) - np.repeat(np.cumsum(count) - count, count)
        cell = (row[0][owner] + at // width[owner]) * nx + col[0][owner] + at % width[owner]
        order = np.argsort(cell, kind="stable")  # (zones ascending in each cell)
        first = np.r_[0, np.cumsum(np.bincount(cell, minlength=nx * ny))].astype(np.int64)
        return x0, y0, size, nx, ny, first, owner[order].astype(np.int64)

    def depth(self, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """Σ over zones of each segment's penetration depth (M,), segments as rows (dim, M)."""
        if not len(self) or not starts.shape[1]:
            return np.zeros(starts.shape[1])
        from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
        if self.index is not None:  # a segment beside a zone of many edges: through its grid
            return zone_kernel.depth_sum_indexed(
                np.ascontiguousarray(starts, dtype=float),
                np.ascontiguousarray(steps, dtype=float), self.convex, self.first, self.lines,
                self.edges, self.frames, self.circles.centers, self.circles.radii, self.box,
                self.floor, self.top, *self.index.arrays)
        if self.cells is not None:  # many zones: each segment's candidates from its cells
            return zone_kernel.depth_sum_cells(
                np.ascontiguousarray(starts, dtype=float),
                np.ascontiguousarray(steps, dtype=float), self.convex, self.first, self.lines,
                self.edges, self.frames, self.circles.centers, self.circles.radii, self.box,
                self.floor, self.top, *self.cells)
        return zone_kernel.depth_sum(
            np.ascontiguousarray(starts, dtype=float), np.ascontiguousarray(steps, dtype=float),
            self.convex, self.first, self.lines, self.edges, self.frames, self.circles.centers,
            self.circles.radii, self.box, self.floor, self.top)

    def pair_depth(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Penetration depth of segments p + t·v (n, dim) into zones ``zone`` (n,), and the
        parameter t of the deepest point found (NaN where the depth is 0)."""
        if not len(zone):
            return np.zeros(0), np.zeros(0)
        from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
        args = (np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(v, dtype=float),
                np.asarray(zone, dtype=np.int64), self.convex, self.first, self.lines,
                self.edges, self.frames, self.circles.centers, self.floor, self.top)
        if self.index is not None:
            return zone_kernel.pair_depth_indexed(*args, *self.index.arrays)
        return zone_kernel.pair_depth(*args)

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
        from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
        args = (np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(v, dtype=float),
                np.asarray(zone, dtype=np.int64), self.first, self.edges)
        if self.index is not None:  # zones of many edges: through their grids
            return zone_kernel.pair_distance_indexed(*args, *self.index.arrays)
        return zone_kernel.pair_distance(*args)

    def pair_extent(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """How far each zone reaches to either side of its segment within the segment's slab
        (the strip swept by moving the segment along its left normal n̂ = (−v_y, v_x)/|v|):
        (n_max, n_min) (n,), the largest and smallest n̂-coordinate of the zone's points in
        the slab relative to the segment's line (−inf, +inf: none). Translating the segment by
        n_max·n̂ or n_min·n̂ takes it clear of the zone; zero-length segments get (−inf, +inf)."""
        from . import zone_kernel  # here, not at the top: numba takes tenths of a second to import
        args = (np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(v, dtype=float),
                np.asarray(zone, dtype=np.int64), self.first, self.edges)
        if self.index is not None:  # zones of many edges: through their grids
            return zone_kernel.pair_extent_indexed(*args, *self.index.arrays)
        return zone_kernel.pair_extent(*args)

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


#: Rings up to this many vertices take every ear-diagonal candidate in interior_point (V
#: candidates against V edges); larger ones take the midpoints of the inside intervals of
#: SCANLINES horizontal lines (a 99 000-vertex ring took ~30 s a call the first way).
ALL_CANDIDATES = 512
SCANLINES = 16


def interior_point(rings: Sequence[Ring]) -> tuple[float, float]:
    """A point well inside a polygon (exterior, then holes): the deepest of its centroid and
    the midpoints of the diagonals v_{i−1}v_{i+1} (an ear's diagonal lies inside any simple
    polygon, so some candidate is inside); for rings over ALL_CANDIDATES vertices, of the
    midpoints of the intervals where horizontal lines across it lie inside (even-odd)."""
    ring = np.asarray(rings[0], dtype=float)
    holes = tuple(tuple(map(tuple, np.asarray(h, dtype=float))) for h in rings[1:])
    zone = PolygonZones.of([Zone(tuple(map(tuple, ring)), holes)])
    if len(ring) <= ALL_CANDIDATES:
        candidates = np.vstack([ring.mean(axis=0), 0.5 * (np.roll(ring, 1, axis=0)
                                                          + np.roll(ring, -1, axis=0))])
    else:
        candidates = _scanline_midpoints(zone.edges[:4], ring[:, 1].min(), ring[:, 1].max())
    best = candidates[int(np.argmax(zone.points_depth(candidates)))]
    return float(best[0]), float(best[1])


def interior_points(zones: Sequence[Zone]) -> np.ndarray:
    """interior_point of every zone (Z, 2), the zones of at most ALL_CANDIDATES vertices
    scored together in one call of the depth kernel (3 000 zones: 1.2 → 0.1 s), with the
    same candidates and depths, so the same points."""
    out = np.zeros((len(zones), 2))
    small = [k for k, z in enumerate(zones) if len(z.polygon) <= ALL_CANDIDATES]
    for k in sorted(set(range(len(zones))) - set(small)):
        out[k] = interior_point([zones[k].polygon, *zones[k].holes])
    if not small:
        return out
    # every zone small (the usual case): the tuple itself, whose table the cost model shares
    table = PolygonZones.of(zones if len(small) == len(zones) and isinstance(zones, tuple)
                            else [zones[k] for k in small])
    rings = ring_arrays([zones[k].polygon for k in small])
    # each ring's mean, then the midpoints of its vertices' neighbours, all rings' midpoints
    # in one pass (np.roll per ring: near-1000's 979 grown zones, interior_points 98 → 56 ms)
    size = np.array([len(r) for r in rings])
    vertices = np.concatenate(rings)
    at = np.cumsum(size) - size
    before, after = np.arange(-1, len(vertices) - 1), np.arange(1, len(vertices) + 1)
    before[at], after[at + size - 1] = at + size - 1, at
    first = at + np.arange(len(rings))  # where each zone's candidates start
    candidates = np.empty((len(vertices) + len(rings), 2))
    candidates[first] = [r.mean(axis=0) for r in rings]
    rest = np.ones(len(candidates), dtype=bool)
    rest[first] = False
    candidates[rest] = 0.5 * (vertices[before] + vertices[after])
    owner = np.repeat(np.arange(len(small)), size + 1)
    depth = table.pair_depth(candidates, np.zeros_like(candidates), owner)[0]
    best = np.maximum.reduceat(depth, first)
    # the first candidate of each zone reaching its zone's best depth (np.argmax's choice)
    hit = np.flatnonzero(depth == best[owner])
    pick = hit[np.r_[True, owner[hit][1:] != owner[hit][:-1]]]
    out[small] = candidates[pick]
    return out


def _scanline_midpoints(edges: np.ndarray, y_lo: float, y_hi: float) -> np.ndarray:
    """Midpoints (n, 2) of the inside intervals of SCANLINES horizontal lines between y_lo and
    y_hi across the edges (rows a_x, a_y, w_x, w_y): between consecutive crossings, sorted,
    the first of each pair is an entry (even-odd)."""
    ax, ay, wx, wy = edges
    out = []
    for y in y_lo + (np.arange(SCANLINES) + 0.5) / SCANLINES * (y_hi - y_lo):
        straddle = (ay > y) != (ay + wy > y)
        x = np.sort(ax[straddle] + (y - ay[straddle]) * wx[straddle] / wy[straddle])
        mid = 0.5 * (x[0:-1:2] + x[1::2])
        out.append(np.column_stack([mid, np.full(len(mid), y)]))
    return np.concatenate(out)
