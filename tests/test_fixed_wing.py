"""Missions a fixed-wing can fly, through the real command line: on jacksboro-airspace the
climb-out and the landing approach (DO_LAND_START, waypoints on the glide line, NAV_LAND) keep
the climb limit and the glide slope and clear the terrain and the zones, read back by QGC's
rules, MAVSDK's importer and pymavlink; an approach that cannot fit is exit 3 with one line
and no file; rally points go from a .plan and [[rally]] through the scenario to the .plan."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, mavsdk_import, run_main
from test_export import _check_plan_schema

from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import builtin_path, load_scenario
from uavplan.terrain.wgs84 import geodetic_to_local, local_to_geodetic

pytest.importorskip("rasterio")
pytestmark = pytest.mark.e2e

#: The angles read back from the files: lat/lon to 1e-7° (~1 cm) and altitudes to the mm.
ANGLE_TOLERANCE_DEG = 0.01
#: Rally points of the .plan zone file (local x, y metres about the origin; metres above home),
#: inside the area and outside every zone and threat.
PLAN_RALLY = ((6000.0, 5000.0, 120.0), (-5000.0, 0.0, 150.0))
TOML_RALLY = (8000.0, 10000.0, 100.0)


def latlon(scn, x: float, y: float) -> list[float]:
    """[lat, lon] of a local point, to QGC's 7 decimals."""
    lat, lon, _ = local_to_geodetic(np.array([x]), np.array([y]), 0.0, scn.origin)
    return [round(float(lat[0]), 7), round(float(lon[0]), 7)]


@pytest.fixture(scope="module")
def rally_scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """jacksboro-airspace with rally points: two in its .plan zone file, one [[rally]]."""
    folder = tmp_path_factory.mktemp("rally")
    scn = load_scenario("jacksboro-airspace")
    source = builtin_path("jacksboro-airspace").parent
    shutil.copy(source / "jacksboro-airspace.geojson", folder)
    doc = json.loads((source / "jacksboro-airspace.plan").read_text())
    doc["rallyPoints"] = {"points": [[*latlon(scn, x, y), alt] for x, y, alt in PLAN_RALLY],
                          "version": 2}
    (folder / "jacksboro-airspace.plan").write_text(json.dumps(doc, indent=4))
    x, y, alt = TOML_RALLY
    text = builtin_path("jacksboro-airspace").read_text()
    (folder / "jb-rally.toml").write_text(
        text + f"\n[[rally]]\nposition = {latlon(scn, x, y)}\naltitude = {alt}\n")
    return folder / "jb-rally.toml"


@pytest.fixture(scope="module")
def flown(rally_scenario: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`uavplan plan … --export plan,waypoints --vehicle fixed-wing` of the rally scenario."""
    out = tmp_path_factory.mktemp("fw")
    proc = run_main("plan", rally_scenario, "--out", out, "--export", "plan,waypoints",
                    "--vehicle", "fixed-wing")
    assert proc.returncode == 0, proc.stderr
    return out


def route_of(plan_file: Path, scn) -> tuple[np.ndarray, list[dict]]:
    """The flown route of a .plan in local metres (x, y, z AMSL): home, then every positioned
    item; and the items."""
    doc = json.loads(plan_file.read_text())
    items = doc["mission"]["items"]
    assert doc["mission"]["globalPlanAltitudeMode"] == 2  # AMSL in 3D
    rows = [doc["mission"]["plannedHomePosition"]] + [it["params"][4:7] for it in items
                                                      if it["frame"] != 2]
    a = np.array(rows, dtype=float)
    x, y, _ = geodetic_to_local(a[:, 0], a[:, 1], a[:, 2], scn.origin)
    return np.column_stack([x, y, a[:, 2]]), items


def angles(points: np.ndarray) -> np.ndarray:
    """Each leg's climb (+) or descent (−) angle in degrees."""
    d = np.diff(points, axis=0)
    return np.degrees(np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])))


