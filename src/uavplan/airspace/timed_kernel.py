"""Compiled (numba) kernels of :mod:`.timed`: the closest approach of space-time segments to
moving round threats over their active windows (exact: the relative motion is linear between
consecutive knots of the track and the segment, so the squared distance is a quadratic per
piece, minimised in closed form), and Eq. 7's threat term with the threat where it is at each
sample's time. Imported lazily, compiled on first use and cached next to this file."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .zone_kernel import _most_edges, _pair

#: Samples of Eq. 7 whose 1/d⁴ share one division in linear_fused (its block kernel is written
#: out for 4): a product of 4 values of
#: d⁴ ∈ [MIN_THREAT_DISTANCE⁴, (1e10 m)⁴] = [1e-24, 1e40] stays a normal float.
SAMPLE_BLOCK = 4


@njit(cache=True, error_model="numpy", inline="always")
def _position(times: np.ndarray, pos: np.ndarray, lo: int, hi: int, t: float,
              out: np.ndarray) -> int:
    """The threat's position at time t into ``out`` (3,) (knots lo:hi; held before the first
    and after the last); returns the index j of the piece [times[j], times[j + 1]] holding t
    (lo − 1 before the first knot, hi − 1 after the last)."""
    if t <= times[lo] or hi - lo == 1:
        for d in range(3):
            out[d] = pos[lo, d]
        return lo - 1 if t < times[lo] else lo
    if t >= times[hi - 1]:
        for d in range(3):
            out[d] = pos[hi - 1, d]
        return hi - 1
    a, b = lo, hi - 1  # times[a] < t < times[b]
    while b - a > 1:
        m = (a + b) // 2
        if times[m] <= t:
            a = m
        else:
            b = m
    f = (t - times[a]) / (times[b] - times[a])
    for d in range(3):
        out[d] = pos[a, d] + f * (pos[b, d] - pos[a, d])
    return a


@njit(cache=True, error_model="numpy", inline="always")
def _closest(px: float, py: float, pz: float, vx: float, vy: float, vz: float, t0: float,
             t1: float, s: float, e: float, times: np.ndarray, pos: np.ndarray, lo: int,
             hi: int, sphere: bool, c: np.ndarray) -> float:
    """Squared closest distance between the segment (flown t0 → t1) and the threat over the
    time interval [s, e] ⊂ [t0, t1], piece by piece between the track's knots."""
    dt = t1 - t0
    inv = 1.0 / dt if dt > 0 else 0.0
    best = np.inf
    a = s
    while True:
        j = _position(times, pos, lo, hi, a, c)
        # the end of this piece: the next knot after a, or e
        b = e
        if j + 1 < hi and times[j + 1] > a:
            b = min(e, times[j + 1])
        # threat velocity over [a, b]
        wx = wy = wz = 0.0
        if lo <= j < hi - 1 and times[j + 1] > times[j]:
            span = times[j + 1] - times[j]
            wx = (pos[j + 1, 0] - pos[j, 0]) / span
            wy = (pos[j + 1, 1] - pos[j, 1]) / span
            wz = (pos[j + 1, 2] - pos[j, 2]) / span
        u = (a - t0) * inv
        rx = px + u * vx - c[0]
        ry = py + u * vy - c[1]
        rz = (pz + u * vz - c[2]) if sphere else 0.0
        qx = vx * inv - wx
        qy = vy * inv - wy
        qz = (vz * inv - wz) if sphere else 0.0
        q2 = qx * qx + qy * qy + qz * qz
        tau = 0.0
        if q2 > 0.0:
            tau = min(max(-(rx * qx + ry * qy + rz * qz) / q2, 0.0), b - a)
        dx, dy, dz = rx + tau * qx, ry + tau * qy, rz + tau * qz
        best = min(best, dx * dx + dy * dy + dz * dz)
        if b >= e:
            return best
        a = b


