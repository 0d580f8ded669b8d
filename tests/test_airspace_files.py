"""Airspace files (GeoJSON, KML, QGroundControl .plan) read into typed WGS84 zones: every rule
of the formats, every error naming the file and the feature, a round trip, and the shipped
jacksboro-airspace files."""

from __future__ import annotations

import json
import math
import os
import tempfile
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod
from shapely.geometry import LineString, Point, Polygon

import uavplan
from uavplan import load_scenario
from uavplan.airspace import geojson as geojson_reader
from uavplan.airspace import kml as kml_reader
from uavplan.airspace import reader_base as airspace_files
from uavplan.airspace.readers import (
    CIRCLE_VERTICES,
    Airspace,
    GeoCircle,
    GeoZone,
    read_airspace,
)
from uavplan.errors import UserError
from uavplan.terrain.wgs84 import geodetic_to_local, local_to_geodetic

LatLon = tuple[float, float]
SQUARE = [[10.0, 50.0], [10.1, 50.0], [10.1, 50.1], [10.0, 50.1], [10.0, 50.0]]  # [lon, lat]
SQUARE_LATLON = ((50.0, 10.0), (50.0, 10.1), (50.1, 10.1), (50.1, 10.0))
HOLE = [[10.02, 50.02], [10.04, 50.02], [10.04, 50.04], [10.02, 50.02]]


def write(folder: Path, name: str, content: Any) -> Path:
    """A file in folder: JSON for a dict or list, else the text as given."""
    path = folder / name
    path.write_text(content if isinstance(content, str) else json.dumps(content),
                    encoding="utf-8")
    return path


def feature(geometry: Any, **properties: Any) -> dict[str, Any]:
    """A GeoJSON Feature."""
    return {"type": "Feature", "properties": properties, "geometry": geometry}


def polygon(*rings: list[list[float]]) -> dict[str, Any]:
    """A GeoJSON Polygon."""
    return {"type": "Polygon", "coordinates": list(rings)}


def collection(*features: dict[str, Any]) -> dict[str, Any]:
    """A GeoJSON FeatureCollection."""
    return {"type": "FeatureCollection", "features": list(features)}


def error(path: Path) -> str:
    """The message of the UserError reading path raises."""
    with pytest.raises(UserError) as caught:
        read_airspace(path)
    return str(caught.value)


# --- GeoJSON ----------------------------------------------------------------------------------

def test_feature_collection_swaps_to_lat_lon_and_reads_name_floor_top(tmp_path: Path) -> None:
    path = write(tmp_path, "zones.geojson", collection(
        feature(polygon(SQUARE), name="Airport", floor=400, top=650.5),
        feature(polygon(SQUARE))))
    air = read_airspace(path)
    assert isinstance(air, Airspace) and air.source == str(path)
    assert air.zones == (GeoZone(SQUARE_LATLON, (), "Airport", 400.0, 650.5),
                         GeoZone(SQUARE_LATLON, (), "feature 2", None, None))
    assert air.circles == () and air.inclusion is None


def test_single_feature_bare_geometry_and_geometry_collection(tmp_path: Path) -> None:
    one = read_airspace(write(tmp_path, "one.geojson", feature(polygon(SQUARE), name="A")))
    assert [z.name for z in one.zones] == ["A"]
    bare = read_airspace(write(tmp_path, "bare.json", polygon(SQUARE)))
    assert bare.zones[0].exterior == SQUARE_LATLON and bare.zones[0].name == "geometry"
    both = read_airspace(write(tmp_path, "gc.geojson", {
        "type": "GeometryCollection", "geometries": [polygon(SQUARE), polygon(HOLE)]}))
    assert len(both.zones) == 2 and both.zones[1].exterior[0] == (50.02, 10.02)


def test_multipolygon_with_hole_and_ignored_altitude(tmp_path: Path) -> None:
    with_alt = [[lon, lat, 123.0] for lon, lat in SQUARE]
    multi = {"type": "MultiPolygon", "coordinates": [[with_alt, HOLE], [HOLE]]}
    air = read_airspace(write(tmp_path, "m.geojson", collection(feature(multi, name="M", top=90))))
    first, second = air.zones
    assert first.exterior == SQUARE_LATLON
    assert first.holes == (((50.02, 10.02), (50.02, 10.04), (50.04, 10.04)),)
    assert second.holes == () and second.exterior == first.holes[0]
    assert (first.name, first.floor, first.top) == ("M", None, 90.0) == (second.name, None, 90.0)