def test_the_approach_descends_at_the_glide_slope_and_the_climb_out_within_the_limit(
        flown: Path, rally_scenario: Path) -> None:
    scn = load_scenario(rally_scenario)
    route, items = route_of(flown / "mission.plan", scn)
    commands = [it["command"] for it in items]
    assert commands[0] == 22 and commands[-1] == 21 and commands.count(189) == 1
    assert set(commands) == {22, 16, 189, 21}  # SimpleItems only, no loiter, no complex item
    start = commands.index(189)
    approach = [it for it in items[start + 1:]]
    assert [it["command"] for it in approach[:-1]] == [16] * (len(approach) - 1)
    # route: home, take-off, waypoints …, the approach's waypoints, land
    glide = angles(route[-len(approach) - 1:])[1:]  # from the approach entry to touchdown
    assert scn.glide_slope_deg == 5.0
    assert np.all(np.abs(glide + 5.0) <= ANGLE_TOLERANCE_DEG), glide
    climb = angles(route)
    assert climb[0] == pytest.approx(15.0, abs=ANGLE_TOLERANCE_DEG)  # the climb-out
    assert np.all(np.abs(climb) <= scn.constraints.max_climb_deg + ANGLE_TOLERANCE_DEG)
    assert items[0]["params"][0] == 15.0  # the take-off pitch: the climb-out angle
    ground = scn.ground.height(route[:, 0], route[:, 1])
    assert route[0, 2] == pytest.approx(ground[0], abs=0.01)  # launch on the ground
    assert route[-1, 2] == pytest.approx(ground[-1], abs=0.01)  # touchdown on the ground
    # between the legs that touch the ground every waypoint has the scenario's clearance
    assert np.all(route[1:-1, 2] - ground[1:-1] >= scn.constraints.min_clearance - 0.01)
    # the whole route, launch to touchdown, meets the zones, threats, area, ceiling, the
    # climb limit and the turn radius of the scenario's own cost model
    model = CostModel(scn)
    v = model.evaluate(route[None]).violations
    assert all(v[k][0] <= 1e-6 for k in ("no_fly", "area", "ceiling", "climb", "turn")), v
    about = json.loads((flown / "mission.plan").read_text())["uavplan"]
    assert about["feasible"] is True
    assert about["fixed_wing"]["glide_slope_deg"] == 5.0


def test_the_fixed_wing_plan_meets_qgc_rules_mavsdk_and_pymavlink(flown: Path) -> None:
    from pymavlink import mavwp

    doc = json.loads((flown / "mission.plan").read_text())
    _check_plan_schema(doc, rally_count=3)
    items = doc["mission"]["items"]
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(flown / "mission.waypoints"))
    assert n == len(items) + 1
    assert [loader.wp(k).command for k in range(1, n)] == [it["command"] for it in items]
    assert [loader.wp(k).frame for k in range(1, n)] == [it["frame"] for it in items]
    pytest.importorskip("mavsdk")
    got = mavsdk_import(flown / "mission.plan")
    assert [i["command"] for i in got["mission"]] == [it["command"] for it in items]
    for it, raw in zip(items, got["mission"], strict=True):
        if it["frame"] != 2:
            assert (raw["x"], raw["y"]) == (round(it["params"][4] * 1e7),
                                            round(it["params"][5] * 1e7))
            assert raw["z"] == pytest.approx(it["params"][6], abs=1e-3)
    rally = doc["rallyPoints"]["points"]
    assert [r["command"] for r in got["rally"]] == [5100] * 3  # MAV_CMD_NAV_RALLY_POINT
    assert [(r["x"], r["y"]) for r in got["rally"]] == [
        (round(p[0] * 1e7), round(p[1] * 1e7)) for p in rally]
    assert [r["z"] for r in got["rally"]] == pytest.approx([p[2] for p in rally])


