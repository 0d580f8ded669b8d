"""The compiled (numba) kernels of :class:`.dem.RasterTerrain`'s exact segment clearance: the
max-pyramid bound of whole segments, the points of the one-cell steps a segment is cut into,
and the largest shortfall over those steps (the step's bound, then, where it is positive, the
exact maximum of the bilinear surface over the step's three cell pieces).

The algorithm and the arithmetic are those of the NumPy version these replace (see
RasterTerrain.segment_shortfall): the same operations in the same order, without contraction
into fused multiply-adds, so the same values bit for bit (checked on 60 000 random segments
over jacksboro's DEM and two projected rasters, nodata included). The WGS84 inverse that maps
the points to pixels stays in NumPy (its arctan2 is not reproducible bit for bit here). One
pass per segment instead of some sixty NumPy calls over step arrays: jacksboro's default plan
0.50 → 0.37 s CPU. Imported lazily by dem.py; compiled on first use and cached next to this
file.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _max(a: float, b: float) -> float:
    """np.maximum's rule: a NaN either side wins, the first on a tie."""
    return a if (a >= b or a != a) else b


@njit(cache=True, inline="always")
def _min(a: float, b: float) -> float:
    """np.minimum's rule: a NaN either side wins, the first on a tie."""
    return a if (a <= b or a != a) else b


@njit(cache=True)
def segment_bound(col: np.ndarray, row: np.ndarray, flat: np.ndarray, first: np.ndarray,
                  last_row: np.ndarray, widths: np.ndarray, col_max: float, row_max: float
                  ) -> tuple[np.ndarray, bool]:
    """The max-pyramid bound of n segments from their ends' pixel coordinates (col and row:
    the n starts, then the n ends): the largest of the four cells of the first level at which
    the segment's pixel box, widened by one cell down and two up, spans at most 2 × 2 blocks.
    The flag is True if an end is not finite (the bound is then undefined)."""
    n = len(col) // 2
    out = np.empty(n)
    levels = len(widths)
    for i in range(n):
        # the pixel box, floored, widened by one cell down and two up, clipped to the raster
        lc = _min(_max(np.floor(_min(col[i], col[n + i])) + -1.0, 0.0), col_max)
        lr = _min(_max(np.floor(_min(row[i], row[n + i])) + -1.0, 0.0), row_max)
        hc = _min(_max(np.floor(_max(col[i], col[n + i])) + 2.0, 0.0), col_max)
        hr = _min(_max(np.floor(_max(row[i], row[n + i])) + 2.0, 0.0), row_max)
        if lc != lc or lr != lr or hc != hc or hr != hr:
            return out, True
        c0, r0, c1, r1 = int(lc), int(lr), int(hc), int(hr)
        span = max(c1 - c0, r1 - r0) + 1
        level = 0  # the least level with 2^level ≥ span: ceil(log2(span)) in integers
        while (1 << level) < span:
            level += 1
        shift = min(level, levels - 1)
        w = widths[shift]
        c0, r0, c1, r1 = c0 >> shift, r0 >> shift, c1 >> shift, r1 >> shift
        r0 = min(r0, last_row[shift]) * w + first[shift]
        r1 = min(r1, last_row[shift]) * w + first[shift]
        c0, c1 = min(c0, w - 1), min(c1, w - 1)
        best = _max(flat[r0 + c0], flat[r0 + c1])
        best = _max(best, flat[r1 + c0])
        out[i] = _max(best, flat[r1 + c1])
    return out, False


