"""Flight metrics: every figure against an independent brute-force computation (dense sampling,
shapely, a loop over vertices) on real plans of the built-in scenarios, and on hand-made paths
whose answers are known."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from helpers import approx_values
from shapely.geometry import LineString, Polygon

from uavplan.airspace.zones import oriented
from uavplan.model.cost import CostModel
from uavplan.model.scenario import Constraints, Scenario, Threat, Zone
from uavplan.model.scenario_file import load_scenario
from uavplan.planning.metrics import FlightMetrics, flight_metrics
from uavplan.planning.planfile import read_plan
from uavplan.planning.planner import plan
from uavplan.terrain.ground import FlatTerrain

SCENARIOS = ("paper-2d", "paper-3d", "jacksboro", "jacksboro-airspace")
KEYS = ["flight_time_s", "min_clearance_m", "max_climb_deg", "min_turn_radius_m",
        "min_zone_distance_m"]


@pytest.fixture(scope="module", params=SCENARIOS)
def planned(request: pytest.FixtureRequest):
    """A small-budget plan of each built-in scenario."""
    return plan(request.param, seed=3, population=20, iterations=5)


def dense(points: np.ndarray, step: float) -> np.ndarray:
    """The path sampled every ``step`` metres or finer (every segment's ends included)."""
    parts = []
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / step)) + 1)
        parts.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return np.vstack(parts)


def brute_turn_radius(points: np.ndarray) -> float | None:
    """Eq. 6's radius at every corner by a plain loop: drop segments without horizontal length
    from the headings, merge collinear runs into legs, then min(L_b, L_a)/2 / tan(Δψ/2)."""
    legs: list[float] = []  # lengths of the straight runs
    turns: list[float] = []  # heading change between leg k and k + 1
    heading = None
    for a, b in zip(points[:-1], points[1:], strict=True):
        length = float(np.linalg.norm(b - a))
        dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
        if math.hypot(dx, dy) <= 1e-9:  # no heading: it belongs to the current leg
            if legs:
                legs[-1] += length
            else:
                legs.append(length)
            continue
        h = math.atan2(dy, dx)
        if heading is None:
            if legs:
                legs[-1] += length
            else:
                legs.append(length)
        else:
            change = abs((h - heading + math.pi) % (2 * math.pi) - math.pi)
            if change > 1e-9:
                turns.append(min(change, math.pi - 1e-9))
                legs.append(length)
            else:
                legs[-1] += length
        heading = h
    if not turns:
        return None
    return min(min(legs[k], legs[k + 1]) / 2 / math.tan(turns[k] / 2) for k in range(len(turns)))


def brute_zone_distance(scenario: Scenario, points: np.ndarray) -> float | None:
    """The closest approach by other means: round threats by dense sampling; polygon zones
    unbounded in altitude by shapely (the horizontal distance when clear, minus the sampled
    depth inside); prisms with a floor or top by the exact distance to the prism at samples
    every metre (at most 0.5 m above the true distance)."""
    found = []
    q = dense(points, 0.05 if scenario.dim == 2 else 1.0)
    for t in scenario.threats:
        w = len(t.center)
        found.append(float(np.min(np.linalg.norm(q[:, :w] - np.array(t.center), axis=1))
                           - t.radius))
    for zone in scenario.zones:
        polygon = Polygon(zone.polygon, zone.holes)
        inside = shapely.contains_xy(polygon, q[:, 0], q[:, 1])
        flat = shapely.distance(polygon.boundary, shapely.points(q[:, :2]))
        if scenario.dim == 2 or (zone.floor is None and zone.top is None):
            line = LineString(points[:, :2])
            if line.intersects(polygon) and inside.any():
                found.append(-float(flat[inside].max()))
            else:
                found.append(float(line.distance(polygon)))
            continue
        floor = -np.inf if zone.floor is None else zone.floor
        top = np.inf if zone.top is None else zone.top
        dz = np.maximum(np.maximum(floor - q[:, 2], q[:, 2] - top), 0.0)
        assert not (inside & (dz == 0)).any(), "the plans stay out of the prisms"
        found.append(float(np.min(np.hypot(np.where(inside, 0.0, flat), dz))))
    return min(found) if found else None