def test_point_with_radius_is_a_circle_with_factor(tmp_path: Path) -> None:
    air = read_airspace(write(tmp_path, "c.geojson", collection(
        feature({"type": "Point", "coordinates": [-84.2, 36.6]}, name="Tower", radius=250,
                factor=3.5),
        feature({"type": "Point", "coordinates": [-84.1, 36.5, 300]}, radius=100.5),
        feature(polygon(SQUARE)))))
    assert air.circles == (GeoCircle((36.6, -84.2), 250.0, 3.5, "Tower"),
                           GeoCircle((36.5, -84.1), 100.5, 0.0, "feature 2"))
    assert len(air.zones) == 1


def test_repeated_vertices_and_closing_vertex_are_dropped(tmp_path: Path) -> None:
    ring = [[10.0, 50.0], [10.0, 50.0], [10.1, 50.0], [10.1, 50.1], [10.1, 50.1], [10.0, 50.0]]
    air = read_airspace(write(tmp_path, "r.geojson", polygon(ring)))
    assert air.zones[0].exterior == ((50.0, 10.0), (50.0, 10.1), (50.1, 10.1))
    unclosed = read_airspace(write(tmp_path, "u.geojson", polygon(SQUARE[:-1])))
    assert unclosed.zones[0].exterior == SQUARE_LATLON


def test_names_are_put_on_one_line(tmp_path: Path) -> None:
    air = read_airspace(write(tmp_path, "n.geojson", feature(polygon(SQUARE),
                                                              name="  Restricted\n\tarea  ")))
    assert air.zones[0].name == "Restricted area"


BAD_POINT = {"type": "Point", "coordinates": [10.0, 50.0]}
OK = feature(polygon(SQUARE))


@pytest.mark.parametrize("content, expected", [
    (collection(OK, OK, feature(polygon([[10, 50], [11, 50], [10, 50]]))),
     "feature 3: exterior ring has 2 distinct vertices (needs >= 3)"),
    (collection(feature(polygon(SQUARE, [[10.02, 50.02], [10.03, 50.03], [10.02, 50.02]]),
                        name="Z")),
     "feature 1 'Z': hole 1 has 2 distinct vertices (needs >= 3)"),
    (collection(OK, feature(polygon([[10, 50], [10, 95], [11, 50], [10, 50]]))),
     "feature 2: exterior ring: position 2: latitude 95 is outside [-90, 90] (GeoJSON"
     " positions are [longitude, latitude])"),
    (collection(feature(polygon([[10, 50], [181, 50], [11, 51], [10, 50]]))),
     "feature 1: exterior ring: position 2: longitude 181 is outside [-180, 180]"),
    ('{"type": "Polygon", "coordinates": [[[10, 50], [NaN, 50], [11, 51], [10, 50]]]}',
     "geometry: exterior ring: position 2: longitude must be finite, got nan"),
    ('{"type": "Polygon", "coordinates": [[[10, 50], [11, 1e400], [11, 51], [10, 50]]]}',
     "geometry: exterior ring: position 2: latitude must be finite, got inf"),
    (polygon([[10, 50], [10 ** 400, 50], [11, 51]]),
     "position 2: longitude must be a finite number, got an integer of 1329 bits"),
    (polygon([[10, 50], ["11", 50], [11, 51]]),
     "position 2: longitude must be a number, got the string '11'"),
    (polygon([[10, 50], [11, True], [11, 51]]), "latitude must be a number, got true"),
    (polygon([[10, 50], [11], [11, 51]]),
     "position 2: must be [longitude, latitude] or [longitude, latitude, altitude], got an"
     " array of 1 items"),
    (polygon([[10, 50], [11, 50, "high"], [11, 51]]), "altitude must be a number"),
    (collection(OK, feature(BAD_POINT, radius=0)), "feature 2: radius must be > 0 m, got 0"),
    (collection(feature(BAD_POINT, name="T", radius=-5)), "feature 1 'T': radius must be > 0 m"),
    (collection(feature(BAD_POINT, radius=2e6)), "radius must be <= 1e+06 m (the limit)"),
    (collection(feature(BAD_POINT, radius="big")), "radius must be a number"),
    (collection(feature(BAD_POINT, name="Pin")),
     "feature 1 'Pin': a Point is a no-fly circle only with a numeric 'radius' property"),
    (collection(feature(BAD_POINT, radius=5, factor=-1)), "factor must be in [0, 1e+12], got -1"),
    (collection(feature(BAD_POINT, radius=5, top=100)), "floor and top apply to polygons only"),
    (collection(feature(polygon(SQUARE), floor=650, top=400)),
     "feature 1: floor 650 m must be below top 400 m"),
    (collection(feature(polygon(SQUARE), floor=400, top=400)), "floor 400 m must be below top"),
    (collection(feature(polygon(SQUARE), floor="low")), "floor must be a number"),
    (collection(OK, feature({"type": "LineString", "coordinates": [[10, 50], [11, 51]]})),
     "feature 2: a LineString is not an airspace zone (expected a Polygon, a MultiPolygon, or a"
     " Point with a numeric 'radius' property in metres)"),
    (collection(feature({"type": "MultiPoint", "coordinates": [[10, 50]]})),
     "a MultiPoint is not an airspace zone"),
    (collection(OK, feature(None)), "feature 2: has no geometry (null or missing)"),
    (collection({"type": "Feature", "properties": [1], "geometry": polygon(SQUARE)}),
     "feature 1: properties must be an object or null"),
    (collection(feature(polygon(SQUARE), name=7)), "feature 1: name must be a string, got 7"),
    (collection(feature(polygon(SQUARE), name="x" * 201)), "name has 201 characters"),
    (collection(feature(polygon(SQUARE), name="a\x00b")), "name must not contain control"),
    (collection(OK, {"type": "Feechur"}), "feature 2: must be a GeoJSON Feature, got type"),
    (collection(OK, 5), "feature 2: must be a GeoJSON Feature object, got 5"),
    ({"type": "GeometryCollection", "geometries": [
        polygon(SQUARE), {"type": "GeometryCollection", "geometries": []}]},
     "geometry: geometry 2: a GeometryCollection inside a GeometryCollection is not read"),
    ({"type": "Topology"}, "geometry: unknown GeoJSON type the string 'Topology'"),
    ({"type": "MultiPolygon", "coordinates": [[SQUARE], [[[10, 50], [10, 50]]]]},
     "geometry: polygon 2: exterior ring has 1 distinct vertices"),
    ({"type": "MultiPolygon", "coordinates": []}, "MultiPolygon has no polygons"),
    ({"type": "Polygon", "coordinates": []}, "Polygon has no rings"),
    ({"type": "Polygon", "coordinates": "here"}, "Polygon coordinates must be an array"),
    ({"type": "FeatureCollection", "features": {}}, "FeatureCollection: features must be an"
                                                    " array, got an object"),
    (collection(), "no airspace in the file (no no-fly zone, circle or inclusion area)"),
    ([1, 2], "not a GeoJSON object (a FeatureCollection, Feature or geometry): the file holds"
             " an array of 2 items"),
    ('{"type": "Polygon", "coordinates": [[', "malformed JSON: Expecting value: line 1"),
    ("[" * 100_000 + "]" * 100_000, "malformed JSON: nested too deeply"),
    ('{"type": "Feature", "properties": {"radius": 5}, "geometry": {"type": "Point",'
     ' "coordinates": [' + "1" * 5000 + ", 45]}}",
     "longitude must be finite, got inf"),  # not Python's set_int_max_str_digits() advice
    ({**collection(OK), "crs": {"type": "name", "properties": {"name": "EPSG:3857"}}},
     "crs: the string 'EPSG:3857' is not WGS84 longitude, latitude"),
])
def test_geojson_errors_name_file_and_feature(tmp_path: Path, content: Any, expected: str
                                              ) -> None:
    path = write(tmp_path, "zones.geojson", content)
    message = error(path)
    assert message.startswith(f"{path}: ")
    assert expected in message
    assert "\n" not in message


