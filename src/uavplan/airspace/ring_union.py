"""The union of several simple rings as faces (an exterior ring and its holes), for a flight
area made of several inclusion areas: every edge is split where another ring's boundary
crosses, touches or runs along it; the pieces inside another ring, and those shared by two
rings with the inside on both sides, are dropped; the rest are chained into rings, turning at
each node to the next piece clockwise, so rings that meet only at a point stay apart (no path
of any width passes a point)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .types import Ring

#: Edges of one ring taken at once against another's (the (n, m) work arrays stay small).
EDGE_CHUNK = 256


@dataclass(frozen=True)
class Face:
    """One connected piece of a union: its exterior ring (counter-clockwise) and holes
    (clockwise), local metres, not closed."""

    exterior: Ring
    holes: tuple[Ring, ...] = ()


def counter_clockwise(ring: np.ndarray) -> np.ndarray:
    """The ring (V, 2) in counter-clockwise order (positive shoelace area)."""
    return ring if _signed_area(ring) > 0 else ring[::-1].copy()


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def strictly_inside(ring: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Mask (M,): the points inside the ring by the crossing number (boundary points either
    way; callers test points off every boundary)."""
    out = np.zeros(len(points), dtype=bool)
    if not len(points):
        return out
    lo, hi = ring.min(axis=0), ring.max(axis=0)
    near = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
    x0, y0 = ring[:, 0], ring[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    for chunk in np.array_split(near, max(1, len(near) // EDGE_CHUNK)):
        px, py = points[chunk, 0:1], points[chunk, 1:2]
        crosses = (y0 > py) != (y1 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            at = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
        out[chunk] = np.count_nonzero(crosses & (at > px), axis=1) % 2 == 1
    return out


def strictly_inside_each(rings: Sequence[np.ndarray], points: np.ndarray) -> np.ndarray:
    """Mask (R,): whether point k (points (R, 2)) lies inside ring k, strictly_inside's test
    (the same arithmetic) for all rings at once (a call per ring cost near-1000's zone
    buffering 0.15 of its 0.33 CPU s)."""
    if not len(rings):
        return np.zeros(0, dtype=bool)
    size = np.array([len(r) for r in rings])
    first = np.cumsum(size) - size
    vertices = np.concatenate(rings)
    owner = np.repeat(np.arange(len(rings)), size)
    at = np.arange(len(vertices)) + 1
    at[first + size - 1] = first
    x0, y0 = vertices[:, 0], vertices[:, 1]
    x1, y1 = x0[at], y0[at]
    px, py = points[owner, 0], points[owner, 1]
    crosses = (y0 > py) != (y1 > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        cut = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    odd = np.add.reduceat((crosses & (cut > px)).astype(np.int64), first) % 2 == 1
    low, high = np.minimum.reduceat(vertices, first), np.maximum.reduceat(vertices, first)
    return odd & np.all((points >= low) & (points <= high), axis=1)


def _splits(a: np.ndarray, b: np.ndarray, tol: float) -> tuple[list, list]:
    """Where ring b's boundary meets each edge of ring a, and a's each edge of b: lists of
    (edge, parameter, x, y) for proper crossings and for the other's vertices within tol of
    the edge (touches, and the ends of edges running along it)."""
    on_a: list[tuple[int, float, float, float]] = []
    on_b: list[tuple[int, float, float, float]] = []
    for first in range(0, len(a), EDGE_CHUNK):
        block = np.arange(first, min(first + EDGE_CHUNK, len(a)))
        for edge, s, x, y in _crossings(a, b, block, tol):
            on_a.append((edge, s, x, y))
        on_a += _vertices_on(a, block, b, tol)
    for first in range(0, len(b), EDGE_CHUNK):
        block = np.arange(first, min(first + EDGE_CHUNK, len(b)))
        for edge, s, x, y in _crossings(b, a, block, tol):
            on_b.append((edge, s, x, y))
        on_b += _vertices_on(b, block, a, tol)
    return on_a, on_b


def _crossings(a: np.ndarray, b: np.ndarray, block: np.ndarray, tol: float
               ) -> list[tuple[int, float, float, float]]:
    """Proper crossings of a's edges ``block`` with b's edges, away from both edges' ends:
    (edge of a, its parameter, x, y)."""
    p, r = a[block, None, :], (np.roll(a, -1, axis=0) - a)[block, None, :]
    db = np.roll(b, -1, axis=0) - b
    len_a = np.maximum(np.linalg.norm(r[:, 0], axis=1), tol)[:, None]
    len_b = np.maximum(np.linalg.norm(db, axis=1), tol)[None]
    rel = b[None] - p
    denom = r[..., 0] * db[None, :, 1] - r[..., 1] * db[None, :, 0]
    t_num = rel[..., 0] * db[None, :, 1] - rel[..., 1] * db[None, :, 0]
    u_num = rel[..., 0] * r[..., 1] - rel[..., 1] * r[..., 0]
    parallel = np.abs(denom) <= 1e-12 * len_a * len_b
    with np.errstate(divide="ignore", invalid="ignore"):
        t, u = t_num / denom, u_num / denom
    ea, eb = tol / len_a, tol / len_b
    hit = ~parallel & (t > ea) & (t < 1 - ea) & (u > eb) & (u < 1 - eb)
    out = []
    for i, j in zip(*np.nonzero(hit), strict=True):
        x, y = a[block[i]] + float(t[i, j]) * r[i, 0]
        out.append((int(block[i]), float(t[i, j]), float(x), float(y)))
    return out


def _vertices_on(a: np.ndarray, block: np.ndarray, b: np.ndarray, tol: float
                 ) -> list[tuple[int, float, float, float]]:
    """b's vertices within tol of a's edges ``block``, inside them: (edge of a, the vertex's
    parameter along it, the vertex's x, y)."""
    p, r = a[block, None, :], (np.roll(a, -1, axis=0) - a)[block, None, :]
    square = np.maximum(np.einsum("ikd,ikd->ik", r, r), tol * tol)
    s = np.einsum("ijd,ikd->ij", b[None] - p, r) / square
    gap = np.linalg.norm(p + np.clip(s, 0.0, 1.0)[..., None] * r - b[None], axis=2)
    hit = (gap <= tol) & (s > 0.0) & (s < 1.0)
    return [(int(block[i]), float(s[i, j]), float(b[j, 0]), float(b[j, 1]))
            for i, j in zip(*np.nonzero(hit), strict=True)]


def _boxes_meet(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return bool(np.all(a.min(axis=0) <= b.max(axis=0) + tol) and
                np.all(b.min(axis=0) <= a.max(axis=0) + tol))


def _nodes(points: np.ndarray, tol: float) -> np.ndarray:
    """Each point's node: points within tol of each other are one node, the lowest index (an
    original vertex before any computed crossing) standing for it."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    first = np.full(label.max() + 1, n)
    np.minimum.at(first, label, np.arange(n))
    return first[label]


def _pieces(rings: list[np.ndarray], tol: float) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    """The nodes' points and every ring's edges split at the others' boundaries: (points,
    [(from node, to node, ring)])."""
    splits: list[list[list[tuple[float, float, float]]]] = [[[] for _ in r] for r in rings]
    for i, a in enumerate(rings):
        for j in range(i + 1, len(rings)):
            b = rings[j]
            if not _boxes_meet(a, b, tol):
                continue
            on_a, on_b = _splits(a, b, tol)
            for edge, s, x, y in on_a:
                splits[i][edge].append((s, x, y))
            for edge, s, x, y in on_b:
                splits[j][edge].append((s, x, y))
    extra = [(s, x, y) for per_ring in splits for per_edge in per_ring
             for s, x, y in per_edge]
    all_points = np.vstack(rings + ([np.array([[x, y] for _, x, y in extra])] if extra else []))
    node = _nodes(all_points, tol)
    pieces: list[tuple[int, int, int]] = []
    base, cursor = 0, sum(len(r) for r in rings)
    for k, ring in enumerate(rings):
        for e in range(len(ring)):
            inner = sorted(range(len(splits[k][e])), key=lambda m, se=splits[k][e]: se[m][0])
            chain = [node[base + e]] + [node[cursor + m] for m in inner] + \
                [node[base + (e + 1) % len(ring)]]
            cursor += len(inner)
            pieces += [(int(u), int(v), k) for u, v in zip(chain, chain[1:], strict=False)
                       if u != v]
        base += len(ring)
    return all_points, pieces


def _boundary(rings: list[np.ndarray], points: np.ndarray,
              pieces: list[tuple[int, int, int]]) -> list[tuple[int, int]]:
    """The pieces on the union's boundary, each once, directed with the union on the left."""
    groups: dict[tuple[int, int], list[tuple[int, int, int]]] = {}
    for u, v, k in pieces:
        groups.setdefault((min(u, v), max(u, v)), []).append((u, v, k))
    keys = list(groups)
    mids = np.array([(points[a] + points[b]) / 2 for a, b in keys]).reshape(-1, 2)
    covered = np.zeros((len(rings), len(keys)), dtype=bool)
    for k, ring in enumerate(rings):
        covered[k] = strictly_inside(ring, mids)
    out = []
    for n, key in enumerate(keys):
        group = groups[key]
        if len({u for u, _, _ in group}) > 1:  # run both ways: the union is on both sides
            continue
        owners = {k for _, _, k in group}
        if not any(covered[k, n] for k in range(len(rings)) if k not in owners):
            out.append(group[0][:2])
    return out


def _chain(points: np.ndarray, edges: list[tuple[int, int]]) -> list[np.ndarray] | None:
    """The directed boundary pieces chained into closed simple rings, turning at each node to
    the first piece clockwise from the one arrived by (None when the pieces do not close)."""
    leaving: dict[int, list[int]] = {}
    for n, (u, _) in enumerate(edges):
        leaving.setdefault(u, []).append(n)
    used = np.zeros(len(edges), dtype=bool)
    rings = []
    for start in range(len(edges)):
        if used[start]:
            continue
        ring, n = [], start
        while True:
            used[n] = True
            u, v = edges[n]
            ring.append(u)
            options = leaving.get(v, [])
            if not options:
                return None
            back = points[u] - points[v]
            ahead = points[[edges[m][1] for m in options]] - points[v]
            clockwise = (np.arctan2(back[1], back[0]) - np.arctan2(ahead[:, 1], ahead[:, 0])
                         ) % (2 * np.pi)
            n = options[int(np.argmin(np.where(clockwise > 0, clockwise, 2 * np.pi)))]
            if n == start:
                break
            if used[n]:
                return None
        rings += [points[loop] for loop in _loops(ring)]
    return rings


def _loops(nodes: list[int]) -> list[list[int]]:
    """A closed walk split at every node it passes twice into simple loops (a piece whose
    boundary touches itself at a point: its exterior and a hole that meet there)."""
    loops, stack, at = [], [], {}
    for node in nodes:
        if node in at:
            first = at[node]
            loop = stack[first:]
            for other in loop[1:]:
                del at[other]
            del stack[first + 1:]
            loops.append(loop)
        else:
            at[node] = len(stack)
            stack.append(node)
    loops.append(stack)
    return loops


def _without_straight(ring: np.ndarray, tol: float) -> np.ndarray:
    """The ring without vertices where it runs straight on (left where a shared edge ended)."""
    prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
    d1, d2 = ring - prev, nxt - ring
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    straight = (np.abs(cross) <= tol * (np.linalg.norm(d1, axis=1) + np.linalg.norm(d2, axis=1))
                ) & (np.einsum("ij,ij->i", d1, d2) > 0)
    return ring[~straight]


def union_faces(rings: list[Ring], tol: float) -> list[Face] | None:
    """The union of simple rings (either orientation) as its connected faces, each an exterior
    ring and its holes; rings meeting only at points are separate faces. Boundaries closer
    than tol meet (a vertex is moved onto the other's edge, by at most tol); pieces smaller
    than tol² are dropped. None when the pieces do not close into rings (a numerical
    failure: the caller refuses)."""
    arrays = [counter_clockwise(np.asarray(r, dtype=float)) for r in rings]
    points, pieces = _pieces(arrays, tol)
    chained = _chain(points, _boundary(arrays, points, pieces))
    if chained is None:
        return None
    chained = [_without_straight(r, tol) for r in chained]
    outers = [r for r in chained if len(r) >= 3 and _signed_area(r) > tol * tol]
    holes = [r for r in chained if len(r) >= 3 and _signed_area(r) < -tol * tol]
    owned: list[list[np.ndarray]] = [[] for _ in outers]
    for hole in holes:
        longest = int(np.argmax(np.linalg.norm(np.roll(hole, -1, axis=0) - hole, axis=1)))
        probe = ((hole[longest] + hole[(longest + 1) % len(hole)]) / 2)[None]
        around = [k for k, outer in enumerate(outers) if strictly_inside(outer, probe)[0]]
        if not around:
            return None
        owned[min(around, key=lambda k: _signed_area(outers[k]))].append(hole)
    return [Face(_ring(outer), tuple(_ring(h) for h in hs))
            for outer, hs in zip(outers, owned, strict=True)]


def _ring(array: np.ndarray) -> Ring:
    return tuple((float(x), float(y)) for x, y in array)
