"""Is the goal reachable at all? A cheap, exact test that no ring of overlapping no-fly disks
(2D threats, or 3D cylinders) separates the start from the goal, run before any work.

Two overlapping disks cover the segment between their centres, so a cycle of pairwise
overlapping disks covers the closed polygon of its centres; the union of the disks separates the
start s from the goal g exactly when some such cycle winds around one of them a different
number of times than around the other (the union is homotopy equivalent to its nerve, whose
cycles are these polygons). Giving each overlap edge (i, j) the angle it turns as seen from s
less the angle seen from g, every cycle sums to 2π·(winding about s − winding about g); a
spanning forest assigns each disk a potential, and an edge whose ends' potentials disagree by
about 2π closes a separating cycle. Overlapping pairs come from k-d trees (scipy), one per band
of radii, so time and memory grow with the number of overlapping pairs, not with K².
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components
from scipy.spatial import cKDTree

from ..errors import UserError
from .scenario import Scenario

#: Overlapping pairs of disks the test handles at most (a documented limit).
MAX_OVERLAP_PAIRS = 10_000_000
#: Bands of radii, each spanning a factor of 2 (the last one takes the rest).
RADIUS_BANDS = 16


def overlap_pairs(centers: np.ndarray, radii: np.ndarray, tol: float) -> np.ndarray:
    """Index pairs (E, 2), i < j, of disks whose interiors overlap by more than tol."""
    order = np.argsort(radii)
    band = np.minimum(np.floor(np.log2(radii[order] / radii[order[0]])), RADIUS_BANDS - 1)
    groups = [order[band == b] for b in np.unique(band)]
    trees = [cKDTree(centers[g]) for g in groups]
    reach = [float(radii[g].max()) for g in groups]
    found, count = [], 0
    for a in range(len(groups)):
        for b in range(a, len(groups)):
            r = reach[a] + reach[b]
            count += int(trees[a].count_neighbors(trees[b], r))
            if count > 2 * MAX_OVERLAP_PAIRS + len(radii):
                raise UserError(f"threats: more than {MAX_OVERLAP_PAIRS} pairs of threat disks"
                                f" overlap (the limit of the reachability check)")
            if a == b:
                pairs = trees[a].query_pairs(r, output_type="ndarray")
                i, j = groups[a][pairs[:, 0]], groups[a][pairs[:, 1]]
            else:
                near = trees[a].sparse_distance_matrix(trees[b], r, output_type="ndarray")
                i, j = groups[a][near["i"]], groups[b][near["j"]]
            d = np.hypot(*(centers[i] - centers[j]).T)
            keep = d < radii[i] + radii[j] - tol
            found.append(np.column_stack([np.minimum(i, j), np.maximum(i, j)])[keep])
    return np.concatenate(found) if found else np.zeros((0, 2), dtype=np.intp)


def _turn(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The signed angle (−π, π] from a to b as seen from the point p, rows of a and b."""
    u, v = a - p, b - p
    return np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], np.einsum("ij,ij->i", u, v))


def _forest(n: int, edges: np.ndarray) -> np.ndarray:
    """Each node's parent in a breadth-first spanning forest of the graph (n at the roots)."""
    ones = np.ones(len(edges))
    graph = coo_matrix((ones, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
    _, label = connected_components(graph, directed=False)
    roots = np.unique(label, return_index=True)[1]
    # one search from a virtual node n joined to every component's root spans the forest
    rows = np.concatenate([edges[:, 0], np.full(len(roots), n)])
    cols = np.concatenate([edges[:, 1], roots])
    joined = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n + 1, n + 1)).tocsr()
    _, parent = breadth_first_order(joined, n, directed=False, return_predecessors=True)
    return parent[:n]


def _potentials(parent: np.ndarray, edges: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Per node, the sum of the edge weights along the forest's path from its root (an edge's
    weight counts from edges[:, 0] to edges[:, 1], negated the other way)."""
    n = len(parent)
    key = edges[:, 0].astype(np.int64) * n + edges[:, 1]
    sorter = np.argsort(key)
    real = np.flatnonzero(parent != n)
    lo, hi = np.minimum(parent[real], real), np.maximum(parent[real], real)
    e = sorter[np.searchsorted(key[sorter], lo.astype(np.int64) * n + hi)]
    step = np.zeros(n + 1)
    step[real] = np.where(parent[real] == edges[e, 0], weight[e], -weight[e])
    # pointer doubling: after k rounds a node holds the sum over 2^k steps towards its root
    up = np.append(parent, n)
    for _ in range(max(1, math.ceil(math.log2(n + 1)))):
        step = step + step[up]
        up = up[up]
    return step[:n]


def separating_ring(start: tuple[float, ...], goal: tuple[float, ...], centers: np.ndarray,
                    radii: np.ndarray) -> tuple[str, list[int]] | None:
    """("start" or "goal", indices of disks on a ring around it) when overlapping disks separate
    the start from the goal (horizontally), else None."""
    if len(radii) < 3:
        return None
    s, g = np.asarray(start[:2], dtype=float), np.asarray(goal[:2], dtype=float)
    scale = max(1.0, float(np.max(np.abs(np.concatenate([s, g, centers.ravel(), radii])))))
    edges = overlap_pairs(centers, radii, 1e-9 * scale)
    if len(edges) < 3:
        return None
    a, b = centers[edges[:, 0]], centers[edges[:, 1]]
    around_s, around_g = _turn(s, a, b), _turn(g, a, b)
    parent = _forest(len(radii), edges)
    pot_s = _potentials(parent, edges, around_s)
    pot_g = _potentials(parent, edges, around_g)
    gap_s = pot_s[edges[:, 0]] + around_s - pot_s[edges[:, 1]]
    gap_g = pot_g[edges[:, 0]] + around_g - pot_g[edges[:, 1]]
    ring = np.flatnonzero(np.abs(gap_s - gap_g) > math.pi)
    if len(ring) == 0:
        return None
    e = ring[0]
    side = "start" if abs(gap_s[e]) > math.pi else "goal"
    return side, [int(edges[e, 0]), int(edges[e, 1])]


def check_reachable(scenario: Scenario) -> None:
    """UserError when a ring of overlapping no-fly disks (2D) or cylinders (3D) encloses the
    start or the goal: no collision-free path exists, so planning would be wasted."""
    planar = [(k, t) for k, t in enumerate(scenario.threats) if not t.is_sphere]
    if len(planar) < 3:
        return
    index = np.array([k for k, _ in planar])
    centers = np.array([t.center[:2] for _, t in planar], dtype=float)
    radii = np.array([t.radius for _, t in planar], dtype=float)
    found = separating_ring(scenario.start, scenario.goal, centers, radii)
    if found is None:
        return
    side, pair = found
    point = scenario.start if side == "start" else scenario.goal
    kind = "disks" if scenario.dim == 2 else "cylinders"
    shown = ", ".join(f"threat[{index[k]}]" for k in pair)
    raise UserError(f"{scenario.source or scenario.name}: no collision-free path: the {side}"
                    f" ({', '.join(f'{v:g}' for v in point[:2])}) is enclosed by a ring of"
                    f" overlapping threat {kind} (among them {shown})")
