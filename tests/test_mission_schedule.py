"""Missions fly the plan in time: a hover is the hold time (param 1) of a NAV_WAYPOINT, a speed
other than the cruise speed a DO_CHANGE_SPEED (ground speed) before the first leg, in the .plan
(QGC's loader rules, MAVSDK's importer), the .waypoints (pymavlink) and the GeoJSON / KML
(times as properties). Each mission is read back as an autopilot reads it and flown on the
plan's clock against the timed airspace, exactly; a fixed-wing that would have to hover is
refused (exit 3)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from helpers import mavsdk_import, run_cli
from test_export import _check_plan_schema

from uavplan.model.cost import CostModel
from uavplan.model.scenario_file import load_scenario
from uavplan.model.timeline import TIME_TOL, Profile
from uavplan.terrain.wgs84 import geodetic_to_local

pytestmark = pytest.mark.e2e

ORIGIN = (36.5, -84.2)
#: A wall to wall closure across the route for the first 60 s (docs/time.md's example).
CROSSING = ('start = [0, 0]\ngoal = [1000, 0]\narea = [[-100, 1100], [-600, 600]]\n'
            'waypoints = 6\ndeparture = 0\n[vehicle]\nspeed = 10\n{vehicle}\n[[zone]]\n'
            'name = "closure"\npolygon = [[400, -650], [600, -650], [600, 650], [400, 650]]\n'
            'active = [[0, 60]]\n')
CMD_WAYPOINT, CMD_LAND, CMD_TAKEOFF, CMD_CHANGE_SPEED = 16, 21, 22, 178


def planned(tmp_path: Path, vehicle: str, *extra: str) -> tuple[Path, object]:
    """`uavplan plan` of the crossing with ``vehicle`` lines, exporting every mission format;
    the output folder and the scenario."""
    scn = tmp_path / "crossing.toml"
    scn.write_text(CROSSING.format(vehicle=vehicle))
    out = tmp_path / "out"
    r = run_cli("plan", str(scn), "--iterations", "20", "--out", str(out), "--export",
                "plan,waypoints,geojson,kml", "--origin", f"{ORIGIN[0]},{ORIGIN[1]}",
                "--home-altitude", "300", *extra)
    assert r.returncode == 0, r.stderr
    return out, load_scenario(scn)


def flown_schedule(items: list[dict]) -> tuple[np.ndarray, np.ndarray, float]:
    """How an autopilot flies a multirotor mission's items: the points (take-off point, then
    each NAV_WAYPOINT's; a hold at the same point adds to its wait), the hold at each (param 1,
    s) and the ground speed a DO_CHANGE_SPEED of type 1 sets (param 2)."""
    points, waits, speed = [], [], None
    for it in items:
        command, p = it["command"], it["params"]
        if command == CMD_CHANGE_SPEED:
            assert p[0] == 1 and p[2] == -1  # ground speed; throttle unchanged
            speed = p[1]
        elif command in (CMD_TAKEOFF, CMD_WAYPOINT):
            x, y, _ = geodetic_to_local(np.array([p[4]]), np.array([p[5]]), np.zeros(1), ORIGIN)
            here = np.array([x[0], y[0]])
            hold = p[0] if command == CMD_WAYPOINT else 0.0
            if points and np.allclose(points[-1], here, atol=0.02):
                waits[-1] += hold
            else:
                points.append(here)
                waits.append(hold)
    assert items[-1]["command"] == CMD_LAND and speed is not None
    return np.array(points), np.array(waits), float(speed)


def time_depth(scn, points: np.ndarray, waits: np.ndarray, speed: float) -> float:
    """The exact depth into the timed airspace of the points flown with these holds and this
    speed from the departure."""
    checks = CostModel(scn).space_time
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)[None]
    return float(checks.depth(points[None], seg, Profile(np.array([speed]), waits[None]))[0])


def test_a_hover_is_a_waypoint_hold_every_consumer_reads(tmp_path: Path) -> None:
    out, scn = planned(tmp_path, "allow_wait = true")
    doc = json.loads((out / "mission.plan").read_text())
    _check_plan_schema(doc)
    items = doc["mission"]["items"]
    points, waits, speed = flown_schedule(items)
    assert waits.sum() > 0 and speed == 10.0
    # flown as the autopilot reads it, the mission is clear of the closure; without its holds
    # it flies into it
    assert time_depth(scn, points, waits, speed) <= TIME_TOL
    assert time_depth(scn, points, np.zeros_like(waits), speed) > 1.0
    schedule = doc["uavplan"]["schedule"]
    assert schedule["waits_s"] == pytest.approx(list(waits))
    plan = json.loads((out / "plan.json").read_text())
    assert schedule["arrival_s"] == pytest.approx(plan["flown"]["times"][-1], rel=0.01)
    # MAVSDK's mission_raw importer and pymavlink read the same items, holds and speed
    from pymavlink import mavwp

    loader = mavwp.MAVWPLoader()
    assert loader.load(str(out / "mission.waypoints")) == len(items) + 1
    for k, it in enumerate(items, start=1):
        w = loader.wp(k)
        assert (w.command, w.frame) == (it["command"], it["frame"])
        assert [w.param1, w.param2] == pytest.approx([v or 0.0 for v in it["params"][:2]])
    pytest.importorskip("mavsdk")
    got = mavsdk_import(out / "mission.plan")["mission"]
    assert [i["command"] for i in got] == [it["command"] for it in items]
    assert [i["param1"] for i in got] == pytest.approx([it["params"][0] for it in items])
    assert [i["param2"] for i in got] == pytest.approx([it["params"][1] for it in items])


def test_a_slower_speed_is_a_change_speed_item_before_the_first_leg(tmp_path: Path) -> None:
    out, scn = planned(tmp_path, "min_speed = 4")
    doc = json.loads((out / "mission.plan").read_text())
    _check_plan_schema(doc)
    items = doc["mission"]["items"]
    assert [it["command"] for it in items[:2]] == [CMD_TAKEOFF, CMD_CHANGE_SPEED]
    points, waits, speed = flown_schedule(items)
    assert not waits.any() and 4.0 <= speed < 10.0
    assert doc["uavplan"]["schedule"]["speed_m_s"] == speed
    assert time_depth(scn, points, waits, speed) <= TIME_TOL
    assert time_depth(scn, points, waits, 10.0) > 1.0  # at the cruise speed it is not clear
    pytest.importorskip("mavsdk")
    got = mavsdk_import(out / "mission.plan")["mission"]
    assert (got[1]["command"], got[1]["param1"], got[1]["param2"]) == pytest.approx(
        (CMD_CHANGE_SPEED, 1.0, speed))


def test_geojson_and_kml_carry_the_schedule(tmp_path: Path) -> None:
    out, _ = planned(tmp_path, "allow_wait = true")
    schedule = json.loads((out / "mission.plan").read_text())["uavplan"]["schedule"]
    path = json.loads((out / "path.geojson").read_text())["features"][0]["properties"]
    assert path["times_s"] == schedule["times_s"] and path["waits_s"] == schedule["waits_s"]
    assert path["speed_m_s"] == 10.0 and len(path["times"]) == len(path["times_s"])
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    placemark = ET.parse(out / "path.kml").getroot().findall(".//k:Placemark", ns)[0]
    data = {d.get("name"): d.find("k:value", ns).text
            for d in placemark.findall("k:ExtendedData/k:Data", ns)}
    assert [float(v) for v in data["waits_s"].split()] == schedule["waits_s"]
    assert [float(v) for v in data["times_s"].split()] == schedule["times_s"]
    assert float(data["speed_m_s"]) == 10.0
    span = placemark.find("k:TimeSpan", ns)
    assert span.find("k:begin", ns).text == path["times"][0]
    assert span.find("k:end", ns).text == path["times"][-1]
    # KML 2.2 orders a Feature's children: name, TimeSpan, styleUrl, ExtendedData, geometry
    tags = [child.tag.split("}")[1] for child in placemark]
    assert tags == ["name", "TimeSpan", "styleUrl", "ExtendedData", "LineString"]
    # another speed than the schedule's would fly into the closure: refused, naming the flag
    r = run_cli("export", str(out / "plan.json"), "--format", "plan", "--speed", "7",
                "--home-altitude", "300", "--origin", f"{ORIGIN[0]},{ORIGIN[1]}", "--out",
                str(tmp_path / "again"))
    assert r.returncode == 2 and "--speed: 7 m/s is not the 10 m/s" in r.stderr, r.stderr


def test_a_fixed_wing_that_must_hover_is_refused(tmp_path: Path) -> None:
    scn = tmp_path / "crossing.toml"
    scn.write_text(CROSSING.format(vehicle="allow_wait = true"))
    r = run_cli("plan", str(scn), "--iterations", "20", "--out", str(tmp_path / "o"),
                "--export", "plan", "--origin", f"{ORIGIN[0]},{ORIGIN[1]}", "--vehicle",
                "fixed-wing", "--home-altitude", "300")
    assert r.returncode == 3, r.stderr
    lines = [line for line in r.stderr.strip().splitlines()
             if not line.startswith("uavplan: compiling")]  # a fresh install's one notice
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert "a fixed-wing cannot" in lines[0] and "min_speed/max_speed" in lines[0]
    assert not (tmp_path / "o" / "mission.plan").exists()
