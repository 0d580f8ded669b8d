"""Mission export: QGC .plan (schema + MAVSDK importer), QGC WPL 110 (pymavlink), GeoJSON, KML."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers import mavsdk_import

from uavplan.errors import UserError
from uavplan.export import (
    FILENAMES,
    ExportOptions,
    Route,
    export_route,
    parse_formats,
    thin_path,
    write_qgc_plan,
)
from uavplan.export.mission import mission_origin
from uavplan.export.options import FixedWingLegs
from uavplan.model.scenario_file import load_scenario
from uavplan.terrain import dem
from uavplan.terrain import wgs84 as geo

ORIGIN = (36.60, -84.25)
HOME_ALT = 380.0
POINTS = np.array([[0.0, 0.0, 400.0], [500.0, 200.0, 450.5], [1500.0, 800.0, 512.25],
                   [2200.0, 650.0, 480.0], [3000.0, 1000.0, 420.0]])
THREATS = ((1000.0, 500.0), 200.0), ((2000.0, -300.0, 450.0), 150.0)
ROUTE = Route(POINTS, ORIGIN, HOME_ALT, THREATS)
BARE = Route(POINTS, ORIGIN, HOME_ALT)  # no threats


def _expected_geo() -> tuple[np.ndarray, np.ndarray]:
    """Rounded latitude and longitude of POINTS."""
    lat, lon, _ = geo.local_to_geodetic(POINTS[:, 0], POINTS[:, 1], POINTS[:, 2], ORIGIN)
    return np.round(lat, 7), np.round(lon, 7)


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """All four formats of POINTS, relative altitudes."""
    out = tmp_path_factory.mktemp("mission")
    return export_route(out, ROUTE, ExportOptions(formats="plan,waypoints,geojson,kml"))


def _is_num(v: object) -> bool:
    """A JSON number (not a bool)."""
    return isinstance(v, int | float) and not isinstance(v, bool)


def _check_plan_schema(doc: dict, rally_count: int = 0) -> None:
    """Every key and type of QGC's documented Plan file format (SimpleItems only; a DO_* item
    without a position carries no altitude keys), its rally points as QGC's
    RallyPointController loads them (version 2, ``rally_count`` [lat, lon, alt] triples), plus our
    "uavplan" note (feasibility and the altitude frame in words, a fixed-wing's legs), which
    QGC does not read."""
    assert set(doc) == {"fileType", "geoFence", "groundStation", "mission", "rallyPoints",
                        "version", "uavplan"}
    about = doc["uavplan"]
    fixed_wing = doc["mission"]["vehicleType"] == 1
    assert set(about) - {"plan_sha256", "schedule"} == {"feasible", "status", "altitudes",
                                                        "home_amsl_m", "altitude_mode"} | (
        {"fixed_wing"} if fixed_wing else set())
    if "schedule" in about:  # the plan's times: one per route point, one per item
        schedule = about["schedule"]
        assert set(schedule) == {"departure_s", "speed_m_s", "times_s", "waits_s", "arrival_s",
                                 "item_times_s"}
        assert len(schedule["times_s"]) == len(schedule["waits_s"])
        assert len(schedule["item_times_s"]) == len(doc["mission"]["items"])
        assert schedule["arrival_s"] == schedule["times_s"][-1] == max(
            t for t in schedule["item_times_s"] if t is not None)
        assert all(w >= 0 for w in schedule["waits_s"])
        assert sorted(schedule["times_s"]) == schedule["times_s"]
    if "plan_sha256" in about:  # the plan.json the file belongs to
        assert len(about["plan_sha256"]) == 64 and int(about["plan_sha256"], 16) >= 0
    assert about["altitude_mode"] == {1: "relative", 2: "amsl"}[
        doc["mission"]["globalPlanAltitudeMode"]]
    assert about["altitudes"].startswith({"relative": "metres above home",
                                          "amsl": "metres above mean sea level"}[
        about["altitude_mode"]])
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["groundStation"] == "QGroundControl"
    fence, rally, m = doc["geoFence"], doc["rallyPoints"], doc["mission"]
    assert fence["version"] == 2 and isinstance(fence["circles"], list)
    assert isinstance(fence["polygons"], list)
    assert set(rally) == {"points", "version"} and rally["version"] == 2
    assert isinstance(rally["points"], list) and len(rally["points"]) == rally_count
    for point in rally["points"]:
        assert len(point) == 3 and all(_is_num(v) for v in point)
        assert -90 <= point[0] <= 90 and -180 <= point[1] <= 180 and point[2] > 0
    assert set(m) == {"cruiseSpeed", "firmwareType", "globalPlanAltitudeMode", "hoverSpeed",
                      "items", "plannedHomePosition", "vehicleType", "version"}
    assert m["version"] == 2
    for key in ("cruiseSpeed", "hoverSpeed"):
        assert _is_num(m[key]) and m[key] > 0
    for key in ("firmwareType", "vehicleType", "globalPlanAltitudeMode"):
        assert isinstance(m[key], int)
    home = m["plannedHomePosition"]
    assert len(home) == 3 and all(_is_num(v) for v in home)
    assert isinstance(m["items"], list) and m["items"]
    for k, it in enumerate(m["items"], start=1):
        assert isinstance(it["command"], int) and isinstance(it["frame"], int)
        if it["frame"] == 2:  # MAV_FRAME_MISSION: a DO_* item without a position
            assert set(it) == {"autoContinue", "command", "doJumpId", "frame", "params", "type"}
            assert it["type"] == "SimpleItem" and it["doJumpId"] == k
            assert len(it["params"]) == 7 and all(_is_num(v) for v in it["params"])
            continue
        assert set(it) == {"AMSLAltAboveTerrain", "Altitude", "AltitudeMode", "autoContinue",
                           "command", "doJumpId", "frame", "params", "type"}
        assert it["type"] == "SimpleItem" and it["autoContinue"] is True
        assert it["doJumpId"] == k and it["AMSLAltAboveTerrain"] is None
        assert isinstance(it["command"], int) and isinstance(it["frame"], int)
        assert len(it["params"]) == 7
        assert all(v is None or _is_num(v) for v in it["params"])
        assert it["Altitude"] == it["params"][6]
        assert (it["frame"], it["AltitudeMode"]) in {(3, 1), (0, 2), (10, 4)}
        for v in it["params"][4:6]:
            assert round(v, 7) == v
    for c in fence["circles"]:
        assert set(c) == {"circle", "inclusion", "version"} and c["inclusion"] is False
        assert len(c["circle"]["center"]) == 2 and c["circle"]["radius"] > 0


@pytest.mark.parametrize("mode, frame, qgc_mode", [("relative", 3, 1), ("amsl", 0, 2)])
def test_qgc_plan_matches_documented_schema(tmp_path: Path, mode: str, frame: int,
                                            qgc_mode: int) -> None:
    """Schema, takeoff first / waypoints / land last, altitudes in the chosen frame."""
    path = write_qgc_plan(tmp_path / "m.plan", BARE, ExportOptions(altitude_mode=mode))
    doc = json.loads(path.read_text())
    _check_plan_schema(doc)
    m = doc["mission"]
    assert m["globalPlanAltitudeMode"] == qgc_mode
    items = m["items"]
    assert [it["command"] for it in items] == [22] + [16] * (len(POINTS) - 1) + [21]
    lat, lon = _expected_geo()
    assert m["plannedHomePosition"] == [lat[0], lon[0], HOME_ALT]
    offset = HOME_ALT if mode == "relative" else 0.0
    for k, it in enumerate(items[:-1]):
        assert it["frame"] == frame and it["AltitudeMode"] == qgc_mode
        assert it["params"][4:7] == [lat[k], lon[k], pytest.approx(POINTS[k, 2] - offset)]
    assert items[-1]["params"][4:6] == [lat[-1], lon[-1]]
    assert doc["geoFence"]["circles"] == []


def test_qgc_plan_is_deterministic_and_can_fence_threats(tmp_path: Path) -> None:
    """Same input, same bytes; threats as exclusion circles on request (fence=True) only."""
    fence = ExportOptions(fence=True)
    a = write_qgc_plan(tmp_path / "a.plan", ROUTE, fence)
    b = write_qgc_plan(tmp_path / "b.plan", ROUTE, fence)
    assert a.read_bytes() == b.read_bytes()
    doc = json.loads(a.read_text())
    _check_plan_schema(doc)
    assert [c["circle"]["radius"] for c in doc["geoFence"]["circles"]] == [200.0, 150.0]
    lat, lon, _ = geo.local_to_geodetic(np.array([1000.0, 2000.0]), np.array([500.0, -300.0]),
                                        0.0, ORIGIN)
    assert [c["circle"]["center"] for c in doc["geoFence"]["circles"]] == [
        [round(float(la), 7), round(float(lo), 7)] for la, lo in zip(lat, lon, strict=True)]
    unfenced = json.loads(write_qgc_plan(tmp_path / "c.plan", ROUTE, ExportOptions()).read_text())
    _check_plan_schema(unfenced)
    assert unfenced["geoFence"]["circles"] == []  # threats alone do not fence
    assert unfenced["mission"] == doc["mission"]


def test_qgc_plan_carries_vehicle_firmware_and_speeds(tmp_path: Path) -> None:
    """The options' firmware, vehicle and speeds are QGC's MAV_AUTOPILOT / MAV_TYPE codes."""
    options = ExportOptions(firmware="ardupilot", vehicle="fixedwing", cruise_speed=22.5,
                            hover_speed=3.0)
    with pytest.raises(UserError, match="fixed-wing mission needs its checked take-off"):
        write_qgc_plan(tmp_path / "m.plan", BARE, options)  # no legs: nothing checked them
    flying = replace(BARE, legs=FixedWingLegs(1, 3, 15.0, 5.0, 90.0))
    m = json.loads(write_qgc_plan(tmp_path / "m.plan", flying, options).read_text())["mission"]
    assert (m["firmwareType"], m["vehicleType"], m["cruiseSpeed"], m["hoverSpeed"]) == (
        3, 1, 22.5, 3.0)
    assert [it["command"] for it in m["items"]] == [22, 16, 189, 16, 21]
    default = json.loads(write_qgc_plan(tmp_path / "d.plan", BARE,
                                        ExportOptions()).read_text())["mission"]
    assert (default["firmwareType"], default["vehicleType"]) == (12, 2)  # PX4 multirotor


@pytest.mark.parametrize("mode", ["relative", "amsl"])
def test_qgc_plan_imports_in_mavsdk(tmp_path: Path, mode: str) -> None:
    """MAVSDK's mission_raw QGC importer (a GCS and an autopilot over loopback UDP) reads it."""
    pytest.importorskip("mavsdk")
    path = write_qgc_plan(tmp_path / "m.plan", ROUTE, ExportOptions(altitude_mode=mode,
                                                                     fence=True))
    got = mavsdk_import(path)
    items = got["mission"]
    assert [i["command"] for i in items] == [22, 16, 16, 16, 16, 21]
    assert [i["seq"] for i in items] == list(range(6))
    assert all(i["autocontinue"] == 1 for i in items) and items[0]["current"] == 1
    lat, lon = _expected_geo()
    frame, offset = (3, HOME_ALT) if mode == "relative" else (0, 0.0)
    for k, it in enumerate(items[:-1]):
        assert it["frame"] == frame
        assert (it["x"], it["y"]) == (round(lat[k] * 1e7), round(lon[k] * 1e7))
        assert it["z"] == pytest.approx(POINTS[k, 2] - offset, abs=1e-3)
    assert [(f["command"], f["param1"]) for f in got["fence"]] == [(5004, 200.0), (5004, 150.0)]


def test_waypoints_file_loads_in_pymavlink(files: dict[str, Path]) -> None:
    """QGC WPL 110 read back by pymavlink's MAVWPLoader: every item's fields match."""
    from pymavlink import mavwp

    text = files["waypoints"].read_text()
    assert text.splitlines()[0] == "QGC WPL 110"
    assert all(len(line.split("\t")) == 12 for line in text.splitlines()[1:])
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(files["waypoints"]))
    assert n == len(POINTS) + 2  # home, takeoff, M − 1 waypoints, land
    lat, lon = _expected_geo()
    home = loader.wp(0)
    assert (home.seq, home.current, home.frame, home.command) == (0, 1, 0, 16)
    assert (home.x, home.y, home.z) == (pytest.approx(lat[0], abs=1e-7),
                                        pytest.approx(lon[0], abs=1e-7), HOME_ALT)
    want = [22] + [16] * (len(POINTS) - 1) + [21]
    for k in range(1, n):
        w = loader.wp(k)
        assert (w.seq, w.current, w.autocontinue, w.command) == (k, 0, 1, want[k - 1])
        assert w.frame == 3
        j = min(k - 1, len(POINTS) - 1)
        assert w.x == pytest.approx(lat[j], abs=1e-7) and w.y == pytest.approx(lon[j], abs=1e-7)
        alt = 0.0 if w.command == 21 else POINTS[j, 2] - HOME_ALT
        assert w.z == pytest.approx(alt, abs=1e-6)


