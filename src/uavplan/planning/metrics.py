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
    #: depth inside one (a feasible path keeps the scenario's zone_margin from them): exact, in
    #: 3D the distance to the prism (min_zone_distance); None without zones and threats.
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
    else the exact distance to the zone: in 2D the distance to its polygon, in 3D to its prism
    (prism_distance). (Not signed_margin: it takes the distance to the edges of a polygon the
    segment passes right above.)

    Only the pairs that can beat an easy upper bound are measured: the least, over the path's
    points and the zones, of the distance to the zone's first vertex (a boundary point; in 3D
    the nearest point of the vertical edge at that vertex).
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
    for rows in row_blocks(len(p), 2 * len(first)):
        bound = np.hypot(p[rows, None, 0] - first[None, :, 0], p[rows, None, 1] - first[None, :, 1])
        if p.shape[1] == 3:
            bound = np.hypot(bound, _vertical_gap(p[rows, 2, None], p[rows, 2, None],
                                                  zones.floor[None], zones.top[None]))
        reach = min(reach, float(bound.min()))
    seg, zone = zones.pairs(starts.T, steps.T, reach + 1e-9 * max(1.0, reach))
    if not len(seg):  # rounding only: the pair of the bound is always a candidate
        return reach
    a, d = starts[seg], steps[seg]
    depth = zones.pair_depth(a, d, zone)[0]
    outside = depth <= 0.0
    if p.shape[1] == 2:
        gap = zones.pair_distance(a[outside], d[outside], zone[outside])
    else:
        gap = prism_distance(zones, a[outside], d[outside], zone[outside])
    inside = -depth[~outside]
    return float(min(gap.min(initial=math.inf), inside.min(initial=math.inf)))


#: Pair × edge rows prism_distance measures at once (memory: about 40 floats a row).
PRISM_BLOCK = 1 << 17


def prism_distance(zones: PolygonZones, a: np.ndarray, d: np.ndarray, zone: np.ndarray
                   ) -> np.ndarray:
    """Exact distance (n,) from 3D segments a + t·d (n, 3) that stay out of their zones' prisms
    to those prisms.

    The distance of a point to a prism is √(h² + v²), h its horizontal distance to the polygon
    (0 over it), v its vertical gap to the band [floor, top]. Cut at the floor and the top, each
    piece of segment lies above, within or below the band: above, it is the 3D distance to the
    polygon's edges lifted to the top, or the height over the top where the piece is over the
    polygon (at a piece's end: inside, the height is linear); within the band, the horizontal
    distance to the edges; below, as above at the floor.
    """
    out = np.full(len(zone), math.inf)
    if not len(zone):
        return out
    z0 = a[:, 2]
    floor, top = zones.floor[zone], zones.top[zone]
    dz = d[:, 2]
    moving = dz != 0.0
    safe = np.where(moving, dz, 1.0)
    cuts = np.sort(np.column_stack([np.zeros(len(zone)), np.ones(len(zone)),
                                    np.where(moving, np.clip((floor - z0) / safe, 0.0, 1.0), 0.0),
                                    np.where(moving, np.clip((top - z0) / safe, 0.0, 1.0), 0.0)]),
                   axis=1)
    for k in range(3):  # the three pieces [cuts_k, cuts_k+1] of every segment (some empty)
        lo, hi = cuts[:, k], cuts[:, k + 1]
        p0 = a + lo[:, None] * d
        p1 = a + hi[:, None] * d
        mid = (p0[:, 2] + p1[:, 2]) / 2
        level = np.where(mid > top, top, np.where(mid < floor, floor, np.nan))
        np.minimum(out, _piece_distance(zones, p0, p1, zone, level), out=out)
    return out