def test_legacy_crs84_is_accepted(tmp_path: Path) -> None:
    doc = {**collection(OK), "crs": {"type": "name", "properties": {
        "name": "urn:ogc:def:crs:OGC:1.3:CRS84"}}}
    assert read_airspace(write(tmp_path, "z.geojson", doc)).zones[0].exterior == SQUARE_LATLON


def test_counts_and_sizes_are_capped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(airspace_files, "MAX_ZONES", 3)
    path = write(tmp_path, "many.geojson", collection(*[OK] * 4))
    assert "feature 4: more than 3 zones and circles in one file" in error(path)
    monkeypatch.setattr(geojson_reader, "MAX_ZONE_VERTICES", 4)
    path = write(tmp_path, "big.geojson", polygon(SQUARE, HOLE))
    assert "geometry: Polygon has 9 vertices, over the limit of 4 a zone" in error(path)
    monkeypatch.setattr(airspace_files, "MAX_AIRSPACE_BYTES", 100)
    path = write(tmp_path, "huge.geojson", collection(*[OK] * 3))
    assert f"{path}: GeoJSON file of {path.stat().st_size} bytes is over the limit of 100" \
        in error(path)


def test_files_that_are_not_regular_or_readable(tmp_path: Path) -> None:
    folder = tmp_path / "dir.geojson"
    folder.mkdir()
    assert "is a folder" in error(folder)
    fifo = tmp_path / "pipe.kml"
    os.mkfifo(fifo)
    assert "not a regular file" in error(fifo)
    assert f"{tmp_path / 'missing.plan'}: cannot read QGroundControl plan" in \
        error(tmp_path / "missing.plan")
    binary = tmp_path / "latin.geojson"
    binary.write_bytes(b'{"name": "\xe9"}')
    assert "is not UTF-8 text" in error(binary)


