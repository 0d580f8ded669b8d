"""QGroundControl .plan files (JSON, fileType "Plan", version 1, mission version 2).

Layout per QGC's "Plan File Format" page: ``mission`` holds firmware/vehicle type, speeds,
``plannedHomePosition`` [lat, lon, AMSL alt] and SimpleItems; ``geoFence`` and ``rallyPoints``
are always present (threats can go in as exclusion circles).  A top-level "uavplan" object,
which QGC ignores, says whether the path is feasible and which altitude frame the items use (as
their AltitudeMode and frame do).  Keys are sorted and no time stamp is written, so the same
plan gives the same bytes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..files import write_atomic
from ..model.wgs84 import Origin, local_to_geodetic
from .common import LATLON_DECIMALS
from .items import Mission, build_mission
from .options import FIRMWARE, VEHICLE, ExportOptions, Route, ThreatSpec

#: QGC AltitudeMode for each export mode (1 = relative to home, 2 = AMSL).
QGC_ALTITUDE_MODE = {"relative": 1, "amsl": 2}


def _num(v: float) -> float | None:
    """JSON-safe number: NaN (e.g. "keep yaw") becomes null, as QGC writes it."""
    return None if math.isnan(v) else v


def _fence_circles(threats: Sequence[ThreatSpec], origin: Origin) -> list[dict[str, Any]]:
    """Threat circles as QGC exclusion geofence circles."""
    out = []
    for centre, radius in threats:
        lat, lon, _ = local_to_geodetic(np.array([float(centre[0])]),
                                        np.array([float(centre[1])]), 0.0, origin)
        out.append({"circle": {"center": [round(float(lat[0]), LATLON_DECIMALS),
                                          round(float(lon[0]), LATLON_DECIMALS)],
                               "radius": round(float(radius), 3)},
                    "inclusion": False, "version": 1})
    return out


def plan_document(mission: Mission, options: ExportOptions,
                  fence_circles: list[dict[str, Any]] | None = None,
                  about: dict[str, Any] | None = None) -> dict[str, Any]:
    """The .plan JSON object for a mission; ``about`` is our note under the top-level key
    "uavplan" (QGC reads only its own keys)."""
    mode = QGC_ALTITUDE_MODE[mission.altitude_mode]
    items = []
    for k, it in enumerate(mission.items, start=1):
        items.append({
            "AMSLAltAboveTerrain": None,
            "Altitude": it.altitude,
            "AltitudeMode": 1 if it.frame == 3 else 2,
            "autoContinue": True,
            "command": it.command,
            "doJumpId": k,
            "frame": it.frame,
            "params": [_num(v) for v in it.params],
            "type": "SimpleItem",
        })
    return {
        "fileType": "Plan",
        "geoFence": {"circles": fence_circles or [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": options.cruise_speed,
            "firmwareType": FIRMWARE[options.firmware],
            "globalPlanAltitudeMode": mode,
            "hoverSpeed": options.hover_speed,
            "items": items,
            "plannedHomePosition": list(mission.home),
            "vehicleType": VEHICLE[options.vehicle],
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        **({} if about is None else {"uavplan": about}),
        "version": 1,
    }


def about_route(route: Route, options: ExportOptions) -> dict[str, Any]:
    """What the .plan says about itself: feasibility and the altitude frame, in words."""
    mode = options.altitude_mode or "relative"
    return {"feasible": route.feasible, "status": route.status(),
            "altitudes": route.altitudes(options.frame("plan")),
            "home_amsl_m": round(float(route.home_alt), 3) if route.home_known else None,
            "altitude_mode": mode}


def write_qgc_plan(path: str | Path, route: Route, options: ExportOptions) -> Path:
    """Write a QGroundControl .plan for a route; returns the path."""
    mission = build_mission(route, options.altitude_mode or "relative")
    circles = _fence_circles(route.threats, route.origin) if options.fence else []
    doc = plan_document(mission, options, circles, about_route(route, options))
    p = Path(path)
    write_atomic(p, json.dumps(doc, indent=4, sort_keys=True, allow_nan=False) + "\n")
    return p
