"""The flight cost and the constraints of a path split into local pieces, for local refinement.

A path's cost J is a sum of per-segment terms (length, threat, fuel per length) and per-point
terms (Eq. 4's altitude term, waypoint form); each constraint is a signed margin (≥ 0 when met)
of one segment (a no-fly zone near it, the climb limit, the ground clearance) or one corner (the
turn radius). Each piece depends on at most three consecutive points, which lets the polish
take every derivative from a handful of batch evaluations (planning/polish.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..airspace.geometry import segment_distance
from ..airspace.zones import PolygonZones
from ..terrain.ground import smooth_shortfall
from .cost import CostModel


@dataclass(frozen=True)
class Pieces:
    """Cost and margins of N paths: per-segment cost (N, S), per-point cost (N, P), margins
    (N, C) in the layout's order."""

    segment_cost: np.ndarray
    point_cost: np.ndarray
    margins: np.ndarray

    @property
    def cost(self) -> np.ndarray:
        """J of each path (N,)."""
        return self.segment_cost.sum(axis=1) + self.point_cost.sum(axis=1)


#: Most polygonal zones a segment keeps a no-fly margin for: its nearest (by their signed
#: margins on the layout's path). Beside 1 000 zones a segment had ~150 within reach, and the
#: polish spent 3.6 of near-1000's 13.7 CPU s on their margins and SLSQP's 3 000 constraints;
#: a zone left out is still checked exactly on the polish's result (planning/polish.py).
SEGMENT_ZONES = 16