@pytest.mark.parametrize("name, hint", [("zones.shp", "'.shp'"), ("zones", "(no extension)")])
def test_unknown_extension_names_file_and_accepted_ones(tmp_path: Path, name: str, hint: str
                                                        ) -> None:
    message = error(write(tmp_path, name, "{}"))
    assert message.startswith(str(tmp_path / name))
    assert hint in message and ".geojson, .json, .kml, .kmz, .plan, .txt, .air" in message


# --- KML --------------------------------------------------------------------------------------

KML_NS = 'xmlns="http://www.opengis.net/kml/2.2"'


def kml(body: str, namespace: str = KML_NS) -> str:
    """A KML document around placemarks."""
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<kml {namespace}><Document>'
            f'<Folder>{body}</Folder></Document></kml>\n')


def kml_ring(ring: list[list[float]], tag: str = "outerBoundaryIs") -> str:
    """A boundary element of 'lon,lat,alt' tuples."""
    text = "\n  ".join(f"{lon!r},{lat!r},0" for lon, lat in ring)
    return f"<{tag}><LinearRing><coordinates>\n  {text}\n</coordinates></LinearRing></{tag}>"


def placemark(name: str, geometry: str) -> str:
    """A named Placemark."""
    return f"<Placemark><name>{name}</name>{geometry}</Placemark>"


PIN = placemark("pin", "<Point><coordinates>10.05,50.05,0</coordinates></Point>")
TRACK = placemark("track", "<LineString><coordinates>10,50 11,51</coordinates></LineString>")


@pytest.mark.parametrize("namespace", [KML_NS, "", 'xmlns="http://earth.google.com/kml/2.1"'])
def test_kml_polygons_with_and_without_namespace(tmp_path: Path, namespace: str) -> None:
    body = (PIN + placemark("Park", f"<Polygon>{kml_ring(SQUARE)}"
                                    f"{kml_ring(HOLE, 'innerBoundaryIs')}</Polygon>") + TRACK)
    air = read_airspace(write(tmp_path, "zones.kml", kml(body, namespace)))
    (zone,) = air.zones
    assert zone == GeoZone(SQUARE_LATLON, (((50.02, 10.02), (50.02, 10.04), (50.04, 10.04)),),
                           "Park")
    assert air.circles == () and air.inclusion is None


def test_kml_multigeometry_gives_one_zone_per_polygon(tmp_path: Path) -> None:
    multi = (f"<MultiGeometry><Polygon>{kml_ring(SQUARE)}</Polygon>"
             f"<Point><coordinates>1,2</coordinates></Point>"
             f"<Polygon>{kml_ring(HOLE)}</Polygon></MultiGeometry>")
    air = read_airspace(write(tmp_path, "m.kml", kml(placemark("Two", multi) +
                                                     placemark("", f"<Polygon>{kml_ring(SQUARE)}"
                                                                   "</Polygon>"))))
    assert [z.name for z in air.zones] == ["Two", "Two", "placemark 2"]
    assert air.zones[1].exterior == ((50.02, 10.02), (50.02, 10.04), (50.04, 10.04))


LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE kml [<!ENTITY a "aaaaaaaaaa">'
          + "".join(f'<!ENTITY {chr(98 + k)} "{("&" + chr(97 + k) + ";") * 10}">'
                    for k in range(9))
          + ']>\n<kml><Placemark><name>&j;</name></Placemark></kml>\n')


