"""Thin a dense path to few waypoints while every dropped point stays within a tolerance."""

from __future__ import annotations

import numpy as np

from ..errors import UserError
from ..terrain.ground import Terrain


def _segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points p (K, d) to the segment a–b (d,)."""
    ab = b - a
    den = float(ab @ ab)
    t = np.zeros(len(p)) if den == 0.0 else np.clip((p - a) @ ab / den, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def thin_path(points: np.ndarray, tolerance: float, vertical_tolerance: float | None = None
              ) -> np.ndarray:
    """Indices of a Douglas–Peucker subset of a polyline (M, 2|3), endpoints always kept.

    Every original point lies within ``tolerance`` metres of the thinned segment spanning it;
    since the distance to a segment is convex along each original segment, the whole original
    polyline does too.  With ``vertical_tolerance`` the z axis is scaled by
    tolerance / vertical_tolerance first, so horizontal deviation stays ≤ ``tolerance`` and
    vertical deviation ≤ ``vertical_tolerance`` (each component is at most the scaled norm).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[0] < 2 or p.shape[1] not in (2, 3) or not np.isfinite(p).all():
        raise UserError("thin_path: points must be a finite (M, 2|3) array with M ≥ 2")
    if not tolerance > 0:
        raise UserError(f"thin_path: tolerance must be > 0 m, got {tolerance}")
    if vertical_tolerance is not None:
        if not vertical_tolerance > 0 or p.shape[1] != 3:
            raise UserError("thin_path: vertical_tolerance needs 3D points and a value > 0 m")
        p = p * np.array([1.0, 1.0, tolerance / vertical_tolerance])
    keep = np.zeros(len(p), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(p) - 1)]
    while stack:  # one vectorised distance pass per kept vertex: O(M log M) typically
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = _segment_distances(p[i + 1:j], p[i], p[j])
        k = int(np.argmax(d))
        if d[k] > tolerance:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    return np.flatnonzero(keep)


def max_deviation(points: np.ndarray, indices: np.ndarray) -> float:
    """Largest distance of an original point from the thinned segment that spans it."""
    p = np.asarray(points, dtype=float)
    worst = 0.0
    for i, j in zip(indices[:-1], indices[1:], strict=True):
        if j - i > 1:
            worst = max(worst, float(_segment_distances(p[i + 1:j], p[i], p[j]).max()))
    return worst


def _segment_clear(a: np.ndarray, b: np.ndarray, terrain: Terrain, min_clearance: float) -> bool:
    """True if the straight segment a–b (3D) keeps min_clearance above ground at every sample
    spaced no more than the terrain's resolution."""
    res = terrain.resolution
    length = float(np.hypot(*(b - a)[:2]))
    n = 2 if not np.isfinite(res) else max(2, int(np.ceil(length / res)) + 1)
    s = np.linspace(0.0, 1.0, n)[:, None]
    p = a + s * (b - a)
    return bool(np.all(p[:, 2] >= terrain.height(p[:, 0], p[:, 1]) + min_clearance))


def thin_path_clear(points: np.ndarray, tolerance: float, terrain: Terrain,
                    min_clearance: float, vertical_tolerance: float | None = None) -> np.ndarray:
    """:func:`thin_path`, then re-insert points until every thinned segment clears the ground.

    Thinning cuts corners, and a shortcut between two safe waypoints can dip into a ridge; each
    thinned segment is sampled at ≤ ``terrain.resolution`` and, where it passes below
    ground + ``min_clearance``, the farthest dropped point of its span is put back.  Segments
    of the input path itself are kept as they are (their safety is the planner's).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise UserError("thin_path_clear: points must be an (M, 3) array")
    keep = set(thin_path(p, tolerance, vertical_tolerance).tolist())
    changed = True
    while changed:
        changed = False
        idx = sorted(keep)
        for i, j in zip(idx[:-1], idx[1:], strict=True):
            if j - i > 1 and not _segment_clear(p[i], p[j], terrain, min_clearance):
                d = _segment_distances(p[i + 1:j], p[i], p[j])
                keep.add(i + 1 + int(np.argmax(d)))
                changed = True
    return np.array(sorted(keep), dtype=np.intp)
