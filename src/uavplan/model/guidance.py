"""Artificial potential field (paper Eqs. 14–17) in path space, returned in decision space.

CPFIBA moves each bat by the APF acting on its waypoints; this module computes that displacement
for a whole population at once. Three designs are selectable (docs/algorithms.md has the
reasons):

``mode="paper"`` — the paper's field, with the true negative gradients of its potentials (its
printed Eqs. 16–17 are not the gradients of Eqs. 14–15):
  * attraction, Eq. 14, U_att = ½ ε ρ²(q, q_goal) → F = −ε (q − q_goal);
  * repulsion, Eq. 15, U_rep = ½ σ (1/ρ − 1/ρ0)² for ρ ≤ ρ0 → F = σ (1/ρ − 1/ρ0) / ρ² · ∇ρ, with
    ρ the distance to the no-fly boundary in units of the threat radius and ρ0 = 1.

``mode="jacobi"`` (our first improvement within the same idea) — the attractive potential is the
path's own length (an elastic band: each waypoint is pulled a fraction ε of the way to the point
that minimises the cost with its neighbours fixed, including the altitude/fuel term in 3D: one
Jacobi step of the band's linear system), and the repulsive potential is taken to its hard-wall
limit: a fraction σ of the smallest move along the waypoint's own decision axes that takes every
segment out of every no-fly zone (and above ground + clearance).

``mode="band"`` — the same potentials, with the band's system solved exactly instead of one
Jacobi step (which needs O(D²) steps to draw a path of D waypoints taut): the waypoints that
touch a zone or the ground from outside (the active constraints) are pinned where they are, and
the others solve the band's system between the pins — a straight line in the offsets, a
tridiagonal system in the altitudes with the fuel term on its diagonal (Thomas' algorithm, O(D),
vectorised over the population). Each bat moves a fraction ε of the way, then a fraction σ of
the exit push takes it out of the zones it still cuts.
"""

from __future__ import annotations

import numpy as np

from ..airspace.geometry import row_blocks
from ..terrain.ground import low_segments
from .cost import CostModel
from .encoding import Encoding

GUIDANCE_MODES = ("band", "jacobi", "paper")
#: Smallest normalised boundary distance in the paper's repulsive force (inside a zone → this).
_RHO_FLOOR = 0.05
#: Influence distance ρ0 in threat radii (paper mode).
_RHO0 = 1.0
#: Largest displacement per step, as a fraction of each decision variable's range.
_MAX_STEP = 0.1
#: Band mode keeps this relative margin outside no-fly radii, so a pushed path is strictly clear.
_MARGIN = 0.01
#: The exact band pins the waypoints of segments within this factor of the pushed-to radius
#: (and as close above the ground), so a waypoint just pushed out stays pinned next time.
CONTACT = 1.05
#: A push is never amplified by more than 1/this when the zone lies nearly along the axis.
_MIN_COSINE = 0.3
#: Terrain samples per segment in the band mode's ground push (the cost uses a denser check).
_GROUND_SAMPLES = 6
_GROUND_T = np.linspace(0.0, 1.0, _GROUND_SAMPLES + 1)


