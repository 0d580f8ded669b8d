"""Exact length of the shortest collision-free planar path among circular no-fly disks.

Method (tangent visibility graph). A shortest path among disks is a taut string: straight
segments that are tangent to the disks they leave and meet, joined by arcs along the circles.
So the graph has these nodes and edges:

* nodes: the start, the goal, and tangent points on the circles -- the two tangent points from
  the start and from the goal to every circle, and the endpoints of the (up to) four bitangents
  of every pair of circles (two outer; two inner when the disks are apart);
* segment edges: start-goal, start/goal-to-circle tangents and the bitangents, weighted by
  length, kept only if no disk's interior meets them (centre-to-segment distance >= radius).
  A segment whose tangent point lies inside another disk fails this test too;
* arc edges: on each circle, between tangent points adjacent in angle, weighted by ``r * angle``
  and kept only if the arc does not cross the angular interval that any overlapping disk cuts
  out of that circle.

Dijkstra (scipy.sparse.csgraph) on this graph gives the exact length. Touching a disk is
allowed (tolerance ``1e-9`` times the scene size); disks contained in another disk are dropped.
Tangents and all collision tests are vectorised with NumPy over edges and disks: O(K^2) nodes
and edges, O(K^3) segment-disk tests (about 1 ms for K = 10, 15 ms for K = 40).
"""

from __future__ import annotations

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


@dataclass(frozen=True)
class Geodesic:
    """Shortest collision-free path: its exact length and a finely sampled polyline."""

    length: float
    points: np.ndarray  # (M, 2), start first, goal last, arcs sampled at <= 2 degrees


@dataclass(frozen=True)
class _Graph:
    """Tangent-graph nodes and candidate edges (segments and arcs) before the search."""

    xy: np.ndarray  # (n, 2) node positions; 0 = start, 1 = goal
    circle: np.ndarray  # (n,) circle index of each node, -1 for start/goal
    angle: np.ndarray  # (n,) angle of each node on its circle, in [0, 2pi)
    u: np.ndarray  # (E,) edge endpoints, u < v
    v: np.ndarray
    weight: np.ndarray  # (E,) true edge length
    sweep: np.ndarray  # (E,) signed arc angle from u to v (0 for segments)


def _unit(theta: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 2) at angles theta."""
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def _validate(
    start: ArrayLike, goal: ArrayLike, centers: ArrayLike, radii: ArrayLike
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
    """Remove disks lying inside another disk (and duplicates), which never shape the path."""
    d = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1)
    inside = d + r[:, None] <= r[None, :] + tol  # [i, j]: disk i within disk j
    same = inside & inside.T
    idx = np.arange(len(r))
    later_duplicate = same & (idx[:, None] > idx[None, :])
    strictly = inside & ~same
    np.fill_diagonal(later_duplicate, False)
    np.fill_diagonal(strictly, False)
    keep = ~(strictly.any(axis=1) | later_duplicate.any(axis=1))
    return c[keep], r[keep]


def _point_tangents(p: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Angles (K, 2) of the two tangent points from point p to each circle."""
    rel = p - c
    d = np.linalg.norm(rel, axis=1)
    theta = np.arctan2(rel[:, 1], rel[:, 0])
    alpha = np.arccos(np.clip(r / np.maximum(d, 1e-300), -1.0, 1.0))
    return np.stack([theta + alpha, theta - alpha], axis=1)


