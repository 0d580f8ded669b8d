"""KML 2.2 airspace (.kml, and .kmz: a zip holding one): the Polygons of the Placemarks become
zones; 3D volumes become prisms (see docs/airspace.md):

* an extruded polygon (``<extrude>1``, altitudeMode absolute or relativeToGround) is the prism
  from the ground up to its altitude (AMSL, or AGL for relativeToGround);
* a volume drawn as faces (a MultiGeometry of horizontal floor and ceiling polygons over one
  footprint, and vertical wall polygons) is the prism from its lowest to its highest face;
  wall faces (no horizontal extent) are not zones;
* a polygon clamped to the ground (the default), or a lone horizontal face, is a zone over the
  whole height, as in 2D.
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
import zipfile
from collections import Counter
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import shorten
from ..files import read_regular_file
from ..limits import MAX_AIRSPACE_BYTES, MAX_ZONE_VERTICES
from .reader_base import (
    AGL,
    AMSL,
    Bad,
    GeoZone,
    LatLon,
    Ring,
    Sink,
    height,
    label,
    latlon,
    ring,
    within,
    zone_name,
)

KML_ORDER = "KML coordinates are longitude,latitude[,altitude]"
#: Element namespaces read as KML: none, OGC KML 2.2 and Google's earlier ones.
KML_NAMESPACES = frozenset({"", "http://www.opengis.net/kml/2.2", "http://earth.google.com/kml/2.0",
                            "http://earth.google.com/kml/2.1", "http://earth.google.com/kml/2.2"})
KML_GEOMETRIES = ("Point", "LineString", "LinearRing", "Polygon", "MultiGeometry", "Model")
#: altitudeMode values whose altitudes are read: above mean sea level, above the ground.
KML_ALTITUDE_MODES = {"absolute": AMSL, "relativeToGround": AGL}
#: A face whose footprint's area is below this fraction of its perimeter squared is a wall.
WALL_FLATNESS = 1e-9
_TOKEN = re.compile(r"\S+")


class _NoDoctype(ET.TreeBuilder):
    """An ElementTree builder that refuses a DOCTYPE, so no entity is ever declared (and none
    expanded: no billion laughs)."""

    def doctype(self, name: str, pubid: str | None, system: str | None) -> None:
        """Called by the parser at a DOCTYPE declaration, before its entities are read."""
        raise Bad("has a DOCTYPE declaration, which a KML file never needs (refused: its"
                  " entities could expand without bound)")


@dataclass(frozen=True)
class _Face:
    """One KML Polygon as read: its rings, altitude range and how its altitudes count."""

    exterior: Ring
    holes: tuple[Ring, ...]
    low: float | None  # None: no altitudes (clamped to the ground)
    high: float | None
    reference: str | None  # AMSL or AGL; None when clamped to the ground
    extruded: bool
    wall: bool


def _kml_name(tag: Any) -> str | None:
    """The local name of a KML element (with or without a KML namespace); None otherwise."""
    if not isinstance(tag, str):
        return None
    namespace, _, local = tag.rpartition("}")
    return local if namespace.lstrip("{") in KML_NAMESPACES else None


def _children(element: ET.Element, local: str) -> list[ET.Element]:
    """The child elements of a KML element with this local name."""
    return [child for child in element if _kml_name(child.tag) == local]


def _text(element: ET.Element, local: str) -> str | None:
    """The stripped text of the first child with this local name, or None."""
    found = _children(element, local)
    return (found[0].text or "").strip() if found else None


def read(sink: Sink, path: Path) -> None:
    """Zones from a KML file."""
    _read_document(sink, read_regular_file(path, "KML file", MAX_AIRSPACE_BYTES))


def read_kmz(sink: Sink, path: Path) -> None:
    """Zones from a KMZ: the zip's doc.kml, or else its first .kml (as Google Earth reads it),
    at most MAX_AIRSPACE_BYTES once inflated."""
    data = read_regular_file(path, "KMZ file", MAX_AIRSPACE_BYTES)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            names = [i for i in archive.infolist() if i.filename.lower().endswith(".kml")]
            if not names:
                raise sink.fail("a KMZ must hold a .kml file (doc.kml), this zip holds none")
            entry = next((i for i in names if i.filename.lower() == "doc.kml"), names[0])
            if entry.file_size > MAX_AIRSPACE_BYTES:
                raise sink.fail(f"{shorten(entry.filename, 80)} inflates to {entry.file_size}"
                                f" bytes, over the limit of {MAX_AIRSPACE_BYTES}")
            with archive.open(entry) as member:
                kml = member.read(MAX_AIRSPACE_BYTES + 1)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, EOFError,
            ValueError, OSError) as exc:
        raise sink.fail(f"not a readable KMZ (zip) archive: {shorten(exc, 120)}") from None
    if len(kml) > MAX_AIRSPACE_BYTES:
        raise sink.fail(f"its .kml inflates beyond the limit of {MAX_AIRSPACE_BYTES} bytes")
    _read_document(sink, kml)


def _read_document(sink: Sink, data: bytes) -> None:
    """Zones from the Polygons of a KML document's Placemarks (other placemarks are skipped)."""
    parser = ET.XMLParser(target=_NoDoctype())
    try:
        parser.feed(data)
        root = parser.close()
    except Bad as bad:
        raise sink.fail(str(bad)) from None
    except ET.ParseError as exc:
        raise sink.fail(f"malformed XML: {exc}") from None
    if _kml_name(root.tag) != "kml":
        raise sink.fail(f"not a KML document: the root element is <{shorten(root.tag, 80)}>,"
                        f" expected <kml>")
    skipped: Counter[str] = Counter()
    placemarks = (e for e in root.iter() if _kml_name(e.tag) == "Placemark")
    for i, placemark in enumerate(placemarks, start=1):
        where = f"placemark {i}"
        with sink.at(where):
            name = zone_name(_text(placemark, "name"), where)
        polygons = [e for e in placemark.iter() if _kml_name(e.tag) == "Polygon"]
        if not polygons:
            kinds = [k for c in placemark if (k := _kml_name(c.tag) or "") in KML_GEOMETRIES]
            skipped[kinds[0] if kinds else "no geometry"] += 1
            continue
        with sink.at(label(where, name)):
            faces = []
            for k, polygon in enumerate(polygons, start=1):
                with within(f"polygon {k}") if len(polygons) > 1 else nullcontext():
                    faces.append(_face(polygon))
            zones = _zones(faces, name)
            if not zones:
                skipped["wall faces only"] += 1
            for zone in zones:
                sink.add(zone)
    if not sink.zones:
        found = ", ".join(f"{n} {kind}" for kind, n in skipped.most_common()) or "none"
        raise sink.fail(f"no Polygon placemark (a KML airspace is its polygons; placemarks"
                        f" found: {found})")


