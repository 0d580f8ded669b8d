"""Ground height models behind one interface: ``height(x, y)``, ``resolution`` and ``bounds``.

The planner only ever asks for the ground height at arrays of horizontal points, so flat ground,
the analytic peaks of the paper's 3D scenario and real DEM rasters (see :mod:`uavplan.dem`) are
interchangeable.
"""

from __future__ import annotations

import itertools
import math
import sys
import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Terrain(Protocol):
    """Ground height z(x, y) in the scenario's local metric frame."""

    #: Horizontal spacing (metres) at which the terrain must be sampled to see its features.
    resolution: float

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at points (x, y) of any broadcastable shapes."""
        ...


@runtime_checkable
class SegmentBounds(Protocol):
    """Optional fast paths of a terrain for whole segments, used by the clearance check and the
    potential field's ground push when a terrain offers them (analytic peaks do)."""

    #: Work per sample point relative to a plain lookup, for sizing evaluation blocks.
    complexity: int

    def upper_bound_along(self, start: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """An upper bound of the ground height anywhere on each segment (M,)."""
        ...

    def low_segments(self, start: np.ndarray, delta: np.ndarray, lowest: np.ndarray,
                     offset: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segments that may pass below ground + offset, and their ground at fractions t."""
        ...


@runtime_checkable
class SegmentClearance(Protocol):
    """Terrains that answer the clearance of whole segments themselves: exactly (flat ground,
    bilinear rasters) or provably conservatively (analytic peaks)."""

    def segment_shortfall(self, start: np.ndarray, delta: np.ndarray, offset: float
                          ) -> np.ndarray:
        """For segments start + t·delta (M, 3), t ∈ [0, 1]: the largest ground + offset − z
        anywhere along each (M,); ≤ 0 when the segment clears the ground by offset."""
        ...


#: At least this many steps per segment where the clearance is sampled.
MIN_CLEARANCE_STEPS = 20
#: The fractions of the common 20-step segments' samples (read-only; np.linspace's values).
_PROFILE_FRACTIONS = np.linspace(0.0, 1.0, MIN_CLEARANCE_STEPS + 1)
_PROFILE_FRACTIONS.flags.writeable = False
#: Refinement factor of the samples of a segment whose conservative bound is undecided.
REFINE = 8
#: Samples per stretch that the peaks' clearance bounds as a whole and skips when it cannot
#: hold a segment's largest shortfall (terrain.peaks_kernel): 4 ran the random population of
#: paper-3d 1.5 % faster than 8 and 20 % faster than 16 (2, with more bounds, 40 % slower).
PRUNE_SPAN = 4
#: Clearance samples the NumPy version takes in a process before the compiled one takes over
#: (at once if numba is loaded already). Loading numba and the kernels costs ~0.7–0.9 s of CPU,
#: what NumPy spends on about this many samples (~0.2 µs each): a one-off plan over the peaks
#: (paper-3d's default plan: 0.47 million samples) never pays for numba, a long run pays once,
#: and neither pays more than about twice the better choice.
COMPILE_AFTER_SAMPLES = 4_000_000
_numpy_samples = [0]  # clearance samples taken in NumPy so far in this process


def compiled_sampling(samples: int) -> bool:
    """Whether to take these peaks-clearance samples compiled (see COMPILE_AFTER_SAMPLES);
    counts them when not."""
    if "numba" in sys.modules or _numpy_samples[0] >= COMPILE_AFTER_SAMPLES:
        return True
    _numpy_samples[0] += samples
    return False


def segment_shortfall(terrain: Terrain, start: np.ndarray, delta: np.ndarray, offset: float
                      ) -> np.ndarray:
    """The largest ground + offset − z along each segment (M, 3): the terrain's own answer when
    it declares SegmentClearance, else samples at a spacing ≤ min(length/20, resolution)
    (exact only at the samples)."""
    if isinstance(terrain, SegmentClearance):
        return terrain.segment_shortfall(start, delta, offset)
    steps = clearance_steps(np.hypot(delta[:, 0], delta[:, 1]), terrain.resolution)
    return sampled_shortfall(terrain, start, delta, offset, steps)


def positive_shortfall(terrain: Terrain, start: np.ndarray, delta: np.ndarray, offset: float
                       ) -> np.ndarray:
    """max(segment_shortfall, 0): how far each segment (M, 3) comes below ground + offset
    (0 where it clears), through the terrain's own faster way when it has one."""
    if isinstance(terrain, PeaksTerrain):
        return terrain.positive_shortfall(start, delta, offset)
    return np.maximum(segment_shortfall(terrain, start, delta, offset), 0.0)


def smooth_shortfall(terrain: Terrain, start: np.ndarray, delta: np.ndarray, offset: float
                     ) -> np.ndarray:
    """A stand-in for segment_shortfall that local refinement can follow: the exact answer
    where the terrain gives one without jumps (flat ground, bilinear rasters), over analytic
    peaks the largest of fixed samples plus the interpolation error bound (never below the
    conservative check, without its refinements and shortcuts, which jump), else samples at
    a spacing ≤ min(length/20, resolution/2)."""
    horizontal = np.hypot(delta[:, 0], delta[:, 1])
    if isinstance(terrain, PeaksTerrain):
        if len(terrain.heights) == 0:
            return terrain.segment_shortfall(start, delta, offset)
        steps = clearance_steps(horizontal, terrain.resolution)
        m2 = terrain.curvature_bound(start[:, :2], delta[:, :2])
        return terrain._sampled(start, delta, offset, steps) + m2 * (horizontal / steps) ** 2 / 8
    if isinstance(terrain, SegmentClearance):
        return terrain.segment_shortfall(start, delta, offset)
    steps = clearance_steps(horizontal, terrain.resolution / 2)
    return sampled_shortfall(terrain, start, delta, offset, steps)


def clearance_steps(horizontal: np.ndarray, resolution: float) -> np.ndarray:
    """Sample steps per segment: MIN_CLEARANCE_STEPS, more where the terrain's resolution asks."""
    steps = np.full(len(horizontal), MIN_CLEARANCE_STEPS, dtype=np.int64)
    if math.isfinite(resolution):
        steps = np.maximum(steps, np.ceil(horizontal / resolution).astype(np.int64))
    return steps


def sampled_shortfall(terrain: Terrain, start: np.ndarray, delta: np.ndarray, offset: float,
                      steps: np.ndarray, block_points: int = 2 ** 16) -> np.ndarray:
    """max over steps + 1 evenly spaced samples (ends included) of ground + offset − z, per
    segment; ragged step counts are laid end to end in blocks of about block_points samples."""
    worst = np.empty(len(start))
    block = np.cumsum(steps + 1) // max(1, block_points)
    for b in np.unique(block):
        group = np.flatnonzero(block == b)
        counts = steps[group] + 1
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        index = np.repeat(group, counts)
        t = (np.arange(counts.sum()) - np.repeat(first, counts)) / np.repeat(steps[group], counts)
        pts = start[index] + t[:, None] * delta[index]
        shortfall = terrain.height(pts[:, 0], pts[:, 1]) + offset - pts[:, 2]
        worst[group] = np.maximum.reduceat(shortfall, first)
    return worst


def complexity(terrain: Terrain) -> int:
    """Work per sample point of a terrain (1 unless it declares SegmentBounds)."""
    return terrain.complexity if isinstance(terrain, SegmentBounds) else 1


@dataclass(frozen=True)
class FlatTerrain:
    """Flat ground at a constant height (the default of a 3D scenario without terrain)."""

    base: float = 0.0
    resolution: float = math.inf
    bounds: tuple[float, float, float, float] | None = None

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Constant height, shaped like the broadcast of x and y."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return np.full(x.shape, self.base)

    def segment_shortfall(self, start: np.ndarray, delta: np.ndarray, offset: float
                          ) -> np.ndarray:
        """Exact: a segment is lowest at one of its ends."""
        return self.base + offset - np.minimum(start[:, 2], start[:, 2] + delta[:, 2])


#: Elements of one (points, peaks) temporary in PeaksTerrain.height.
_PEAK_BLOCK = 2 ** 18


@dataclass(frozen=True, eq=False)
class PeaksTerrain:
    """Sum of Gaussian peaks: z = base + Σ h·exp(−((x−cx)/sx)² − ((y−cy)/sy)²)."""

    base: float
    centers: np.ndarray  # (K, 2)
    heights: np.ndarray  # (K,)
    spreads: np.ndarray  # (K, 2)
    bounds: tuple[float, float, float, float] | None = None

    @property
    def resolution(self) -> float:
        """A fifth of the narrowest spread: linear interpolation between samples misses < 2% of a peak."""
        if len(self.heights) == 0:
            return math.inf
        return float(np.min(self.spreads)) / 5.0

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at points of any broadcastable shapes; the (points, peaks) temporaries
        are taken in blocks, so memory stays linear in the points whatever the peak count."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = x.shape
        xf, yf = x.ravel(), y.ravel()
        if xf.size * max(1, len(self.heights)) <= _PEAK_BLOCK:
            return self._height(xf, yf).reshape(shape)
        out = np.empty(xf.size)
        step = max(1, _PEAK_BLOCK // max(1, len(self.heights)))
        for s in range(0, xf.size, step):
            out[s:s + step] = self._height(xf[s:s + step], yf[s:s + step])
        return out.reshape(shape)

    def _height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at flat arrays of points (peaks on a trailing axis)."""
        x = x[:, None]
        y = y[:, None]
        u = (x - self.centers[:, 0]) * (1.0 / self.spreads[:, 0])
        v = (y - self.centers[:, 1]) * (1.0 / self.spreads[:, 1])
        # In place: this runs on every clearance sample of every candidate path.
        np.multiply(u, u, out=u)
        np.multiply(v, v, out=v)
        np.add(u, v, out=u)
        np.negative(u, out=u)
        np.exp(u, out=u)
        return self.base + u @ self.heights

    @property
    def complexity(self) -> int:
        """Work per sample point (the number of peaks), for sizing evaluation blocks."""
        return max(1, len(self.heights))

    @cached_property
    def _weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Matrices that turn per-segment monomials into A, B, C of _quadratic by one matmul each."""
        ix2, iy2 = (1.0 / self.spreads[:, 0]) ** 2, (1.0 / self.spreads[:, 1]) ** 2
        cx, cy = self.centers[:, 0], self.centers[:, 1]
        wa = np.vstack([ix2, iy2])
        wb = 2.0 * np.vstack([ix2, -cx * ix2, iy2, -cy * iy2])
        wc = np.vstack([ix2, -2 * cx * ix2, iy2, -2 * cy * iy2, cx * cx * ix2 + cy * cy * iy2])
        return wa, wb, wc

    def _quadratic(self, start: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, ...]:
        """Scaled squared distance to each peak along segments: A t² + B t + C, each (M, K).

        With u = (x − cx)/sx and v = (y − cy)/sy along start + t·delta, expanded into monomials
        of the segment's coordinates so that each coefficient is one small matrix product.
        """
        wa, wb, wc = self._weights
        sx, sy, dx, dy = start[:, 0], start[:, 1], delta[:, 0], delta[:, 1]
        A = np.column_stack([dx * dx, dy * dy]) @ wa
        B = np.column_stack([sx * dx, dx, sy * dy, dy]) @ wb
        C = np.column_stack([sx * sx, sx, sy * sy, sy, np.ones_like(sx)]) @ wc
        return A, B, C

    def _quadratic_compiled(self, start: np.ndarray, delta: np.ndarray
                            ) -> tuple[np.ndarray, ...]:
        """_quadratic's values (the same matrix products of the same monomials), its monomials
        filled by one kernel (segments (M, ≥ 2)): 839 random segments 61 → 30 µs."""
        from . import peaks_kernel

        M = len(start)
        ma, mb, mc = np.empty((M, 2)), np.empty((M, 4)), np.empty((M, 5))
        peaks_kernel.monomials(start, delta, ma, mb, mc)
        wa, wb, wc = self._weights
        return ma @ wa, mb @ wb, mc @ wc

    def height_along(self, start: np.ndarray, delta: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Ground height at start + t·delta for M segments (M, 2) and T fractions → (M, T)."""
        return self._profile(self._quadratic(start, delta), t)

    def _profile(self, quad: tuple[np.ndarray, ...], t: np.ndarray) -> np.ndarray:
        A, B, C = quad
        e = A[..., None] * t  # (M, K, T): (A t + B) t + C, in place (one temporary, not three)
        e += B[..., None]
        e *= t
        e += C[..., None]
        np.negative(e, out=e)
        np.exp(e, out=e)
        return self.base + np.einsum("mkt,k->mt", e, self.heights)

    def upper_bound_along(self, start: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """An upper bound of the ground height anywhere on each segment (M,)."""
        return self._bound(self._quadratic(start, delta))

    def _bound(self, quad: tuple[np.ndarray, ...]) -> np.ndarray:
        A, B, C = quad
        if compiled_sampling(0):  # the same exp(−q), one pass instead of ten: 410 → 336 µs
            # for paper-3d's 1890 segments at N = 90
            from . import peaks_kernel

            exps = np.empty(A.shape)
            peaks_kernel.bound_exponentials(A, B, C, self.heights, exps)
            return self.base + exps @ self.heights
        q0, q1 = C, A + B + C
        t_min = np.clip(-B / np.maximum(2.0 * A, 1e-300), 0.0, 1.0)
        q_min = np.minimum(C + t_min * (B + A * t_min), np.minimum(q0, q1))
        # A positive peak is highest where the scaled distance is least; a pit at its far end.
        q = np.where(self.heights >= 0, q_min, np.maximum(q0, q1))
        return self.base + np.exp(-q) @ self.heights

    def _segment_block(self, per_segment: int) -> int:
        """Segments per block so that (segments, peaks, per_segment) temporaries stay within
        _PEAK_BLOCK elements (one block at the usual population sizes)."""
        return max(1, _PEAK_BLOCK // (self.complexity * max(1, per_segment)))

    def low_segments(self, start: np.ndarray, delta: np.ndarray, lowest: np.ndarray,
                     offset: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segments whose lowest point may come below ground + offset, and their ground at t;
        in blocks of segments, so memory stays linear in the segments."""
        step = self._segment_block(len(t))
        if len(start) <= step:
            return self._low_segments(start, delta, lowest, offset, t)
        parts = [self._low_segments(start[s:s + step], delta[s:s + step], lowest[s:s + step],
                                    offset, t) for s in range(0, len(start), step)]
        todo = np.concatenate([idx + s for (idx, _), s in zip(parts, range(0, len(start), step),
                                                               strict=True)])
        return todo, np.concatenate([ground for _, ground in parts])

    def _low_segments(self, start: np.ndarray, delta: np.ndarray, lowest: np.ndarray,
                      offset: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """low_segments of one block."""
        quad = self._quadratic(start, delta)
        todo = np.flatnonzero(lowest < self._bound(quad) + offset)
        return todo, self._profile(tuple(q[todo] for q in quad), t)

    def curvature_bound(self, start: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """An upper bound of |d²h/ds²| along each segment (M,), s the horizontal arc length.

        For one peak h = H·exp(−q), q = u² + v² quadratic along the segment with q'' = 2γ,
        γ = (e_x/s_x)² + (e_y/s_y)² (e the unit direction): h'' = H·e^{−q}(q'² − q'') and
        q'² ≤ 4qγ, so |h''| ≤ |H|·γ·e^{−q}·max(4q, 2) ≤ |H|·γ·g(q_min) with g = 2 for q_min ≤ 1
        and 4·q_min·e^{−q_min} beyond (where 4q·e^{−q} decreases), q_min the least q on the
        segment. Summed over the peaks.
        """
        A, B, C = self._quadratic(start, delta)
        if compiled_sampling(0):  # the same terms, one pass instead of a dozen: 411 → 357 µs
            from . import peaks_kernel

            terms = np.empty(A.shape)
            peaks_kernel.curvature_terms(A, B, C, np.ascontiguousarray(delta), terms)
            return terms @ np.abs(self.heights)
        t = np.clip(-B / np.maximum(2.0 * A, 1e-300), 0.0, 1.0)
        q_min = np.maximum(np.minimum(C + t * (B + A * t), np.minimum(C, A + B + C)), 0.0)
        g = np.where(q_min <= 1.0, 2.0, 4.0 * q_min * np.exp(-q_min))
        length2 = delta[:, 0] ** 2 + delta[:, 1] ** 2
        gamma = A / np.maximum(length2, 1e-300)[:, None]  # A = |delta|²·γ
        return (gamma * g) @ np.abs(self.heights)

    def segment_shortfall(self, start: np.ndarray, delta: np.ndarray, offset: float
                          ) -> np.ndarray:
        """_segment_shortfall in blocks of segments, so that the (segments, peaks) temporaries
        stay within _PEAK_BLOCK elements whatever the path length and the peak count."""
        step = self._segment_block(1)
        if len(start) <= step:
            return self._segment_shortfall(start, delta, offset)
        return np.concatenate([self._segment_shortfall(start[s:s + step], delta[s:s + step],
                                                       offset)
                               for s in range(0, len(start), step)])

    def _segment_shortfall(self, start: np.ndarray, delta: np.ndarray, offset: float
                           ) -> np.ndarray:
        """Provably conservative: where the samples show no shortfall, the largest sampled
        value plus the linear-interpolation error bound M2·Δ²/8 (M2 from curvature_bound, Δ the
        horizontal sample spacing), with the samples refined REFINE-fold where that bound
        leaves the verdict open; where a sample already falls short, that largest sample (the
        segment is infeasible either way). Segments the peaks' upper bound proves clear take
        that bound's (negative) value. So a positive shortfall anywhere on the segment never
        comes out ≤ 0."""
        if len(self.heights) == 0:
            return self.base + offset - np.minimum(start[:, 2], start[:, 2] + delta[:, 2])
        horizontal = np.hypot(delta[:, 0], delta[:, 1])
        lowest = np.minimum(start[:, 2], start[:, 2] + delta[:, 2])
        out = self.upper_bound_along(start[:, :2], delta[:, :2]) + offset - lowest
        todo = np.flatnonzero(out > 0.0)
        if len(todo) == 0:
            return out
        a, d = start[todo], delta[todo]
        steps = clearance_steps(horizontal[todo], self.resolution)
        m2 = self.curvature_bound(a[:, :2], d[:, :2])
        error = m2 * (horizontal[todo] / steps) ** 2 / 8.0
        worst = self._sampled(a, d, offset, steps)
        open_ = np.flatnonzero((worst < 0.0) & (worst + error >= 0.0))
        if len(open_):
            steps[open_] *= REFINE
            error[open_] /= REFINE ** 2
            worst[open_] = self._sampled(a[open_], d[open_], offset, steps[open_])
        out[todo] = np.where(worst >= 0.0, worst, worst + error)
        return out

    def positive_shortfall(self, start: np.ndarray, delta: np.ndarray, offset: float
                           ) -> np.ndarray:
        """max(segment_shortfall, 0) bit for bit (what the cost model sums), in the same
        blocks; compiled, it skips the work whose outcome cannot change a positive value."""
        if len(self.heights) == 0 or not compiled_sampling(0):
            return np.maximum(self.segment_shortfall(start, delta, offset), 0.0)
        step = self._segment_block(1)
        return np.concatenate([self._positive_shortfall(start[s:s + step], delta[s:s + step],
                                                        offset)
                               for s in range(0, len(start), step)])

    def _positive_shortfall(self, start: np.ndarray, delta: np.ndarray, offset: float
                            ) -> np.ndarray:
        """positive_shortfall of one block, compiled. _segment_shortfall's steps on the same
        rows (each BLAS product over the same matrix, so that every row that matters rounds
        as it did), less what cannot matter once negative values are 0:

        - the bound that picks the segments to sample comes from peaks_kernel.screen_segments
          (no BLAS; the exact bound only for rows it cannot tell, ~never);
        - a segment's samples are taken only down to the floor −(its interpolation error's
          upper bound): a largest sample below it leaves a negative value (0);
        - the exact curvature bound only for segments whose largest sample lies between that
          floor and 0, and refined samples only down to their own floor.

        Paper-3d's random population at N = 90 (one process, the old cost model beside, CPU
        time): the evaluation 41.6 → 38.0 µs/path with the screen's first version, 37.4 →
        32.5 with its exponentials bracketed by a table, new/old 0.842 → 0.827 with the
        screen giving each segment's steps and floor (and _quadratic_compiled)."""
        from . import peaks_kernel

        M = len(start)
        start, delta = np.ascontiguousarray(start), np.ascontiguousarray(delta)
        state, steps = np.empty(M, dtype=np.int8), np.empty(M, dtype=np.int64)
        spacing2, floor = np.empty(M), np.empty(M)
        peaks_kernel.screen_segments(start, delta, self.centers, self._inverse_spreads,
                                     self.heights, float(self.base), float(offset),
                                     self.resolution, state, steps, spacing2, floor)
        out = np.zeros(M)
        unsure = np.flatnonzero(state == 2)
        if len(unsure):  # within rounding of the bound (or NaN): _segment_shortfall's verdict
            lowest = np.minimum(start[:, 2], start[:, 2] + delta[:, 2])
            bound = self.upper_bound_along(start[:, :2], delta[:, :2]) + offset - lowest
            state[unsure] = bound[unsure] > 0.0
            out[unsure] = np.maximum(bound[unsure], 0.0)  # 0 (or NaN) unless sampled below
        todo = np.flatnonzero(state == 1)
        if len(todo) == 0:
            return out
        a, d = start[todo], delta[todo]
        steps, spacing2, floor = steps[todo], spacing2[todo], floor[todo]
        worst = self._sampled_compiled(a, d, offset, steps, floor)
        error = np.zeros(len(todo))
        near = (worst < 0.0) & (worst >= floor)  # where the exact error decides
        if near.any():
            A, B, C = self._quadratic_compiled(a, d)
            terms = np.empty(A.shape)
            peaks_kernel.curvature_rows(A, B, C, d, near, terms)
            m2 = terms @ np.abs(self.heights)
            error[near] = m2[near] * spacing2[near] / 8.0
            open_ = np.flatnonzero(near & (worst + error >= 0.0))
            if len(open_):
                steps[open_] *= REFINE
                error[open_] /= REFINE ** 2
                worst[open_] = self._sampled_compiled(a[open_], d[open_], offset, steps[open_],
                                                      -error[open_])
        out[todo] = np.maximum(np.where(worst >= 0.0, worst, worst + error), 0.0)
        return out

    def _sampled(self, start: np.ndarray, delta: np.ndarray, offset: float, steps: np.ndarray
                 ) -> np.ndarray:
        """sampled_shortfall, with the common 20-step segments through the quadratic profile:
        in NumPy, or compiled once the process has sampled enough (compiled_sampling; the
        same values bit for bit either way)."""
        if compiled_sampling(int(np.sum(steps)) + len(steps)):
            return self._sampled_compiled(start, delta, offset, steps)
        return self._sampled_numpy(start, delta, offset, steps)

    def _sampled_numpy(self, start: np.ndarray, delta: np.ndarray, offset: float,
                       steps: np.ndarray) -> np.ndarray:
        """_sampled in NumPy: the 20-step segments through height_along, the others through
        sampled_shortfall."""
        worst = np.empty(len(start))
        regular = np.flatnonzero(steps == MIN_CLEARANCE_STEPS)
        t = np.linspace(0.0, 1.0, MIN_CLEARANCE_STEPS + 1)
        step = max(1, 2 ** 16 // (len(t) * self.complexity))
        for s in range(0, len(regular), step):  # blocks keep (segments, peaks, t) in cache
            idx = regular[s:s + step]
            ground = self.height_along(start[idx, :2], delta[idx, :2], t)
            worst[idx] = np.max(ground + offset - (start[idx, None, 2] + t * delta[idx, None, 2]),
                                axis=1)
        longer = np.flatnonzero(steps != MIN_CLEARANCE_STEPS)
        if len(longer):
            worst[longer] = sampled_shortfall(self, start[longer], delta[longer], offset,
                                              steps[longer], 2 ** 16 // self.complexity)
        return worst

    def _sampled_compiled(self, start: np.ndarray, delta: np.ndarray, offset: float,
                          steps: np.ndarray, floor: np.ndarray | None = None) -> np.ndarray:
        """_sampled through terrain.peaks_kernel: one pass per segment, stretches that cannot
        hold its largest shortfall skipped. With the compiled bounds, paper-3d's clearance at
        N = 90 took 2264 against 6518 µs per call in NumPy (interleaved, one process).
        ``floor`` (per segment): stretches below it skipped too; where the largest shortfall
        lies below it, the value returned is below it too, but not that largest."""
        from . import peaks_kernel  # here, not at the top: numba takes tenths of a second to import

        if floor is None:
            floor = np.full(len(start), -np.inf)
        worst = np.empty(len(start))
        regular = np.flatnonzero(steps == MIN_CLEARANCE_STEPS)
        t = _PROFILE_FRACTIONS
        step = max(1, 2 ** 16 // (len(t) * self.complexity))
        for s in range(0, len(regular), step):  # blocks keep (segments, peaks, t) in cache
            idx = regular[s:s + step]
            A, B, C = self._quadratic_compiled(start[idx], delta[idx])
            out = np.empty(len(idx))
            peaks_kernel.profile_shortfall(A, B, C, t, self.heights, float(self.base),
                                           float(offset), start[idx, 2], delta[idx, 2],
                                           PRUNE_SPAN, floor[idx], out)
            worst[idx] = out
        longer = np.flatnonzero(steps != MIN_CLEARANCE_STEPS)
        if len(longer):
            worst[longer] = self._sampled_evenly(start[longer], delta[longer], offset,
                                                 steps[longer], 2 ** 16 // self.complexity,
                                                 floor[longer])
        return worst

    def _sampled_evenly(self, start: np.ndarray, delta: np.ndarray, offset: float,
                        steps: np.ndarray, block_points: int, floor: np.ndarray) -> np.ndarray:
        """sampled_shortfall over the peaks, compiled: the same blocks of segments (so that
        the peaks' sum, a matrix product, rounds as it did) and the same values (at or above
        ``floor``, per segment)."""
        from . import peaks_kernel

        worst = np.empty(len(start))
        start, delta = np.ascontiguousarray(start), np.ascontiguousarray(delta)
        ends = np.cumsum(steps + 1)  # each segment's last sample + 1, counted from the first
        block = ends // max(1, block_points)
        cuts = [0, *(np.flatnonzero(block[1:] != block[:-1]) + 1).tolist(), len(start)]
        for a, b in itertools.pairwise(cuts):
            total = int(ends[b - 1] - (ends[a - 1] if a else 0))
            exps = np.empty((total, len(self.heights)))
            computed = np.empty(total, dtype=np.bool_)
            peaks_kernel.sample_exponentials(start[a:b], delta[a:b], steps[a:b], self.centers,
                                             self._inverse_spreads, self.heights,
                                             float(self.base), float(offset), PRUNE_SPAN,
                                             floor[a:b], exps, computed)
            out = worst[a:b]
            peaks_kernel.largest_shortfall(start[a:b], delta[a:b], steps[a:b],
                                           exps @ self.heights, computed, float(self.base),
                                           float(offset), out)
        return worst

    @cached_property
    def _inverse_spreads(self) -> np.ndarray:
        """1 / spreads (K, 2), as _height scales by them."""
        return np.ascontiguousarray(1.0 / np.asarray(self.spreads, dtype=float))


def low_segments(terrain: Terrain, start: np.ndarray, delta: np.ndarray, lowest: np.ndarray,
                 offset: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of segments (start, delta: (M, 2)) that may pass below ground + offset (their
    lowest altitude is ``lowest``), with the ground at fractions t along each (len, T).

    A terrain may answer this itself (analytic peaks bound each segment exactly and skip the
    rest); otherwise every segment is sampled.
    """
    if isinstance(terrain, SegmentBounds):
        return terrain.low_segments(start, delta, lowest, offset, t)
    ground = terrain.height(start[:, None, 0] + t * delta[:, None, 0],
                            start[:, None, 1] + t * delta[:, None, 1])
    return np.arange(len(start)), ground


#: ground_range's results per terrain object (weakly held), by area and samples: every plan
#: of a 3D scenario builds its encoding's altitude bounds from it (jacksboro: 10 ms of CPU).
_RANGES: weakref.WeakKeyDictionary[Any, dict[tuple[Any, ...], tuple[float, float]]] = \
    weakref.WeakKeyDictionary()


def ground_range(terrain: Terrain, area: tuple[tuple[float, float], tuple[float, float]],
                 samples: int = 201) -> tuple[float, float]:
    """Minimum and maximum ground height over the area, on a grid fine enough for the terrain
    (at most 2001 × 2001 points, taken a few rows at a time); kept per terrain object."""
    key = (tuple(map(tuple, area)), samples)
    try:
        known = _RANGES.setdefault(terrain, {})
    except TypeError:  # a terrain that cannot be weakly referenced or hashed
        return _ground_range(terrain, area, samples)
    if key not in known:
        known[key] = _ground_range(terrain, area, samples)
    return known[key]


def _ground_range(terrain: Terrain, area: tuple[tuple[float, float], tuple[float, float]],
                  samples: int) -> tuple[float, float]:
    """ground_range, computed."""
    (xmin, xmax), (ymin, ymax) = area
    res = terrain.resolution

    def count(span: float) -> int:
        return samples if not math.isfinite(res) else min(2001, max(samples, int(span / res) + 1))

    xs = np.linspace(xmin, xmax, count(xmax - xmin))
    ys = np.linspace(ymin, ymax, count(ymax - ymin))
    lo, hi = math.inf, -math.inf
    rows = max(1, 2 ** 16 // len(xs))
    for s in range(0, len(ys), rows):
        gx, gy = np.meshgrid(xs, ys[s:s + rows])
        z = terrain.height(gx, gy)
        lo, hi = min(lo, float(np.min(z))), max(hi, float(np.max(z)))
    return lo, hi