def test_rally_points_round_trip_plan_to_scenario_to_export(flown: Path,
                                                            rally_scenario: Path,
                                                            tmp_path: Path) -> None:
    scn = load_scenario(rally_scenario)
    given = json.loads((rally_scenario.parent / "jacksboro-airspace.plan").read_text())
    exported = json.loads((flown / "mission.plan").read_text())["rallyPoints"]
    assert exported["version"] == 2
    x, y, alt = TOML_RALLY
    assert exported["points"][0][:2] == pytest.approx(latlon(scn, x, y), abs=1.5e-7)
    assert exported["points"][0][2] == alt
    np.testing.assert_allclose(exported["points"][1:], given["rallyPoints"]["points"],
                               rtol=0, atol=1.5e-7)
    # the exported .plan read back as a zone file gives the same rally points again
    again = tmp_path / "again.toml"
    again.write_text(f'start = [0, 0]\ngoal = [1000, 0]\norigin = {list(scn.origin)}\n'
                     f'zones = ["{flown / "mission.plan"}"]\n')  # its fence: the area
    reread = load_scenario(again)
    assert len(reread.rally) == 3
    for point, (x, y, alt) in zip(reread.rally[1:], PLAN_RALLY, strict=True):
        assert point.position == pytest.approx((x, y), abs=0.02)  # 1e-7° ≈ 1 cm
        assert point.altitude == alt


def test_a_rally_point_in_a_zone_or_outside_the_area_is_refused(rally_scenario: Path,
                                                                tmp_path: Path) -> None:
    scn = load_scenario("jacksboro-airspace")
    text = builtin_path("jacksboro-airspace").read_text().replace(
        '"jacksboro-airspace.', f'"{builtin_path("jacksboro-airspace").parent}/jacksboro-airspace.')
    centre = scn.threats[0].center
    bad = tmp_path / "bad.toml"
    bad.write_text(text + f"\n[[rally]]\nposition = {latlon(scn, *centre[:2])}\naltitude = 80\n")
    assert_user_error(run_main("info", bad), "rally[0]", "inside threat[0]")
    far = tmp_path / "far.toml"
    far.write_text(text + f"\n[[rally]]\nposition = {latlon(scn, 20000.0, 0.0)}\n"
                          f"altitude = 80\n")
    assert_user_error(run_main("info", far), "rally[0]", "outside the flight area")
    doc = json.loads((rally_scenario.parent / "jacksboro-airspace.plan").read_text())
    doc["rallyPoints"]["version"] = 1
    plan = tmp_path / "old.plan"
    plan.write_text(json.dumps(doc))
    old = tmp_path / "old.toml"
    old.write_text(f'start = [0, 0]\ngoal = [1000, 0]\norigin = {list(scn.origin)}\n'
                   f'zones = ["{plan}"]\n')
    assert_user_error(run_main("info", old), str(plan), "rallyPoints version 1")
    # a plan of rally points alone (an empty geoFence) gives its rally points, no airspace;
    # one of them inside a threat is refused naming the plan and the point
    only = tmp_path / "only.plan"
    only.write_text(json.dumps({"fileType": "Plan", "version": 1, "geoFence": {
        "circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [
            [*latlon(scn, 500.0, 0.0), 60], [*latlon(scn, *centre[:2]), 60]], "version": 2}}))
    rally_only = tmp_path / "only.toml"
    rally_only.write_text(f'start = [0, 0]\ngoal = [1000, 0]\norigin = {list(scn.origin)}\n'
                          f'area = [[-500, 1500], [-500, 500]]\nzones = ["{only}"]\n')
    assert_user_error(run_main("info", rally_only), str(only), "rally point 2",
                      "outside the flight area")
    rally_only.write_text(rally_only.read_text() + "[[threat]]\ncenter = [500, 0]\n"
                                                   "radius = 50\nfactor = 1\n")
    assert_user_error(run_main("info", rally_only), str(only), "rally point 1",
                      "inside threat[0]")


