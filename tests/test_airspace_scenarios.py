"""Real airspace in scenarios and plans: the geographic schema, [[zone]] polygons and imported
zone files, the area polygon, and the planner around zones (field push, seeds, polish, flown
path), through the Python API and the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_main
from shapely.geometry import LineString, Polygon

from uavplan.airspace.geodesic import shortest_path
from uavplan.model.cost import CostModel
from uavplan.model.guidance import PotentialField
from uavplan.model.problem import PathProblem
from uavplan.model.scenario_file import load_scenario
from uavplan.planning.planner import plan
from uavplan.terrain.wgs84 import geodetic_to_local, local_to_geodetic

SQUARE_2D = """name = "zones-2d"
start = [0, 0]
goal = [100, 100]
area = [[0, 100], [0, 100]]
[[zone]]
name = "block"
polygon = [[30, 40], [60, 20], [75, 60], [45, 75]]
[[zone]]
name = "ell"
polygon = [[60, 75], [90, 75], [90, 95], [85, 95], [85, 80], [60, 80]]
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    """A scenario file in tmp_path."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def shapely_zones(scenario) -> list[Polygon]:
    """The scenario's zones as shapely polygons."""
    return [Polygon(z.polygon, list(z.holes)) for z in scenario.zones]


def test_zone_tables_parse_and_orient(tmp_path: Path) -> None:
    scn = load_scenario(write(tmp_path, SQUARE_2D))
    assert [z.name for z in scn.zones] == ["block", "ell"]
    for zone in scn.zones:  # stored counter-clockwise, not closed
        ring = np.array(zone.polygon)
        area = 0.5 * (ring[:, 0] @ np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1) @ ring[:, 1])
        assert area > 0 and tuple(ring[0]) != tuple(ring[-1])
    clockwise = SQUARE_2D.replace("[[30, 40], [60, 20], [75, 60], [45, 75]]",
                                  "[[45, 75], [75, 60], [60, 20], [30, 40], [45, 75]]")
    again = load_scenario(write(tmp_path, clockwise, "cw.toml"))
    assert Polygon(again.zones[0].polygon).equals(Polygon(scn.zones[0].polygon))


@pytest.mark.parametrize(("zone", "key", "words"), [
    ('polygon = [[0, 0], [10, 10], [10, 0], [0, 10]]', "zone[0].polygon", "self-intersecting"),
    ('polygon = [[0, 0], [10, 0]]', "zone[0].polygon", ">= 3 vertices"),
    ('polygon = [[0, 0], [10, 0], [20, 0]]', "zone[0].polygon", "no area"),
    ('polygon = [[20, 20], [30, 20], [30, 30]]\nfloor = 5', "zone[0].floor", "only for 3D"),
    ('polygon = [[20, 20], [30, 20], [30, 30]]\nheight = 5', "zone[0].height", "unknown key"),
    ('polygon = [[-10, -10], [10, -10], [10, 10], [-10, 10]]', "start", "inside zone"),
])
def test_bad_zones_exit_2_naming_the_zone(tmp_path: Path, zone: str, key: str, words: str
                                          ) -> None:
    text = "start = [0, 0]\ngoal = [100, 100]\narea = [[-50, 150], [-50, 150]]\n[[zone]]\n" + zone
    proc = run_main("plan", write(tmp_path, text), "--json")
    line = assert_user_error(proc, key)
    assert words in line


def test_3d_zone_band_is_checked(tmp_path: Path) -> None:
    base = ("start = [0, 0, 50]\ngoal = [100, 100, 50]\narea = [[0, 100], [0, 100]]\n"
            "[constraints]\nceiling = 200\n[[zone]]\npolygon = [[40, 40], [60, 40], [60, 60],"
            " [40, 60]]\n")
    proc = run_main("info", write(tmp_path, base + "floor = 80\ntop = 60\n"), "--json")
    assert_user_error(proc, "zone[0].top")
    scn = load_scenario(write(tmp_path, base + "floor = 80\ntop = 120\n", "ok.toml"))
    cost = CostModel(scn)
    straight = np.array([[0, 0, 50], [100, 100, 50.0]])
    through = np.array([[0, 0, 100], [100, 100, 100.0]])
    over = np.array([[0, 0, 130], [100, 100, 130.0]])
    no_fly = cost.evaluate(np.stack([straight, through, over])).violations["no_fly"]
    assert no_fly[0] == 0.0 and no_fly[2] == 0.0  # under the floor, over the top
    assert no_fly[1] == pytest.approx(10.0)  # 10 m from the centre's nearest edge


