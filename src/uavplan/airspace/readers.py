"""Airspace files: no-fly polygons, no-fly circles and an inclusion area read from GeoJSON, KML
or a QGroundControl .plan, all in WGS84 degrees (see docs/airspace.md).

Nothing is projected here: the scenario parser turns the degrees into metres about its origin
and checks the geometry there (simple rings, holes inside their zone, start and goal outside).
This module checks what only the file can tell: its format, the types, finite numbers, latitudes
in [-90, 90] and longitudes in [-180, 180], rings of at least three distinct vertices, radii > 0,
floor < top, and the limits of uavplan.limits.  Every problem is one UserError,
"FILE: WHERE: what is wrong", WHERE naming the GeoJSON feature, the KML placemark or the .plan
fence polygon or circle, counted from 1.
"""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError, shorten
from ..files import read_regular_file, read_text_file
from ..limits import (
    MAX_AIRSPACE_BYTES,
    MAX_COORDINATE,
    MAX_WEIGHT,
    MAX_ZONE_RADIUS,
    MAX_ZONE_VERTICES,
    MAX_ZONES,
)
from ..terrain.wgs84 import LocalToGeodetic

LatLon = tuple[float, float]
#: A ring of (lat, lon) vertices, not closed (the first vertex is not repeated at the end).
Ring = tuple[LatLon, ...]

#: Vertices of the polygon that stands for an inclusion circle.
CIRCLE_VERTICES = 64
#: Longest zone name (characters), as for a scenario's name.
NAME_LENGTH = 200


@dataclass(frozen=True)
class GeoZone:
    """A no-fly polygon (holes are flyable) from floor to top, in metres of the scenario's
    vertical datum (None: from the ground, no top)."""

    exterior: Ring
    holes: tuple[Ring, ...] = ()
    name: str = ""
    floor: float | None = None
    top: float | None = None


@dataclass(frozen=True)
class GeoCircle:
    """A no-fly vertical cylinder: centre (lat, lon), radius (m) and threat factor (0: no cost
    beyond being forbidden)."""

    center: LatLon
    radius: float
    factor: float = 0.0
    name: str = ""


@dataclass(frozen=True)
class Airspace:
    """What one airspace file holds: no-fly zones and circles and at most one inclusion area
    (the ring to stay inside), with the file it came from."""

    zones: tuple[GeoZone, ...]
    circles: tuple[GeoCircle, ...]
    inclusion: Ring | None
    source: str


def read_airspace(path: str | Path) -> Airspace:
    """The airspace of one GeoJSON (.geojson, .json), KML (.kml) or QGroundControl (.plan) file,
    the format chosen by the extension; UserError naming the file (and feature) otherwise."""
    path = Path(path)
    suffix = path.suffix.lower()
    reader = _READERS.get(suffix)
    if reader is None:
        hint = " (unzip a .kmz and give its .kml)" if suffix == ".kmz" else ""
        raise UserError(f"{shorten(path)}: unknown airspace file type"
                        f" '{shorten(suffix, 20) or '(no extension)'}': expected"
                        f" {', '.join(_READERS)}{hint}")
    sink = _Sink(str(path))
    reader(sink, path)
    return sink.airspace()


class _Bad(Exception):
    """A value is wrong; the code that knows where it sits adds that and the file name."""


@contextmanager
def _within(prefix: str) -> Iterator[None]:
    """Prefix a _Bad raised inside with where it happened (a part, a ring, a position)."""
    try:
        yield
    except _Bad as bad:
        raise _Bad(f"{prefix}: {bad}") from None


