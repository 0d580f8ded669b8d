"""Mission files from a planned path: QGroundControl .plan (with its geofence), MAVLink
.waypoints, GeoJSON, KML.

:func:`export_route` writes any subset of the formats for a :class:`Route` (points in the local
frame, z AMSL, with its origin, home, threats, zones and area); :func:`uavplan.export.mission
.export_plan` goes from a Plan to a checked, thinned route and its files.
"""

from __future__ import annotations

from pathlib import Path

from ..files import ensure_dir
from .geojson import write_geojson
from .intent import write_intent
from .items import ground_heights
from .kml import write_kml
from .mavlink import write_mavlink_waypoints
from .options import (
    FILENAMES,
    MODE_FORMATS,
    ExportOptions,
    Route,
    mission_filename,
    parse_formats,
)
from .qgc import write_qgc_plan
from .thin import max_deviation, thin_path, thin_path_clear

WRITERS = {"plan": write_qgc_plan, "waypoints": write_mavlink_waypoints,
           "geojson": write_geojson, "kml": write_kml, "intent": write_intent}


def export_route(out_dir: str | Path, route: Route, options: ExportOptions) -> dict[str, Path]:
    """Write the options' formats of one route into out_dir; returns {format: file path}. The
    files of a route that fails its constraints are named *-INFEASIBLE (mission_filename).
    Terrain altitudes of a route without ground heights are refused before any file."""
    if options.altitude_mode == "terrain" and any(f in MODE_FORMATS for f in options.formats):
        ground_heights(route)
    out = ensure_dir(out_dir)
    return {fmt: WRITERS[fmt](out / mission_filename(fmt, route.feasible), route, options)
            for fmt in options.formats}


__all__ = ["FILENAMES", "ExportOptions", "Route", "export_route", "max_deviation",
           "mission_filename",
           "parse_formats", "thin_path", "thin_path_clear", "write_geojson", "write_kml",
           "write_mavlink_waypoints", "write_qgc_plan"]
