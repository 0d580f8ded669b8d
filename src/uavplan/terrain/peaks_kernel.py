"""The compiled (numba) kernels of :class:`.ground.PeaksTerrain`'s sampled clearance: the
peaks' exponentials at a segment's evenly spaced samples, the largest shortfall over the
samples, and the same over the quadratic profile of the common 20-step segments.

The arithmetic is that of the NumPy version these replace (PeaksTerrain._height, _profile and
sampled_shortfall): the same operations in the same order, without contraction into fused
multiply-adds, and the sum over the peaks of the plain samples stays NumPy's matrix product
(BLAS; the profile's einsum adds peak after peak, as the kernel does), so the values are the
same bit for bit (tests/test_speed.py; np.exp and the kernel's exp are both libm's wherever
NumPy has no AVX512F exp of its own). One pass over the samples instead of some fifteen NumPy
passes over (samples, peaks) blocks: paper-3d's clearance at N = 90 took ~1/3 of the time.
Imported lazily by ground.py; compiled on first use and cached next to this file.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _max(a: float, b: float) -> float:
    """np.maximum's rule: a NaN either side wins, the first on a tie."""
    return a if (a >= b or a != a) else b


@njit(cache=True)
def sample_exponentials(start: np.ndarray, delta: np.ndarray, steps: np.ndarray,
                        centers: np.ndarray, inverse_spreads: np.ndarray, out: np.ndarray
                        ) -> None:
    """out[q, k] = exp(−(((x − cx_k)·(1/sx_k))² + ((y − cy_k)·(1/sy_k))²)) at the samples
    start + (j / steps)·delta, j = 0 … steps, of each segment, segment after segment."""
    q = 0
    for i in range(len(steps)):
        n = steps[i]
        for j in range(n + 1):
            t = j / n
            x = start[i, 0] + t * delta[i, 0]
            y = start[i, 1] + t * delta[i, 1]
            for k in range(len(centers)):
                u = (x - centers[k, 0]) * inverse_spreads[k, 0]
                v = (y - centers[k, 1]) * inverse_spreads[k, 1]
                out[q, k] = math.exp(-(u * u + v * v))
            q += 1


@njit(cache=True)
def largest_shortfall(start: np.ndarray, delta: np.ndarray, steps: np.ndarray,
                      peak_sum: np.ndarray, base: float, offset: float, out: np.ndarray) -> None:
    """out[i] = max over segment i's samples of (base + peak_sum) + offset − z, peak_sum the
    peaks' heights summed at the samples of sample_exponentials (same order)."""
    q = 0
    for i in range(len(steps)):
        n = steps[i]
        best = 0.0
        for j in range(n + 1):
            t = j / n
            value = base + peak_sum[q] + offset - (start[i, 2] + t * delta[i, 2])
            best = value if j == 0 else _max(best, value)
            q += 1
        out[i] = best


@njit(cache=True)
def profile_shortfall(A: np.ndarray, B: np.ndarray, C: np.ndarray, t: np.ndarray,
                      heights: np.ndarray, base: float, offset: float, z: np.ndarray,
                      dz: np.ndarray, out: np.ndarray) -> None:
    """out[m] = max over the fractions t of base + Σ_k h_k·exp(−((A t + B) t + C)) + offset −
    (z + t·dz) for segment m, the peaks' scaled squared distances A t² + B t + C (M, K)."""
    for m in range(A.shape[0]):
        best = 0.0
        for j in range(len(t)):
            total = 0.0
            for k in range(len(heights)):
                e = A[m, k] * t[j]
                e += B[m, k]
                e *= t[j]
                e += C[m, k]
                total += math.exp(-e) * heights[k]
            value = base + total + offset - (z[m] + t[j] * dz[m])
            best = value if j == 0 else _max(best, value)
        out[m] = best