@pytest.mark.parametrize("content, expected", [
    (LAUGHS, "has a DOCTYPE declaration"),
    ('<?xml version="1.0"?><!DOCTYPE kml SYSTEM "file:///etc/passwd"><kml/>',
     "has a DOCTYPE declaration"),
    (kml(PIN + TRACK + PIN), "no Polygon placemark (a KML airspace is its polygons; placemarks"
                             " found: 2 Point, 1 LineString)"),
    (kml(""), "placemarks found: none"),
    (kml(PIN + placemark("Bad", "<Polygon>" + kml_ring([[10, 50], [11, 50], [10, 50]])
                         + "</Polygon>")),
     "placemark 2 'Bad': outer boundary has 2 distinct vertices (needs >= 3)"),
    (kml(placemark("C", "<Polygon><outerBoundaryIs><LinearRing><coordinates>10,50 11;50 11,51"
                        "</coordinates></LinearRing></outerBoundaryIs></Polygon>")),
     "placemark 1 'C': outer boundary: coordinate 2: expected longitude,latitude[,altitude],"
     " got '11;50'"),
    (kml(placemark("C", "<Polygon><outerBoundaryIs><LinearRing><coordinates>10,50 11,x 11,51"
                        "</coordinates></LinearRing></outerBoundaryIs></Polygon>")),
     "coordinate 2: not a number in '11,x'"),
    (kml(placemark("C", "<Polygon><outerBoundaryIs><LinearRing><coordinates>10,50 nan,50 11,51"
                        "</coordinates></LinearRing></outerBoundaryIs></Polygon>")),
     "coordinate 2: values must be finite"),
    (kml(placemark("C", "<Polygon>" + kml_ring([[10, 50], [10, 91], [11, 50]]) + "</Polygon>")),
     "coordinate 2: latitude 91 is outside [-90, 90] (KML coordinates are"
     " longitude,latitude[,altitude])"),
    (kml(placemark("H", "<Polygon>" + kml_ring(SQUARE)
                   + kml_ring([[10, 50], [10, 50]], "innerBoundaryIs") + "</Polygon>")),
     "placemark 1 'H': inner boundary 1 has 1 distinct vertices"),
    (kml(placemark("E", "<Polygon></Polygon>")),
     "placemark 1 'E': a Polygon needs one outerBoundaryIs LinearRing, this one has 0"),
    (kml(placemark("E", "<Polygon><outerBoundaryIs><LinearRing/></outerBoundaryIs></Polygon>")),
     "outer boundary: a LinearRing needs one <coordinates>, this one has 0"),
    (kml(PIN + placemark("M", f"<MultiGeometry><Polygon>{kml_ring(SQUARE)}</Polygon><Polygon>"
                              f"{kml_ring(SQUARE[:2])}</Polygon></MultiGeometry>")),
     "placemark 2 'M': polygon 2: outer boundary has 2 distinct vertices"),
    ("<kml><Placemark>", "malformed XML: no element found: line 1"),
    ('<?xml version="1.0"?><gpx><trk/></gpx>', "not a KML document: the root element is <gpx>"),
])
def test_kml_errors_name_file_and_placemark(tmp_path: Path, content: str, expected: str) -> None:
    path = write(tmp_path, "zones.kml", content)
    message = error(path)
    assert message.startswith(f"{path}: ") and expected in message


def test_kml_vertex_cap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(kml_reader, "MAX_ZONE_VERTICES", 4)
    path = write(tmp_path, "z.kml", kml(placemark("Big", f"<Polygon>{kml_ring(SQUARE)}</Polygon>")))
    assert "placemark 1 'Big': outer boundary has over 4 vertices" in error(path)


# --- QGroundControl .plan ---------------------------------------------------------------------

def plan(polygons: Sequence[Any] = (), circles: Sequence[Any] = (), **fence: Any) -> dict[str, Any]:
    """A QGroundControl plan with this geofence."""
    return {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "geoFence": {"polygons": list(polygons), "circles": list(circles), "version": 2,
                         **fence},
            "mission": {"items": [], "plannedHomePosition": [36.6, -84.2, 300], "version": 2},
            "rallyPoints": {"points": [], "version": 2}}


def fence_polygon(inclusion: bool, ring: list[list[float]], version: int = 1) -> dict[str, Any]:
    """A geofence polygon ([lat, lon] vertices)."""
    return {"inclusion": inclusion, "polygon": ring, "version": version}


def fence_circle(inclusion: bool, center: list[float], radius: float, **more: Any
                 ) -> dict[str, Any]:
    """A geofence circle."""
    return {"circle": {"center": center, "radius": radius}, "inclusion": inclusion,
            "version": 1, **more}


PLAN_RING = [[36.60, -84.20], [36.60, -84.19], [36.61, -84.19]]
BIG_RING = [[36.5, -84.3], [36.5, -84.1], [36.7, -84.1], [36.7, -84.3]]


def test_plan_exclusions_and_inclusion_polygon(tmp_path: Path) -> None:
    doc = plan([fence_polygon(False, PLAN_RING), fence_polygon(True, BIG_RING),
                fence_polygon(False, [[36.62, -84.2], [36.62, -84.19], [36.63, -84.19]], 2)],
               [fence_circle(False, [36.65, -84.25], 300)])
    air = read_airspace(write(tmp_path, "fence.plan", doc))
    assert air.zones == (GeoZone(tuple(map(tuple, PLAN_RING)), (), "geoFence polygon 1"),
                         GeoZone(((36.62, -84.2), (36.62, -84.19), (36.63, -84.19)), (),
                                 "geoFence polygon 3"))
    assert air.inclusion == tuple(map(tuple, BIG_RING))
    assert air.circles == (GeoCircle((36.65, -84.25), 300.0, 0.0, "geoFence circle 1"),)


