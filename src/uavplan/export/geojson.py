"""GeoJSON (RFC 7946) of a planned path: a 3D LineString plus the threats as polygons.

Coordinates are [longitude, latitude, altitude AMSL in metres] (RFC 7946 order, WGS84);
threat circles are closed, counter-clockwise exterior rings.  The path's properties say whether
it is feasible (``feasible``, ``description``) and its altitude frame.  No time stamps:
deterministic.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..files import write_atomic
from .common import geo_path, threat_rings
from .options import Route


def geojson_document(route: Route) -> dict[str, Any]:
    """The FeatureCollection of a route: its path and its threats (centre, radius)."""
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
    for k, ((lat, lon), (centre, radius)) in enumerate(
            zip(threat_rings(threats, route.origin), threats, strict=True), start=1):
        ring = [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]
        features.append({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [ring]},
            "properties": {"name": f"threat {k}", "kind": "threat", "radius_m": float(radius),
                           "center_local_m": [float(v) for v in centre]},
        })
    return {"type": "FeatureCollection", "features": features}


def write_geojson(path: str | Path, route: Route, options: object = None) -> Path:
    """Write a route's path and threats as a GeoJSON FeatureCollection; returns the path."""
    p = Path(path)
    write_atomic(p, json.dumps(geojson_document(route), indent=1, allow_nan=False) + "\n")
    return p