def brute_clearance(scenario: Scenario, points: np.ndarray) -> float:
    """The lowest z − ground at samples every 5 mm along the path (over a raster the sampled
    minimum misses the true one by up to the slope change at a cell edge × 2.5 mm; every 2 cm
    missed jacksboro's seed-3 plan by 1.1 mm)."""
    q = dense(points, 0.005)
    return float(np.min(q[:, 2] - scenario.ground.height(q[:, 0], q[:, 1])))


def test_metrics_of_real_plans_against_brute_force(planned) -> None:
    scenario = planned.scenario
    pts = planned.flown.points
    m = flight_metrics(scenario, pts)
    length = sum(float(np.linalg.norm(b - a)) for a, b in zip(pts[:-1], pts[1:], strict=True))
    assert m.flight_time_s == pytest.approx(length / scenario.speed, rel=1e-12)
    if scenario.name.startswith("jacksboro-airspace"):
        assert scenario.speed == 18  # [vehicle] speed
    if scenario.dim == 3:
        climbs = [math.degrees(math.atan2(abs(b[2] - a[2]), math.hypot(b[0] - a[0], b[1] - a[1])))
                  for a, b in zip(pts[:-1], pts[1:], strict=True)]
        assert m.max_climb_deg == pytest.approx(max(climbs), abs=1e-12)
    else:
        assert m.max_climb_deg is None  # no climb in 2D
    radius = brute_turn_radius(pts)
    assert (m.min_turn_radius_m is None) == (radius is None)
    if radius is not None:
        assert m.min_turn_radius_m == pytest.approx(radius, rel=1e-9)
    brute = brute_zone_distance(scenario.as_drawn(), pts)  # as drawn, as the metric
    if scenario.dim == 2:  # exact: the sampled distance to the disks is within 0.05 m above it
        assert m.min_zone_distance_m <= brute + 1e-9
        assert m.min_zone_distance_m == pytest.approx(brute, abs=2e-3)
    else:  # exact: the distance at samples every metre is at most 0.5 m above it
        assert brute - 0.5 <= m.min_zone_distance_m <= brute + 1e-6
    drawn = scenario.as_drawn()
    for k, zone in enumerate(drawn.zones):  # each polygon zone alone
        alone = replace(drawn, threats=(), zones=(zone,))
        got, want = flight_metrics(alone, pts).min_zone_distance_m, brute_zone_distance(alone, pts)
        assert got <= want + 1e-6, k
        if zone.floor is None and zone.top is None:  # exact (horizontal distance)
            assert got == pytest.approx(want, abs=1e-6), k
        else:  # exact distance to the prism; the samples every metre are ≤ 0.5 m above it
            assert got >= want - 0.5, k
    if scenario.dim == 2:
        assert m.min_clearance_m is None
    else:
        sampled = brute_clearance(scenario, pts)
        if scenario.name == "paper-3d":  # analytic peaks: a guaranteed lower bound, within 5 mm
            assert sampled - 5e-3 <= m.min_clearance_m <= sampled
        else:  # the raster: exact (the kernel's chord in pixel space is micrometres off)
            assert m.min_clearance_m == pytest.approx(sampled, abs=1e-3)
        assert m.min_clearance_m >= scenario.constraints.min_clearance - 1e-3  # feasible plans


def test_plan_carries_the_flown_paths_metrics(planned) -> None:
    out = planned.to_dict()
    assert list(out["metrics"]) == KEYS
    assert out["metrics"] == flight_metrics(planned.scenario, planned.flown.points).to_dict()
    json.dumps(out["metrics"], allow_nan=False)  # plain JSON: no inf or NaN


def test_turn_radius_agrees_with_the_cost_models_turn_rule(planned) -> None:
    """The cost's Eq. 6 holds for r_min just under the metric and fails just above it."""
    pts = planned.flown.points
    radius = flight_metrics(planned.scenario, pts).min_turn_radius_m
    assert radius is not None
    for factor, ok in ((1 - 1e-6, True), (1 + 1e-3, False)):
        scn = replace(planned.scenario,
                      constraints=replace(planned.scenario.constraints,
                                          min_turn_radius=radius * factor))
        assert (CostModel(scn).evaluate(pts[None]).violations["turn"][0] <= 1e-9) == ok


