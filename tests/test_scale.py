"""Right answers at real scale and inside concave areas, through the command line: a real
concave competition fence (ArduPilot's Outback Challenge 2016 fence at Dalby), real national
restriction zones (Finland's P/R areas and airport zones), a generated national file (thousands
of zones across 500 km, seeded), a deadline with many zones. Every route is checked with
shapely: it enters no zone, stays in the area, and is no longer than 1.01 × the shortest path
computed independently (a shapely visibility graph)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import shapely
from helpers import run_cli
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import LineString, Polygon

from bench.scale import national_zones, write_case, write_rings
from uavplan.airspace.geodesic import shortest_path
from uavplan.model.scenario_file import load_scenario
from uavplan.terrain.wgs84 import geodetic_to_local

DATA = Path(__file__).parent / "data"


def shortest_among(start, goal, obstacles: list[Polygon], region: Polygon | None,
                   bound: float) -> float:
    """The shortest path from start to goal around the obstacles inside the region (a
    visibility graph over the obstacles' convex corners within the ellipse of ``bound`` and
    the region's corners; shapely tests, Dijkstra)."""
    s, g = np.asarray(start, float), np.asarray(goal, float)
    nodes = [s, g]
    for p in obstacles:
        p = shapely.geometry.polygon.orient(p)
        if p.distance(shapely.Point(s)) + p.distance(shapely.Point(g)) > bound:
            continue
        ring = np.asarray(p.exterior.coords)[:-1]
        u, v = ring - np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0) - ring
        turn = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        nodes += list(ring[turn > 0])
    if region is not None:
        for ring in (region.exterior, *region.interiors):
            nodes += list(np.asarray(ring.coords)[:-1])
    pts = np.array(nodes)
    i, j = np.triu_indices(len(pts), k=1)
    lines = shapely.linestrings(np.stack([pts[i], pts[j]], axis=1))
    bad = np.zeros(len(lines), dtype=bool)
    if obstacles:
        tree = shapely.STRtree([p.buffer(-1e-6) for p in obstacles])
        bad[tree.query(lines, predicate="intersects")[0]] = True
    if region is not None:
        bad |= ~shapely.covers(region.buffer(1e-6), lines)
    keep = ~bad
    graph = csr_matrix((shapely.length(lines[keep]), (i[keep], j[keep])), shape=(len(pts),) * 2)
    return float(dijkstra(graph, directed=False, indices=0)[1])


def clear(points, obstacles: list[Polygon], region: Polygon | None) -> bool:
    """The route enters no obstacle's interior and does not leave the region."""
    line = LineString(points)
    if region is not None and not region.buffer(1e-6).covers(line):
        return False
    return not any(p.buffer(-1e-6).intersects(line) for p in obstacles)


def plan_json(tmp_path: Path, scenario: Path, *extra: str) -> dict:
    """`uavplan plan SCENARIO --out DIR --export plan`: exit 0, the plan.json."""
    out = tmp_path / "out"
    proc = run_cli("plan", scenario, "--out", out, "--export", "plan", *extra)
    assert proc.returncode == 0, proc.stderr[-800:]
    return json.loads((out / "plan.json").read_text(encoding="utf-8"))


def dalby_scenario(tmp_path: Path) -> Path:
    """The Dalby OBC 2016 fence (its return point first, its closing vertex last) as the
    flight area; start and goal at the two ends of its hook, the straight line between them
    outside the fence."""
    rows = [line.split() for line in (DATA / "ardupilot-dalby-obc2016-fence.txt").read_text(
        encoding="utf-8").splitlines()]
    ring = ", ".join(f"[{lat}, {lon}]" for lat, lon in rows[1:-1])
    path = tmp_path / "dalby.toml"
    path.write_text(f'coordinates = "wgs84"\nstart = [-27.2775, 151.3380]\n'
                    f'goal = [-27.3320, 151.3765]\narea = [{ring}]\n', encoding="utf-8")
    return path