@pytest.mark.parametrize("center, radius", [((36.6, -84.2), 1500.0), ((-45.0, 179.99), 800.0),
                                            ((0.0, 0.0), 12_000.0)])
def test_plan_inclusion_circle_is_a_64_gon_on_the_circle(tmp_path: Path, center: tuple[float,
                                                                                         float],
                                                         radius: float) -> None:
    doc = plan([fence_polygon(False, PLAN_RING)],
               [fence_circle(True, list(center), radius), fence_circle(False, [36.65, -84.25], 1)])
    air = read_airspace(write(tmp_path, "fence.plan", doc))
    ring = np.array(air.inclusion)
    assert ring.shape == (CIRCLE_VERTICES, 2) and len(air.circles) == 1
    n = len(ring)
    _, _, distance = Geod(ellps="WGS84").inv(np.full(n, center[1]), np.full(n, center[0]),
                                             ring[:, 1], ring[:, 0])
    assert np.abs(distance / radius - 1).max() < 1e-6
    x, y, _ = geodetic_to_local(ring[:, 0], ring[:, 1], 0.0, center)
    assert np.abs(np.hypot(x, y) / radius - 1).max() < 1e-9
    bearings = np.unwrap(np.arctan2(x, y))  # clockwise from north, evenly spaced
    assert bearings[0] == pytest.approx(0, abs=1e-9)
    np.testing.assert_allclose(np.diff(bearings), 2 * np.pi / CIRCLE_VERTICES, atol=1e-9)


@pytest.mark.parametrize("content, expected", [
    (plan([fence_polygon(False, [[36.62, -84.2], [36.62, -84.19], [36.63, -84.19, 0]])]),
     "geoFence polygon 1: vertex 3: must be [latitude, longitude] (two numbers, as QGroundControl"
     " reads a fence coordinate), got an array of 3 items"),
    ({**plan(), "geoFence": {"polygons": [], "version": 2}},
     "geoFence: has no 'circles' array (QGroundControl requires both polygons and circles"),
    (plan([], [fence_circle(True, [36.6, -84.2], 100, homeCentered=True, version=2)]),
     "geoFence circle 1: is centred on the vehicle's home at flight time (homeCentered)"),
    (plan([fence_polygon(False, PLAN_RING), fence_polygon(False, [[36.6, -84.2], [95, -84.2],
                                                                 [36.7, -84.1]])]),
     "geoFence polygon 2: vertex 2: latitude 95 is outside [-90, 90] (.plan positions are"
     " [latitude, longitude])"),
    (plan([fence_polygon(False, PLAN_RING[:2])]),
     "geoFence polygon 1: ring has 2 distinct vertices (needs >= 3)"),
    (plan([], [fence_circle(False, [36.6, -84.2], -10)]),
     "geoFence circle 1: radius must be > 0 m, got -10"),
    (plan([], [fence_circle(False, [36.6, -84.2], 0)]), "geoFence circle 1: radius must be > 0"),
    (plan([], [fence_circle(False, [36.6, 200], 10)]),
     "geoFence circle 1: center: longitude 200 is outside [-180, 180]"),
    (plan([], [fence_circle(False, [36.6], 10)]),
     "geoFence circle 1: center: must be [latitude, longitude] (two numbers"),
    (plan([], [fence_circle(True, [90, 0], 10)]),
     "geoFence circle 1: an inclusion circle cannot be centred on a pole"),
    (plan([], [{"circle": [36.6, -84.2], "inclusion": False, "version": 1}]),
     "geoFence circle 1: circle must be an object with center and radius"),
    (plan([{"inclusion": "yes", "polygon": PLAN_RING, "version": 1}]),
     "geoFence polygon 1: inclusion must be true or false, got the string 'yes'"),
    (plan([fence_polygon(False, PLAN_RING, version=7)]),
     "geoFence polygon 1: polygon version 7 is not one uavplan reads (expected 1 or 2)"),
    (plan([], [{**fence_circle(False, [36.6, -84.2], 5), "version": 4}]),
     "circle version 4 is not one uavplan reads (expected 1 or 2 or 3)"),
    (plan([{"inclusion": False, "version": 1}]), "geoFence polygon 1: polygon must be an array"),
    (plan([3]), "geoFence polygon 1: must be an object, got 3"),
    ({**plan(), "geoFence": {"polygons": [], "circles": [], "version": 3}},
     "geoFence: geoFence version 3 is not one uavplan reads (expected 2)"),
    ({**plan(), "version": 2}, "plan: plan version 2 is not one uavplan reads (expected 1)"),
    ({**plan(), "geoFence": []},
     "geoFence: must be an object with polygons and circles, got an array of 0 items"),
    ({**plan(), "fileType": "GeoFence"}, 'not a QGroundControl plan (its fileType must be "Plan")'),
    ("{", "malformed JSON"),
])
def test_plan_errors_name_file_and_fence_item(tmp_path: Path, content: Any, expected: str
                                              ) -> None:
    path = write(tmp_path, "fence.plan", content)
    message = error(path)
    assert message.startswith(f"{path}: ") and expected in message