def test_read_plan_recomputes_the_metrics(tmp_path, planned) -> None:
    """plan.json's metrics are output only: a tampered value is not read back."""
    data = planned.to_dict()
    data["metrics"] = {k: -1.0 for k in KEYS}
    (tmp_path / "plan.json").write_text(json.dumps(data))
    again = read_plan(tmp_path / "plan.json")
    assert again.to_dict()["metrics"] == approx_values(planned.to_dict()["metrics"])


def flat_scenario(dim: int = 2, **changes) -> Scenario:
    """A bare scenario over a 200 m box (flat ground at 0 in 3D)."""
    start, goal = ((0.0, 0.0), (100.0, 50.0)) if dim == 2 else ((0.0, 0.0, 10.0),
                                                                 (100.0, 50.0, 10.0))
    return replace(Scenario("hand", start, goal, ((-100.0, 200.0), (-100.0, 200.0)),
                            waypoints=1, constraints=Constraints(ceiling=500.0),
                            terrain=FlatTerrain(0.0) if dim == 3 else None), **changes)


def test_right_angle_corner_gives_the_known_radius() -> None:
    """Legs 100 and 50 about a right angle: min(100, 50)/2 / tan(45°) = 25 m, whether the
    first leg is one segment or two collinear ones, or has a repeated waypoint."""
    scn = flat_scenario()
    for path in ([[0, 0], [100, 0], [100, 50]], [[0, 0], [40, 0], [100, 0], [100, 50]],
                 [[0, 0], [100, 0], [100, 0], [100, 50]]):
        assert flight_metrics(scn, np.array(path, float)).min_turn_radius_m == pytest.approx(25)
    # a 60° turn between legs 30 and 80: 15 / tan(30°)
    bend = np.array([[0, 0], [30, 0], [30 + 80 * math.cos(math.pi / 3),
                                        80 * math.sin(math.pi / 3)]])
    assert flight_metrics(scn, bend).min_turn_radius_m == pytest.approx(15 / math.tan(math.pi / 6))


def test_straight_path_has_no_turn_and_no_zone_distance() -> None:
    scn = flat_scenario()
    m = flight_metrics(scn, np.array([[0.0, 0.0], [50.0, 25.0], [100.0, 50.0]]))
    assert m.min_turn_radius_m is None and m.min_zone_distance_m is None
    assert m.min_clearance_m is None and m.max_climb_deg is None  # 2D: do not apply
    assert m.flight_time_s == pytest.approx(math.hypot(100, 50) / 15.0)
    assert flight_metrics(scn, np.array([[0.0, 0.0], [100.0, 50.0]]),
                          speed=5.0).flight_time_s == pytest.approx(math.hypot(100, 50) / 5)
    assert m.to_dict() == {"flight_time_s": m.flight_time_s, "min_clearance_m": None,
                           "max_climb_deg": None, "min_turn_radius_m": None,
                           "min_zone_distance_m": None}
    assert isinstance(m, FlightMetrics)
    with pytest.raises(ValueError, match="speed"):
        flight_metrics(scn, np.array([[0.0, 0.0], [1.0, 1.0]]), speed=0.0)
    with pytest.raises(ValueError, match="2 coordinates"):
        flight_metrics(scn, np.zeros((3, 3)))


def test_segment_through_a_disk_is_negative() -> None:
    """Through a disk of radius 10 at its centre: −10; passing 4 m outside: +4; any factor."""
    scn = flat_scenario(threats=(Threat((50.0, 0.0), 10.0, 0.0), Threat((50.0, 60.0), 5.0, 2.0)))
    through = np.array([[0.0, 0.0], [100.0, 0.0]])
    assert flight_metrics(scn, through).min_zone_distance_m == pytest.approx(-10)
    beside = np.array([[0.0, 14.0], [100.0, 14.0]])
    assert flight_metrics(scn, beside).min_zone_distance_m == pytest.approx(4)
    near_second = np.array([[0.0, 51.0], [100.0, 51.0]])  # 4 m from the factor-2 disk
    assert flight_metrics(scn, near_second).min_zone_distance_m == pytest.approx(4)


