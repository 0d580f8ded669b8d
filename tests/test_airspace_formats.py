"""The airspace formats real files use (issue 24, items 7–11): KML 3D volumes and .kmz, OpenAir,
EUROCAE ED-269, QGroundControl's lenient fences, several inclusion areas, each read from the
real public files under tests/data (tests/data/SOURCES.md) and through the command line."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_main
from pyproj import Geod
from shapely.geometry import LineString, Point, Polygon

from uavplan import load_scenario
from uavplan.airspace.openair import NAUTICAL_MILE, _altitude
from uavplan.airspace.readers import AGL, AMSL, ARC_ERROR, read_airspace
from uavplan.errors import UserError
from uavplan.terrain.wgs84 import geodetic_to_local

DATA = Path(__file__).parent / "data"
GEOD = Geod(ellps="WGS84")


def local_polygon(ring: tuple[tuple[float, float], ...], center: tuple[float, float]) -> Polygon:
    """A (lat, lon) ring in metres about a centre."""
    lat, lon = np.array(ring).T
    x, y, _ = geodetic_to_local(lat, lon, np.zeros_like(lat), center)
    return Polygon(np.column_stack([x, y]))


def local_points(points: list[tuple[float, float]], center: tuple[float, float]) -> np.ndarray:
    """(lat, lon) points in metres about a centre."""
    lat, lon = np.array(points).T
    x, y, _ = geodetic_to_local(lat, lon, np.zeros_like(lat), center)
    return np.column_stack([x, y])


def dms(text: str) -> float:
    """Degrees of 'DD:MM:SS'."""
    d, m, s = (float(v) for v in text.split(":"))
    return d + m / 60 + s / 3600


def arc_samples(center: tuple[float, float], radius: float, start: float, sweep: float,
                end_radius: float | None = None) -> list[tuple[float, float]]:
    """Points of the geodesic arc about a centre, from a bearing (degrees clockwise) through
    a sweep, every 0.05°, the radius going linearly to ``end_radius``."""
    t = np.linspace(0.0, 1.0, max(2, int(abs(sweep) / 0.05)))
    bearings = start + sweep * t
    radii = radius + ((end_radius if end_radius is not None else radius) - radius) * t
    lon, lat, _ = GEOD.fwd(np.full_like(bearings, center[1]), np.full_like(bearings, center[0]),
                           bearings, radii)
    return list(zip(lat, lon, strict=True))


def scenario(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    """A scenario file in tmp_path."""
    path = tmp_path / name
    path.write_text(body, encoding="utf-8")
    return path


# --- OpenAir ----------------------------------------------------------------------------------

def test_openair_circle_covers_the_geodesic_circle_within_the_stated_error() -> None:
    """openAIP's ED-R3 Geesthacht: DC 1.10 NM about V X=53:24:25 N 010:25:10 E."""
    (zone,) = read_airspace(DATA / "openair-openaip-circular.txt").zones
    center = (dms("53:24:25"), dms("010:25:10"))
    radius = 1.10 * NAUTICAL_MILE
    assert zone.name == "ED-R3 Geesthacht H24" and zone.kind == "R"
    assert zone.floor is None and zone.floor_reference == AGL
    assert zone.top == pytest.approx(2200 * 0.3048) and zone.top_reference == AMSL
    lat, lon = np.array(zone.exterior).T
    _, _, dist = GEOD.inv(np.full_like(lat, center[1]), np.full_like(lat, center[0]), lon, lat)
    assert dist.min() > radius and dist.max() <= radius + ARC_ERROR + 0.01
    polygon = local_polygon(zone.exterior, center)
    samples = local_points(arc_samples(center, radius, 0.0, 360.0), center)
    assert all(polygon.buffer(1e-3).contains(Point(p)) for p in samples)


@pytest.mark.parametrize("name, arcs", [
    # DA 0.25 NM 303° -> 123° and 123° -> 303°, both clockwise, about two centres
    ("openair-openaip-arc-angle-cw.txt",
     [(("45:06:41", "009:41:06"), 0.25, 303.0, 180.0), (("45:05:27", "009:39:59"), 0.25, 123.0,
                                                         180.0)]),
])
def test_openair_arcs_are_covered_and_tight(name: str, arcs: list) -> None:
    """Every point of the true arcs lies inside the polygon, and no vertex strays farther than
    ARC_ERROR from them or the file's points."""
    (zone,) = read_airspace(DATA / name).zones
    ref = (dms(arcs[0][0][0]), dms(arcs[0][0][1]))
    polygon = local_polygon(zone.exterior, ref)
    true_points = []
    for (lat, lon), radius_nm, start, sweep in arcs:
        center = (dms(lat), dms(lon))
        true_points += arc_samples(center, radius_nm * NAUTICAL_MILE, start, sweep)
    samples = local_points(true_points, ref)
    assert all(polygon.buffer(5e-3).contains(Point(p)) for p in samples)
    boundary = Polygon(samples).exterior
    dp = {(dms(a), dms(b)) for a, b in (("45:05:35", "009:39:41"), ("45:05:19", "009:40:17"))}
    vertices = local_points([v for v in zone.exterior if v not in dp], ref)  # the file's DPs
    assert max(boundary.distance(Point(v)) for v in vertices) <= ARC_ERROR + 0.05


def test_openair_db_arcs_both_directions_cover_the_zone() -> None:
    """openAIP's TMA NICE partie 3: a clockwise DB (convex) and a counter-clockwise one."""
    (zone,) = read_airspace(DATA / "openair-openaip-arc-cw-ccw.txt").zones
    assert zone.kind == "D" and zone.floor == pytest.approx(2500 * 0.3048)
    assert zone.top == pytest.approx(195 * 100 * 0.3048)
    c1, c2 = (dms("43:46:14"), dms("007:15:16")), (dms("43:39:35"), dms("007:13:28"))
    p = [(dms(a), dms(b)) for a, b in (("43:38:59", "008:01:50"), ("43:32:48", "008:24:29"),
                                       ("43:04:57", "007:58:39"), ("43:13:51", "007:46:03"))]
    polygon = local_polygon(zone.exterior, c1)
    for center, a, b, clockwise in ((c1, p[1], p[2], True), (c2, p[3], p[0], False)):
        az_a, _, r_a = GEOD.inv(center[1], center[0], a[1], a[0])
        az_b, _, r_b = GEOD.inv(center[1], center[0], b[1], b[0])
        sweep = (az_b - az_a) % 360 if clockwise else -((az_a - az_b) % 360)
        # the radius runs from one end's (96 322 m) to the other's (96 288 m), as documented
        samples = local_points(arc_samples(center, r_a, az_a, sweep, r_b), c1)
        assert all(polygon.buffer(0.05).contains(Point(s)) for s in samples)
    assert polygon.is_valid