@njit(cache=True)
def step_points(start: np.ndarray, delta: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """(3, Σ(steps + 1)): each segment's points start + (k / steps)·delta, k = 0 … steps,
    segment after segment."""
    total = 0
    for i in range(len(steps)):
        total += steps[i] + 1
    pts = np.empty((3, total))
    q = 0
    for i in range(len(steps)):
        s = steps[i]
        for k in range(s + 1):
            t = k / s
            for c in range(3):
                pts[c, q] = delta[i, c] * t + start[i, c]
            q += 1
    return pts


@njit(cache=True, inline="always")
def _piece(ac: float, ar: float, bc: float, br: float, z: float, span_dz: float,
           grid: np.ndarray, width: int, col_max: float, row_max: float, offset: float
           ) -> float:
    """Largest ground + offset − z over a piece a → b of a step lying in one cell: the
    bilinear surface less the linear z is a quadratic s0 + s1 τ + s2 τ² in τ ∈ [0, 1]."""
    cc = _min(np.floor((ac + bc) * 0.5), col_max)  # the cell, from the piece's midpoint
    cr = _min(np.floor((ar + br) * 0.5), row_max)
    u0, v0 = ac - cc, ar - cr
    du, dv = bc - ac, br - ar
    f = int(cr) * width + int(cc)
    z00 = grid[f]
    z01 = grid[f + 1]
    z10 = grid[f + width]
    ex = z01 - z00
    ey = z10 - z00
    exy = grid[f + width + 1] - z10 - z01 + z00
    s0 = ex * u0 + z00
    s0 += ey * v0
    s0 += (exy * u0) * v0
    s0 += offset
    s0 -= z
    s1 = ex * du
    s1 += ey * dv
    s1 += (u0 * dv + v0 * du) * exy
    s1 -= span_dz
    s2 = (exy * du) * dv
    best = _max((s0 + s1) + s2, s0)
    if s2 < 0.0:
        tau = s1 / (s2 * -2.0)
        if tau > 0.0 and tau < 1.0:
            best = _max(best, ((s2 * tau) + s1) * tau + s0)
    return best


@njit(cache=True, inline="always")
def _step(ac: float, ar: float, az: float, bc: float, br: float, bz: float,
          grid: np.ndarray, width: int, col_max: float, row_max: float, offset: float
          ) -> float:
    """Exact largest ground + offset − z on a straight pixel step a → b of at most one cell:
    cut where it crosses its column and row line into three one-cell pieces (some empty)."""
    dc, dr, dz = bc - ac, br - ar, bz - az
    f0c, f1c = np.floor(ac), np.floor(bc)
    f0r, f1r = np.floor(ar), np.floor(br)
    cut_c = (max(f0c, f1c) - ac) / dc if f0c != f1c else 0.0
    cut_r = (max(f0r, f1r) - ar) / dr if f0r != f1r else 0.0
    lo, hi = _min(cut_c, cut_r), _max(cut_c, cut_r)
    c1, r1, z1 = lo * dc + ac, lo * dr + ar, lo * dz + az
    c2, r2, z2 = hi * dc + ac, hi * dr + ar, hi * dz + az
    c3, r3 = ac + dc, ar + dr
    best = _piece(ac, ar, c1, r1, az, lo * dz, grid, width, col_max, row_max, offset)
    best = _max(best, _piece(c1, r1, c2, r2, z1, (hi - lo) * dz, grid, width, col_max,
                             row_max, offset))
    return _max(best, _piece(c2, r2, c3, r3, z2, (1.0 - hi) * dz, grid, width, col_max,
                             row_max, offset))


@njit(cache=True)
def steps_worst(col: np.ndarray, row: np.ndarray, z: np.ndarray, steps: np.ndarray,
                bound: np.ndarray, grid: np.ndarray, cols: int, width: int, col_max: float,
                row_max: float, offset: float) -> np.ndarray:
    """Per segment (its steps + 1 points consecutive in col, row, z; col and row unclamped) the
    largest shortfall over its steps: a step's bound (``bound``: the pyramid's level 0, the
    highest of the 3 × 3 cell centres from the step's least cell, + offset − its lowest z),
    and where that bound is positive the step's exact maximum. ``grid`` is the elevation
    padded by one column and row, raveled (``width`` = cols + 1)."""
    out = np.empty(len(steps))
    q = 0
    for i in range(len(steps)):
        ac = _min(_max(col[q], 0.0), col_max)
        ar = _min(_max(row[q], 0.0), row_max)
        az = z[q]
        worst = -math.inf
        for _ in range(steps[i]):
            q += 1
            bc = _min(_max(col[q], 0.0), col_max)
            br = _min(_max(row[q], 0.0), row_max)
            bz = z[q]
            # the values are ≥ 0, so int()'s truncation is floor
            cell = int(_min(ar, br)) * cols + int(_min(ac, bc))
            value = bound[cell] + offset - _min(az, bz)
            if value > 0.0:
                value = _step(ac, ar, az, bc, br, bz, grid, width, col_max, row_max, offset)
            worst = _max(worst, value)
            ac, ar, az = bc, br, bz
        out[i] = worst
        q += 1
    return out