def test_cylinders_are_horizontal_and_spheres_3d() -> None:
    scn = flat_scenario(3, threats=(Threat((50.0, 0.0), 10.0, 1.0),
                                    Threat((50.0, 100.0, 10.0), 10.0, 1.0)))
    high = np.array([[0.0, 20.0, 300.0], [100.0, 20.0, 300.0]])  # 10 m beside the cylinder
    assert flight_metrics(scn, high).min_zone_distance_m == pytest.approx(10)
    over = np.array([[0.0, 100.0, 40.0], [100.0, 100.0, 40.0]])  # 30 m over the sphere's centre
    assert flight_metrics(scn, over).min_zone_distance_m == pytest.approx(20)


def test_polygon_zone_depth_distance_and_prism_gaps() -> None:
    square = Zone(oriented([(40, -20), (80, -20), (80, 20), (40, 20)]), name="sq")
    scn = flat_scenario(zones=(square,))
    through = np.array([[0.0, 0.0], [100.0, 0.0]])
    assert flight_metrics(scn, through).min_zone_distance_m == pytest.approx(-20)
    clear = np.array([[0.0, 30.0], [100.0, 30.0]])
    assert flight_metrics(scn, clear).min_zone_distance_m == pytest.approx(10)
    # a prism from 0 to 100 m: flying 20 m over its top right above it is 20 m away (not the
    # 20 m to its edges measured horizontally by signed_margin), and under a floor likewise
    prism = replace(square, floor=50.0, top=100.0)
    scn3 = flat_scenario(3, zones=(prism,))
    above = np.array([[50.0, 0.0, 120.0], [70.0, 0.0, 120.0]])
    assert flight_metrics(scn3, above).min_zone_distance_m == pytest.approx(20)
    below = np.array([[50.0, 0.0, 40.0], [70.0, 0.0, 40.0]])
    assert flight_metrics(scn3, below).min_zone_distance_m == pytest.approx(10)
    inside = np.array([[0.0, 0.0, 90.0], [100.0, 0.0, 90.0]])
    assert flight_metrics(scn3, inside).min_zone_distance_m == pytest.approx(-10)


def random_star(rng: np.random.Generator, center: tuple[float, float], radius: float,
                count: int, jag: float) -> np.ndarray:
    """A random star-shaped ring about a centre."""
    angle = np.sort(rng.uniform(0, 2 * np.pi, count))
    r = radius * (1 - jag * rng.uniform(0, 1, count))
    return np.asarray(center) + np.c_[r * np.cos(angle), r * np.sin(angle)]


def test_polygon_distance_against_shapely_on_random_zones_and_paths() -> None:
    """Random zones (convex; concave; concave with a hole) and random 2D paths: the metric is
    shapely's distance when the path stays out; inside, minus the depth, exact for convex zones
    and otherwise a lower bound of it (never deeper, here at least 70 % of it: median 1.00,
    least 0.75 over 200 trials). The sampled depth is up to 0.025 m short (0.05 m samples)."""
    rng = np.random.default_rng(11)
    inside = 0
    for trial in range(120):
        zones = []
        for k in range(3):
            c = tuple(rng.uniform(0, 100, 2))
            ext = random_star(rng, c, 15.0, 10, 0.5 if k else 0.0)  # jag 0: on a circle, convex
            holes = (oriented(random_star(rng, c, 3.0, 5, 0.2), ccw=False),) if k == 2 else ()
            zones.append(Zone(oriented(ext), holes, f"z{k}"))
        pts = rng.uniform(-20, 120, (int(rng.integers(2, 6)), 2))
        got = flight_metrics(flat_scenario(zones=tuple(zones)), pts).min_zone_distance_m
        want = brute_zone_distance(flat_scenario(zones=tuple(zones)), pts)
        if want >= 0:
            assert got == pytest.approx(want, abs=1e-9), trial
            continue
        inside += 1
        assert want - 0.03 <= got <= 0.7 * want, (trial, got, want)
        convex = flat_scenario(zones=tuple(zones[:1]))
        want = brute_zone_distance(convex, pts)
        if want < 0:
            assert flight_metrics(convex, pts).min_zone_distance_m == pytest.approx(want, abs=0.03)
    assert inside > 40


