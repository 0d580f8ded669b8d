"""The MAVLink mission both autopilot formats carry: take-off, the waypoints, a landing at the
goal, shaped for the vehicle.

* multirotor: MAV_CMD_NAV_TAKEOFF (22) at the start, climbing to the path's first altitude;
  every later path point a MAV_CMD_NAV_WAYPOINT (16); MAV_CMD_NAV_LAND (21) at the goal,
  straight down (the autopilot detects the touchdown; the item's altitude is 0 relative).
* fixed-wing: the route's own checked legs (:mod:`uavplan.export.legs`): MAV_CMD_NAV_TAKEOFF
  where the climb-out from the ground at the start reaches its altitude (param 1, the pitch:
  the climb-out angle, the lesser of TAKEOFF_CLIMB_DEG and the scenario's max_climb_deg); the
  waypoints the route flies; then the landing approach as plain items: MAV_CMD_DO_LAND_START
  (189, the marker an autopilot's return-to-land jumps to), a MAV_CMD_NAV_WAYPOINT at the
  approach entry and at the clearance gate, both on the glide-slope line, and MAV_CMD_NAV_LAND
  at touchdown on the ground at the goal.
* with ``change_speed``, MAV_CMD_DO_CHANGE_SPEED (178) after the take-off: the cruise speed
  (param 2), as airspeed for a fixed-wing and ground speed for a multirotor (param 1: 0 / 1),
  throttle unchanged (param 3: −1), as QGC's speed section writes it.
* a route with a time profile (timed airspace: ``Route.speed`` and ``Route.waits``) flies it:
  MAV_CMD_DO_CHANGE_SPEED to the planned speed after the take-off, before the first leg,
  whatever ``change_speed`` says, and each hover as the hold time (param 1, seconds) of the
  NAV_WAYPOINT at its point (a hover at the start: a NAV_WAYPOINT at the take-off point, after
  the speed item). MAVLink, PX4 and ArduPilot read param 1 as the hold time of a rotary wing
  and ignore it on a fixed-wing, so a route of a fixed-wing that must hover is refused.

LAND rather than RTL (20): RTL flies a straight line home at the autopilot's own return
altitude, outside the planned, terrain- and threat-checked corridor.

Altitudes: ``"relative"`` writes MAV_FRAME_GLOBAL_RELATIVE_ALT (3), altitude − ``home_alt``
(the AMSL ground height at take-off); ``"amsl"`` writes MAV_FRAME_GLOBAL (0), altitude AMSL;
``"terrain"`` writes MAV_FRAME_GLOBAL_TERRAIN_ALT (10), altitude − the DEM height under the
waypoint. Items without a position (DO_*) use MAV_FRAME_MISSION (2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import UserError
from .common import ALT_DECIMALS, geo_path
from .options import DEFAULT_SPEED, ExportOptions, Route

CMD_WAYPOINT, CMD_LAND, CMD_TAKEOFF = 16, 21, 22
CMD_CHANGE_SPEED, CMD_LAND_START = 178, 189
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_TERRAIN_ALT = 0, 2, 3, 10
ALTITUDE_FRAMES = {"relative": FRAME_GLOBAL_RELATIVE_ALT, "amsl": FRAME_GLOBAL,
                   "terrain": FRAME_GLOBAL_TERRAIN_ALT}


@dataclass(frozen=True)
class MissionItem:
    """One MAVLink mission item: command, frame and its seven parameters (lat, lon, alt last)."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]

    @property
    def altitude(self) -> float:
        """The item's altitude in its frame (param 7)."""
        return self.params[6]

    @property
    def positioned(self) -> bool:
        """True for an item at a place (lat, lon, alt), False for a DO_* command."""
        return self.frame != FRAME_MISSION


@dataclass(frozen=True)
class Mission:
    """Home (lat, lon, AMSL alt) and the items after it, ready to serialise; ``points``: the
    route point each item flies to (None for a DO_* item), by which its planned time is read."""

    home: tuple[float, float, float]
    items: tuple[MissionItem, ...]
    altitude_mode: str
    points: tuple[int | None, ...] = ()