@njit(cache=True, error_model="numpy")
def round_depth(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                times: np.ndarray, pos: np.ndarray, first: np.ndarray, radius: np.ndarray,
                sphere: np.ndarray, windows: np.ndarray, exact_pairs: bool = True
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (M,) the Σ over threats of max(radius − closest approach while active, 0),
    and per (segment, threat) (M, K) radius − closest approach (−inf: never active; without
    ``exact_pairs`` also where the segment's box and the box of the threat's whole track,
    widened by its radius, are apart: the pair adds nothing to the sum, which stays
    bit-identical). With the error model "numpy" and _position, _closest inlined: 50 threats
    on 4-knot tracks within 8 m of a point each (half of them windowed), paper-2d, N = 90:
    8.9–9.0k → 11.3–11.6k paths/s (old and new taking turns; tracks across the whole field:
    8–9k → 10.5–10.7k)."""
    M, K, W = len(t0), len(radius), windows.shape[1]
    total = np.zeros(M)
    pair = np.full((M, K), -np.inf)
    c = np.empty(3)
    reach = np.empty((K, 6))  # the tracks' boxes widened by the radii: x0, x1, y0, y1, z0, z1
    for k in range(K):
        for d in range(3):
            lo, hi = np.inf, -np.inf
            for j in range(first[k], first[k + 1]):
                lo, hi = min(lo, pos[j, d]), max(hi, pos[j, d])
            reach[k, 2 * d], reach[k, 2 * d + 1] = lo - radius[k], hi + radius[k]
    for m in range(M):
        x0, x1 = min(p[m, 0], p[m, 0] + v[m, 0]), max(p[m, 0], p[m, 0] + v[m, 0])
        y0, y1 = min(p[m, 1], p[m, 1] + v[m, 1]), max(p[m, 1], p[m, 1] + v[m, 1])
        z0, z1 = min(p[m, 2], p[m, 2] + v[m, 2]), max(p[m, 2], p[m, 2] + v[m, 2])
        for k in range(K):
            if not exact_pairs and ((x0 > reach[k, 1]) | (x1 < reach[k, 0]) | (y0 > reach[k, 3])
                                    | (y1 < reach[k, 2]) | (sphere[k] & ((z0 > reach[k, 5])
                                                                        | (z1 < reach[k, 4])))):
                continue
            best = np.inf
            for w in range(W):
                s = max(t0[m], windows[k, w, 0])
                e = min(t1[m], windows[k, w, 1])
                if s > e:
                    continue
                best = min(best, _closest(p[m, 0], p[m, 1], p[m, 2], v[m, 0], v[m, 1],
                                          v[m, 2], t0[m], t1[m], s, e, times, pos, first[k],
                                          first[k + 1], sphere[k], c))
            if best < np.inf:
                gap = radius[k] - math.sqrt(best)
                pair[m, k] = gap
                if gap > 0.0:
                    total[m] += gap
    return total, pair


@njit(cache=True, error_model="numpy")
def round_cost(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
               length: np.ndarray, fractions: np.ndarray, min_distance: float,
               times: np.ndarray, pos: np.ndarray, first: np.ndarray, radius: np.ndarray,
               sphere: np.ndarray, windows: np.ndarray, factor: np.ndarray) -> np.ndarray:
    """Eq. 7 per segment (M,): length/S · Σ_s Σ_k factor_k / d_k⁴ at the samples p + f_s·v,
    time t0 + f_s·(t1 − t0), over the threats active then (d clamped at min_distance)."""
    M, K, W, S = len(t0), len(radius), windows.shape[1], len(fractions)
    out = np.zeros(M)
    c = np.empty(3)
    floor2 = min_distance * min_distance
    for m in range(M):
        acc = 0.0
        for i in range(S):
            f = fractions[i]
            t = t0[m] + f * (t1[m] - t0[m])
            qx, qy, qz = p[m, 0] + f * v[m, 0], p[m, 1] + f * v[m, 1], p[m, 2] + f * v[m, 2]
            for k in range(K):
                active = False
                for w in range(W):
                    if windows[k, w, 0] <= t <= windows[k, w, 1]:
                        active = True
                        break
                if not active:
                    continue
                _position(times, pos, first[k], first[k + 1], t, c)
                dx, dy = qx - c[0], qy - c[1]
                d2 = dx * dx + dy * dy
                if sphere[k]:
                    d2 += (qz - c[2]) * (qz - c[2])
                d2 = max(d2, floor2)
                acc += factor[k] / (d2 * d2)
        out[m] = acc * length[m] / S
    return out


@njit(cache=True, error_model="numpy")
def linear_depth(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                 start: np.ndarray, velocity: np.ndarray, radius: np.ndarray,
                 sphere: np.ndarray) -> np.ndarray:
    """Σ over always-active threats moving at constant velocity (position start + t·velocity)
    of max(radius − closest approach, 0) per segment (M,): one closed-form quadratic per pair,
    threats outer and segments inner so that the inner loop is branch-free (rows (3, M))."""
    M, K = p.shape[1], len(radius)
    out = np.zeros(M)
    inv = np.empty(M)
    for m in range(M):
        dt = t1[m] - t0[m]
        inv[m] = 1.0 / dt if dt > 0 else 0.0
    for k in range(K):
        cx, cy, cz = start[k, 0], start[k, 1], start[k, 2]
        wx, wy, wz = velocity[k, 0], velocity[k, 1], velocity[k, 2]
        zs = 1.0 if sphere[k] else 0.0
        r = radius[k]
        for m in range(M):
            a = t0[m]
            rx = p[0, m] - cx - wx * a
            ry = p[1, m] - cy - wy * a
            rz = (p[2, m] - cz - wz * a) * zs
            qx = v[0, m] * inv[m] - wx
            qy = v[1, m] * inv[m] - wy
            qz = (v[2, m] * inv[m] - wz) * zs
            q2 = qx * qx + qy * qy + qz * qz
            dot = rx * qx + ry * qy + rz * qz
            tau = min(max(-dot / max(q2, 1e-300), 0.0), t1[m] - a)
            dx, dy, dz = rx + tau * qx, ry + tau * qy, rz + tau * qz
            gap = r - math.sqrt(dx * dx + dy * dy + dz * dz)
            out[m] += max(gap, 0.0)
    return out


@njit(cache=True, fastmath=True, error_model="numpy")
def linear_cost(q: np.ndarray, t: np.ndarray, start: np.ndarray, velocity: np.ndarray,
                factor: np.ndarray, sphere: np.ndarray, min_distance: float) -> np.ndarray:
    """Σ_k factor_k / d_k⁴ at sample points q (3, n) taken at times t (n,), threats at
    start + t·velocity (always active), d clamped at min_distance."""
    n, K = len(t), len(factor)
    out = np.zeros(n)
    floor2 = min_distance * min_distance
    for k in range(K):
        cx, cy, cz = start[k, 0], start[k, 1], start[k, 2]
        wx, wy, wz = velocity[k, 0], velocity[k, 1], velocity[k, 2]
        zs = 1.0 if sphere[k] else 0.0
        f = factor[k]
        for j in range(n):
            dx = q[0, j] - cx - wx * t[j]
            dy = q[1, j] - cy - wy * t[j]
            dz = (q[2, j] - cz - wz * t[j]) * zs
            d2 = max(dx * dx + dy * dy + dz * dz, floor2)
            out[j] += f / (d2 * d2)
    return out


@njit(cache=True, error_model="numpy")
def polygon_depth(starts: np.ndarray, steps: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                  windows: np.ndarray, convex: np.ndarray, first: np.ndarray,
                  lines: np.ndarray, edges: np.ndarray, frames: np.ndarray,
                  center: np.ndarray, radius: np.ndarray, box: np.ndarray, floor: np.ndarray,
                  top: np.ndarray) -> np.ndarray:
    """Σ over timed polygonal zones of each segment's largest depth over its active parts
    (M,), segments as rows (dim, M): the pairs whose times meet a window, whose boxes meet and
    that pass within the zone's bounding circle (and band), each active part measured by the
    static exact kernel.

    Zones outer: one branch-free (vectorised) pass over the segments marks those inside the
    zone's space-time box (its box × the hull of its windows), then only those are tested
    exactly: the same pairs and sums, in the same order, as testing every pair in turn
    (bit-identical), 0.37 → 0.18 ms on bench/time.py's 50 zones × 1 890 segments, of whose
    pairs 1.6 % pass the box (collecting the marked indices in the same pass: 0.40 ms)."""
    M = starts.shape[1]
    three = starts.shape[0] == 3
    out = np.zeros(M)
    E = _most_edges(first)
    alpha, beta, events = np.empty(E + 2), np.empty(E + 2), np.empty((4, E))
    Z, W = windows.shape[0], windows.shape[1]
    x0, x1, y0, y1 = np.empty(M), np.empty(M), np.empty(M), np.empty(M)
    for m in range(M):
        x0[m] = min(starts[0, m], starts[0, m] + steps[0, m])
        x1[m] = max(starts[0, m], starts[0, m] + steps[0, m])
        y0[m] = min(starts[1, m], starts[1, m] + steps[1, m])
        y1[m] = max(starts[1, m], starts[1, m] + steps[1, m])
    near = np.empty(M, dtype=np.bool_)
    for k in range(Z):
        lo, hi = np.inf, -np.inf
        for w in range(W):
            lo, hi = min(lo, windows[k, w, 0]), max(hi, windows[k, w, 1])
        bx0, bx1, by0, by1 = box[0, k], box[1, k], box[2, k], box[3, k]
        for m in range(M):
            near[m] = ((max(t0[m], lo) <= min(t1[m], hi)) & (bx0 <= x1[m]) & (bx1 >= x0[m])
                       & (by0 <= y1[m]) & (by1 >= y0[m]))
        for m in range(M):
            if not near[m]:
                continue
            a, b = t0[m], t1[m]
            active = False
            for w in range(W):
                if max(a, windows[k, w, 0]) <= min(b, windows[k, w, 1]):
                    active = True
                    break
            if not active:
                continue
            px, py, vx, vy = starts[0, m], starts[1, m], steps[0, m], steps[1, m]
            pz = starts[2, m] if three else 0.0
            vz = steps[2, m] if three else 0.0
            if not ((min(pz, pz + vz) < top[k]) & (max(pz, pz + vz) > floor[k])):
                continue
            cx, cy = center[k, 0] - px, center[k, 1] - py
            f = min(max((cx * vx + cy * vy) * (1.0 / max(vx * vx + vy * vy, 1e-300)), 0.0), 1.0)
            dx, dy = cx - f * vx, cy - f * vy
            if dx * dx + dy * dy > radius[k] * radius[k]:
                continue
            dt = b - a
            best = 0.0
            for w in range(W):
                s, e = max(a, windows[k, w, 0]), min(b, windows[k, w, 1])
                if s > e:
                    continue
                u0 = min(max((s - a) / dt, 0.0), 1.0) if dt > 0 else 0.0
                u1 = min(max((e - a) / dt, 0.0), 1.0) if dt > 0 else 0.0
                d = _pair(px + u0 * vx, py + u0 * vy, pz + u0 * vz, (u1 - u0) * vx,
                          (u1 - u0) * vy, (u1 - u0) * vz, k, three, convex, first, lines,
                          edges, frames, center, floor, top, alpha, beta, events)[0]
                best = max(best, d)
            out[m] += best
    return out


def linear_fused(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                 start: np.ndarray, velocity: np.ndarray, radius: np.ndarray,
                 factor: np.ndarray, sphere: np.ndarray, fractions: np.ndarray,
                 min_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """For always-active threats of constant velocity: per segment (M,) the Σ of max(radius −
    closest approach, 0) and the Σ_s Σ_k factor_k / d_k⁴ at the samples u = fractions (times
    t0 + u·(t1 − t0)). The relative position is r0 + u·d over u ∈ [0, 1] (d = v − w·(t1 − t0)),
    so |r|² = A + 2uB + u²C: the segment enters the disk exactly when its least value on
    [0, 1] is below r² (tested without dividing: (A − r²)·C < B² with −B in (0, C), or an end
    inside), and each sample is a quadratic. Rows (3, M). The first SAMPLE_BLOCK + 1 samples go
    in one pass with the depths, the others one by one: each pass a branch-free loop over the
    segments that LLVM vectorises (0.89–0.98 → 0.37–0.40 ms for 50 threats × 1 890 segments
    × 5 samples, bench/time.py's throughput population, the old kernel timed beside it; the
    depths bit-identical, Eq. 7's term within 5e-11 of the old kernel, which blocked every 4
    samples, and nearer a long-double reference: 5e-12 against 1.1e-11)."""
    M, S = p.shape[1], len(fractions)
    depth, cost = np.zeros(M), np.zeros(M)
    floor2 = min_distance * min_distance
    if S < SAMPLE_BLOCK:
        depth = linear_depth(p, v, t0, t1, start, velocity, radius, sphere)
    else:  # a fifth sample in the same pass, weighed 0 when there is none
        fifth = S > SAMPLE_BLOCK
        _fused_block(p, v, t0, t1, start, velocity, radius, factor, sphere, fractions[:4],
                     fractions[4] if fifth else 0.5, 1.0 if fifth else 0.0, floor2, depth,
                     cost)
    for s in range(min(S, SAMPLE_BLOCK + 1) if S >= SAMPLE_BLOCK else 0, S):
        _fused_one(p, v, t0, t1, start, velocity, factor, sphere, fractions[s], floor2, cost)
    return depth, cost


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _coefficients(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray, m: int,
                  cx: float, cy: float, cz: float, wx: float, wy: float, wz: float,
                  zs: float) -> tuple[float, float, float]:
    """A, B, C of |r0 + u·d|² = A + 2uB + u²C for segment m and a threat at c + t·w (z
    counted when zs is 1)."""
    a, dt = t0[m], t1[m] - t0[m]
    rx, ry = p[0, m] - cx - wx * a, p[1, m] - cy - wy * a
    rz = (p[2, m] - cz - wz * a) * zs
    dx, dy, dz = v[0, m] - wx * dt, v[1, m] - wy * dt, (v[2, m] - wz * dt) * zs
    return (rx * rx + ry * ry + rz * rz, rx * dx + ry * dy + rz * dz,
            dx * dx + dy * dy + dz * dz)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _gap(A: float, B: float, C: float, r: float) -> float:
    """max(r − least |r0 + u·d| over u ∈ [0, 1], 0), 0 unless the segment enters the disk."""
    r2 = r * r
    inside = (min(A, A + 2.0 * B + C) < r2) | ((-B > 0.0) & (-B < C) & ((A - r2) * C < B * B))
    u = min(max(-B / max(C, 1e-300), 0.0), 1.0)
    gap = max(r - math.sqrt(max(A + u * (2.0 * B + u * C), 0.0)), 0.0)
    return gap if inside else 0.0


@njit(cache=True, fastmath=True, error_model="numpy")
def _fused_block(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                 start: np.ndarray, velocity: np.ndarray, radius: np.ndarray,
                 factor: np.ndarray, sphere: np.ndarray, u: np.ndarray, u4: float,
                 w4: float, floor2: float, depth: np.ndarray, cost: np.ndarray) -> None:
    """linear_fused's pass over the first SAMPLE_BLOCK samples u (their 1/x as one fraction:
    one division), a fifth sample u4 weighed w4 (1, or 0 without one) and the depths; threats
    outer. The error model "numpy" (no ZeroDivisionError branch; every divisor here is
    positive) is what lets the loop vectorise: 0.90 → 0.62 ms with the old loops alone; a
    flag choosing whether to add the depths, in the loop, made it 0.45 → 0.68 ms; Eq. 7's
    default 5 samples in this one pass instead of 4 here and one in a pass of its own:
    0.48–0.55 → 0.37–0.40 ms (the old kernel beside them: 0.89–0.98 ms)."""
    M, K = p.shape[1], len(radius)
    u0, u1, u2, u3 = u[0], u[1], u[2], u[3]
    for k in range(K):
        cx, cy, cz = start[k, 0], start[k, 1], start[k, 2]
        wx, wy, wz = velocity[k, 0], velocity[k, 1], velocity[k, 2]
        zs = 1.0 if sphere[k] else 0.0
        f, r = factor[k], radius[k]
        for m in range(M):
            A, B, C = _coefficients(p, v, t0, t1, m, cx, cy, cz, wx, wy, wz, zs)
            B2 = 2.0 * B
            x0 = max(A + u0 * (B2 + u0 * C), floor2)
            x1 = max(A + u1 * (B2 + u1 * C), floor2)
            x2 = max(A + u2 * (B2 + u2 * C), floor2)
            x3 = max(A + u3 * (B2 + u3 * C), floor2)
            x0, x1, x2, x3 = x0 * x0, x1 * x1, x2 * x2, x3 * x3
            num = ((x1 + x0) * x2 + x0 * x1) * x3 + x0 * x1 * x2
            cost[m] += f * num / (x0 * x1 * x2 * x3)
            x4 = max(A + u4 * (B2 + u4 * C), floor2)
            cost[m] += w4 * f / (x4 * x4)
            depth[m] += _gap(A, B, C, r)


@njit(cache=True, fastmath=True, error_model="numpy")
def _fused_one(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
               start: np.ndarray, velocity: np.ndarray, factor: np.ndarray,
               sphere: np.ndarray, u: float, floor2: float, cost: np.ndarray) -> None:
    """linear_fused's pass over one further sample u."""
    M, K = p.shape[1], len(factor)
    for k in range(K):
        cx, cy, cz = start[k, 0], start[k, 1], start[k, 2]
        wx, wy, wz = velocity[k, 0], velocity[k, 1], velocity[k, 2]
        zs = 1.0 if sphere[k] else 0.0
        f = factor[k]
        for m in range(M):
            A, B, C = _coefficients(p, v, t0, t1, m, cx, cy, cz, wx, wy, wz, zs)
            x = max(A + u * (2.0 * B + u * C), floor2)
            cost[m] += f / (x * x)
