"""From a plan to the files an autopilot flies: pick the path, thin it safely, export it.

The smoothed path is exported when it is feasible, else the optimised polyline. The dense path is
thinned (Douglas–Peucker) to a stated cross-track tolerance; the thinned path is re-checked with
the scenario's own cost model and the tolerance halved until it is feasible again, so thinning
never trades away a constraint. A path that fails its constraints gets no mission file unless
asked for (allow_infeasible), and then files named and marked INFEASIBLE. A fixed-wing's
route adds a climb-out and a landing approach (:mod:`uavplan.export.legs`), checked by the same
cost model; when none fits, no file is written (LegsRefused, exit 3) unless allow_infeasible.
Where timed airspace makes the schedule matter, the route carries it (its speed and its hovers,
which the autopilot files command); a fixed-wing path that must hover is refused (HoverRefused,
exit 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserError
from ..files import ensure_dir
from ..model.cost import FEASIBILITY_TOL, CostModel
from ..model.scenario import Scenario
from ..model.schedule import path_profile
from ..terrain.wgs84 import NEEDS_ORIGIN
from . import export_route
from .fence import fence_crossings, route_fence
from .legs import LegsError, fixed_wing_legs
from .options import ExportOptions, FixedWingLegs, Route, mission_filename
from .thin import thin_path

if TYPE_CHECKING:
    from ..planning.planner import Plan

#: Default horizontal cross-track tolerance, as a fraction of the start–goal distance.
TOLERANCE_FRACTION = 0.005
#: Vertical tolerance as a fraction of the horizontal one.
VERTICAL_FRACTION = 0.2


class InfeasibleMissionError(Exception):
    """The path to export fails its constraints and allow_infeasible is not set: no mission file
    was written (the command line exits 3 and says why)."""

    def __init__(self, path: MissionPath, options: ExportOptions, removed: list[Path]) -> None:
        """Remember the refused path, the options and the stale files removed."""
        self.path, self.options, self.removed = path, options, removed
        names = ", ".join(mission_filename(fmt, False) for fmt in options.formats)
        gone = (f"; removed the earlier {', '.join(str(f) for f in removed)} (not this path)"
                if removed else "")
        super().__init__(f"no mission files written: the {path.source} path is infeasible"
                         f" ({violation_text(path.violations)}); --allow-infeasible writes"
                         f" them anyway as {names}{gone}")


class LegsRefused(InfeasibleMissionError):
    """A fixed-wing's climb-out or landing approach cannot meet the constraints (and
    allow_infeasible is not set): no mission file was written (exit 3, one line)."""

    def __init__(self, path: MissionPath, options: ExportOptions, removed: list[Path],
                 reason: str) -> None:
        """Remember the path, the options, the stale files removed, and why."""
        self.path, self.options, self.removed = path, options, removed
        gone = (f"; removed the earlier {', '.join(str(f) for f in removed)} (not this path)"
                if removed else "")
        Exception.__init__(self, f"no mission files written: {reason}; --allow-infeasible"
                                 f" writes the least bad as"
                                 f" {', '.join(mission_filename(f, False) for f in options.formats)}"
                                 f"{gone}")


@dataclass(frozen=True)
class MissionPath:
    """The points handed to the exporters and how they were chosen."""

    points: np.ndarray  # (M, 3) local x, y and altitude AMSL
    source: str  # "smoothed" or "polyline"
    tolerance: float  # cross-track tolerance actually used (metres)
    feasible: bool
    violations: dict[str, float]  # of the exported (thinned) path, by constraint kind


@dataclass(frozen=True)
class Export:
    """What an export did: the files written by format, the path they carry, the resolved
    options, the home altitude, the stale files it removed, and the .plan's fence items that
    the path itself enters (zones flown under or over, spheres passed above or below: QGC's
    fence has no altitude band)."""

    files: dict[str, Path]
    path: MissionPath
    options: ExportOptions
    home: float
    home_known: bool
    removed: list[Path]
    fence_crossed: tuple[str, ...] = ()


def violation_text(violations: dict[str, float]) -> str:
    """The violated constraints and by how much, e.g. "no_fly 8.2, climb 25.5"."""
    bad = [f"{k} {v:.3g}" for k, v in violations.items() if v > FEASIBILITY_TOL]
    return ", ".join(bad) or "none"


def home_altitude(scenario: Scenario, options: ExportOptions) -> tuple[float, bool]:
    """AMSL height of home (the take-off point) and whether it is known: in 3D the ground at the
    start (the scenario's ground_altitude over flat ground; over a ground without a DEM raised
    by the option's home_altitude, the AMSL of its z = 0); in 2D the option's home_altitude,
    else 0 and unknown (relative altitudes only)."""
    if scenario.dim == 2:
        if options.home_altitude is None:
            return 0.0, False
        return float(options.home_altitude), True
    ground = scenario.ground.height(np.array(scenario.start[0]), np.array(scenario.start[1]))
    return float(ground) + ground_offset(scenario, options), True


def ground_offset(scenario: Scenario, options: ExportOptions) -> float:
    """AMSL height of a 3D scenario's z = 0: --home-altitude over a ground without a DEM (flat
    or peaks), 0 otherwise (a DEM's heights are AMSL already)."""
    if scenario.dim == 2 or has_dem(scenario):
        return 0.0
    return float(options.home_altitude or 0.0)


def has_dem(scenario: Scenario) -> bool:
    """Whether a scenario's ground is a DEM raster (AMSL heights) rather than flat or peaks."""
    return hasattr(scenario.terrain, "raster")


def mission_origin(scenario: Scenario, options: ExportOptions) -> tuple[float, float]:
    """The WGS84 origin of the export: the option's, else the scenario's; UserError if none."""
    origin = options.origin or scenario.origin
    if origin is None:
        raise UserError(f"{scenario.name}: geographic export {NEEDS_ORIGIN}")
    return origin


def check_export(scenario: Scenario, options: ExportOptions) -> ExportOptions:
    """The options resolved for a scenario, refusing before any work what cannot apply: no
    WGS84 origin, the 2D-only options in 3D, terrain altitudes without a terrain, AMSL
    altitudes of a 2D plan without the AMSL height of its take-off point, and another speed
    than the one a plan through timed airspace was scheduled at (UserError naming the
    flag)."""
    mission_origin(scenario, options)
    if options.altitude_mode == "terrain" and scenario.terrain is None:
        kind = "2D" if scenario.dim == 2 else "3D without a terrain"
        raise UserError(f"--altitude-mode: terrain (heights above the DEM,"
                        f" MAV_FRAME_GLOBAL_TERRAIN_ALT) needs a 3D scenario with a terrain;"
                        f" {scenario.name} is {kind}")
    if scenario.dim == 3:
        if options.altitude is not None:
            raise UserError(f"--altitude: only for 2D scenarios ({scenario.name} is 3D: its path"
                            f" carries its own altitudes)")
        if options.home_altitude is not None and has_dem(scenario):
            raise UserError(f"--home-altitude: only for 2D scenarios and 3D ones without a DEM"
                            f" ({scenario.name}'s DEM gives the AMSL height of home, the ground"
                            f" at the start)")
        if options.home_altitude is not None and scenario.ground_altitude is not None:
            raise UserError(f"--home-altitude: {scenario.name} sets ground_altitude, the AMSL"
                            f" height of its flat ground and so of home")
    if "intent" in options.formats and scenario.departure is None:
        raise UserError(f"--export intent: needs a departure time (the scenario's departure"
                        f" key or --departure); {scenario.name} has none")
    if scenario.dynamic and options.change_speed and options.cruise_speed is not None \
            and options.cruise_speed != scenario.speed:
        raise UserError(f"--speed: {options.cruise_speed:g} m/s is not the {scenario.speed:g}"
                        f" m/s {scenario.name} was planned at; its timed airspace is clear on"
                        f" the plan's schedule only, which the mission flies (plan again with"
                        f" --speed)")
    resolved = options.for_scenario(scenario)
    if scenario.dim == 2 and resolved.home_altitude is None:
        amsl = [fmt for fmt in resolved.formats if resolved.frame(fmt) == "AMSL"]
        if amsl:
            raise UserError(f"--home-altitude: needed for the AMSL altitudes of"
                            f" {', '.join(mission_filename(f) for f in amsl)} of the 2D"
                            f" scenario {scenario.name} (the"
                            f" take-off point's height above mean sea level; a 2D path flies"
                            f" at home + --altitude)")
    return resolved


def mission_path(scenario: Scenario, polyline: np.ndarray, smoothed: np.ndarray,
                 smoothed_feasible: bool, tolerance: float | None = None,
                 altitude: float = 0.0, source: str = "smoothed") -> MissionPath:
    """Choose the path to fly — ``smoothed`` (named ``source``) when feasible, else the
    polyline — and thin it to the tolerance without losing feasibility (``altitude``: the AMSL
    height a 2D path flies at); both paths are checked again against the scenario, whatever
    their recorded feasibility."""
    model = CostModel(scenario)
    if smoothed_feasible and bool(model.evaluate(np.asarray(smoothed, dtype=float)[None])
                                  .feasible[0]):
        pts = np.asarray(smoothed, dtype=float)
    else:
        source, pts = "polyline", np.asarray(polyline, dtype=float)
    if tolerance is None:
        tolerance = TOLERANCE_FRACTION * math.dist(scenario.start[:2], scenario.goal[:2])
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
    evaluation = model.evaluate(chosen[None])
    violations = {k: float(v[0]) for k, v in evaluation.violations.items()}
    return MissionPath(_as_3d(chosen, altitude), source, used,
                       bool(evaluation.feasible[0]), violations)


def _as_3d(points: np.ndarray, altitude: float) -> np.ndarray:
    """2D paths fly at a constant altitude; 3D paths are already (x, y, z AMSL)."""
    if points.shape[1] == 3:
        return points
    return np.column_stack([points, np.full(len(points), altitude)])


def _remove(files: list[Path]) -> None:
    """Delete stale mission files; UserError naming one that cannot be."""
    for f in files:
        try:
            f.unlink(missing_ok=True)
        except OSError as exc:
            raise UserError(f"{f}: cannot remove this stale mission file:"
                            f" {exc.strerror or exc}") from None


def export_plan(plan: Plan, out_dir: str | Path, options: ExportOptions) -> Export:
    """Write the mission files of one plan. A path that fails its constraints gets no file
    (InfeasibleMissionError) unless options.allow_infeasible, and then files named
    *-INFEASIBLE that say so; either way a mission file of the plain name left in out_dir by
    an earlier export is removed, so that it cannot pass for this path's."""
    scenario = plan.scenario
    options = check_export(scenario, options)
    origin = mission_origin(scenario, options)
    home, known = home_altitude(scenario, options)
    altitude = home + options.altitude if options.altitude is not None else 0.0
    flown = plan.flown
    if flown is not None:  # the path the plan flies (taut, smoothed or the polyline)
        path = mission_path(scenario, plan.path, flown.points, flown.feasible, options.tolerance,
                            altitude, source=flown.source)
    else:
        path = mission_path(scenario, plan.path, plan.smoothed.points, plan.smoothed.feasible,
                            options.tolerance, altitude)
    out = ensure_dir(out_dir)
    refusal = hover_refusal(scenario, path, options)
    if refusal is not None:
        stale = [out / mission_filename(f) for f in options.formats
                 if (out / mission_filename(f)).exists()]
        _remove(stale)
        raise HoverRefused(path, options, stale, refusal)
    stale = [] if path.feasible else [out / mission_filename(fmt) for fmt in options.formats
                                      if (out / mission_filename(fmt)).exists()]
    if not path.feasible and not options.allow_infeasible:
        _remove(stale)
        raise InfeasibleMissionError(path, options, stale)
    legs = None
    if options.vehicle == "fixed-wing":
        try:
            glide = (options.glide_slope if options.glide_slope is not None
                     else scenario.glide_slope_deg)
            legs = fixed_wing_legs(scenario, path.points, home, glide, options.allow_infeasible)
        except LegsError as exc:
            stale = [out / mission_filename(f) for f in options.formats
                     if (out / mission_filename(f)).exists()]
            _remove(stale)
            raise LegsRefused(path, options, stale, str(exc)) from None
        extra = legs[2]
        if any(v > FEASIBILITY_TOL for v in extra.values()):  # allowed through: marked
            path = replace(path, feasible=False, violations={
                k: v + extra.get(k, 0.0) for k, v in path.violations.items()})
    offset = ground_offset(scenario, options)  # z = 0 at --home-altitude AMSL
    route = mission_route(scenario, path, origin, home, known, legs, offset)
    files = export_route(out, route, options)
    _remove(stale)
    crossed = (fence_crossings(route, route_fence(route))
               if options.fence and "plan" in options.formats else ())
    return Export(files, path, options, home, known, stale, crossed)


def hover_refusal(scenario: Scenario, path: MissionPath, options: ExportOptions) -> str | None:
    """Why a fixed-wing's autopilot mission cannot fly the path's schedule (it hovers at a
    waypoint, which a fixed-wing cannot: NAV_WAYPOINT's hold time is ignored on one), or None."""
    autopilot = [f for f in options.formats if f in ("plan", "waypoints")]
    if not autopilot or options.vehicle != "fixed-wing" or not scenario.allow_wait:
        return None
    waits = path_profile(scenario, path.points[:, :scenario.dim])[1]
    if not waits.any():
        return None
    return (f"the path keeps clear of the timed airspace by hovering {waits.sum():g} s at its"
            f" waypoints, which a fixed-wing cannot ({', '.join(autopilot)} would fly on"
            f" without the holds); plan it with [vehicle] min_speed/max_speed instead of"
            f" allow_wait, or export geojson, kml or intent")


class HoverRefused(InfeasibleMissionError):
    """A fixed-wing's path whose schedule hovers: no autopilot mission file was written (exit 3,
    one line)."""

    def __init__(self, path: MissionPath, options: ExportOptions, removed: list[Path],
                 reason: str) -> None:
        """Remember the path, the options, the stale files removed, and why."""
        self.path, self.options, self.removed = path, options, removed
        gone = (f"; removed the earlier {', '.join(str(f) for f in removed)} (not this path)"
                if removed else "")
        Exception.__init__(self, f"no mission files written: {reason}{gone}")


def mission_route(scenario: Scenario, path: MissionPath, origin: tuple[float, float],
                  home: float, home_known: bool,
                  legs: tuple[np.ndarray, FixedWingLegs, dict[str, float]] | None = None,
                  offset: float = 0.0) -> Route:
    """The Route of a checked mission path (with a fixed-wing's legs: its whole route, launch
    to touchdown): its scenario's threats, zones and area polygon as drawn, climb limit, rally
    points and, in 3D, the ground height under each waypoint (a 2D path's ground is flat at
    home); ``offset``: the height above sea level of z = 0 in a 3D scenario without a DEM
    (--home-altitude), by which the points, the ground and the zones' floors and tops rise."""
    p, where = (path.points, None) if legs is None else legs[:2]
    drawn = scenario.as_drawn()  # the zones as drawn, without the margin the path keeps
    ground = scenario.ground.height(p[:, 0], p[:, 1]) if scenario.dim == 3 else None
    threats = tuple((t.center, t.radius) for t in drawn.threats)  # spheres: 3D
    rally = tuple((r.position[0], r.position[1], r.altitude) for r in scenario.rally)
    times, waits, speed = path_profile(scenario, p[:, :scenario.dim])
    departure = None if scenario.departure is None else scenario.departure_s
    timed = bool(scenario.dynamic)  # the schedule keeps the path clear: the mission flies it
    zones = drawn.zones
    if offset:
        p = p + np.array([0.0, 0.0, offset])
        ground = ground + offset
        zones = tuple(replace(z, floor=None if z.floor is None else z.floor + offset,
                              top=None if z.top is None else z.top + offset) for z in zones)
    return Route(p, origin, home, threats, scenario.name, feasible=path.feasible,
                 violations=violation_text(path.violations), home_known=home_known,
                 zones=zones, area=drawn.area_polygon, ground=ground,
                 max_climb_deg=scenario.constraints.max_climb_deg, legs=where, rally=rally,
                 times=times, departure=departure, waits=waits if timed else None,
                 speed=speed if timed else None)
