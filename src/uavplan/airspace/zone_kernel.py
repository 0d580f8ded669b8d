"""The compiled (numba) kernels of :mod:`.zones` and of the geodesic's polygon tests: the
penetration depth of (segment, zone) pairs and the fused prefilter + depth sum the cost
evaluates, segment-to-boundary distances and extents, the sweep that finds meeting edges of a
ring, and the geodesic's crossing and inside tests with a per-polygon box prefilter.

Each pair is a short scalar loop over its zone's edges (zones stored edge after edge, zone k's
edges first[k]:first[k + 1]), so compiled code does in one pass what the NumPy version did in a
dozen passes over (edges, pairs) blocks and their gathers, with the same arithmetic
(bit-identical depths, distances and extents on 120 000 random pairs): on bench/throughput.py's
50 × 20-vertex rows the cost evaluation ran 1.8× (convex) and 2.5× (concave) as fast, side by
side. The algorithms are those of the :mod:`.zones` module doc. Imported lazily (numba takes
~0.6 s to import); compiled on first use (~15 s for all of them) and cached next to this file.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Slack on an edge's parameter s ∈ [0, 1] when collecting events: a crossing through a vertex
#: is found on both edges that meet there, whatever the rounding (extra events are harmless).
EVENT_SLACK = 1e-9
#: An event of the general kernel is a clean crossing, decided by its direction alone, when it
#: lies this far (in the edge's parameter s) from the edge's ends, the sine of its angle is at
#: least CLEAN_SINE and the pieces on either side are at least CLEAN_GAP (in t) and
#: CLEAN_LENGTH (metres) long; other pairs take the even-odd test at every piece. Far wider
#: than the rounding: only the pairs within them pay for it.
CLEAN_S, CLEAN_SINE, CLEAN_GAP, CLEAN_LENGTH = 1e-6, 1e-4, 1e-9, 1e-6
#: Convex depths up to this (the cost's feasibility tolerance) are confirmed by the clipping
#: test, which gives an exact 0 where the segment only touches the zone.
SMALL_DEPTH = 1e-9
#: Most Newton steps of the convex kernel before the walk takes over (2 settle nearly every
#: segment), and most steps of the walk (each passes one breakpoint of the envelope; a chord
#: meets at most E + 2 lines).
NEWTON_STEPS, MAX_WALK = 4, 64


@njit(cache=True)
def _walk(alpha: np.ndarray, beta: np.ndarray, count: int, t: float, a: float, b: float
          ) -> tuple[float, float]:
    """Walk the concave envelope min_l(α_l + β_l·t) (l < count) up from t to its maximum on
    [a, b], one breakpoint per step, in the direction its one-sided slope (from the lines
    active at t, to 1e-12 relative) rises: the final t and the envelope there."""
    low = math.inf
    for _ in range(MAX_WALK):
        low = math.inf
        for k in range(count):
            low = min(low, alpha[k] + beta[k] * t)
        tol = max(abs(low), 1.0) * 1e-12
        right, left = math.inf, -math.inf
        for k in range(count):
            if alpha[k] + beta[k] * t <= low + tol:
                right = min(right, beta[k])
                left = max(left, beta[k])
        if right > 0.0 and t < b:
            new = math.inf
            for k in range(count):
                if beta[k] < right:
                    cross = t + (alpha[k] + beta[k] * t - low) / (right - beta[k])
                    if cross > t:
                        new = min(new, cross)
            new = min(new, b)
        elif left < 0.0 and t > a:
            new = -math.inf
            for k in range(count):
                if beta[k] > left:
                    cross = t + (alpha[k] + beta[k] * t - low) / (left - beta[k])
                    if cross < t:
                        new = max(new, cross)
            new = max(new, a)
        else:
            return t, low
        if new == t:
            return t, low
        t = new
    low = math.inf
    for k in range(count):
        low = min(low, alpha[k] + beta[k] * t)
    return t, low


@njit(cache=True)
def _newton(alpha: np.ndarray, beta: np.ndarray, count: int, t: float) -> tuple[float, float]:
    """The maximum on [0, 1] of the concave envelope g = min(g₊, g₋) (g₊ the least of the
    lines with β ≥ 0, non-decreasing; g₋ of the falling ones) from t: Newton steps to the
    crossing of the two lines active at t, kept inside the bracket of the crossing found so
    far (else bisection), until g₊(t) = g₋(t) to rounding (1e-14 relative: the maximum exceeds
    g(t) by at most |g₊ − g₋|) or t is an end towards which g rises; after NEWTON_STEPS (2
    settle nearly every segment), the walk finishes. One pass over the lines per step, where
    each step of the walk takes three."""
    lo, hi = -1.0, 2.0
    for _ in range(NEWTON_STEPS):
        vr, vf, br, bf = math.inf, math.inf, 0.0, 0.0
        for k in range(count):
            value = alpha[k] + beta[k] * t
            if beta[k] >= 0.0:
                if value < vr:
                    vr, br = value, beta[k]
            elif value < vf:
                vf, bf = value, beta[k]
        best = min(vr, vf)
        right, left = vr < vf, vr > vf
        if (abs(vr - vf) <= 1e-14 * (1.0 + abs(best)) or (right and t == 1.0)
                or (left and t == 0.0)):
            return t, best
        if right:
            lo = t
        if left:
            hi = t
        if vf == math.inf:  # no falling line: g rises, its maximum is at 1
            new = 1.0
        elif vr == math.inf:  # no rising one: at 0
            new = 0.0
        else:
            new = t + (vf - vr) / (br - bf)  # the two active lines cross
        new = min(max(new, 0.0), 1.0)
        t = new if lo < new < hi else 0.5 * (max(lo, 0.0) + min(hi, 1.0))
    return _walk(alpha, beta, count, t, 0.0, 1.0)


@njit(cache=True)
def _convex(px: float, py: float, pz: float, vx: float, vy: float, vz: float, k: int,
            three: bool, first: np.ndarray, lines: np.ndarray, center: np.ndarray,
            floor: np.ndarray, top: np.ndarray, alpha: np.ndarray, beta: np.ndarray
            ) -> tuple[float, float]:
    """Exact depth (and its t) of a segment into convex prism k: the envelope's maximum on
    [0, 1]; rounding-level values are decided by Cyrus–Beck clipping, which gives an exact 0
    where the segment only touches."""
    f0 = first[k]
    E = first[k + 1] - f0
    for i in range(E):
        e = f0 + i
        alpha[i] = lines[0, e] * px + lines[1, e] * py - lines[2, e]
        beta[i] = lines[0, e] * vx + lines[1, e] * vy
    count = E
    if three:
        alpha[E], beta[E] = pz - floor[k], vz
        alpha[E + 1], beta[E + 1] = top[k] - pz, -vz
        count = E + 2
    vv = vx * vx + vy * vy
    t0 = ((center[k, 0] - px) * vx + (center[k, 1] - py) * vy) / max(vv, 1e-300)
    t = min(max(t0, 0.0), 1.0)
    t, best = _newton(alpha, beta, count, t)
    if abs(best) <= SMALL_DEPTH:  # touching or barely entering: clip first
        low, high = 0.0, 1.0
        for e in range(count):
            if beta[e] > 0.0:
                low = max(low, -alpha[e] / beta[e])
            elif beta[e] < 0.0:
                high = min(high, -alpha[e] / beta[e])
            elif alpha[e] <= 0.0:
                return 0.0, math.nan
        if not low < high:
            return 0.0, math.nan
        t, best = _walk(alpha, beta, count, min(max(t0, low), high), low, high)
    if best > 0.0:
        return best, t
    return 0.0, math.nan


@njit(cache=True)
def _band(pz: float, vz: float, floor: float, top: float) -> tuple[float, float]:
    """The parameter interval [lo, hi] of a segment within the open altitude band (floor, top)
    (lo ≥ hi: never inside it)."""
    if vz == 0.0:
        if pz > floor and pz < top:
            return 0.0, 1.0
        return 1.0, 0.0
    t_floor, t_top = (floor - pz) / vz, (top - pz) / vz
    return max(min(t_floor, t_top), 0.0), min(max(t_floor, t_top), 1.0)


@njit(cache=True)
def _inside(x: float, y: float, k: int, first: np.ndarray, edges: np.ndarray) -> bool:
    """Even-odd rule for a point against zone k's edges (a point on an edge counts either
    way: piece midpoints lie on no edge unless the piece runs along one, of depth 0)."""
    odd = False
    for e in range(first[k], first[k + 1]):
        ax, ay, wx, wy = edges[0, e], edges[1, e], edges[2, e], edges[3, e]
        if (ay > y) != (ay + wy > y):
            if ax + (y - ay) * wx / wy > x:
                odd = not odd
    return odd


@njit(cache=True, inline="always")
def _edge2(u0: float, u1: float, n0: float, n1: float, frac: float, half: float) -> float:
    """Squared distance to an edge of the point at ``frac`` of a piece, from the piece's
    coordinates along (u0 + frac·u1, from the edge's midpoint) and across (n0 + frac·n1)."""
    u = max(abs(u1 * frac + u0) - half, 0.0)
    n = n1 * frac + n0
    return u * u + n * n


@njit(cache=True, inline="always")
def _piece_frame(e: int, qx: float, qy: float, svx: float, svy: float, edges: np.ndarray,
                 frames: np.ndarray) -> tuple[float, float, float, float, float]:
    """A piece q + f·sv in edge e's frame for _edge2: (u0, u1, n0, n1, |w|/2)."""
    rx, ry = qx - edges[0, e], qy - edges[1, e]
    ux, uy, h = frames[0, e], frames[1, e], frames[2, e]
    return (rx * ux + ry * uy - h, ux * svx + uy * svy, rx * uy - ry * ux,
            uy * svx - ux * svy, h)


@njit(cache=True, inline="always")
def _share(s0: float, s1: float) -> float:
    """Where along a piece with entry and exit edges of sines s0, s1 the distances to them
    are equal (the midpoint when it has neither)."""
    share = s1 / (s0 + s1)
    if not math.isfinite(share):  # no entry nor exit edge: the midpoint
        share = 0.5
    return share


@njit(cache=True, inline="always")
def _deepest(pz: float, vz: float, k: int, three: bool, a0: float, span: float, share: float,
             d0: float, d1: float, d2: float, d3: float, floor: np.ndarray, top: np.ndarray
             ) -> tuple[float, float]:
    """The deepest of a piece's midpoint, share point and quarter points (the first of
    equals), from their squared distances to the nearest edge, the floor and top counted in
    3D: its depth (≥ 0) and t."""
    best, best_t = -math.inf, math.nan
    for frac, dd in ((0.5, d0), (share, d1), (0.25, d2), (0.75, d3)):
        tc = a0 + frac * span
        d = math.sqrt(dd)
        if three:
            z = pz + tc * vz
            d = min(d, min(z - floor[k], top[k] - z))
        if d > best:
            best, best_t = d, tc
    return max(best, 0.0), best_t


@njit(cache=True, inline="always")  # inlined: see _pair
def _piece_depth(px: float, py: float, pz: float, vx: float, vy: float, vz: float, k: int,
                 three: bool, a0: float, a1: float, s0: float, s1: float, first: np.ndarray,
                 edges: np.ndarray, frames: np.ndarray, floor: np.ndarray, top: np.ndarray
                 ) -> tuple[float, float]:
    """The deepest of four points of an inside piece [a0, a1] (its midpoint, the point where
    the distances to its entry and exit edges of sines s0, s1 are equal, its quarter points;
    the first of equals): the depth (distance to the nearest edge, and to the floor and top)
    and its t. Distances in each edge's frame: with u the coordinate along the edge from its
    midpoint and ν across it, d² = ν² + max(|u| − |w|/2, 0)²."""
    share = _share(s0, s1)
    span = a1 - a0
    qx, qy = px + a0 * vx, py + a0 * vy
    svx, svy = span * vx, span * vy
    # the four candidates side by side: one pass over the edges, four independent minima
    d0 = d1 = d2 = d3 = math.inf
    for e in range(first[k], first[k + 1]):
        u0, u1, n0, n1, h = _piece_frame(e, qx, qy, svx, svy, edges, frames)
        d0 = min(d0, _edge2(u0, u1, n0, n1, 0.5, h))
        d1 = min(d1, _edge2(u0, u1, n0, n1, share, h))
        d2 = min(d2, _edge2(u0, u1, n0, n1, 0.25, h))
        d3 = min(d3, _edge2(u0, u1, n0, n1, 0.75, h))
    return _deepest(pz, vz, k, three, a0, span, share, d0, d1, d2, d3, floor, top)


@njit(cache=True, inline="always")
def _meets_line(e: int, px: float, py: float, vx: float, vy: float, edges: np.ndarray
                ) -> bool:
    """Whether the line of the segment p + t·v meets edge e (s ∈ [0, 1] with EVENT_SLACK;
    never a parallel or zero-length edge, denominator 0), branch-free."""
    denom = vx * edges[3, e] - vy * edges[2, e]  # v × w
    num = (edges[0, e] - px) * vy - (edges[1, e] - py) * vx  # s = num / denom
    scale = abs(denom)
    num = num if denom >= 0.0 else -num
    return (denom != 0.0) & (num >= -EVENT_SLACK * scale) & (num <= (1 + EVENT_SLACK) * scale)


@njit(cache=True, inline="always")
def _event(e: int, px: float, py: float, vx: float, vy: float, speed: float, lo: float,
           hi: float, edges: np.ndarray, events: np.ndarray, h: int, behind: int, sure: bool
           ) -> tuple[int, int, bool]:
    """Edge e met by the segment's line: an event (t, sine, s) sorted into events[:, :h]
    when t lies in (lo, hi), else counted ``behind`` when t ≤ lo (and the parity no longer
    ``sure`` where that crossing is not clean); the new (h, behind, sure)."""
    wx, wy = edges[2, e], edges[3, e]
    denom = vx * wy - vy * wx
    rx, ry = edges[0, e] - px, edges[1, e] - py
    num = rx * vy - ry * vx
    s = num / denom
    t = (rx * wy - ry * wx) / denom
    sine = abs(denom) / max(speed * edges[4, e], 1e-300)
    if t > lo and t < hi:
        j = h  # insertion sort along the segment (≤ E events)
        while j > 0 and events[0, j - 1] > t:
            events[:, j] = events[:, j - 1]
            j -= 1
        events[0, j], events[1, j], events[2, j] = t, sine, s
        h += 1
    elif t <= lo:
        behind += 1
        if s < CLEAN_S or s > 1 - CLEAN_S or sine < CLEAN_SINE:
            sure = False
    return h, behind, sure


@njit(cache=True, inline="always")
def _all_clean(events: np.ndarray, h: int, lo: float, hi: float, speed: float) -> bool:
    """Whether every event is clean: far from its edge's ends, not grazing, between pieces
    of at least CLEAN_GAP and CLEAN_LENGTH."""
    for j in range(h):
        before = lo if j == 0 else events[0, j - 1]
        after = hi if j == h - 1 else events[0, j + 1]
        gap = min(events[0, j] - before, after - events[0, j])
        if (events[2, j] < CLEAN_S or events[2, j] > 1 - CLEAN_S or events[1, j] < CLEAN_SINE
                or gap < CLEAN_GAP or gap * speed < CLEAN_LENGTH):
            return False
    return True


@njit(cache=True, inline="always")  # inlined: see _pair
def _general(px: float, py: float, pz: float, vx: float, vy: float, vz: float, k: int,
             three: bool, first: np.ndarray, edges: np.ndarray, frames: np.ndarray,
             floor: np.ndarray, top: np.ndarray, events: np.ndarray) -> tuple[float, float]:
    """Depth (a lower bound, zero exactly when the segment stays out) and its t of a segment
    into any zone k: the events where it meets an edge (with EVENT_SLACK at the edges' ends),
    sorted; the first piece's parity from the edges its line meets behind it, flipped at each
    clean event, or, where an event is not clean (near an edge's end, grazing, a tiny piece),
    the even-odd rule at every piece's midpoint; then the deepest point of each inside piece
    (the last of the deepest pieces)."""
    lo, hi = 0.0, 1.0
    if three:
        lo, hi = _band(pz, vz, floor[k], top[k])
    speed = math.hypot(vx, vy)
    h = 0
    behind = 0
    sure = speed > 0.0
    f0, f1 = first[k], first[k + 1]
    # which edges the segment's line meets in a branch-free pass the compiler vectorises,
    # then the few met (on bench/throughput.py's concave row this pass took ~1/3 of the
    # kernel's time as one branchy loop)
    for e in range(f0, f1):
        events[3, e - f0] = _meets_line(e, px, py, vx, vy, edges)
    for e in range(f0, f1):
        if events[3, e - f0]:
            h, behind, sure = _event(e, px, py, vx, vy, speed, lo, hi, edges, events, h,
                                     behind, sure)
    clean = _all_clean(events, h, lo, hi, speed)
    if clean:
        odd = behind % 2 == 1
        if not sure:
            end = events[0, 0] if h else hi
            mid = 0.5 * (lo + end)
            odd = _inside(px + mid * vx, py + mid * vy, k, first, edges)
    depth, t_out = 0.0, math.nan
    if not hi > lo:
        return depth, t_out
    for j in range(h + 1):  # piece j: [knot j, knot j + 1]
        a0 = lo if j == 0 else min(events[0, j - 1], hi)
        a1 = hi if j == h else min(events[0, j], hi)
        if clean:
            inside = odd == (j % 2 == 0)
        else:
            inside = a1 > a0 and _inside(px + 0.5 * (a0 + a1) * vx,
                                         py + 0.5 * (a0 + a1) * vy, k, first, edges)
        if not inside:
            continue
        s0 = math.inf if j == 0 else events[1, j - 1]
        s1 = math.inf if j == h else events[1, j]
        d, tc = _piece_depth(px, py, pz, vx, vy, vz, k, three, a0, a1, s0, s1, first,
                             edges, frames, floor, top)
        if d > 0.0 and d >= depth:
            depth, t_out = d, tc
    return depth, t_out


@njit(cache=True)
def _pair(px: float, py: float, pz: float, vx: float, vy: float, vz: float, k: int,
          three: bool, convex: np.ndarray, first: np.ndarray, lines: np.ndarray,
          edges: np.ndarray, frames: np.ndarray, center: np.ndarray, floor: np.ndarray,
          top: np.ndarray, alpha: np.ndarray, beta: np.ndarray, events: np.ndarray
          ) -> tuple[float, float]:
    """The depth and its t of one segment in zone k, by the zone's kind; ``alpha``, ``beta``
    (E + 2,) and ``events`` (4, E), E the most edges of a zone, are the kernels' scratch space
    (allocated once per batch; passed whole, not sliced per pair: slicing cost ~40 % of the
    concave kernel's time). The general kernel and its piece depth are inlined here (numba's
    inline="always"): the calls cost ~110 ns per pair, and on the concave row's population
    the depth sum took 0.87 → 0.72 ms; inlining this function or the convex kernel too made
    it slower (0.83 ms)."""
    if convex[k]:
        return _convex(px, py, pz, vx, vy, vz, k, three, first, lines, center, floor, top,
                       alpha, beta)
    return _general(px, py, pz, vx, vy, vz, k, three, first, edges, frames, floor, top, events)


@njit(cache=True)
def _most_edges(first: np.ndarray) -> int:
    """The most edges of one zone (the scratch space's size)."""
    most = 0
    for k in range(len(first) - 1):
        most = max(most, first[k + 1] - first[k])
    return most


@njit(cache=True)
def pair_depth(p: np.ndarray, v: np.ndarray, zone: np.ndarray, convex: np.ndarray,
               first: np.ndarray, lines: np.ndarray, edges: np.ndarray, frames: np.ndarray,
               center: np.ndarray, floor: np.ndarray, top: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Depth (n,) of segments p + t·v (n, dim) into zones ``zone`` (n,), and the t of the
    deepest point found (NaN where 0). Zone k's edges are first[k]:first[k + 1] of the tables:
    ``lines`` (3, E): n_x, n_y, offset of each edge's line; ``edges`` (5, E): a_x, a_y, w_x,
    w_y, |w|; ``frames`` (3, E): ŵ_x, ŵ_y, |w|/2."""
    n = len(zone)
    three = p.shape[1] == 3
    depth, t_out = np.zeros(n), np.full(n, np.nan)
    E = _most_edges(first)
    alpha, beta, events = np.empty(E + 2), np.empty(E + 2), np.empty((4, E))
    for i in range(n):
        pz = p[i, 2] if three else 0.0
        vz = v[i, 2] if three else 0.0
        depth[i], t_out[i] = _pair(p[i, 0], p[i, 1], pz, v[i, 0], v[i, 1], vz, zone[i], three,
                                   convex, first, lines, edges, frames, center, floor, top,
                                   alpha, beta, events)
    return depth, t_out


@njit(cache=True)
def depth_sum(starts: np.ndarray, steps: np.ndarray, convex: np.ndarray, first: np.ndarray,
              lines: np.ndarray, edges: np.ndarray, frames: np.ndarray, center: np.ndarray,
              radius: np.ndarray, box: np.ndarray, floor: np.ndarray, top: np.ndarray
              ) -> np.ndarray:
    """Σ over zones of each segment's depth (M,), segments as rows (dim, M): only the pairs
    whose segment's bounding box meets the zone's (``box`` (4, Z): x_min, x_max, y_min,
    y_max), that pass within the zone's bounding circle and, in 3D, through its band."""
    M = starts.shape[1]
    three = starts.shape[0] == 3
    out = np.zeros(M)
    E = _most_edges(first)
    alpha, beta, events = np.empty(E + 2), np.empty(E + 2), np.empty((4, E))
    Z = len(radius)
    near = np.empty(Z, dtype=np.bool_)
    center_x, center_y = center[:, 0].copy(), center[:, 1].copy()
    radius2 = radius * radius
    for m in range(M):
        px, py, vx, vy = starts[0, m], starts[1, m], steps[0, m], steps[1, m]
        pz = starts[2, m] if three else 0.0
        vz = steps[2, m] if three else 0.0
        x0, x1 = min(px, px + vx), max(px, px + vx)
        y0, y1 = min(py, py + vy), max(py, py + vy)
        z0, z1 = min(pz, pz + vz), max(pz, pz + vz)
        inv = 1.0 / max(vx * vx + vy * vy, 1e-300)
        # the candidate zones in a branch-free pass the compiler vectorises, then the few
        # found (as one branchy loop the prefilter took 0.34 of the concave row's 1.2 ms;
        # with the centres' columns contiguous 0.11)
        for k in range(Z):
            cx, cy = center_x[k] - px, center_y[k] - py
            t = min(max((cx * vx + cy * vy) * inv, 0.0), 1.0)
            dx, dy = cx - t * vx, cy - t * vy
            near[k] = (box[0, k] <= x1) & (box[1, k] >= x0) & (box[2, k] <= y1) \
                & (box[3, k] >= y0) & (dx * dx + dy * dy <= radius2[k]) \
                & (z1 > floor[k]) & (z0 < top[k])
        for k in range(Z):
            if not near[k]:
                continue
            out[m] += _pair(px, py, pz, vx, vy, vz, k, three, convex, first, lines, edges,
                            frames, center, floor, top, alpha, beta, events)[0]
    return out


@njit(cache=True)
def _cell_zones(x0: float, x1: float, y0: float, y1: float, gx: float, gy: float, size: float,
                nx: int, ny: int, first: np.ndarray, members: np.ndarray, stamp: np.ndarray,
                tick: int, out: np.ndarray) -> int:
    """The zones (ascending, into out; their count) filed in the cells (PolygonZones.cells)
    that the box [x0, x1] × [y0, y1] meets, each once (``stamp`` against ``tick``): every
    zone whose filed box meets it is among them; when the box covers more cells than there
    are zones, every zone."""
    c0 = int(min(max(math.floor((x0 - gx) / size), 0), nx - 1))
    c1 = int(min(max(math.floor((x1 - gx) / size), 0), nx - 1))
    r0 = int(min(max(math.floor((y0 - gy) / size), 0), ny - 1))
    r1 = int(min(max(math.floor((y1 - gy) / size), 0), ny - 1))
    if (c1 - c0 + 1) * (r1 - r0 + 1) > len(stamp):
        for k in range(len(stamp)):
            out[k] = k
        return len(stamp)
    n = 0
    for row in range(r0, r1 + 1):
        for col in range(c0, c1 + 1):
            cell = row * nx + col
            for m in range(first[cell], first[cell + 1]):
                k = members[m]
                if stamp[k] != tick:
                    stamp[k] = tick
                    out[n] = k
                    n += 1
    out[:n] = np.sort(out[:n])
    return n


@njit(cache=True)
def circle_pairs(starts: np.ndarray, steps: np.ndarray, center: np.ndarray, reach: np.ndarray,
                 floor: np.ndarray, top: np.ndarray, widen: float, gx: float, gy: float,
                 size: float, nx: int, ny: int, cell_first: np.ndarray,
                 cell_members: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (segment, zone) pairs, segment after segment and zone after zone, whose segment,
    rows (dim, M), passes within reach[k] of zone k's centre and, in 3D, through its band
    floor[k]–top[k]: the candidates from the cells (PolygonZones.cells, by the circles'
    boxes) that the segment's box widened by ``widen`` (≥ every reach less its radius) meets.
    The distance is the direct formula, the arrays' was a product of frames: a pair at the
    circle itself (within rounding) may go either way. near-1000's guidance: 11 → 3 ms."""
    M = starts.shape[1]
    three = starts.shape[0] == 3
    Z = len(reach)
    stamp = np.full(Z, -1, dtype=np.int64)
    found = np.empty(Z, dtype=np.int64)
    seg = np.empty(256, dtype=np.int64)
    zone = np.empty(256, dtype=np.int64)
    n = 0
    for m in range(M):
        px, py, vx, vy = starts[0, m], starts[1, m], steps[0, m], steps[1, m]
        count = _cell_zones(min(px, px + vx) - widen, max(px, px + vx) + widen,
                            min(py, py + vy) - widen, max(py, py + vy) + widen, gx, gy, size,
                            nx, ny, cell_first, cell_members, stamp, m, found)
        inv = 1.0 / max(vx * vx + vy * vy, 1e-300)
        for i in range(count):
            k = found[i]
            cx, cy = center[k, 0] - px, center[k, 1] - py
            t = min(max((cx * vx + cy * vy) * inv, 0.0), 1.0)
            dx, dy = cx - t * vx, cy - t * vy
            if dx * dx + dy * dy > reach[k] * reach[k]:
                continue
            if three:
                z0, z1 = starts[2, m], starts[2, m] + steps[2, m]
                if max(z0, z1) <= floor[k] or min(z0, z1) >= top[k]:
                    continue
            if n == len(seg):
                seg = np.concatenate((seg, np.empty(n, dtype=np.int64)))
                zone = np.concatenate((zone, np.empty(n, dtype=np.int64)))
            seg[n], zone[n] = m, k
            n += 1
    return seg[:n], zone[:n]


@njit(cache=True)
def depth_sum_cells(starts: np.ndarray, steps: np.ndarray, convex: np.ndarray,
                    first: np.ndarray, lines: np.ndarray, edges: np.ndarray, frames: np.ndarray,
                    center: np.ndarray, radius: np.ndarray, box: np.ndarray, floor: np.ndarray,
                    top: np.ndarray, gx: float, gy: float, size: float, nx: int, ny: int,
                    cell_first: np.ndarray, cell_members: np.ndarray) -> np.ndarray:
    """depth_sum with the candidate zones of each segment taken from the cells its box meets
    (PolygonZones.cells) before the same prefilter, in the same order: the same sums, bit for bit
    (near-1000's search: the prefilter over all 979 zones took 0.15 of the 0.21 CPU s)."""
    M = starts.shape[1]
    three = starts.shape[0] == 3
    out = np.zeros(M)
    E = _most_edges(first)
    alpha, beta, events = np.empty(E + 2), np.empty(E + 2), np.empty((4, E))
    Z = len(radius)
    stamp = np.full(Z, -1, dtype=np.int64)
    found = np.empty(Z, dtype=np.int64)
    for m in range(M):
        px, py, vx, vy = starts[0, m], starts[1, m], steps[0, m], steps[1, m]
        pz = starts[2, m] if three else 0.0
        vz = steps[2, m] if three else 0.0
        x0, x1 = min(px, px + vx), max(px, px + vx)
        y0, y1 = min(py, py + vy), max(py, py + vy)
        z0, z1 = min(pz, pz + vz), max(pz, pz + vz)
        inv = 1.0 / max(vx * vx + vy * vy, 1e-300)
        n = _cell_zones(x0, x1, y0, y1, gx, gy, size, nx, ny, cell_first, cell_members, stamp,
                        m, found)
        for i in range(n):  # depth_sum's prefilter, written out as there (an inlined
            # function for the three copies cut depth_sum's vectorised pass to half speed)
            k = found[i]
            cx, cy = center[k, 0] - px, center[k, 1] - py
            t = min(max((cx * vx + cy * vy) * inv, 0.0), 1.0)
            dx, dy = cx - t * vx, cy - t * vy
            if not ((box[0, k] <= x1) & (box[1, k] >= x0) & (box[2, k] <= y1)
                    & (box[3, k] >= y0) & (dx * dx + dy * dy <= radius[k] * radius[k])
                    & (z1 > floor[k]) & (z0 < top[k])):
                continue
            out[m] += _pair(px, py, pz, vx, vy, vz, k, three, convex, first, lines, edges,
                            frames, center, floor, top, alpha, beta, events)[0]
    return out


@njit(cache=True, inline="always")
def _point_segment2(qx: float, qy: float, ax: float, ay: float, wx: float, wy: float,
                    w2: float) -> float:
    """Squared distance from a point to the segment a + s·w, s ∈ [0, 1] (w2 = |w|²)."""
    rx, ry = qx - ax, qy - ay
    s = min(max((rx * wx + ry * wy) / max(w2, 1e-300), 0.0), 1.0)
    dx, dy = rx - s * wx, ry - s * wy
    return dx * dx + dy * dy


@njit(cache=True)
def segment_gap(px: float, py: float, vx: float, vy: float, ax: float, ay: float,
                wx: float, wy: float) -> float:
    """Distance between segments p + t·v and a + s·w: zero when they cross properly, else the
    least of the four endpoint-to-segment distances."""
    v2, w2 = vx * vx + vy * vy, wx * wx + wy * wy
    d2 = min(min(_point_segment2(px, py, ax, ay, wx, wy, w2),
                 _point_segment2(px + vx, py + vy, ax, ay, wx, wy, w2)),
             min(_point_segment2(ax, ay, px, py, vx, vy, v2),
                 _point_segment2(ax + wx, ay + wy, px, py, vx, vy, v2)))
    rx, ry = ax - px, ay - py
    d1, d2s = vx * ry - vy * rx, vx * (ry + wy) - vy * (rx + wx)  # the edge's ends vs the line
    d3, d4 = wx * -ry - wy * -rx, wx * (-ry + vy) - wy * (-rx + vx)  # the segment's ends
    if d1 * d2s < 0 and d3 * d4 < 0:
        return 0.0
    return math.sqrt(d2)


@njit(cache=True, inline="always")
def _edges_gap(px: float, py: float, vx: float, vy: float, lo: int, hi: int,
               edges: np.ndarray) -> float:
    """The least segment_gap from the segment p + t·v to the edges lo:hi, the edges whose
    box lies farther from the segment's box than the least found so far, by more than 1e-9
    of their coordinates (far beyond the rounding of either), skipped: they cannot give it,
    so the answer is the full scan's, bit for bit (near-1000's polish: 28 → 15 ns an edge)."""
    x0, x1 = min(px, px + vx), max(px, px + vx)
    y0, y1 = min(py, py + vy), max(py, py + vy)
    size = abs(px) + abs(py) + abs(vx) + abs(vy) + 1.0
    best = math.inf
    for e in range(lo, hi):
        ax, ay, wx, wy = edges[0, e], edges[1, e], edges[2, e], edges[3, e]
        dx = max(max(min(ax, ax + wx) - x1, x0 - max(ax, ax + wx)), 0.0)
        dy = max(max(min(ay, ay + wy) - y1, y0 - max(ay, ay + wy)), 0.0)
        slack = best + 1e-9 * (size + abs(ax) + abs(ay) + abs(wx) + abs(wy))
        if dx * dx + dy * dy > slack * slack:
            continue
        best = min(best, segment_gap(px, py, vx, vy, ax, ay, wx, wy))
    return best


@njit(cache=True)
def pair_distance(p: np.ndarray, v: np.ndarray, zone: np.ndarray, first: np.ndarray,
                  edges: np.ndarray) -> np.ndarray:
    """Horizontal distance (n,) from segments p + t·v (n, ≥ 2) to their zones' boundaries."""
    out = np.empty(len(zone))
    for i in range(len(zone)):
        k = zone[i]
        out[i] = _edges_gap(p[i, 0], p[i, 1], v[i, 0], v[i, 1], first[k], first[k + 1], edges)
    return out


@njit(cache=True, inline="always")
def _extent_edge(e: int, px: float, py: float, ux: float, uy: float, length: float,
                 edges: np.ndarray) -> tuple[bool, float, float]:
    """Whether edge e has points in the slab of the segment from p along the unit û of
    ``length``, and the least and largest of their coordinates along n̂ = (−u_y, u_x)."""
    rx, ry = edges[0, e] - px, edges[1, e] - py
    wx, wy = edges[2, e], edges[3, e]
    u_a, n_a = rx * ux + ry * uy, ry * ux - rx * uy
    du, dn = wx * ux + wy * uy, wy * ux - wx * uy
    if du == 0.0:  # an edge perpendicular to the segment: all or nothing
        if not (u_a >= 0.0 and u_a <= length):
            return False, 0.0, 0.0
        lo, hi = 0.0, 1.0
    else:
        s0, s1 = -u_a / du, (length - u_a) / du
        lo, hi = max(min(s0, s1), 0.0), min(max(s0, s1), 1.0)
        if not lo <= hi:
            return False, 0.0, 0.0
    n_lo, n_hi = n_a + lo * dn, n_a + hi * dn
    return True, min(n_lo, n_hi), max(n_lo, n_hi)


@njit(cache=True)
def pair_extent(p: np.ndarray, v: np.ndarray, zone: np.ndarray, first: np.ndarray,
                edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pair, the largest and smallest coordinate along the segment's left normal of the
    zone's boundary points within the segment's slab (see PolygonZones.pair_extent)."""
    n = len(zone)
    n_max, n_min = np.full(n, -np.inf), np.full(n, np.inf)
    for i in range(n):
        length = math.hypot(v[i, 0], v[i, 1])
        if not length > 0.0:
            continue
        ux, uy = v[i, 0] / length, v[i, 1] / length
        k = zone[i]
        for e in range(first[k], first[k + 1]):
            ok, lo, hi = _extent_edge(e, p[i, 0], p[i, 1], ux, uy, length, edges)
            if ok:
                n_max[i], n_min[i] = max(n_max[i], hi), min(n_min[i], lo)
    return n_max, n_min


@njit(cache=True)
def first_meeting(a: np.ndarray, b: np.ndarray, ring: np.ndarray, sizes: np.ndarray,
                  tol: float, across_only: bool) -> tuple[int, int]:
    """The first pair (i, j), i < j, of edges a[i] → b[i] (V, 2) within ``tol`` of each other,
    in lexicographic order, or (−1, −1): pairs of edges of different rings (``ring`` (V,), ring
    r having sizes[r] edges, numbered in order) and, unless ``across_only``, non-adjacent
    edges of one ring. A sweep along x over the edges' boxes widened by tol, not all V² pairs:
    a 99 000-vertex ring, hours before, takes milliseconds."""
    V = len(a)
    x_lo, x_hi = np.empty(V), np.empty(V)
    y_lo, y_hi = np.empty(V), np.empty(V)
    local = np.empty(V, dtype=np.int64)
    count = 0
    for i in range(V):
        x_lo[i] = min(a[i, 0], b[i, 0]) - tol
        x_hi[i] = max(a[i, 0], b[i, 0]) + tol
        y_lo[i] = min(a[i, 1], b[i, 1]) - tol
        y_hi[i] = max(a[i, 1], b[i, 1]) + tol
        if i > 0 and ring[i] != ring[i - 1]:
            count = 0
        local[i] = count
        count += 1
    order = np.argsort(x_lo, kind="mergesort")
    best_i, best_j = -1, -1
    for q in range(V):
        i = order[q]
        for r in range(q + 1, V):
            j = order[r]
            if x_lo[j] > x_hi[i]:
                break
            if y_lo[j] > y_hi[i] or y_lo[i] > y_hi[j]:
                continue
            lo, hi = min(i, j), max(i, j)
            if best_i >= 0 and (lo > best_i or (lo == best_i and hi >= best_j)):
                continue
            if ring[i] == ring[j]:
                if across_only:
                    continue
                size = sizes[ring[i]]
                li, lj = local[lo], local[hi]
                if lj == li + 1 or (li == 0 and lj == size - 1):
                    continue
            d = segment_gap(a[i, 0], a[i, 1], b[i, 0] - a[i, 0], b[i, 1] - a[i, 1],
                            a[j, 0], a[j, 1], b[j, 0] - a[j, 0], b[j, 1] - a[j, 1])
            if d <= tol:
                best_i, best_j = lo, hi
    return best_i, best_j


@njit(cache=True)
def first_meetings(a: np.ndarray, b: np.ndarray, first: np.ndarray, sizes: np.ndarray,
                   tols: np.ndarray) -> np.ndarray:
    """first_meeting of each ring alone (R, 2): ring r's edges a[first[r]:][:sizes[r]] →
    b[...] and its own tolerance tols[r], (−1, −1) where no two non-adjacent edges meet; one
    call for many rings (near-1000: 2 000 calls from Python cost 0.07 s)."""
    out = np.full((len(sizes), 2), -1, dtype=np.int64)
    for r in range(len(sizes)):
        lo, n = first[r], sizes[r]
        i, j = first_meeting(a[lo:lo + n], b[lo:lo + n], np.zeros(n, dtype=np.int64),
                             sizes[r:r + 1], tols[r], False)
        out[r, 0], out[r, 1] = i, j
    return out


@njit(cache=True, inline="always")
def _tangent_at(px: float, py: float, qx: float, qy: float, ax: float, ay: float, bx: float,
                by: float, tol: float) -> bool:
    """Whether the line from p towards q leaves p's ring neighbours a and b on one side (a
    neighbour within tol of the line counts as on either side); always at a free point (NaN
    neighbours: start, goal, wall vertices, for which every comparison below is false).
    Squared distances, no square root or division."""
    dx, dy = qx - px, qy - py
    ca = dx * (ay - py) - dy * (ax - px)  # |d| times the signed distance of a from the line
    cb = dx * (by - py) - dy * (bx - px)
    reach = tol * tol * (dx * dx + dy * dy)
    return not (ca * cb < 0.0 and ca * ca > reach and cb * cb > reach)


@njit(cache=True)
def tangent_pairs(points: np.ndarray, before: np.ndarray, after: np.ndarray, tol: float,
                  new: np.ndarray, rows_from: int, rows_to: int) -> np.ndarray:
    """The pairs (i, j), i < j, i in rows_from:rows_to, in row-major order, of points (n, 2)
    with at least one end ``new`` (n,) whose segment is tangent at both ends: at a ring vertex
    (neighbours before/after (n, 2), NaN at free points) both neighbours on one side of its
    line, else a path bending there could cut the corner, so no shortest path uses it (the
    reduced visibility graph: the same shortest paths). On near-1000's 3 722 buffered
    corners it keeps 1.9 % of the 6.9 M pairs."""
    n = len(points)
    out = np.empty((max(16, 4 * (rows_to - rows_from)), 2), dtype=np.int64)
    count = 0
    for i in range(rows_from, rows_to):
        px, py = points[i, 0], points[i, 1]
        ax, ay, bx, by = before[i, 0], before[i, 1], after[i, 0], after[i, 1]
        fresh = new[i]
        for j in range(i + 1, n):
            if not (fresh or new[j]):
                continue
            qx, qy = points[j, 0], points[j, 1]
            if not _tangent_at(px, py, qx, qy, ax, ay, bx, by, tol):
                continue
            if not _tangent_at(qx, qy, px, py, before[j, 0], before[j, 1], after[j, 0],
                               after[j, 1], tol):
                continue
            if count == len(out):
                grown = np.empty((2 * len(out), 2), dtype=np.int64)
                grown[:count] = out[:count]
                out = grown
            out[count, 0], out[count, 1] = i, j
            count += 1
    return out[:count].copy()


@njit(cache=True)
def tangent_mask(p: np.ndarray, q: np.ndarray, before: np.ndarray, after: np.ndarray,
                 tol: float) -> np.ndarray:
    """Mask (S,): segments from points p (S, 2) towards q (S, 2) tangent at p (its ring
    neighbours before/after (S, 2), NaN at free points), as in tangent_pairs."""
    out = np.empty(len(p), dtype=np.bool_)
    for s in range(len(p)):
        out[s] = _tangent_at(p[s, 0], p[s, 1], q[s, 0], q[s, 1], before[s, 0], before[s, 1],
                             after[s, 0], after[s, 1], tol)
    return out


@njit(cache=True)
def _cross_strictly(sax: float, say: float, sbx: float, sby: float, ab_len: float,
                    pa: np.ndarray, pb: np.ndarray, e: int, e_len: float, tol: float) -> bool:
    """Whether the segment (sax, say)–(sbx, sby) and edge e cross properly, each one's ends
    strictly on either side of the other's line by more than tol × (their lengths)."""
    ex, ey = pb[e, 0] - pa[e, 0], pb[e, 1] - pa[e, 1]
    d1 = ex * (say - pa[e, 1]) - ey * (sax - pa[e, 0])
    d2 = ex * (sby - pa[e, 1]) - ey * (sbx - pa[e, 0])
    scale = tol * (e_len + ab_len)
    if not ((d1 > scale and d2 < -scale) or (d1 < -scale and d2 > scale)):
        return False
    abx, aby = sbx - sax, sby - say
    d3 = abx * (pa[e, 1] - say) - aby * (pa[e, 0] - sax)
    d4 = abx * (pb[e, 1] - say) - aby * (pb[e, 0] - sax)
    return (d3 > scale and d4 < -scale) or (d3 < -scale and d4 > scale)


@njit(cache=True)
def segments_clear(a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                   tol: float, group: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Mask (S,): segments a → b (S, 2) that properly cross none of the edges pa → pb (E, 2):
    for no edge are the segment's ends strictly (beyond tol·(|edge| + |segment|)) on opposite
    sides of the edge's line and the edge's ends on opposite sides of the segment's.
    ``group`` (G + 1,): edges group[g]:group[g + 1] lie in ``box`` (4, G) (x_min, x_max,
    y_min, y_max, widened beyond rounding), skipped where the segment's box misses it; a
    segment stops at its first crossing. The same test as the array version it replaced,
    which took 24 of the 33 s of the geodesic among 50 zones of 20 vertices."""
    S = len(a)
    ok = np.ones(S, dtype=np.bool_)
    e_len = np.empty(len(pa))
    for e in range(len(pa)):
        ex, ey = pb[e, 0] - pa[e, 0], pb[e, 1] - pa[e, 1]
        e_len[e] = math.sqrt(ex * ex + ey * ey)
    for s in range(S):
        sax, say, sbx, sby = a[s, 0], a[s, 1], b[s, 0], b[s, 1]
        abx, aby = sbx - sax, sby - say
        ab_len = math.sqrt(abx * abx + aby * aby)
        x0, x1, y0, y1 = min(sax, sbx), max(sax, sbx), min(say, sby), max(say, sby)
        for g in range(len(group) - 1):
            if box[0, g] > x1 or box[1, g] < x0 or box[2, g] > y1 or box[3, g] < y0:
                continue
            for e in range(group[g], group[g + 1]):
                if _cross_strictly(sax, say, sbx, sby, ab_len, pa, pb, e, e_len[e], tol):
                    ok[s] = False
                    break
            if not ok[s]:
                break
    return ok


@njit(cache=True)
def _inside_any(x: float, y: float, pa: np.ndarray, pb: np.ndarray, owner: np.ndarray,
                group: np.ndarray, box: np.ndarray, tol: float) -> bool:
    """Whether a point lies inside some polygon (the even-odd rule over its rings) farther
    than tol from that polygon's boundary; walls (owner −1) have no inside."""
    for g in range(len(group) - 1):
        if owner[group[g]] >= 0 and _inside_group(x, y, pa, pb, group, box, g, tol):
            return True
    return False


@njit(cache=True, inline="always")
def _inside_group(x: float, y: float, pa: np.ndarray, pb: np.ndarray, group: np.ndarray,
                  box: np.ndarray, g: int, tol: float) -> bool:
    """Whether a point lies inside the polygon of edges group[g]:group[g + 1] (the even-odd
    rule) farther than tol from its boundary."""
    lo, hi = group[g], group[g + 1]
    if box[0, g] > x + tol or box[1, g] < x - tol or box[2, g] > y + tol or \
            box[3, g] < y - tol:
        return False
    odd = False
    gap = math.inf
    for e in range(lo, hi):
        ax, ay, bx, by = pa[e, 0], pa[e, 1], pb[e, 0], pb[e, 1]
        if (ay > y) != (by > y) and ax + (y - ay) * (bx - ax) / (by - ay) > x:
            odd = not odd
        ex, ey = bx - ax, by - ay
        gap = min(gap, math.sqrt(_point_segment2(x, y, ax, ay, ex, ey, ex * ex + ey * ey)))
    return odd and gap > tol


@njit(cache=True)
def inside_polygons(p: np.ndarray, pa: np.ndarray, pb: np.ndarray, owner: np.ndarray,
                    group: np.ndarray, box: np.ndarray, tol: float) -> np.ndarray:
    """Mask (M,): points p (M, 2) inside some polygon and farther than tol from its boundary
    (polygons as the edge runs of segments_clear, owner (E,) −1 for walls)."""
    out = np.zeros(len(p), dtype=np.bool_)
    for i in range(len(p)):
        out[i] = _inside_any(p[i, 0], p[i, 1], pa, pb, owner, group, box, tol)
    return out


@njit(cache=True)
def enters_interior(a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                    owner: np.ndarray, group: np.ndarray, box: np.ndarray, tol: float
                    ) -> np.ndarray:
    """Mask (S,): segments a → b, crossing no edge, of which a piece between the polygon
    vertices they touch (within tol) lies inside a polygon: each such piece is all inside,
    all outside or on the boundary, so its midpoint decides."""
    S = len(a)
    out = np.zeros(S, dtype=np.bool_)
    cuts = np.empty(len(pa) + 2)
    for s in range(S):
        sax, say = a[s, 0], a[s, 1]
        abx, aby = b[s, 0] - sax, b[s, 1] - say
        length = max(math.sqrt(abx * abx + aby * aby), 1e-300)
        x0, x1 = min(sax, b[s, 0]) - tol, max(sax, b[s, 0]) + tol
        y0, y1 = min(say, b[s, 1]) - tol, max(say, b[s, 1]) + tol
        cuts[0], cuts[1] = 0.0, 1.0
        n = 2
        for g in range(len(group) - 1):
            lo, hi = group[g], group[g + 1]
            if owner[lo] < 0 or box[0, g] > x1 or box[1, g] < x0 or box[2, g] > y1 \
                    or box[3, g] < y0:
                continue
            n = _vertex_cuts(sax, say, abx, aby, length, pa, lo, hi, tol, cuts, n)
        ts = np.sort(cuts[:n])
        for k in range(n - 1):
            mid = 0.5 * (ts[k + 1] + ts[k])
            if _inside_any(sax + mid * abx, say + mid * aby, pa, pb, owner, group, box, tol):
                out[s] = True
                break
    return out


@njit(cache=True, inline="always")
def _vertex_cuts(sax: float, say: float, abx: float, aby: float, length: float,
                 pa: np.ndarray, lo: int, hi: int, tol: float, cuts: np.ndarray, n: int) -> int:
    """Append to cuts[n:] the parameters along the segment (sax, say) + t·(abx, aby) of the
    vertices pa[lo:hi] it touches within tol away from its ends (every ring vertex starts one
    ring edge); the new count."""
    for e in range(lo, hi):
        rx, ry = pa[e, 0] - sax, pa[e, 1] - say
        along = (rx * abx + ry * aby) / length
        across = (abx * ry - aby * rx) / length
        if abs(across) <= tol and along > tol and along < length - tol:
            cuts[n] = along / length
            n += 1
    return n


@njit(cache=True)
def polygons_entered(a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                     group: np.ndarray, box: np.ndarray, tol: float) -> np.ndarray:
    """Mask (G,): the polygons (edge runs group[g]:group[g + 1] in ``box``, as for
    segments_clear) that some segment a → b crosses (segments_clear's test) or runs into
    (enters_interior's, with the cuts at that polygon's vertices): what segments_clear and
    enters_interior answer for each polygon alone, in one call (the geodesic asks which
    zones its path enters: a call per zone cost near-1000's two geodesics 0.3 of 1.1 CPU s)."""
    G = len(group) - 1
    hit = np.zeros(G, dtype=np.bool_)
    e_len = np.empty(len(pa))
    for e in range(len(pa)):
        ex, ey = pb[e, 0] - pa[e, 0], pb[e, 1] - pa[e, 1]
        e_len[e] = math.sqrt(ex * ex + ey * ey)
    cuts = np.empty(_most_edges(group) + 2)
    for s in range(len(a)):
        sax, say, sbx, sby = a[s, 0], a[s, 1], b[s, 0], b[s, 1]
        abx, aby = sbx - sax, sby - say
        ab_len = math.sqrt(abx * abx + aby * aby)
        length = max(ab_len, 1e-300)
        x0, x1, y0, y1 = min(sax, sbx), max(sax, sbx), min(say, sby), max(say, sby)
        for g in range(G):
            lo, hi = group[g], group[g + 1]
            if hit[g] or box[0, g] > x1 + tol or box[1, g] < x0 - tol or \
                    box[2, g] > y1 + tol or box[3, g] < y0 - tol:
                continue
            if not (box[0, g] > x1 or box[1, g] < x0 or box[2, g] > y1 or box[3, g] < y0):
                for e in range(lo, hi):
                    if _cross_strictly(sax, say, sbx, sby, ab_len, pa, pb, e, e_len[e], tol):
                        hit[g] = True
                        break
                if hit[g]:
                    continue
            cuts[0], cuts[1] = 0.0, 1.0
            n = _vertex_cuts(sax, say, abx, aby, length, pa, lo, hi, tol, cuts, 2)
            ts = np.sort(cuts[:n])
            for k in range(n - 1):
                mid = 0.5 * (ts[k + 1] + ts[k])
                if _inside_group(sax + mid * abx, say + mid * aby, pa, pb, group, box, g, tol):
                    hit[g] = True
                    break
    return hit


@njit(cache=True)
def _row_span(ax: float, ay: float, bx: float, by: float, y_lo: float, y_hi: float,
              margin: float) -> tuple[float, float]:
    """The x-range of segment a → b where its y lies in [y_lo, y_hi], widened by margin
    (an empty range, lo > hi, when it does not reach the band)."""
    if by == ay:
        if ay < y_lo - margin or ay > y_hi + margin:
            return 1.0, 0.0
        return min(ax, bx) - margin, max(ax, bx) + margin
    t0 = (y_lo - margin - ay) / (by - ay)
    t1 = (y_hi + margin - ay) / (by - ay)
    t0, t1 = max(min(t0, t1), 0.0), min(max(t0, t1), 1.0)
    if t0 > t1:
        return 1.0, 0.0
    x0, x1 = ax + t0 * (bx - ax), ax + t1 * (bx - ax)
    return min(x0, x1) - margin, max(x0, x1) + margin


@njit(cache=True)
def _cells(ax: float, ay: float, bx: float, by: float, x0: float, y0: float, size: float,
           nx: int, ny: int, margin: float, out: np.ndarray) -> int:
    """The grid cells (row-major indices into out) that segment a → b, widened by margin,
    passes through, row by row from a's side; their count."""
    r0 = int(min(max(math.floor((min(ay, by) - margin - y0) / size), 0), ny - 1))
    r1 = int(min(max(math.floor((max(ay, by) + margin - y0) / size), 0), ny - 1))
    rows = r1 - r0 + 1
    n = 0
    for k in range(rows):
        row = r0 + k if ay <= by else r1 - k
        lo, hi = _row_span(ax, ay, bx, by, y0 + row * size, y0 + (row + 1) * size, margin)
        if lo > hi:
            continue
        c0 = int(min(max(math.floor((lo - x0) / size), 0), nx - 1))
        c1 = int(min(max(math.floor((hi - x0) / size), 0), nx - 1))
        for m in range(c1 - c0 + 1):
            out[n] = row * nx + (c0 + m if ax <= bx else c1 - m)
            n += 1
    return n


@njit(cache=True)
def edge_grid(pa: np.ndarray, pb: np.ndarray, x0: float, y0: float, size: float, nx: int,
              ny: int, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """The edges pa → pb filed in a grid of square cells (nx × ny from (x0, y0), side
    size), each in every cell it passes within margin: (first (nx·ny + 1,), members), the
    edges of cell c being members[first[c]:first[c + 1]]."""
    buf = np.empty(nx * ny, dtype=np.int64)
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    for e in range(len(pa)):
        n = _cells(pa[e, 0], pa[e, 1], pb[e, 0], pb[e, 1], x0, y0, size, nx, ny, margin, buf)
        for k in range(n):
            counts[buf[k] + 1] += 1
    first = np.cumsum(counts)
    members = np.empty(first[-1], dtype=np.int64)
    fill = first[:-1].copy()
    for e in range(len(pa)):
        n = _cells(pa[e, 0], pa[e, 1], pb[e, 0], pb[e, 1], x0, y0, size, nx, ny, margin, buf)
        for k in range(n):
            members[fill[buf[k]]] = e
            fill[buf[k]] += 1
    return first, members


@njit(cache=True)
def segments_clear_grid(a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                        tol: float, first: np.ndarray, members: np.ndarray, x0: float,
                        y0: float, size: float, nx: int, ny: int, margin: float,
                        long: np.ndarray) -> np.ndarray:
    """segments_clear's mask with the edges found through their grid (edge_grid): only the
    edges filed in the cells a segment passes, and the ``long`` ones not filed, are tested,
    each once, with the same test; a proper crossing lies in a cell both pass, so the answers
    are the same."""
    S = len(a)
    ok = np.ones(S, dtype=np.bool_)
    e_len = np.empty(len(pa))
    for e in range(len(pa)):
        ex, ey = pb[e, 0] - pa[e, 0], pb[e, 1] - pa[e, 1]
        e_len[e] = math.sqrt(ex * ex + ey * ey)
    stamp = np.full(len(pa), -1, dtype=np.int64)
    buf = np.empty(nx * ny, dtype=np.int64)
    for s in range(S):
        sax, say, sbx, sby = a[s, 0], a[s, 1], b[s, 0], b[s, 1]
        abx, aby = sbx - sax, sby - say
        ab_len = math.sqrt(abx * abx + aby * aby)
        n = _cells(sax, say, sbx, sby, x0, y0, size, nx, ny, margin, buf)
        for k in range(n + 1):
            lo, hi = (0, len(long)) if k == n else (first[buf[k]], first[buf[k] + 1])
            for m in range(lo, hi):
                e = long[m] if k == n else members[m]
                if stamp[e] == s:
                    continue
                stamp[e] = s
                if _cross_strictly(sax, say, sbx, sby, ab_len, pa, pb, e, e_len[e], tol):
                    ok[s] = False
                    break
            if not ok[s]:
                break
    return ok


@njit(cache=True)
def _inside_any_grid(x: float, y: float, pa: np.ndarray, pb: np.ndarray, owner: np.ndarray,
                     tol: float, first: np.ndarray, members: np.ndarray, x0: float, y0: float,
                     size: float, nx: int, ny: int, reach: float, long: np.ndarray,
                     stamp: np.ndarray, tick: int, state: np.ndarray, touched: np.ndarray,
                     buf: np.ndarray) -> bool:
    """_inside_any with the edges found through their grid (edge_grid): the crossings of the
    ray to +x from the cells of its row from the point's column on, the edges within tol from
    the cells within ``reach`` (≥ tol) of the point, and the ``long`` ones; each edge once
    (``stamp`` against ``tick`` and tick + 1). The same per-edge tests, and an edge the
    full scan counts passes through one of those cells, so the answers are the same; an
    outside polygon's even crossings need no box prefilter. ``state`` (G,) per polygon: bit
    0 its parity, bit 1 an edge within tol, bit 2 listed in ``touched`` (G,); it comes and
    is left all 0. ``buf`` (nx·ny) is scratch."""
    count = 0
    row = int(min(max(math.floor((y - y0) / size), 0), ny - 1))
    col = int(min(max(math.floor((x - x0) / size), 0), nx - 1))
    cells = nx - col
    for k in range(cells + 1):
        lo, hi = (0, len(long)) if k == cells else (first[row * nx + col + k],
                                                     first[row * nx + col + k + 1])
        for m in range(lo, hi):
            e = long[m] if k == cells else members[m]
            if stamp[e] == tick or owner[e] < 0:
                continue
            stamp[e] = tick
            ax, ay, bx, by = pa[e, 0], pa[e, 1], pb[e, 0], pb[e, 1]
            if (ay > y) != (by > y) and ax + (y - ay) * (bx - ax) / (by - ay) > x:
                g = owner[e]
                if not state[g] & 4:
                    touched[count] = g
                    count += 1
                state[g] = (state[g] ^ 1) | 4
    n = _cells(x, y, x, y, x0, y0, size, nx, ny, reach, buf)
    for k in range(n + 1):
        lo, hi = (0, len(long)) if k == n else (first[buf[k]], first[buf[k] + 1])
        for m in range(lo, hi):
            e = long[m] if k == n else members[m]
            if stamp[e] == tick + 1 or owner[e] < 0:
                continue
            stamp[e] = tick + 1
            ax, ay, bx, by = pa[e, 0], pa[e, 1], pb[e, 0], pb[e, 1]
            ex, ey = bx - ax, by - ay
            if math.sqrt(_point_segment2(x, y, ax, ay, ex, ey, ex * ex + ey * ey)) <= tol:
                g = owner[e]
                if not state[g] & 4:
                    touched[count] = g
                    count += 1
                state[g] |= 6
    inside = False
    for i in range(count):
        g = touched[i]
        if state[g] & 3 == 1:  # odd crossings, no edge within tol
            inside = True
        state[g] = 0
    return inside


@njit(cache=True)
def inside_polygons_grid(p: np.ndarray, pa: np.ndarray, pb: np.ndarray, owner: np.ndarray,
                         tol: float, first: np.ndarray, members: np.ndarray, x0: float,
                         y0: float, size: float, nx: int, ny: int, margin: float,
                         long: np.ndarray) -> np.ndarray:
    """inside_polygons' mask with the edges found through their grid (edge_grid): a ring's
    vertices tested against one zone of 100 000 edges in cells of about one edge each,
    not all of them (the brute force cost corners × edges)."""
    out = np.zeros(len(p), dtype=np.bool_)
    groups = max(int(owner.max()) + 1, 1) if len(owner) else 1
    state = np.zeros(groups, dtype=np.int8)
    touched = np.empty(groups, dtype=np.int64)
    stamp = np.full(len(pa), -1, dtype=np.int64)
    buf = np.empty(nx * ny, dtype=np.int64)
    reach = 2.0 * max(margin, tol)
    for i in range(len(p)):
        out[i] = _inside_any_grid(p[i, 0], p[i, 1], pa, pb, owner, tol, first, members, x0,
                                  y0, size, nx, ny, reach, long, stamp, 2 * i, state, touched,
                                  buf)
    return out


@njit(cache=True)
def enters_interior_grid(a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray,
                         owner: np.ndarray, tol: float, first: np.ndarray, members: np.ndarray,
                         x0: float, y0: float, size: float, nx: int, ny: int, margin: float,
                         long: np.ndarray) -> np.ndarray:
    """enters_interior's mask with the edges found through their grid (edge_grid): the
    vertices a segment touches from the cells within reach of it, the pieces' midpoints by
    _inside_any_grid; the same cuts (sorted), so the same answers. Beside one zone of
    100 000 vertices the seed geodesic's interior tests took ~2 of its 2.8 CPU s."""
    S = len(a)
    out = np.zeros(S, dtype=np.bool_)
    groups = max(int(owner.max()) + 1, 1) if len(owner) else 1
    state = np.zeros(groups, dtype=np.int8)
    touched = np.empty(groups, dtype=np.int64)
    stamp = np.full(len(pa), -1, dtype=np.int64)
    buf = np.empty(nx * ny, dtype=np.int64)
    cell_buf = np.empty(nx * ny, dtype=np.int64)
    cuts = np.empty(len(pa) + 2)
    reach = 2.0 * max(margin, tol)
    tick = 0
    for s in range(S):
        sax, say = a[s, 0], a[s, 1]
        abx, aby = b[s, 0] - sax, b[s, 1] - say
        length = max(math.sqrt(abx * abx + aby * aby), 1e-300)
        cuts[0], cuts[1] = 0.0, 1.0
        n = 2
        cells = _cells(sax, say, b[s, 0], b[s, 1], x0, y0, size, nx, ny, reach, cell_buf)
        for k in range(cells + 1):
            lo, hi = (0, len(long)) if k == cells else (first[cell_buf[k]],
                                                         first[cell_buf[k] + 1])
            for m in range(lo, hi):
                e = long[m] if k == cells else members[m]
                if stamp[e] == tick or owner[e] < 0:
                    continue
                stamp[e] = tick
                rx, ry = pa[e, 0] - sax, pa[e, 1] - say
                along = (rx * abx + ry * aby) / length
                across = (abx * ry - aby * rx) / length
                if abs(across) <= tol and along > tol and along < length - tol:
                    cuts[n] = along / length
                    n += 1
        tick += 1
        ts = np.sort(cuts[:n])
        for k in range(n - 1):
            mid = 0.5 * (ts[k + 1] + ts[k])
            inside = _inside_any_grid(sax + mid * abx, say + mid * aby, pa, pb, owner, tol,
                                      first, members, x0, y0, size, nx, ny, reach, long,
                                      stamp, tick, state, touched, buf)
            tick += 2
            if inside:
                out[s] = True
                break
    return out


@njit(cache=True)
def _ray_odd(px: float, py: float, g: int, edges: np.ndarray, grid_f: np.ndarray,
             grid_i: np.ndarray, cell_first: np.ndarray, members: np.ndarray,
             long_first: np.ndarray, longs: np.ndarray, stamp: np.ndarray, tick: int) -> bool:
    """_inside's even-odd answer for the zone of edge grid g, from the edges of the cells of
    the point's row from its column on and the long edges, each once (``stamp`` against
    ``tick``): an edge the ray to +x crosses passes through one of those cells, so the
    parity is the same."""
    x0, y0, size = grid_f[0, g], grid_f[1, g], grid_f[2, g]
    nx, ny, base = grid_i[0, g], grid_i[1, g], grid_i[2, g]
    row = int(min(max(math.floor((py - y0) / size), 0), ny - 1))
    col = int(min(max(math.floor((px - x0) / size), 0), nx - 1))
    cells = nx - col
    odd = False
    for c in range(cells + 1):
        lo, hi = (long_first[g], long_first[g + 1]) if c == cells else (
            cell_first[base + row * nx + col + c], cell_first[base + row * nx + col + c + 1])
        for m in range(lo, hi):
            e = longs[m] if c == cells else members[m]
            if stamp[e] == tick:
                continue
            stamp[e] = tick
            ax, ay, wx, wy = edges[0, e], edges[1, e], edges[2, e], edges[3, e]
            if (ay > py) != (ay + wy > py):
                if ax + (py - ay) * wx / wy > px:
                    odd = not odd
    return odd


@njit(cache=True)
def _stays_out(px: float, py: float, vx: float, vy: float, g: int, edges: np.ndarray,
               grid_f: np.ndarray, grid_i: np.ndarray, cell_first: np.ndarray,
               members: np.ndarray, long_first: np.ndarray, longs: np.ndarray,
               stamp: np.ndarray, tick: int, buf: np.ndarray) -> bool:
    """Whether the segment p → p + v keeps strictly apart from every edge of the zone of
    edge grid g (its ends strictly on one side of the edge's line, or the edge's on one side
    of its own) and starts outside it (even-odd along the ray to +x, _inside's test), so
    that it stays out and its depth is 0: the edges found through the grid (the cells the
    segment passes, its start's row from its column on, and the long edges), each once
    (``stamp`` against tick and tick + 1). False also where it only might touch, and where
    the full kernel's events (_meets_line, with its slack) would split it, as for a segment
    ending within rounding of a vertex (it found depths of ~3e-15 there): the full kernel
    decides."""
    x0, y0, size, margin = grid_f[0, g], grid_f[1, g], grid_f[2, g], grid_f[3, g]
    nx, ny, base = grid_i[0, g], grid_i[1, g], grid_i[2, g]
    n = _cells(px, py, px + vx, py + vy, x0, y0, size, nx, ny,
               margin + EVENT_SLACK * grid_f[4, g], buf)
    for c in range(n + 1):
        lo, hi = (long_first[g], long_first[g + 1]) if c == n else (
            cell_first[base + buf[c]], cell_first[base + buf[c] + 1])
        for m in range(lo, hi):
            e = longs[m] if c == n else members[m]
            if stamp[e] == tick:
                continue
            stamp[e] = tick
            ax, ay, wx, wy = edges[0, e], edges[1, e], edges[2, e], edges[3, e]
            if _meets_line(e, px, py, vx, vy, edges):  # an event of the full kernel
                t = ((ax - px) * wy - (ay - py) * wx) / (vx * wy - vy * wx)
                if t > 0.0 and t < 1.0:
                    return False
            d1 = wx * (py - ay) - wy * (px - ax)
            d2 = wx * (py + vy - ay) - wy * (px + vx - ax)
            if d1 * d2 > 0.0:
                continue
            d3 = vx * (ay - py) - vy * (ax - px)
            d4 = vx * (ay + wy - py) - vy * (ax + wx - px)
            if d3 * d4 > 0.0:
                continue
            return False
    return not _ray_odd(px, py, g, edges, grid_f, grid_i, cell_first, members, long_first,
                        longs, stamp, tick + 1)


@njit(cache=True)
def _index_scratch(edges: np.ndarray, grid_i: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stamps (E,) and the cell buffer (the largest grid's cells) of _stays_out."""
    most = 1
    for g in range(grid_i.shape[1]):
        most = max(most, grid_i[0, g] * grid_i[1, g])
    return np.full(edges.shape[1], -1, dtype=np.int64), np.empty(most, dtype=np.int64)


@njit(cache=True)
def _nearest2(qx: float, qy: float, svx: float, svy: float, frac: float, k: int, g: int,
              first: np.ndarray, edges: np.ndarray, frames: np.ndarray, grid_f: np.ndarray,
              grid_i: np.ndarray, cell_first: np.ndarray, members: np.ndarray,
              long_first: np.ndarray, longs: np.ndarray) -> float:
    """_piece_depth's least squared distance (its _edge2 values) from the point at ``frac``
    of the piece q + f·sv to zone k's edges, through the zone's edge grid g: the long edges,
    then the cells ring by ring around the point's cell until the best found lies within
    the rings scanned (an edge filed in none lies farther, by the filing margin, than their
    inner radius, far more than the rounding); every edge when the point lies off the grid."""
    x0, y0, size = grid_f[0, g], grid_f[1, g], grid_f[2, g]
    nx, ny, base = grid_i[0, g], grid_i[1, g], grid_i[2, g]
    best = math.inf
    col = math.floor((qx + frac * svx - x0) / size)
    row = math.floor((qy + frac * svy - y0) / size)
    if not (col >= 0 and col < nx and row >= 0 and row < ny):
        for e in range(first[k], first[k + 1]):
            u0, u1, n0, n1, h = _piece_frame(e, qx, qy, svx, svy, edges, frames)
            best = min(best, _edge2(u0, u1, n0, n1, frac, h))
        return best
    for m in range(long_first[g], long_first[g + 1]):
        u0, u1, n0, n1, h = _piece_frame(longs[m], qx, qy, svx, svy, edges, frames)
        best = min(best, _edge2(u0, u1, n0, n1, frac, h))
    cx, cy = int(col), int(row)
    r = 0
    while True:  # ring r: the cells r away (Chebyshev) from the point's; an edge in two
        # cells is measured twice (the same value: the least is unchanged)
        for y in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
            step = 1 if y == cy - r or y == cy + r else 2 * r
            for x in range(cx - r, cx + r + 1, step):
                if x < 0 or x >= nx:
                    continue
                c = base + y * nx + x
                for m in range(cell_first[c], cell_first[c + 1]):
                    u0, u1, n0, n1, h = _piece_frame(members[m], qx, qy, svx, svy, edges,
                                                     frames)
                    best = min(best, _edge2(u0, u1, n0, n1, frac, h))
        reach = r * size
        if best <= reach * reach or (cx - r <= 0 and cy - r <= 0 and cx + r >= nx - 1
                                     and cy + r >= ny - 1):
            return best
        r += 1


@njit(cache=True)
def _general_grid(px: float, py: float, pz: float, vx: float, vy: float, vz: float, k: int,
                  g: int, three: bool, first: np.ndarray, edges: np.ndarray,
                  frames: np.ndarray, floor: np.ndarray, top: np.ndarray, events: np.ndarray,
                  grid_f: np.ndarray, grid_i: np.ndarray, cell_first: np.ndarray,
                  members: np.ndarray, long_first: np.ndarray, longs: np.ndarray,
                  stamp: np.ndarray, tick: int, buf: np.ndarray, met: np.ndarray
                  ) -> tuple[float, float, int]:
    """_general's depth and t for the zone of edge grid g, bit for bit, and the next free
    stamp tick: the edges its line meets from the cells of the line across the grid
    (widened by the filing margin and the event slack on the longest filed edge: every edge
    _meets_line takes passes through them) and the long edges, taken in edge order as the
    full scan takes them; the even-odd tests by _ray_odd, the piece depths by _nearest2.
    Each entering segment costs the cells along its line and the edges near its pieces, not
    four passes over every edge: in big-ring's search and polish the indexed depth kernels
    took 1.35 → 0.15 (pair_depth_indexed, 73 calls) and 1.22 → 0.12 CPU s (depth_sum_indexed,
    60 calls)."""
    x0, y0, size, margin, longest = (grid_f[0, g], grid_f[1, g], grid_f[2, g], grid_f[3, g],
                                     grid_f[4, g])
    nx, ny, base = grid_i[0, g], grid_i[1, g], grid_i[2, g]
    lo, hi = 0.0, 1.0
    if three:
        lo, hi = _band(pz, vz, floor[k], top[k])
    speed = math.hypot(vx, vy)
    count = 0
    # the line p + t·v clipped to the grid's box grown by a cell (Liang–Barsky)
    t0, t1 = -math.inf, math.inf
    for q, w, low, high in ((px, vx, x0, x0 + nx * size), (py, vy, y0, y0 + ny * size)):
        if w == 0.0:
            if q < low - size or q > high + size:
                t0, t1 = 1.0, 0.0
        else:
            ta, tb = (low - size - q) / w, (high + size - q) / w
            t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    if speed > 0.0 and t0 <= t1:
        n = _cells(px + t0 * vx, py + t0 * vy, px + t1 * vx, py + t1 * vy, x0, y0, size, nx,
                   ny, margin + EVENT_SLACK * longest, buf)
        for c in range(n + 1):
            c_lo, c_hi = (long_first[g], long_first[g + 1]) if c == n else (
                cell_first[base + buf[c]], cell_first[base + buf[c] + 1])
            for m in range(c_lo, c_hi):
                e = longs[m] if c == n else members[m]
                if stamp[e] != tick:
                    stamp[e] = tick
                    if _meets_line(e, px, py, vx, vy, edges):
                        met[count] = e
                        count += 1
    tick += 1
    h = 0
    behind = 0
    sure = speed > 0.0
    for e in np.sort(met[:count]):
        h, behind, sure = _event(e, px, py, vx, vy, speed, lo, hi, edges, events, h, behind,
                                 sure)
    clean = _all_clean(events, h, lo, hi, speed)
    if clean:
        odd = behind % 2 == 1
        if not sure:
            end = events[0, 0] if h else hi
            mid = 0.5 * (lo + end)
            odd = _ray_odd(px + mid * vx, py + mid * vy, g, edges, grid_f, grid_i, cell_first,
                           members, long_first, longs, stamp, tick)
            tick += 1
    depth, t_out = 0.0, math.nan
    if not hi > lo:
        return depth, t_out, tick
    for j in range(h + 1):  # piece j: [knot j, knot j + 1]
        a0 = lo if j == 0 else min(events[0, j - 1], hi)
        a1 = hi if j == h else min(events[0, j], hi)
        if clean:
            inside = odd == (j % 2 == 0)
        else:
            inside = a1 > a0 and _ray_odd(px + 0.5 * (a0 + a1) * vx, py + 0.5 * (a0 + a1) * vy,
                                          g, edges, grid_f, grid_i, cell_first, members,
                                          long_first, longs, stamp, tick)
            tick += 1
        if not inside:
            continue
        share = _share(math.inf if j == 0 else events[1, j - 1],
                       math.inf if j == h else events[1, j])
        span = a1 - a0
        qx, qy = px + a0 * vx, py + a0 * vy
        svx, svy = span * vx, span * vy
        d0 = _nearest2(qx, qy, svx, svy, 0.5, k, g, first, edges, frames, grid_f, grid_i,
                       cell_first, members, long_first, longs)
        d1 = _nearest2(qx, qy, svx, svy, share, k, g, first, edges, frames, grid_f, grid_i,
                       cell_first, members, long_first, longs)
        d2 = _nearest2(qx, qy, svx, svy, 0.25, k, g, first, edges, frames, grid_f, grid_i,
                       cell_first, members, long_first, longs)
        d3 = _nearest2(qx, qy, svx, svy, 0.75, k, g, first, edges, frames, grid_f, grid_i,
                       cell_first, members, long_first, longs)
        d, tc = _deepest(pz, vz, k, three, a0, span, share, d0, d1, d2, d3, floor, top)
        if d > 0.0 and d >= depth:
            depth, t_out = d, tc
    return depth, t_out, tick


@njit(cache=True)
def pair_distance_indexed(p: np.ndarray, v: np.ndarray, zone: np.ndarray, first: np.ndarray,
                          edges: np.ndarray, grid_of: np.ndarray, grid_f: np.ndarray,
                          grid_i: np.ndarray, cell_first: np.ndarray, members: np.ndarray,
                          long_first: np.ndarray, longs: np.ndarray) -> np.ndarray:
    """pair_distance with the zones that have an edge grid measured through it, bit for bit:
    the edges of the cells the segment passes grown by ``reach``, each once, then, until the
    least distance found is within the reach, grown to that distance (or doubled from a cell
    while none is found): an edge filed in none of them lies farther than the reach plus the
    filing margin. In big-ring's polish (50 calls): 1.23 → 0.09 CPU s."""
    out = np.empty(len(zone))
    stamp, buf = _index_scratch(edges, grid_i)
    tick = 0
    for i in range(len(zone)):
        k, g = zone[i], grid_of[zone[i]]
        px, py, vx, vy = p[i, 0], p[i, 1], v[i, 0], v[i, 1]
        if g < 0:
            out[i] = _edges_gap(px, py, vx, vy, first[k], first[k + 1], edges)
            continue
        best = math.inf
        x0, y0, size, margin = grid_f[0, g], grid_f[1, g], grid_f[2, g], grid_f[3, g]
        nx, ny, base = grid_i[0, g], grid_i[1, g], grid_i[2, g]
        reach = 0.0
        while True:
            n = _cells(px, py, px + vx, py + vy, x0, y0, size, nx, ny, margin + reach, buf)
            for c in range(n + 1):
                lo, hi = (long_first[g], long_first[g + 1]) if c == n else (
                    cell_first[base + buf[c]], cell_first[base + buf[c] + 1])
                for m in range(lo, hi):
                    e = longs[m] if c == n else members[m]
                    if stamp[e] == tick:
                        continue
                    stamp[e] = tick
                    best = min(best, segment_gap(px, py, vx, vy, edges[0, e], edges[1, e],
                                                 edges[2, e], edges[3, e]))
            if best <= reach or n == nx * ny:
                break
            reach = best if best < math.inf else max(2.0 * reach, size)
        tick += 1
        out[i] = best
    return out


@njit(cache=True)
def pair_extent_indexed(p: np.ndarray, v: np.ndarray, zone: np.ndarray, first: np.ndarray,
                        edges: np.ndarray, grid_of: np.ndarray, grid_f: np.ndarray,
                        grid_i: np.ndarray, cell_first: np.ndarray, members: np.ndarray,
                        long_first: np.ndarray, longs: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """pair_extent with the zones that have an edge grid searched through it, bit for bit:
    the slab cut across the grid into bands (|v|/8 or 4 cells deep), the bands' cells
    scanned from the far +n̂ end until one holds the largest coordinate, and from the −n̂
    end for the least (an edge filed in no band scanned has no slab point beyond them); the
    long edges always. In big-ring's search (17 calls): 0.79 → 0.14 CPU s (bands 2·|v| deep
    and |v|/2 longer than the slab either end: 0.33 s; |v|/4 or 8 cells deep: 0.17 s)."""
    n_max, n_min = np.full(len(zone), -np.inf), np.full(len(zone), np.inf)
    buf = _index_scratch(edges, grid_i)[1]
    for i in range(len(zone)):
        k, g = zone[i], grid_of[zone[i]]
        px, py = p[i, 0], p[i, 1]
        length = math.hypot(v[i, 0], v[i, 1])
        if not length > 0.0:
            continue
        ux, uy = v[i, 0] / length, v[i, 1] / length
        top, bottom = -math.inf, math.inf
        if g < 0:
            for e in range(first[k], first[k + 1]):
                ok, lo, hi = _extent_edge(e, px, py, ux, uy, length, edges)
                if ok:
                    top, bottom = max(top, hi), min(bottom, lo)
            n_max[i], n_min[i] = top, bottom
            continue
        x0, y0, size, margin = grid_f[0, g], grid_f[1, g], grid_f[2, g], grid_f[3, g]
        nx, ny, base = grid_i[0, g], grid_i[1, g], grid_i[2, g]
        for m in range(long_first[g], long_first[g + 1]):
            ok, lo, hi = _extent_edge(longs[m], px, py, ux, uy, length, edges)
            if ok:
                top, bottom = max(top, hi), min(bottom, lo)
        # the n̂-range of the grid's box (its corners), a cell beyond
        n_hi, n_lo = -math.inf, math.inf
        for cx in (x0, x0 + nx * size):
            for cy in (y0, y0 + ny * size):
                c = (cy - py) * ux - (cx - px) * uy
                n_hi, n_lo = max(n_hi, c), min(n_lo, c)
        n_hi, n_lo = n_hi + size, n_lo - size
        depth = max(0.125 * length, 4.0 * size)
        for sign in (1.0, -1.0):  # down from the +n̂ end for n_max, up from −n̂ for n_min
            far = n_hi if sign > 0 else n_lo
            while (far > n_lo) if sign > 0 else (far < n_hi):
                near = far - sign * depth
                # the band: the segment moved to the band's middle, grown by half its depth
                mid = 0.5 * (far + near)
                count = _cells(px - mid * uy, py + mid * ux, px + v[i, 0] - mid * uy,
                               py + v[i, 1] + mid * ux, x0, y0, size, nx, ny,
                               0.5 * depth + margin, buf)
                for c in range(count):
                    for m in range(cell_first[base + buf[c]], cell_first[base + buf[c] + 1]):
                        ok, lo, hi = _extent_edge(members[m], px, py, ux, uy, length, edges)
                        if ok:
                            top, bottom = max(top, hi), min(bottom, lo)
                if (top >= near) if sign > 0 else (bottom <= near):
                    break
                far = near
        n_max[i], n_min[i] = top, bottom
    return n_max, n_min


@njit(cache=True)
def pair_depth_indexed(p: np.ndarray, v: np.ndarray, zone: np.ndarray, convex: np.ndarray,
                       first: np.ndarray, lines: np.ndarray, edges: np.ndarray,
                       frames: np.ndarray, center: np.ndarray, floor: np.ndarray,
                       top: np.ndarray, grid_of: np.ndarray, grid_f: np.ndarray,
                       grid_i: np.ndarray, cell_first: np.ndarray, members: np.ndarray,
                       long_first: np.ndarray, longs: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """pair_depth with the zones that have an edge grid (``grid_of`` (Z,), −1: none) first
    asked whether the segment stays out (_stays_out: depth 0, t NaN, as the full kernel
    gives) through their grids; the others, and the segments that may enter, as there."""
    n = len(zone)
    three = p.shape[1] == 3
    depth, t_out = np.zeros(n), np.full(n, np.nan)
    E = _most_edges(first)
    alpha, beta, events = np.empty(E + 2), np.empty(E + 2), np.empty((4, E))
    stamp, buf = _index_scratch(edges, grid_i)
    met = np.empty(E, dtype=np.int64)
    tick = 0
    for i in range(n):
        k = zone[i]
        g = grid_of[k]
        pz = p[i, 2] if three else 0.0
        vz = v[i, 2] if three else 0.0
        if g >= 0:
            out = _stays_out(p[i, 0], p[i, 1], v[i, 0], v[i, 1], g, edges, grid_f, grid_i,
                             cell_first, members, long_first, longs, stamp, tick, buf)
            tick += 2
            if out:
                continue
            if not convex[k]:
                depth[i], t_out[i], tick = _general_grid(
                    p[i, 0], p[i, 1], pz, v[i, 0], v[i, 1], vz, k, g, three, first, edges,
                    frames, floor, top, events, grid_f, grid_i, cell_first, members,
                    long_first, longs, stamp, tick, buf, met)
                continue
        depth[i], t_out[i] = _pair(p[i, 0], p[i, 1], pz, v[i, 0], v[i, 1], vz, k, three,
                                   convex, first, lines, edges, frames, center, floor, top,
                                   alpha, beta, events)
    return depth, t_out


@njit(cache=True)
def depth_sum_indexed(starts: np.ndarray, steps: np.ndarray, convex: np.ndarray,
                      first: np.ndarray, lines: np.ndarray, edges: np.ndarray,
                      frames: np.ndarray, center: np.ndarray, radius: np.ndarray,
                      box: np.ndarray, floor: np.ndarray, top: np.ndarray,
                      grid_of: np.ndarray, grid_f: np.ndarray, grid_i: np.ndarray,
                      cell_first: np.ndarray, members: np.ndarray, long_first: np.ndarray,
                      longs: np.ndarray) -> np.ndarray:
    """depth_sum with the zones that have an edge grid first asked whether the segment stays
    out (as pair_depth_indexed): one zone of 100 000 edges costs the cells a segment passes,
    not every edge, for each segment beside it."""
    M = starts.shape[1]
    three = starts.shape[0] == 3
    out = np.zeros(M)
    E = _most_edges(first)
    alpha, beta, events = np.empty(E + 2), np.empty(E + 2), np.empty((4, E))
    stamp, buf = _index_scratch(edges, grid_i)
    met = np.empty(E, dtype=np.int64)
    tick = 0
    Z = len(radius)
    near = np.empty(Z, dtype=np.bool_)
    center_x, center_y = center[:, 0].copy(), center[:, 1].copy()
    radius2 = radius * radius
    for m in range(M):
        px, py, vx, vy = starts[0, m], starts[1, m], steps[0, m], steps[1, m]
        pz = starts[2, m] if three else 0.0
        vz = steps[2, m] if three else 0.0
        x0, x1 = min(px, px + vx), max(px, px + vx)
        y0, y1 = min(py, py + vy), max(py, py + vy)
        z0, z1 = min(pz, pz + vz), max(pz, pz + vz)
        inv = 1.0 / max(vx * vx + vy * vy, 1e-300)
        for k in range(Z):  # the prefilter of depth_sum
            cx, cy = center_x[k] - px, center_y[k] - py
            t = min(max((cx * vx + cy * vy) * inv, 0.0), 1.0)
            dx, dy = cx - t * vx, cy - t * vy
            near[k] = (box[0, k] <= x1) & (box[1, k] >= x0) & (box[2, k] <= y1) \
                & (box[3, k] >= y0) & (dx * dx + dy * dy <= radius2[k]) \
                & (z1 > floor[k]) & (z0 < top[k])
        for k in range(Z):
            if not near[k]:
                continue
            g = grid_of[k]
            if g >= 0:
                stays = _stays_out(px, py, vx, vy, g, edges, grid_f, grid_i, cell_first,
                                   members, long_first, longs, stamp, tick, buf)
                tick += 2
                if stays:
                    continue
                if not convex[k]:
                    d, _, tick = _general_grid(px, py, pz, vx, vy, vz, k, g, three, first,
                                               edges, frames, floor, top, events, grid_f,
                                               grid_i, cell_first, members, long_first,
                                               longs, stamp, tick, buf, met)
                    out[m] += d
                    continue
            out[m] += _pair(px, py, pz, vx, vy, vz, k, three, convex, first, lines, edges,
                            frames, center, floor, top, alpha, beta, events)[0]
    return out
