"""`uavplan replan` and replan(): a continuation from a state in flight with a pop-up zone,
checked independently of the planner (shapely for the zones, the turn and climb limits by
hand), read back by export, and the refusals and the fallback through the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from helpers import assert_user_error, run_main

from uavplan.model.scenario_file import load_scenario
from uavplan.planning.planfile import read_plan
from uavplan.planning.replan import FlightState, replan, state_at

#: A pop-up restriction across jacksboro-airspace's default route (lon, lat), about 8 minutes
#: into the flight.
POPUP = {"type": "FeatureCollection", "features": [{
    "type": "Feature", "properties": {"name": "pop-up"},
    "geometry": {"type": "Polygon", "coordinates": [[[-84.235, 36.603], [-84.215, 36.603],
                                                     [-84.215, 36.612], [-84.235, 36.612],
                                                     [-84.235, 36.603]]]}}]}


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    """jacksboro-airspace's default plan, and the pop-up zone file beside it."""
    folder = tmp_path_factory.mktemp("replan")
    proc = run_main("plan", "jacksboro-airspace", "--out", folder / "base")
    assert proc.returncode == 0, proc.stderr
    (folder / "popup.geojson").write_text(json.dumps(POPUP))
    return folder


def _turn_ok(points: np.ndarray, radius: float) -> bool:
    """Every interior vertex's turn fits: min(adjacent legs)/2 ≥ r·tan(Δψ/2) (horizontal)."""
    d = np.diff(points[:, :2], axis=0)
    legs = np.hypot(*d.T)
    keep = legs > 1e-9
    d, legs = d[keep], legs[keep]
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)
    need = radius * np.tan(turn / 2)
    return bool(np.all(np.minimum(legs[:-1], legs[1:]) / 2 >= need - 1e-6))


def test_state_at_follows_the_flown_path(base) -> None:
    plan = read_plan(base / "base" / "plan.json")
    points = plan.flown.points
    state = state_at(plan, 0.0)
    assert np.allclose(state.position, points[0])
    first = points[1] - points[0]
    assert state.heading == pytest.approx(math.atan2(first[1], first[0]))
    later = state_at(plan, 200.0)
    travelled = 200.0 * plan.scenario.speed
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    k = int(np.searchsorted(np.cumsum(seg), travelled))
    assert np.linalg.norm(np.asarray(later.position) - points[k]) <= seg[k] + 1e-6


def test_replan_avoids_the_popup_zone_from_the_current_heading(base, tmp_path) -> None:
    out = tmp_path / "r"
    # a generous deadline: this checks the continuation, not the deadline (a loaded machine)
    proc = run_main("replan", base / "base" / "plan.json", "--at", "200", "--add",
                    base / "popup.geojson", "--out", out, "--json", "--time-limit", "10")
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "plan.json").read_text())
    record = data["replan"]
    assert record["feasible"] and data["feasible"]
    # start-up and the reading of the added file are reported apart from the replan's own time
    assert record["startup_s"] > 0 and record["read_s"] > 0
    assert data["time_s"] == record["time_s"] < 10.0
    scn = load_scenario("jacksboro-airspace")
    points = np.array(data["flown"]["points"])
    assert np.allclose(points[0], record["state"]["position"], atol=1e-6)
    assert np.allclose(points[-1], scn.goal, atol=1e-6)
    # heading continuity: the first leg leaves along the state's heading
    heading = math.radians(90.0 - record["state"]["heading_deg"])
    first = points[1, :2] - points[0, :2]
    gap = (math.atan2(first[1], first[0]) - heading + math.pi) % (2 * math.pi) - math.pi
    assert abs(gap) <= 1e-9
    radius = scn.constraints.min_turn_radius
    assert _turn_ok(points, radius)
    climb = np.degrees(np.arctan2(np.abs(np.diff(points[:, 2])),
                                  np.hypot(*np.diff(points[:, :2], axis=0).T)))
    assert climb.max() <= scn.constraints.max_climb_deg + 1e-6
    # the pop-up zone, independently: its local polygon from the continuation scenario
    cont = read_plan(out / "plan.json").scenario
    popup = [z for z in cont.zones if z.name == "pop-up"]
    assert len(popup) == 1
    route = shapely.LineString(points[:, :2])
    for zone in cont.zones:
        if zone.floor is None and zone.top is None:
            assert route.intersection(shapely.Polygon(zone.polygon)).length < 1e-6, zone.name
    assert record["time_s"] == data["time_s"] > 0
    # the original route does cross the pop-up zone: the replan had something to avoid
    old = np.array(json.loads((base / "base" / "plan.json").read_text())["flown"]["points"])
    assert shapely.LineString(old[:, :2]).intersects(shapely.Polygon(popup[0].polygon))