def test_openair_latin1_national_file_reads_every_airspace() -> None:
    """DAeC's Germany file (Peter Kemme; Latin-1, CRLF): 64 airspaces of the excerpt."""
    raw = (DATA / "openair-germany-excerpt.txt").read_bytes()
    with pytest.raises(UnicodeDecodeError):
        raw.decode("utf-8")
    air = read_airspace(DATA / "openair-germany-excerpt.txt")
    assert len(air.zones) == raw.count(b"\r\nAC ") == 64
    kinds = {z.kind for z in air.zones}
    assert {"R", "CTR", "D", "C", "TMZ", "RMZ", "W", "Q"} <= kinds
    garching = next(z for z in air.zones if z.name == "ED-R1 Garching H24")
    assert garching.top == pytest.approx(3600 * 0.3048) and garching.top_reference == AMSL
    assert any(z.top_reference == AGL and z.top for z in air.zones)


def test_openair_utf8_with_bom_swiss_file() -> None:
    """The Swiss file (UTF-8 with BOM): 30 airspaces and two cable obstacles, one of them a
    line of two points at one height, skipped with a warning."""
    path = DATA / "openair-switzerland-excerpt.txt"
    air = read_airspace(path)
    assert len(air.zones) == 31 and all(z.kind for z in air.zones)
    assert air.zones[0].name.startswith("ALPNACH")
    assert air.warnings == (f"{path}: 1 airspace(s) bounding no volume skipped, the first"
                            f" airspace 32 'KABEL Hinderniss' (floor and top both 2019.91 m):"
                            f" uavplan reads areas with a height, not lines",)


def test_openair_line_of_two_points_is_skipped_with_a_warning(tmp_path: Path) -> None:
    path = tmp_path / "cable.txt"
    path.write_text("AC Q\nAN Cable\nAL 100m\nAH 120m\nDP 47:00:00 N 008:00:00 E\n"
                    "DP 47:00:01 N 008:00:00 E\n", encoding="utf-8")
    air = read_airspace(path)
    assert air.zones == () and air.warnings == (
        f"{path}: 1 airspace(s) bounding no volume skipped, the first airspace 1 'Cable' (a"
        f" boundary of 2 distinct points): uavplan reads areas with a height, not lines",)


def test_openair_latin1_name_is_decoded(tmp_path: Path) -> None:
    path = tmp_path / "club.air"
    path.write_bytes("AC R\nAN Zürich Süd\nAL GND\nAH 2000ft MSL\nV X=47:27:00 N 008:33:00 E\n"
                     "DC 1\n".encode("latin-1"))
    assert read_airspace(path).zones[0].name == "Zürich Süd"


@pytest.mark.parametrize("text, metres, reference", [
    ("GND", None, AGL), ("SFC", None, AGL), ("0", None, AGL), ("UNL", None, AMSL),
    ("UNLIMITED", None, AMSL), ("1000 ft", 304.8, AMSL), ("2500ft MSL", 762.0, AMSL),
    ("2500FT AMSL", 762.0, AMSL), ("500FT AGL", 152.4, AGL), ("100 Agl", 30.48, AGL),
    ("3000m AMSL", 3000.0, AMSL), ("100m GND", 100.0, AGL), ("FL65", 65 * 30.48, AMSL),
    ("FL 65", 65 * 30.48, AMSL), ("5000 STD", 1524.0, AMSL), ("1000ft SFC", 304.8, AGL)])
def test_openair_altitudes(text: str, metres: float | None, reference: str) -> None:
    value, ref = _altitude(text, "AL")
    assert ref == reference
    assert value == (None if metres is None else pytest.approx(metres))


@pytest.mark.parametrize("body, expected", [
    ("AC R\nAN X\nDP 95:00:00 N 008:00:00 E\n", "airspace 1 'X': line 3: latitude 95"),
    ("AC R\nAN X\nDP 47:00:00 N 008:00:00\n", "line 3: expected a coordinate"),
    ("AC R\nAN X\nAL 2000 parsecs\n", "line 3: AL reference must be MSL"),
    ("AC R\nAN X\nDC 2\n", "line 3: an arc or circle needs its centre first (V X=)"),
    ("AC R\nAN X\nAL GND\nAH 2000ft\n", "airspace 1 'X': line 1: has no boundary"),
    ("DP 47:00:00 N 008:00:00 E\n", "line 1: DP before the first AC line"),
    ("AC R\nAN X\nDY 47:00:00 N 008:00:00 E\n", "DY (an airway segment) is not read"),
    ("AC R\nAN X\nV D=x\n", "V D= must be + (clockwise) or - (counter-clockwise)"),
    ("* only comments\n", "no airspace in the file"),
    ("AC R\nAN X\nAL 3000ft MSL\nAH 2000ft MSL\nV X=47:00:00 N 008:00:00 E\nDC 1\n",
     "floor 914.4 m must be below top 609.6 m"),
])
def test_openair_errors_name_airspace_and_line(tmp_path: Path, body: str, expected: str) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(body, encoding="utf-8")
    with pytest.raises(UserError) as caught:
        read_airspace(path)
    assert str(caught.value).startswith(str(path)) and expected in str(caught.value)
    assert "\n" not in str(caught.value)


GERMANY_2D = """name = "ed-r1-garching"
coordinates = "wgs84"
start = [48.268, 11.60]
goal = [48.268, 11.76]
zones = ["{data}/openair-germany-excerpt.txt"]
{extra}
"""