def _bitangents(
    c: np.ndarray, r: np.ndarray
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


def _segments_clear(a: np.ndarray, b: np.ndarray, c: np.ndarray, r: np.ndarray,
                    tol: float) -> np.ndarray:
    """Mask (E,): segments a-b that enter no disk interior (touching allowed)."""
    if len(r) == 0:
        return np.ones(len(a), dtype=bool)
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    ac = c[None, :, :] - a[:, None, :]  # (E, K, 2)
    t = np.einsum("ekd,ed->ek", ac, ab) / np.maximum(len2, 1e-300)[:, None]
    t = np.clip(t, 0.0, 1.0)
    nearest = a[:, None, :] + t[..., None] * ab[:, None, :]
    dist = np.linalg.norm(nearest - c[None, :, :], axis=-1)
    return np.all(dist >= r[None, :] - tol, axis=1)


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
                c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Mask (A,): ccw arcs [a, a + length] on `circle` that pass through no other disk."""
    start, width = _blocked_intervals(c, r)
    s, w = start[circle], width[circle]  # (A, K)
    enters = np.mod(s - a[:, None], TWO_PI) < length[:, None] - ANGLE_TOL
    # an arc whose start sits on the blocked interval's edge may round to just inside it
    begins_inside = np.mod(a[:, None] - s, TWO_PI) < w - ANGLE_TOL
    return ~np.any((w > 0) & (enters | begins_inside), axis=1)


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


def _build_graph(s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray,
                 tol: float) -> _Graph:
    """Nodes, valid segments and valid arcs of the tangent graph."""
    k = len(r)
    ks = np.arange(k)
    st, gt = _point_tangents(s, c, r), _point_tangents(g, c, r)
    bi, bj, ai, aj = _bitangents(c, r)
    nb = len(bi)
    circle = np.concatenate([[-1, -1], np.repeat(ks, 2), np.repeat(ks, 2), bi, bj])
    angle = np.mod(np.concatenate([[0.0, 0.0], st.ravel(), gt.ravel(), ai, aj]), TWO_PI)
    on = circle >= 0
    xy = np.empty((len(circle), 2))
    xy[0], xy[1] = s, g
    xy[on] = c[circle[on]] + r[circle[on], None] * _unit(angle[on])
    first_bi = 2 + 4 * k
    su = np.concatenate([[0], np.zeros(2 * k, int), np.ones(2 * k, int),
                         first_bi + np.arange(nb)])
    sv = np.concatenate([[1], 2 + np.arange(2 * k), 2 + 2 * k + np.arange(2 * k),
                         first_bi + nb + np.arange(nb)])
    ok = _segments_clear(xy[su], xy[sv], c, r, tol)
    su, sv = su[ok], sv[ok]
    used = np.zeros(len(circle), dtype=bool)
    used[su] = used[sv] = True
    circle = np.where(used, circle, -2)  # unused tangent points get no arcs
    au, av, alen = _arc_edges(np.where(circle >= 0, circle, -1), angle)
    ok = _arcs_clear(circle[au], angle[au], alen, c, r)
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
    # zero-length hops (e.g. from a start on a circle) vanish; start and goal stay exact
    keep = np.r_[True, np.linalg.norm(np.diff(points, axis=0), axis=1) > tol]
    if not keep[-1] and len(points) > 2:
        keep[np.flatnonzero(keep[:-1])[-1]] = len(np.flatnonzero(keep)) == 1
    keep[-1] = True
    return points[keep]


def shortest_path(start: ArrayLike, goal: ArrayLike, centers: ArrayLike,
                  radii: ArrayLike) -> Geodesic:
    """Exact shortest path from start to goal that enters no disk interior."""
    s, g, c, r = _validate(start, goal, centers, radii)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([s, g, c.ravel(), r])))))
    tol = 1e-9 * scale
    for name, p in (("start", s), ("goal", g)):
        inside = np.linalg.norm(c - p, axis=1) < r - tol
        if np.any(inside):
            k = int(np.flatnonzero(inside)[0])
            raise UserError(f"geodesic: {name} {tuple(p)} lies inside no-fly disk {k} "
                            f"(centre {tuple(c[k])}, radius {r[k]:g})")
    c, r = _drop_contained(c, r, tol)
    graph = _build_graph(s, g, c, r, tol)
    n = len(graph.circle)
    keys, best = _cheapest_edges(graph)
    matrix = csr_matrix((np.maximum(graph.weight[best], TINY_WEIGHT), (keys // n, keys % n)),
                        shape=(n, n))
    dist, pred = dijkstra(matrix, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise UserError("geodesic: no collision-free path from start to goal "
                        "(one of them is enclosed by overlapping disks)")
    nodes = [1]
    while nodes[-1] != 0:
        nodes.append(int(pred[nodes[-1]]))
    nodes.reverse()
    a, b = np.array(nodes[:-1]), np.array(nodes[1:])
    edges = best[np.searchsorted(keys, np.minimum(a, b) * n + np.maximum(a, b))]
    length = float(np.sum(graph.weight[edges]))
    return Geodesic(length=length, points=_polyline(graph, nodes, edges, c, r, tol))


def shortest_length(start: ArrayLike, goal: ArrayLike, centers: ArrayLike,
                    radii: ArrayLike) -> float:
    """Exact length of the shortest collision-free path (see shortest_path)."""
    return shortest_path(start, goal, centers, radii).length


def scenario_geodesic(scenario: Scenario) -> float | None:
    """The exact shortest collision-free length of a 2D scenario (None in 3D)."""
    if scenario.dim != 2:
        return None
    return shortest_length(scenario.start, scenario.goal, [t.center for t in scenario.threats],
                           [t.radius for t in scenario.threats])
