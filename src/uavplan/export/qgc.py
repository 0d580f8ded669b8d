"""QGroundControl .plan files (JSON, fileType "Plan", version 1, mission version 2).

Layout per QGC's "Plan File Format" page and its sources (``GeoFenceController``,
``QGCFencePolygon``, ``QGCFenceCircle``, ``QGCMapCircle``, ``SimpleMissionItem``): ``mission``
holds firmware/vehicle type, speeds, ``plannedHomePosition`` [lat, lon, AMSL alt] and
SimpleItems (a DO_* item, having no position, carries no Altitude keys); ``geoFence`` (version
2) holds ``polygons`` ``{"inclusion", "polygon": [[lat, lon], …] (not closed), "version": 1}``
and ``circles`` ``{"circle": {"center": [lat, lon], "radius"}, "inclusion", "version": 1}``
(:mod:`uavplan.export.fence` says what goes in; QGC's fence has no names); ``rallyPoints``
(version 2, as QGC's RallyPointController reads it) holds the route's rally points as
[lat, lon, altitude above home] (the frame QGC uploads them in), empty when it has none.
A top-level "uavplan" object, which QGC ignores, says whether the path is feasible and which
altitude frame the items use (as their AltitudeMode and frame do), for a fixed-wing the
climb-out angle, glide slope and approach heading, and for a plan with a departure or timed
airspace its ``schedule`` (departure, speed, arrival and hover per route point, the planned
time of each item).
Keys are sorted and no time stamp is written, so the same plan gives the same bytes.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..files import write_atomic
from ..terrain.wgs84 import Origin, local_to_geodetic
from .common import LATLON_DECIMALS, finite_or_refuse, latlon_rings
from .fence import Fence, route_fence
from .items import ALTITUDE_FRAMES, Mission, build_mission
from .options import DEFAULT_SPEED, FIRMWARE, VEHICLE, ExportOptions, Route

#: QGC's AltitudeMode (and globalPlanAltitudeMode) of each MAVLink frame: 1 relative to home,
#: 2 AMSL, 4 the terrain frame.
QGC_ALTITUDE_MODE = {3: 1, 0: 2, 10: 4}
#: The version QGC writes (and reads) for each fence polygon and circle.
FENCE_ITEM_VERSION = 1


def _num(v: float) -> float | None:
    """JSON-safe number: NaN (e.g. "keep yaw") becomes null, as QGC writes it."""
    return None if math.isnan(v) else v


def fence_document(fence: Fence, origin: Origin) -> dict[str, Any]:
    """The geoFence object of a fence: polygons as [lat, lon] vertices, circles by centre and
    radius, rounded as every position in the file (LATLON_DECIMALS, radius to the mm)."""
    polygons = []
    rings = latlon_rings([poly.ring for poly in fence.polygons], origin)
    for poly, (lat, lon) in zip(fence.polygons, rings, strict=True):
        polygons.append({"inclusion": poly.inclusion, "version": FENCE_ITEM_VERSION,
                         "polygon": [[a, b] for a, b in zip(lat[:-1].tolist(), lon[:-1].tolist(),
                                                            strict=True)]})
    circles = []
    for c in fence.circles:
        lat, lon, _ = local_to_geodetic(np.array([c.center[0]]), np.array([c.center[1]]), 0.0,
                                        origin)
        finite_or_refuse(f"fence circle {c.name}", lat, lon)
        circles.append({"circle": {"center": [round(float(lat[0]), LATLON_DECIMALS),
                                              round(float(lon[0]), LATLON_DECIMALS)],
                                   "radius": round(c.radius, 3)},
                        "inclusion": False, "version": FENCE_ITEM_VERSION})
    return {"circles": circles, "polygons": polygons, "version": 2}


def _item(k: int, it: Any) -> dict[str, Any]:
    """One SimpleItem: the MAVLink fields, and QGC's altitude keys for a positioned item."""
    out: dict[str, Any] = {"autoContinue": True, "command": it.command, "doJumpId": k,
                           "frame": it.frame, "params": [_num(v) for v in it.params],
                           "type": "SimpleItem"}
    if it.positioned:
        out.update({"AMSLAltAboveTerrain": None, "Altitude": it.altitude,
                    "AltitudeMode": QGC_ALTITUDE_MODE[it.frame]})
    return out


def rally_points(route: Route) -> list[list[float]]:
    """The route's rally points as QGC's [lat, lon, alt above home], rounded as every position."""
    out = []
    for x, y, altitude in route.rally:
        lat, lon, _ = local_to_geodetic(np.array([x]), np.array([y]), 0.0, route.origin)
        out.append([round(float(lat[0]), LATLON_DECIMALS), round(float(lon[0]), LATLON_DECIMALS),
                    round(float(altitude), 3)])
    return out


