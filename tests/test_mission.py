"""End to end over real ground: plan on jacksboro (and on the same DEM as a GeoTIFF), export,
and check every exported waypoint against the DEM; bad export input gets exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_user_error, run_main

from uavplan.model.scenario_file import builtin_path, load_scenario
from uavplan.terrain.wgs84 import geodetic_to_local

pytest.importorskip("rasterio")

#: every test plans or exports through the real command line (in this process)
pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def jacksboro_plan(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("jb")
    proc = run_main("plan", "jacksboro", "--out", out, "--export", "plan,waypoints,geojson,kml")
    assert proc.returncode == 0, proc.stderr
    assert "exported" in proc.stdout
    return out


def test_jacksboro_mission_files_fly_above_ground(jacksboro_plan):
    from pymavlink import mavwp

    scn = load_scenario("jacksboro")
    loader = mavwp.MAVWPLoader()
    count = loader.load(str(jacksboro_plan / "mission.waypoints"))
    assert count >= 3
    items = [loader.wp(i) for i in range(count)]
    flown = [w for w in items[1:] if w.command == 16]  # waypoints after home and take-off
    assert flown and all(w.frame == 0 for w in items[1:] if w.command in (16, 22))  # AMSL in 3D
    assert items[-1].command == 21  # LAND at the goal
    lat = np.array([w.x for w in flown])
    lon = np.array([w.y for w in flown])
    alt = np.array([w.z for w in flown])
    x, y, _ = geodetic_to_local(lat, lon, alt, scn.origin)
    (xmin, xmax), (ymin, ymax) = scn.area
    assert np.all((xmin - 1 <= x) & (x <= xmax + 1) & (ymin - 1 <= y) & (y <= ymax + 1))
    ground = scn.ground.height(x, y)
    # lat/lon are rounded to 1e-7 degrees (~1 cm) and altitudes to the mm in the file.
    assert np.all(alt >= ground + scn.constraints.min_clearance - 0.05)
    assert np.all(alt <= scn.constraints.ceiling + 1e-6)


def test_jacksboro_geojson_and_plan_are_valid(jacksboro_plan):
    import geojson
    from shapely.geometry import shape

    text = (jacksboro_plan / "path.geojson").read_text()
    obj = geojson.loads(text)
    assert obj.is_valid, obj.errors()
    lines = [f for f in obj["features"] if f["geometry"]["type"] == "LineString"]
    assert len(lines) == 1
    coords = np.array(json.loads(text)["features"][0]["geometry"]["coordinates"])
    assert np.all((-84.42 < coords[:, 0]) & (coords[:, 0] < -84.07))  # lon first (RFC 7946)
    assert np.all((36.44 < coords[:, 1]) & (coords[:, 1] < 36.74))
    assert shape(lines[0]["geometry"]).is_valid
    plan = json.loads((jacksboro_plan / "mission.plan").read_text())
    assert plan["fileType"] == "Plan" and plan["mission"]["version"] == 2
    assert plan["mission"]["items"][0]["command"] == 22
    # the threats are drawn in the GeoJSON and fenced in the .plan (on by default)
    threats = [f for f in obj["features"] if f["properties"]["kind"] == "threat"]
    scenario = load_scenario("jacksboro")
    assert len(threats) == len(scenario.threats) > 0
    circles = plan["geoFence"]["circles"]
    assert [c["circle"]["radius"] for c in circles] == [t.radius for t in scenario.threats]
    assert all(c["inclusion"] is False for c in circles)


def test_export_command_matches_plan_export(jacksboro_plan, tmp_path):
    proc = run_main("export", jacksboro_plan / "plan.json", "--format", "waypoints,kml",
                   "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "mission.waypoints").read_text() == (
        jacksboro_plan / "mission.waypoints").read_text()
    assert (tmp_path / "path.kml").exists() and not (tmp_path / "mission.plan").exists()


def test_plan_on_a_geotiff_scenario(tmp_path):
    """The same DEM written as a GeoTIFF, read back through rasterio by a scenario file."""
    from uavplan.terrain import dem

    dem.write_geotiff(tmp_path / "jacksboro.tif", dem.load_matplotlib_jacksboro())
    text = builtin_path("jacksboro").read_text().replace('"matplotlib:jacksboro"',
                                                         '"jacksboro.tif"')
    (tmp_path / "jb.toml").write_text(text)
    tif = load_scenario(tmp_path / "jb.toml")
    builtin = load_scenario("jacksboro")
    x = np.linspace(-7000, 9000, 50)
    y = np.linspace(-6000, 11000, 50)
    np.testing.assert_allclose(tif.ground.height(x, y), builtin.ground.height(x, y), atol=1e-6)
    proc = run_main("plan", tmp_path / "jb.toml", "--json", "--iterations", "10")
    assert proc.returncode in (0, 3), proc.stderr
    assert json.loads(proc.stdout)["scenario"] == "jacksboro"


def test_export_errors(tmp_path, jacksboro_plan):
    assert_user_error(run_main("plan", "paper-2d", "--out", tmp_path, "--export", "kml"),
                      "origin", "--origin")
    assert_user_error(run_main("plan", "paper-2d", "--export", "kml", "--origin", "1,2"),
                      "--export", "--out")
    assert_user_error(run_main("export", jacksboro_plan / "plan.json", "--format", "gpx"),
                      "unknown export format", "gpx")
    assert_user_error(run_main("plan", "paper-2d", "--out", tmp_path, "--export", "kml",
                              "--origin", "95,2"), "--origin", "latitude")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert_user_error(run_main("export", bad, "--format", "kml"), str(bad), "malformed JSON")


def test_2d_export_with_origin_flies_at_altitude(tmp_path):
    proc = run_main("plan", "paper-2d", "--out", tmp_path, "--export", "waypoints",
                   "--origin", "45.5,7.1", "--altitude", "60")
    assert proc.returncode == 0, proc.stderr
    rows = [r.split("\t") for r in (tmp_path / "mission.waypoints").read_text().splitlines()[1:]]
    assert all(r[2] == "3" for r in rows[1:])  # relative to home
    assert {float(r[10]) for r in rows if r[3] == "16"} - {0.0} == {60.0}  # home row is at 0
