"""GeoJSON (RFC 7946) airspace: Polygons and MultiPolygons become zones, Points with a radius
no-fly circles, with the feature's name, floor and top (see docs/airspace.md)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import nullcontext
from pathlib import Path
from typing import Any

from ..limits import MAX_ZONE_VERTICES
from .reader_base import (
    Bad,
    GeoCircle,
    GeoZone,
    LatLon,
    Ring,
    Sink,
    array,
    band,
    factor,
    json_document,
    label,
    latlon,
    number,
    radius,
    ring,
    shown,
    within,
    zone_name,
)

GEOJSON_ORDER = "GeoJSON positions are [longitude, latitude]"
#: The names a legacy GeoJSON "crs" member may give WGS84 longitude, latitude by.
GEOJSON_WGS84 = frozenset({"urn:ogc:def:crs:ogc:1.3:crs84", "urn:ogc:def:crs:ogc::crs84",
                           "urn:ogc:def:crs:epsg::4326", "epsg:4326", "ogc:crs84", "crs84"})
GEOJSON_NOT_ZONES = ("LineString", "MultiLineString", "MultiPoint")


def read(sink: Sink, path: Path) -> None:
    """Zones and circles of a GeoJSON file."""
    read_document(sink, json_document(sink, path, "GeoJSON file"))


def read_document(sink: Sink, doc: Any) -> None:
    """Zones and circles of a FeatureCollection, a Feature or a bare geometry."""
    if not isinstance(doc, dict):
        raise sink.fail(f"not a GeoJSON object (a FeatureCollection, Feature or geometry):"
                        f" the file holds {shown(doc)}")
    with sink.at("crs"):
        _check_crs(doc.get("crs"))
    kind = doc.get("type")
    if kind == "FeatureCollection":
        with sink.at("FeatureCollection"):
            features = array(doc.get("features"), "features")
        for i, feature in enumerate(features, start=1):
            _read_feature(sink, feature, f"feature {i}")
    elif kind == "Feature":
        _read_feature(sink, doc, "feature")
    else:
        with sink.at("geometry"):
            for item in _geometry_items(doc, {}, "geometry"):
                sink.add(item)


def _check_crs(crs: Any) -> None:
    """Nothing for no "crs" member (RFC 7946) or one naming WGS84 lon/lat; Bad otherwise."""
    if crs is None:
        return
    props = crs.get("properties") if isinstance(crs, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if not (isinstance(name, str) and name.lower() in GEOJSON_WGS84):
        what = shown(name) if name is not None else shown(crs)
        raise Bad(f"{what} is not WGS84 longitude, latitude (RFC 7946; OGC CRS84 or"
                  f" EPSG:4326): reproject the file")


def _read_feature(sink: Sink, feature: Any, where: str) -> None:
    """The zones and circles of one Feature."""
    with sink.at(where):
        if not isinstance(feature, dict):
            raise Bad(f"must be a GeoJSON Feature object, got {shown(feature)}")
        if feature.get("type") != "Feature":
            raise Bad(f"must be a GeoJSON Feature, got type {shown(feature.get('type'))}")
        props = feature.get("properties")
        if props is None:
            props = {}
        elif not isinstance(props, dict):
            raise Bad(f"properties must be an object or null, got {shown(props)}")
        name = zone_name(props.get("name"), where)
    with sink.at(label(where, name)):
        geometry = feature.get("geometry")
        if geometry is None:
            raise Bad("has no geometry (null or missing)")
        for item in _geometry_items(geometry, props, name):
            sink.add(item)


def _geometry_items(geometry: Any, props: dict[str, Any], name: str, nested: bool = False
                    ) -> Iterator[GeoZone | GeoCircle]:
    """The zones and circles of one geometry, with the feature's properties."""
    if not isinstance(geometry, dict):
        raise Bad(f"geometry must be an object, got {shown(geometry)}")
    kind = geometry.get("type")
    if kind == "Polygon":
        yield _geojson_polygon(geometry.get("coordinates"), props, name)
    elif kind == "MultiPolygon":
        polygons = array(geometry.get("coordinates"), "MultiPolygon coordinates")
        if not polygons:
            raise Bad("MultiPolygon has no polygons")
        for k, polygon in enumerate(polygons, start=1):
            with within(f"polygon {k}") if len(polygons) > 1 else nullcontext():
                zone = _geojson_polygon(polygon, props, name)
            yield zone
    elif kind == "Point":
        yield _geojson_circle(geometry.get("coordinates"), props, name)
    elif kind == "GeometryCollection":
        if nested:
            raise Bad("a GeometryCollection inside a GeometryCollection is not read (RFC 7946"
                       " 3.1.8: avoid nesting)")
        parts = array(geometry.get("geometries"), "GeometryCollection geometries")
        for j, part in enumerate(parts, start=1):
            with within(f"geometry {j}"):
                items = list(_geometry_items(part, props, name, nested=True))
            yield from items
    elif kind in GEOJSON_NOT_ZONES:
        raise Bad(f"a {kind} is not an airspace zone (expected a Polygon, a MultiPolygon, or a"
                   f" Point with a numeric 'radius' property in metres)")
    else:
        raise Bad(f"unknown GeoJSON type {shown(kind)} (expected a FeatureCollection,"
                   f" Feature, Polygon, MultiPolygon, Point or GeometryCollection)")