def test_openair_class_filter_scenario_key_and_flag(tmp_path: Path) -> None:
    """airspace_classes keeps the listed classes; --airspace-class replaces it (info --json)."""
    body = GERMANY_2D.format(data=DATA, extra='airspace_classes = ["R"]')
    path = scenario(tmp_path, body)
    scn = load_scenario(path)
    assert scn.zones and {z.kind for z in scn.zones} == {"R"}
    proc = run_main("info", str(path), "--json", "--airspace-class", "CTR,TMZ")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    # the zones of those classes are read; those that can touch the flight area are kept
    wanted = [z for z in read_airspace(DATA / "openair-germany-excerpt.txt").zones
              if z.kind in ("CTR", "TMZ")]
    assert wanted and info["zones_read"].startswith(f"{len(wanted)} read")
    assert {z["kind"] for z in info["zones"]} <= {"CTR", "TMZ"}
    proc = run_main("info", str(path))
    assert proc.returncode == 0 and "ED-R1 Garching H24 [R]" in proc.stdout
    bad = scenario(tmp_path, GERMANY_2D.format(data=DATA, extra="airspace_classes = []"), "b.toml")
    assert_user_error(run_main("info", str(bad)), "airspace_classes",
                      "must be a non-empty array of strings")


def test_openair_plan_avoids_the_restricted_area(tmp_path: Path) -> None:
    """A 2D plan past ED-R1 Garching (a 0.8 NM circle) through the command line: feasible, and
    the flown path keeps out of the real circle."""
    body = GERMANY_2D.format(data=DATA, extra='airspace_classes = ["R"]')
    path = scenario(tmp_path, body)
    proc = run_main("plan", str(path), "--out", str(tmp_path / "out"), "--json",
                    "--iterations", "10", "--population", "20")
    assert proc.returncode == 0, proc.stderr
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    center = (dms("48:16:07"), dms("011:40:28"))
    scn = load_scenario(path)
    points = np.array(plan["flown"]["points"] if "flown" in plan else plan["path"])[:, :2]
    from uavplan.terrain.wgs84 import local_to_geodetic
    lat, lon, _ = local_to_geodetic(points[:, 0], points[:, 1], np.zeros(len(points)), scn.origin)
    dense_lat = np.concatenate([np.linspace(a, b, 200) for a, b in zip(lat, lat[1:],
                                                                         strict=False)])
    dense_lon = np.concatenate([np.linspace(a, b, 200) for a, b in zip(lon, lon[1:],
                                                                         strict=False)])
    _, _, dist = GEOD.inv(np.full_like(dense_lat, center[1]), np.full_like(dense_lat, center[0]),
                          dense_lon, dense_lat)
    assert dist.min() >= 0.80 * NAUTICAL_MILE - 0.05


# --- ED-269 -----------------------------------------------------------------------------------

def test_ed269_interuss_features_file() -> None:
    """InterUSS's geo-awareness CHE sample: 6 zones, 10 volumes, circles and polygons, AGL and
    AMSL limits in M and FT, schedules."""
    air = read_airspace(DATA / "ed269-interuss-che-1.json")
    assert len(air.zones) == 10
    montreux = air.zones[0]
    assert montreux.identifier == "Montreux Concert Area" and montreux.kind == "PROHIBITED"
    assert montreux.floor is None and montreux.top == 6259 and montreux.top_reference == AMSL
    (period,) = montreux.applicability[0].periods
    assert period.days == ("SAT", "SUN") and period.start == "17:00:00.00Z"
    assert montreux.applicability[0].start == "2022-06-15T09:00:00.00Z"
    lat, lon = np.array(montreux.exterior).T
    _, _, dist = GEOD.inv(np.full_like(lat, 6.913146), np.full_like(lat, 46.430758), lon, lat)
    assert 3000.0 < dist.min() and dist.max() <= 3000.0 + ARC_ERROR + 0.01
    gantrisch = [z for z in air.zones if z.identifier == "Gantrisch Nature Park"]
    assert [z.avoid for z in gantrisch] == [False, True]
    assert gantrisch[0].top == pytest.approx(250 * 0.3048) and gantrisch[0].top_reference == AGL
    assert air.zones[2].floor == 50.0 and air.zones[2].floor_reference == AGL


def test_ed269_interuss_uaszonelist_with_string_limits() -> None:
    (zone,) = read_airspace(DATA / "ed269-interuss-cis-sample.json").zones
    assert zone.identifier == "LSXX" and zone.kind == "REQ_AUTHORISATION" and zone.avoid
    assert zone.floor is None and zone.top is None and zone.applicability[0].permanent
    assert len(zone.exterior) == 4


ED269_2D = """name = "lausanne"
coordinates = "wgs84"
start = [46.52, 6.60]
goal = [46.56, 6.66]
zones = ["{data}/ed269-interuss-che-1.json"]
{extra}
"""


def test_ed269_authorisations_and_shown_zones(tmp_path: Path) -> None:
    path = scenario(tmp_path, ED269_2D.format(data=DATA, extra=""))
    scn = load_scenario(path)
    assert len(scn.zones) + scn.dropped_zones == 9 and [z.name for z in scn.advisory_zones] == [
        "Gantrisch Nature Park"]
    lifted = scenario(tmp_path, ED269_2D.format(  # an area over all of them: none left out
        data=DATA, extra='authorisations = ["MONTREUX Wildlife Preserve"]\n'
                         'area = [[45.8, 47.9], [5.9, 10.6]]'), "a.toml")
    scn = load_scenario(lifted)
    assert len(scn.zones) + scn.dropped_zones == 8 and len(scn.advisory_zones) == 2
    proc = run_main("info", str(lifted))
    assert proc.returncode == 0, proc.stderr
    assert "shown, not avoided" in proc.stdout and "[PROHIBITED]" in proc.stdout
    assert "applies 2022-06-15T09:00:00.00Z to 2023-06-15T09:00:00.00Z (SAT,SUN" in proc.stdout
    assert "treated as always active" in proc.stdout
    typo = scenario(tmp_path, ED269_2D.format(data=DATA, extra='authorisations = ["LSXX1"]'),
                    "t.toml")
    assert_user_error(run_main("info", str(typo)), "authorisations", "'LSXX1' is the identifier"
                      " of no avoided ED-269 zone")