class _Sink:
    """One file's zones, circles and inclusion area as they are read; its errors name the file."""

    def __init__(self, source: str) -> None:
        """An empty airspace read from ``source``."""
        self.source = source
        self.zones: list[GeoZone] = []
        self.circles: list[GeoCircle] = []
        self.inclusion: Ring | None = None

    def fail(self, reason: str) -> UserError:
        """The one-line error 'FILE: reason'."""
        return UserError(f"{shorten(self.source)}: {reason}")

    @contextmanager
    def at(self, where: str) -> Iterator[None]:
        """Turn a _Bad raised inside into 'FILE: where: reason'."""
        try:
            yield
        except _Bad as bad:
            raise self.fail(f"{where}: {bad}") from None

    def add(self, item: GeoZone | GeoCircle) -> None:
        """Keep a zone or circle, at most MAX_ZONES of them."""
        if len(self.zones) + len(self.circles) >= MAX_ZONES:
            raise _Bad(f"more than {MAX_ZONES} zones and circles in one file (the limit)")
        if isinstance(item, GeoZone):
            self.zones.append(item)
        else:
            self.circles.append(item)

    def airspace(self) -> Airspace:
        """The Airspace read; an error when the file held none."""
        if not (self.zones or self.circles or self.inclusion):
            raise self.fail("no airspace in the file (no no-fly zone, circle or inclusion area)")
        return Airspace(tuple(self.zones), tuple(self.circles), self.inclusion, self.source)


# --- values ---------------------------------------------------------------------------------

def _shown(value: Any) -> str:
    """A value in a few words for a message (an array by its length, never its text)."""
    if isinstance(value, list):
        return f"an array of {len(value)} items"
    if isinstance(value, dict):
        return "an object"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"the string {shorten(repr(value), 60)}"
    return shorten(repr(value), 60)


def _number(value: Any, what: str) -> float:
    """A JSON number as a finite float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _Bad(f"{what} must be a number, got {_shown(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise _Bad(f"{what} must be a finite number, got an integer of {value.bit_length()}"
                   f" bits") from None
    if not math.isfinite(number):
        raise _Bad(f"{what} must be finite, got {number}")
    return number


def _latlon(lat: float, lon: float, order: str) -> LatLon:
    """(lat, lon) when both are in range; ``order`` reminds the file's axis order."""
    if not -90.0 <= lat <= 90.0:
        raise _Bad(f"latitude {lat:g} is outside [-90, 90] ({order})")
    if not -180.0 <= lon <= 180.0:
        raise _Bad(f"longitude {lon:g} is outside [-180, 180] ({order})")
    return lat, lon


def _ring(points: list[LatLon], ring_name: str) -> Ring:
    """A ring without repeated consecutive vertices or closing vertex, of >= 3 distinct ones."""
    ring: list[LatLon] = []
    for point in points:
        if not ring or point != ring[-1]:
            ring.append(point)
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring.pop()
    distinct = len(set(ring))
    if distinct < 3:
        raise _Bad(f"{ring_name} has {distinct} distinct vertices (needs >= 3)")
    return tuple(ring)


def _height(value: Any, what: str) -> float | None:
    """An optional floor or top (m)."""
    if value is None:
        return None
    height = _number(value, what)
    if abs(height) > MAX_COORDINATE:
        raise _Bad(f"{what} must be within ±{MAX_COORDINATE:g} m, got {height:g}")
    return height


def _band(floor_value: Any, top_value: Any) -> tuple[float | None, float | None]:
    """A zone's floor and top, the floor below the top when both are given."""
    floor, top = _height(floor_value, "floor"), _height(top_value, "top")
    if floor is not None and top is not None and floor >= top:
        raise _Bad(f"floor {floor:g} m must be below top {top:g} m")
    return floor, top


def _radius(value: Any) -> float:
    """A circle's radius (m), in (0, MAX_ZONE_RADIUS]."""
    radius = _number(value, "radius")
    if radius <= 0:
        raise _Bad(f"radius must be > 0 m, got {radius:g}")
    if radius > MAX_ZONE_RADIUS:
        raise _Bad(f"radius must be <= {MAX_ZONE_RADIUS:g} m (the limit), got {radius:g}")
    return radius


def _factor(value: Any) -> float:
    """A circle's threat factor in [0, MAX_WEIGHT] (absent: 0)."""
    if value is None:
        return 0.0
    factor = _number(value, "factor")
    if not 0.0 <= factor <= MAX_WEIGHT:
        raise _Bad(f"factor must be in [0, {MAX_WEIGHT:g}], got {factor:g}")
    return factor