def _nearest_pairs(zones: PolygonZones, starts: np.ndarray, steps: np.ndarray, s: np.ndarray,
                   k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (segment, zone) pairs s, k with at most SEGMENT_ZONES per segment, its nearest
    zones (segments as rows (dim, S)), in the given order (all of them when none has more)."""
    if not len(s) or np.bincount(s).max() <= SEGMENT_ZONES:
        return s, k
    margin = zones.signed_margin(starts[:, s].T, steps[:, s].T, k)
    order = np.lexsort((margin, s))  # by segment, nearest first
    first = np.searchsorted(s[order], s[order], side="left")
    rank = np.arange(len(s)) - first
    keep = np.sort(order[rank < SEGMENT_ZONES])
    return s[keep], k[keep]


class MarginLayout:
    """Which constraints a path of P points is held to, and which points each one reads.

    No-fly margins are kept for the (segment, zone) pairs whose distance was below ``reach``
    on the path the layout was made from (round zones: distance − radius; polygonal zones:
    the signed margin of airspace.zones, distance outside and minus the depth inside); with an
    area polygon, every interior point's signed distance to its boundary (positive inside);
    climb and clearance (terrain.smooth_shortfall, a smooth stand-in for the exact check) for
    every segment in 3D; the turn margin r·tan(Δψ/2) ≤ min(l_{i−1}, l_i)/2 at every interior
    point when a turn radius is set. ``support`` (C, 3) lists each margin's points (−1 for none).
    """

    def __init__(self, cost: CostModel, path: np.ndarray, reach: float) -> None:
        """Select the zone pairs near ``path`` (P, dim) and lay out every margin."""
        self.cost = cost
        P = len(path)
        S = P - 1
        self.pairs: list[tuple[np.ndarray, np.ndarray]] = []  # per zone group: segments, zones
        support = []
        starts, steps = cost.segment_rows(path[None])
        for zones in cost.zone_groups:
            w = zones.width
            dist = segment_distance(starts[:w], steps[:w], zones.centers, zones.weights)
            k, s = np.nonzero(dist - zones.radii[:, None] < reach)
            self.pairs.append((s, k))
            support.append(np.stack([s, s + 1, np.full_like(s, -1)], axis=1))
        #: (segment, zone) pairs of the polygonal zones within reach (signed margins)
        self.polygon_pairs = (np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp))
        if cost.polygons is not None:
            s, k = _nearest_pairs(cost.polygons, starts, steps,
                                  *cost.polygons.pairs(starts, steps, reach))
            self.polygon_pairs = (s, k)
            support.append(np.stack([s, s + 1, np.full_like(s, -1)], axis=1))
        #: the area polygon: every interior point stays inside it (signed distance)
        self.area = cost.area_zone is not None and P > 2
        if self.area:
            i = np.arange(1, P - 1)
            support.append(np.stack([i, np.full_like(i, -1), np.full_like(i, -1)], axis=1))
        seg = np.arange(S)
        self.climb = cost.dim == 3 and cost.climb_slope is not None
        self.clearance = cost.dim == 3
        for present in (self.climb, self.clearance):
            if present:
                support.append(np.stack([seg, seg + 1, np.full(S, -1)], axis=1))
        self.turn = cost.min_turn_radius > 0 and P > 2
        if self.turn:
            i = np.arange(1, P - 1)
            support.append(np.stack([i - 1, i, i + 1], axis=1))
        self.support = (np.concatenate(support) if support
                        else np.zeros((0, 3), dtype=np.int64)).astype(np.int64)

    def __len__(self) -> int:
        """The number of margins."""
        return len(self.support)

    def evaluate(self, paths: np.ndarray) -> Pieces:
        """The pieces of N paths (N, P, dim)."""
        c = self.cost
        N, P, dim = paths.shape
        seg = np.diff(paths, axis=1)
        length = np.sqrt(np.einsum("nsd,nsd->ns", seg, seg))
        threat = c.threat_segments(paths, seg, length)
        segment_cost = (c.k1 + c.k3 * c.fuel_per_length) * length + c.k2 * threat
        point_cost = np.zeros((N, P))
        if dim == 3:
            point_cost = c.k3 * c.hover_energy * paths[..., 2] ** 2 / (2 * c.ceiling)
        margins = []
        starts, steps = c.segment_rows(paths, seg)
        starts, steps = starts.reshape(dim, N, -1), steps.reshape(dim, N, -1)
        for zones, (s, k) in zip(c.zone_groups, self.pairs, strict=True):
            if len(s) == 0:
                continue
            w = zones.width
            a, d = starts[:w][:, :, s], steps[:w][:, :, s]  # (w, N, n)
            centre = zones.centers[k].T[:, None, :]
            dd = np.einsum("wnm,wnm->nm", d, d)
            t = np.einsum("wnm,wnm->nm", centre - a, d) / np.maximum(dd, 1e-300)
            np.clip(t, 0.0, 1.0, out=t)
            gap = a + t * d - centre
            margins.append(np.sqrt(np.einsum("wnm,wnm->nm", gap, gap)) - zones.radii[k])
        s, k = self.polygon_pairs
        if len(s):
            a, d = starts[:, :, s], steps[:, :, s]  # (dim, N, n)
            n = len(s)
            margin = c.polygons.signed_margin(a.reshape(dim, -1).T, d.reshape(dim, -1).T,
                                              np.tile(k, N))
            margins.append(margin.reshape(N, n))
        if self.area:
            inner = paths[:, 1:-1, :2].reshape(-1, 2) - c.origin[:2]
            zone = np.zeros(len(inner), dtype=np.intp)
            gap = c.area_zone.pair_distance(inner, np.zeros_like(inner), zone)
            inside = c.area_zone.points_depth(inner) > 0.0
            margins.append(np.where(inside, gap, -gap).reshape(N, -1))
        if self.climb or self.clearance:
            horizontal = np.hypot(seg[..., 0], seg[..., 1])
        if self.climb:
            margins.append(c.climb_slope * horizontal - np.abs(seg[..., 2]))
        if self.clearance:
            short = smooth_shortfall(c.terrain, paths[:, :-1].reshape(-1, 3), seg.reshape(-1, 3),
                                     c.min_clearance)
            margins.append(-short.reshape(N, -1))
        if self.turn:
            u, v = seg[:, :-1, :2], seg[:, 1:, :2]
            cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
            dpsi = np.minimum(np.abs(np.arctan2(cross, np.einsum("nsd,nsd->ns", u, v))),
                              math.pi - 1e-9)
            room = np.minimum(length[:, :-1], length[:, 1:]) / 2
            margins.append(room - c.min_turn_radius * np.tan(dpsi / 2))
        return Pieces(segment_cost, point_cost,
                      np.concatenate(margins, axis=1) if margins else np.zeros((N, 0)))
