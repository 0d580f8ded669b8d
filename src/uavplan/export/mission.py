"""From a plan to the files an autopilot flies: pick the path, thin it safely, export it.

The smoothed path is exported when it is feasible, else the optimised polyline. The dense path is
thinned (Douglas–Peucker) to a stated cross-track tolerance; the thinned path is re-checked with
the scenario's own cost model and the tolerance halved until it is feasible again, so thinning
never trades away a constraint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserError
from ..model.cost import CostModel
from ..model.scenario import Scenario
from ..model.wgs84 import NEEDS_ORIGIN
from . import export_route
from .options import ExportOptions, Route
from .thin import thin_path

if TYPE_CHECKING:
    from ..planning.planner import Plan

#: Default horizontal cross-track tolerance, as a fraction of the start–goal distance.
TOLERANCE_FRACTION = 0.005
#: Vertical tolerance as a fraction of the horizontal one.
VERTICAL_FRACTION = 0.2


@dataclass(frozen=True)
class MissionPath:
    """The points handed to the exporters and how they were chosen."""

    points: np.ndarray  # (M, 3) local x, y and altitude AMSL
    source: str  # "smoothed" or "polyline"
    tolerance: float  # cross-track tolerance actually used (metres)
    feasible: bool


def home_altitude(scenario: Scenario) -> float:
    """Ground height (AMSL) at the start: the home position of the mission."""
    if scenario.dim == 2:
        return 0.0
    return float(scenario.ground.height(np.array(scenario.start[0]), np.array(scenario.start[1])))


def mission_origin(scenario: Scenario, options: ExportOptions) -> tuple[float, float]:
    """The WGS84 origin of the export: the option's, else the scenario's; UserError if none."""
    origin = options.origin or scenario.origin
    if origin is None:
        raise UserError(f"{scenario.name}: geographic export {NEEDS_ORIGIN}")
    return origin


def mission_path(scenario: Scenario, polyline: np.ndarray, smoothed: np.ndarray,
                 smoothed_feasible: bool, tolerance: float | None = None,
                 altitude: float = 0.0, source: str = "smoothed") -> MissionPath:
    """Choose the path to fly — ``smoothed`` (named ``source``) when feasible, else the
    polyline — and thin it to the tolerance without losing feasibility (``altitude``: the AMSL
    height a 2D path flies at)."""
    source = source if smoothed_feasible else "polyline"
    pts = np.asarray(smoothed if smoothed_feasible else polyline, dtype=float)
    if tolerance is None:
        tolerance = TOLERANCE_FRACTION * math.dist(scenario.start[:2], scenario.goal[:2])
    model = CostModel(scenario)
    feasible = bool(model.evaluate(pts[None]).feasible[0])
    chosen, used = pts, 0.0
    tol = tolerance
    while tol > 1e-6 * max(1.0, tolerance):
        idx = thin_path(_as_3d(pts, altitude), tol, vertical_tolerance=VERTICAL_FRACTION * tol)
        candidate = pts[idx]
        if not feasible or bool(model.evaluate(candidate[None]).feasible[0]):
            chosen, used = candidate, tol
            break
        tol /= 2
    return MissionPath(_as_3d(chosen, altitude), source, used, feasible)


def _as_3d(points: np.ndarray, altitude: float) -> np.ndarray:
    """2D paths fly at a constant altitude; 3D paths are already (x, y, z AMSL)."""
    if points.shape[1] == 3:
        return points
    return np.column_stack([points, np.full(len(points), altitude)])


def export_plan(plan: Plan, out_dir: str | Path, options: ExportOptions
                ) -> tuple[dict[str, Path], MissionPath]:
    """Write the mission files of one plan; returns {format: path} and the exported path."""
    scenario = plan.scenario
    options = options.for_dimension(scenario.dim)
    origin = mission_origin(scenario, options)
    home = home_altitude(scenario)
    flown = plan.flown
    if flown is not None:  # the path the plan flies (taut, smoothed or the polyline)
        path = mission_path(scenario, plan.path, flown.points, flown.feasible, options.tolerance,
                            home + options.altitude if scenario.dim == 2 else 0.0,
                            source=flown.source)
    else:
        path = mission_path(scenario, plan.path, plan.smoothed.points, plan.smoothed.feasible,
                            options.tolerance,
                            home + options.altitude if scenario.dim == 2 else 0.0)
    threats = tuple((t.center[:2], t.radius) for t in scenario.threats)
    route = Route(path.points, origin, home, threats, scenario.name)
    return export_route(out_dir, route, options), path