def test_replan_output_exports_and_reads_back(base, tmp_path) -> None:
    out = tmp_path / "r"
    assert run_main("replan", base / "base" / "plan.json", "--at", "300", "--add",
                    base / "popup.geojson", "--out", out, "--time-limit", "10").returncode == 0
    again = read_plan(out / "plan.json")
    assert again.feasible
    proc = run_main("export", out / "plan.json", "--format", "plan,geojson")
    assert proc.returncode == 0, proc.stderr
    assert (out / "mission.plan").is_file() and (out / "path.geojson").is_file()


def test_no_continuation_reports_the_fallback(base, tmp_path) -> None:
    """A closed ring of restricted airspace around the goal: no feasible continuation; exit 3
    and the loiter fallback beside the state, clear of every zone."""
    scn = load_scenario("jacksboro-airspace")
    from uavplan.terrain.wgs84 import local_to_geodetic

    gx, gy = scn.goal[:2]

    def lon_lat(ring):
        xy = np.array(ring, dtype=float)
        lat, lon, _ = local_to_geodetic(xy[:, 0], xy[:, 1], np.zeros(len(xy)), scn.origin)
        coords = [[float(b), float(a)] for a, b in zip(lat, lon, strict=True)]
        return coords + coords[:1]

    outer = [(gx - 900, gy - 900), (gx + 900, gy - 900), (gx + 900, gy + 900), (gx - 900, gy + 900)]
    hole = [(gx - 300, gy - 300), (gx - 300, gy + 300), (gx + 300, gy + 300), (gx + 300, gy - 300)]
    zone = {"type": "FeatureCollection", "features": [{
        "type": "Feature", "properties": {"name": "goal closed"},
        "geometry": {"type": "Polygon", "coordinates": [lon_lat(outer), lon_lat(hole)]}}]}
    (tmp_path / "closed.geojson").write_text(json.dumps(zone))
    proc = run_main("replan", base / "base" / "plan.json", "--at", "100", "--add",
                    tmp_path / "closed.geojson", "--time-limit", "0.5", "--json")
    assert proc.returncode == 3
    out = json.loads(proc.stdout)
    assert not out["replan"]["feasible"]
    fallback = out["replan"]["fallback"]
    assert fallback["kind"] == "loiter" and fallback["radius"] == scn.constraints.min_turn_radius
    assert fallback["feasible"], fallback["why"]
    assert "no feasible continuation" in proc.stderr and "loiter" in proc.stderr


def test_the_replan_deadline_is_its_own(base) -> None:
    """replan() takes its whole deadline from the call: the wall time it reports stays near it
    (loosely here; bench/replan.py measures the overrun distribution)."""
    plan = read_plan(base / "base" / "plan.json")
    result = replan(plan, state_at(plan, 200.0), (base / "popup.geojson",), time_limit=0.5)
    assert result.time_s <= 2 * 0.5
    assert result.attempts >= 1


def test_hover_fallback_of_a_multirotor_inside_a_zone() -> None:
    """Without a turn radius the fallback is to hover: feasible in the clear, not inside a
    zone (Restricted area R-1 of jacksboro-airspace), at the state's position."""
    from dataclasses import replace

    from uavplan.planning.replan import safe_fallback

    scn = load_scenario("jacksboro-airspace")
    hover = replace(scn, constraints=replace(scn.constraints, min_turn_radius=0.0))
    inside = replace(hover, start=(1000.0, 3200.0, 500.0))
    fb = safe_fallback(inside, FlightState(inside.start, 0.0, 10.0))
    assert fb.kind == "hover" and not fb.feasible and "inside a no-fly zone" in fb.why
    clear = safe_fallback(hover, FlightState(hover.start, 0.0, 10.0))
    assert clear.kind == "hover" and clear.feasible and clear.center == hover.start