def ground_heights(route: Route) -> np.ndarray:
    """The AMSL ground height under each waypoint, which terrain altitudes are measured from;
    UserError naming --altitude-mode for a route without them."""
    if route.ground is None:
        raise UserError("--altitude-mode: terrain altitudes need the ground height under each"
                        " waypoint (3D scenarios with a terrain only)")
    return route.ground


def frame_altitudes(route: Route, mode: str) -> np.ndarray:
    """The route's altitudes AMSL as the mode's frame measures them (rounded to the mm)."""
    alt = geo_path(route).alt
    if mode == "relative":
        alt = alt - route.home_alt
    elif mode == "terrain":
        alt = alt - ground_heights(route)
    return np.round(alt, ALT_DECIMALS)


def build_mission(route: Route, options: ExportOptions) -> Mission:
    """Take-off, speed, waypoints and landing of a route for the options' vehicle and altitude
    frame; yaw params are NaN (free)."""
    g = geo_path(route)
    mode = options.altitude_mode or "relative"
    frame = ALTITUDE_FRAMES[mode]
    alt = frame_altitudes(route, mode)
    fixed_wing = options.vehicle == "fixed-wing"
    nan = math.nan
    last = len(alt) - 1

    def at(command: int, k: int, fr: int, z: float, p1: float = 0.0) -> MissionItem:
        """A positioned item at path point k."""
        return MissionItem(command, fr, (p1, 0.0, 0.0, nan, float(g.lat[k]), float(g.lon[k]),
                                         float(z)))

    def do(command: int, p1: float = 0.0, p2: float = 0.0, p3: float = 0.0) -> MissionItem:
        """An item without a position."""
        return MissionItem(command, FRAME_MISSION, (p1, p2, p3, 0.0, 0.0, 0.0, 0.0))

    legs = route.legs if fixed_wing else None
    if fixed_wing and legs is None:
        raise UserError("--vehicle: a fixed-wing mission needs its checked take-off climb-out"
                        " and landing approach (export a plan: uavplan.export.mission"
                        ".export_plan places them)")
    waits = np.zeros(len(alt)) if route.waits is None else route.waits
    if fixed_wing and waits.any():
        raise UserError("--vehicle: a fixed-wing cannot hover, and this route's schedule waits"
                        f" {waits.sum():g} s at its waypoints (NAV_WAYPOINT's hold time is"
                        " ignored by fixed-wing autopilots)")
    first = legs.takeoff if legs is not None else 0
    pitch = legs.climb_deg if legs is not None else 0.0
    items = [at(CMD_TAKEOFF, first, frame, alt[first], p1=pitch)]
    points: list[int | None] = [first]
    speed = route.speed
    if speed is None and options.change_speed:
        speed = options.cruise_speed or DEFAULT_SPEED
    if speed is not None:
        items.append(do(CMD_CHANGE_SPEED, 0.0 if fixed_wing else 1.0, speed, -1.0))
        points.append(None)
    if waits[first] > 0:  # a hover at the start, before the first leg
        items.append(at(CMD_WAYPOINT, first, frame, alt[first], p1=float(waits[first])))
        points.append(first)

    def waypoints(ks: range) -> None:
        """NAV_WAYPOINTs at route points ks, each holding its wait."""
        items.extend(at(CMD_WAYPOINT, k, frame, alt[k], p1=float(waits[k])) for k in ks)
        points.extend(ks)

    if legs is not None:
        waypoints(range(first + 1, legs.approach))
        items.append(do(CMD_LAND_START))
        points.append(None)
        waypoints(range(legs.approach, last))
        items.append(at(CMD_LAND, last, frame, _touchdown(route, mode)))
    else:
        waypoints(range(1, len(alt)))
        items.append(at(CMD_LAND, last, FRAME_GLOBAL_RELATIVE_ALT, 0.0))
    points.append(last)
    home = (float(g.lat[0]), float(g.lon[0]), round(float(route.home_alt), ALT_DECIMALS))
    return Mission(home, tuple(items), mode, tuple(points))


def _touchdown(route: Route, mode: str) -> float:
    """The ground height at the goal in the mode's frame: where a fixed-wing lands (flat ground
    at home when the route has no ground heights)."""
    ground = route.home_alt if route.ground is None else float(route.ground[-1])
    if mode == "terrain":
        return 0.0
    return round(ground - (route.home_alt if mode == "relative" else 0.0), ALT_DECIMALS)