def test_ed269_agl_limits_over_the_dem_hold_the_volume(tmp_path: Path) -> None:
    """An AGL zone over the Jacksboro DEM becomes the AMSL prism from the lowest ground under
    it + the lower limit to the highest + the upper limit."""
    zone = {"features": [{"identifier": "T1", "restriction": "PROHIBITED", "geometry": [{
        "uomDimensions": "FT", "lowerLimit": 100, "lowerVerticalReference": "AGL",
        "upperLimit": 400, "upperVerticalReference": "AGL", "horizontalProjection": {
            "type": "Polygon", "coordinates": [[[-84.26, 36.60], [-84.24, 36.60],
                                                [-84.24, 36.62], [-84.26, 36.62],
                                                [-84.26, 36.60]]]}}]}]}
    (tmp_path / "z.json").write_text(json.dumps(zone))
    body = (Path(__file__).parent.parent / "src/uavplan/scenarios/jacksboro.toml").read_text()
    body = body.replace('origin = [36.58958, -84.24583]',
                        'origin = [36.58958, -84.24583]\nzones = ["z.json"]')
    path = scenario(tmp_path, body)
    scn = load_scenario(path)
    (z,) = [z for z in scn.zones if z.name == "T1"]
    ring = np.array(z.polygon)
    xs = np.linspace(ring[:, 0].min(), ring[:, 0].max(), 60)
    ys = np.linspace(ring[:, 1].min(), ring[:, 1].max(), 60)
    gx, gy = np.meshgrid(xs, ys)
    ground = scn.ground.height(gx, gy)
    assert z.floor <= ground.min() + 100 * 0.3048 + 1e-6
    assert z.top >= ground.max() + 400 * 0.3048 - 1.0
    assert z.top - z.floor > 300 * 0.3048


FLAT_ED269 = {"features": [{"identifier": "T1", "restriction": "PROHIBITED", "geometry": [{
    "uomDimensions": "M", "lowerLimit": 30, "lowerVerticalReference": "AGL", "upperLimit": 120,
    "upperVerticalReference": "AGL", "horizontalProjection": {"type": "Polygon", "coordinates": [
        [[8.52, 47.39], [8.53, 47.39], [8.53, 47.41], [8.52, 47.41], [8.52, 47.39]]]}}]}]}
FLAT_3D = """coordinates = "wgs84"
start = [47.40, 8.50, 450]
goal = [47.40, 8.55, 450]
zones = ["z.json"]
{extra}
[constraints]
ceiling = 900
min_clearance = 5
"""


def test_ground_altitude_sets_the_flat_ground_of_agl_zones_and_exports(tmp_path: Path) -> None:
    """`ground_altitude = 400` in a 3D scenario over flat ground: an ED-269 zone 30-120 m AGL is
    the prism 430-520 m AMSL, the plan keeps above 405 m, and `plan --export plan,waypoints`
    writes home at 400 m AMSL and the waypoints at the path's own AMSL heights."""
    (tmp_path / "z.json").write_text(json.dumps(FLAT_ED269))
    path = scenario(tmp_path, FLAT_3D.format(extra="ground_altitude = 400"))
    (zone,) = load_scenario(path).as_drawn().zones
    assert (zone.floor, zone.top) == (430.0, 520.0)
    out = tmp_path / "out"
    proc = run_main("plan", str(path), "--out", str(out), "--export", "plan,waypoints")
    assert proc.returncode == 0, proc.stderr
    assert "home 400.00 m AMSL" in proc.stdout
    plan = json.loads((out / "plan.json").read_text())
    flown = np.array(plan["flown"]["points"])
    assert plan["flown"]["feasible"] and flown[:, 2].min() >= 405.0 - 1e-6
    mission = json.loads((out / "mission.plan").read_text())["mission"]
    assert mission["plannedHomePosition"][2] == pytest.approx(400.0)
    waypoints = [item for item in mission["items"] if item["command"] == 16]
    assert waypoints and all(item["frame"] == 0 for item in waypoints)  # MAV_FRAME_GLOBAL
    heights = np.array([item["params"][6] for item in waypoints])
    assert heights.min() >= 405.0 - 1e-3 and heights.max() <= flown[:, 2].max() + 1e-3
    lines = (out / "mission.waypoints").read_text().splitlines()
    assert float(lines[1].split("\t")[10]) == 400.0  # WPL home: item 0, AMSL
    without = scenario(tmp_path, FLAT_3D.format(extra=""), "w.toml")
    (zone,) = load_scenario(without).as_drawn().zones
    assert (zone.floor, zone.top) == (30.0, 120.0)  # the ground at 0 without the key


@pytest.mark.parametrize("extra, command, expected", [
    ("ground_altitude = 400", ("--home-altitude", "300"), "--home-altitude: s sets"
                                                          " ground_altitude"),
    ("ground_altitude = 1e5", (), "ground_altitude: must be"),
    ("ground_altitude = 'x'", (), "ground_altitude"),
    ("ground_altitude = 400\n[terrain]\nkind = 'peaks'", (), "ground_altitude: only over flat"),
])
def test_ground_altitude_refusals(tmp_path: Path, extra: str, command: tuple,
                                  expected: str) -> None:
    (tmp_path / "z.json").write_text(json.dumps(FLAT_ED269))
    body = FLAT_3D.format(extra=extra)
    if "[terrain]" in extra:
        body = body.replace("[constraints]", "[terrain.x]\n[constraints]").replace(
            "[terrain.x]\n", "")
    path = scenario(tmp_path, body)
    args = ("plan", str(path), "--out", str(tmp_path / "o"), "--export", "plan", *command) \
        if command else ("info", str(path))
    assert_user_error(run_main(*args), expected)


def test_ground_altitude_only_in_3d(tmp_path: Path) -> None:
    path = scenario(tmp_path, 'coordinates = "wgs84"\nstart = [47.4, 8.5]\ngoal = [47.4, 8.55]'
                              '\nground_altitude = 400\n')
    assert_user_error(run_main("info", str(path)), "ground_altitude: only for 3D scenarios")


