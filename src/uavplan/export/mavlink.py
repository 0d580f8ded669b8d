"""MAVLink plain-text mission files ("QGC WPL 110"), as QGC, MAVProxy and pymavlink read them.

Tab-separated columns: INDEX CURRENT_WP COORD_FRAME COMMAND PARAM1..4 LAT LON ALT AUTOCONTINUE.
Row 0 is home (frame 0, AMSL altitude, current = 1); the items follow (see
:mod:`uavplan.export.items`), all with autocontinue 1.  NaN parameters (free yaw) are
written as 0, the value Mission Planner and ArduPilot expect in this format.  The format has
no room for comments: the frame column says the altitude frame (0 AMSL, 3 relative to home,
10 above terrain; 2 for the DO_* items without a position) and the file name says when the path
is infeasible (mission-INFEASIBLE.waypoints).  It has no geofence either: that is the .plan's.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..files import write_atomic
from .items import CMD_WAYPOINT, FRAME_GLOBAL, Mission, build_mission
from .options import ExportOptions, Route


def _fmt(v: float) -> str:
    """Shortest round-trip text of a number; NaN as 0.0."""
    return "0.0" if math.isnan(v) else repr(float(v))


def waypoints_text(mission: Mission) -> str:
    """The "QGC WPL 110" text of a mission."""
    lat, lon, alt = mission.home
    rows = [(0, 1, FRAME_GLOBAL, CMD_WAYPOINT, (0.0, 0.0, 0.0, 0.0, lat, lon, alt))]
    rows += [(k, 0, it.frame, it.command, it.params) for k, it in enumerate(mission.items, 1)]
    lines = ["QGC WPL 110"]
    for index, current, frame, command, params in rows:
        cols = [str(index), str(current), str(frame), str(command)]
        cols += [_fmt(v) for v in params] + ["1"]
        lines.append("\t".join(cols))
    return "\n".join(lines) + "\n"


def write_mavlink_waypoints(path: str | Path, route: Route, options: ExportOptions) -> Path:
    """Write a "QGC WPL 110" mission for a route; returns the path."""
    p = Path(path)
    write_atomic(p, waypoints_text(build_mission(route, options)))
    return p