def test_plan_with_only_an_inclusion_area_is_read(tmp_path: Path) -> None:
    air = read_airspace(write(tmp_path, "keep-in.plan", plan([fence_polygon(True, BIG_RING)])))
    assert air.zones == () and air.circles == () and air.inclusion == tuple(map(tuple, BIG_RING))


# --- round trip -------------------------------------------------------------------------------

coordinate = st.tuples(st.floats(-90, 90), st.floats(-180, 180))
ring_strategy = st.lists(coordinate, min_size=3, max_size=12, unique=True)
zone_strategy = st.tuples(ring_strategy, st.lists(ring_strategy, max_size=2),
                          st.text(st.characters(categories=("L", "N", "P", "S"),
                                                max_codepoint=0xFFFF), min_size=1, max_size=30),
                          st.one_of(st.none(), st.floats(-1e4, 1e4)))


@settings(max_examples=60, deadline=None)
@given(zones=st.lists(zone_strategy, min_size=1, max_size=4), closed=st.booleans())
def test_random_polygons_written_as_geojson_and_kml_read_back_equal(
        zones: list[tuple[list[LatLon], list[list[LatLon]], str, float | None]],
        closed: bool) -> None:
    """Exact floats survive both formats (repr in, float out), with or without a closing
    vertex; floor and top survive GeoJSON."""
    def lonlat(ring: list[LatLon]) -> list[list[float]]:
        out = [[lon, lat] for lat, lon in ring]
        return out + out[:1] if closed else out

    expected = tuple(GeoZone(tuple(ext), tuple(tuple(h) for h in holes), name, floor,
                             None if floor is None else floor + 1.0)
                     for ext, holes, name, floor in zones)
    features = [feature(polygon(lonlat(ext), *map(lonlat, holes)), name=name, floor=floor,
                        top=None if floor is None else floor + 1.0)
                for ext, holes, name, floor in zones]
    body = "".join(
        placemark(name.replace("&", "&amp;").replace("<", "&lt;"),
                  "<Polygon>" + kml_ring(lonlat(ext))
                  + "".join(kml_ring(lonlat(h), "innerBoundaryIs") for h in holes) + "</Polygon>")
        for ext, holes, name, _ in zones)
    with tempfile.TemporaryDirectory() as folder:
        air = read_airspace(write(Path(folder), "z.geojson", collection(*features)))
        assert air.zones == expected
        air = read_airspace(write(Path(folder), "z.kml", kml(body)))
        assert air.zones == tuple(GeoZone(z.exterior, z.holes, z.name) for z in expected)



# --- the shipped jacksboro-airspace files -----------------------------------------------------

SCENARIOS = Path(uavplan.__file__).parent / "scenarios"
ORIGIN = (36.58958, -84.24583)
START, GOAL = (6000.0, -4000.0), (-3000.0, 9000.0)
AREA = ((-8000.0, 10000.0), (-7000.0, 12000.0))


def local(points: tuple[LatLon, ...]) -> np.ndarray:
    """Local (x, y) metres about jacksboro's origin of (lat, lon) points."""
    lat, lon = np.array(points).T
    x, y, _ = geodetic_to_local(lat, lon, 0.0, ORIGIN)
    return np.c_[x, y]


def local_to_geodetic_point(xy: tuple[float, float]) -> tuple[float, float]:
    """(lat, lon) to 7 decimals of a local point about jacksboro's origin."""
    lat, lon, _ = local_to_geodetic(np.array([xy[0]]), np.array([xy[1]]), 0.0, ORIGIN)
    return round(float(lat[0]), 7), round(float(lon[0]), 7)