def test_geojson_is_valid_rfc7946(files: dict[str, Path]) -> None:
    """Valid per the geojson package and shapely; [lon, lat, alt] order; CCW closed threats."""
    import geojson
    from shapely.geometry import LinearRing, Point, Polygon, shape

    text = files["geojson"].read_text()
    obj = geojson.loads(text)
    assert obj.is_valid and obj["type"] == "FeatureCollection"
    feats = obj["features"]
    assert [f["properties"]["kind"] for f in feats] == ["path", "threat", "threat"]
    line = shape(feats[0]["geometry"])
    assert line.geom_type == "LineString" and line.has_z and line.is_valid
    lat, lon = _expected_geo()
    raw = json.loads(text)  # the geojson package rounds to 6 decimals when it loads
    coords = np.array(raw["features"][0]["geometry"]["coordinates"])
    assert np.array_equal(coords[:, 0], lon) and np.array_equal(coords[:, 1], lat)
    assert np.allclose(coords[:, 2], POINTS[:, 2])
    for k, (f, (centre, radius)) in enumerate(zip(feats[1:], THREATS, strict=True), start=1):
        poly = shape(f["geometry"])
        assert isinstance(poly, Polygon) and poly.is_valid
        ring = raw["features"][k]["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1] and LinearRing(ring).is_ccw
        clat, clon, _ = geo.local_to_geodetic(centre[0], centre[1], 0.0, ORIGIN)
        assert poly.contains(Point(float(clon), float(clat)))
        # back in metres the polygon's area is the circle's (inscribed 72-gon: −0.13 %)
        r = np.array(ring)
        x, y, _ = geo.geodetic_to_local(r[:, 1], r[:, 0], 0.0, ORIGIN)
        assert Polygon(np.column_stack([x, y])).area == pytest.approx(np.pi * radius**2,
                                                                      rel=3e-3)


def test_kml_is_valid_kml22(files: dict[str, Path]) -> None:
    """Well-formed XML in the KML 2.2 namespace; absolute LineString lon,lat,alt; polygons."""
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.parse(files["kml"]).getroot()
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    line = root.find("k:Document/k:Placemark/k:LineString", ns)
    assert line.find("k:altitudeMode", ns).text == "absolute"
    coords = np.array([[float(v) for v in c.split(",")]
                       for c in line.find("k:coordinates", ns).text.split()])
    lat, lon = _expected_geo()
    assert np.array_equal(coords[:, 0], lon) and np.array_equal(coords[:, 1], lat)
    assert np.allclose(coords[:, 2], POINTS[:, 2])
    rings = root.findall(".//k:Polygon/k:outerBoundaryIs/k:LinearRing/k:coordinates", ns)
    assert len(rings) == len(THREATS)
    for r in rings:
        pts = r.text.split()
        assert pts[0] == pts[-1] and len(pts) == 73


def test_export_writes_only_the_chosen_formats(tmp_path: Path) -> None:
    """A subset writes exactly those files under their fixed names."""
    written = export_route(tmp_path / "out", BARE, ExportOptions(formats=["kml", "plan"]))
    assert written == {"plan": tmp_path / "out" / "mission.plan",
                       "kml": tmp_path / "out" / "path.kml"}
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["mission.plan", "path.kml"]
    assert set(FILENAMES.values()) == {"mission.plan", "mission.waypoints", "path.geojson",
                                       "path.kml", "intent.json"}
    assert list(written) == ["plan", "kml"]  # canonical order, whatever order was asked
    assert parse_formats(" KML, plan,plan ") == ("plan", "kml")


def test_export_is_deterministic(tmp_path: Path) -> None:
    """Two exports of the same path are byte-identical in every format (intent.json needs the
    points' times and the departure)."""
    timed = replace(ROUTE, times=np.arange(len(ROUTE.points)) * 60.0, departure=1.8e9)
    a = export_route(tmp_path / "a", timed, ExportOptions(formats=FILENAMES, fence=True))
    b = export_route(tmp_path / "b", timed, ExportOptions(formats=FILENAMES, fence=True))
    assert all(a[f].read_bytes() == b[f].read_bytes() for f in FILENAMES)


@pytest.mark.parametrize("kwargs, match", [
    ({"formats": "plan,shp"}, "unknown export format.*shp"),
    ({"formats": ""}, r"unknown export format.*\(none given\)"),
    ({"origin": (95.0, 0.0)}, "must be a WGS84 latitude"),
    ({"origin": (36.6, 181.0)}, "must be a WGS84 latitude"),
    ({"points": POINTS[:1]}, r"\(M, 3\) path"),
    ({"points": POINTS[:, :2]}, r"\(M, 3\) path"),
    ({"points": np.where(POINTS == 450.5, np.nan, POINTS)}, r"finite \(M, 3\) path"),
    ({"home_alt": float("inf")}, "home altitude"),
    ({"altitude_mode": "terrain"}, "--altitude-mode"),
    ({"firmware": "betaflight"}, "--firmware"),
    ({"tolerance": -1.0}, "--tolerance"),
])
def test_bad_export_input_is_a_user_error(tmp_path: Path, kwargs: dict, match: str) -> None:
    """Unknown formats, a bad origin, bad points or options raise UserError, write nothing."""
    route_args = {"points": POINTS, "origin": ORIGIN, "home_alt": HOME_ALT}
    option_args = {"formats": "plan,waypoints", "altitude_mode": "relative"}
    for key, value in kwargs.items():
        (route_args if key in route_args else option_args)[key] = value
    with pytest.raises(UserError, match=match):
        export_route(tmp_path / "x", Route(**route_args), ExportOptions(**option_args))
    assert not (tmp_path / "x").exists()


def test_a_scenario_without_origin_needs_one_for_export() -> None:
    """paper-2d has no WGS84 origin: export asks for one (in the scenario or --origin)."""
    scn = load_scenario("paper-2d")
    with pytest.raises(UserError, match="paper-2d: geographic export needs a WGS84 origin"):
        mission_origin(scn, ExportOptions())
    assert mission_origin(scn, ExportOptions(origin=(45.5, 7.1))) == (45.5, 7.1)
    jb = load_scenario("jacksboro")
    assert mission_origin(jb, ExportOptions()) == jb.origin


def test_terrain_following_path_over_jacksboro_exports_safely(tmp_path: Path) -> None:
    """A dense path 120 m above Jacksboro, thinned at 2 m vertical: every waypoint read back
    from the .waypoints file lies inside the DEM and at or above ground + 100 m AMSL."""
    from pymavlink import mavwp

    terrain = dem.load_matplotlib_dem("jacksboro", ORIGIN)
    s = np.linspace(0.0, 1.0, 800)
    x, y = -6000 + 11000 * s, -4000 + 7000 * s + 1500 * np.sin(3 * s)
    dense = np.column_stack([x, y, terrain.height(x, y) + 120.0])
    idx = thin_path(dense, 10.0, vertical_tolerance=2.0)
    pts = dense[idx]
    home = float(terrain.height(x[0], y[0]))
    written = export_route(tmp_path, Route(pts, ORIGIN, home),
                           ExportOptions(formats="waypoints,plan", altitude_mode="amsl"))
    loader = mavwp.MAVWPLoader()
    loader.load(str(written["waypoints"]))
    wps = [loader.wp(k) for k in range(2, loader.count() - 1)]  # the NAV_WAYPOINT items
    assert len(wps) == len(pts) - 1 and all(w.command == 16 and w.frame == 0 for w in wps)
    lat, lon, alt = (np.array([getattr(w, a) for w in wps]) for a in "xyz")
    wx, wy, _ = geo.geodetic_to_local(lat, lon, alt, ORIGIN)
    xmin, xmax, ymin, ymax = terrain.bounds
    assert np.all((wx > xmin) & (wx < xmax) & (wy > ymin) & (wy < ymax))
    assert terrain.covers(wx.min(), wx.max(), wy.min(), wy.max())
    assert np.all(alt >= terrain.height(wx, wy) + 100.0)


@pytest.mark.parametrize("mode, plan_digest, waypoints_digest", [
    ("relative", "6315500ca6d9fea61922", "a295000313c454d2561d"),
    ("amsl", "7e68c3f77c50bfb7b55e", "1ae94992af40734cdbf6")])
def test_multirotor_missions_are_unchanged_by_the_fixed_wing_legs(
        tmp_path: Path, mode: str, plan_digest: str, waypoints_digest: str) -> None:
    """The multirotor mission, fence and rally objects of the .plan and the .waypoints bytes
    are those written before fixed-wing routes got their checked legs (digests of the same route
    exported by 42a52cc, before them): a multirotor takes off straight up and lands straight
    down, as it did."""
    import hashlib

    files = export_route(tmp_path, ROUTE, ExportOptions(
        formats="plan,waypoints", altitude_mode=mode, fence=True, cruise_speed=12.0,
        hover_speed=12.0, change_speed=True))
    doc = json.loads(files["plan"].read_text())
    part = json.dumps({k: doc[k] for k in ("mission", "geoFence", "rallyPoints")},
                      sort_keys=True).encode()
    assert hashlib.sha256(part).hexdigest()[:20] == plan_digest
    assert hashlib.sha256(files["waypoints"].read_bytes()).hexdigest()[:20] == waypoints_digest


def test_plan_text_puts_each_fence_polygon_on_one_line() -> None:
    """The .plan text: the document indented by 4, each fence polygon's vertex list on one
    line, the same JSON; a plan whose text holds the line mark itself is written all
    indented (the same JSON too)."""
    from uavplan.export.qgc import plan_text

    polygons = [{"inclusion": k == 0, "polygon": [[51.0 + k, 10.0], [51.0 + k, 10.1],
                                                  [51.1 + k, 10.05]], "version": 1}
                for k in range(3)]
    doc = {"fileType": "Plan", "geoFence": {"circles": [], "polygons": polygons, "version": 2},
           "mission": {"items": [{"command": 16, "params": [0, 0, 0, None, 51.0, 10.0, 30.0]}]}}
    text = plan_text(doc)
    assert json.loads(text) == doc and text.startswith('{\n    "fileType": "Plan",')
    lines = [line.strip() for line in text.splitlines()]
    assert '"polygon": [[52.0, 10.0], [52.0, 10.1], [52.1, 10.05]],' in lines
    assert sum(line.startswith('"polygon": [[') for line in lines) == 3
    doc["mission"]["name"] = "\x01vertices-0"
    tricky = plan_text(doc)
    assert json.loads(tricky) == doc and '"polygon": [\n' in tricky
