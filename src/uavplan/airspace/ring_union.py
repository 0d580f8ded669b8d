"""The union of two overlapping simple rings as one ring (Weiler–Atherton: walk one boundary
from a vertex outside the other and switch boundaries at every crossing), for a flight area
made of several inclusion areas.  Only the general case is joined: rings whose boundaries cross
at isolated points, away from vertices; touching or collinear boundaries, or a union with a
hole, give None, and the caller refuses them (a hole would be flyable by mistake)."""

from __future__ import annotations

import numpy as np

from .types import Ring


def _inside(ring: np.ndarray, point: np.ndarray) -> bool:
    """True when the point lies strictly inside the ring (crossing number)."""
    x, y = point
    x0, y0 = ring[:, 0], ring[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return bool(np.count_nonzero(crosses & (at > x)) % 2)


def _counter_clockwise(ring: np.ndarray) -> np.ndarray:
    """The ring in counter-clockwise order (positive shoelace area)."""
    x, y = ring[:, 0], ring[:, 1]
    area = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return ring if area > 0 else ring[::-1].copy()


def _crossings(a: np.ndarray, b: np.ndarray, tol: float
               ) -> list[tuple[int, float, int, float]] | None:
    """Every proper crossing of an edge of ``a`` with one of ``b``: (edge of a, its parameter,
    edge of b, its parameter); None when two edges touch, overlap or cross at a vertex."""
    out = []
    pa, da = a, np.roll(a, -1, axis=0) - a
    pb, db = b, np.roll(b, -1, axis=0) - b
    for i in range(len(a)):
        denom = da[i, 0] * db[:, 1] - da[i, 1] * db[:, 0]
        rel = pb - pa[i]
        ta_num = rel[:, 0] * db[:, 1] - rel[:, 1] * db[:, 0]
        tb_num = rel[:, 0] * da[i, 1] - rel[:, 1] * da[i, 0]
        scale = np.linalg.norm(da[i]) * np.linalg.norm(db, axis=1)
        parallel = np.abs(denom) <= 1e-12 * scale
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = ta_num / denom, tb_num / denom
        if np.any(parallel & (np.abs(ta_num) <= tol * np.linalg.norm(db, axis=1))):
            return None  # collinear edges: they may overlap
        eps_a = tol / max(float(np.linalg.norm(da[i])), tol)
        eps_b = tol / np.maximum(np.linalg.norm(db, axis=1), tol)
        near = ~parallel & (ta > -eps_a) & (ta < 1 + eps_a) & (tb > -eps_b) & (tb < 1 + eps_b)
        proper = near & (ta > eps_a) & (ta < 1 - eps_a) & (tb > eps_b) & (tb < 1 - eps_b)
        if np.any(near & ~proper):
            return None  # a crossing at (or a touch near) a vertex
        out += [(i, float(ta[j]), int(j), float(tb[j])) for j in np.flatnonzero(proper)]
    return out


def ring_union(a_ring: Ring, b_ring: Ring, tol: float) -> Ring | None:
    """The union of two simple rings (either orientation) that overlap, as one ring
    (counter-clockwise); None when they do not overlap, only touch, cross at a vertex or along
    an edge, or when their union has a hole."""
    a, b = (_counter_clockwise(np.asarray(r, dtype=float)) for r in (a_ring, b_ring))
    crossings = _crossings(a, b, tol)
    if crossings is None:
        return None
    if not crossings:  # one inside the other, or apart
        if _inside(b, a[0]):
            return tuple(map(tuple, b.tolist()))
        if _inside(a, b[0]):
            return tuple(map(tuple, a.tolist()))
        return None
    # each boundary as a list of nodes: ("v", index) vertices and ("x", k) crossings
    points = [a[i] + t * (a[(i + 1) % len(a)] - a[i]) for i, t, _, _ in crossings]
    lists = []
    for ring, edge_of, t_of in ((a, 0, 1), (b, 2, 3)):
        nodes: list[tuple[str, int]] = []
        for e in range(len(ring)):
            nodes.append(("v", e))
            here = sorted((c[t_of], k) for k, c in enumerate(crossings) if c[edge_of] == e)
            nodes += [("x", k) for _, k in here]
        lists.append(nodes)
    where = [{node[1]: n for n, node in enumerate(nodes) if node[0] == "x"} for nodes in lists]
    starts = [n for n, (kind, i) in enumerate(lists[0]) if kind == "v" and not _inside(b, a[i])]
    if not starts:
        return None
    side, n = 0, starts[0]
    out: list[tuple[float, float]] = []
    seen: set[int] = set()
    for _ in range(2 * (len(a) + len(b) + len(crossings)) + 2):
        kind, i = lists[side][n]
        if kind == "v":
            out.append(tuple((a if side == 0 else b)[i].tolist()))
        else:
            if i in seen:
                break
            seen.add(i)
            out.append(tuple(points[i].tolist()))
            side = 1 - side
            n = where[side][i]
        n = (n + 1) % len(lists[side])
        if side == 0 and n == starts[0]:
            break
    else:
        return None
    if len(seen) != len(crossings) or len(out) < 3:
        return None  # a crossing left unvisited: the union has a hole (or more)
    return tuple(out)