def test_glide_slope_flag_and_key(flown: Path, rally_scenario: Path, tmp_path: Path) -> None:
    scn = load_scenario(rally_scenario)
    proc = run_main("export", flown / "plan.json", "--format", "plan", "--out", tmp_path,
                    "--glide-slope", "3")
    assert proc.returncode == 0, proc.stderr
    route, items = route_of(tmp_path / "mission.plan", scn)
    entry = [it["command"] for it in items].index(189)
    glide = angles(route[-(len(items) - entry):])[1:]
    assert np.all(np.abs(glide + 3.0) <= ANGLE_TOLERANCE_DEG), glide
    assert_user_error(run_main("export", flown / "plan.json", "--format", "plan", "--out",
                               tmp_path, "--glide-slope", "20"), "--glide-slope")
    bad = tmp_path / "steep.toml"
    bad.write_text("start = [0, 0]\ngoal = [100, 0]\n[vehicle]\nglide_slope_deg = 0.5\n")
    assert_user_error(run_main("info", bad), "vehicle.glide_slope_deg", ">= 1")


#: A corridor 100 m wide east from the start, then 300 m north to the goal, walled by zones.
CORRIDOR = """origin = [47.397, 8.545]
start = [0, 0]
goal = [1700, 300]
area = [[-100, 2100], [-400, 700]]
waypoints = 6
[constraints]
min_turn_radius = 20
[[zone]]
name = "south"
polygon = [[-100, -400], [2100, -400], [2100, -50], [-100, -50]]
[[zone]]
name = "north"
polygon = [[-100, 50], [1650, 50], [1650, 700], [-100, 700]]
[[zone]]
name = "east"
polygon = [[1750, -50], [2100, -50], [2100, 700], [1750, 700]]
[[zone]]
name = "cap"
polygon = [[1650, 350], [1750, 350], [1750, 700], [1650, 700]]
"""
#: The goal 200 m inside the flight area on every side.
POCKET = """origin = [47.397, 8.545]
start = [0, 0]
goal = [300, 0]
area = [[-200, 500], [-200, 200]]
waypoints = 5
[constraints]
min_turn_radius = 20
"""


@pytest.mark.parametrize("text", [CORRIDOR, POCKET], ids=["zones", "area"])
def test_an_approach_that_cannot_fit_is_exit_3_one_line_no_file(tmp_path: Path,
                                                                text: str) -> None:
    """2D fixed-wings (a turn radius) whose goal has no straight 571 m (a 5° glide from 50 m)
    free of zones or inside the area: the path is feasible, the approach cannot fit."""
    scenario = tmp_path / "s.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "mission.plan").write_text("{}")  # an earlier export's file: removed, not kept
    proc = run_main("plan", scenario, "--out", out, "--export", "plan,waypoints")
    assert proc.returncode == 3, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "no landing approach fits" in lines[0] and "glide line down 5°" in lines[0]
    assert not any(p.suffix in (".plan", ".waypoints") for p in out.iterdir())
    assert json.loads((out / "plan.json").read_text())["feasible"] is True
    assert 50 / math.tan(math.radians(5)) > 570  # why it cannot fit


def test_the_rally_reader_on_mavsdks_real_qgc_plans() -> None:
    """MAVSDK's own QGroundControl test plans (tests/data/SOURCES.md): the sample's empty
    version-2 rallyPoints and empty fence read as no rally points and no fence; the old file's
    version-1 rallyPoints, which QGroundControl skips, are refused naming the file."""
    from uavplan.airspace.rally import PlanRally, read_rally_points
    from uavplan.errors import UserError

    data = Path(__file__).parent / "data"
    assert read_rally_points(data / "mavsdk_qgroundcontrol_sample.plan") == PlanRally((), False)
    old = data / "mavsdk_qgroundcontrol_sample_wrong_mission_version.plan"
    with pytest.raises(UserError, match=r"wrong_mission_version\.plan: rallyPoints version 1"):
        read_rally_points(old)
