"""Exact length of the shortest collision-free planar path among disks and polygons.

Method (tangent visibility graph). A shortest path among disks and polygons is a taut string:
straight segments that are tangent to the disks they leave and meet or end at polygon
vertices, joined by arcs along the circles. So the graph has these nodes and edges:

* nodes: the "points" -- start, goal and every polygon vertex -- and tangent points on the
  circles: the two tangent points from every point to every circle, and the endpoints of the
  (up to) four bitangents of every pair of circles (two outer; two inner when apart);
* segment edges: point-point, point-to-circle tangents and the bitangents, weighted by length,
  kept only if they enter no disk interior (centre-to-segment distance >= radius), cross no
  polygon edge and do not run through a polygon's interior;
* arc edges: on each circle, between tangent points adjacent in angle, weighted by
  ``r * angle`` and kept only if the arc crosses neither the angular interval that an
  overlapping disk cuts out of that circle nor a polygon edge.

Dijkstra (scipy.sparse.csgraph) on this graph gives the exact length. Touching a disk or a
polygon edge is allowed (tolerance ``1e-9`` times the scene size); disks contained in another
disk are dropped. Every test is vectorised with NumPy over edges and obstacles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ..errors import UserError

if TYPE_CHECKING:
    from .scenario import Scenario

TWO_PI = 2.0 * np.pi
ARC_STEP = np.deg2rad(2.0)
ANGLE_TOL = 1e-9
TINY_WEIGHT = 1e-300  # stands in for zero-length edges, which sparse graphs would drop
#: Most disks scenario_geodesic takes on (0.4 s at 100 random disks, 6 s at 300, 170 s at 1000).
MAX_EXACT_DISKS = 200
#: Candidate segments tested against the obstacles per block (bounds the temporaries).
_BLOCK = 4096


@dataclass(frozen=True)
class Geodesic:
    """Shortest collision-free path: its exact length and a finely sampled polyline."""

    length: float
    points: np.ndarray  # (M, 2), start first, goal last, arcs sampled at <= 2 degrees


@dataclass(frozen=True)
class Polygons:
    """Polygonal obstacles as flat arrays: every edge, which polygon it belongs to, and the
    vertices. Polygons are lists of rings (exterior, then holes; the interior is the even-odd
    rule); walls are open polylines with no interior (edges that may not be crossed)."""

    edges_a: np.ndarray  # (E, 2)
    edges_b: np.ndarray  # (E, 2)
    edge_polygon: np.ndarray  # (E,) polygon of each edge; -1 for wall edges
    vertices: np.ndarray  # (V, 2)

    @classmethod
    def of(cls, polygons: Sequence[Sequence[ArrayLike]] = (),
           walls: Sequence[ArrayLike] = ()) -> Polygons:
        """From polygons (lists of rings (V_i, 2)) and walls (polylines (V_i, 2))."""
        a, b, owner, verts = [], [], [], []
        for k, rings in enumerate(polygons):
            for ring in rings:
                r = np.asarray(ring, dtype=float).reshape(-1, 2)
                if len(r) > 1 and np.array_equal(r[0], r[-1]):
                    r = r[:-1]
                a.append(r)
                b.append(np.roll(r, -1, axis=0))
                owner.append(np.full(len(r), k))
                verts.append(r)
        for wall in walls:
            w = np.asarray(wall, dtype=float).reshape(-1, 2)
            a.append(w[:-1])
            b.append(w[1:])
            owner.append(np.full(len(w) - 1, -1))
            verts.append(w)
        if not a:
            z = np.zeros((0, 2))
            return cls(z, z, np.zeros(0, dtype=int), z)
        return cls(np.concatenate(a), np.concatenate(b), np.concatenate(owner),
                   np.concatenate(verts))

    def __len__(self) -> int:
        """The number of edges."""
        return len(self.edges_a)

    @property
    def has_interior(self) -> bool:
        """True when some edge belongs to a polygon (walls have no interior)."""
        return bool(np.any(self.edge_polygon >= 0))


def _unit(theta: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 2) at angles theta."""
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _validate(start: ArrayLike, goal: ArrayLike, centers: ArrayLike, radii: ArrayLike
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Check shapes and values; return float arrays start (2,), goal (2,), centers, radii."""
    s = np.asarray(start, dtype=float).reshape(-1)
    g = np.asarray(goal, dtype=float).reshape(-1)
    c = np.asarray(centers, dtype=float).reshape(-1, 2) if np.size(centers) else np.zeros((0, 2))
    r = np.asarray(radii, dtype=float).reshape(-1)
    if s.shape != (2,) or g.shape != (2,):
        raise UserError("geodesic: start and goal must be 2D points (x, y)")
    if c.shape[0] != r.shape[0]:
        raise UserError(f"geodesic: {c.shape[0]} disk centres but {r.shape[0]} radii")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(g)) and np.all(np.isfinite(c))):
        raise UserError("geodesic: start, goal and disk centres must be finite")
    if not np.all(np.isfinite(r) & (r > 0)):
        raise UserError("geodesic: disk radii must be positive and finite")
    return s, g, c, r


def _drop_contained(c: np.ndarray, r: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Remove disks lying inside another disk (and duplicates), which never shape the path.

    Only pairs closer than the largest radius can nest; a k-d tree finds them, so memory stays
    linear in the number of disks for scattered fields.
    """
    if len(r) < 2:
        return c, r
    from scipy.spatial import cKDTree

    pairs = cKDTree(c).query_pairs(float(r.max()) + tol, output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]  # a < b
    d = np.linalg.norm(c[a] - c[b], axis=1)
    a_in_b = d + r[a] <= r[b] + tol
    b_in_a = d + r[b] <= r[a] + tol
    same = a_in_b & b_in_a
    drop = np.zeros(len(r), dtype=bool)
    drop[a[a_in_b & ~same]] = True
    drop[b[b_in_a & ~same]] = True
    drop[b[same]] = True  # of two equal disks, keep the first given
    return c[~drop], r[~drop]


def _point_tangents(p: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Angles (P, K, 2) of the two tangent points from each point p (P, 2) to each circle."""
    rel = p[:, None, :] - c[None]
    d = np.linalg.norm(rel, axis=-1)
    theta = np.arctan2(rel[..., 1], rel[..., 0])
    alpha = np.arccos(np.clip(r / np.maximum(d, 1e-300), -1.0, 1.0))
    return np.stack([theta + alpha, theta - alpha], axis=-1)


def _bitangents(c: np.ndarray, r: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bitangents of all circle pairs: circle i, circle j, angle on i, angle on j (each (B,))."""
    i, j = np.triu_indices(len(r), k=1)
    rel = c[j] - c[i]
    d = np.linalg.norm(rel, axis=1)
    theta = np.arctan2(rel[:, 1], rel[:, 0])
    beta = np.arccos(np.clip((r[i] - r[j]) / d, -1.0, 1.0))
    outer_i = np.concatenate([theta + beta, theta - beta])
    outer_j = outer_i
    apart = d >= r[i] + r[j]
    gamma = np.arccos(np.clip((r[i] + r[j]) / d, -1.0, 1.0))[apart]
    th = theta[apart]
    inner_i = np.concatenate([th + gamma, th - gamma])
    inner_j = inner_i + np.pi
    ii = np.concatenate([i, i, i[apart], i[apart]])
    jj = np.concatenate([j, j, j[apart], j[apart]])
    return ii, jj, np.concatenate([outer_i, inner_i]), np.concatenate([outer_j, inner_j])


def _inside_polygons(p: np.ndarray, polys: Polygons) -> np.ndarray:
    """Mask (M,): points strictly inside some polygon (even-odd rule over its rings)."""
    out = np.zeros(len(p), dtype=bool)
    if not polys.has_interior or len(p) == 0:
        return out
    ring = polys.edge_polygon >= 0
    a, b, owner = polys.edges_a[ring], polys.edges_b[ring], polys.edge_polygon[ring]
    n_poly = int(owner.max()) + 1
    step = max(1, _BLOCK * 16 // len(a))
    for s in range(0, len(p), step):
        q = p[s:s + step]
        y, x = q[:, None, 1], q[:, None, 0]
        straddle = (a[None, :, 1] > y) != (b[None, :, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xs = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (
                b[None, :, 1] - a[None, :, 1])
        rows, cols = np.nonzero(straddle & (xs > x))
        counts = np.bincount(rows * n_poly + owner[cols], minlength=len(q) * n_poly)
        out[s:s + len(q)] = (counts.reshape(len(q), n_poly) % 2 == 1).any(axis=1)
    return out


def _segments_clear(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray,
                    polys: Polygons, tol: float) -> np.ndarray:
    """Mask (E,): segments a-b that enter no disk interior and no polygon (touching allowed)."""
    ok = np.ones(len(a), dtype=bool)
    step = max(1, _BLOCK * 16 // max(1, len(r) + len(polys)))
    for s in range(0, len(a), step):
        sl = slice(s, s + step)
        ok[sl] = _block_clear(a[sl], b[sl], c, r, polys, tol)
    return ok


def _block_clear(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray,
                 polys: Polygons, tol: float) -> np.ndarray:
    ok = np.ones(len(a), dtype=bool)
    ab = b - a
    if len(r):
        len2 = np.einsum("ij,ij->i", ab, ab)
        ac = c[None, :, :] - a[:, None, :]  # (E, K, 2)
        t = np.einsum("ekd,ed->ek", ac, ab) / np.maximum(len2, 1e-300)[:, None]
        t = np.clip(t, 0.0, 1.0)
        nearest = a[:, None, :] + t[..., None] * ab[:, None, :]
        dist = np.linalg.norm(nearest - c[None, :, :], axis=-1)
        ok &= np.all(dist >= r[None, :] - tol, axis=1)
    if len(polys):
        pa, pb = polys.edges_a, polys.edges_b
        e = pb - pa
        # proper crossings: each segment's endpoints strictly on opposite sides of the edge's
        # line and vice versa (touching at a vertex or along an edge is allowed)
        d1 = _cross(e[None], a[:, None] - pa[None])
        d2 = _cross(e[None], b[:, None] - pa[None])
        d3 = _cross(ab[:, None], pa[None] - a[:, None])
        d4 = _cross(ab[:, None], pb[None] - a[:, None])
        scale = tol * (np.linalg.norm(e, axis=1)[None] + np.linalg.norm(ab, axis=1)[:, None])
        cross = ((d1 > scale) & (d2 < -scale) | (d1 < -scale) & (d2 > scale)) & (
            (d3 > scale) & (d4 < -scale) | (d3 < -scale) & (d4 > scale))
        ok &= ~cross.any(axis=1)
        # a segment between vertices may cross no edge and still run through the interior
        if polys.has_interior:
            for f in (0.5, 0.25, 0.75):
                ok[ok] &= ~_inside_polygons(a[ok] + f * ab[ok], polys)
    return ok


def _blocked_intervals(c: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For circle i and disk j: start angle (K, K) and width of the arc of i inside disk j."""
    rel = c[None, :, :] - c[:, None, :]
    d = np.linalg.norm(rel, axis=-1)
    phi = np.arctan2(rel[..., 1], rel[..., 0])
    crossing = (d < r[:, None] + r[None, :]) & (d > np.abs(r[:, None] - r[None, :]))
    cos_a = (r[:, None] ** 2 + d**2 - r[None, :] ** 2) / np.maximum(2 * r[:, None] * d, 1e-300)
    alpha = np.where(crossing, np.arccos(np.clip(cos_a, -1.0, 1.0)), 0.0)
    return phi - alpha, 2.0 * alpha


def _arcs_clear(circle: np.ndarray, a: np.ndarray, length: np.ndarray,
                c: np.ndarray, r: np.ndarray, polys: Polygons) -> np.ndarray:
    """Mask (A,): ccw arcs [a, a + length] on `circle` that pass through no other disk and
    cross no polygon edge."""
    start, width = _blocked_intervals(c, r)
    s, w = start[circle], width[circle]  # (A, K)
    enters = np.mod(s - a[:, None], TWO_PI) < length[:, None] - ANGLE_TOL
    # an arc whose start sits on the blocked interval's edge may round to just inside it
    begins_inside = np.mod(a[:, None] - s, TWO_PI) < w - ANGLE_TOL
    ok = ~np.any((w > 0) & (enters | begins_inside), axis=1)
    if len(polys) and len(circle):
        ok &= ~_arcs_cross_edges(c[circle], r[circle], a, length, polys)
    return ok


def _arcs_cross_edges(cc: np.ndarray, rr: np.ndarray, a: np.ndarray, length: np.ndarray,
                      polys: Polygons) -> np.ndarray:
    """Mask (A,): arcs (centre cc, radius rr, from angle a over length) meeting a polygon edge
    strictly inside the arc."""
    pa, e = polys.edges_a, polys.edges_b - polys.edges_a
    f = pa[None] - cc[:, None]  # (A, E, 2)
    ee = np.einsum("ed,ed->e", e, e)
    fe = np.einsum("aed,ed->ae", f, e)
    ff = np.einsum("aed,aed->ae", f, f)
    disc = fe * fe - ee[None] * (ff - rr[:, None] ** 2)
    hit = np.zeros(len(a), dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        for sign in (-1.0, 1.0):
            t = (-fe + sign * root) / ee[None]
            valid = (disc > 0) & (t > 0) & (t < 1)
            p = f + t[..., None] * e[None]
            ang = np.arctan2(p[..., 1], p[..., 0])
            inside = np.mod(ang - a[:, None], TWO_PI)
            hit |= (valid & (inside > ANGLE_TOL) & (inside < length[:, None] - ANGLE_TOL)).any(1)
    return hit


def _arc_edges(circle: np.ndarray, angle: np.ndarray) -> tuple[np.ndarray, ...]:
    """Arcs between angularly adjacent nodes of each circle: (u, v, ccw length) index arrays."""
    nodes = np.flatnonzero(circle >= 0)
    order = nodes[np.lexsort((angle[nodes], circle[nodes]))]
    circ = circle[order]
    first = np.r_[True, circ[1:] != circ[:-1]]
    group_start = np.maximum.accumulate(np.where(first, np.arange(len(order)), 0))
    last = np.r_[circ[1:] != circ[:-1], True]
    nxt = np.where(last, group_start, np.arange(len(order)) + 1)
    u, v = order, order[nxt]
    sweep = np.mod(angle[v] - angle[u], TWO_PI)
    keep = u != v
    return u[keep], v[keep], sweep[keep]


@dataclass(frozen=True)
class _Graph:
    """Tangent-graph nodes and candidate edges (segments and arcs) before the search."""

    xy: np.ndarray  # (n, 2) node positions; 0 = start, 1 = goal, then polygon vertices
    circle: np.ndarray  # (n,) circle index of each node, -1 for points
    angle: np.ndarray  # (n,) angle of each node on its circle, in [0, 2pi)
    u: np.ndarray  # (E,) edge endpoints, u < v
    v: np.ndarray
    weight: np.ndarray  # (E,) true edge length
    sweep: np.ndarray  # (E,) signed arc angle from u to v (0 for segments)


def _build_graph(points: np.ndarray, c: np.ndarray, r: np.ndarray, polys: Polygons,
                 tol: float) -> _Graph:
    """Nodes, valid segments and valid arcs of the tangent graph over points (start, goal,
    polygon vertices) and circles."""
    n_pts, k = len(points), len(r)
    tan = _point_tangents(points, c, r)  # (P, K, 2)
    bi, bj, ai, aj = _bitangents(c, r)
    nb = len(bi)
    circle = np.concatenate([np.full(n_pts, -1), np.tile(np.repeat(np.arange(k), 2), n_pts),
                             bi, bj])
    angle = np.mod(np.concatenate([np.zeros(n_pts), tan.ravel(), ai, aj]), TWO_PI)
    on = circle >= 0
    xy = np.empty((len(circle), 2))
    xy[:n_pts] = points
    xy[on] = c[circle[on]] + r[circle[on], None] * _unit(angle[on])
    pi, pj = np.triu_indices(n_pts, k=1)
    first_tan, first_bi = n_pts, n_pts + 2 * k * n_pts
    su = np.concatenate([pi, np.repeat(np.arange(n_pts), 2 * k), first_bi + np.arange(nb)])
    sv = np.concatenate([pj, first_tan + np.arange(2 * k * n_pts), first_bi + nb + np.arange(nb)])
    ok = _segments_clear(xy[su], xy[sv], c, r, polys, tol)
    su, sv = su[ok], sv[ok]
    used = np.zeros(len(circle), dtype=bool)
    used[su] = used[sv] = True
    circle = np.where(used, circle, -2)  # unused tangent points get no arcs
    au, av, alen = _arc_edges(np.where(circle >= 0, circle, -1), angle)
    ok = _arcs_clear(circle[au], angle[au], alen, c, r, polys)
    au, av, alen = au[ok], av[ok], alen[ok]
    seg_w = np.linalg.norm(xy[sv] - xy[su], axis=1)
    u = np.concatenate([su, au])
    v = np.concatenate([sv, av])
    weight = np.concatenate([seg_w, r[circle[au]] * alen])
    sweep = np.concatenate([np.zeros(len(su)), alen])
    flip = u > v
    u, v = np.where(flip, v, u), np.where(flip, u, v)
    sweep = np.where(flip, -sweep, sweep)
    return _Graph(xy, circle, angle, u, v, weight, sweep)


def _cheapest_edges(graph: _Graph) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique pair keys u*n+v and, per key, the index of its shortest edge."""
    n = len(graph.circle)
    key = graph.u * n + graph.v
    order = np.lexsort((graph.weight, key))
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    return key[order][first], order[first]


def _sample_arc(center: np.ndarray, radius: float, a0: float, sweep: float) -> np.ndarray:
    """Points along an arc after its start, at most ARC_STEP apart in angle."""
    steps = max(1, int(np.ceil(abs(sweep) / ARC_STEP)))
    theta = a0 + sweep * np.arange(1, steps + 1) / steps
    return center + radius * _unit(theta)


def _polyline(graph: _Graph, nodes: list[int], edges: np.ndarray,
              c: np.ndarray, r: np.ndarray, tol: float) -> np.ndarray:
    """Polyline through the path's nodes, with arcs sampled finely."""
    parts = [graph.xy[nodes[:1]]]
    for a, b, e in zip(nodes[:-1], nodes[1:], edges, strict=True):
        sweep = graph.sweep[e]
        if sweep == 0.0:
            parts.append(graph.xy[[b]])
            continue
        k = graph.circle[a]
        signed = sweep if a == graph.u[e] else -sweep
        pts = _sample_arc(c[k], r[k], graph.angle[a], signed)
        pts[-1] = graph.xy[b]
        parts.append(pts)
    points = np.concatenate(parts)
    keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > tol]
    if not keep[-1] and len(points) > 2:
        keep[np.flatnonzero(keep[:-1])[-1]] = len(np.flatnonzero(keep)) == 1
    keep[-1] = True
    return points[keep]


def shortest_path(start: ArrayLike, goal: ArrayLike, centers: ArrayLike, radii: ArrayLike,
                  polygons: Sequence[Sequence[ArrayLike]] = (),
                  walls: Sequence[ArrayLike] = ()) -> Geodesic:
    """Exact shortest path from start to goal that enters no disk interior and no polygon and
    crosses no wall.

    ``polygons``: each a list of rings (V, 2), the exterior first, then holes; ``walls``: open
    polylines (V, 2) that may be touched but not crossed (they force a homotopy class).
    """
    s, g, c, r = _validate(start, goal, centers, radii)
    polys = Polygons.of(polygons, walls)
    extent = [s, g, c.ravel(), r, polys.vertices.ravel()]
    scale = max(1.0, float(np.max(np.abs(np.concatenate(extent)))))
    tol = 1e-9 * scale
    for name, p in (("start", s), ("goal", g)):
        inside = np.linalg.norm(c - p, axis=1) < r - tol
        if np.any(inside):
            k = int(np.flatnonzero(inside)[0])
            raise UserError(f"geodesic: {name} {tuple(p)} lies inside no-fly disk {k} "
                            f"(centre {tuple(c[k])}, radius {r[k]:g})")
        if _inside_polygons(p[None], polys)[0]:
            raise UserError(f"geodesic: {name} {tuple(p)} lies inside a no-fly polygon")
    c, r = _drop_contained(c, r, tol)
    verts = polys.vertices
    if len(verts):  # vertices inside a disk or another polygon never shape the path
        dist = np.linalg.norm(verts[:, None] - c[None], axis=2) if len(r) else None
        free = np.ones(len(verts), dtype=bool) if dist is None else np.all(dist >= r - tol, 1)
        verts = verts[free]
    graph = _build_graph(np.concatenate([[s, g], verts]), c, r, polys, tol)
    n = len(graph.circle)
    keys, best = _cheapest_edges(graph)
    matrix = csr_matrix((np.maximum(graph.weight[best], TINY_WEIGHT), (keys // n, keys % n)),
                        shape=(n, n))
    dist, pred = dijkstra(matrix, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise UserError("geodesic: no collision-free path from start to goal "
                        "(one of them is enclosed by no-fly zones)")
    nodes = [1]
    while nodes[-1] != 0:
        nodes.append(int(pred[nodes[-1]]))
    nodes.reverse()
    a, b = np.array(nodes[:-1]), np.array(nodes[1:])
    edges = best[np.searchsorted(keys, np.minimum(a, b) * n + np.maximum(a, b))]
    length = float(np.sum(graph.weight[edges]))
    return Geodesic(length=length, points=_polyline(graph, nodes, edges, c, r, tol))


def shortest_length(start: ArrayLike, goal: ArrayLike, centers: ArrayLike, radii: ArrayLike,
                    polygons: Sequence[Sequence[ArrayLike]] = ()) -> float:
    """Exact length of the shortest collision-free path (see shortest_path)."""
    return shortest_path(start, goal, centers, radii, polygons).length


def scenario_geodesic(scenario: Scenario) -> float | None:
    """The exact shortest collision-free length of a 2D scenario (None in 3D, and above
    MAX_EXACT_DISKS disks, where the exact tangent graph's K³ work would take minutes)."""
    if scenario.dim != 2 or len(scenario.threats) > MAX_EXACT_DISKS:
        return None
    return shortest_length(scenario.start, scenario.goal, [t.center for t in scenario.threats],
                           [t.radius for t in scenario.threats])
