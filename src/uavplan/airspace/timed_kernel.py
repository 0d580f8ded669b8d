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

#: Samples of Eq. 7 whose 1/d⁴ share one division in linear_fused: a product of 4 values of
#: d⁴ ∈ [MIN_THREAT_DISTANCE⁴, (1e10 m)⁴] = [1e-24, 1e40] stays a normal float.
SAMPLE_BLOCK = 4


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def round_depth(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                times: np.ndarray, pos: np.ndarray, first: np.ndarray, radius: np.ndarray,
                sphere: np.ndarray, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (M,) the Σ over threats of max(radius − closest approach while active, 0),
    and per (segment, threat) (M, K) radius − closest approach (−inf: never active)."""
    M, K, W = len(t0), len(radius), windows.shape[1]
    total = np.zeros(M)
    pair = np.full((M, K), -np.inf)
    c = np.empty(3)
    for m in range(M):
        for k in range(K):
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


@njit(cache=True)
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


@njit(cache=True, fastmath=False)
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


@njit(cache=True, fastmath=True)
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


@njit(cache=True)
def polygon_depth(starts: np.ndarray, steps: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                  windows: np.ndarray, convex: np.ndarray, first: np.ndarray,
                  lines: np.ndarray, edges: np.ndarray, frames: np.ndarray,
                  center: np.ndarray, radius: np.ndarray, box: np.ndarray, floor: np.ndarray,
                  top: np.ndarray) -> np.ndarray:
    """Σ over timed polygonal zones of each segment's largest depth over its active parts
    (M,), segments as rows (dim, M): the pairs whose times meet a window, whose boxes meet and
    that pass within the zone's bounding circle (and band), each active part measured by the
    static exact kernel."""
    M = starts.shape[1]
    three = starts.shape[0] == 3
    out = np.zeros(M)
    E = _most_edges(first)
    alpha, beta, events = np.empty(E + 2), np.empty(E + 2), np.empty((4, E))
    Z, W = windows.shape[0], windows.shape[1]
    for m in range(M):
        a, b = t0[m], t1[m]
        px, py, vx, vy = starts[0, m], starts[1, m], steps[0, m], steps[1, m]
        pz = starts[2, m] if three else 0.0
        vz = steps[2, m] if three else 0.0
        x0, x1 = min(px, px + vx), max(px, px + vx)
        y0, y1 = min(py, py + vy), max(py, py + vy)
        z0, z1 = min(pz, pz + vz), max(pz, pz + vz)
        inv = 1.0 / max(vx * vx + vy * vy, 1e-300)
        dt = b - a
        for k in range(Z):
            active = False
            for w in range(W):
                if max(a, windows[k, w, 0]) <= min(b, windows[k, w, 1]):
                    active = True
                    break
            if not active:
                continue
            if not ((box[0, k] <= x1) & (box[1, k] >= x0) & (box[2, k] <= y1)
                    & (box[3, k] >= y0) & (z1 > floor[k]) & (z0 < top[k])):
                continue
            cx, cy = center[k, 0] - px, center[k, 1] - py
            f = min(max((cx * vx + cy * vy) * inv, 0.0), 1.0)
            dx, dy = cx - f * vx, cy - f * vy
            if dx * dx + dy * dy > radius[k] * radius[k]:
                continue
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


@njit(cache=True, fastmath=True)
def linear_fused(p: np.ndarray, v: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                 start: np.ndarray, velocity: np.ndarray, radius: np.ndarray,
                 factor: np.ndarray, sphere: np.ndarray, fractions: np.ndarray,
                 min_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """For always-active threats of constant velocity: per segment (M,) the Σ of max(radius −
    closest approach, 0) and the Σ_s Σ_k factor_k / d_k⁴ at the samples u = fractions (times
    t0 + u·(t1 − t0)). The relative position is r0 + u·d over u ∈ [0, 1] (d = v − w·(t1 − t0)),
    so |r|² = A + 2uB + u²C: the segment enters the disk exactly when its least value on
    [0, 1] is below r² (tested without dividing: (A − r²)·C < B² with −B in (0, C), or an end
    inside), and each sample is a quadratic; the samples of a block share one division.
    Rows (3, M); threats outer."""
    M, K, S = p.shape[1], len(radius), len(fractions)
    depth = np.zeros(M)
    cost = np.zeros(M)
    A, B, C = np.empty(M), np.empty(M), np.empty(M)
    num, den = np.empty(M), np.empty(M)
    floor2 = min_distance * min_distance
    for k in range(K):
        cx, cy, cz = start[k, 0], start[k, 1], start[k, 2]
        wx, wy, wz = velocity[k, 0], velocity[k, 1], velocity[k, 2]
        zs = 1.0 if sphere[k] else 0.0
        for m in range(M):
            a, dt = t0[m], t1[m] - t0[m]
            rx, ry = p[0, m] - cx - wx * a, p[1, m] - cy - wy * a
            rz = (p[2, m] - cz - wz * a) * zs
            dx, dy, dz = v[0, m] - wx * dt, v[1, m] - wy * dt, (v[2, m] - wz * dt) * zs
            A[m] = rx * rx + ry * ry + rz * rz
            B[m] = rx * dx + ry * dy + rz * dz
            C[m] = dx * dx + dy * dy + dz * dz
        f = factor[k]
        if f != 0.0:
            # Σ_s 1/x_s as num/den over blocks of SAMPLE_BLOCK samples: multiplications only
            # in the sample loops (they vectorise), one division per block
            for b in range(0, S, SAMPLE_BLOCK):
                num[:] = 0.0
                den[:] = 1.0
                for s in range(b, min(b + SAMPLE_BLOCK, S)):
                    u = fractions[s]
                    for m in range(M):
                        x = max(A[m] + u * (2.0 * B[m] + u * C[m]), floor2)
                        x = x * x
                        num[m] = num[m] * x + den[m]
                        den[m] = den[m] * x
                for m in range(M):
                    cost[m] += f * num[m] / den[m]
        r2 = radius[k] * radius[k]
        for m in range(M):
            end = min(A[m], A[m] + 2.0 * B[m] + C[m])
            interior = (-B[m] > 0.0) & (-B[m] < C[m]) & ((A[m] - r2) * C[m] < B[m] * B[m])
            if (end < r2) | interior:
                u = min(max(-B[m] / max(C[m], 1e-300), 0.0), 1.0)
                d2 = A[m] + u * (2.0 * B[m] + u * C[m])
                depth[m] += max(radius[k] - math.sqrt(max(d2, 0.0)), 0.0)
    return depth, cost
