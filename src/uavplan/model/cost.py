"""Batch flight cost (paper Eqs. 1–4, 7), constraint violations (Eqs. 5–6, altitude band) and the
one penalised objective that every optimizer — ours and other libraries' — minimises.

All functions take paths of shape (N, P, dim): N candidate paths of P points each (start and goal
included) and return arrays of shape (N,). A path's figures do not depend on the rest of its
batch, except in the last bits of the threat term and the clearance over analytic peaks: they go
through BLAS matrix products, which round a row by its place in the batch (a few ulps; einsum
would make them bit-identical at a quarter of the 2D throughput, measured with
`python -m bench.throughput --quick`: 158 600 against 209 250 paths/s).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..airspace.geometry import RoundZones, row_blocks, segment_distance
from ..airspace.zones import PolygonZones
from ..terrain.ground import Terrain, positive_shortfall
from ..workspace import Workspace
from .scenario import Scenario, Zone
from .timeline import TIME_KINDS, Profile, SpaceTime

VIOLATION_KINDS = ("no_fly", "area", "ceiling", "climb", "clearance", "turn", *TIME_KINDS)
#: A constraint counts as met when its violation measure is at most this (metres).
FEASIBILITY_TOL = 1e-9
#: Distances below this are clamped in the threat term t/d⁴ so that it stays finite.
MIN_THREAT_DISTANCE = 1e-6
#: Paths of up to this many points take the sample points of Eq. 7 as one matrix product with
#: a cached (P, samples·S) sampler (20 µs against 50 µs for the direct blend at N = 90, P = 22,
#: python -m timeit), as long as the sampler has at most SAMPLER_MAX_ELEMENTS entries; longer
#: ones blend directly, so memory stays linear in the points.
SAMPLER_MAX_POINTS = 256
SAMPLER_MAX_ELEMENTS = 2 ** 20
#: Threat sample points taken at a time: larger batches are cut into blocks of paths and of
#: segments (the threat term adds up over segments), so memory stays bounded.
THREAT_BLOCK_POINTS = 2 ** 21
#: Cached column blocks per CostModel (a few per population size are in use at a time).
_MAX_COLUMN_BLOCKS = 32
#: Segments shorter than this (metres, horizontally) carry no heading for the turn check.
MIN_HEADING_LENGTH = 1e-9
#: Heading changes below this (radians) are no corners: the vertex splits a straight leg.
COLLINEAR_ANGLE = 1e-9
#: A segment's heading, computed from end points of magnitude X, is off by up to about
#: 2ε·X / L (their rounding); a vertex is collinear within that too (collinear_tolerance).
HEADING_ROUNDING = 4 * np.finfo(float).eps


@dataclass
class Evaluation:
    """Cost breakdown, violations and feasibility of N paths."""

    total: np.ndarray
    length: np.ndarray
    threat: np.ndarray
    fuel: np.ndarray
    violations: dict[str, np.ndarray]
    penalty: float
    altitude_term: str = "waypoints"  # which form of Eq. 4's altitude term the fuel holds

    @property
    def violation(self) -> np.ndarray:
        """Sum of all violation measures (N,)."""
        total = self.violations[VIOLATION_KINDS[0]]
        for kind in VIOLATION_KINDS[1:]:
            total = total + self.violations[kind]
        return total

    @property
    def feasible(self) -> np.ndarray:
        """True where every constraint is met (N,)."""
        return np.all([self.violations[k] <= FEASIBILITY_TOL for k in VIOLATION_KINDS], axis=0)

    @property
    def path_length(self) -> np.ndarray:
        """Geometric length of each path (the same as the length cost JL)."""
        return self.length

    @property
    def objective(self) -> np.ndarray:
        """The penalised objective J + penalty · Σ violations (what optimizers minimise)."""
        return penalised_objective(self.total, self.violation, self.penalty)

    def row(self, i: int = 0) -> dict:
        """One path's figures as plain Python values (the JSON layout of `uavplan evaluate`):
        ``cost.total`` is the flight cost J of Eq. (1); ``objective`` is J + ρ·V, the penalised
        value the optimizers minimise (equal to J when feasible)."""
        return {
            "feasible": bool(self.feasible[i]),
            "cost": {"total": float(self.total[i]), "length": float(self.length[i]),
                     "threat": float(self.threat[i]), "fuel": float(self.fuel[i]),
                     "altitude_term": self.altitude_term},
            "objective": float(self.objective[i]),
            "violations": {k: float(self.violations[k][i]) for k in VIOLATION_KINDS},
            "path_length": float(self.length[i]),
        }


def penalised_objective(total: np.ndarray, violation: np.ndarray, penalty: float) -> np.ndarray:
    """J + ρ·V: the single objective of every optimizer (ρ = the scenario's cost.penalty)."""
    return total + penalty * violation


class CostModel:
    """The scenario's cost and constraints as arrays, ready for batch evaluation."""

    def __init__(self, scenario: Scenario, altitude_term: str | None = None) -> None:
        """Arrays of the scenario's cost; ``altitude_term`` overrides the scenario's form of
        Eq. 4's altitude term ("integral" compares paths of different point counts fairly)."""
        self.dim = scenario.dim
        c = scenario.cost
        self.k1, self.k2, self.k3 = c.k1, c.k2, c.k3
        self.fuel_per_length, self.hover_energy = c.fuel_per_length, c.hover_energy
        self.samples, self.penalty = c.samples, c.penalty
        self.altitude_term = altitude_term or c.altitude_term
        if self.altitude_term not in ("waypoints", "integral"):
            raise ValueError(f"altitude_term must be 'waypoints' or 'integral', got"
                             f" {self.altitude_term!r}")
        #: Points of the scenario's default path (D + 2): the integral form's weight.
        self.default_points = scenario.waypoints + 2
        k = scenario.constraints
        self.ceiling = k.ceiling
        self.min_clearance = k.min_clearance
        self.climb_slope = math.tan(math.radians(k.max_climb_deg)) if k.max_climb_deg < 90 else None
        self.min_turn_radius = k.min_turn_radius
        self.area = np.array(scenario.area, dtype=float)  # (2, 2)
        self.terrain: Terrain | None = scenario.ground if self.dim == 3 else None
        planar = [t for t in scenario.threats if not t.is_sphere]
        spheres = [t for t in scenario.threats if t.is_sphere]
        self.disk_centers = np.array([t.center[:2] for t in planar], dtype=float).reshape(-1, 2)
        self.disk_radii = np.array([t.radius for t in planar], dtype=float)
        self.disk_factors = np.array([t.factor for t in planar], dtype=float)
        self.sphere_centers = np.array([t.center for t in spheres], dtype=float).reshape(-1, 3)
        self.sphere_radii = np.array([t.radius for t in spheres], dtype=float)
        self.sphere_factors = np.array([t.factor for t in spheres], dtype=float)
        # Geometry runs in a frame centred on the zones, which keeps |q|² − 2q·c + |c|² accurate.
        self.origin = np.zeros(self.dim)
        if len(scenario.threats):
            self.origin[:2] = np.vstack([self.disk_centers, self.sphere_centers[:, :2]]).mean(0)
        if self.dim == 3 and len(spheres):
            self.origin[2] = self.sphere_centers[:, 2].mean()
        groups = [(self.disk_centers - self.origin[:2], self.disk_radii),
                  (self.sphere_centers[:, :self.dim] - self.origin, self.sphere_radii)]
        firsts = (0, len(self.disk_radii))
        #: The round no-fly zones, disks / cylinders first, each group measured in its width.
        self.zone_groups = [RoundZones(c, r, first) for (c, r), first in zip(groups, firsts,
                                                                              strict=True) if len(r)]
        # Radii of all zones, stacked in zone_groups' order (cylinders / disks first).
        self.zone_radii = np.concatenate([self.disk_radii, self.sphere_radii])
        self._threat_weights = _threat_weights(self.dim, self.disk_centers - self.origin[:2],
                                               self.sphere_centers[:, :self.dim] - self.origin)
        self.threat_factors = np.concatenate([self.disk_factors, self.sphere_factors])
        #: The polygonal no-fly zones (prisms in 3D), or None.
        self.polygons = PolygonZones.of(scenario.zones, self.origin) if scenario.zones else None
        #: The area polygon as a zone (the inside to stay in), or None for a box-shaped area;
        #: a concave one also as the zone "its bounding box, far out, with the area as a hole",
        #: the depth into which is how far a segment between inside points leaves the area.
        self.area_zone = self.area_outside = None
        if scenario.area_polygon is not None:
            ring = np.asarray(scenario.area_polygon, dtype=float)
            self.area_zone = PolygonZones.of([Zone(scenario.area_polygon)], self.origin[:2])
            if not bool(self.area_zone.convex[0]):
                lo, hi = ring.min(axis=0), ring.max(axis=0)
                pad = 10.0 * float(np.max(hi - lo))
                frame = ((lo[0] - pad, lo[1] - pad), (hi[0] + pad, lo[1] - pad),
                         (hi[0] + pad, hi[1] + pad), (lo[0] - pad, hi[1] + pad))
                self.area_outside = PolygonZones.of(
                    [Zone(frame, (tuple(map(tuple, ring[::-1])),))], self.origin[:2])
        s = np.arange(1, self.samples + 1)
        self.sample_fractions = (2 * s - 1) / (2 * self.samples)  # Eq. 7's midpoint rule
        self._samplers: dict[int, np.ndarray] = {}
        #: Timed zones, moving threats and intents checked in space-time (None: static).
        self.space_time = SpaceTime.of(scenario, self.origin, self.sample_fractions,
                                       MIN_THREAT_DISTANCE)
        self._column_blocks: dict[tuple[bytes, int], np.ndarray] = {}
        #: The evaluation's work arrays, sized by the batch (N, points) on first use and reused.
        self.work = Workspace()

    def evaluate(self, paths: np.ndarray, profile: Profile | None = None) -> Evaluation:
        """Cost breakdown and violations of a batch of paths (N, P, dim), flown in time by
        ``profile`` (default: each path's 1D schedule, timeline.SpaceTime.profile)."""
        paths = np.asarray(paths, dtype=float)
        if paths.ndim == 2:
            paths = paths[None]
        seg = np.diff(paths, axis=1)  # (N, S, dim)
        seg_len = np.sqrt(np.einsum("nsd,nsd->ns", seg, seg))
        length = seg_len.sum(axis=1)
        threat = self.threat_cost(paths, seg, seg_len)
        if self.space_time is not None:
            threat = threat + self.space_time.threat_cost(paths, seg_len, profile)
        fuel = self.fuel_per_length * length
        if self.dim == 3:
            fuel = fuel + self.hover_energy * self.altitude_sum(paths, seg_len) / (2 * self.ceiling)
        total = self.k1 * length + self.k2 * threat + self.k3 * fuel
        return Evaluation(total, length, threat, fuel,
                          self.violations(paths, seg, seg_len, profile), self.penalty,
                          self.altitude_term)

    def altitude_sum(self, paths: np.ndarray, seg_len: np.ndarray) -> np.ndarray:
        """Σ z² of Eq. 4 (N,): over the path's points ("waypoints", as printed), or (D + 2) times
        the length-weighted mean of z² along the path ("integral"; z is linear on a segment,
        so the mean over one is (z_a² + z_a·z_b + z_b²)/3). The two agree for a constant
        altitude; only the integral is unchanged when collinear points are inserted."""
        z = paths[..., 2]
        if self.altitude_term == "waypoints":
            return np.sum(z ** 2, axis=1)
        za, zb = z[:, :-1], z[:, 1:]
        mean_sq = (za * za + za * zb + zb * zb) / 3.0
        total = seg_len.sum(axis=1)
        weighted = np.einsum("ns,ns->n", mean_sq, seg_len)
        # a path of zero length: the mean of its endpoints' squares
        ends = (z[:, 0] ** 2 + z[:, -1] ** 2) / 2
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(total > 0, weighted / np.where(total > 0, total, 1.0), ends)
        return self.default_points * mean

    def threat_cost(self, paths: np.ndarray, seg: np.ndarray, seg_len: np.ndarray) -> np.ndarray:
        """JT of Eq. 7: Σ_i l_i/S · Σ_s Σ_k t_k / d_k(q_is)⁴ with midpoint samples q_is."""
        if len(self.threat_factors) == 0:
            return np.zeros(seg.shape[0])
        out = np.zeros(seg.shape[0])
        for rows, cols in self._threat_blocks(seg.shape[:2]):
            inv4 = self._inverse_fourth(paths[rows, cols.start:cols.stop + 1])
            out[rows] += np.einsum("nqs,ns->n", inv4, seg_len[rows, cols]) / self.samples
        return out

    def threat_segments(self, paths: np.ndarray, seg: np.ndarray, seg_len: np.ndarray
                        ) -> np.ndarray:
        """Eq. 7's threat term of every segment (N, S): l_i/S · Σ_s Σ_k t_k / d_k(q_is)⁴."""
        out = np.zeros(seg.shape[:2])
        if len(self.threat_factors) == 0:
            return out
        for rows, cols in self._threat_blocks(seg.shape[:2]):
            inv4 = self._inverse_fourth(paths[rows, cols.start:cols.stop + 1])
            out[rows, cols] = inv4.sum(axis=1) * seg_len[rows, cols] / self.samples
        return out

    def _threat_blocks(self, shape: tuple[int, int]) -> list[tuple[slice, slice]]:
        """(paths, segments) blocks of at most THREAT_BLOCK_POINTS sample points (one block in
        the usual case), so memory stays bounded whatever cost.samples is."""
        N, S = shape
        if N * S * self.samples <= THREAT_BLOCK_POINTS:
            return [(slice(0, N), slice(0, S))]
        paths_step = max(1, THREAT_BLOCK_POINTS // (S * self.samples))
        segments_step = max(1, THREAT_BLOCK_POINTS // (min(N, paths_step) * self.samples))
        return [(slice(a, min(N, a + paths_step)), slice(b, min(S, b + segments_step)))
                for a in range(0, N, paths_step) for b in range(0, S, segments_step)]

    def _inverse_fourth(self, paths: np.ndarray) -> np.ndarray:
        """Σ_k t_k / d_k⁴ at every sample point, (N, samples, S)."""
        N, P = paths.shape[:2]
        q = self._sample_points(paths)  # (dim, M), columns ordered (path, sample, segment)
        inv4 = self.work("inv4", (q.shape[1],))
        weights = self._threat_weights
        for cols in row_blocks(q.shape[1], len(self.threat_factors)):
            mono = self._monomials(q[:, cols])
            d2 = np.matmul(weights, mono, out=self.work("d2", (len(weights), mono.shape[1])))
            if d2.min() < MIN_THREAT_DISTANCE ** 2:  # a sample (nearly) on a center: rare
                np.maximum(d2, MIN_THREAT_DISTANCE ** 2, out=d2)
            np.multiply(d2, d2, out=d2)
            np.divide(1.0, d2, out=d2)
            np.matmul(self.threat_factors, d2, out=inv4[cols])
        return inv4.reshape(N, self.samples, P - 1)

    def _monomials(self, q: np.ndarray) -> np.ndarray:
        """Rows x, y[, z], x² + y²[, z²], 1 of sample points q (dim, M): d² to every threat
        center is then one matrix product with the threat weights."""
        mono = self.work("monomials", (self._threat_weights.shape[1], q.shape[1]))
        mono[:self.dim] = q
        np.multiply(q[0], q[0], out=mono[self.dim])
        mono[self.dim] += np.multiply(q[1], q[1], out=self.work("y2", (q.shape[1],)))
        if self.dim == 3:
            np.multiply(q[2], q[2], out=mono[4])
        mono[-1] = 1.0
        return mono

    def _sample_points(self, paths: np.ndarray) -> np.ndarray:
        """Eq. 7's sample points of every segment, centred, one coordinate per row (dim, M),
        columns ordered (path, sample, segment)."""
        N, P, dim = paths.shape
        if P > SAMPLER_MAX_POINTS or P * P * self.samples > SAMPLER_MAX_ELEMENTS:
            # long paths or many samples: memory linear in the points
            rows = (paths - self.origin).transpose(2, 0, 1)  # (dim, N, P)
            f = self.sample_fractions[:, None]
            q = rows[:, :, None, :-1] * (1.0 - f) + rows[:, :, None, 1:] * f
            return q.reshape(dim, -1)
        sampler = self._samplers.get(P)
        if sampler is None:  # (P, samples·S): q_is = (1 − f_s) p_i + f_s p_{i+1}
            S, f = P - 1, self.sample_fractions
            sampler = np.zeros((P, self.samples, S))
            seg_index = np.arange(S)
            sampler[seg_index, :, seg_index] = 1.0 - f
            sampler[seg_index + 1, :, seg_index] = f
            sampler = self._samplers[P] = sampler.reshape(P, -1)
        coords = np.subtract(paths.transpose(2, 0, 1), self.origin[:, None, None],
                             out=self.work("coords", (dim, N, P))).reshape(dim * N, P)
        q = np.matmul(coords, sampler, out=self.work("samples", (dim * N, sampler.shape[1])))
        return q.reshape(dim, -1)

    def violations(self, paths: np.ndarray, seg: np.ndarray, seg_len: np.ndarray,
                   profile: Profile | None = None) -> dict[str, np.ndarray]:
        """Non-negative violation measure per constraint kind (metres; 0 when met); the time
        kinds of the paths flown by ``profile`` (default: their 1D schedules)."""
        N = paths.shape[0]
        zero = np.zeros(N)
        out = {k: zero for k in VIOLATION_KINDS}
        out["no_fly"] = self.no_fly(paths, seg, seg_len)
        out["area"] = self.area_violation(paths)
        if self.dim == 3:
            horizontal = np.hypot(seg[..., 0], seg[..., 1])
            out["ceiling"] = np.sum(np.maximum(paths[..., 2] - self.ceiling, 0), axis=1)
            if self.climb_slope is not None:
                excess = np.abs(seg[..., 2]) - self.climb_slope * horizontal
                out["climb"] = np.sum(np.maximum(excess, 0), axis=1)
            out["clearance"] = self.clearance(paths, seg)
        if self.min_turn_radius > 0 and paths.shape[1] > 2:
            out["turn"] = self.turn(seg, seg_len, coordinate_scale(paths))
        if self.space_time is not None:
            out.update(self.space_time.violations(paths, seg_len, profile))
        return out

    def no_fly(self, paths: np.ndarray, seg: np.ndarray, seg_len: np.ndarray | None = None
               ) -> np.ndarray:
        """Σ over segments and zones of how deep the segment cuts into the no-fly zone (seg_len:
        the segment lengths, when known, for the zones measured in all dimensions)."""
        N, S = seg.shape[:2]
        starts, steps = self._segment_rows(paths, seg)
        per_segment = np.zeros(N * S)
        for zones in self.zone_groups:
            width = zones.width
            length = seg_len.reshape(-1) if seg_len is not None and width == self.dim else None
            for cols in row_blocks(N * S, zones.weights.shape[0]):
                dist = segment_distance(starts[:width, cols], steps[:width, cols], zones.centers,
                                        zones.weights, None if length is None else length[cols],
                                        self.work)
                np.subtract(self.column_block(zones.radii, dist.shape[1]), dist, out=dist)
                np.maximum(dist, 0.0, out=dist)
                per_segment[cols] += dist.sum(axis=0)
        if self.polygons is not None:
            per_segment += self.polygons.depth(starts, steps)
        return per_segment.reshape(N, S).sum(axis=1)

    def area_violation(self, paths: np.ndarray) -> np.ndarray:
        """Σ over points of how far they lie outside the area (the box; and the polygon, when
        the area is one, plus how far a segment between inside points leaves a concave one)."""
        rows = paths.transpose(2, 0, 1)[:2]  # (2, N, P): distance outside the rectangle
        low, high = self.area[:, :1, None], self.area[:, 1:, None]
        out = (np.maximum(low - rows, 0.0) + np.maximum(rows - high, 0.0)).sum(axis=(0, 2))
        if self.area_zone is None:
            return out
        N, P = paths.shape[:2]
        points = paths[..., :2].reshape(-1, 2) - self.origin[:2]
        outside = np.flatnonzero(self.area_zone.points_depth(points) <= 0.0)
        away = np.zeros(N * P)
        away[outside] = self.area_zone.pair_distance(points[outside], np.zeros((len(outside), 2)),
                                                     np.zeros(len(outside), dtype=np.intp))
        out = out + away.reshape(N, P).sum(axis=1)
        if self.area_outside is not None:
            starts, steps = self.segment_rows(paths[..., :2])
            out = out + self.area_outside.depth(starts, steps).reshape(N, -1).sum(axis=1)
        return out

    def segment_rows(self, paths: np.ndarray, seg: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Segment starts (centred) and steps as coordinate rows (dim, N·S), segments in path order
        (seg: the steps np.diff(paths, axis=1), when known)."""
        dim = paths.shape[-1]
        rows = paths.transpose(2, 0, 1)  # (dim, N, P), a view
        starts = rows[:, :, :-1] - self.origin[:dim, None, None]
        steps = np.subtract(rows[:, :, 1:], rows[:, :, :-1]) if seg is None else seg.transpose(2, 0, 1)
        return starts.reshape(dim, -1), steps.reshape(dim, -1)

    def _segment_rows(self, paths: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """segment_rows in the workspace (the evaluation's own use; valid until the next call)."""
        N, P, dim = paths.shape
        rows = paths.transpose(2, 0, 1)
        starts = np.subtract(rows[:, :, :-1], self.origin[:dim, None, None],
                             out=self.work("starts", (dim, N, P - 1)))
        steps = seg.transpose(2, 0, 1)
        if not steps.flags.c_contiguous:  # seg of C-ordered paths: copied, as reshape would
            copy = self.work("steps", steps.shape)
            copy[...] = steps
            steps = copy
        return starts.reshape(dim, -1), steps.reshape(dim, -1)

    def column_block(self, values: np.ndarray, width: int) -> np.ndarray:
        """The column ``values`` (K,) repeated ``width`` times, (K, width), read-only and cached:
        NumPy runs an elementwise operation with a whole array 1.5–3× faster than with a
        broadcast (K, 1) column."""
        key = (values.tobytes(), width)
        block = self._column_blocks.get(key)
        if block is None:
            if len(self._column_blocks) >= _MAX_COLUMN_BLOCKS:
                self._column_blocks.clear()
            block = np.repeat(np.asarray(values, dtype=float)[:, None], width, axis=1)
            block.flags.writeable = False
            self._column_blocks[key] = block
        return block

    def clearance(self, paths: np.ndarray, seg: np.ndarray) -> np.ndarray:
        """Σ over segments of the worst shortfall below ground + h_min anywhere along the
        segment: exact over flat ground and bilinear rasters, provably conservative over
        analytic peaks (terrain.positive_shortfall: segment_shortfall's values, negatives 0);
        the answer depends only on the segment (to the last bits of the BLAS products, which
        round by a row's place in the batch)."""
        assert self.terrain is not None
        N, S = seg.shape[:2]
        below = positive_shortfall(self.terrain, paths[:, :-1].reshape(N * S, 3),
                                   seg.reshape(N * S, 3), self.min_clearance)
        return below.reshape(N, S).sum(axis=1)

    def turn(self, seg: np.ndarray, seg_len: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """Eq. 6 at every corner of the horizontal track: r_min·tan(Δψ/2) ≤ min(L_before,
        L_after)/2, summed excess.

        A corner is where the heading changes; its legs L are the straight runs of segments on
        either side. Segments without horizontal length (a repeated waypoint, a vertical climb)
        carry no heading, and collinear vertices are no corners, so neither repeating a waypoint
        nor splitting a leg into collinear pieces changes the result (for a path with a corner
        at every vertex this is Eq. 6 as printed, segment by segment); ``scale`` (N,) is each
        path's coordinate magnitude, for the rounding of short segments' headings.
        """
        N, S = seg_len.shape
        horizontal = np.hypot(seg[..., 0], seg[..., 1])
        valid = horizontal > MIN_HEADING_LENGTH
        every = bool(valid.all())
        if every:
            # Every segment has a heading (the usual case): the one before j is j − 1, so the
            # gathers are views and the same values come twice as fast (paper-3d's random
            # population at N = 90: 6.2 → 3.1 µs/path).
            u, v, before = seg[:, :-1, :2], seg[:, 1:, :2], horizontal[:, :-1]
            dpsi = np.zeros((N, S))
            corner = np.zeros((N, S), dtype=bool)
            turned, inner = dpsi[:, 1:], corner[:, 1:]
            after = horizontal[:, 1:]
        else:
            last = np.maximum.accumulate(np.where(valid, np.arange(S), -1), axis=1)
            prev = np.concatenate([np.full((N, 1), -1), last[:, :-1]], axis=1)  # valid before j
            rows = np.arange(N)[:, None]
            u, v = seg[rows, np.maximum(prev, 0), :2], seg[..., :2]
            before, after = horizontal[rows, np.maximum(prev, 0)], horizontal
            dpsi = turned = np.empty((N, S))
            corner = inner = np.empty((N, S), dtype=bool)
        cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
        dot = np.einsum("nsd,nsd->ns", u, v)
        np.minimum(np.abs(np.arctan2(cross, dot)), math.pi - 1e-9, out=turned)
        if every and "numba" in sys.modules:  # the rest in one compiled pass, same values:
            return self._turn_compiled(turned, horizontal, seg_len, scale)  # 265 → 169 µs
        np.greater(turned, collinear_tolerance(before, after, scale[:, None]), out=inner)
        if not every:
            inner &= valid & (prev >= 0)
        if not corner.any():
            return np.zeros(N)
        leg = np.cumsum(corner, axis=1)  # leg number of each segment; a corner starts a leg
        leg_len = leg_lengths(seg_len, valid, leg).ravel()
        n, j = np.nonzero(corner)
        key = n * (S + 1) + leg[n, j]
        room = np.minimum(leg_len[key - 1], leg_len[key]) / 2
        need = self.min_turn_radius * np.tan(dpsi[n, j] / 2)
        return np.bincount(n, weights=np.maximum(need - room, 0.0), minlength=N)

    def _turn_compiled(self, turned: np.ndarray, horizontal: np.ndarray, seg_len: np.ndarray,
                       scale: np.ndarray) -> np.ndarray:
        """turn's corners, legs and rooms where every segment has a heading, through
        model.turn_kernel (numba loaded already), from the heading changes ``turned``."""
        from . import turn_kernel

        N, S = seg_len.shape
        paths = np.empty(N * S, dtype=np.int64)
        angles, rooms = self.work("corner_angles", (N * S,)), self.work("corner_rooms", (N * S,))
        count = turn_kernel.corner_rooms(turned, horizontal, seg_len, scale, COLLINEAR_ANGLE,
                                         float(HEADING_ROUNDING), MIN_HEADING_LENGTH, paths,
                                         angles, rooms, self.work("leg_lengths", (N, S + 1)))
        if count == 0:
            return np.zeros(N)
        need = self.min_turn_radius * np.tan(angles[:count] / 2)
        return np.bincount(paths[:count], weights=np.maximum(need - rooms[:count], 0.0),
                           minlength=N)


def coordinate_scale(paths: np.ndarray) -> np.ndarray:
    """(N,) the largest horizontal coordinate magnitude of each path (N, P, dim), at least 1."""
    return np.maximum(np.abs(paths[..., :2]).max(axis=(1, 2)), 1.0)


def collinear_tolerance(u_len: np.ndarray, v_len: np.ndarray, scale: np.ndarray | float
                        ) -> np.ndarray:
    """The largest heading change (radians) between consecutive segments of horizontal lengths
    u_len and v_len, in coordinates of magnitude ``scale``, that is no corner: COLLINEAR_ANGLE
    plus what rounding their end points can turn a straight line by. Without the second
    term a point 1e-10 of the way along a segment (8.8 nm from a corner, coordinates ~100 m)
    made a corner of its own, with a leg of 8.8 nm beside the real one (hypothesis)."""
    short = np.maximum(np.minimum(u_len, v_len), MIN_HEADING_LENGTH)
    return COLLINEAR_ANGLE + 2 * HEADING_ROUNDING * scale / short


def leg_lengths(seg_len: np.ndarray, valid: np.ndarray, leg: np.ndarray) -> np.ndarray:
    """(N, S + 1) length of each leg of each path (legs numbered ``leg`` (N, S) per segment).

    A segment without heading (``valid`` False: a vertical climb, a repeated waypoint) lies
    between the leg before it and the leg of the next segment with a heading: half its length
    goes to each, so that a path flown backwards has the same legs (all of it to the leg before
    made the two directions differ)."""
    N, S = seg_len.shape
    rows = np.arange(N)[:, None] * (S + 1)
    if valid.all():  # nothing to share between legs: the same sums, one bincount (+ 0.0)
        return np.bincount((rows + leg).ravel(), weights=seg_len.ravel(),
                           minlength=N * (S + 1)).reshape(N, S + 1)
    after = np.minimum.accumulate(np.where(valid, np.arange(S), S)[:, ::-1], axis=1)[:, ::-1]
    leg_after = np.take_along_axis(leg, np.minimum(after, S - 1), axis=1)
    share = np.where(valid | (after >= S), seg_len, 0.5 * seg_len)
    out = np.bincount((rows + leg).ravel(), weights=share.ravel(), minlength=N * (S + 1))
    out += np.bincount((rows + leg_after).ravel(), weights=(seg_len - share).ravel(),
                       minlength=N * (S + 1))
    return out.reshape(N, S + 1)


def _threat_weights(dim: int, disks: np.ndarray, spheres: np.ndarray) -> np.ndarray:
    """Rows (one per threat) that turn the monomials of a sample point into d² to the threat.

    2D monomials: x, y, x² + y², 1; 3D: x, y, z, x² + y², z², 1 (a cylinder ignores z).
    """
    if dim == 2:
        return np.column_stack([-2.0 * disks, np.ones(len(disks)),
                                np.einsum("kj,kj->k", disks, disks)])
    rows = [np.column_stack([-2.0 * disks, np.zeros(len(disks)), np.ones(len(disks)),
                             np.zeros(len(disks)), np.einsum("kj,kj->k", disks, disks)]),
            np.column_stack([-2.0 * spheres, np.ones(len(spheres)), np.ones(len(spheres)),
                             np.einsum("kj,kj->k", spheres, spheres)])]
    return np.vstack(rows)


def evaluate_paths(scenario: Scenario, paths: np.ndarray) -> Evaluation:
    """Convenience: evaluate paths against a scenario (builds the CostModel each call)."""
    return CostModel(scenario).evaluate(paths)