def _piece_distance(zones: PolygonZones, p0: np.ndarray, p1: np.ndarray, zone: np.ndarray,
                    level: np.ndarray) -> np.ndarray:
    """Distance (n,) from pieces p0 → p1 (n, 3) to their zones' prisms, each piece wholly above
    the top or below the floor (``level``: that altitude) or within the band (NaN)."""
    counts = zones.first[zone + 1] - zones.first[zone]
    out = np.full(len(zone), math.inf)
    for rows in _edge_blocks(np.cumsum(counts)):
        n, cnt = rows.stop - rows.start, counts[rows]
        owner = np.repeat(np.arange(n), cnt)  # the pair of each (pair, edge) row
        edge = zones.first[zone[rows]][owner] + np.arange(len(owner)) - np.repeat(
            np.cumsum(cnt) - cnt, cnt)
        e0, w = zones.edges[:2, edge].T, zones.edges[2:4, edge].T
        lift = level[rows]
        band = np.isnan(lift)
        ez = np.where(band, 0.0, lift)  # within the band: horizontal (z = 0); else edges lifted
        a0 = np.column_stack([p0[rows, :2], np.where(band, 0.0, p0[rows, 2])])
        a1 = np.column_stack([p1[rows, :2], np.where(band, 0.0, p1[rows, 2])])
        dist = segment_segment_distance(a0[owner], (a1 - a0)[owner],
                                        np.column_stack([e0, ez[owner]]),
                                        np.column_stack([w, np.zeros(len(edge))]))
        best = np.full(n, math.inf)
        np.minimum.at(best, owner, dist)
        for end in (a0, a1):  # over the polygon at a piece's end: the vertical gap there
            x, y = end[owner, 0], end[owner, 1]
            crossing = (e0[:, 1] > y) != (e0[:, 1] + w[:, 1] > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                right = e0[:, 0] + (y - e0[:, 1]) / w[:, 1] * w[:, 0] > x
            over = np.bincount(owner, weights=crossing & right, minlength=n) % 2 == 1
            best = np.where(over, np.minimum(best, np.abs(end[:, 2] - ez)), best)
        out[rows] = best
    return out


def _edge_blocks(ends: np.ndarray) -> list[slice]:
    """Runs of pairs whose edges (cumulative counts ``ends``) fit in PRISM_BLOCK rows."""
    blocks, start = [], 0
    while start < len(ends):
        base = ends[start - 1] if start else 0
        stop = int(np.searchsorted(ends, base + PRISM_BLOCK, side="right"))
        stop = max(stop, start + 1)
        blocks.append(slice(start, stop))
        start = stop
    return blocks


def segment_segment_distance(p: np.ndarray, u: np.ndarray, q: np.ndarray, v: np.ndarray
                             ) -> np.ndarray:
    """Exact distances (n,) between segments p + s·u and q + t·v (n, w), s, t ∈ [0, 1]: the
    least of the four end-to-segment distances and, where it lies inside the square, the
    stationary point of the (convex) squared distance."""
    best = np.minimum(np.minimum(_point_segment(p, q, v), _point_segment(p + u, q, v)),
                      np.minimum(_point_segment(q, p, u), _point_segment(q + v, p, u)))
    r = p - q
    uu, uv, vv = (np.einsum("nw,nw->n", x, y) for x, y in ((u, u), (u, v), (v, v)))
    ur, vr = np.einsum("nw,nw->n", u, r), np.einsum("nw,nw->n", v, r)
    det = uu * vv - uv * uv
    proper = det > 1e-12 * uu * vv  # not parallel, neither degenerate
    safe = np.where(proper, det, 1.0)
    s = (uv * vr - vv * ur) / safe
    t = (uu * vr - uv * ur) / safe
    interior = proper & (s > 0.0) & (s < 1.0) & (t > 0.0) & (t < 1.0)
    gap = r + s[:, None] * u - t[:, None] * v
    return np.where(interior, np.minimum(best, np.sqrt(np.einsum("nw,nw->n", gap, gap))), best)


def _point_segment(x: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Distances (n,) from points x to segments q + t·v (n, w)."""
    vv = np.maximum(np.einsum("nw,nw->n", v, v), 1e-300)
    t = np.clip(np.einsum("nw,nw->n", x - q, v) / vv, 0.0, 1.0)
    gap = x - q - t[:, None] * v
    return np.sqrt(np.einsum("nw,nw->n", gap, gap))


def _vertical_gap(z0: np.ndarray, z1: np.ndarray, floor: np.ndarray, top: np.ndarray
                  ) -> np.ndarray:
    """How far a segment's altitudes [min(z0, z1), max(z0, z1)] lie above a zone's top or below
    its floor (0 when they meet the band; broadcast)."""
    above = np.minimum(z0, z1) - top
    below = floor - np.maximum(z0, z1)
    return np.maximum(np.maximum(above, below), 0.0)
