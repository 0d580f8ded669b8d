"""OMPL's asymptotically optimal sampling planners on the 2D threat disks, by planning time.

The disks are the validity checker (a state is valid outside every disk, inside the area);
the objective is path length. Each planner gets the whole wall-clock budget t for planning and
simplifying together: it plans for (1 − SIMPLIFY_SHARE)·t, and OMPL's path simplifier
(``SimpleSetup.simplifySolution(duration)``: shortcutting, then smoothing) runs in whatever is
left of t, at least MIN_SIMPLIFY_S — so a found path is always simplified, and the run's wall
time (recorded) stays close to t. OMPL checks motions at a resolution, so every returned path
is re-checked exactly here (segment-to-centre distances, polyline_clear): a path that fails the
check counts as not found. Planners the installed OMPL lacks are skipped with a note. Runs are
time-bounded, so they are not bit-reproducible; OMPL's RNG is seeded once per process.
"""

from __future__ import annotations

import importlib.util
import time
from typing import Any

import numpy as np

from uavplan.model.scenario import Scenario

PLANNERS = ("InformedRRTstar", "BITstar", "SORRTstar", "AORRTC")
#: The share of the time budget kept for the path simplifier, and its least time.
SIMPLIFY_SHARE = 0.2
MIN_SIMPLIFY_S = 0.002
RESOLUTION = 0.002  # motion-check step as a fraction of the area's extent (OMPL default 0.01)
_SEEDED = False


def unavailable_reason() -> str | None:
    """Why OMPL cannot run here, or None when it can."""
    if importlib.util.find_spec("ompl") is None:
        return "python module 'ompl' is not installed"
    return None


def available() -> tuple[list[str], dict[str, str]]:
    """The planners of PLANNERS this OMPL has, and a skip note for each one it lacks."""
    from ompl import geometric as og

    have = [p for p in PLANNERS if hasattr(og, p)]
    return have, {p: "not in the installed OMPL" for p in PLANNERS if p not in have}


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
    setup.solve(float(time_s) * (1.0 - SIMPLIFY_SHARE))
    planned = time.perf_counter() - t0
    exact = bool(setup.haveExactSolutionPath())
    raw = float(setup.getSolutionPath().length()) if exact else None
    if exact:
        setup.simplifySolution(max(float(time_s) - (time.perf_counter() - t0), MIN_SIMPLIFY_S))
    wall = time.perf_counter() - t0
    out: dict[str, Any] = {"planner": planner, "budget_s": time_s, "time_s": wall,
                           "plan_s": planned, "returned": exact, "raw_length": raw}
    if not exact:
        out.update(found=False, feasible=False, path_length=None)
        return out
    path = setup.getSolutionPath()
    pts = np.array([[path.getState(i)[0], path.getState(i)[1]]
                    for i in range(path.getStateCount())])
    clear = polyline_clear(pts, centers, radii)
    out.update(found=clear, feasible=clear, path_length=float(path.length()),
               states=int(len(pts)), points=pts.tolist())
    return out


def pipeline(scenario: Scenario, time_s: float, seed: int) -> dict[str, Any]:
    """uavplan's default pipeline under the same wall-clock limit (plan(time_limit=t)); its
    flown path is the one compared, checked exactly like OMPL's."""
    from uavplan.planning.planner import plan

    t0 = time.perf_counter()
    p = plan(scenario, seed=seed, time_limit=time_s)
    wall = time.perf_counter() - t0
    flown = p.flown
    assert flown is not None
    centers, radii = disks(scenario)
    clear = bool(flown.feasible) and polyline_clear(flown.points[:, :2], centers, radii)
    return {"planner": "uavplan", "budget_s": time_s, "time_s": wall, "cpu_s": p.cpu_s,
            "returned": True, "found": clear, "feasible": clear,
            "path_length": float(flown.evaluation.length[0]), "flown_source": flown.source,
            "polyline_length": float(p.evaluation.length[0]),
            "J": float(flown.evaluation.objective[0]), "cost_feasible": bool(flown.feasible),
            "nfev": p.evaluations, "label": p.algorithm}