def test_geographic_scenario_matches_the_local_one() -> None:
    """jacksboro-airspace gives jacksboro's start, goal and threats in degrees: the same local
    positions to a few centimetres (7 decimals), plus the imported zones and circle (as drawn:
    the planning ones are grown by the default zone margin of 5 m, tests/test_standoff.py)."""
    geo, local = load_scenario("jacksboro-airspace").as_drawn(), load_scenario("jacksboro")
    assert geo.coordinates == "wgs84" and geo.origin == local.origin and geo.speed == 18
    for a, b in ((geo.start, local.start), (geo.goal, local.goal)):
        assert math.dist(a[:2], b[:2]) < 0.02 and a[2] == b[2]
    for a, b in zip(geo.threats[:2], local.threats, strict=True):
        assert math.dist(a.center, b.center) < 0.02
    assert len(geo.zones) == 3 and len(geo.threats) == 3
    assert geo.threats[2].factor == 0.0  # the .plan's exclusion circle: no-fly, no cost
    bounded = [z for z in geo.zones if z.floor is not None]
    assert len(bounded) == 1 and (bounded[0].floor, bounded[0].top) == (500.0, 650.0)
    assert geo.area_polygon is not None and len(geo.area_polygon) == 4
    ring = Polygon(geo.area_polygon)
    box = Polygon([(-8000, -7000), (10000, -7000), (10000, 12000), (-8000, 12000)])
    assert ring.contains(box.buffer(-1.0))  # the lat/lon box holds jacksboro's area


def test_wgs84_positions_map_exactly(tmp_path: Path) -> None:
    origin = (45.0, 7.0)
    lat, lon, _ = local_to_geodetic(np.array([0.0, 800.0, 300.0]), np.array([0.0, 600.0, 200.0]),
                                    np.zeros(3), origin)
    lat, lon = lat.tolist(), lon.tolist()
    text = (f'coordinates = "wgs84"\nstart = [{lat[0]!r}, {lon[0]!r}]\n'
            f"goal = [{lat[1]!r}, {lon[1]!r}]\n"
            f"[[threat]]\ncenter = [{lat[2]!r}, {lon[2]!r}]\nradius = 50\nfactor = 1\n")
    scn = load_scenario(write(tmp_path, text))
    assert scn.origin == pytest.approx(origin)  # the start's lat/lon
    np.testing.assert_allclose(scn.goal, (800.0, 600.0), atol=1e-6)
    np.testing.assert_allclose(scn.threats[0].center, (300.0, 200.0), atol=1e-6)
    bad = text.replace(f"goal = [{lat[1]!r}", "goal = [95.0")
    assert "<= 90" in assert_user_error(run_main("info", write(tmp_path, bad, "b.toml")),
                                        "goal[0]")


def test_degrees_given_by_mistake_get_a_hint(tmp_path: Path) -> None:
    text = load_scenario("jacksboro-airspace")  # its lat/lon, written as local metres
    start, goal = (36.5535153, -84.1788129, 520), (36.6706778, -84.2793893, 560)
    body = (f"origin = [36.58958, -84.24583]\nstart = {list(start)}\ngoal = {list(goal)}\n"
            "[constraints]\nceiling = 750\nmin_clearance = 50\n"
            '[terrain]\nkind = "raster"\nsource = "matplotlib:jacksboro"\n')
    assert text is not None
    line = assert_user_error(run_main("info", write(tmp_path, body)), "")
    assert 'coordinates = "wgs84"' in line and "lat, lon" in line


