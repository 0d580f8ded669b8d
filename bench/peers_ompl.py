"""OMPL's asymptotically optimal sampling planners on the 2D threat disks, by planning time.

The disks are the validity checker (a state is valid outside every disk, inside the area);
the objective is path length. OMPL checks motions at a resolution, so every returned path is
re-checked exactly here (segment-to-centre distances) before it counts as feasible. Runs are
time-bounded, so they are not bit-reproducible; OMPL's RNG is seeded once per process.
"""

from __future__ import annotations

import importlib.util
import time
from typing import Any

import numpy as np

from uavplan.model.scenario import Scenario

PLANNERS = ("RRTstar", "InformedRRTstar")
RESOLUTION = 0.002  # motion-check step as a fraction of the area's extent (OMPL default 0.01)
_SEEDED = False


def unavailable_reason() -> str | None:
    """Why OMPL cannot run here, or None when it can."""
    if importlib.util.find_spec("ompl") is None:
        return "python module 'ompl' is not installed"
    return None


def disks(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Threat disk centres (K, 2) and radii (K,) of a 2D scenario."""
    centers = np.array([t.center[:2] for t in scenario.threats], dtype=float).reshape(-1, 2)
    radii = np.array([t.radius for t in scenario.threats], dtype=float)
    return centers, radii


def polyline_clear(points: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                   tol: float = 1e-9) -> bool:
    """True when no segment of the polyline (M, 2) enters any disk's interior."""
    a, b = points[:-1, None, :], points[1:, None, :]
    ab = b - a
    t = np.einsum("skd,skd->sk", centers[None] - a, ab) / np.maximum(
        np.einsum("skd,skd->sk", ab, ab), 1e-300)
    nearest = a + np.clip(t, 0.0, 1.0)[..., None] * ab
    dist = np.linalg.norm(nearest - centers[None], axis=-1)
    return bool(np.all(dist >= radii[None] * (1.0 - tol)))


def plan(scenario: Scenario, planner: str, time_s: float, seed: int = 1) -> dict[str, Any]:
    """One OMPL solve within time_s seconds → found, exact feasibility, length, wall time."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    global _SEEDED
    if not _SEEDED:
        ou.setLogLevel(ou.LogLevel.LOG_NONE)
        ou.RNG.setSeed(seed)
        _SEEDED = True
    centers, radii = disks(scenario)
    rows = [(float(c[0]), float(c[1]), float(r) ** 2) for c, r in zip(centers, radii, strict=True)]
    (x0, x1), (y0, y1) = scenario.area
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, x0)
    bounds.setHigh(0, x1)
    bounds.setLow(1, y0)
    bounds.setHigh(1, y1)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)

    def valid(state: Any) -> bool:
        x, y = state[0], state[1]
        return all((x - cx) ** 2 + (y - cy) ** 2 > r2 for cx, cy, r2 in rows)

    setup.setStateValidityChecker(valid)
    start, goal = space.allocState(), space.allocState()
    for i in range(2):
        start[i], goal[i] = float(scenario.start[i]), float(scenario.goal[i])
    setup.setStartAndGoalStates(start, goal)
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(RESOLUTION)
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    setup.setPlanner(getattr(og, planner)(info))
    t0 = time.perf_counter()
    setup.solve(float(time_s))
    wall = time.perf_counter() - t0
    out: dict[str, Any] = {"planner": planner, "budget_s": time_s, "time_s": wall,
                           "found": bool(setup.haveExactSolutionPath())}
    if not out["found"]:
        out.update(feasible=False, path_length=None)
        return out
    path = setup.getSolutionPath()
    pts = np.array([[path.getState(i)[0], path.getState(i)[1]]
                    for i in range(path.getStateCount())])
    out.update(feasible=polyline_clear(pts, centers, radii), path_length=float(path.length()),
               states=int(len(pts)), points=pts.tolist())
    return out