def _clip(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Project every coordinate onto [lower, upper]."""
    return np.minimum(np.maximum(X, lower), upper)


class PotentialField:
    """The APF of one encoding and cost model: ``field(X, attract, repel)`` is the displacement
    of the interior waypoints of each decision vector, shape (N, dims)."""

    def __init__(self, encoding: Encoding, cost: CostModel, mode: str = "band") -> None:
        """Bind the geometry; ``mode`` is "band" (default) or "paper" (see the module doc)."""
        if mode not in GUIDANCE_MODES:
            raise ValueError(f"guidance mode must be one of {GUIDANCE_MODES}, got {mode!r}")
        self.encoding, self.cost, self.mode = encoding, cost, mode

    def __call__(self, X: np.ndarray, attract: float, repel: float) -> np.ndarray:
        """The displacement at X (N, dims) with attraction ε and repulsion σ."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if self.mode == "band":
            return _taut_displacement(self.encoding, self.cost, X, attract, repel)
        if self.mode == "jacobi":
            return _band_displacement(self.encoding, self.cost, X, attract, repel)
        return _paper_displacement(self.encoding, self.cost, X, attract, repel)


def _band_displacement(enc: Encoding, cost: CostModel, X: np.ndarray, attract: float,
                       repel: float) -> np.ndarray:
    """Elastic-band relaxation, then a fraction σ of the exit push out of every no-fly zone."""
    N, D = X.shape[0], enc.count
    relaxed = [_relaxed_offsets(X[:, :D], attract)]
    if enc.dim == 3:
        z = np.concatenate([np.full((N, 1), enc.start[2]), X[:, D:], np.full((N, 1), enc.goal[2])],
                           axis=1)
        paths = enc.decode(X)
        h = np.hypot(*np.moveaxis(np.diff(paths[..., :2], axis=1), -1, 0))  # (N, D+1)
        # Newton point of k_len·(l_{i-1} + l_i) + k_fuel·W0·z²/(2H) in z_i, neighbours fixed.
        k_len = cost.k1 + cost.k3 * cost.fuel_per_length
        stiff_prev = k_len / np.maximum(h[:, :-1], 1e-9)
        stiff_next = k_len / np.maximum(h[:, 1:], 1e-9)
        fuel = cost.k3 * cost.hover_energy / cost.ceiling
        target = (stiff_prev * z[:, :-2] + stiff_next * z[:, 2:]) / (stiff_prev + stiff_next + fuel)
        relaxed.append(X[:, D:] + attract * (target - X[:, D:]))
    Y = _clip(relaxed[0] if len(relaxed) == 1 else np.concatenate(relaxed, axis=1), enc.lower,
             enc.upper)
    if repel:  # σ = 0 leaves the relaxed paths as they are: no push to compute
        Y = _clip(Y + repel * _exit_push(enc, cost, Y)[0], enc.lower, enc.upper)
    return Y - X


def _taut_displacement(enc: Encoding, cost: CostModel, X: np.ndarray, attract: float,
                       repel: float) -> np.ndarray:
    """The band's system solved exactly with the active constraints pinned, then a fraction σ
    of the exit push. Active: a waypoint that touches a zone or the ground from outside and
    that the free solution would move towards it (the other contacts are released)."""
    push, away = _exit_push(enc, cost, X, CONTACT)
    touching = (away != 0.0) & (push == 0.0)
    free = _taut(enc, cost, X, np.zeros_like(touching))
    pinned = touching & ((free - X) * away <= 0.0)
    T = _taut(enc, cost, X, pinned) if pinned.any() else free
    Y = _clip(X + attract * (T - X), enc.lower, enc.upper)
    if repel:
        Y = _clip(Y + repel * _exit_push(enc, cost, Y)[0], enc.lower, enc.upper)
    return Y - X


def _taut(enc: Encoding, cost: CostModel, X: np.ndarray, pinned: np.ndarray) -> np.ndarray:
    """The band's exact solution with the pinned coordinates held where they are."""
    D = enc.count
    T = np.empty_like(X)
    T[:, :D] = _pinned_line(X[:, :D], pinned[:, :D])
    if enc.dim == 3:
        paths = enc.decode(T)  # the horizontal track just solved
        h = np.hypot(*np.moveaxis(np.diff(paths[..., :2], axis=1), -1, 0))  # (N, D+1)
        stiff = (cost.k1 + cost.k3 * cost.fuel_per_length) / np.maximum(h, 1e-9)
        fuel = cost.k3 * cost.hover_energy / cost.ceiling
        T[:, D:] = _pinned_chain(X[:, D:], pinned[:, D:], stiff, fuel, enc.start[2],
                                 enc.goal[2])
        if cost.climb_slope is not None:
            T[:, D:] = _climb_envelope(T[:, D:], cost.climb_slope * h, enc.start[2], enc.goal[2])
    return T


def _climb_envelope(z: np.ndarray, rise: np.ndarray, first: float, last: float) -> np.ndarray:
    """The lowest altitudes ≥ z that keep every step within the climb limit (|Δz| ≤ rise, the
    limit over each segment's horizontal length), raising valleys only — never lowering a
    point, so the ground clearance can only improve: one forward and one backward pass."""
    N, D = z.shape
    out = np.concatenate([np.full((N, 1), first), z, np.full((N, 1), last)], axis=1)
    for i in range(1, D + 1):
        np.maximum(out[:, i], out[:, i - 1] - rise[:, i - 1], out=out[:, i])
    for i in range(D, 0, -1):
        np.maximum(out[:, i], out[:, i + 1] - rise[:, i], out=out[:, i])
    return out[:, 1:-1]


def _pinned_line(values: np.ndarray, pinned: np.ndarray) -> np.ndarray:
    """Each row's free entries on the straight line between its nearest pinned neighbours
    (start and goal are pinned at offset 0): the exact taut offsets, (N, D)."""
    N, D = values.shape
    v = np.zeros((N, D + 2))
    v[:, 1:-1] = values
    pin = np.ones((N, D + 2), dtype=bool)
    pin[:, 1:-1] = pinned
    index = np.broadcast_to(np.arange(D + 2), (N, D + 2))
    before = np.maximum.accumulate(np.where(pin, index, 0), axis=1)
    after = np.minimum.accumulate(np.where(pin, index, D + 1)[:, ::-1], axis=1)[:, ::-1]
    rows = np.arange(N)[:, None]
    span = np.maximum(after - before, 1)
    share = (index - before) / span
    line = v[rows, before] + share * (v[rows, after] - v[rows, before])
    return np.where(pin, v, line)[:, 1:-1]


def _pinned_chain(targets: np.ndarray, pinned: np.ndarray, stiff: np.ndarray, fuel: float,
                  first: float, last: float) -> np.ndarray:
    """Altitudes minimising Σ stiff_i·(z_{i+1} − z_i)²/2 + fuel·Σ z_i²/2 with z_0 = first,
    z_{D+1} = last and the pinned entries at their targets: the tridiagonal system
    (s_prev + s_next + fuel)·z_i − s_prev·z_{i−1} − s_next·z_{i+1} = 0, solved per row by
    Thomas' algorithm, the loop running over the D waypoints, not the rows."""
    N, D = targets.shape
    lower = np.where(pinned, 0.0, -stiff[:, :-1])  # coefficient of z_{i−1}
    upper = np.where(pinned, 0.0, -stiff[:, 1:])  # coefficient of z_{i+1}
    diag = np.where(pinned, 1.0, stiff[:, :-1] + stiff[:, 1:] + fuel)
    rhs = np.where(pinned, targets, 0.0)
    rhs[:, 0] -= lower[:, 0] * first
    rhs[:, -1] -= upper[:, -1] * last
    c = np.empty((N, D))
    d = np.empty((N, D))
    c[:, 0] = upper[:, 0] / diag[:, 0]
    d[:, 0] = rhs[:, 0] / diag[:, 0]
    for i in range(1, D):
        m = diag[:, i] - lower[:, i] * c[:, i - 1]
        c[:, i] = upper[:, i] / m
        d[:, i] = (rhs[:, i] - lower[:, i] * d[:, i - 1]) / m
    z = np.empty((N, D))
    z[:, -1] = d[:, -1]
    for i in range(D - 2, -1, -1):
        z[:, i] = d[:, i] - c[:, i] * z[:, i + 1]
    return z


def _relaxed_offsets(offsets: np.ndarray, attract: float) -> np.ndarray:
    """o + ε·((o_prev + o_next)/2 − o) per waypoint (start and goal have offset 0), shape (N, D).

    The paths are laid end to end in one zero-padded row, so each step is one contiguous array
    operation; the two values that straddle two paths are computed and dropped.
    """
    N, D = offsets.shape
    padded = np.zeros((N, D + 2))
    padded[:, 1:-1] = offsets
    flat = padded.reshape(-1)
    moved = np.empty(N * (D + 2))
    step = moved[:-2]
    np.add(flat[:-2], flat[2:], out=step)
    step *= 0.5
    step -= flat[1:-1]
    step *= attract
    step += flat[1:-1]
    return moved.reshape(N, D + 2)[:, :D]


def _exit_push(enc: Encoding, cost: CostModel, X: np.ndarray, contact: float = 1.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """Per waypoint, the move along its decision axes that takes adjacent segments out of zones
    (and, in 3D, above ground + clearance); with ``contact`` > 1 also, per waypoint, the
    direction (±1 per decision axis, 0 for none) that leads away from a zone or the ground it
    touches: a segment within ``contact`` times the pushed-to radius (or that close above the
    ground) marks its ends."""
    N, D = X.shape[0], enc.count
    paths = enc.decode(X)
    seg = np.diff(paths, axis=1) if enc.dim == 3 else None  # the ground push needs them too
    blocks = enc.dim - 1
    push = np.zeros((blocks, N, D + 1))  # per segment: signed move along the normal[, up]
    away = np.zeros((blocks, N, D + 1))  # per segment in contact: the way out
    if len(cost.zone_radii):
        starts, steps = cost.segment_rows(paths, seg)  # (dim, M), centred
        reach = cost.zone_radii * (1 + _MARGIN)
        offset_rows = sum(len(zones.weights) for zones in cost.zone_groups)
        flat, flat_away = push.reshape(blocks, -1), away.reshape(blocks, -1)
        for cols in row_blocks(starts.shape[1], offset_rows):
            inside, moves = _deepest_zone_push(cost, enc.normal, reach, starts[:, cols],
                                               steps[:, cols], contact)
            flat[:, inside + cols.start] = moves[:blocks]
            if contact != 1.0:
                flat_away[:, inside + cols.start] = moves[blocks:]
    if cost.polygons is not None:
        starts, steps = cost.segment_rows(paths, seg)
        _polygon_push(cost, enc.normal, starts, steps, push, away, contact)
    # Each interior waypoint takes the larger push of its two adjacent segments.
    size = np.abs(push[0]) if enc.dim == 2 else np.abs(push[0]) + np.abs(push[1])
    left_bigger = size[:, :-1] >= size[:, 1:]
    step = np.where(left_bigger, push[..., :-1], push[..., 1:])
    out = np.where(away[..., :-1] != 0, away[..., :-1], away[..., 1:])
    if enc.dim == 3:
        up, grounded = _ground_push(cost, paths, seg, contact)
        step[1] += up
        out[1] = np.where(grounded, 1.0, out[1])
    return step.transpose(1, 0, 2).reshape(N, -1), out.transpose(1, 0, 2).reshape(N, -1)


def _deepest_zone_push(cost: CostModel, normal: np.ndarray, reach: np.ndarray, starts: np.ndarray,
                       steps: np.ndarray, contact: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The segments within ``contact`` times the margin of some zone and, for each, the move
    that takes it out of the deepest one (zero for one already outside the margin): (segment
    indices, moves (dim − 1, n): along the normal[, up])."""
    groups = [zones.offsets(starts, steps) for zones in cost.zone_groups]
    d2 = [g.norm2() for g in groups]
    d2 = d2[0] if len(d2) == 1 else np.vstack(d2)
    detect = reach * reach if contact == 1.0 else (contact * reach) ** 2
    inside = np.flatnonzero((d2 < cost.column_block(detect, d2.shape[1])).any(axis=0))
    d = np.sqrt(d2[:, inside])
    worst = np.argmax(reach[:, None] - d, axis=0)
    dist = d[worst, np.arange(len(inside))]
    away = np.zeros((len(starts), len(inside)))  # center → closest point, world axes
    for g in groups:
        first, K = g.zones.first, len(g.zones)
        sel = slice(None) if len(groups) == 1 else (worst >= first) & (worst < first + K)
        rows = g.away(worst[sel] - first, inside[sel])
        for j, row in enumerate(rows):
            away[j, sel] = row
    through = dist <= 1e-12  # segment through the center: push along the normal
    safe = np.where(through, 1.0, dist)
    moves = np.empty((len(starts) - 1, len(inside)))
    np.divide(away[0] * normal[0] + away[1] * normal[1], safe, out=moves[0])
    moves[0][through] = 1.0
    cos2 = moves[0] * moves[0]
    if len(moves) == 2:
        np.divide(away[2], safe, out=moves[1])
        cos2 += moves[1] * moves[1]
    depth = reach[worst] - dist
    if contact != 1.0:  # a segment in contact but outside the margin is not pushed
        np.maximum(depth, 0.0, out=depth)
        outward = np.sign(moves)  # which way along the normal[, up] leads away from the zone
        moves *= depth / np.maximum(cos2, _MIN_COSINE ** 2)
        return inside, np.concatenate([moves, outward])
    moves *= depth / np.maximum(cos2, _MIN_COSINE ** 2)
    return inside, moves


def _polygon_push(cost: CostModel, normal: np.ndarray, starts: np.ndarray, steps: np.ndarray,
                  push: np.ndarray, away: np.ndarray, contact: float) -> None:
    """Add the polygon zones to the per-segment pushes (blocks, N, S), in place: a segment
    that enters a zone gets the smallest translation that clears it — across itself, to
    either side of the zone's extent in its slab (PolygonZones.pair_extent), or in 3D over
    the top or under the floor of a bounded prism — plus the relative margin, where it is
    larger than the round zones' push; with ``contact`` > 1, a segment near a zone also
    marks the way away from it along the normal."""
    zones = cost.polygons
    dim = len(starts)
    reach = (contact - 1.0) * zones.circles.radii.max() if contact != 1.0 else 0.0
    seg, zone = zones.pairs(starts, steps, reach)
    if not len(seg):
        return
    p, v = starts[:, seg].T, steps[:, seg].T
    depth = zones.pair_depth(p, v, zone)[0]
    flat_push, flat_away = push.reshape(len(push), -1), away.reshape(len(away), -1)
    n_max, n_min = zones.pair_extent(p, v, zone)
    length = np.hypot(v[:, 0], v[:, 1])
    # the segment's left normal n̂ against the encoding's normal: the move along the latter
    cosine = (-v[:, 1] * normal[0] + v[:, 0] * normal[1]) / np.maximum(length, 1e-300)
    margin = _MARGIN * zones.circles.radii[zone]
    side = np.where(n_max <= -n_min, 1.0, -1.0)  # clear to +n̂ (by n_max) or to −n̂
    across = np.where(side > 0, n_max, -n_min) + margin
    along = side * across / np.where(np.abs(cosine) < _MIN_COSINE,
                                     np.copysign(_MIN_COSINE, cosine + 0.0), cosine)
    moves = np.zeros((len(push), len(seg)))
    moves[0] = np.where(np.isfinite(along), along, 0.0)
    if dim == 3:  # over the top or under the floor, when shorter
        z0, z1 = p[:, 2], p[:, 2] + v[:, 2]
        up = zones.top[zone] - np.minimum(z0, z1) + margin
        down = zones.floor[zone] - np.maximum(z0, z1) - margin
        vertical = np.where(np.abs(up) <= np.abs(down), up, down)
        vertical = np.where(np.isfinite(vertical), vertical, np.inf)
        lift = np.abs(vertical) < np.abs(moves[0])
        moves[1] = np.where(lift, vertical, 0.0)
        moves[0] = np.where(lift, 0.0, moves[0])
    entering = depth > 0.0
    size = np.abs(moves).sum(axis=0)
    current = np.abs(flat_push[:, seg]).sum(axis=0)
    take = entering & (size > current)
    flat_push[:, seg[take]] = moves[:, take]
    if contact != 1.0:  # near but clear: the way out along the normal[, up]
        near = ~entering & (zones.pair_distance(p, v, zone) < reach)
        outward = np.zeros((len(away), len(seg)))
        clear_side = np.where(n_max <= 0.0, 1.0, np.where(n_min >= 0.0, -1.0, 0.0))
        outward[0] = np.sign(clear_side * cosine)
        free = near & (flat_away[0, seg] == 0.0)
        flat_away[:, seg[free]] = outward[:, free]


def _ground_push(cost: CostModel, paths: np.ndarray, seg: np.ndarray, contact: float = 1.0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Upward move of each interior waypoint that lifts its segments to ground + clearance, and
    which waypoints have a segment within (contact − 1)·(clearance + 1 m) above that."""
    N, S = seg.shape[:2]
    a = paths[:, :-1].reshape(N * S, 3)
    d = seg.reshape(N * S, 3)
    slack = (contact - 1.0) * (cost.min_clearance + 1.0)
    lowest = (np.minimum(a[:, 2], a[:, 2] + d[:, 2]) - slack) / (1 + _MARGIN)
    todo, ground = low_segments(cost.terrain, a[:, :2], d[:, :2], lowest, cost.min_clearance,
                                _GROUND_T)
    short = np.zeros(N * S)
    floor = (ground + cost.min_clearance) * (1 + _MARGIN)
    short[todo] = np.max(floor - (a[todo, None, 2] + _GROUND_T * d[todo, None, 2]), axis=1)
    near = (short > -slack).reshape(N, S) if contact != 1.0 else np.zeros((N, S), dtype=bool)
    short = np.maximum(short, 0.0).reshape(N, S)
    return np.maximum(short[:, :-1], short[:, 1:]), near[:, :-1] | near[:, 1:]


def _paper_displacement(enc: Encoding, cost: CostModel, X: np.ndarray, attract: float,
                        repel: float) -> np.ndarray:
    """The paper's field: goal attraction and boundary-distance repulsion, projected."""
    paths = enc.decode(X)
    inner = paths[:, 1:-1]
    force = -attract * (inner - enc.goal)
    for centers, radii, width in ((cost.disk_centers, cost.disk_radii, 2),
                                  (cost.sphere_centers, cost.sphere_radii, 3)):
        if len(radii) == 0:
            continue
        diff = inner[..., None, :width] - centers  # (N, D, K, w)
        dist = np.sqrt(np.einsum("ndkw,ndkw->ndk", diff, diff))
        rho = np.maximum(dist / radii - 1.0, _RHO_FLOOR)
        magnitude = np.where(rho < _RHO0, (1.0 / rho - 1.0 / _RHO0) / rho ** 2, 0.0) * radii
        direction = diff / np.maximum(dist, 1e-12)[..., None]
        force[..., :width] += repel * np.einsum("ndk,ndkw->ndw", magnitude, direction)
    step = force[..., :2] @ enc.normal
    if enc.dim == 3:
        step = np.concatenate([step, force[..., 2]], axis=1)
    limit = _MAX_STEP * (enc.upper - enc.lower)
    return np.clip(step, -limit, limit)
