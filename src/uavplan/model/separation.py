"""Separation between timed trajectories, exactly: two flights lose separation when, at the
same time, they are closer than the horizontal minimum AND (in 3D) the vertical one.

On every interval between the two flights' merged time breakpoints both move linearly, so
their relative position is linear in time: the vertical gap |dz(t)| is below the minimum on one
sub-interval, and on it the squared horizontal gap is a quadratic whose minimum is exact. This
is the fleet's independent check: it shares nothing with the planner's intent volumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A flight's points (M, dim) at absolute times (M,) in seconds, non-decreasing; before its
    first time and after its last the vehicle is not in the air."""

    name: str
    points: np.ndarray
    times: np.ndarray

    def position(self, t: np.ndarray) -> np.ndarray:
        """Positions (len(t), dim) by linear interpolation (t within the flight's times)."""
        return np.column_stack([np.interp(t, self.times, self.points[:, k])
                                for k in range(self.points.shape[1])])


@dataclass(frozen=True)
class PairSeparation:
    """The closest approach of two flights at equal times: the least horizontal distance while
    vertically within the minimum (inf when never), the time it happens, and whether that is a
    loss of separation."""

    first: str
    second: str
    horizontal_m: float
    vertical_m: float
    time_s: float
    conflict: bool

    def to_dict(self) -> dict[str, object]:
        """JSON form (null for a distance that never comes within the vertical minimum)."""
        finite = math.isfinite(self.horizontal_m)
        return {"flights": [self.first, self.second],
                "min_horizontal_m": self.horizontal_m if finite else None,
                "vertical_m_then": self.vertical_m if finite else None,
                "time_s": self.time_s if finite else None, "conflict": self.conflict}


def pair_separation(a: Trajectory, b: Trajectory, horizontal: float, vertical: float
                    ) -> PairSeparation:
    """The exact closest approach of a and b at equal times (see the module docstring)."""
    lo, hi = max(a.times[0], b.times[0]), min(a.times[-1], b.times[-1])
    none = PairSeparation(a.name, b.name, math.inf, math.inf, math.nan, False)
    if not lo <= hi:
        return none
    t = np.unique(np.concatenate([[lo, hi], a.times[(a.times > lo) & (a.times < hi)],
                                  b.times[(b.times > lo) & (b.times < hi)]]))
    rel = b.position(t) - a.position(t)  # (K, dim) at the breakpoints
    p0, p1 = rel[:-1], rel[1:]
    t0, dt = t[:-1], np.diff(t)
    if rel.shape[1] == 3:  # the sub-interval u in [ulo, uhi] of [0, 1] where |dz| < vertical
        z0, dz = p0[:, 2], p1[:, 2] - p0[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            ua, ub = (-vertical - z0) / dz, (vertical - z0) / dz
        flat = np.abs(dz) <= 1e-300
        ulo = np.where(flat, np.where(np.abs(z0) <= vertical, 0.0, 1.0), np.minimum(ua, ub))
        uhi = np.where(flat, np.where(np.abs(z0) <= vertical, 1.0, 0.0), np.maximum(ua, ub))
    else:
        ulo, uhi = np.zeros(len(p0)), np.ones(len(p0))
    valid = (ulo <= 1.0) & (uhi >= 0.0) & (ulo <= uhi)  # the band meets the interval
    ulo, uhi = np.clip(ulo, 0.0, 1.0), np.clip(uhi, 0.0, 1.0)
    q0, dq = p0[:, :2], (p1 - p0)[:, :2]
    aa = np.einsum("ij,ij->i", dq, dq)
    with np.errstate(divide="ignore", invalid="ignore"):
        ustar = np.where(aa > 0, -np.einsum("ij,ij->i", q0, dq) / aa, 0.0)
    u = np.clip(ustar, ulo, uhi)
    if not valid.any():
        return none
    gap = q0 + u[:, None] * dq
    dist = np.where(valid, np.hypot(gap[:, 0], gap[:, 1]), np.inf)
    k = int(np.argmin(dist))
    vgap = abs(float(p0[k, 2] + u[k] * (p1[k, 2] - p0[k, 2]))) if rel.shape[1] == 3 else 0.0
    when = float(t0[k] + u[k] * dt[k])
    return PairSeparation(a.name, b.name, float(dist[k]), vgap, when,
                          bool(dist[k] < horizontal - 1e-9))


def fleet_separation(trajectories: list[Trajectory], horizontal: float, vertical: float
                     ) -> list[PairSeparation]:
    """Every pair's closest approach (pairs whose times overlap)."""
    out = []
    for i, a in enumerate(trajectories):
        for b in trajectories[i + 1:]:
            sep = pair_separation(a, b, horizontal, vertical)
            if math.isfinite(sep.horizontal_m) or sep.conflict:
                out.append(sep)
    return out