def test_zone_files_need_an_origin(tmp_path: Path) -> None:
    (tmp_path / "z.geojson").write_text(json.dumps({"type": "Polygon", "coordinates": [[
        [7.0, 45.0], [7.001, 45.0], [7.001, 45.001], [7.0, 45.0]]]}))
    text = 'start = [-100, -100]\ngoal = [500, 500]\nzones = ["z.geojson"]\n'
    line = assert_user_error(run_main("info", write(tmp_path, text)), "zones")
    assert "origin" in line
    scn = load_scenario(write(tmp_path, "origin = [45.0, 7.0]\n" + text, "o.toml"))
    assert len(scn.zones) == 1 and scn.zones[0].name


def test_bad_imported_polygon_names_file_and_feature(tmp_path: Path) -> None:
    bowtie = [[7.0, 45.0], [7.001, 45.001], [7.001, 45.0], [7.0, 45.001], [7.0, 45.0]]
    (tmp_path / "z.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "Bow"},
         "geometry": {"type": "Polygon", "coordinates": [bowtie]}}]}))
    text = 'origin = [45.0, 7.0]\nstart = [-100, -100]\ngoal = [500, 500]\nzones = ["z.geojson"]\n'
    line = assert_user_error(run_main("info", write(tmp_path, text)), "z.geojson")
    assert "Bow" in line and "self-intersecting" in line


def test_inclusion_area_and_circles_from_a_qgc_plan(tmp_path: Path) -> None:
    origin = (45.0, 7.0)
    ring = [(-200.0, -200.0), (900.0, -200.0), (900.0, 900.0), (-200.0, 900.0)]
    lat, lon, _ = local_to_geodetic(*np.array(ring).T, np.zeros(4), origin)
    clat, clon, _ = local_to_geodetic(np.array([300.0]), np.array([300.0]), np.zeros(1), origin)
    fence = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
             "mission": {"version": 2, "items": [], "plannedHomePosition": [45.0, 7.0, 0],
                         "cruiseSpeed": 15, "hoverSpeed": 5, "firmwareType": 12,
                         "vehicleType": 2, "globalPlanAltitudeMode": 1},
             "rallyPoints": {"version": 2, "points": []},
             "geoFence": {"version": 2, "polygons": [
                 {"inclusion": True, "version": 1,
                  "polygon": [[float(a), float(b)] for a, b in zip(lat, lon, strict=True)]}],
                 "circles": [{"inclusion": False, "version": 1,
                              "circle": {"center": [float(clat[0]), float(clon[0])],
                                         "radius": 120.0}}]}}
    (tmp_path / "fence.plan").write_text(json.dumps(fence))
    text = 'origin = [45.0, 7.0]\nstart = [0, 0]\ngoal = [800, 800]\nzones = ["fence.plan"]\n'
    scn = load_scenario(write(tmp_path, text))
    assert len(scn.threats) == 1 and scn.threats[0].radius == 120.0
    np.testing.assert_allclose(scn.threats[0].center, (300.0, 300.0), atol=1e-6)
    assert Polygon(scn.area_polygon).equals_exact(Polygon(ring), 1e-6) or \
        Polygon(scn.area_polygon).symmetric_difference(Polygon(ring)).area < 1e-6
    assert scn.area == ((-200.0, 900.0), (-200.0, 900.0)) or np.allclose(
        np.array(scn.area), [[-200, 900], [-200, 900]], atol=1e-6)
    twice = text + "area = [[0, 1], [0, 1]]\n"
    assert "given twice" in assert_user_error(run_main("info", write(tmp_path, twice, "t.toml")),
                                              "area")