@pytest.mark.parametrize("args, fragments", [
    (("--at", "100000"), ("--at", "after the arrival")),
    (("--at", "10", "--from", "36.6,-84.2,500,10"), ("exactly one of --at",)),
    ((), ("exactly one of --at",)),
    (("--at", "10", "--add", "missing.geojson"), ("--add", "missing.geojson")),
    (("--at", "10", "--time-limit", "nan"), ("--time-limit",)),
    (("--from", "36.6,-84.2,10"), ("--from", "4 finite numbers")),
])
def test_bad_replan_input_exits_2_with_one_line(base, args, fragments) -> None:
    proc = run_main("replan", base / "base" / "plan.json", *args)
    assert_user_error(proc, *fragments)


def test_flight_state_heading_is_reported_clockwise_from_north() -> None:
    assert FlightState((0.0, 0.0), math.pi / 2, 0.0).to_dict()["heading_deg"] == pytest.approx(0)
    assert FlightState((0.0, 0.0), 0.0, 0.0).to_dict()["heading_deg"] == pytest.approx(90)


def test_a_timed_scenario_continues_on_its_clock(tmp_path) -> None:
    """jacksboro-traffic (timed zones, a moving threat, intents): the continuation departs at
    the state's time on the plan's clock, is feasible against the timed airspace from there,
    and exports its own F3548 intent."""
    base = tmp_path / "base"
    assert run_main("plan", "jacksboro-traffic", "--out", base).returncode == 0
    (tmp_path / "popup.geojson").write_text(json.dumps(POPUP))
    out = tmp_path / "r"
    # a generous deadline: this checks the clock, not the deadline (on a loaded machine the
    # default 1 s of wall time can be too little CPU for this timed scenario)
    proc = run_main("replan", base / "plan.json", "--at", "300", "--add",
                    tmp_path / "popup.geojson", "--out", out, "--export", "intent",
                    "--time-limit", "10")
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "plan.json").read_text())
    first = json.loads((base / "plan.json").read_text())["departure"]
    from datetime import datetime

    shift = (datetime.fromisoformat(data["departure"].replace("Z", "+00:00"))
             - datetime.fromisoformat(first.replace("Z", "+00:00"))).total_seconds()
    assert shift == pytest.approx(300.0)
    assert data["feasible"] and all(v == 0 for v in data["flown"]["violations"].values())
    assert json.loads((out / "intent.json").read_text())["volumes"]


def test_nothing_new_in_the_way_the_continuation_is_the_remaining_route(base, tmp_path) -> None:
    """Without a new zone across it, the replan keeps the rest of the route exactly (the state,
    then the flown path's later knots), through the command line and read back."""
    from uavplan.planning.replan import remaining_route

    plan = read_plan(base / "base" / "plan.json")
    state = state_at(plan, 200.0)
    rest = remaining_route(plan, state)
    points = np.asarray(plan.flown.points)
    assert np.allclose(rest[0], state.position) and np.array_equal(rest[-1], points[-1])
    assert len(rest) < len(points)  # the knots already flown are gone
    result = replan(plan, state, (), time_limit=1.0)
    assert result.feasible and result.attempts == 0
    assert np.array_equal(result.continuation.flown.points, rest)
    out = tmp_path / "r"
    proc = run_main("replan", base / "base" / "plan.json", "--at", "200", "--out", out)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "plan.json").read_text())
    assert data["flown"]["source"] == "remaining"
    assert np.allclose(np.array(data["flown"]["points"]), rest, atol=1e-9)


def test_a_blocked_remaining_route_seeds_the_new_plan(base) -> None:
    """With the pop-up zone across it, the remaining route is not kept; it is the first seed of
    the attempt that replaced it."""
    plan = read_plan(base / "base" / "plan.json")
    result = replan(plan, state_at(plan, 200.0), (base / "popup.geojson",), time_limit=10.0)
    assert result.feasible and result.attempts >= 1
    assert result.continuation.flown.source != "remaining"
    if result.continuation.flown.source != "rejoin":  # planned: the route was its first seed
        seed_note = [s.note for s in result.continuation.stages if s.name == "seed"][0]
        assert seed_note.split(": ", 1)[1].startswith("given"), seed_note