@pytest.mark.parametrize("doc, expected", [
    ({"features": [{"restriction": "BANNED", "geometry": []}]}, "zone 1: restriction must be"),
    ({"features": [{"restriction": "PROHIBITED", "geometry": [{"uomDimensions": "KM"}]}]},
     "zone 1: geometry: uomDimensions must be M or FT"),
    ({"UASZoneList": [{"restriction": "PROHIBITED", "geometry": [{
        "uomDimensions": "M", "horizontalProjection": {"type": "Circle", "center": [6, 46],
                                                       "radius": -1}}]}]},
     "horizontalProjection radius must be in (0"),
    ({"features": [{"restriction": "PROHIBITED", "geometry": [{
        "uomDimensions": "M", "lowerLimit": 200, "lowerVerticalReference": "AMSL",
        "upperLimit": 100, "upperVerticalReference": "AMSL",
        "horizontalProjection": {"type": "Circle", "center": [6, 46], "radius": 10}}]}]},
     "lowerLimit 200 m must be below upperLimit 100 m"),
])
def test_ed269_errors_are_one_line(tmp_path: Path, doc: dict, expected: str) -> None:
    path = tmp_path / "z.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(UserError) as caught:
        read_airspace(path)
    assert expected in str(caught.value) and str(caught.value).startswith(str(path))


def test_geojson_feature_collection_is_not_taken_for_ed269(tmp_path: Path) -> None:
    doc = {"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {},
           "geometry": {"type": "Polygon", "coordinates": [[[6, 46], [6.1, 46], [6.1, 46.1],
                                                             [6, 46]]]}}]}
    (tmp_path / "z.json").write_text(json.dumps(doc))
    (zone,) = read_airspace(tmp_path / "z.json").zones
    assert zone.kind == "" and zone.identifier == ""


# --- KML 3D -----------------------------------------------------------------------------------

def test_kml_face_sets_become_prisms_walls_skipped() -> None:
    """InterUSS's flight-intent volumes: 13 placemarks of a floor, a ceiling and 4 walls."""
    air = read_airspace(DATA / "kml3d-interuss-conflicting-flights.kml")
    assert len(air.zones) == 13
    first = air.zones[0]
    assert first.name == "flight1_planned: volume 0"
    assert (first.floor, first.top) == (605.01, 635.0)
    assert first.floor_reference == first.top_reference == AMSL and len(first.exterior) == 4


