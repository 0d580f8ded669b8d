"""Compiled (numba) kernels of :mod:`.timed`: the closest approach of space-time segments to
moving round threats over their active windows (exact: the relative motion is linear between
consecutive knots of the track and the segment, so the squared distance is a quadratic per
piece, minimised in closed form), and Eq. 7's threat term with the threat where it is at each
sample's time. Imported lazily, compiled on first use and cached next to this file."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