def test_prism_distance_against_samples_on_random_prisms_and_paths() -> None:
    """Random prisms (convex; concave; concave with a hole) with random floors and tops, and
    random 3D paths that stay out of them: the metric is the distance to the prism, at most the
    least over samples every 2 cm and within 1 cm of it (not the old lower bound, which could be
    far below: over a corner, diagonally, it took the larger of the horizontal and vertical
    gaps)."""
    rng = np.random.default_rng(5)
    measured = 0
    for trial in range(150):
        k = trial % 3
        c = tuple(rng.uniform(30, 70, 2))
        ext = random_star(rng, c, 15.0, 9, 0.5 if k else 0.0)
        holes = (oriented(random_star(rng, c, 3.0, 5, 0.2), ccw=False),) if k == 2 else ()
        floor, top = sorted(rng.uniform(0, 60, 2))
        zone = Zone(oriented(ext), holes, "z", floor=None if trial % 5 == 0 else floor,
                    top=None if trial % 7 == 0 else top)
        scn = flat_scenario(3, zones=(zone,))
        pts = np.column_stack([rng.uniform(0, 100, (3, 2)), rng.uniform(-20, 80, 3)])
        q = dense(pts, 0.02)
        polygon = Polygon(zone.polygon, zone.holes)
        flat = np.where(shapely.contains_xy(polygon, q[:, 0], q[:, 1]), 0.0,
                        shapely.distance(polygon.boundary, shapely.points(q[:, :2])))
        lo = -np.inf if zone.floor is None else zone.floor
        hi = np.inf if zone.top is None else zone.top
        want = float(np.min(np.hypot(flat, np.maximum(np.maximum(lo - q[:, 2], q[:, 2] - hi),
                                                      0.0))))
        if want <= 0.05:  # through the prism, or grazing it: the depth rule, tested elsewhere
            continue
        got = flight_metrics(scn, pts).min_zone_distance_m
        measured += 1
        assert want - 0.01 <= got <= want + 1e-9, (trial, got, want)
    assert measured > 60


def test_diagonal_gap_to_a_prism_corner_is_the_3d_distance() -> None:
    """A path passing 3 m out from a prism's edge and 4 m above its top is 5 m away (the old
    metric said 4: the larger of the two gaps)."""
    box = Zone(oriented(np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])), (),
               "box", floor=0.0, top=50.0)
    pts = np.array([[23.0, -10.0, 54.0], [23.0, 30.0, 54.0]])
    got = flight_metrics(flat_scenario(3, zones=(box,)), pts).min_zone_distance_m
    assert got == pytest.approx(5.0, abs=1e-12)


def test_clearance_over_flat_ground_and_through_a_valley() -> None:
    """Flat ground: the lowest end. The jacksboro DEM along a 12 km segment over ridges and
    through the ground: the exact clearance is at most the lowest of samples every 5 cm and
    within their error (slope × spacing) of it, and not at a vertex."""
    scn = flat_scenario(3)
    pts = np.array([[0.0, 0.0, 30.0], [50.0, 0.0, 12.5], [100.0, 50.0, 40.0]])
    assert flight_metrics(scn, pts).min_clearance_m == pytest.approx(12.5)
    jacks = load_scenario("jacksboro")
    for z in (1100.0, 700.0):
        line = np.array([[-6000.0, 0.0, z], [6000.0, 0.0, z]])
        got = flight_metrics(jacks, line).min_clearance_m
        q = dense(line, 0.05)
        want = float(np.min(q[:, 2] - jacks.ground.height(q[:, 0], q[:, 1])))
        assert want - 0.02 <= got <= want + 1e-4, (z, got, want)
    ends = line[:, 2] - jacks.ground.height(line[:, 0], line[:, 1])
    assert got < ends.min() - 1.0  # the lowest point is inside the segment


