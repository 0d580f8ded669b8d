"""Airspace files: no-fly zones, no-fly circles and inclusion areas read from GeoJSON, KML
(and .kmz), a QGroundControl .plan, OpenAir or EUROCAE ED-269, all in WGS84 degrees (see
docs/airspace.md).  :func:`read_airspace` picks the reader by the extension (and, for .json, by
the content); each format is read in its own module (geojson, kml, qgc, openair, ed269), with
the types and checks they share in reader_base (re-exported here).

Nothing is projected here: the scenario parser turns the degrees into metres about its origin
and checks the geometry there (simple rings, holes inside their zone, start and goal outside).
The readers check what only the file can tell: its format, the types, finite numbers, latitudes
in [-90, 90] and longitudes in [-180, 180], rings of at least three distinct vertices, radii > 0,
floor < top, and the limits of uavplan.limits.  Every problem is one UserError,
"FILE: WHERE: what is wrong", WHERE naming the feature, placemark, airspace or fence item,
counted from 1.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..errors import UserError, shorten
from . import ed269, geojson, kml, openair, qgc
from .reader_base import (
    AGL,
    AMSL,
    ARC_ERROR,
    CIRCLE_VERTICES,
    MAX_ARC_VERTICES,
    Airspace,
    GeoCircle,
    GeoZone,
    LatLon,
    Ring,
    Sink,
    json_document,
)

__all__ = ["AGL", "AMSL", "ARC_ERROR", "CIRCLE_VERTICES", "MAX_ARC_VERTICES", "Airspace",
           "GeoCircle", "GeoZone", "LatLon", "Ring", "read_airspace"]


def read_airspace(path: str | Path) -> Airspace:
    """The airspace of one GeoJSON (.geojson, .json), ED-269 (.json), KML (.kml, .kmz),
    QGroundControl (.plan) or OpenAir (.txt, .air, .openair) file, the format chosen by the
    extension and, for .json, by the content; UserError naming the file (and feature) otherwise."""
    path = Path(path)
    suffix = path.suffix.lower()
    readers: dict[str, Callable[[Sink, Path], None]] = {
        ".geojson": geojson.read, ".json": _read_json, ".kml": kml.read, ".kmz": kml.read_kmz,
        ".plan": qgc.read, ".txt": openair.read, ".air": openair.read, ".openair": openair.read}
    reader = readers.get(suffix)
    if reader is None:
        raise UserError(f"{shorten(path)}: unknown airspace file type"
                        f" '{shorten(suffix, 20) or '(no extension)'}': expected"
                        f" {', '.join(readers)}")
    sink = Sink(str(path))
    reader(sink, path)
    return sink.airspace()


def _read_json(sink: Sink, path: Path) -> None:
    """A .json file: ED-269 when its content says so (uavplan.airspace.ed269.is_ed269), else
    GeoJSON."""
    doc = json_document(sink, path, "JSON airspace file")
    (ed269.read_document if ed269.is_ed269(doc) else geojson.read_document)(sink, doc)
