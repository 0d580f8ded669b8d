"""Geofences and mission options in the export, through the real command line: the .plan's
geoFence (every zone, round threat and the area polygon, read back by MAVSDK), the zones and
the area in GeoJSON and KML, --no-fence, --vehicle, --firmware, --speed, --altitude-mode
terrain, and the bad values of each flag."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import assert_user_error, mavsdk_import, run_main

from uavplan.airspace.zones import oriented
from uavplan.export import ExportOptions, Route, export_route
from uavplan.export.fence import fence_crossings, keyhole, route_fence
from uavplan.model.scenario import Zone
from uavplan.model.scenario_file import load_scenario
from uavplan.terrain.wgs84 import geodetic_to_local

pytest.importorskip("rasterio")
pytestmark = pytest.mark.e2e

KML = {"k": "http://www.opengis.net/kml/2.2"}
#: Fence vertices and centres are written to 1e-7 degrees, as every position in the file:
#: at most 0.5e-7° of latitude (5.6 mm) and of longitude (4.5 mm at 36.6° N) off, ≤ 7.2 mm.
FENCE_PRECISION_M = 0.008
#: MAV_CMD_NAV_FENCE_*: polygon vertex inclusion / exclusion, circle inclusion / exclusion.
VERTEX_IN, VERTEX_OUT, CIRCLE_IN, CIRCLE_OUT = 5001, 5002, 5003, 5004


@pytest.fixture(scope="module")
def scn() -> Any:
    """The built-in jacksboro-airspace scenario as drawn (what the fence holds; the planning
    zones are grown by its default zone margin of 5 m)."""
    return load_scenario("jacksboro-airspace").as_drawn()


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    """`uavplan plan jacksboro-airspace --out DIR --export plan,geojson,kml`, out of the box."""
    out = tmp_path_factory.mktemp("jba")
    proc = run_main("plan", "jacksboro-airspace", "--out", out, "--export", "plan,geojson,kml")
    return out, proc


def export(plan_dir: Path, out: Path, *args: str, formats: str = "plan") -> dict[str, Any]:
    """`uavplan export` of the plan into out with these flags; the .plan read back."""
    proc = run_main("export", plan_dir / "plan.json", "--format", formats, "--out", out, *args)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "mission.plan").read_text()) if "plan" in formats else {}


def to_local(latlon: Any, origin: tuple[float, float]) -> np.ndarray:
    """[[lat, lon], …] → (V, 2) local metres."""
    a = np.asarray(latlon, dtype=float)
    x, y, _ = geodetic_to_local(a[:, 0], a[:, 1], 0.0, origin)
    return np.column_stack([x, y])


def test_plan_exports_jacksboro_airspace_out_of_the_box(planned: tuple[Path, Any]) -> None:
    out, proc = planned
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in out.iterdir()} >= {"mission.plan", "path.geojson", "path.kml"}
    assert "exported" in proc.stdout
    # the path flies under or over the airport approach (500-650 m AMSL): its full-height
    # fence polygon is crossed, and the command says so
    assert "WARNING: the path passes under or over Airport approach" in proc.stderr


def test_plan_fence_holds_every_zone_threat_and_the_area(planned: tuple[Path, Any],
                                                         scn: Any) -> None:
    doc = json.loads((planned[0] / "mission.plan").read_text())
    fence = doc["geoFence"]
    assert set(fence) == {"circles", "polygons", "version"} and fence["version"] == 2
    polygons, circles = fence["polygons"], fence["circles"]
    assert len(scn.zones) == 3 and len(scn.threats) == 3 and scn.area_polygon is not None
    assert [p["inclusion"] for p in polygons] == [False, False, False, True]
    assert len(circles) == 3 and all(c["inclusion"] is False for c in circles)
    for p in polygons:
        assert set(p) == {"inclusion", "polygon", "version"} and p["version"] == 1
        assert p["polygon"][0] != p["polygon"][-1]  # QGC's polygons are not closed
    rings = [z.polygon for z in scn.zones] + [scn.area_polygon]
    for p, ring in zip(polygons, rings, strict=True):
        got = to_local(p["polygon"], scn.origin)
        assert got.shape == (len(ring), 2)
        assert np.abs(got - np.asarray(ring)).max() < FENCE_PRECISION_M
    for c, threat in zip(circles, scn.threats, strict=True):
        assert set(c) == {"circle", "inclusion", "version"} and c["version"] == 1
        assert set(c["circle"]) == {"center", "radius"}
        assert c["circle"]["radius"] == threat.radius
        centre = to_local([c["circle"]["center"]], scn.origin)[0]
        assert np.abs(centre - np.asarray(threat.center[:2])).max() < FENCE_PRECISION_M


def test_no_fence_leaves_it_empty(planned: tuple[Path, Any], tmp_path: Path) -> None:
    fenced = export(planned[0], tmp_path / "a")
    bare = export(planned[0], tmp_path / "b", "--no-fence")
    assert bare["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert fenced["geoFence"]["polygons"] and fenced["geoFence"]["circles"]
    assert bare["mission"] == fenced["mission"]


def mavsdk_fences(plan_file: Path) -> list[tuple[int, int]]:
    """The fences MAVSDK's mission_raw importer reads from a .plan, as (command, vertices or
    radius): its geofence_items hold one item per polygon vertex (param 1: the polygon's vertex
    count) and one per circle (param 1: the radius), joined back here into fences."""
    pytest.importorskip("mavsdk")
    items = [[f["command"], f["param1"]] for f in mavsdk_import(plan_file)["fence"]]
    fences, k = [], 0
    while k < len(items):
        command, param = items[k][0], items[k][1]
        size = int(param) if command in (VERTEX_IN, VERTEX_OUT) else 1
        assert all(it[0] == command for it in items[k:k + size])
        fences.append((command, int(param)))
        k += size
    return fences


def test_mavsdk_sees_every_fence_of_jacksboro_airspace(planned: tuple[Path, Any],
                                                       scn: Any) -> None:
    fences = mavsdk_fences(planned[0] / "mission.plan")
    assert len(fences) == len(scn.zones) + len(scn.threats) + 1 == 7
    assert fences == ([(VERTEX_OUT, len(z.polygon)) for z in scn.zones]
                      + [(VERTEX_IN, len(scn.area_polygon))]
                      + [(CIRCLE_OUT, int(t.radius)) for t in scn.threats])


def test_mavsdk_sees_every_threat_of_paper_2d(tmp_path: Path) -> None:
    proc = run_main("plan", "paper-2d", "--out", tmp_path, "--export", "plan", "--origin",
                    "45.5,7.1", "--home-altitude", "300", "--population", "30",
                    "--iterations", "10")
    assert proc.returncode == 0, proc.stderr
    scn = load_scenario("paper-2d")
    assert scn.zones == () and scn.area_polygon is None
    fences = mavsdk_fences(tmp_path / "mission.plan")
    assert len(fences) == len(scn.threats) == 10
    assert fences == [(CIRCLE_OUT, int(t.radius)) for t in scn.threats]


def test_geojson_has_the_zones_and_the_flight_area(planned: tuple[Path, Any], scn: Any) -> None:
    import geojson
    from shapely.geometry import Polygon, shape

    text = (planned[0] / "path.geojson").read_text()
    assert geojson.loads(text).is_valid
    feats = json.loads(text)["features"]
    assert [f["properties"]["kind"] for f in feats] == (
        ["path"] + ["threat"] * 3 + ["no-fly zone"] * 3 + ["flight area"])
    zones = [f for f in feats if f["properties"]["kind"] == "no-fly zone"]
    for f, z in zip(zones, scn.zones, strict=True):
        assert {k: f["properties"][k] for k in ("name", "floor", "top")} == {
            "name": z.name, "floor": z.floor, "top": z.top}
        ring = np.asarray(f["geometry"]["coordinates"][0])
        assert shape(f["geometry"]).is_valid and np.array_equal(ring[0], ring[-1])
        local = to_local(ring[:-1, ::-1], scn.origin)
        assert Polygon(local).exterior.is_ccw  # RFC 7946: exteriors counter-clockwise
        assert np.abs(local - np.asarray(z.polygon)).max() < FENCE_PRECISION_M
    assert zones[0]["properties"]["floor"] == 500.0 and zones[0]["properties"]["top"] == 650.0
    area = np.asarray(feats[-1]["geometry"]["coordinates"][0])
    assert np.abs(to_local(area[:-1, ::-1], scn.origin) - np.asarray(scn.area_polygon)).max() < (
        FENCE_PRECISION_M)


def test_kml_has_the_zones_and_the_flight_area(planned: tuple[Path, Any], scn: Any) -> None:
    doc = ET.parse(planned[0] / "path.kml").getroot()
    marks = doc.findall(".//k:Placemark", KML)
    data = [{d.get("name"): d.findtext("k:value", "", KML)
             for d in pm.findall("k:ExtendedData/k:Data", KML)} for pm in marks]
    zones = [(pm, d) for pm, d in zip(marks, data, strict=True) if d.get("kind") == "no-fly zone"]
    assert [pm.findtext("k:name", None, KML) for pm, _ in zones] == [z.name for z in scn.zones]
    assert zones[0][1]["floor"] == "500.0" and zones[0][1]["top"] == "650.0"
    assert zones[1][1]["floor"] == "" and zones[1][1]["top"] == ""
    for (pm, _), z in zip(zones, scn.zones, strict=True):
        text = pm.findtext("k:Polygon/k:outerBoundaryIs/k:LinearRing/k:coordinates", None, KML)
        lonlat = np.array([[float(v) for v in c.split(",")] for c in text.split()])
        local = to_local(lonlat[:-1, ::-1], scn.origin)
        assert np.abs(local - np.asarray(z.polygon)).max() < FENCE_PRECISION_M
    assert sum(d.get("kind") == "flight area" for d in data) == 1


HOLED = Zone(oriented([(0, 0), (400, 0), (400, 300), (0, 300)]),
             (oriented([(50, 50), (150, 50), (150, 250), (50, 250)], ccw=False),
              oriented([(250, 50), (350, 50), (350, 250), (250, 250)], ccw=False)),
             "holed", 100.0, 200.0)


def _even_odd(ring: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The even-odd (crossing-number) inside test autopilots use, of points q (K, 2)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    x, y = q[:, None, 0], q[:, None, 1]
    spans = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross_x = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (np.sum(spans & (x < cross_x), axis=1) % 2) == 1


def test_a_zone_with_holes_is_one_keyhole_fence_polygon_with_its_holes_open() -> None:
    from shapely.geometry import Point, Polygon

    ring = keyhole(HOLED.polygon, HOLED.holes)
    assert len(ring) == 4 + 2 * (4 + 2)  # each hole and its two bridge ends
    truth = Polygon(HOLED.polygon, HOLED.holes)
    q = np.random.default_rng(3).uniform([-20, -20], [420, 320], size=(20_000, 2))
    far = np.array([truth.boundary.distance(Point(p)) > 1e-6 for p in q])
    want = np.array([truth.contains(Point(p)) for p in q])
    assert np.array_equal(_even_odd(ring, q)[far], want[far])
    shoelace = 0.5 * np.sum(ring[:, 0] * np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1)
                            * ring[:, 1])
    assert shoelace == pytest.approx(truth.area)


def test_holes_reach_geojson_kml_and_the_fence(tmp_path: Path) -> None:
    """A zone with holes: GeoJSON and KML keep the holes; the .plan has one keyhole polygon;
    a path inside a hole crosses no fence; one over the zone (and a sphere) at 250 m is named as
    flying over them, one through them at 150 m (a violation, not a pass) is not."""
    from shapely.geometry import shape

    in_hole = np.array([[80.0, 100.0, 150.0], [100.0, 150.0, 150.0], [120.0, 200.0, 150.0]])
    route = Route(in_hole, (36.6, -84.2), 100.0, zones=(HOLED,))
    files = export_route(tmp_path, route, ExportOptions(formats="plan,geojson,kml", fence=True))
    zone = json.loads(files["geojson"].read_text())["features"][1]
    poly = shape(zone["geometry"])
    assert len(poly.interiors) == 2 and poly.is_valid and not poly.interiors[0].is_ccw
    kml = ET.parse(files["kml"]).getroot()
    assert len(kml.findall(".//k:Polygon/k:innerBoundaryIs", KML)) == 2
    fence = json.loads(files["plan"].read_text())["geoFence"]
    assert len(fence["polygons"]) == 1 and len(fence["polygons"][0]["polygon"]) == 16
    assert fence_crossings(route, route_fence(route)) == ()
    threats = (((200.0, 150.0, 150.0), 30.0), ((100.0, 150.0), 10.0))  # a sphere, a cylinder
    over = Route(np.array([[-50.0, 150.0, 250.0], [450.0, 150.0, 250.0]]), (36.6, -84.2),
                 100.0, threats=threats, zones=(HOLED,))
    assert fence_crossings(over, route_fence(over)) == ("holed", "threat 1")
    through = Route(over.points - [0.0, 0.0, 100.0], (36.6, -84.2), 100.0, threats=threats,
                    zones=(HOLED,))  # at 150 m: into the zone and the sphere, not under or over
    assert fence_crossings(through, route_fence(through)) == ()


def test_vehicle_shapes_takeoff_and_landing(planned: tuple[Path, Any], scn: Any,
                                            tmp_path: Path) -> None:
    default = export(planned[0], tmp_path / "fw", formats="plan,waypoints")["mission"]
    assert scn.constraints.min_turn_radius > 0 and default["vehicleType"] == 1  # fixed-wing
    items = default["items"]
    assert items[0]["command"] == 22 and items[0]["params"][0] == 15.0  # take-off pitch
    assert [it["command"] for it in items[-3:]] == [189, 16, 21]  # land start, entry, land
    assert items[-3]["frame"] == 2 and "Altitude" not in items[-3]
    land = items[-1]
    x, y = to_local([land["params"][4:6]], scn.origin)[0]
    assert land["frame"] == 0 and land["Altitude"] == pytest.approx(
        float(scn.ground.height(np.array(x), np.array(y))), abs=0.02)  # touchdown on the DEM
    entry = items[-2]  # on the glide line: 5° down to touchdown (the export: 13.2°)
    ex, ey = to_local([entry["params"][4:6]], scn.origin)[0]
    drop = entry["Altitude"] - land["Altitude"]
    assert math.degrees(math.atan2(drop, math.hypot(ex - x, ey - y))) == pytest.approx(
        scn.glide_slope_deg, abs=0.01)
    rows = (tmp_path / "fw" / "mission.waypoints").read_text().splitlines()
    assert [r.split("\t")[3] for r in rows[-3:]] == ["189", "16", "21"]
    multi = export(planned[0], tmp_path / "mc", "--vehicle", "multirotor")["mission"]
    assert multi["vehicleType"] == 2
    commands = [it["command"] for it in multi["items"]]
    assert commands == [22] + [16] * (len(commands) - 2) + [21]
    assert multi["items"][0]["params"][0] == 0.0
    assert (multi["items"][-1]["frame"], multi["items"][-1]["Altitude"]) == (3, 0.0)


def test_firmware_sets_the_firmware_type(planned: tuple[Path, Any], tmp_path: Path) -> None:
    assert export(planned[0], tmp_path / "px4")["mission"]["firmwareType"] == 12
    ardupilot = export(planned[0], tmp_path / "ap", "--firmware", "ardupilot")["mission"]
    assert ardupilot["firmwareType"] == 3


def test_speed_sets_the_cruise_speed_and_commands_it(planned: tuple[Path, Any], scn: Any,
                                                     tmp_path: Path) -> None:
    default = export(planned[0], tmp_path / "d")["mission"]
    assert default["cruiseSpeed"] == default["hoverSpeed"] == scn.speed == 18.0
    assert 178 not in [it["command"] for it in default["items"]]
    fast = export(planned[0], tmp_path / "f", "--speed", "22.5")["mission"]
    assert fast["cruiseSpeed"] == fast["hoverSpeed"] == 22.5
    change = fast["items"][1]
    assert (change["command"], change["frame"]) == (178, 2) and "Altitude" not in change
    assert change["params"][:4] == [0.0, 22.5, -1.0, 0.0]  # airspeed (fixed-wing), no throttle
    multi = export(planned[0], tmp_path / "m", "--speed", "9", "--vehicle", "multirotor")
    assert multi["mission"]["items"][1]["params"][:2] == [1.0, 9.0]  # ground speed


def test_terrain_altitudes_are_heights_above_the_dem(planned: tuple[Path, Any], scn: Any,
                                                     tmp_path: Path) -> None:
    amsl = export(planned[0], tmp_path / "a", "--vehicle", "multirotor")
    terrain = export(planned[0], tmp_path / "t", "--vehicle", "multirotor", "--altitude-mode",
                     "terrain", formats="plan,waypoints")
    assert terrain["mission"]["globalPlanAltitudeMode"] == 4
    assert terrain["uavplan"]["altitude_mode"] == "terrain"
    flown = terrain["mission"]["items"][:-1]  # the LAND item lands at 0 above home
    assert {(it["frame"], it["AltitudeMode"]) for it in flown} == {(10, 4)}
    z = np.array([it["Altitude"] for it in amsl["mission"]["items"][:-1]])
    xy = to_local([it["params"][4:6] for it in flown], scn.origin)
    dem = scn.ground.height(xy[:, 0], xy[:, 1])
    got = np.array([it["Altitude"] for it in flown])
    np.testing.assert_allclose(got, z - dem, atol=0.02)  # lat/lon read back to ~1 cm
    assert np.all(got >= scn.constraints.min_clearance - 0.05)
    rows = [r.split("\t") for r in (tmp_path / "t" / "mission.waypoints").read_text()
            .splitlines()[2:-1]]
    assert {r[2] for r in rows} == {"10"}


@pytest.mark.parametrize("args, flag", [
    (["--vehicle", "helicopter"], "--vehicle"),
    (["--firmware", "betaflight"], "--firmware"),
    (["--speed", "0"], "--speed"),
    (["--speed", "-3"], "--speed"),
    (["--speed", "nan"], "--speed"),
    (["--speed", "1e9"], "--speed"),
    (["--altitude-mode", "ellipsoid"], "--altitude-mode"),
])
def test_bad_export_flags_exit_2_naming_the_flag(planned: tuple[Path, Any], tmp_path: Path,
                                                 args: list[str], flag: str) -> None:
    proc = run_main("export", planned[0] / "plan.json", "--format", "plan", "--out", tmp_path,
                    *args)
    assert_user_error(proc, flag)
    assert not (tmp_path / "mission.plan").exists()


def test_terrain_altitudes_need_a_terrain(tmp_path: Path) -> None:
    proc = run_main("plan", "paper-2d", "--out", tmp_path, "--export", "plan", "--origin",
                    "45,7", "--altitude-mode", "terrain", "--iterations", "1")
    assert_user_error(proc, "--altitude-mode", "terrain", "paper-2d is 2D")
    assert not (tmp_path / "plan.json").exists()  # refused before any work


@pytest.mark.parametrize("args, flag", [
    (["--vehicle", "multirotor"], "--vehicle"),
    (["--firmware", "ardupilot"], "--firmware"),
    (["--speed", "12"], "--speed"),
    (["--no-fence"], "--no-fence"),
])
def test_export_flags_need_export_on_plan(tmp_path: Path, args: list[str], flag: str) -> None:
    assert_user_error(run_main("plan", "paper-2d", *args, cwd=tmp_path), flag, "only with --export")
