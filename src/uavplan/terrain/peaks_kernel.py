"""The compiled (numba) kernels of :class:`.ground.PeaksTerrain`'s clearance: the peaks'
exponentials at a segment's evenly spaced samples, the largest shortfall over them, the same
over the quadratic profile of the common 20-step segments, and the elementwise parts of the
segment bound and the curvature bound.

The values are those of the NumPy versions (PeaksTerrain._sampled_numpy, _bound,
curvature_bound) bit for bit: the same operations in the same order, without contraction into
fused multiply-adds; the sums over the peaks that NumPy takes as matrix products (BLAS, which
round a row by its place in the matrix) stay those products, on the same blocks, rows in place;
the profile's einsum adds peak after peak, as the kernel does (tests/test_workspace.py; np.exp
and the kernels' exp are both libm's wherever NumPy has no AVX512F exp of its own).

Most samples cannot be a segment's largest shortfall, and are skipped: a stretch of PRUNE_SPAN
samples is bounded as a whole (each near peak at its least scaled distance over the stretch,
the peaks far from the whole segment once per segment, exp(−q) bracketed by EXP_TABLE), a
sample by its near peaks alone (bracketed, then exactly); what lies below a shortfall
already sampled on the segment by more than PRUNE_MARGIN of the magnitudes (far above either
side's rounding) is left out, its row of the BLAS product 0. On paper-3d's random
population (N = 90) 6 % of the samples are taken in full, and the clearance took 2264 against
6518 µs per call in NumPy. Imported lazily by ground.py; compiled on first use and cached next
to this file.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: A stretch of samples is skipped when its bound is below a sampled shortfall by more than
#: this fraction of the magnitudes involved (ground, offset, altitude): far above the rounding
#: of either (a few ulps), so a skipped sample can never be the largest.
PRUNE_MARGIN = 1e-9
#: A peak whose scaled squared distance stays above this along a whole segment (its height
#: times exp(−16) ≈ 1e-7 of it, a bound kept as it is) is bounded once per segment, not per
#: stretch.
NEAR = 16.0


@njit(cache=True, inline="always")
def _max(a: float, b: float) -> float:
    """np.maximum's rule: a NaN either side wins, the first on a tie."""
    return a if (a >= b or a != a) else b


#: ground.MIN_CLEARANCE_STEPS (the kernels stay below ground.py, which imports them).
MIN_STEPS = 20
#: Rounding of one double (the screen's tolerances are multiples of it).
EPS = float(np.finfo(np.float64).eps)
#: The screen's safety factor on its rounding estimates (its undecided band stays ~1e-9 m).
SCREEN_SAFETY = 1e3
#: exp(−j / EXP_STEPS) for j = 0 … EXP_STEPS·EXP_SPAN + 1: exp(−q) for q in [j, j + 1]/EXP_STEPS
#: lies between two neighbours (6 % apart), which decides most segments without one exp
#: (the screen of paper-3d's random population at N = 90: 339 → 192 µs, with the peak loop
#: reduced to one quadratic per peak; PeaksTerrain._bound took 356 µs beside it).
EXP_STEPS = 16
EXP_SPAN = 64
EXP_TABLE = np.exp(-np.arange(EXP_STEPS * EXP_SPAN + 2) / EXP_STEPS)


@njit(cache=True, inline="always")
def _exp_bounds(q: float) -> tuple[float, float]:
    """exp(−q) from below and above, q ≥ 0 (EXP_TABLE's neighbours; 0 past EXP_SPAN; the
    loosest pair for a NaN, which the caller tells apart)."""
    if not q < EXP_SPAN:
        return 0.0, EXP_TABLE[-1]
    j = int(max(q, 0.0) * EXP_STEPS)  # (a rounding below 0 is far inside the margins)
    return EXP_TABLE[j + 1], EXP_TABLE[j]