def lonlat_position(position: Any) -> LatLon:
    """(lat, lon) of a [lon, lat] or [lon, lat, alt] position (the altitude is ignored)."""
    if not (isinstance(position, list) and len(position) in (2, 3)):
        raise Bad(f"must be [longitude, latitude] or [longitude, latitude, altitude], got"
                   f" {shown(position)}")
    lon, lat = number(position[0], "longitude"), number(position[1], "latitude")
    if len(position) == 3:
        number(position[2], "altitude")
    return latlon(lat, lon, GEOJSON_ORDER)


def _plain_positions(positions: list[Any]) -> list[LatLon] | None:
    """(lat, lon) of positions that are all [lon, lat] pairs of plain finite numbers in
    range, as lonlat_position gives them; None when one is not (lonlat_position then names
    it). One pass over Python floats instead of a checked call per position: 100 000
    positions in 0.2 instead of 1.0 CPU s."""
    if not all(type(p) is list and len(p) == 2 and type(p[0]) in _PLAIN
               and type(p[1]) in _PLAIN for p in positions):
        return None
    try:
        lon, lat = (list(map(float, axis)) for axis in zip(*positions, strict=True))
    except OverflowError:
        return None
    if not (all(-180.0 <= v <= 180.0 for v in lon) and all(-90.0 <= v <= 90.0 for v in lat)):
        return None  # also NaN and infinities, which no comparison holds
    return list(zip(lat, lon, strict=True))


#: The JSON number types a position's fast path takes (not bool, a subclass of int).
_PLAIN = (float, int)


def polygon_rings(coordinates: Any, what: str = "Polygon", field: str = "Polygon coordinates"
                  ) -> tuple[Ring, tuple[Ring, ...]]:
    """The exterior ring and holes of GeoJSON Polygon coordinates ([lon, lat] positions), as
    GeoJSON and ED-269 (whose horizontal projections are GeoJSON geometries) both give them;
    ``what`` and ``field`` name the polygon and its coordinates in messages."""
    rings = array(coordinates, field)
    if not rings:
        raise Bad(f"{what} has no rings")
    total = sum(len(r) for r in rings if isinstance(r, list))
    if total > MAX_ZONE_VERTICES:
        raise Bad(f"Polygon has {total} vertices, over the limit of {MAX_ZONE_VERTICES} a zone")
    parsed = []
    for k, positions in enumerate(rings):
        ring_name = "exterior ring" if k == 0 else f"hole {k}"
        points = _plain_positions(array(positions, ring_name))
        if points is None:  # some position needs its own check and message
            points = []
            for m, position in enumerate(positions, start=1):
                with within(f"{ring_name}: position {m}"):
                    points.append(lonlat_position(position))
        parsed.append(ring(points, ring_name))
    return parsed[0], tuple(parsed[1:])


def _geojson_polygon(coordinates: Any, props: dict[str, Any], name: str) -> GeoZone:
    """A zone from Polygon coordinates (exterior ring, then holes) and floor / top properties."""
    exterior, holes = polygon_rings(coordinates)
    floor, top = band(props.get("floor"), props.get("top"))
    return GeoZone(exterior, holes, name, floor, top)


def _geojson_circle(coordinates: Any, props: dict[str, Any], name: str) -> GeoCircle:
    """A no-fly circle from a Point with a radius (m) and optional factor property."""
    if props.get("radius") is None:
        raise Bad("a Point is a no-fly circle only with a numeric 'radius' property (metres,"
                   " > 0), and this one has none")
    if props.get("floor") is not None or props.get("top") is not None:
        raise Bad("floor and top apply to polygons only (a circle is a no-fly cylinder of"
                   " unlimited height)")
    with within("position"):
        center = lonlat_position(coordinates)
    return GeoCircle(center, radius(props["radius"]), factor(props.get("factor")), name)
