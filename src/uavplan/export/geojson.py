"""GeoJSON (RFC 7946) of a planned path: a 3D LineString, the threats, the no-fly zones and the
flight-area polygon as polygons.

Coordinates are [longitude, latitude, altitude AMSL in metres] (RFC 7946 order, WGS84);
polygons are closed rings, exteriors counter-clockwise and holes clockwise.  Features in order:
the path (``kind`` "path"; its properties say whether it is feasible, ``feasible`` and
``description``, and its altitude frame), the threats ("threat"), the zones ("no-fly zone",
with ``name``, ``floor`` and ``top`` in metres or null), the area ("flight area", when it is a
polygon).  No time stamps of when the file was made (deterministic); a plan with a departure
time carries the time each path point is flown (``times``, RFC 3339 UTC), and with a
departure or timed airspace its schedule: ``times_s`` (seconds after departure), ``waits_s``
(the hover at each point) and ``speed_m_s`` (the ground speed flown; null when static airspace
leaves it free).
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ..files import write_atomic
from .common import geo_path, latlon_ring, threat_rings, zone_name, zone_rings
from .options import Route


def _polygon(rings: list[tuple[Any, Any]]) -> dict[str, Any]:
    """A GeoJSON Polygon of closed (lat, lon) rings, exterior first."""
    return {"type": "Polygon", "coordinates": [[[float(a), float(b)] for a, b in
                                                zip(lon, lat, strict=True)]
                                               for lat, lon in rings]}


def geojson_document(route: Route, plan_sha256: str | None = None) -> dict[str, Any]:
    """The FeatureCollection of a route: its path, threats (centre, radius), zones and area
    (and the plan.json it belongs to, a foreign member "uavplan")."""
    g = geo_path(route)
    name, threats = route.name, route.threats
    coords = [[float(a), float(b), float(c)] for a, b, c in zip(g.lon, g.lat, g.alt, strict=True)]
    features: list[dict[str, Any]] = [{
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": {"name": name, "kind": "path", "altitude": route.altitudes("AMSL"),
                       "waypoints": len(coords), "feasible": route.feasible,
                       "description": route.status()},
    }]
    if route.times is not None and route.departure is not None:  # RFC 3339, one per point
        features[0]["properties"]["times"] = [
            datetime.fromtimestamp(route.departure + float(t), UTC).isoformat(
                timespec="milliseconds").replace("+00:00", "Z") for t in route.times]
    schedule = route.schedule()
    if schedule is not None:  # seconds after departure, the hovers and the speed flown
        features[0]["properties"].update({"times_s": schedule["times_s"],
                                          "waits_s": schedule["waits_s"],
                                          "speed_m_s": schedule["speed_m_s"]})
    for k, ((lat, lon), (centre, radius)) in enumerate(
            zip(threat_rings(threats, route.origin), threats, strict=True), start=1):
        features.append({
            "type": "Feature",
            "geometry": _polygon([(lat, lon)]),
            "properties": {"name": f"threat {k}", "kind": "threat", "radius_m": float(radius),
                           "center_local_m": [float(v) for v in centre]},
        })
    for k, (zone, rings) in enumerate(zip(route.zones, zone_rings(route.zones, route.origin),
                                          strict=True), start=1):
        features.append({"type": "Feature", "geometry": _polygon(rings),
                         "properties": {"name": zone_name(zone, k), "kind": "no-fly zone",
                                        "floor": zone.floor, "top": zone.top}})
    if route.area is not None:
        features.append({"type": "Feature",
                         "geometry": _polygon([latlon_ring(route.area, route.origin)]),
                         "properties": {"name": "flight area", "kind": "flight area"}})
    about = {} if plan_sha256 is None else {"uavplan": {"plan_sha256": plan_sha256}}
    return {"type": "FeatureCollection", "features": features, **about}


def write_geojson(path: str | Path, route: Route, options: object = None) -> Path:
    """Write a route's path, threats, zones and area as a GeoJSON FeatureCollection; returns
    the path."""
    p = Path(path)
    doc = geojson_document(route, getattr(options, "plan_sha256", None))
    write_atomic(p, json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return p
