"""Polygonal no-fly zones (prisms floor ≤ z ≤ top over simple polygons with holes) as arrays,
and the exact batch tests the cost, the potential field, the polish and the metrics share.

A segment violates a zone when some part of it lies in the zone's open interior: crossing an
edge, lying wholly inside, or passing through a vertex into the interior; touching the boundary
from outside (a vertex, or running along an edge) is allowed, as touching a disk is. Its
penetration depth is the largest depth of a point of the segment inside the zone (the distance
to the zone's boundary, the floor and top included). Everything is vectorised over (segment,
zone) pairs × edges:

1. candidate pairs: the segment passes within a zone's bounding circle (one matrix product for
   all pairs, the round-zone kernel of :mod:`.geometry`) and, in 3D, through its altitude band;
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

#: Slack on an edge's parameter s ∈ [0, 1] when collecting events: a crossing through a vertex
#: is found on both edges that meet there, whatever the rounding (extra events are harmless).
EVENT_SLACK = 1e-9
#: An event of the general kernel is a clean crossing, decided by its direction alone, when it
#: lies this far (in the edge's parameter s) from the edge's ends, the sine of its angle is at
#: least CLEAN_SINE and the pieces on either side are at least CLEAN_GAP (in t) and
#: CLEAN_LENGTH (metres) long; other pairs take the even-odd test at every piece. Far wider
#: than the rounding: only the pairs within them pay for it (none of the ~1 960 pairs of the
#: benchmark's concave row).
CLEAN_S, CLEAN_SINE, CLEAN_GAP, CLEAN_LENGTH = 1e-6, 1e-4, 1e-9, 1e-6
#: (pair × edge) elements per block of the pair kernels.
PAIR_BLOCK = 2 ** 17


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


#: Most steps of the walk along a convex zone's depth envelope (each passes one breakpoint;
#: a chord meets at most E + 2 lines, and in practice 1–3 steps reach the top).
MAX_WALK = 64
#: Most Newton steps of the convex kernel before the walk takes over: 2 settle nearly every
#: row; with 3, 46 of the 944 pairs of the 3D convex benchmark row ended in the walk, with 4,
#: one (the time the same within the noise).
NEWTON_STEPS = 4
#: Added to α to keep a line out of the other kind's envelope in the Newton steps.
BIG, HALF_BIG = 1e300, 5e299
#: Convex depths up to this (the cost's feasibility tolerance) are confirmed by the clipping
#: test, which gives an exact 0 where the segment only touches the zone.
SMALL_DEPTH = 1e-9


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
    #: (3, E, Z): rows n_x, n_y, offset of every edge's line (the convex kernel's gather)
    line_rows: np.ndarray = field(init=False, repr=False)
    edge_len: np.ndarray = field(init=False, repr=False)  # (Z · E,) |w|, flat
    #: (5, E, Z): rows a_x, a_y, ŵ_x, ŵ_y (the unit edge vector, x̂ for a zero-length edge)
    #: and |w|/2 of every edge, the frame in which _inside_depth measures distances
    frame_rows: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Lay the edges out for the pair kernels (edges first, zones last)."""
        rows = np.concatenate([self.edges_a, self.edges_w], axis=2).transpose(2, 1, 0)
        object.__setattr__(self, "edge_rows", np.ascontiguousarray(rows))
        # rows n_x, n_y, offset (3, E, Z): one gather per block in the convex kernel
        lines = np.concatenate([self.normals, self.offsets[..., None]], axis=2)
        object.__setattr__(self, "line_rows", np.ascontiguousarray(lines.transpose(2, 1, 0)))
        object.__setattr__(self, "edge_len", np.sqrt(self.edge_len2).ravel())
        length = np.sqrt(self.edge_len2)
        real = length > 0.0
        unit = np.where(real[..., None], self.edges_w / np.where(real, length, 1.0)[..., None],
                        np.array([1.0, 0.0]))
        frame = np.concatenate([self.edges_a, unit, 0.5 * length[..., None]], axis=2)
        object.__setattr__(self, "frame_rows", np.ascontiguousarray(frame.transpose(2, 1, 0)))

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
        M = starts.shape[1]
        out = np.zeros(M)
        if not len(self) or not M:
            return out
        seg, zone = self.pairs(starts, steps)
        if len(seg):
            # bincount, not np.add.at: 3.3 → 2.7 µs (negligible; kept for brevity)
            depth = self.pair_depth(starts[:, seg].T, steps[:, seg].T, zone)[0]
            out = np.bincount(seg, depth, minlength=M)
        return out

    def pair_depth(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Penetration depth of segments p + t·v (n, dim) into zones ``zone`` (n,), and the
        parameter t of the deepest point found (NaN where the depth is 0)."""
        n = len(zone)
        depth, t = np.zeros(n), np.full(n, np.nan)
        convex = self.convex[zone]
        E = self.edges_a.shape[1]
        # blocks of (E, n) arrays (fewer, longer operations: the convex kernel on the 1958
        # pairs of the 50×20 convex row ~1050 → ~950 µs; the general kernel, whose largest
        # arrays are now (E, n) too, on the 1943 pairs of the concave row 2.49 → 2.21 ms, 3D
        # 1.05 → 0.82 ms, one block instead of three; it hands _pieces_depth, whose arrays
        # are (E, 4n), blocks of its own)
        for mask, kernel, width in ((convex, self._convex_depth, E),
                                    (~convex, self._general_depth, E)):
            index = np.flatnonzero(mask)
            for rows in row_blocks(len(index), width):
                i = index[rows]
                depth[i], t[i] = kernel(p[i], v[i], zone[i])
        return depth, t

    def _lines(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """The depth to each boundary line of a convex prism as α + β·t along each segment:
        α, β of shape (E [+ 2 for the floor and top in 3D], n), lines as rows (reductions over
        the first axis run 3–4× faster than over a short last one)."""
        # np.take, not line_rows[:, :, zone]: fancy indexing leaves the (E, n) result in pair-major
        # memory, where every reduction over the edges is slow (min over the edges of a
        # (20, 1958) block: 90 → 7 µs)
        nx, ny, off = np.take(self.line_rows, zone, axis=2)  # each (E, n), C order
        alpha = nx * p[:, 0]
        alpha += ny * p[:, 1]
        alpha -= off
        beta = nx * v[:, 0]
        beta += ny * v[:, 1]
        if p.shape[1] == 3:
            z0, vz = p[:, 2], v[:, 2]
            alpha = np.vstack([alpha, z0 - self.floor[zone], self.top[zone] - z0])
            beta = np.vstack([beta, vz, -vz])
        return alpha, beta

    def _convex_depth(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Exact depth into convex prisms: the maximum over t ∈ [0, 1] of the envelope
        g(t) = min_l(α_l + β_l·t), a concave piecewise-linear function.

        g = min(g₊, g₋) with g₊ the least of the lines with β ≥ 0 (non-decreasing; the padding
        lines, +∞, among them) and g₋ of the falling ones (decreasing); the maximum is where
        they cross (or at an end). Newton steps on g₊ − g₋: from t, the crossing of the two
        lines active at t, kept inside the bracket of the crossing found so far (else
        bisection). A row stops when g₊(t) = g₋(t) to rounding (1e-14 relative; the maximum
        exceeds g(t) by at most |g₊(t) − g₋(t)|, as g₊ rises and g₋ falls), or at an end
        towards which g rises; 2 steps settle nearly every row, and rows still moving after
        NEWTON_STEPS finish with the exact walk. Envelopes within SMALL_DEPTH of 0 are
        decided by clipping and the walk (exact zeros where a segment only touches)."""
        n = len(zone)
        alpha, beta = self._lines(p, v, zone)
        # the non-falling and the falling lines apart: α plus BIG where a line is of the other
        # kind (no np.where, no argmin: on a (20, 1958) block argmin takes 79 µs, min 7 µs)
        big_f = (beta < 0.0) * BIG
        a_r = alpha + big_f  # the non-falling lines (β ≥ 0, padding +∞ among them)
        big_f -= BIG
        a_f = alpha - big_f  # the falling ones
        # start where the chord passes closest to the zone's centre (the top for round zones)
        c = self.circles.centers[zone]
        vv = v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]
        t = ((c[:, 0] - p[:, 0]) * v[:, 0] + (c[:, 1] - p[:, 1]) * v[:, 1]) / np.maximum(vv, 1e-300)
        np.clip(t, 0.0, 1.0, out=t)
        best = np.empty(n)  # the envelope at the final t
        # the working rows: `rows` (indices into the block), their lines, bracket and t
        # (the bracket starts beyond the ends, so that an end is a valid step)
        rows, lo, hi, tt = np.arange(n), np.full(n, -1.0), np.full(n, 2.0), t.copy()
        ar, af, be = a_r, a_f, beta
        for _ in range(NEWTON_STEPS):
            slope = be * tt
            gr, gf = ar + slope, af + slope  # the lines at t, each kind apart
            vr, vf = gr.min(axis=0), gf.min(axis=0)
            best[rows] = np.minimum(vr, vf)
            # the bracket: g₊ < g₋ at t puts the crossing to its right
            right, left = vr < vf, vr > vf
            lo, hi = np.where(right, tt, lo), np.where(left, tt, hi)
            # done at the crossing (to rounding: the maximum exceeds g(t) by at most
            # |g₊ − g₋|), or at an end with g rising towards it; checked before the slopes
            # (their argmax) are needed; with the few-settled case below, the kernel on the
            # 1958 pairs of the 50×20 convex row: ~1450 → ~950 µs
            done = (np.abs(vr - vf) <= 1e-14 * (1.0 + np.abs(best[rows]))) \
                | (right & (tt == 1.0)) | (left & (tt == 0.0))
            if done.all():
                rows = rows[:0]
                break
            settled = None
            if 4 * np.count_nonzero(done) > len(done):  # most rows settled: go on with the rest
                keep = ~done
                rows, lo, hi, tt, vr, vf = (x[keep] for x in (rows, lo, hi, tt, vr, vf))
                ar, af, be, gr, gf = (x[:, keep] for x in (ar, af, be, gr, gf))
            elif done.any():  # a few: cheaper to step them too and keep their t
                settled = done
            # Newton: the slopes of the active lines (the first of tied ones)
            cols = np.arange(len(rows))
            b_i = be[(gr <= vr).argmax(axis=0), cols]
            b_j = be[(gf <= vf).argmax(axis=0), cols]
            with np.errstate(divide="ignore", invalid="ignore"):
                new = tt + (vf - vr) / (b_i - b_j)  # the two active lines cross
            # no falling line: g rises, its maximum is at 1; no other line: at 0
            new = np.where(vf < HALF_BIG, np.where(vr < HALF_BIG, new, 0.0), 1.0)
            np.clip(new, 0.0, 1.0, out=new)
            # kept inside the bracket, else bisection
            step = np.where((new > lo) & (new < hi), new,
                            0.5 * (np.maximum(lo, 0.0) + np.minimum(hi, 1.0)))
            tt = step if settled is None else np.where(settled, tt, step)
            t[rows] = tt
        if len(rows):  # rare: finish with the walk from the last t
            t[rows], best[rows] = self._walk(alpha[:, rows], beta[:, rows], t[rows],
                                             np.zeros(len(rows)), np.ones(len(rows)))
        depth = np.maximum(best, 0.0)
        # rounding-level envelopes (either sign): clipping and the walk decide, as before,
        # whether the segment enters at all (touching a vertex from outside leaves ±1e-15
        # here, and must give 0)
        small = np.flatnonzero(np.abs(best) <= SMALL_DEPTH)
        if len(small):
            depth[small], t[small] = self._clip_walk(alpha[:, small], beta[:, small], p[small],
                                                     v[small], zone[small])
        return depth, np.where(depth > 0.0, t, np.nan)

    def _clip_walk(self, alpha: np.ndarray, beta: np.ndarray, p: np.ndarray, v: np.ndarray,
                   zone: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The depth by clipping (Cyrus–Beck: the interval where all lines are positive) and
        walking the envelope up from the chord's point nearest the zone's centre: slower than
        the Newton steps, kept for the rounding-level depths, where it gives an exact 0 when
        the segment only touches the zone (e.g. at a vertex)."""
        n = len(zone)
        with np.errstate(divide="ignore", invalid="ignore"):
            root = -alpha / beta  # where each line's depth crosses zero
        low = np.where(beta > 0.0, root, -np.inf).max(axis=0, initial=0.0)
        high = np.where(beta < 0.0, root, np.inf).min(axis=0, initial=1.0)
        flat_ok = ~((beta == 0.0) & (alpha <= 0.0)).any(axis=0)
        enters = flat_ok & (low < high)
        depth, t_out = np.zeros(n), np.full(n, np.nan)
        if not enters.any():
            return depth, t_out
        a, b = low[enters], high[enters]
        c = self.circles.centers[zone[enters]]
        pe, ve = p[enters, :2], v[enters, :2]
        vv = np.einsum("nj,nj->n", ve, ve)
        t = np.clip(np.einsum("nj,nj->n", c - pe, ve) / np.maximum(vv, 1e-300), a, b)
        t, top = self._walk(alpha[:, enters], beta[:, enters], t, a, b)
        depth[enters] = np.maximum(top, 0.0)
        t_out[enters] = t
        return depth, t_out

    @staticmethod
    def _walk(alpha: np.ndarray, beta: np.ndarray, t: np.ndarray, a: np.ndarray,
              b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Walk the envelope min_l(α_l + β_l·t) (lines as rows (L, n)) up from t to its
        maximum on [a, b]: the final t and the envelope there."""
        t = t.copy()
        top = np.empty(len(t))  # the envelope at the final t
        todo = np.arange(len(t))
        for _ in range(MAX_WALK):  # each step: the rows still moving
            new, top[todo] = _walk_step(alpha[:, todo], beta[:, todo], t[todo], a[todo], b[todo])
            moving = new != t[todo]
            t[todo] = new
            todo = todo[moving]
            if not len(todo):
                break
        else:  # never reached: each step passes a breakpoint and there are at most L of them
            top[todo] = (alpha[:, todo] + beta[:, todo] * t[todo]).min(axis=0)
        return t, top

    def _general_depth(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Depth into any zone (module doc, item 3), arrays laid out (edges, pairs). The events
        are kept as a list (one entry per segment-edge hit, 2–3 per hitting pair), not as a
        padded (K, n) table, and the even-odd rule runs once per pair, at the midpoint of its
        first piece: where every event of the pair is a clean crossing of one edge (away from
        the edge's ends, not grazing, no tiny piece on either side) the parity flips at each
        event, which is the even-odd rule at every later piece's midpoint wherever that test
        is exact (the midpoint off the boundary by more than rounding); the other pairs (an
        event near a vertex, a grazing crossing, a tiny piece) go to :meth:`_pieces_depth`,
        which tests every piece."""
        n = len(zone)
        E = self.edges_a.shape[1]
        lo, hi = self._band(p, v, zone)
        ax, ay, wx, wy = np.take(self.edge_rows, zone, axis=2)  # each (E, n), C order
        px, py, vx, vy = p[:, 0], p[:, 1], v[:, 0], v[:, 1]
        rx, ry = ax - px, ay - py
        denom = vx * wy - vy * wx  # v × w
        # s = (r × v) / (v × w) without the np.where guard: where v × w = 0 it is ±∞ or NaN,
        # which fail both comparisons (the same hits, the same bits elsewhere)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (rx * vy - ry * vx) / denom
        near = s >= -EVENT_SLACK
        near &= s <= 1 + EVENT_SLACK
        # t only where the edge meets the segment's line: the same division, on ~4 of 20 edges
        cand = np.flatnonzero(near)
        d_c = denom.ravel()[cand]
        t_c = (rx.ravel()[cand] * wy.ravel()[cand] - ry.ravel()[cand] * wx.ravel()[cand]) / d_c
        edge_c, pair_c = np.divmod(cand, n)
        speed = np.hypot(vx, vy)
        keep = (t_c > lo[pair_c]) & (t_c < hi[pair_c])
        sel = np.flatnonzero(keep)
        # events by pair, then along it: one sort on 2·pair + t (t ∈ (0, 1): pairs never mix),
        # not np.lexsort (130 → 19 µs on 1 600 events); keys round at ~1e-12, so events that
        # close swap or tie, which leaves a gap < CLEAN_GAP, and their pair goes to the
        # even-odd kernel, which sorts its own
        sel = sel[np.argsort(2.0 * pair_c[sel] + t_c[sel])]
        pe, te, de, se = pair_c[sel], t_c[sel], d_c[sel], s[edge_c[sel], pair_c[sel]]
        flat_e = zone[pe] * E + edge_c[sel]
        sine = np.abs(de) / np.maximum(speed[pe] * self.edge_len[flat_e], 1e-300)
        h = len(pe)
        first = np.ones(h, dtype=bool)
        first[1:] = pe[1:] != pe[:-1]
        last = np.ones(h, dtype=bool)
        last[:-1] = first[1:]
        before, after = _shifted(te, first, lo[pe], last, hi[pe])  # the knots either side
        # clean: away from the edge's ends, not grazing, the pieces either side not tiny
        gap = np.minimum(te - before, after - te)
        dirty = (se < CLEAN_S) | (se > 1 - CLEAN_S) | (sine < CLEAN_SINE)
        dirty |= (gap < CLEAN_GAP) | (gap * speed[pe] < CLEAN_LENGTH)
        bad = np.zeros(n, dtype=bool)
        bad[pe[dirty]] = True
        # the even-odd rule at each pair's first piece [lo, first event or hi], by a ray from
        # it back along the segment's line: the parity of the edges that meet the line at
        # t ≤ lo (computed above, no other test). Exact where each such crossing is clean
        # (away from the edge's ends, not grazing); elsewhere, and for zero-length segments
        # (no line), the even-odd test at the piece's midpoint as _pieces_depth runs it.
        # General kernel on the 1 943 pairs of the 50×20 concave row (none of them unsure):
        # 2.05–2.14 → 1.87–1.95 ms, 3D (913 pairs) 0.78 → 0.73 ms
        back = t_c <= lo[pair_c]
        pb, eb = pair_c[back], edge_c[back]
        odd = np.bincount(pb, minlength=n) % 2 == 1
        s_b = s[eb, pb]
        sine_b = np.abs(d_c[back]) / np.maximum(speed[pb] * self.edge_len[zone[pb] * E + eb],
                                                1e-300)
        unsure = np.zeros(n, dtype=bool)
        unsure[pb[(s_b < CLEAN_S) | (s_b > 1 - CLEAN_S) | (sine_b < CLEAN_SINE)]] = True
        unsure |= speed == 0.0
        test = np.flatnonzero(unsure)
        if len(test):
            t1 = hi[test]
            at = np.searchsorted(pe, test)  # each tested pair's first event, if any
            has = at < h
            has[has] = pe[at[has]] == test[has]
            t1[has] = te[at[has]]
            mid = 0.5 * (lo[test] + t1)
            odd[test] = _inside_rows(px[test] + mid * vx[test], py[test] + mid * vy[test],
                                     *np.take(self.edge_rows, zone[test], axis=2))
        odd &= hi > lo  # never in the band: no piece
        # pairs without events: wholly inside or wholly outside, that test decides
        hits = np.zeros(n, dtype=bool)
        hits[pe] = True
        lone = np.flatnonzero(odd & ~hits)
        # clean pairs' inside pieces, in order along each pair: the parity flips at each event
        # (k-th event of its pair: the piece after it is inside iff the first piece's parity
        # differs from k's), and the first piece itself when inside
        rank = np.arange(h) - np.maximum.accumulate(np.where(first, np.arange(h), 0))
        odd_e = odd[pe]
        ok = ~bad[pe]
        after_in = ok & (odd_e == (rank % 2 == 1))
        before_in = ok & first & odd_e
        piece = np.flatnonzero(after_in | before_in)
        fwd = after_in[piece]
        a0 = np.where(fwd, te[piece], before[piece])
        a1 = np.where(fwd, after[piece], te[piece])
        prev_sine, next_sine = _shifted(sine, first, np.inf, last, np.inf)
        s0 = np.where(fwd, sine[piece], prev_sine[piece])
        s1 = np.where(fwd, next_sine[piece], sine[piece])
        inf = np.full(len(lone), np.inf)
        depth, t_out = self._inside_depth(
            p, v, zone, np.concatenate([lone, pe[piece]]),
            np.concatenate([lo[lone], a0]), np.concatenate([hi[lone], a1]),
            np.concatenate([inf, s0]), np.concatenate([inf, s1]), n)
        rest = np.flatnonzero(bad)
        for rows in row_blocks(len(rest), 4 * E):
            i = rest[rows]
            depth[i], t_out[i] = self._pieces_depth(p[i], v[i], zone[i])
        return depth, t_out

    def _pieces_depth(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """_general_depth for the pairs whose parity it cannot carry from piece to piece (an
        event near an edge's end or grazing, a tiny piece): the events sorted per pair, the
        even-odd rule at every piece's midpoint, then the depth at a few points of each
        inside piece (:meth:`_inside_depth`)."""
        n = len(zone)
        lo, hi = self._band(p, v, zone)
        ax, ay, wx, wy = np.take(self.edge_rows, zone, axis=2)  # each (E, n), C order
        w2 = np.take(self.edge_len2.T, zone, axis=1)
        px, py, vx, vy = p[:, 0], p[:, 1], v[:, 0], v[:, 1]
        rx, ry = ax - px, ay - py
        denom = vx * wy - vy * wx  # v × w
        valid = denom != 0.0
        safe = np.where(valid, denom, 1.0)
        t = (rx * wy - ry * wx) / safe
        s = (rx * vy - ry * vx) / safe
        hit = valid & (s >= -EVENT_SLACK) & (s <= 1 + EVENT_SLACK) & (t > lo) & (t < hi)
        events = np.where(hit, t, np.inf)
        sine = np.abs(denom) / np.maximum(np.hypot(vx, vy) * np.sqrt(w2), 1e-300)
        K = int(np.count_nonzero(hit, axis=0).max()) if n else 0
        order = np.argsort(events, axis=0)[:K]
        ev = np.take_along_axis(events, order, axis=0)
        sv = np.take_along_axis(np.where(hit, sine, np.inf), order, axis=0)
        # knots: lo, the events in order, then hi (pieces of zero length at the end)
        knots = np.vstack([lo, np.minimum(ev, hi), hi])  # (K + 2, n)
        sines = np.vstack([np.full(n, np.inf), sv, np.full(n, np.inf)])
        t0, t1 = knots[:-1], knots[1:]  # (K + 1, n) pieces
        mid = 0.5 * (t0 + t1)
        # the even-odd rule at every piece of positive length at once, not piece by piece:
        # with the candidates below batched in the same change, the general kernel on the
        # 50×20 concave row: 7.0 → 5.2 ms per call
        ki, pi = np.nonzero(t1 > t0)
        x, y = px[pi] + mid[ki, pi] * vx[pi], py[pi] + mid[ki, pi] * vy[pi]
        # gathered from the zone tables (small, in cache), not from the block's (E, n) arrays
        inside = _inside_rows(x, y, *np.take(self.edge_rows, zone[pi], axis=2))
        ki, pi = ki[inside], pi[inside]
        s0, s1 = sines[ki, pi], sines[ki + 1, pi]
        a0, a1 = t0[ki, pi], t1[ki, pi]
        return self._inside_depth(p, v, zone, pi, a0, a1, s0, s1, n)

    def _inside_depth(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray, pi: np.ndarray,
                      a0: np.ndarray, a1: np.ndarray, s0: np.ndarray, s1: np.ndarray, n: int
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The depth (n,) and its parameter t (NaN where 0) of pairs from their inside pieces
        [a0, a1] of pairs pi (m,), the sines of the entry and exit edges s0, s1 (∞: the piece
        starts or ends with the segment or the band); a pair's pieces in order along it (the
        first of the deepest candidates of a piece wins, the last of the deepest pieces)."""
        depth, t_out = np.zeros(n), np.full(n, np.nan)
        if len(pi) == 0:
            return depth, t_out
        with np.errstate(invalid="ignore"):
            share = s1 / (s0 + s1)  # no entry nor exit edge (both infinite): the midpoint
        share = np.where(np.isfinite(share), share, 0.5)
        span = a1 - a0
        px, py, vx, vy = p[:, 0], p[:, 1], v[:, 0], v[:, 1]
        # candidates: the midpoint, the bisector point and the quarter points of each piece,
        # all four against the edges gathered once, not once per candidate (see the even-odd
        # comment above for the gain); the first of the deepest wins, as one by one
        tc = np.empty((4, len(pi)))  # row by row, not a stacked (4, m) product: the same bits
        for c, frac in enumerate((0.5, share, 0.25, 0.75)):
            np.add(a0, frac * span, out=tc[c])
        # the distance from a point q to an edge in the edge's frame (a, ŵ): with u = (q − a)·ŵ
        # − |w|/2 along it (from its midpoint) and ν = (q − a) × ŵ across it, d² = ν² +
        # max(|u| − |w|/2, 0)² (zero-length edges: ŵ = x̂, the distance to a). On a piece,
        # q = q0 + f·(span·v) with q0 its start, so u = U0 + f·U1 and ν = V0 + f·V1: after 15
        # operations per (edge, piece) each candidate takes 10, not the 16 of the clamped
        # projection (s = clip((q − a)·w/|w|², 0, 1), then |q − a − s·w|²), and three of the
        # four (f = 0.5, 0.25, 0.75) multiply by a scalar, not by a row broadcast over the
        # edges (~3× slower per operation): the general kernel on the 50×20 concave row's
        # 1 943 pairs 2.13 → 2.05 ms against the same formula in t (eight broadcast products;
        # that against the clamped projection: 3.24 → 3.10 ms in blocks of 819); the depth's
        # bits change by rounding only
        ax, ay, ux, uy, half = np.take(self.frame_rows, zone[pi], axis=2)  # each (E, m)
        vpx, vpy = vx[pi], vy[pi]
        np.subtract(px[pi] + a0 * vpx, ax, out=ax)
        np.subtract(py[pi] + a0 * vpy, ay, out=ay)  # q0 − a
        u0 = ax * ux
        u0 += ay * uy
        u0 -= half
        v0 = ax * uy
        v0 -= ay * ux
        svx, svy = span * vpx, span * vpy
        u1 = ux * svx
        u1 += uy * svy  # (span·v)·ŵ
        v1 = uy * svx
        v1 -= ux * svy  # (span·v) × ŵ
        d2 = np.empty((4, len(pi)))
        u, nu = ax, ay  # buffers
        for c, frac in enumerate((0.5, share, 0.25, 0.75)):
            np.multiply(u1, frac, out=u)
            u += u0
            np.abs(u, out=u)
            u -= half
            np.maximum(u, 0.0, out=u)
            u *= u
            np.multiply(v1, frac, out=nu)
            nu += v0
            nu *= nu
            u += nu
            np.min(u, axis=0, out=d2[c])
        d = np.sqrt(d2)  # (4, m)
        if p.shape[1] == 3:  # the prism: also the distance to its floor and top
            z = p[pi, 2] + tc * v[pi, 2]
            d = np.minimum(d, np.minimum(z - self.floor[zone[pi]], self.top[zone[pi]] - z))
        # the first of the deepest candidates: three comparisons, not argmax over the short
        # first axis of (4, m) (the same choice)
        best_depth, best_t = d[0].copy(), tc[0].copy()
        for c in range(1, 4):
            deeper = d[c] > best_depth
            np.copyto(best_depth, d[c], where=deeper)
            np.copyto(best_t, tc[c], where=deeper)
        np.maximum(best_depth, 0.0, out=best_depth)
        # each pair's deepest piece, the last of equals (a pair's pieces come in order along
        # it): np.maximum.at, then the winners assigned in order, not a stable argsort of all
        # pieces (the same result; 14 → 4 µs on 800 pieces)
        np.maximum.at(depth, pi, best_depth)
        win = np.flatnonzero((best_depth == depth[pi]) & (best_depth > 0.0))
        t_out[pi[win]] = best_t[win]
        return depth, t_out

    def _band(self, p: np.ndarray, v: np.ndarray, zone: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """The parameter interval [lo, hi] of each segment within its zone's open altitude
        band (lo ≥ hi: never inside it); [0, 1] in 2D."""
        n = len(zone)
        if p.shape[1] == 2:
            return np.zeros(n), np.ones(n)
        z0, vz = p[:, 2], v[:, 2]
        floor, top = self.floor[zone], self.top[zone]
        flat = vz == 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = (floor - z0) / np.where(flat, 1.0, vz)
            t_top = (top - z0) / np.where(flat, 1.0, vz)
        lo = np.maximum(np.minimum(t_floor, t_top), 0.0)
        hi = np.minimum(np.maximum(t_floor, t_top), 1.0)
        in_band = (z0 > floor) & (z0 < top)
        lo = np.where(flat, np.where(in_band, 0.0, 1.0), lo)
        hi = np.where(flat, np.where(in_band, 1.0, 0.0), hi)
        return lo, hi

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


def _walk_step(alpha: np.ndarray, beta: np.ndarray, t: np.ndarray, a: np.ndarray,
               b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step up the concave envelope min_l(α_l + β_l·t) on [a, b] (lines as rows (L, n)):
    to the next breakpoint in the direction the envelope rises, its one-sided slopes taken from
    the lines active at t. Returns the new t and the envelope's value at the old t; rows at the
    top keep their t."""
    value = alpha + beta * t
    low = value.min(axis=0)
    active = value <= low + np.maximum(np.abs(low), 1.0) * 1e-12
    right = np.where(active, beta, np.inf).min(axis=0)  # right derivative
    left = np.where(active, beta, -np.inf).max(axis=0)  # left derivative
    go_right = (right > 0.0) & (t < b)
    go_left = (left < 0.0) & (t > a) & ~go_right
    moving = np.flatnonzero(go_right | go_left)
    new = t.copy()
    if len(moving):  # only the rows that move look for the next breakpoint
        up = go_right[moving]
        slope = np.where(up, right[moving], left[moving])
        bm, tm = beta[:, moving], t[moving]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = tm + (value[:, moving] - low[moving]) / (slope - bm)  # meets the active line
        ahead = np.where(up, (bm < slope) & (cross > tm), (bm > slope) & (cross < tm))
        nxt_r = np.where(ahead, cross, np.inf).min(axis=0)
        nxt_l = np.where(ahead, cross, -np.inf).max(axis=0)
        new[moving] = np.where(up, np.minimum(nxt_r, b[moving]), np.maximum(nxt_l, a[moving]))
    return new, low


def _shifted(x: np.ndarray, first: np.ndarray, before: np.ndarray | float, last: np.ndarray,
             after: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Each element's predecessor and successor in x (h,) within its run (``before`` at a
    run's first element, ``after`` at its last): slices and np.where, not np.roll (≈ 3× faster
    on 1 600 elements)."""
    prev, succ = np.empty_like(x), np.empty_like(x)
    prev[1:], succ[:-1] = x[:-1], x[1:]
    if len(x):
        prev[0], succ[-1] = 0.0, 0.0
    return np.where(first, before, prev), np.where(last, after, succ)


def _inside_rows(x: np.ndarray, y: np.ndarray, ax: np.ndarray, ay: np.ndarray, wx: np.ndarray,
                 wy: np.ndarray) -> np.ndarray:
    """Even-odd rule for points (x, y) (n,) against their zones' edges (E, n) each. A point on
    an edge may count either way, which does not matter here: piece midpoints lie on no edge
    unless the piece runs along one (then its depth is zero anyway)."""
    straddle = (ay > y) != (ay + wy > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = ax + (y - ay) * wx / wy
    return np.count_nonzero(straddle & (xs > x), axis=0) % 2 == 1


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