def _zones(faces: list[_Face], name: str) -> list[GeoZone]:
    """A placemark's zones: extruded polygons and clamped ones each a zone, the horizontal
    faces over one footprint one prism from the lowest to the highest, walls none."""
    zones = []
    groups: dict[frozenset[LatLon], list[_Face]] = {}
    for face in faces:
        if face.wall:
            continue
        if face.reference is None:  # clamped to the ground: the whole height
            zones.append(GeoZone(face.exterior, face.holes, name))
        elif face.extruded:  # from the ground up to the polygon
            zones.append(GeoZone(face.exterior, face.holes, name, None, face.high,
                                 top_reference=face.reference))
        else:
            groups.setdefault(frozenset(face.exterior), []).append(face)
    for group in groups.values():
        first = group[0]
        if len(group) == 1:  # a lone horizontal face bounds nothing: the whole height
            zones.append(GeoZone(first.exterior, first.holes, name))
            continue
        references = {f.reference for f in group}
        if len(references) > 1:
            modes = ", ".join(sorted(r or "" for r in references))
            raise Bad(f"the faces of one volume mix altitude modes ({modes}): give them one"
                      f" altitudeMode")
        low = min(f.low for f in group if f.low is not None)
        high = max(f.high for f in group if f.high is not None)
        if not low < high:
            raise Bad(f"the horizontal faces of a volume all lie at {low:g} m: a volume needs"
                      f" a floor below its ceiling")
        reference = first.reference or AMSL
        zones.append(GeoZone(first.exterior, first.holes, name, low, high, reference, reference))
    return zones