def plan_document(mission: Mission, options: ExportOptions,
                  fence: dict[str, Any] | None = None,
                  about: dict[str, Any] | None = None,
                  rally: list[list[float]] | None = None) -> dict[str, Any]:
    """The .plan JSON object for a mission, its geoFence object (empty when None) and rally
    points; ``about`` is our note under the top-level key "uavplan" (QGC reads only its own
    keys)."""
    cruise = options.cruise_speed or DEFAULT_SPEED
    return {
        "fileType": "Plan",
        "geoFence": fence or {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": cruise,
            "firmwareType": FIRMWARE[options.firmware],
            "globalPlanAltitudeMode": QGC_ALTITUDE_MODE[ALTITUDE_FRAMES[mission.altitude_mode]],
            "hoverSpeed": options.hover_speed or cruise,
            "items": [_item(k, it) for k, it in enumerate(mission.items, start=1)],
            "plannedHomePosition": list(mission.home),
            "vehicleType": VEHICLE[options.vehicle or "multirotor"],
            "version": 2,
        },
        "rallyPoints": {"points": rally or [], "version": 2},
        **({} if about is None else {"uavplan": about}),
        "version": 1,
    }


def about_route(route: Route, options: ExportOptions,
                schedule: dict[str, object] | None = None) -> dict[str, Any]:
    """What the .plan says about itself: feasibility and the altitude frame, in words, and the
    plan's schedule when it has one (:func:`item_schedule`)."""
    mode = options.altitude_mode or "relative"
    return {"feasible": route.feasible, "status": route.status(),
            "altitudes": route.altitudes(options.frame("plan")),
            "home_amsl_m": round(float(route.home_alt), 3) if route.home_known else None,
            "altitude_mode": mode, **({} if route.legs is None else {"fixed_wing": {
                "climb_out_deg": route.legs.climb_deg,
                "glide_slope_deg": route.legs.glide_slope_deg,
                "approach_heading_deg": route.legs.approach_heading_deg}}),
            **({} if options.plan_sha256 is None else {"plan_sha256": options.plan_sha256}),
            **({} if schedule is None else {"schedule": schedule})}


def item_schedule(route: Route, mission: Mission) -> dict[str, object] | None:
    """The route's schedule with the planned time each mission item is reached (``item_times_s``,
    one per item, seconds after departure; null for a DO_* item), or None without one."""
    schedule = route.schedule()
    if schedule is None:
        return None
    times = schedule["times_s"]
    assert isinstance(times, list)
    return {**schedule, "item_times_s": [None if k is None else times[k]
                                         for k in mission.points]}


def write_qgc_plan(path: str | Path, route: Route, options: ExportOptions) -> Path:
    """Write a QGroundControl .plan for a route (its geofence when options.fence); returns the
    path."""
    mission = build_mission(route, options)
    fence = fence_document(route_fence(route), route.origin) if options.fence else None
    about = about_route(route, options, item_schedule(route, mission))
    doc = plan_document(mission, options, fence, about, rally_points(route))
    p = Path(path)
    write_atomic(p, plan_text(doc))
    return p


def plan_text(doc: dict[str, Any]) -> str:
    """The .plan document as JSON text, indented by 4 as QGroundControl writes it, but each
    fence polygon's vertices on one line: the indenting encoder is pure Python, and near-1000's
    20 000 fence vertices took it 0.16 CPU s (one line each: 0.04 s, and 2.4 → 0.7 MB)."""
    polygons = doc.get("geoFence", {}).get("polygons", [])
    inline = [json.dumps(poly["polygon"], allow_nan=False) for poly in polygons]
    marked = {**doc, "geoFence": {**doc["geoFence"], "polygons": [
        {**poly, "polygon": f"{_VERTICES}{k}"} for k, poly in enumerate(polygons)]}} \
        if polygons else doc
    text = json.dumps(marked, indent=4, sort_keys=True, allow_nan=False)
    mark = re.compile(f'"{re.escape(json.dumps(_VERTICES)[1:-1])}(\\d+)"')
    if len(mark.findall(text)) != len(polygons):  # a text of the plan holds the mark itself
        return json.dumps(doc, indent=4, sort_keys=True, allow_nan=False) + "\n"
    return mark.sub(lambda m: inline[int(m.group(1))], text) + "\n"


#: Marks where plan_text puts a fence polygon's vertex list (a control character, which no
#: text of a plan holds unescaped).
_VERTICES = "\x01vertices-"