def test_kmz_is_read_directly(tmp_path: Path) -> None:
    kmz = tmp_path / "volumes.kmz"
    with zipfile.ZipFile(kmz, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(DATA / "kml3d-interuss-conflicting-flights.kml", "doc.kml")
    assert read_airspace(kmz).zones == read_airspace(
        DATA / "kml3d-interuss-conflicting-flights.kml").zones
    (tmp_path / "bad.kmz").write_bytes(b"PK not a zip")
    with pytest.raises(UserError, match="not a readable KMZ"):
        read_airspace(tmp_path / "bad.kmz")
    empty = tmp_path / "empty.kmz"
    with zipfile.ZipFile(empty, "w") as archive:
        archive.writestr("readme.txt", "nothing")
    with pytest.raises(UserError, match="a KMZ must hold a .kml file"):
        read_airspace(empty)


EXTRUDED = """<kml xmlns="http://www.opengis.net/kml/2.2"><Document>
<Placemark><name>Tower</name><Polygon><extrude>1</extrude><altitudeMode>{mode}</altitudeMode>
<outerBoundaryIs><LinearRing><coordinates>10,50,120 10.01,50,120 10.01,50.01,130 10,50.01,120
</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></Document></kml>"""


@pytest.mark.parametrize("mode, reference", [("absolute", AMSL), ("relativeToGround", AGL)])
def test_kml_extruded_polygon_is_a_prism_from_the_ground(tmp_path: Path, mode: str,
                                                         reference: str) -> None:
    (tmp_path / "t.kml").write_text(EXTRUDED.format(mode=mode))
    (zone,) = read_airspace(tmp_path / "t.kml").zones
    assert zone.floor is None and zone.top == 130.0 and zone.top_reference == reference


GOOGLE_KML = DATA / "kml-google-samples-libkml.kml"
#: Google's KML samples (libkml's copy): extruded polygons relativeToGround (buildings, the
#: Pentagon with its courtyard a hole), one absolute, and lone faces of either mode.
GOOGLE_ZONES = [("Building 40", None, 17.0, AGL), ("Building 41", None, 17.0, AGL),
                ("Building 42", None, 25.0, AGL), ("Building 43", None, 19.0, AGL),
                ("The Pentagon", None, 100.0, AGL), ("Absolute", None, None, AMSL),
                ("Absolute Extruded", None, 1784.0, AMSL), ("Relative", None, None, AMSL),
                ("Relative Extruded", None, 100.0, AGL)]
GRAND_CANYON = """coordinates = "wgs84"
start = [36.1485, -112.3430, 1750]
goal = [36.1485, -112.3300, 1750]
zones = ["{zones}"]
ground_altitude = 1684
[constraints]
ceiling = 2000
"""


def test_kml_google_samples_extruded_polygons_are_prisms(tmp_path: Path) -> None:
    """Every polygon of Google's KML samples: extruded ones are prisms from the ground to their
    altitude (AGL for relativeToGround), lone faces zones over the whole height; `uavplan
    info` (as drawn) lists the Grand Canyon four with their tops over a ground at 1684 m, and
    reads a .kmz of the file alike."""
    air = read_airspace(GOOGLE_KML)
    assert [(z.name, z.floor, z.top, z.top_reference) for z in air.zones] == GOOGLE_ZONES
    pentagon = air.zones[4]
    assert len(pentagon.exterior) == 5 and len(pentagon.holes) == 1
    kmz = tmp_path / "samples.kmz"
    with zipfile.ZipFile(kmz, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(GOOGLE_KML, "doc.kml")
    listed = []
    for source in (GOOGLE_KML, kmz):
        path = scenario(tmp_path, GRAND_CANYON.format(zones=source))
        proc = run_main("info", str(path), "--zone-margin", "0", "--json")
        assert proc.returncode == 0, proc.stderr
        facts = json.loads(proc.stdout)
        listed.append([(z["name"], z["floor"], z["top"]) for z in facts["zones"]])
        text = run_main("info", str(path), "--zone-margin", "0").stdout
        assert "9 read, 4 relevant" in text and "Relative Extruded top 1784 m" in text
    assert listed[0] == listed[1] == [("Absolute", None, None),
                                      ("Absolute Extruded", None, 1784.0),
                                      ("Relative", None, None),
                                      ("Relative Extruded", None, 1684.0 + 100.0)]


@pytest.mark.parametrize("dim3", [True, False])
def test_plan_around_or_over_the_kml_pentagon(tmp_path: Path, dim3: bool) -> None:
    """Across the Pentagon of Google's samples (100 m AGL, its courtyard a hole): in 3D the
    flown path keeps 5 m (the zone margin) from the prism, over or around it; in 2D it goes
    round at the exact geodesic's length (courtyard free, but too small to shorten the way)."""
    alt = ", 50" if dim3 else ""
    path = scenario(tmp_path, f"""coordinates = "wgs84"
start = [38.8707, -77.0620{alt}]
goal = [38.8712, -77.0490{alt}]
zones = ["{GOOGLE_KML}"]
""" + ("[constraints]\nceiling = 300\n" if dim3 else ""))
    out = tmp_path / "out"
    proc = run_main("plan", str(path), "--out", str(out), "--export", "plan")
    assert proc.returncode == 0, proc.stderr
    plan = json.loads((out / "plan.json").read_text())
    assert plan["feasible"] and plan["flown"]["feasible"]
    center = (38.8707, -77.0620)
    ring = [(lat, lon) for lon, lat in [
        (-77.0578845766097, 38.8725325989282), (-77.054659737567, 38.872910162817),
        (-77.0531553685479, 38.8705326779439), (-77.0555262249352, 38.868757801256),
        (-77.0584405629039, 38.8699620650694)]]
    pentagon = local_polygon(tuple(ring), center)  # the courtyard left in: conservative
    for points in (plan["path"], plan["flown"]["points"]):
        pts = np.array(points)
        t = np.linspace(0.0, 1.0, 101)[:, None]
        dense = np.vstack([a + t * (b - a) for a, b in zip(pts[:-1], pts[1:], strict=True)])
        for q in dense:
            gap = pentagon.distance(Point(q[:2]))
            if dim3:
                assert math.hypot(gap, max(0.0, q[2] - 100.0)) >= 5.0 - 1e-6
            else:
                assert gap >= 5.0 - 1e-6
    if not dim3:
        facts = json.loads(run_main("info", str(path), "--json").stdout)
        assert facts["geodesic_kind"].startswith("exact")
        assert plan["flown"]["path_length"] <= 1.01 * facts["geodesic_length"]


def test_kml_3d_scenario_passes_under_the_volume_not_through_it(tmp_path: Path) -> None:
    """Flat-ground 3D scenario across an InterUSS volume (605–635 m): the zone is a prism."""
    body = f"""coordinates = "wgs84"
start = [46.9752, 7.4740, 100]
goal = [46.9752, 7.4820, 100]
zones = ["{DATA}/kml3d-interuss-conflicting-flights.kml"]
[constraints]
ceiling = 700
"""
    scn = load_scenario(scenario(tmp_path, body))
    assert len(scn.zones) == 13
    drawn = scn.as_drawn().zones  # (the planner's are grown by the zone margin)
    assert all(575 <= z.floor < z.top and z.top in (635.0, 705.0) for z in drawn)


# --- QGroundControl ---------------------------------------------------------------------------

@pytest.mark.parametrize("name, why", [
    ("qgc-fence-v1-mavsdk-without-mission.plan", "geoFence version 1, which QGroundControl"
                                                 " ignores"),
    ("qgc-fence-v2-empty-mavsdk-sample.plan", "its geoFence is empty")])
def test_qgc_plans_qgc_loads_without_a_fence_warn(tmp_path: Path, name: str, why: str) -> None:
    """MAVSDK's QGroundControl samples: read as no fence, one warning line, exit 0."""
    air = read_airspace(DATA / name)
    assert air.zones == () and air.inclusions == () and air.warnings == (
        f"no fence read from {DATA / name}: {why}",)
    body = f"""coordinates = "wgs84"
start = [47.39, 8.54]
goal = [47.40, 8.55]
zones = ["{DATA / name}"]
"""
    proc = run_main("info", str(scenario(tmp_path, body)))
    assert proc.returncode == 0
    assert proc.stderr.strip() == f"uavplan: warning: no fence read from {DATA / name}: {why}"


def fence_plan(*polygons: list[list[float]]) -> dict:
    """A QGroundControl plan whose fence has these inclusion polygons."""
    return {"fileType": "Plan", "version": 1, "geoFence": {"version": 2, "circles": [],
            "polygons": [{"inclusion": True, "version": 1, "polygon": p} for p in polygons]}}


A = [[47.0, 8.0], [47.0, 8.1], [47.1, 8.1], [47.1, 8.0]]
B = [[47.0, 8.2], [47.0, 8.3], [47.1, 8.3], [47.1, 8.2]]
C = [[47.02, 8.05], [47.02, 8.25], [47.08, 8.25], [47.08, 8.05]]
D = [[47.0, 8.1], [47.0, 8.2], [47.1, 8.2], [47.1, 8.1]]  # shares an edge with A
E = [[47.1, 8.1], [47.1, 8.2], [47.2, 8.2], [47.2, 8.1]]  # meets A at its corner only
F = [[47.03, 8.1], [47.03, 8.15], [47.07, 8.15], [47.07, 8.1]]  # half of A's east edge


def union_of(polygons: tuple, center: list) -> Polygon:
    """The shapely union of (lat, lon) polygons in metres about a centre."""
    union = local_polygon(tuple(map(tuple, polygons[0])), tuple(center))
    for p in polygons[1:]:
        union = union.union(local_polygon(tuple(map(tuple, p)), tuple(center)))
    return union


@pytest.mark.parametrize("polygons, start, goal, expected", [
    ((A, B), [47.05, 8.02], [47.05, 8.08], None),
    ((B, A), [47.05, 8.02], [47.05, 8.08], None),
    ((A, B), [47.05, 8.02], [47.05, 8.28], "they do not touch, so no path joins them"),
    ((A, C), [47.05, 8.02], [47.05, 8.2], "union"),
    ((A, B, C), [47.05, 8.02], [47.05, 8.28], "union"),
    ((A, D), [47.05, 8.02], [47.05, 8.15], "union"),
    ((A, F), [47.05, 8.02], [47.05, 8.14], "union"),
    ((A, D, E), [47.05, 8.02], [47.15, 8.15], "union"),  # E shares an edge with D
    ((A, E), [47.05, 8.02], [47.15, 8.15], "they meet only at a point, and no path of any"
                                           " width passes a point"),
])
def test_several_inclusion_areas(tmp_path: Path, polygons: tuple, start: list, goal: list,
                                 expected: str | None) -> None:
    """The flight area is the piece of the areas' union (overlapping, or sharing an edge or
    part of one) holding start and goal; a corner in common joins nothing."""
    (tmp_path / "fence.plan").write_text(json.dumps(fence_plan(*polygons)))
    assert len(read_airspace(tmp_path / "fence.plan").inclusions) == len(polygons)
    body = f"""coordinates = "wgs84"
start = {start}
goal = {goal}
zones = ["fence.plan"]
"""
    path = scenario(tmp_path, body)
    if expected == "union":  # the area is the union of the joined ones (shapely's)
        scn = load_scenario(path).as_drawn()  # the area as drawn, not shrunk by the margin
        ring = Polygon(scn.area_polygon)
        union = union_of(polygons, start)
        assert ring.is_valid and ring.symmetric_difference(union).area < 1e-6 * union.area
    elif expected is None:
        scn = load_scenario(path).as_drawn()
        ring = np.array(scn.area_polygon)
        assert ring[:, 0].max() - ring[:, 0].min() == pytest.approx(0.1 * 111_320 * math.cos(
            math.radians(47.05)), rel=0.01)
    else:
        assert_user_error(run_main("info", str(path)), "zones", expected)


def test_union_faces_match_shapely() -> None:
    """Random star-shaped rings (2–4, either orientation, a third snapped to a grid so that
    they share edges, parts of edges and vertices): the faces' union is shapely's, pieces that
    meet at a point apart, every exterior and hole a valid ring."""
    from shapely.ops import unary_union

    from uavplan.airspace.ring_union import union_faces

    rng = np.random.default_rng(24)
    tested = holed = apart = 0
    for _ in range(400):
        rings = []
        for _ in range(int(rng.integers(2, 5))):
            n = int(rng.integers(3, 12))
            angle = np.sort(rng.uniform(0, 2 * np.pi, n))
            r, c = rng.uniform(0.3, 1.5, n), rng.uniform(-1, 1, 2)
            ring = np.column_stack([c[0] + r * np.cos(angle), c[1] + r * np.sin(angle)])
            if rng.uniform() < 0.3:
                ring = np.round(ring * 4) / 4
                ring = ring[np.any(ring != np.roll(ring, -1, axis=0), axis=1)]
            rings.append(ring[::-1] if rng.uniform() < 0.5 else ring)
        if not all(len(r) >= 3 and len(np.unique(r, axis=0)) == len(r) and Polygon(r).is_valid
                   and Polygon(r).area > 1e-6 for r in rings):
            continue
        faces = union_faces([tuple(map(tuple, r)) for r in rings], 1e-9)
        assert faces is not None
        tested += 1
        pieces = [Polygon(f.exterior, f.holes) for f in faces]
        assert all(p.is_valid and p.exterior.is_ccw for p in pieces)
        truth = unary_union([Polygon(r) for r in rings])
        assert unary_union(pieces).symmetric_difference(truth).area < 1e-9
        assert all(a.intersection(b).area == 0 for k, a in enumerate(pieces)
                   for b in pieces[k + 1:])
        holed += any(f.holes for f in faces)
        apart += len(faces) > 1
    assert tested > 250 and holed and apart


def inclusion_scenario(tmp_path: Path, polygons: tuple, start: list, goal: list) -> Path:
    """A wgs84 scenario whose flight area is these QGC inclusion fences."""
    (tmp_path / "fence.plan").write_text(json.dumps(fence_plan(*polygons)))
    return scenario(tmp_path, f"""coordinates = "wgs84"
start = {start}
goal = {goal}
zones = ["fence.plan"]
""")


#: A U-shaped fence (its notch lat 47.03-47.1, lon 8.1-8.2) and a box over the notch's top,
#: overlapping both arms: from arm to arm the shortest path is straight, through the box.
U_FENCE = [[47.0, 8.0], [47.0, 8.3], [47.1, 8.3], [47.1, 8.2], [47.03, 8.2], [47.03, 8.1],
           [47.1, 8.1], [47.1, 8.0]]
NOTCH_BOX = [[47.06, 8.08], [47.06, 8.22], [47.095, 8.22], [47.095, 8.08]]
#: Four bars framing a hole (lat 47.03-47.07, lon 8.03-8.07): the hole is no-fly.
FRAME = ([[47.0, 8.0], [47.0, 8.1], [47.03, 8.1], [47.03, 8.0]],
         [[47.07, 8.0], [47.07, 8.1], [47.1, 8.1], [47.1, 8.0]],
         [[47.0, 8.0], [47.0, 8.03], [47.1, 8.03], [47.1, 8.0]],
         [[47.0, 8.07], [47.0, 8.1], [47.1, 8.1], [47.1, 8.07]])


@pytest.mark.parametrize("polygons, start, goal", [
    ((U_FENCE, NOTCH_BOX), [47.08, 8.05], [47.08, 8.25]),  # the path uses both fences
    ((NOTCH_BOX, U_FENCE), [47.08, 8.05], [47.08, 8.25]),
    (FRAME, [47.05, 8.015], [47.05, 8.085]),  # around the hole of their union
    ((A, D), [47.05, 8.02], [47.05, 8.18]),  # along a shared edge
    ((A, B), [47.02, 8.02], [47.08, 8.08]),  # B is apart: planned inside A
])
def test_plan_in_several_inclusion_areas_stays_in_their_union(
        tmp_path: Path, polygons: tuple, start: list, goal: list) -> None:
    """`uavplan info` gives the exact geodesic inside the union of the fences (shapely: it stays
    in the union, and no shorter than the straight line), `uavplan plan --export plan` flies
    inside it within 1 % of that length, and the exported fence keeps the union."""
    path = inclusion_scenario(tmp_path, polygons, start, goal)
    union = union_of(polygons, start)
    if union.geom_type == "MultiPolygon":  # the piece holding start (and goal)
        union = next(g for g in union.geoms if g.covers(Point(0.0, 0.0)))
    info = run_main("info", str(path), "--json")
    assert info.returncode == 0, info.stderr
    facts = json.loads(info.stdout)
    straight = math.dist(*local_points([tuple(start), tuple(goal)], tuple(start)))
    assert facts["geodesic_kind"].startswith("exact") and facts["geodesic_length"] >= straight
    from uavplan.model.shortest import scenario_geodesic_result

    geo = scenario_geodesic_result(load_scenario(path))
    assert geo is not None and geo.exact
    assert union.buffer(1e-6).covers(LineString(geo.points))
    assert geo.length == pytest.approx(facts["geodesic_length"])
    if polygons in ((U_FENCE, NOTCH_BOX), (NOTCH_BOX, U_FENCE), ((A, D))):
        assert facts["geodesic_length"] == pytest.approx(straight, rel=1e-6)  # through both
    if polygons is FRAME:
        assert facts["geodesic_length"] > 1.1 * straight  # around the hole
    out = tmp_path / "out"
    proc = run_main("plan", str(path), "--out", str(out), "--export", "plan")
    assert proc.returncode == 0, proc.stderr
    plan = json.loads((out / "plan.json").read_text())
    assert plan["feasible"] and plan["flown"]["feasible"]
    for points in (plan["path"], plan["flown"]["points"]):
        assert union.buffer(-4.0).covers(LineString([p[:2] for p in points]))  # the 5 m margin
    assert plan["path_length"] <= 1.01 * facts["geodesic_length"] + 10.0  # (the margin's detour)
    fence = json.loads((out / "mission.plan").read_text())["geoFence"]["polygons"]
    inclusion = [p for p in fence if p["inclusion"]]
    assert len(inclusion) == 1
    exported = local_polygon(tuple(map(tuple, inclusion[0]["polygon"])), tuple(start))
    holes = [local_polygon(tuple(map(tuple, p["polygon"])), tuple(start)) for p in fence
             if not p["inclusion"]]
    for hole in holes:
        exported = exported.difference(hole)
    assert exported.symmetric_difference(union).area < 1e-6 * union.area


@pytest.mark.parametrize("zones, start, goal, classes", [
    ("ed269-interuss-che-1.json", [46.52, 6.60], [46.56, 6.66], ()),
    ("kml3d-interuss-conflicting-flights.kml", [46.9752, 7.4740], [46.9752, 7.4820], ()),
    ("openair-germany-excerpt.txt", [48.268, 11.60], [48.268, 11.76], ("R",)),
])
def test_plan_and_export_on_each_format_keep_out_of_its_zones(
        tmp_path: Path, zones: str, start: list, goal: list, classes: tuple) -> None:
    """`uavplan plan --out --export plan` on a 2D scenario of each format, then `uavplan export
    --airspace-class`: feasible, and the flown path (plan.json's WGS84 points) enters none of
    the file's avoided zones by more than 5 cm, checked in pyproj's azimuthal equidistant frame."""
    from pyproj import Transformer
    from shapely.geometry import LineString

    body = (f'coordinates = "wgs84"\nstart = {start}\ngoal = {goal}\nzones = ["{DATA / zones}"]\n'
            + (f"airspace_classes = {json.dumps(list(classes))}\n" if classes else ""))
    path = scenario(tmp_path, body)
    proc = run_main("plan", str(path), "--out", str(tmp_path / "out"), "--export", "plan",
                    "--iterations", "10", "--population", "20")
    assert proc.returncode == 0, proc.stderr
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    to_xy = Transformer.from_crs("EPSG:4326", f"+proj=aeqd +lat_0={start[0]} +lon_0={start[1]}"
                                 " +ellps=WGS84", always_xy=True)
    lat, lon = np.array(plan["flown_wgs84"]).T
    line = LineString(np.column_stack(to_xy.transform(lon, lat)))
    checked = 0
    for zone in read_airspace(DATA / zones).zones:
        if not zone.avoid or (classes and zone.kind not in classes):
            continue
        zlat, zlon = np.array(zone.exterior).T
        poly = Polygon(np.column_stack(to_xy.transform(zlon, zlat)))
        inside = line.intersection(poly)
        assert inside.is_empty or max(poly.exterior.distance(Point(p)) for g in getattr(
            inside, "geoms", [inside]) for p in np.array(g.coords)) <= 0.05
        checked += 1
    assert checked
    if classes:
        proc = run_main("export", str(tmp_path / "out" / "plan.json"), "--format", "plan",
                        "--out", str(tmp_path / "again"), "--airspace-class", ",".join(classes))
        assert proc.returncode == 0, proc.stderr
        fence = json.loads((tmp_path / "again" / "mission.plan").read_text())["geoFence"]
        # the fence holds the zones of those classes that can matter (touching the flight area)
        kept = load_scenario(path).as_drawn().zones
        assert len(fence["polygons"]) == len(kept) <= sum(
            z.kind in classes for z in read_airspace(DATA / zones).zones)


def test_ed269_applicability_becomes_time_windows_with_a_departure(tmp_path: Path) -> None:
    """With a departure, a zone of the real InterUSS sample that applies on weekends from
    2022-06-15 to 2023-06-15 is an obstacle only then: a timed zone for a Saturday flight in
    that year, nothing at all for a flight in 2026; without a departure it is always on."""
    path = scenario(tmp_path, ED269_2D.format(data=DATA, extra='area = [[45.8, 47.9], [5.9, 10.6]]'))
    always = load_scenario(path)
    scheduled = [z for z in always.zones if z.applicability and any(
        a.periods for a in z.applicability)]
    assert scheduled
    saturday = load_scenario(path, departure="2022-06-18T10:00:00Z")
    later = load_scenario(path, departure="2026-06-17T10:00:00Z")
    names = {z.name for z in scheduled}
    assert names <= {t.zone.name for t in saturday.dynamic.zones}
    assert not names & {z.name for z in saturday.zones}
    assert not names & ({t.zone.name for t in later.dynamic.zones} | {z.name for z in later.zones})
    for timed in saturday.dynamic.zones:
        if timed.zone.name in names:
            assert all(b > a for a, b in timed.windows)
