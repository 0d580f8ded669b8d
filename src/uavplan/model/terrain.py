"""Ground height models behind one interface: ``height(x, y)``, ``resolution`` and ``bounds``.

The planner only ever asks for the ground height at arrays of horizontal points, so flat ground,
the analytic peaks of the paper's 3D scenario and real DEM rasters (see :mod:`uavplan.dem`) are
interchangeable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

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
        """Ground height, vectorised over any shape (peaks on a trailing axis)."""
        x = np.asarray(x, dtype=float)[..., None]
        y = np.asarray(y, dtype=float)[..., None]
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

    def height_along(self, start: np.ndarray, delta: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Ground height at start + t·delta for M segments (M, 2) and T fractions → (M, T)."""
        return self._profile(self._quadratic(start, delta), t)

    def _profile(self, quad: tuple[np.ndarray, ...], t: np.ndarray) -> np.ndarray:
        A, B, C = quad
        e = (A[..., None] * t + B[..., None]) * t + C[..., None]  # (M, K, T)
        np.negative(e, out=e)
        np.exp(e, out=e)
        return self.base + np.einsum("mkt,k->mt", e, self.heights)

    def upper_bound_along(self, start: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """An upper bound of the ground height anywhere on each segment (M,)."""
        return self._bound(self._quadratic(start, delta))

    def _bound(self, quad: tuple[np.ndarray, ...]) -> np.ndarray:
        A, B, C = quad
        q0, q1 = C, A + B + C
        t_min = np.clip(-B / np.maximum(2.0 * A, 1e-300), 0.0, 1.0)
        q_min = np.minimum(C + t_min * (B + A * t_min), np.minimum(q0, q1))
        # A positive peak is highest where the scaled distance is least; a pit at its far end.
        q = np.where(self.heights >= 0, q_min, np.maximum(q0, q1))
        return self.base + np.exp(-q) @ self.heights

    def low_segments(self, start: np.ndarray, delta: np.ndarray, lowest: np.ndarray,
                     offset: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Segments whose lowest point may come below ground + offset, and their ground at t."""
        quad = self._quadratic(start, delta)
        todo = np.flatnonzero(lowest < self._bound(quad) + offset)
        return todo, self._profile(tuple(q[todo] for q in quad), t)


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


def ground_range(terrain: Terrain, area: tuple[tuple[float, float], tuple[float, float]],
                 samples: int = 201) -> tuple[float, float]:
    """Minimum and maximum ground height over the area, on a grid fine enough for the terrain."""
    (xmin, xmax), (ymin, ymax) = area
    res = terrain.resolution

    def count(span: float) -> int:
        return samples if not math.isfinite(res) else min(2001, max(samples, int(span / res) + 1))

    nx, ny = count(xmax - xmin), count(ymax - ymin)
    gx, gy = np.meshgrid(np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny))
    z = terrain.height(gx, gy)
    return float(np.min(z)), float(np.max(z))