@njit(cache=True, inline="always")
def _peak_bound(a: float, b: float, c: float, d: float, ta: float, tb: float) -> tuple[float,
                                                                                       float]:
    """Least and largest (a + t·b)² + (c + t·d)² over t ∈ [ta, tb] (a peak's scaled squared
    distance along a stretch of segment: least at the foot of the peak's perpendicular)."""
    qa = (a + ta * b) ** 2 + (c + ta * d) ** 2
    qb = (a + tb * b) ** 2 + (c + tb * d) ** 2
    w = b * b + d * d
    low = min(qa, qb)
    if w > 0.0:
        t = min(max(-(a * b + c * d) / w, ta), tb)
        low = min(low, (a + t * b) ** 2 + (c + t * d) ** 2)
    return low, max(qa, qb)


@njit(cache=True)
def sample_exponentials(start: np.ndarray, delta: np.ndarray, steps: np.ndarray,
                        centers: np.ndarray, inverse_spreads: np.ndarray, heights: np.ndarray,
                        base: float, offset: float, span: int, floor: np.ndarray,
                        out: np.ndarray, computed: np.ndarray) -> None:
    """out[q, k] = exp(−(((x − cx_k)·(1/sx_k))² + ((y − cy_k)·(1/sy_k))²)) at the samples
    start + (j / steps)·delta, j = 0 … steps, of each segment, segment after segment — except
    in stretches of ``span`` samples that cannot hold the segment's largest shortfall: their
    bound (the peaks' heights at their least scaled distance over the stretch, less the
    stretch's lowest altitude) lies below a shortfall already sampled on the segment, by more
    than the rounding (PRUNE_MARGIN of the magnitudes). Those rows are 0 and computed[q] False;
    the largest of the others is the largest of all, bit for bit. Stretches below ``floor``
    (per segment; −∞ for none) are skipped too: where the largest lies below it, no sample
    may be computed (and the largest of the computed ones is no longer the largest of all)."""
    K = len(heights)
    scale = abs(base) + abs(offset) + 1.0
    for k in range(K):
        scale += abs(heights[k])
    longest = 0
    for i in range(len(steps)):
        longest = max(longest, steps[i] // span + 1)
    bound = np.empty(longest)
    near = np.empty(K, dtype=np.int64)
    is_near = np.empty(K, dtype=np.bool_)
    alpha, beta, gamma, foot = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
    scaled = np.empty(K)
    q0 = 0
    for i in range(len(steps)):
        n = steps[i]
        sx, sy, sz = start[i, 0], start[i, 1], start[i, 2]
        dx, dy, dz = delta[i, 0], delta[i, 1], delta[i, 2]
        margin = PRUNE_MARGIN * (scale + max(abs(sz), abs(sz + dz)))
        far, count = base, 0  # peaks far from the whole segment: bounded once for all stretches
        for k in range(K):
            ix, iy = inverse_spreads[k, 0], inverse_spreads[k, 1]
            low = _peak_bound((sx - centers[k, 0]) * ix, dx * ix, (sy - centers[k, 1]) * iy,
                              dy * iy, 0.0, 1.0)[0]
            is_near[k] = not (heights[k] >= 0.0 and low > NEAR)
            if is_near[k]:
                # q(t) = γ + t·(β + α·t), least at t* (clipped to each stretch below)
                a, b = (sx - centers[k, 0]) * ix, dx * ix
                c, d = (sy - centers[k, 1]) * iy, dy * iy
                alpha[count], beta[count] = b * b + d * d, 2.0 * (a * b + c * d)
                gamma[count] = a * a + c * c
                foot[count] = -(a * b + c * d) / alpha[count] if alpha[count] > 0.0 else 0.0
                near[count] = k
                count += 1
            else:
                far += heights[k] * _exp_bounds(low)[1]
        stretches = n // span + 1
        first = 0
        for r in range(stretches):
            ja, jb = r * span, min(r * span + span - 1, n)
            ta, tb = ja / n, jb / n
            ground = far
            for c in range(count):
                k = near[c]
                if heights[k] >= 0.0:
                    tm = min(max(foot[c], ta), tb)
                    ground += heights[k] * _exp_bounds(gamma[c] + tm * (beta[c] + alpha[c] * tm))[1]
                else:  # a pit: lowest at the farthest point
                    high = max(gamma[c] + ta * (beta[c] + alpha[c] * ta),
                               gamma[c] + tb * (beta[c] + alpha[c] * tb))
                    ground += heights[k] * _exp_bounds(high)[0]
            bound[r] = ground + offset - min(sz + ta * dz, sz + tb * dz)
            if bound[r] > bound[first]:
                first = r
        best = -math.inf
        level = floor[i]  # what a sample must reach to matter: max(best, floor)
        for pick in range(stretches + 1):  # the most promising stretch first, then in order
            r = first if pick == 0 else pick - 1
            if pick > 0 and r == first:
                continue
            ja, jb = r * span, min(r * span + span - 1, n)
            skip = bound[r] + margin < level - margin
            for j in range(ja, jb + 1):
                q = q0 + j
                computed[q] = not skip
                if skip:
                    for k in range(K):
                        out[q, k] = 0.0
                    continue
                t = j / n
                x = sx + t * dx
                y = sy + t * dy
                z = sz + t * dz
                partial = far  # the sample's bound: the near peaks bracketed, the far ones bounded
                for c in range(count):
                    k = near[c]
                    u = (x - centers[k, 0]) * inverse_spreads[k, 0]
                    v = (y - centers[k, 1]) * inverse_spreads[k, 1]
                    scaled[c] = u * u + v * v
                    below, above = _exp_bounds(scaled[c])
                    partial += heights[k] * (above if heights[k] >= 0.0 else below)
                if partial + offset - z + margin < level - margin:
                    computed[q] = False
                    for k in range(K):
                        out[q, k] = 0.0
                    continue
                partial = far  # the near peaks exactly
                for c in range(count):
                    k = near[c]
                    e = math.exp(-scaled[c])
                    out[q, k] = e
                    partial += e * heights[k]
                if partial + offset - z + margin < level - margin:
                    computed[q] = False
                    for k in range(K):
                        out[q, k] = 0.0
                    continue
                total = 0.0
                for k in range(K):
                    if not is_near[k]:
                        u = (x - centers[k, 0]) * inverse_spreads[k, 0]
                        v = (y - centers[k, 1]) * inverse_spreads[k, 1]
                        out[q, k] = math.exp(-(u * u + v * v))
                    total += out[q, k] * heights[k]
                best = max(best, base + total + offset - z)
                level = floor[i] if floor[i] > best else best
        q0 += n + 1


@njit(cache=True)
def largest_shortfall(start: np.ndarray, delta: np.ndarray, steps: np.ndarray,
                      peak_sum: np.ndarray, computed: np.ndarray, base: float, offset: float,
                      out: np.ndarray) -> None:
    """out[i] = max over segment i's computed samples of (base + peak_sum) + offset − z,
    peak_sum the peaks' heights summed at the samples of sample_exponentials (same order);
    −∞ where none was computed (all below the segment's floor)."""
    q = 0
    for i in range(len(steps)):
        n = steps[i]
        best = 0.0
        found = False
        for j in range(n + 1):
            if computed[q]:
                t = j / n
                value = base + peak_sum[q] + offset - (start[i, 2] + t * delta[i, 2])
                best = value if not found else _max(best, value)
                found = True
            q += 1
        out[i] = best if found else -math.inf


@njit(cache=True)
def profile_shortfall(A: np.ndarray, B: np.ndarray, C: np.ndarray, t: np.ndarray,
                      heights: np.ndarray, base: float, offset: float, z: np.ndarray,
                      dz: np.ndarray, span: int, floor: np.ndarray, out: np.ndarray) -> None:
    """out[m] = max over the fractions t of base + Σ_k h_k·exp(−((A t + B) t + C)) + offset −
    (z + t·dz) for segment m, the peaks' scaled squared distances A t² + B t + C (M, K);
    stretches of ``span`` fractions are skipped as in sample_exponentials, and those below
    ``floor[m]`` (−∞ where none is wanted; out[m] is −∞ where no sample reached it)."""
    K, T = len(heights), len(t)
    scale = abs(base) + abs(offset) + 1.0
    for k in range(K):
        scale += abs(heights[k])
    stretches = (T + span - 1) // span
    bound = np.empty(stretches)
    near = np.empty(K, dtype=np.int64)
    foot, exps, scaled = np.empty(K), np.empty(K), np.empty(K)
    is_near = np.empty(K, dtype=np.bool_)
    for m in range(A.shape[0]):
        margin = PRUNE_MARGIN * (scale + max(abs(z[m]), abs(z[m] + dz[m])))
        far, count = base, 0
        for k in range(K):
            a, b, c = A[m, k], B[m, k], C[m, k]
            low = min(c, a + b + c)
            if a > 0.0:
                tm = min(max(-b / (2.0 * a), 0.0), 1.0)
                low = min(low, (a * tm + b) * tm + c)
            is_near[k] = not (heights[k] >= 0.0 and low > NEAR)
            if is_near[k]:
                foot[count] = min(max(-b / (2.0 * a), 0.0), 1.0) if a > 0.0 else 0.0
                near[count] = k
                count += 1
            else:
                far += heights[k] * _exp_bounds(low)[1]
        first = 0
        for r in range(stretches):
            ja, jb = r * span, min(r * span + span, T) - 1
            ta, tb = t[ja], t[jb]
            ground = far
            for i in range(count):
                k = near[i]
                a, b, c = A[m, k], B[m, k], C[m, k]
                if heights[k] >= 0.0:
                    tm = min(max(foot[i], ta), tb)
                    ground += heights[k] * _exp_bounds((a * tm + b) * tm + c)[1]
                else:  # a pit: lowest at the farthest point
                    high = max((a * ta + b) * ta + c, (a * tb + b) * tb + c)
                    ground += heights[k] * _exp_bounds(high)[0]
            bound[r] = ground + offset - min(z[m] + ta * dz[m], z[m] + tb * dz[m])
            if bound[r] > bound[first]:
                first = r
        best = 0.0
        found = False
        level = floor[m]  # what a sample must reach to matter: max(best, floor)
        for pick in range(stretches + 1):
            r = first if pick == 0 else pick - 1
            if pick > 0 and r == first:
                continue
            if bound[r] + margin < level - margin:
                continue
            for j in range(r * span, min(r * span + span, T)):
                height = z[m] + t[j] * dz[m]
                partial = far  # the sample's bound: the near peaks bracketed, the far ones bounded
                for i in range(count):
                    k = near[i]
                    e = A[m, k] * t[j]
                    e += B[m, k]
                    e *= t[j]
                    e += C[m, k]
                    scaled[i] = e
                    below, above = _exp_bounds(e)
                    partial += heights[k] * (above if heights[k] >= 0.0 else below)
                if partial + offset - height + margin < level - margin:
                    continue
                partial = far  # the near peaks exactly
                for i in range(count):
                    k = near[i]
                    exps[k] = math.exp(-scaled[i])
                    partial += exps[k] * heights[k]
                if partial + offset - height + margin < level - margin:
                    continue
                total = 0.0
                for k in range(K):  # peak after peak, as einsum adds them
                    if not is_near[k]:
                        e = A[m, k] * t[j]
                        e += B[m, k]
                        e *= t[j]
                        e += C[m, k]
                        exps[k] = math.exp(-e)
                    total += exps[k] * heights[k]
                value = base + total + offset - height
                best = value if not found else _max(best, value)
                found = True
                level = floor[m] if floor[m] > best else best
        out[m] = best if found else -math.inf


@njit(cache=True, inline="always")
def _min(a: float, b: float) -> float:
    """np.minimum's rule: a NaN either side wins, the first on a tie."""
    return a if (a <= b or a != a) else b


@njit(cache=True, inline="always")
def _least_on_segment(a: float, b: float, c: float) -> tuple[float, float]:
    """The least of a t² + b t + c over t ∈ [0, 1] as PeaksTerrain._bound computes it, and
    its value at t = 0 and 1's larger: np.clip(−b / max(2a, 1e-300), 0, 1) and minima."""
    q0, q1 = c, a + b + c
    t = _min(_max(-b / _max(2.0 * a, 1e-300), 0.0), 1.0)
    return _min(c + t * (b + a * t), _min(q0, q1)), _max(q0, q1)


@njit(cache=True)
def bound_exponentials(A: np.ndarray, B: np.ndarray, C: np.ndarray, heights: np.ndarray,
                       out: np.ndarray) -> None:
    """PeaksTerrain._bound's exp(−q) (M, K): q the least scaled squared distance to a peak
    along the segment (the largest, for a pit)."""
    for m in range(A.shape[0]):
        for k in range(A.shape[1]):
            low, high = _least_on_segment(A[m, k], B[m, k], C[m, k])
            out[m, k] = math.exp(-(low if heights[k] >= 0 else high))


@njit(cache=True)
def curvature_terms(A: np.ndarray, B: np.ndarray, C: np.ndarray, delta: np.ndarray,
                    out: np.ndarray) -> None:
    """PeaksTerrain.curvature_bound's γ·g(q_min) (M, K), before the sum over |heights|."""
    for m in range(A.shape[0]):
        length2 = _max(delta[m, 0] ** 2 + delta[m, 1] ** 2, 1e-300)
        for k in range(A.shape[1]):
            q = _max(_least_on_segment(A[m, k], B[m, k], C[m, k])[0], 0.0)
            g = 2.0 if q <= 1.0 else 4.0 * q * math.exp(-q)
            out[m, k] = A[m, k] / length2 * g


@njit(cache=True)
def curvature_rows(A: np.ndarray, B: np.ndarray, C: np.ndarray, delta: np.ndarray,
                   rows: np.ndarray, out: np.ndarray) -> None:
    """curvature_terms where ``rows`` is True, 0 elsewhere (the product with |heights| then
    rounds each wanted row as over the whole matrix: a row's sum depends on its place only)."""
    for m in range(A.shape[0]):
        if not rows[m]:
            for k in range(A.shape[1]):
                out[m, k] = 0.0
            continue
        length2 = _max(delta[m, 0] ** 2 + delta[m, 1] ** 2, 1e-300)
        for k in range(A.shape[1]):
            q = _max(_least_on_segment(A[m, k], B[m, k], C[m, k])[0], 0.0)
            g = 2.0 if q <= 1.0 else 4.0 * q * math.exp(-q)
            out[m, k] = A[m, k] / length2 * g


@njit(cache=True)
def screen_segments(start: np.ndarray, delta: np.ndarray, centers: np.ndarray,
                    inverse_spreads: np.ndarray, heights: np.ndarray, base: float,
                    offset: float, resolution: float, state: np.ndarray, steps: np.ndarray,
                    spacing2: np.ndarray, floor: np.ndarray) -> None:
    """For segments start + t·delta (M, 3): state[m] = 0 where the peaks' upper bound along
    the segment (PeaksTerrain._bound's, here from each peak's distance directly, without the
    BLAS products) + offset lies below its lowest point by more than both computations'
    rounding, 1 where above by more, 2 where rounding cannot tell (or NaN). Where not 0 also
    the segment's clearance_steps, its squared sample spacing (horizontal / steps)², and
    floor[m] ≤ −(its interpolation error bound, from an upper bound of
    PeaksTerrain.curvature_bound's value by 1e-6 of it and its rounding). The bound's
    exponentials are bracketed by EXP_TABLE first, and taken only where that leaves the
    verdict open."""
    K = len(heights)
    reach_x, reach_y, widest_x, widest_y = 0.0, 0.0, 0.0, 0.0
    for k in range(K):
        reach_x, reach_y = max(reach_x, abs(centers[k, 0])), max(reach_y, abs(centers[k, 1]))
        widest_x = max(widest_x, inverse_spreads[k, 0])
        widest_y = max(widest_y, inverse_spreads[k, 1])
    least, qs, upper = np.empty(K), np.empty(K), np.empty(K)
    for m in range(start.shape[0]):
        sx, sy, sz = start[m, 0], start[m, 1], start[m, 2]
        dx, dy, dz = delta[m, 0], delta[m, 1], delta[m, 2]
        lowest = min(sz, sz + dz)
        # PeaksTerrain._quadratic expands each peak's scaled squared distance in the
        # coordinates: its rounding is within this of the distance (for every peak)
        wx = (abs(sx) + reach_x + abs(dx)) * widest_x
        wy = (abs(sy) + reach_y + abs(dy)) * widest_y
        room = 32.0 * EPS * (wx * wx + wy * wy)
        high_sum, low_sum, size, nan = base, base, abs(base), False
        for k in range(K):
            ix, iy = inverse_spreads[k, 0], inverse_spreads[k, 1]
            a, b = (sx - centers[k, 0]) * ix, dx * ix
            c, d = (sy - centers[k, 1]) * iy, dy * iy
            w = b * b + d * d
            t = min(max(-(a * b + c * d) / w, 0.0), 1.0) if w > 0.0 else 0.0
            u, v = a + t * b, c + t * d
            low = u * u + v * v  # the least on the segment (a convex quadratic in t)
            h = heights[k]
            if h >= 0.0:
                q = low
            else:  # a pit is lowest at the segment's farther end
                q = max(a * a + c * c, (a + b) * (a + b) + (c + d) * (c + d))
            nan |= q != q
            below, above = _exp_bounds(q)
            high_sum += h * (above if h >= 0.0 else below)
            low_sum += h * (below if h >= 0.0 else above)
            size += abs(h) * above
            least[k], qs[k], upper[k] = low, q, above
        tol = SCREEN_SAFETY * (size * (2.0 * room + 4.0 * EPS)
                               + (K + 4) * EPS * (size + abs(offset) + abs(lowest)))
        if nan or lowest != lowest:  # NaN in, NaN out: the exact bound's own verdict
            state[m] = 2
            steps[m], spacing2[m], floor[m] = 0, math.nan, math.nan
            continue
        if high_sum + offset - lowest < -tol:
            state[m] = 0
            continue
        if low_sum + offset - lowest > tol:
            state[m] = 1
        else:  # the brackets leave it open: the exponentials themselves
            ground = base
            for k in range(K):
                ground += heights[k] * math.exp(-qs[k])
            gap = ground + offset - lowest
            state[m] = 0 if gap < -tol else (1 if gap > tol else 2)
            if state[m] == 0:
                continue
        length2 = max(dx * dx + dy * dy, 1e-300)
        m2 = 0.0
        for k in range(K):
            q = max(least[k], 0.0)
            if q <= 1.0 + room or room > 0.1:
                g = 2.0  # g's largest value (4q·e^{−q} ≤ 4/e elsewhere)
            else:  # 4q·e^{−q} decreases past q = 1: at q − room at most e^{room} times larger
                e = upper[k] if heights[k] >= 0.0 else _exp_bounds(q)[1]
                g = min(2.0, 4.0 * q * e * (1.0 + 2.0 * room))
            ex, ey = dx * inverse_spreads[k, 0], dy * inverse_spreads[k, 1]
            m2 += abs(heights[k]) * ((ex * ex + ey * ey) / length2) * g
        horizontal = math.hypot(dx, dy)  # np.hypot's and clearance_steps' values
        steps[m] = max(MIN_STEPS, int(math.ceil(horizontal / resolution)))
        spacing = horizontal / steps[m]
        spacing2[m] = spacing * spacing
        floor[m] = -(m2 * (1.0 + 1e-6)) * spacing2[m] / 8.0


@njit(cache=True)
def monomials(start: np.ndarray, delta: np.ndarray, ma: np.ndarray, mb: np.ndarray,
              mc: np.ndarray) -> None:
    """The rows of PeaksTerrain._quadratic's three monomial matrices (M, 2), (M, 4), (M, 5)
    in one pass: (dx², dy²), (sx·dx, dx, sy·dy, dy), (sx², sx, sy², sy, 1)."""
    for m in range(start.shape[0]):
        sx, sy, dx, dy = start[m, 0], start[m, 1], delta[m, 0], delta[m, 1]
        ma[m, 0], ma[m, 1] = dx * dx, dy * dy
        mb[m, 0], mb[m, 1], mb[m, 2], mb[m, 3] = sx * dx, dx, sy * dy, dy
        mc[m, 0], mc[m, 1], mc[m, 2], mc[m, 3], mc[m, 4] = sx * sx, sx, sy * sy, sy, 1.0
