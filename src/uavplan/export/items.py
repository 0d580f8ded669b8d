"""The MAVLink mission both autopilot formats carry: takeoff, the waypoints, land at the goal.

Item 1 is MAV_CMD_NAV_TAKEOFF (22) at the start position, climbing to the path's first altitude;
every later path point is a MAV_CMD_NAV_WAYPOINT (16); the last item is MAV_CMD_NAV_LAND (21) at
the goal.  LAND rather than RTL (20): RTL flies a straight line home at the autopilot's own
return altitude, outside the planned, terrain- and threat-checked corridor.

Altitudes: ``"relative"`` writes MAV_FRAME_GLOBAL_RELATIVE_ALT (3), altitude − ``home_alt``
(the AMSL ground height at take-off); ``"amsl"`` writes MAV_FRAME_GLOBAL (0), altitude AMSL.
The LAND item always uses frame 3 with altitude 0 (land at the ground, as QGC writes it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .common import ALT_DECIMALS, geo_path
from .options import Route

CMD_WAYPOINT, CMD_LAND, CMD_TAKEOFF = 16, 21, 22
FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT = 0, 3
ALTITUDE_FRAMES = {"relative": FRAME_GLOBAL_RELATIVE_ALT, "amsl": FRAME_GLOBAL}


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


@dataclass(frozen=True)
class Mission:
    """Home (lat, lon, AMSL alt) and the items after it, ready to serialise."""

    home: tuple[float, float, float]
    items: tuple[MissionItem, ...]
    altitude_mode: str


def build_mission(route: Route, altitude_mode: str = "relative") -> Mission:
    """Takeoff, waypoints and land for a route; yaw params are NaN (free)."""
    g = geo_path(route)
    home_alt = route.home_alt
    frame = ALTITUDE_FRAMES[altitude_mode]
    offset = home_alt if altitude_mode == "relative" else 0.0
    alt = np.round(g.alt - offset, ALT_DECIMALS)
    nan = math.nan

    def item(command: int, k: int, fr: int, z: float) -> MissionItem:
        """A positioned item at path point k."""
        return MissionItem(command, fr, (0.0, 0.0, 0.0, nan, float(g.lat[k]), float(g.lon[k]),
                                         float(z)))

    items = [item(CMD_TAKEOFF, 0, frame, alt[0])]
    items += [item(CMD_WAYPOINT, k, frame, alt[k]) for k in range(1, len(alt))]
    items.append(item(CMD_LAND, len(alt) - 1, FRAME_GLOBAL_RELATIVE_ALT, 0.0))
    home = (float(g.lat[0]), float(g.lon[0]), round(float(home_alt), ALT_DECIMALS))
    return Mission(home, tuple(items), altitude_mode)