def test_shipped_jacksboro_airspace_files() -> None:
    zones = read_airspace(SCENARIOS / "jacksboro-airspace.geojson")
    fence = read_airspace(SCENARIOS / "jacksboro-airspace.plan")
    assert len(zones.zones) == 3 and zones.circles == () and zones.inclusion is None
    assert all(z.name and not z.name.startswith("feature") for z in zones.zones)
    assert all(z.holes == () for z in zones.zones)
    shapes = [Polygon(local(z.exterior)) for z in zones.zones]
    assert all(s.is_valid for s in shapes)
    assert sum(s.area < s.convex_hull.area - 1e3 for s in shapes) == 1  # one concave
    banded = [(z, s) for z, s in zip(zones.zones, shapes, strict=True)
              if z.floor is not None and z.top is not None]
    assert len(banded) == 1
    [(zone, band)] = banded
    jacksboro = load_scenario("jacksboro")  # a path may pass under it (with clearance) or over
    left, bottom, right, top = band.bounds
    grid = np.mgrid[left:right:60j, bottom:top:60j].reshape(2, -1).T
    inside = grid[[band.contains(Point(p)) for p in grid]]
    ground = jacksboro.ground.height(inside[:, 0], inside[:, 1])
    assert ground.max() + jacksboro.constraints.min_clearance < zone.floor
    assert zone.top < jacksboro.constraints.ceiling
    assert len(fence.zones) == 0 and fence.inclusion is None and len(fence.circles) == 1
    (circle,) = fence.circles
    centre = Point(local((circle.center,))[0])
    disk = centre.buffer(circle.radius, 256)
    (xmin, xmax), (ymin, ymax) = AREA
    box = Polygon([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)])
    line = LineString([START, GOAL])
    for shape in [*shapes, disk]:
        assert box.contains(shape)
        assert not shape.intersects(Point(START).buffer(1)) and not shape.intersects(
            Point(GOAL).buffer(1))
    assert sum(s.intersects(line) for s in shapes) >= 2
    threats = [Point(3000, 1500).buffer(1000), Point(-1000, 5500).buffer(700)]
    assert not any(s.intersects(t) for s in [*shapes, disk] for t in threats)
    assert all(not a.intersects(b) for i, a in enumerate([*shapes, disk])
               for b in [*shapes, disk][i + 1:])


def test_shipped_plan_is_a_qgroundcontrol_plan() -> None:
    doc = json.loads((SCENARIOS / "jacksboro-airspace.plan").read_text(encoding="utf-8"))
    assert (doc["fileType"], doc["version"], doc["groundStation"]) == ("Plan", 1, "QGroundControl")
    assert doc["mission"]["items"] == [] and doc["rallyPoints"]["points"] == []
    assert doc["geoFence"]["polygons"] == [] and doc["geoFence"]["version"] == 2
    assert doc["mission"]["plannedHomePosition"] == [*map(float, local_to_geodetic_point(START)),
                                                      520]


def test_draft_scenario_matches_jacksboro() -> None:
    """The draft jacksboro-airspace.toml (geographic schema) is jacksboro in degrees."""
    draft = tomllib.loads((SCENARIOS / "jacksboro-airspace.toml").read_text(encoding="utf-8"))
    assert draft["coordinates"] == "wgs84" and draft["vehicle"] == {"speed": 18}
    assert all((SCENARIOS / name).is_file() for name in draft["zones"])
    jacksboro = tomllib.loads((SCENARIOS / "jacksboro.toml").read_text(encoding="utf-8"))
    for key in ("start", "goal"):
        lat, lon, alt = draft[key]
        x, y, _ = geodetic_to_local(lat, lon, 0.0, ORIGIN)
        assert math.dist((float(x), float(y)), jacksboro[key][:2]) < 0.02  # 7 decimals
        # the draft's degrees were rounded in the orthographic frame of old; the azimuthal
        # equidistant one moves them by < 1.6 cm, one unit of the 7th decimal at most
        assert np.allclose([lat, lon], local_to_geodetic_point(jacksboro[key][:2]), rtol=0,
                           atol=1.01e-7)
        assert alt == jacksboro[key][2]
    for threat, original in zip(draft["threat"], jacksboro["threat"], strict=True):
        x, y, _ = geodetic_to_local(*threat["center"], 0.0, ORIGIN)
        assert math.dist((float(x), float(y)), original["center"]) < 0.02
        assert (threat["radius"], threat["factor"]) == (original["radius"], original["factor"])
    assert draft["constraints"] == jacksboro["constraints"]
    assert draft["terrain"] == jacksboro["terrain"]
    (lat_min, lat_max), (lon_min, lon_max) = draft["area"]
    t = np.linspace(0, 1, 2001)
    (xmin, xmax), (ymin, ymax) = AREA
    xs = np.r_[xmin + (xmax - xmin) * t, np.full_like(t, xmax), xmin + (xmax - xmin) * t,
               np.full_like(t, xmin)]
    ys = np.r_[np.full_like(t, ymin), ymin + (ymax - ymin) * t, np.full_like(t, ymax),
               ymin + (ymax - ymin) * t]
    lat, lon, _ = local_to_geodetic(xs, ys, 0.0, ORIGIN)
    assert lat_min <= lat.min() and lat.max() <= lat_max
    assert lon_min <= lon.min() and lon.max() <= lon_max
    assert lat.min() - lat_min < 2e-5 and lat_max - lat.max() < 2e-5