def test_plan_command_prints_the_metrics_in_text_and_json(tmp_path) -> None:
    """`uavplan plan`: the JSON key metrics and plan.json's are the flown path's; the text
    output has them on one line with the cruise speed."""
    from helpers import run_main

    args = ("plan", "jacksboro-airspace", "--population", "10", "--iterations", "2",
            "--seed", "4")
    proc = run_main(*args, "--json", "--out", tmp_path)
    assert proc.returncode in (0, 3), proc.stderr
    out = json.loads(proc.stdout)
    scn = load_scenario("jacksboro-airspace")
    want = flight_metrics(scn, np.array(out["flown"]["points"])).to_dict()
    assert out["metrics"] == approx_values(want)
    saved = json.loads((tmp_path / "plan.json").read_text())
    assert saved["metrics"] == out["metrics"]
    text = run_main(*args)
    (row,) = [ln for ln in text.stdout.splitlines() if ln.startswith("metrics ")]
    m = out["metrics"]
    assert row == (f"metrics      flight {m['flight_time_s']:.1f} s at 18 m/s, min clearance"
                   f" {m['min_clearance_m']:.2f} m, max climb {m['max_climb_deg']:.2f}°,"
                   f" tightest turn radius {m['min_turn_radius_m']:.2f} m, closest no-fly"
                   f" boundary {m['min_zone_distance_m']:.2f} m")
    flat = run_main("plan", "paper-2d", "--population", "10", "--iterations", "2")
    (row,) = [ln for ln in flat.stdout.splitlines() if ln.startswith("metrics ")]
    assert "clearance" not in row and "climb" not in row and " at 15 m/s" in row


def test_evaluate_command_reports_the_paths_metrics(tmp_path) -> None:
    """`uavplan evaluate`: the metrics of the given path (JSON key metrics, one text line);
    a path through a disk has a negative closest no-fly distance."""
    from helpers import run_main

    path = tmp_path / "p.csv"
    path.write_text("x,y\n0,0\n40,20\n70,40\n80,100\n")
    proc = run_main("evaluate", "paper-2d", "--path", path, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    points = np.array([[0, 0], [40, 20], [70, 40], [80, 100]], dtype=float)
    want = flight_metrics(load_scenario("paper-2d"), points).to_dict()
    assert out["metrics"] == approx_values(want)
    assert out["metrics"]["min_zone_distance_m"] < 0 and not out["feasible"]
    text = run_main("evaluate", "paper-2d", "--path", path)
    (row,) = [ln for ln in text.stdout.splitlines() if ln.startswith("metrics ")]
    assert f"flight {want['flight_time_s']:.1f} s at 15 m/s" in row


def test_evaluate_measures_the_3d_distance_past_a_prism_corner(tmp_path) -> None:
    """`uavplan evaluate` on a 3D path passing 3 m out from a prism's edge and 4 m over its
    top: the closest no-fly boundary is 5.00 m, the 3D distance (the old metric said 4). The
    stand-off grows the prism as a box (4.5 m out, its top 4.5 m up), so that path is
    infeasible although 5 m away; 6 m over (6.71 m away) it is feasible."""
    from helpers import run_main

    scenario = tmp_path / "prism.toml"
    scenario.write_text("""name = "prism"
start = [0, -10, 54]
goal = [0, 30, 54]
area = [[-50, 50], [-50, 50]]
waypoints = 1
[constraints]
ceiling = 300
zone_margin = 4.5
[[zone]]
name = "block"
polygon = [[-20, 0], [-3, 0], [-3, 20], [-20, 20]]
top = 50
""", encoding="utf-8")
    for out, up, want, feasible in ((3, 54, "5.00", False), (3, 56, "6.71", True)):
        path = tmp_path / "p.csv"
        path.write_text(f"x,y,z\n0,-10,54\n{out - 3},-5,{up}\n{out - 3},25,{up}\n0,30,54\n",
                        encoding="utf-8")
        proc = run_main("evaluate", scenario, "--path", path, "--json")
        assert proc.returncode == 0, proc.stderr
        got = json.loads(proc.stdout)
        assert got["feasible"] is feasible
        assert f"{got['metrics']['min_zone_distance_m']:.2f}" == want
