"""Rotated-frame path encoding (Wang et al.'s UCAV bat papers): decision vectors ↔ waypoints.

Waypoint i (1..D) sits at the station start + i/(D+1)·(goal − start) on the horizontal start–goal
axis, moved by an offset o_i along the horizontal normal of that axis; in 3D it also carries its
altitude z_i. The decision vector is (o_1..o_D) in 2D and (o_1..o_D, z_1..z_D) in 3D.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..terrain.ground import ground_range
from .scenario import Scenario


@dataclass(frozen=True, eq=False)
class Encoding:
    """Conversions between decision vectors (N, dims) and paths (N, D+2, dim), plus box bounds."""

    start: np.ndarray  # (dim,)
    goal: np.ndarray  # (dim,)
    count: int  # D, interior waypoints
    axis: np.ndarray  # (2,) unit vector start → goal (horizontal)
    normal: np.ndarray  # (2,) unit normal, axis rotated +90°
    stations: np.ndarray  # (D, 2) the waypoints of the straight path
    lower: np.ndarray  # (dims,)
    upper: np.ndarray  # (dims,)

    @property
    def dim(self) -> int:
        """Spatial dimension of the paths (2 or 3)."""
        return int(self.start.shape[0])

    @property
    def dims(self) -> int:
        """Length of a decision vector."""
        return self.count * (self.dim - 1)

    @classmethod
    def from_scenario(cls, scenario: Scenario, count: int | None = None) -> Encoding:
        """Build the encoding, with offset bounds that keep every station's line inside the area."""
        D = int(scenario.waypoints if count is None else count)
        start = np.asarray(scenario.start, dtype=float)
        goal = np.asarray(scenario.goal, dtype=float)
        delta = goal[:2] - start[:2]
        axis = delta / np.linalg.norm(delta)
        normal = np.array([-axis[1], axis[0]])
        frac = np.arange(1, D + 1) / (D + 1)
        stations = start[:2] + frac[:, None] * delta
        lo, hi = _offset_bounds(stations, normal, scenario.area)
        if scenario.dim == 3:
            ceiling = scenario.constraints.ceiling
            assert ceiling is not None
            ground_min, _ = ground_range(scenario.ground, scenario.area)
            z_lo = min(ground_min + scenario.constraints.min_clearance, ceiling)
            lo = np.concatenate([lo, np.full(D, z_lo)])
            hi = np.concatenate([hi, np.full(D, float(ceiling))])
        return cls(start, goal, D, axis, normal, stations, lo, hi)

    @cached_property
    def _anchors(self) -> np.ndarray:
        """The horizontal points of the zero decision vector (start, stations, goal), rows (2, 1, D+2)."""
        rows = np.empty((2, 1, self.count + 2))
        rows[:, 0, 0], rows[:, 0, -1] = self.start[:2], self.goal[:2]
        rows[:, 0, 1:-1] = self.stations.T
        return rows

    def decode(self, X: np.ndarray) -> np.ndarray:
        """Decision vectors (N, dims) → paths (N, D+2, dim), start and goal included.

        The paths are a view of a coordinate-major (dim, N, D+2) array, the layout the batch
        kernels read one coordinate row at a time. Start and goal take offset 0 (0·normal + start
        is start exactly), so each coordinate is one whole-array product and sum.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        N, D = X.shape[0], self.count
        offsets = np.zeros((N, D + 2))
        offsets[:, 1:-1] = X[:, :D]
        rows = np.empty((self.dim, N, D + 2))
        np.multiply(offsets, self.normal[:, None, None], out=rows[:2])
        rows[:2] += self._anchors
        if self.dim == 3:
            rows[2, :, 0], rows[2, :, -1] = self.start[2], self.goal[2]
            rows[2, :, 1:-1] = X[:, D:]
        return rows.transpose(1, 2, 0)

    def encode(self, paths: np.ndarray) -> np.ndarray:
        """Paths (N, D+2, dim) → decision vectors: each interior waypoint projected on its normal."""
        paths = np.asarray(paths, dtype=float)
        if paths.ndim == 2:
            paths = paths[None]
        inner = paths[:, 1:-1]
        offsets = (inner[..., :2] - self.stations) @ self.normal
        if self.dim == 3:
            return np.concatenate([offsets, inner[..., 2]], axis=1)
        return offsets

    def straight(self) -> np.ndarray:
        """The decision vector of the straight start–goal path (clipped into the bounds)."""
        x = np.zeros(self.dims)
        if self.dim == 3:
            frac = np.arange(1, self.count + 1) / (self.count + 1)
            x[self.count:] = self.start[2] + frac * (self.goal[2] - self.start[2])
        return np.clip(x, self.lower, self.upper)


def _offset_bounds(stations: np.ndarray, normal: np.ndarray,
                   area: tuple[tuple[float, float], tuple[float, float]]) -> tuple[np.ndarray,
                                                                                     np.ndarray]:
    """For each station, the offset interval along the normal that stays inside the rectangle."""
    lo = np.full(len(stations), -np.inf)
    hi = np.full(len(stations), np.inf)
    for axis_index, (amin, amax) in enumerate(area):
        n = normal[axis_index]
        if abs(n) < 1e-12:
            continue
        a = (amin - stations[:, axis_index]) / n
        b = (amax - stations[:, axis_index]) / n
        lo = np.maximum(lo, np.minimum(a, b))
        hi = np.minimum(hi, np.maximum(a, b))
    return lo, hi