def test_concave_area_polygon_holds_segments_too(tmp_path: Path) -> None:
    """A U-shaped area: a segment between two inside points that cuts across the notch leaves
    the area and counts in `area`; one that goes around does not."""
    text = ("start = [5, 5]\ngoal = [95, 5]\n"
            "area = [[0, 0], [100, 0], [100, 100], [60, 100], [60, 20], [40, 20], [40, 100],"
            " [0, 100]]\n")
    scn = load_scenario(write(tmp_path, text))
    assert scn.area_polygon is not None and scn.area == ((0.0, 100.0), (0.0, 100.0))
    cost = CostModel(scn)
    across = np.array([[5, 5], [20, 50], [80, 50], [95, 5.0]])
    around = np.array([[5, 5], [20, 10], [80, 10], [95, 5.0]])
    area = cost.evaluate(np.stack([across, around])).violations["area"]
    assert area[0] == pytest.approx(10.0) and area[1] == 0.0  # 10 m into the 20 m notch
    assert "outside the area polygon" in assert_user_error(
        run_main("info", write(tmp_path, text.replace("goal = [95, 5]", "goal = [50, 60]"),
                               "out.toml")), "goal")


def test_field_push_takes_segments_out_of_polygons(tmp_path: Path) -> None:
    scn = load_scenario(write(tmp_path, SQUARE_2D))
    problem = PathProblem(scn)
    X = np.random.default_rng(0).uniform(problem.lower, problem.upper, (60, problem.dims))
    field = PotentialField(problem.encoding, problem.cost, mode="jacobi")
    start = problem.cost.evaluate(problem.encoding.decode(X))
    for _ in range(10):
        X = np.clip(X + field(X, 0.8, 1.0), problem.lower, problem.upper)
    end = problem.cost.evaluate(problem.encoding.decode(X))
    assert start.feasible.mean() < 0.1 and end.feasible.mean() > 0.8
    assert np.median(end.violations["no_fly"]) == 0.0


def test_plan_around_polygons_reaches_the_geodesic(tmp_path: Path) -> None:
    """2D zones only: the flown (taut) path is feasible, clear of every zone by shapely, and
    within 1e-5 of the exact geodesic; the polished polyline is feasible too."""
    scn = load_scenario(write(tmp_path, SQUARE_2D))
    exact = shortest_path(scn.start, scn.goal, [], [],
                          polygons=[[np.array(z.polygon)] for z in scn.zones]).length
    result = plan(scn, seed=0)
    assert result.feasible and result.polyline_feasible and result.flown.source == "taut"
    line = LineString(result.flown.points)
    for zone in shapely_zones(scn):
        assert not line.crosses(zone) and not line.within(zone)
        assert line.intersection(zone).length < 1e-9
    assert result.flown.evaluation.length[0] / exact == pytest.approx(1.0, abs=1e-5)


def test_plan_over_a_dem_around_imported_zones_from_the_command_line(tmp_path: Path) -> None:
    proc = run_main("plan", "jacksboro-airspace", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["feasible"] is True and out["violations"]["no_fly"] == 0.0
    scn = load_scenario("jacksboro-airspace")
    flown = np.array(out["flown"]["points"])
    for zone, shape in zip(scn.zones, shapely_zones(scn), strict=True):
        for a, b in zip(flown[:-1], flown[1:], strict=True):
            piece = LineString([a[:2], b[:2]]).intersection(shape)
            if piece.is_empty or piece.length == 0:
                continue
            assert zone.floor is not None  # only a bounded zone may be crossed, over or under
            t = np.linspace(0, 1, 200)
            z = a[2] + t * (b[2] - a[2])
            xy = a[:2] + t[:, None] * (b[:2] - a[:2])
            inside = [shape.contains(LineString([p, p]).centroid) for p in xy]
            assert np.all((z[inside] <= zone.floor) | (z[inside] >= zone.top))


def test_geographic_outputs_carry_lat_lon(tmp_path: Path) -> None:
    proc = run_main("plan", "jacksboro-airspace", "--out", tmp_path, "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "plan.json").read_text())
    scn = load_scenario("jacksboro-airspace")
    path = np.array(data["path"])
    geo = np.array(data["path_wgs84"])
    x, y, _ = geodetic_to_local(geo[:, 0], geo[:, 1], np.zeros(len(geo)), scn.origin)
    np.testing.assert_allclose(np.column_stack([x, y]), path[:, :2], atol=1e-3)
    header = (tmp_path / "path.csv").read_text().splitlines()[0]
    assert header.startswith("x,y,z") and header.endswith("lat,lon")