def _face(polygon: ET.Element) -> _Face:
    """A KML Polygon: one outer boundary and any inner ones (holes), its altitudeMode, extrude
    and altitudes."""
    mode = _text(polygon, "altitudeMode") or "clampToGround"
    reference = KML_ALTITUDE_MODES.get(mode)
    if reference is None and mode not in ("clampToGround", "clampToSeaFloor"):
        raise Bad(f"altitudeMode {shorten(repr(mode), 40)} is not one of clampToGround,"
                  f" relativeToGround, absolute")
    extruded = (_text(polygon, "extrude") or "0") in ("1", "true")
    outer = [r for b in _children(polygon, "outerBoundaryIs") for r in _children(b, "LinearRing")]
    if len(outer) != 1:
        raise Bad(f"a Polygon needs one outerBoundaryIs LinearRing, this one has {len(outer)}")
    inner = [r for b in _children(polygon, "innerBoundaryIs") for r in _children(b, "LinearRing")]
    points, altitudes = _kml_points(outer[0], "outer boundary")
    if reference is not None and _is_wall(points):
        return _Face((), (), None, None, reference, extruded, True)
    exterior = ring(points, "outer boundary")
    holes = []
    total = len(exterior)
    for k, inner_ring in enumerate(inner, start=1):
        hole_points, _ = _kml_points(inner_ring, f"inner boundary {k}")
        holes.append(ring(hole_points, f"inner boundary {k}"))
        total += len(holes[-1])
        if total > MAX_ZONE_VERTICES:
            raise Bad(f"Polygon has over {MAX_ZONE_VERTICES} vertices (the limit a zone)")
    if reference is None:
        return _Face(exterior, tuple(holes), None, None, None, extruded, False)
    if not altitudes:
        raise Bad(f"altitudeMode {mode} needs altitudes (longitude,latitude,altitude), the"
                  f" outer boundary has none")
    return _Face(exterior, tuple(holes), min(altitudes), max(altitudes), reference, extruded,
                 False)


def _is_wall(points: list[LatLon]) -> bool:
    """True for a vertical face: its footprint has fewer than three distinct vertices, or they
    lie on one line (area below WALL_FLATNESS of the perimeter squared, in local metres)."""
    distinct = list(dict.fromkeys(points))
    if len(distinct) < 3:
        return True
    lat0 = math.radians(distinct[0][0])
    xy = [((lon - distinct[0][1]) * math.cos(lat0) * 111_320.0,
           (lat - distinct[0][0]) * 110_540.0) for lat, lon in distinct]
    sides = list(zip(xy, xy[1:] + xy[:1], strict=True))
    area = 0.5 * abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in sides))
    perimeter = sum(math.dist(a, b) for a, b in sides)
    return area <= WALL_FLATNESS * perimeter * perimeter


def _kml_points(ring_element: ET.Element, ring_name: str) -> tuple[list[LatLon], list[float]]:
    """The (lat, lon) of a LinearRing's coordinates ('lon,lat[,alt]' tuples separated by
    whitespace) and the altitudes given."""
    coordinates = _children(ring_element, "coordinates")
    if len(coordinates) != 1:
        raise Bad(f"{ring_name}: a LinearRing needs one <coordinates>, this one has"
                  f" {len(coordinates)}")
    points: list[LatLon] = []
    altitudes: list[float] = []
    for m, token in enumerate(_TOKEN.finditer(coordinates[0].text or ""), start=1):
        if m > MAX_ZONE_VERTICES:
            raise Bad(f"{ring_name} has over {MAX_ZONE_VERTICES} vertices (the limit a zone)")
        try:
            point, altitude = _kml_position(token.group())
        except Bad as bad:
            raise Bad(f"{ring_name}: coordinate {m}: {bad}") from None
        points.append(point)
        if altitude is not None:
            altitudes.append(altitude)
    return points, altitudes


def _kml_position(token: str) -> tuple[LatLon, float | None]:
    """(lat, lon) and altitude (None when absent) of a KML 'lon,lat' or 'lon,lat,alt' tuple."""
    parts = token.split(",")
    if len(parts) not in (2, 3):
        raise Bad(f"expected longitude,latitude[,altitude], got {shorten(repr(token), 60)}")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise Bad(f"not a number in {shorten(repr(token), 60)}") from None
    if not all(math.isfinite(v) for v in values):
        raise Bad(f"values must be finite, got {shorten(repr(token), 60)}")
    altitude = height(values[2], "altitude") if len(values) == 3 else None
    return latlon(values[1], values[0], KML_ORDER), altitude
