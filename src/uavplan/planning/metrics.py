"""Flight metrics of a path: what it asks of the vehicle (time, climb, turns) and how close it
comes to the ground and to the no-fly zones, each figure exact or a stated bound.

Everything runs over whole arrays of segments (and segment × zone pairs), never a Python loop
over segments or edges.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..airspace.geometry import row_blocks
from ..airspace.zones import PolygonZones
from ..model.cost import (
    MIN_HEADING_LENGTH,
    collinear_tolerance,
    coordinate_scale,
    leg_lengths,
)
from ..model.scenario import Scenario
from ..terrain.ground import Terrain, smooth_shortfall

#: Pieces each segment is cut into for the clearance (over analytic peaks the bound's error
#: falls with the square of the spacing: 2.8 cm on paper-3d uncut, 2 mm in four pieces).
CLEARANCE_PIECES = 4


@dataclass(frozen=True)
class FlightMetrics:
    """The flight figures of one path (metres, seconds, degrees; None where they do not apply)."""

    #: Path length (3D in 3D) over the cruise speed.
    flight_time_s: float
    #: Lowest height above ground anywhere along the path (3D only): exact over flat ground and
    #: rasters, a guaranteed lower bound over analytic peaks.
    min_clearance_m: float | None
    #: Steepest segment, atan2(|dz|, horizontal length) (3D only).
    max_climb_deg: float | None
    #: Tightest turn the path asks for: over its corners min(L_before, L_after)/2 / tan(Δψ/2),
    #: legs as in Eq. 6 (CostModel.turn); None for a path without corners.
    min_turn_radius_m: float | None
    #: Closest approach to any no-fly boundary (threats and polygon zones) as drawn, minus the
    #: depth inside one (a feasible path keeps the scenario's zone_margin from them); a lower
    #: bound near a prism with a floor or top (min_zone_distance); None without zones and
    #: threats.
    min_zone_distance_m: float | None

    def to_dict(self) -> dict[str, float | None]:
        """The JSON layout (key ``metrics`` of plan.json and `uavplan plan --json`)."""
        return asdict(self)


def flight_metrics(scenario: Scenario, points: np.ndarray, speed: float | None = None
                   ) -> FlightMetrics:
    """The flight metrics of a path (M, dim) of the scenario, at ``speed`` m/s (default: the
    scenario's cruise speed)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != scenario.dim or len(pts) < 2:
        raise ValueError(f"expected a path of at least 2 points of {scenario.dim} coordinates,"
                         f" got shape {pts.shape}")
    cruise = scenario.speed if speed is None else float(speed)
    if not (math.isfinite(cruise) and cruise > 0):
        raise ValueError(f"speed must be a positive number of m/s, got {cruise}")
    seg = np.diff(pts, axis=0)
    seg_len = np.sqrt(np.einsum("sd,sd->s", seg, seg))
    horizontal = np.hypot(seg[:, 0], seg[:, 1])
    climb = np.degrees(np.arctan2(np.abs(seg[:, 2]), horizontal)) if scenario.dim == 3 else None
    return FlightMetrics(
        flight_time_s=float(seg_len.sum() / cruise),
        min_clearance_m=min_clearance(scenario.ground, pts) if scenario.dim == 3 else None,
        max_climb_deg=None if climb is None else float(np.max(climb)),
        min_turn_radius_m=min_turn_radius(seg, seg_len, float(coordinate_scale(pts[None])[0])),
        min_zone_distance_m=min_zone_distance(scenario.as_drawn(), pts))


def min_clearance(terrain: Terrain, points: np.ndarray) -> float:
    """The lowest z − ground anywhere along a 3D path (M, 3).

    The terrain's segment kernels answer the worst shortfall below ground + h, but are exact
    only where it is positive (a clear segment may get a looser negative bound). So each
    segment is cut into CLEARANCE_PIECES pieces and h = 1 + the largest clearance at a piece's
    end: every piece then falls short by at least 1 at its own ends, its answer is its worst
    shortfall, and h − the worst over pieces is the lowest clearance. The kernel is
    terrain.smooth_shortfall: the exact one over flat ground and bilinear rasters (to
    about 1e-5 m: its steps are straight in pixel space), and over analytic peaks the samples plus the
    interpolation error bound, an upper bound of the shortfall, so the clearance is a lower
    bound (segment_shortfall would give the largest sample there, which is no bound once it is
    positive); other terrains are sampled at half their resolution."""
    t = np.arange(CLEARANCE_PIECES) / CLEARANCE_PIECES
    seg = np.diff(points, axis=0)
    ends = np.vstack([(points[:-1, None] + t[:, None] * seg[:, None]).reshape(-1, 3),
                      points[-1:]])
    ground = terrain.height(ends[:, 0], ends[:, 1])
    h = 1.0 + float(np.max(ends[:, 2] - ground))
    shortfall = smooth_shortfall(terrain, ends[:-1], np.diff(ends, axis=0), h)
    return float(h - np.max(shortfall))


def min_turn_radius(seg: np.ndarray, seg_len: np.ndarray, scale: float) -> float | None:
    """The least radius min(L_before, L_after)/2 / tan(Δψ/2) over the corners of the horizontal
    track, with CostModel.turn's corners and legs (segments without horizontal length carry no
    heading, collinear vertices are no corners), so the cost's turn rule holds exactly when
    this is at least r_min; None without a corner. ``scale``: the path's coordinate magnitude
    (model.cost.coordinate_scale)."""
    horizontal = np.hypot(seg[:, 0], seg[:, 1])
    heading = np.flatnonzero(horizontal > MIN_HEADING_LENGTH)
    if len(heading) < 2:
        return None
    u, v = seg[heading[:-1], :2], seg[heading[1:], :2]
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dpsi = np.minimum(np.abs(np.arctan2(cross, np.einsum("sd,sd->s", u, v))), math.pi - 1e-9)
    bends = dpsi > collinear_tolerance(horizontal[heading[:-1]], horizontal[heading[1:]], scale)
    if not bends.any():
        return None
    corner = np.zeros(len(seg), dtype=bool)  # a corner starts a new leg at this segment
    corner[heading[1:][bends]] = True
    leg = np.cumsum(corner)
    valid = np.zeros(len(seg), dtype=bool)
    valid[heading] = True
    leg_len = leg_lengths(seg_len[None], valid[None], leg[None])[0]
    after = leg[corner]
    room = np.minimum(leg_len[after - 1], leg_len[after]) / 2
    return float(np.min(room / np.tan(dpsi[bends] / 2)))


def min_zone_distance(scenario: Scenario, points: np.ndarray) -> float | None:
    """The least signed distance from the path (M, dim) to a no-fly boundary, negative inside a
    zone; None without threats and zones (round_distance, polygon_distance)."""
    found = [d for d in (round_distance(scenario, points), polygon_distance(scenario, points))
             if d is not None]
    return min(found) if found else None


def round_distance(scenario: Scenario, points: np.ndarray) -> float | None:
    """The least distance − radius from the path to a round threat (horizontal for disks and
    cylinders, 3D for spheres: exact, negative inside); None without threats."""
    best = math.inf
    for width in (2, 3):
        threats = [t for t in scenario.threats if len(t.center) == width]
        if not threats:
            continue
        centers = np.array([t.center for t in threats], dtype=float)
        radii = np.array([t.radius for t in threats], dtype=float)
        a, d = points[:-1, :width], np.diff(points[:, :width], axis=0)
        for rows in row_blocks(len(a), 2 * len(centers) * width):
            gap = segment_point_distance(a[rows], d[rows], centers) - radii
            best = min(best, float(gap.min()))
    return best if scenario.threats else None


def segment_point_distance(a: np.ndarray, d: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distances (S, K) from segments a + t·d (S, w), t ∈ [0, 1], to points c (K, w), by
    projection onto each segment (callers take segments in blocks)."""
    dd = np.maximum(np.einsum("sw,sw->s", d, d), 1e-300)
    r = c[None] - a[:, None]  # (S, K, w)
    t = np.clip(np.einsum("skw,sw->sk", r, d) / dd[:, None], 0.0, 1.0)
    r -= t[..., None] * d[:, None]
    return np.sqrt(np.einsum("skw,skw->sk", r, r))


def polygon_distance(scenario: Scenario, points: np.ndarray) -> float | None:
    """The least signed margin from the path (M, dim) to a polygon zone; None without zones.

    Per (segment, zone) pair: minus the penetration depth when the segment enters the zone
    (PolygonZones.pair_depth: exact for convex zones, otherwise a lower bound of the depth);
    else the horizontal distance to the polygon (0 above or below it) and, in 3D, the larger of
    that and the vertical gap to the zone's floor or top: exact in 2D and for zones unbounded
    in altitude, a lower bound of the 3D distance to a bounded prism. (Not signed_margin: it
    takes the distance to the edges of a polygon the segment passes right above.)

    Only the pairs that can beat an easy upper bound are measured: the least, over all pairs,
    of the distance to the zone's first vertex (a boundary point), in 3D the larger of it and
    the vertical gap, as the margin is.
    """
    if not scenario.zones:
        return None
    centre = points[:, :2].mean(axis=0)  # measure in a frame about the path, for accuracy
    zones = PolygonZones.of(scenario.zones, centre)
    p = points.copy()
    p[:, :2] -= centre
    starts, steps = p[:-1], np.diff(p, axis=0)
    first = zones.edges[:2, zones.first[:-1]].T  # (Z, 2) a boundary point of each zone
    reach = math.inf
    for rows in row_blocks(len(starts), 4 * len(first)):
        bound = segment_point_distance(starts[rows, :2], steps[rows, :2], first)  # (s, Z)
        if p.shape[1] == 3:
            bound = np.maximum(bound, _vertical_gap(starts[rows, 2, None], p[1:][rows, 2, None],
                                                    zones.floor[None], zones.top[None]))
        reach = min(reach, float(bound.min()))
    seg, zone = zones.pairs(starts.T, steps.T, reach + 1e-9 * max(1.0, reach))
    if not len(seg):  # rounding only: the pair of the bound is always a candidate
        return reach
    a, d = starts[seg], steps[seg]
    depth = zones.pair_depth(a, d, zone)[0]
    flat = depth if p.shape[1] == 2 else zones.pair_depth(a[:, :2], d[:, :2], zone)[0]
    gap = np.where(flat > 0.0, 0.0, zones.pair_distance(a, d, zone))
    if p.shape[1] == 3:
        gap = np.maximum(gap, _vertical_gap(a[:, 2], a[:, 2] + d[:, 2], zones.floor[zone],
                                            zones.top[zone]))
    return float(np.min(np.where(depth > 0.0, -depth, gap)))


def _vertical_gap(z0: np.ndarray, z1: np.ndarray, floor: np.ndarray, top: np.ndarray
                  ) -> np.ndarray:
    """How far a segment's altitudes [min(z0, z1), max(z0, z1)] lie above a zone's top or below
    its floor (0 when they meet the band; broadcast)."""
    above = np.minimum(z0, z1) - top
    below = floor - np.maximum(z0, z1)
    return np.maximum(np.maximum(above, below), 0.0)