def test_a_concave_competition_fence_is_an_obstacle_for_info_and_plan(tmp_path) -> None:
    """`info` gives the shortest path inside the fence as exact (2.25 × the straight line,
    which leaves the fence), equal to shapely's; `plan` is feasible, stays inside, and flies
    within 1.01 × of it."""
    path = dalby_scenario(tmp_path)
    scn = load_scenario(path)
    fence = Polygon(scn.area_polygon)
    straight = LineString([scn.start, scn.goal])
    assert not fence.covers(straight)
    best = shortest_among(scn.start, scn.goal, [], fence, np.inf)
    proc = run_cli("info", path, "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["geodesic_kind"].startswith("exact")  # (and says the zone margin)
    assert abs(info["geodesic_length"] - best) <= 1e-6 * best
    assert info["geodesic_length"] > 2 * info["straight_length"]
    plan = plan_json(tmp_path, path)
    assert plan["feasible"]
    assert clear(plan["flown"]["points"], [], fence)
    assert plan["flown"]["path_length"] <= 1.01 * best


def test_a_holed_area_keeps_the_geodesic_out_of_its_hole() -> None:
    """An area with a hole across the straight line: the geodesic goes round the hole, inside
    the area, at shapely's shortest length."""
    outer = [(0, 0), (100, 0), (100, 60), (0, 60)]
    hole = [(40, 10), (40, 50), (60, 50), (60, 10)]
    geo = shortest_path((10, 30), (90, 30), [], [], area=[outer, hole])
    region = Polygon(outer, [hole])
    best = shortest_among((10, 30), (90, 30), [], region, np.inf)
    assert geo.exact and abs(geo.length - best) <= 1e-9 * best
    assert clear(geo.points, [], region)


def finland_zones(origin: tuple[float, float]) -> list[Polygon]:
    """Every zone of the two Finnish files, in the local frame about origin."""
    out = []
    for name in ("finland-restriction-zones-dronemap.geojson",
                 "finland-airport-zones-dronemap.geojson"):
        data = json.loads((DATA / name).read_text(encoding="utf-8"))
        for feature in data["features"]:
            rings = []
            for ring in feature["geometry"]["coordinates"]:
                lon, lat = np.asarray(ring, dtype=float).T
                x, y, _ = geodetic_to_local(lat, lon, np.zeros_like(lat), origin)
                rings.append(np.c_[x, y])
            out.append(Polygon(rings[0], rings[1:]))
    return out


def test_national_restriction_zones_only_the_relevant_enter_and_the_route_is_shortest(
        tmp_path) -> None:
    """Finland's 51 P/R areas and 48 airport zones (10 000 vertices), a 6.5 km flight across
    Helsinki: `info` says 99 read, 3 relevant; the plan is feasible, clear of every zone of
    the files, and within 1.01 × the shortest path among all of them (shapely)."""
    path = tmp_path / "helsinki.toml"
    path.write_text(f'coordinates = "wgs84"\nstart = [60.1905, 24.8600]\n'
                    f'goal = [60.1700, 24.9700]\nzones = ['
                    f'"{DATA / "finland-restriction-zones-dronemap.geojson"}", '
                    f'"{DATA / "finland-airport-zones-dronemap.geojson"}"]\n', encoding="utf-8")
    proc = run_cli("info", path)
    assert proc.returncode == 0, proc.stderr
    assert "99 read, 3 relevant" in proc.stdout
    plan = plan_json(tmp_path, path)
    assert plan["feasible"] and "96 left out" in plan["notes"]["zones"]
    scn = load_scenario(path)
    zones = finland_zones(scn.origin)
    flown = plan["flown"]["points"]
    assert clear(flown, zones, None)
    best = shortest_among(scn.start, scn.goal, zones, None, plan["flown"]["path_length"])
    assert best < plan["flown"]["path_length"] <= 1.01 * best


def national_file(tmp_path: Path, zones: int, near: int, seed: int = 3) -> Path:
    """A generated national GeoJSON (zones across 500 km, ``near`` of them by a 6 km flight)
    and its scenario."""
    rings, start, goal = national_zones(seed, zones, (6, 30), near, 6.0)
    return write_rings(tmp_path, "national", rings, start, goal)


def test_a_national_file_plans_on_the_zones_near_the_flight(tmp_path) -> None:
    """2 000 zones across 500 km (about 36 000 vertices), 50 by the flight: the default area
    is a few km wide (not the country), only the zones touching it are kept, and the plan is
    feasible, clear of every zone and within 1.01 × shapely's shortest path."""
    path = national_file(tmp_path, 2000, 50)
    scn = load_scenario(path)
    (x0, x1), (y0, y1) = scn.area
    assert max(x1 - x0, y1 - y0) < 20_000
    assert scn.dropped_zones > 1900 and len(scn.zones) + scn.dropped_zones == 2050
    plan = plan_json(tmp_path, path)
    assert plan["feasible"]
    data = json.loads((tmp_path / "national.geojson").read_text(encoding="utf-8"))
    zones = []
    for feature in data["features"]:
        lon, lat = np.asarray(feature["geometry"]["coordinates"][0], dtype=float).T
        x, y, _ = geodetic_to_local(lat, lon, np.zeros_like(lat), scn.origin)
        zones.append(Polygon(np.c_[x, y]))
    flown = plan["flown"]["points"]
    assert clear(flown, zones, None)
    best = shortest_among(scn.start, scn.goal, zones, None, plan["flown"]["path_length"])
    assert plan["flown"]["path_length"] <= 1.01 * best


def test_a_time_limit_holds_with_many_zones(tmp_path) -> None:
    """`--time-limit 2` beside 300 zones near the flight: the pipeline's wall time stays
    within 20 % of the limit (the seed geodesic gives up at its share), and the whole command
    (load, plan, figure) ends soon after."""
    path = national_file(tmp_path, 10, 300, seed=5)
    started = time.perf_counter()
    out = tmp_path / "out"
    proc = run_cli("plan", path, "--out", out, "--time-limit", "2")
    assert proc.returncode in (0, 3), proc.stderr[-800:]
    plan = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert plan["time_s"] <= 2.4
    assert time.perf_counter() - started < 60


def test_a_time_limit_holds_beside_one_zone_of_100_000_vertices(tmp_path) -> None:
    """`--time-limit 0.5` beside bench/scale.py's big-ring (one meandering zone of 99 999
    vertices across the flight): the tangent pairs of its ~14 000 corners, one kernel call of
    ~0.45 s before, are sought in blocks with the deadline checked between them, so the
    pipeline's wall time stays within 20 % of the limit."""
    scenario = write_case(tmp_path, "big-ring")
    out = tmp_path / "out"
    proc = run_cli("plan", scenario, "--out", out, "--time-limit", "0.5")
    assert proc.returncode in (0, 3), proc.stderr[-800:]
    plan = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert plan["time_s"] <= 0.6