def _name(value: Any, default: str) -> str:
    """A zone name on one line (whitespace runs become one space); ``default`` when absent."""
    if value is None:
        return default
    if not isinstance(value, str):
        raise _Bad(f"name must be a string, got {_shown(value)}")
    name = " ".join(value.split())
    if len(name) > NAME_LENGTH:
        raise _Bad(f"name has {len(name)} characters, over the limit of {NAME_LENGTH}")
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        raise _Bad("name must not contain control characters")
    return name or default


def _label(where: str, name: str) -> str:
    """'feature 3' or, for a named one, "feature 3 'Airport'"."""
    return where if name == where else f"{where} '{name}'"


def _array(value: Any, what: str) -> list[Any]:
    """A JSON array."""
    if not isinstance(value, list):
        raise _Bad(f"{what} must be an array, got {_shown(value)}")
    return value


def _json(sink: _Sink, path: Path, what: str) -> Any:
    """The JSON document of a file (UTF-8, a byte-order mark allowed)."""
    text = read_text_file(path, what, MAX_AIRSPACE_BYTES, encoding="utf-8-sig")
    try:
        return json.loads(text, parse_int=long_int_as_float)
    except RecursionError:
        raise sink.fail("malformed JSON: nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError, and integers beyond Python's digit limit
        raise sink.fail(f"malformed JSON: {shorten(exc, 200)}") from None


def long_int_as_float(digits: str) -> int | float:
    """A JSON integer; one beyond Python's int-string limit (4 300 digits) read as the float it
    rounds to (±inf), which the readers refuse naming the feature, instead of json's advice."""
    return int(digits) if len(digits) <= 4000 else float(digits)


def _circle_ring(center: LatLon, radius: float) -> Ring:
    """The 64-gon inscribed in a circle, clockwise from north: its vertices lie at ``radius``
    from the centre in the centre's local map frame (uavplan.terrain.wgs84), which is the
    geodesic distance to a relative (radius / 6371 km)² / 6 (< 1e-6 up to 15 km)."""
    if abs(center[0]) == 90.0:
        raise _Bad("an inclusion circle cannot be centred on a pole")
    theta = np.arange(CIRCLE_VERTICES) * (2.0 * np.pi / CIRCLE_VERTICES)
    lat, lon = LocalToGeodetic(center).latlon(radius * np.sin(theta), radius * np.cos(theta))
    return tuple(zip(lat.tolist(), lon.tolist(), strict=True))


# --- GeoJSON (RFC 7946) -------------------------------------------------------------------

GEOJSON_ORDER = "GeoJSON positions are [longitude, latitude]"
#: The names a legacy GeoJSON "crs" member may give WGS84 longitude, latitude by.
GEOJSON_WGS84 = frozenset({"urn:ogc:def:crs:ogc:1.3:crs84", "urn:ogc:def:crs:ogc::crs84",
                           "urn:ogc:def:crs:epsg::4326", "epsg:4326", "ogc:crs84", "crs84"})
GEOJSON_NOT_ZONES = ("LineString", "MultiLineString", "MultiPoint")


def _read_geojson(sink: _Sink, path: Path) -> None:
    """Zones and circles of a FeatureCollection, a Feature or a bare geometry."""
    doc = _json(sink, path, "GeoJSON file")
    if not isinstance(doc, dict):
        raise sink.fail(f"not a GeoJSON object (a FeatureCollection, Feature or geometry):"
                        f" the file holds {_shown(doc)}")
    with sink.at("crs"):
        _check_crs(doc.get("crs"))
    kind = doc.get("type")
    if kind == "FeatureCollection":
        with sink.at("FeatureCollection"):
            features = _array(doc.get("features"), "features")
        for i, feature in enumerate(features, start=1):
            _read_feature(sink, feature, f"feature {i}")
    elif kind == "Feature":
        _read_feature(sink, doc, "feature")
    else:
        with sink.at("geometry"):
            for item in _geometry_items(doc, {}, "geometry"):
                sink.add(item)


def _check_crs(crs: Any) -> None:
    """Nothing for no "crs" member (RFC 7946) or one naming WGS84 lon/lat; _Bad otherwise."""
    if crs is None:
        return
    props = crs.get("properties") if isinstance(crs, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if not (isinstance(name, str) and name.lower() in GEOJSON_WGS84):
        shown = _shown(name) if name is not None else _shown(crs)
        raise _Bad(f"{shown} is not WGS84 longitude, latitude (RFC 7946; OGC CRS84 or"
                   f" EPSG:4326): reproject the file")


def _read_feature(sink: _Sink, feature: Any, where: str) -> None:
    """The zones and circles of one Feature."""
    with sink.at(where):
        if not isinstance(feature, dict):
            raise _Bad(f"must be a GeoJSON Feature object, got {_shown(feature)}")
        if feature.get("type") != "Feature":
            raise _Bad(f"must be a GeoJSON Feature, got type {_shown(feature.get('type'))}")
        props = feature.get("properties")
        if props is None:
            props = {}
        elif not isinstance(props, dict):
            raise _Bad(f"properties must be an object or null, got {_shown(props)}")
        name = _name(props.get("name"), where)
    with sink.at(_label(where, name)):
        geometry = feature.get("geometry")
        if geometry is None:
            raise _Bad("has no geometry (null or missing)")
        for item in _geometry_items(geometry, props, name):
            sink.add(item)


def _geometry_items(geometry: Any, props: dict[str, Any], name: str, nested: bool = False
                    ) -> Iterator[GeoZone | GeoCircle]:
    """The zones and circles of one geometry, with the feature's properties."""
    if not isinstance(geometry, dict):
        raise _Bad(f"geometry must be an object, got {_shown(geometry)}")
    kind = geometry.get("type")
    if kind == "Polygon":
        yield _geojson_polygon(geometry.get("coordinates"), props, name)
    elif kind == "MultiPolygon":
        polygons = _array(geometry.get("coordinates"), "MultiPolygon coordinates")
        if not polygons:
            raise _Bad("MultiPolygon has no polygons")
        for k, polygon in enumerate(polygons, start=1):
            with _within(f"polygon {k}") if len(polygons) > 1 else nullcontext():
                zone = _geojson_polygon(polygon, props, name)
            yield zone
    elif kind == "Point":
        yield _geojson_circle(geometry.get("coordinates"), props, name)
    elif kind == "GeometryCollection":
        if nested:
            raise _Bad("a GeometryCollection inside a GeometryCollection is not read (RFC 7946"
                       " 3.1.8: avoid nesting)")
        parts = _array(geometry.get("geometries"), "GeometryCollection geometries")
        for j, part in enumerate(parts, start=1):
            with _within(f"geometry {j}"):
                items = list(_geometry_items(part, props, name, nested=True))
            yield from items
    elif kind in GEOJSON_NOT_ZONES:
        raise _Bad(f"a {kind} is not an airspace zone (expected a Polygon, a MultiPolygon, or a"
                   f" Point with a numeric 'radius' property in metres)")
    else:
        raise _Bad(f"unknown GeoJSON type {_shown(kind)} (expected a FeatureCollection,"
                   f" Feature, Polygon, MultiPolygon, Point or GeometryCollection)")


def _geojson_position(position: Any) -> LatLon:
    """(lat, lon) of a [lon, lat] or [lon, lat, alt] position (the altitude is ignored)."""
    if not (isinstance(position, list) and len(position) in (2, 3)):
        raise _Bad(f"must be [longitude, latitude] or [longitude, latitude, altitude], got"
                   f" {_shown(position)}")
    lon, lat = _number(position[0], "longitude"), _number(position[1], "latitude")
    if len(position) == 3:
        _number(position[2], "altitude")
    return _latlon(lat, lon, GEOJSON_ORDER)


def _geojson_polygon(coordinates: Any, props: dict[str, Any], name: str) -> GeoZone:
    """A zone from Polygon coordinates (exterior ring, then holes) and floor / top properties."""
    rings = _array(coordinates, "Polygon coordinates")
    if not rings:
        raise _Bad("Polygon has no rings")
    total = sum(len(r) for r in rings if isinstance(r, list))
    if total > MAX_ZONE_VERTICES:
        raise _Bad(f"Polygon has {total} vertices, over the limit of {MAX_ZONE_VERTICES} a zone")
    parsed = []
    for k, positions in enumerate(rings):
        ring_name = "exterior ring" if k == 0 else f"hole {k}"
        points = []
        for m, position in enumerate(_array(positions, ring_name), start=1):
            try:
                points.append(_geojson_position(position))
            except _Bad as bad:
                raise _Bad(f"{ring_name}: position {m}: {bad}") from None
        parsed.append(_ring(points, ring_name))
    floor, top = _band(props.get("floor"), props.get("top"))
    return GeoZone(parsed[0], tuple(parsed[1:]), name, floor, top)


def _geojson_circle(coordinates: Any, props: dict[str, Any], name: str) -> GeoCircle:
    """A no-fly circle from a Point with a radius (m) and optional factor property."""
    if props.get("radius") is None:
        raise _Bad("a Point is a no-fly circle only with a numeric 'radius' property (metres,"
                   " > 0), and this one has none")
    if props.get("floor") is not None or props.get("top") is not None:
        raise _Bad("floor and top apply to polygons only (a circle is a no-fly cylinder of"
                   " unlimited height)")
    with _within("position"):
        center = _geojson_position(coordinates)
    return GeoCircle(center, _radius(props["radius"]), _factor(props.get("factor")), name)


# --- KML 2.2 --------------------------------------------------------------------------------

KML_ORDER = "KML coordinates are longitude,latitude[,altitude]"
#: Element namespaces read as KML: none, OGC KML 2.2 and Google's earlier ones.
KML_NAMESPACES = frozenset({"", "http://www.opengis.net/kml/2.2", "http://earth.google.com/kml/2.0",
                            "http://earth.google.com/kml/2.1", "http://earth.google.com/kml/2.2"})
KML_GEOMETRIES = ("Point", "LineString", "LinearRing", "Polygon", "MultiGeometry", "Model")
_TOKEN = re.compile(r"\S+")


class _NoDoctype(ET.TreeBuilder):
    """An ElementTree builder that refuses a DOCTYPE, so no entity is ever declared (and none
    expanded: no billion laughs)."""

    def doctype(self, name: str, pubid: str | None, system: str | None) -> None:
        """Called by the parser at a DOCTYPE declaration, before its entities are read."""
        raise _Bad("has a DOCTYPE declaration, which a KML file never needs (refused: its"
                   " entities could expand without bound)")


def _kml_name(tag: Any) -> str | None:
    """The local name of a KML element (with or without a KML namespace); None otherwise."""
    if not isinstance(tag, str):
        return None
    namespace, _, local = tag.rpartition("}")
    return local if namespace.lstrip("{") in KML_NAMESPACES else None


def _children(element: ET.Element, local: str) -> list[ET.Element]:
    """The child elements of a KML element with this local name."""
    return [child for child in element if _kml_name(child.tag) == local]


def _read_kml(sink: _Sink, path: Path) -> None:
    """Zones from the Polygons of a KML file's Placemarks (other placemarks are skipped)."""
    data = read_regular_file(path, "KML file", MAX_AIRSPACE_BYTES)
    parser = ET.XMLParser(target=_NoDoctype())
    try:
        parser.feed(data)
        root = parser.close()
    except _Bad as bad:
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
            names = _children(placemark, "name")
            name = _name(names[0].text if names else None, where)
        polygons = [e for e in placemark.iter() if _kml_name(e.tag) == "Polygon"]
        if not polygons:
            kinds = [k for c in placemark if (k := _kml_name(c.tag) or "") in KML_GEOMETRIES]
            skipped[kinds[0] if kinds else "no geometry"] += 1
            continue
        with sink.at(_label(where, name)):
            for k, polygon in enumerate(polygons, start=1):
                with _within(f"polygon {k}") if len(polygons) > 1 else nullcontext():
                    zone = _kml_polygon(polygon, name)
                sink.add(zone)
    if not sink.zones:
        found = ", ".join(f"{n} {kind}" for kind, n in skipped.most_common()) or "none"
        raise sink.fail(f"no Polygon placemark (a KML airspace is its polygons; placemarks"
                        f" found: {found})")


def _kml_polygon(polygon: ET.Element, name: str) -> GeoZone:
    """A zone from a KML Polygon: one outer boundary and any inner ones (holes)."""
    outer = [r for b in _children(polygon, "outerBoundaryIs") for r in _children(b, "LinearRing")]
    if len(outer) != 1:
        raise _Bad(f"a Polygon needs one outerBoundaryIs LinearRing, this one has {len(outer)}")
    inner = [r for b in _children(polygon, "innerBoundaryIs") for r in _children(b, "LinearRing")]
    exterior = _kml_ring(outer[0], "outer boundary")
    holes = []
    total = len(exterior)
    for k, ring in enumerate(inner, start=1):
        holes.append(_kml_ring(ring, f"inner boundary {k}"))
        total += len(holes[-1])
        if total > MAX_ZONE_VERTICES:
            raise _Bad(f"Polygon has over {MAX_ZONE_VERTICES} vertices (the limit a zone)")
    return GeoZone(exterior, tuple(holes), name)


def _kml_ring(ring: ET.Element, ring_name: str) -> Ring:
    """A ring from a LinearRing's coordinates: 'lon,lat[,alt]' tuples separated by whitespace."""
    coordinates = _children(ring, "coordinates")
    if len(coordinates) != 1:
        raise _Bad(f"{ring_name}: a LinearRing needs one <coordinates>, this one has"
                   f" {len(coordinates)}")
    points = []
    for m, token in enumerate(_TOKEN.finditer(coordinates[0].text or ""), start=1):
        if m > MAX_ZONE_VERTICES:
            raise _Bad(f"{ring_name} has over {MAX_ZONE_VERTICES} vertices (the limit a zone)")
        try:
            points.append(_kml_position(token.group()))
        except _Bad as bad:
            raise _Bad(f"{ring_name}: coordinate {m}: {bad}") from None
    return _ring(points, ring_name)


def _kml_position(token: str) -> LatLon:
    """(lat, lon) of a KML 'lon,lat' or 'lon,lat,alt' tuple (the altitude is ignored)."""
    parts = token.split(",")
    if len(parts) not in (2, 3):
        raise _Bad(f"expected longitude,latitude[,altitude], got {shorten(repr(token), 60)}")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise _Bad(f"not a number in {shorten(repr(token), 60)}") from None
    if not all(math.isfinite(v) for v in values):
        raise _Bad(f"values must be finite, got {shorten(repr(token), 60)}")
    return _latlon(values[1], values[0], KML_ORDER)


# --- QGroundControl .plan -------------------------------------------------------------------

PLAN_ORDER = ".plan positions are [latitude, longitude]"
#: The versions QGroundControl writes: the plan 1, its geoFence 2, a fence polygon 1 (2 with
#: breach actions), a fence circle 1 (2 centred on home, 3 with breach actions).
PLAN_VERSIONS, FENCE_VERSIONS, POLYGON_VERSIONS, CIRCLE_VERSIONS = (1,), (2,), (1, 2), (1, 2, 3)


def _version(value: Any, accepted: tuple[int, ...], what: str) -> None:
    """Nothing when ``value`` is one of the accepted versions; _Bad otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float) or value not in accepted:
        raise _Bad(f"{what} version {_shown(value)} is not one uavplan reads (expected"
                   f" {' or '.join(map(str, accepted))})")


def _read_plan(sink: _Sink, path: Path) -> None:
    """Exclusion polygons and circles and the one inclusion area of a plan's geoFence."""
    doc = _json(sink, path, "QGroundControl plan")
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise sink.fail('not a QGroundControl plan (its fileType must be "Plan")')
    with sink.at("plan"):
        _version(doc.get("version"), PLAN_VERSIONS, "plan")
    fence = doc.get("geoFence")
    with sink.at("geoFence"):
        if not isinstance(fence, dict):
            raise _Bad(f"must be an object with polygons and circles, got {_shown(fence)}")
        _version(fence.get("version"), FENCE_VERSIONS, "geoFence")
        polygons = _array(fence.get("polygons", []), "polygons")
        circles = _array(fence.get("circles", []), "circles")
    first_inclusion = ""
    for k, item in enumerate(polygons, start=1):
        where = f"geoFence polygon {k}"
        with sink.at(where):
            inclusion, ring = _plan_polygon(item)
            if not inclusion:
                sink.add(GeoZone(ring, name=where))
                continue
            if first_inclusion:
                raise _Bad(f"a second inclusion area (the first is {first_inclusion}): uavplan"
                           f" reads at most one inclusion polygon or circle")
            sink.inclusion, first_inclusion = ring, where
    for k, item in enumerate(circles, start=1):
        where = f"geoFence circle {k}"
        with sink.at(where):
            inclusion, circle = _plan_circle(item, where)
            if not inclusion:
                sink.add(circle)
                continue
            if first_inclusion:
                raise _Bad(f"a second inclusion area (the first is {first_inclusion}): uavplan"
                           f" reads at most one inclusion polygon or circle")
            sink.inclusion, first_inclusion = _circle_ring(circle.center, circle.radius), where


def _plan_position(position: Any) -> LatLon:
    """(lat, lon) of a [lat, lon] or [lat, lon, alt] coordinate (the altitude is ignored)."""
    if not (isinstance(position, list) and len(position) in (2, 3)):
        raise _Bad(f"must be [latitude, longitude], got {_shown(position)}")
    lat, lon = _number(position[0], "latitude"), _number(position[1], "longitude")
    if len(position) == 3:
        _number(position[2], "altitude")
    return _latlon(lat, lon, PLAN_ORDER)


def _inclusion(item: dict[str, Any]) -> bool:
    """A fence item's inclusion flag."""
    inclusion = item.get("inclusion")
    if not isinstance(inclusion, bool):
        raise _Bad(f"inclusion must be true or false, got {_shown(inclusion)}")
    return inclusion


def _plan_polygon(item: Any) -> tuple[bool, Ring]:
    """Whether a fence polygon is an inclusion, and its ring."""
    if not isinstance(item, dict):
        raise _Bad(f"must be an object, got {_shown(item)}")
    _version(item.get("version"), POLYGON_VERSIONS, "polygon")
    inclusion = _inclusion(item)
    vertices = _array(item.get("polygon"), "polygon")
    if len(vertices) > MAX_ZONE_VERTICES:
        raise _Bad(f"polygon has {len(vertices)} vertices, over the limit of"
                   f" {MAX_ZONE_VERTICES} a zone")
    points = []
    for m, position in enumerate(vertices, start=1):
        try:
            points.append(_plan_position(position))
        except _Bad as bad:
            raise _Bad(f"vertex {m}: {bad}") from None
    return inclusion, _ring(points, "ring")


def _plan_circle(item: Any, name: str) -> tuple[bool, GeoCircle]:
    """Whether a fence circle is an inclusion, and the circle (factor 0)."""
    if not isinstance(item, dict):
        raise _Bad(f"must be an object, got {_shown(item)}")
    _version(item.get("version"), CIRCLE_VERSIONS, "circle")
    inclusion = _inclusion(item)
    if item.get("homeCentered") is True:
        raise _Bad("is centred on the vehicle's home at flight time (homeCentered), which is"
                   " not known when planning: give the circle a fixed center")
    circle = item.get("circle")
    if not isinstance(circle, dict):
        raise _Bad(f"circle must be an object with center and radius, got {_shown(circle)}")
    with _within("center"):
        center = _plan_position(circle.get("center"))
    return inclusion, GeoCircle(center, _radius(circle.get("radius")), 0.0, name)


_READERS: dict[str, Callable[[_Sink, Path], None]] = {
    ".geojson": _read_geojson, ".json": _read_geojson, ".kml": _read_kml, ".plan": _read_plan}
