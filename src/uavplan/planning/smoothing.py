"""B-spline smoothing of a planned polyline (paper Section 3.4) that never breaks feasibility.

The waypoints are the control polygon of a clamped cubic B-spline, which stays inside the
polygon's convex hull and cuts each corner. If the smooth curve violates a constraint, the cut is
reduced by adding control points on each leg close to every corner (the curve then hugs the
polyline more tightly) until it is feasible again; if no reduction works, the polyline is kept.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..model.cost import CostModel

#: Corner-cut reductions tried in order: fraction of each leg kept free of extra control points.
CUT_FRACTIONS = (None, 0.25, 0.1, 0.04, 0.015)
#: Dense samples per polyline segment.
SAMPLES_PER_SEGMENT = 12


@dataclass(frozen=True)
class Smoothed:
    """The smoothed path and how it was obtained."""

    points: np.ndarray  # (M, dim)
    length: float
    feasible: bool
    method: str  # "bspline", "bspline-reduced(cut=…)" or "polyline"


def bspline_curve(control: np.ndarray, samples: int) -> np.ndarray:
    """Dense points (samples, dim) of the clamped cubic B-spline with these control points
    (uniform inner knots on [0, 1]), by de Boor's algorithm at every sample at once (scipy's
    BSpline did the same; importing scipy.interpolate for it cost every plan 0.1 CPU s)."""
    control = np.asarray(control, dtype=float)
    n = len(control)
    k = min(3, n - 1)
    inner = np.linspace(0.0, 1.0, n - k + 1)[1:-1]
    knots = np.concatenate([np.zeros(k + 1), inner, np.ones(k + 1)])
    t = np.linspace(0.0, 1.0, samples)
    span = np.clip(np.searchsorted(knots, t, side="right") - 1, k, n - 1)  # knots[span] ≤ t
    d = control[span[:, None] - k + np.arange(k + 1)]  # (samples, k + 1, dim)
    for r in range(1, k + 1):
        for j in range(k, r - 1, -1):
            left = knots[span - k + j]
            alpha = ((t - left) / (knots[span + 1 + j - r] - left))[:, None]
            d[:, j] = (1.0 - alpha) * d[:, j - 1] + alpha * d[:, j]
    return d[:, k]


def tightened_control(polyline: np.ndarray, cut: float) -> np.ndarray:
    """Control polygon with extra points at `cut` of each leg from every interior corner."""
    prev, corner, nxt = polyline[:-2], polyline[1:-1], polyline[2:]
    triples = np.stack([corner + cut * (prev - corner), corner, corner + cut * (nxt - corner)],
                       axis=1).reshape(-1, polyline.shape[1])
    return np.concatenate([polyline[:1], triples, polyline[-1:]])


def smooth_path(cost: CostModel, polyline: np.ndarray, deadline: float | None = None
                ) -> Smoothed:
    """Smooth a polyline (P, dim); fall back step by step until the result is feasible (no
    further step after ``deadline``, time.perf_counter(): the polyline then)."""
    polyline = np.asarray(polyline, dtype=float)
    samples = SAMPLES_PER_SEGMENT * (len(polyline) - 1) + 1
    if len(polyline) < 3:
        ev = cost.evaluate(polyline[None])
        return Smoothed(polyline, float(ev.length[0]), bool(ev.feasible[0]), "polyline")
    for cut in CUT_FRACTIONS:  # one at a time, the first feasible wins: memory of one curve
        if deadline is not None and time.perf_counter() > deadline:
            break
        control = polyline if cut is None else tightened_control(polyline, cut)
        pts = bspline_curve(control, samples)
        evaluation = cost.evaluate(pts[None])
        if evaluation.feasible[0]:
            method = "bspline" if cut is None else f"bspline-reduced(cut={cut:g})"
            return Smoothed(pts, float(evaluation.length[0]), True, method)
    ev = cost.evaluate(polyline[None])
    return Smoothed(polyline, float(ev.length[0]), bool(ev.feasible[0]), "polyline")
